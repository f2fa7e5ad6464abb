//! Settings: plain structs with documented defaults, units and valid ranges, each with
//! `validate()`. They deserialize with `deny_unknown_fields` (the scenario YAML embeds them) and
//! every field has a default, so `{}` is a valid settings block.

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::error::SettingsError;
use crate::integrator::Tolerances;
use crate::methods::Method;

/// Absolute tolerance: one value for every component, one per component, or a fraction of the
/// system's characteristic magnitude of each component.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Tolerance {
    /// Same value for every component \[units of y\].
    Scalar(f64),
    /// One value per state component (length = state dimension) \[units of each component\].
    PerComponent(Vec<f64>),
    /// `atol_i = scaled · s_i` with `s_i` the characteristic magnitude of component i that the
    /// caller supplies ([`Tolerance::resolve`], [`Driver::set_state_scale`]) \[-\]. YAML:
    /// `atol: { scaled: 1.0e-3 }`.
    ///
    /// [`Driver::set_state_scale`]: crate::Driver::set_state_scale
    Scaled(ScaledTolerance),
}

/// The fraction of [`Tolerance::Scaled`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScaledTolerance {
    /// `atol_i / s_i` \[-\]. Valid: > 0.
    pub scaled: f64,
}

impl Tolerance {
    /// This tolerance with [`Tolerance::Scaled`] replaced by the per-component values
    /// `scaled · scale[i]` (`scale`: the characteristic magnitude of each state component, in
    /// its units; every entry > 0). The other variants are returned unchanged.
    pub fn resolve(&self, scale: &[f64]) -> Tolerance {
        match self {
            Tolerance::Scaled(s) => {
                Tolerance::PerComponent(scale.iter().map(|x| s.scaled * x).collect())
            }
            other => other.clone(),
        }
    }
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance::Scalar(1e-8)
    }
}

fn range_err(field: &'static str, value: impl ToString, reason: &str) -> SettingsError {
    SettingsError::OutOfRange {
        field,
        value: value.to_string(),
        reason: reason.to_string(),
    }
}

/// Settings shared by every method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommonSettings {
    /// Relative tolerance \[-\]. Default 1e-6. Valid: (0, 1). The local error of component i is
    /// kept below atol_i + rtol·|y_i| (in the RMS norm).
    pub rtol: f64,
    /// Absolute tolerance \[units of y\], scalar or per component. Default 1e-8. Valid: > 0.
    pub atol: Tolerance,
    /// Initial step \[s\] for adaptive methods (default: chosen by Hairer's starting-step
    /// heuristic) and THE step for fixed-step methods (required for them). Valid: > 0.
    pub initial_step: Option<f64>,
    /// Maximum step \[s\]. Default: none (the span). Valid: > 0.
    pub max_step: Option<f64>,
    /// Minimum step \[s\]; a smaller step raises `StepSizeUnderflow`. Default 0 (only the
    /// resolution limit 1e-14·max(1, |t|) applies). Valid: ≥ 0.
    pub min_step: f64,
    /// Maximum number of step attempts per run. Default 1 000 000. Valid: ≥ 1.
    pub max_steps: u64,
    /// Newton tolerance on the scaled norm of the Newton correction \[-\]. Default: per method
    /// (RADAU5: max(10u/rtol', min(0.03, √rtol')); others 0.03·… see each method). Valid: (0, 1).
    pub newton_tol: Option<f64>,
    /// Maximum Newton iterations per step. Default 7 (as RADAU5). Valid: 1..=50.
    pub newton_max_iter: u32,
    /// Safety factor of the step-size controller \[-\]. Default 0.9. Valid: (0, 1].
    pub safety: f64,
    /// Smallest step-size ratio h_new/h per step \[-\]. Default 0.2. Valid: (0, 1).
    pub fac_min: f64,
    /// Largest step-size ratio h_new/h per step \[-\]. Default 5. Valid: > 1.
    pub fac_max: f64,
    /// PI controller weight β in h_new = h·safety·err^(−(1 − 0.75β)/k)·err_prev^(β/k), k = p̂+1
    /// \[-\]. Default 0.2 (for DOPRI5, k = 5, this is Hairer's β = 0.04); 0 gives the classical
    /// I controller. Valid: [0, 1).
    pub pi_beta: f64,
    /// Run an adaptive method with the constant step `initial_step`, accepting every step
    /// (its error estimate is computed but not enforced). For deterministic real-time stepping
    /// and convergence studies. Default false.
    pub fixed_step: bool,
}

impl Default for CommonSettings {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: Tolerance::default(),
            initial_step: None,
            max_step: None,
            min_step: 0.0,
            max_steps: 1_000_000,
            newton_tol: None,
            newton_max_iter: 7,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 5.0,
            pi_beta: 0.2,
            fixed_step: false,
        }
    }
}

impl CommonSettings {
    /// Checks every field against its valid range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(self.rtol > 0.0 && self.rtol < 1.0) {
            return Err(range_err("rtol", self.rtol, "must be in (0, 1)"));
        }
        match &self.atol {
            Tolerance::Scalar(a) => {
                if !(*a > 0.0 && a.is_finite()) {
                    return Err(range_err("atol", a, "must be > 0"));
                }
            }
            Tolerance::PerComponent(v) => {
                if let Some(a) = v.iter().find(|a| !(**a > 0.0 && a.is_finite())) {
                    return Err(range_err("atol", a, "every component must be > 0"));
                }
            }
            Tolerance::Scaled(s) => {
                if !(s.scaled > 0.0 && s.scaled.is_finite()) {
                    return Err(range_err("atol.scaled", s.scaled, "must be > 0"));
                }
            }
        }
        for (name, v) in [
            ("initial_step", self.initial_step),
            ("max_step", self.max_step),
        ] {
            if let Some(h) = v {
                if !(h > 0.0 && h.is_finite()) {
                    return Err(range_err(name, h, "must be > 0"));
                }
            }
        }
        if !(self.min_step >= 0.0 && self.min_step.is_finite()) {
            return Err(range_err("min_step", self.min_step, "must be >= 0"));
        }
        if self.fixed_step && self.initial_step.is_none() {
            return Err(SettingsError::MissingStep {
                method: "(fixed_step = true)".into(),
            });
        }
        if self.max_steps == 0 {
            return Err(range_err("max_steps", 0, "must be >= 1"));
        }
        if let Some(nt) = self.newton_tol {
            if !(nt > 0.0 && nt < 1.0) {
                return Err(range_err("newton_tol", nt, "must be in (0, 1)"));
            }
        }
        if !(1..=50).contains(&self.newton_max_iter) {
            return Err(range_err(
                "newton_max_iter",
                self.newton_max_iter,
                "must be in 1..=50",
            ));
        }
        if !(self.safety > 0.0 && self.safety <= 1.0) {
            return Err(range_err("safety", self.safety, "must be in (0, 1]"));
        }
        if !(self.fac_min > 0.0 && self.fac_min < 1.0) {
            return Err(range_err("fac_min", self.fac_min, "must be in (0, 1)"));
        }
        if !(self.fac_max > 1.0 && self.fac_max.is_finite()) {
            return Err(range_err("fac_max", self.fac_max, "must be > 1"));
        }
        if !(self.pi_beta >= 0.0 && self.pi_beta < 1.0) {
            return Err(range_err("pi_beta", self.pi_beta, "must be in [0, 1)"));
        }
        Ok(())
    }

    /// Resolves the tolerances for a state of dimension n ([`Tolerance::Scaled`] must have been
    /// resolved against the system's scales first: [`SettingsError::UnresolvedScale`]).
    pub fn tolerances(&self, n: usize) -> Result<Tolerances, SettingsError> {
        let atol = match &self.atol {
            Tolerance::Scalar(a) => DVector::from_element(n, *a),
            Tolerance::PerComponent(v) => {
                if v.len() != n {
                    return Err(SettingsError::ToleranceLength {
                        given: v.len(),
                        expected: n,
                    });
                }
                DVector::from_vec(v.clone())
            }
            Tolerance::Scaled(s) => {
                return Err(SettingsError::UnresolvedScale { scaled: s.scaled })
            }
        };
        Ok(Tolerances {
            rtol: self.rtol,
            atol,
            newton_tol: self.newton_tol,
            newton_max_iter: self.newton_max_iter,
            accept_all: self.fixed_step,
        })
    }
}

/// Newmark-β parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NewmarkSettings {
    /// β \[-\]. Default 1/4 (average acceleration: unconditionally stable, order 2, no damping).
    /// Valid: [0, 1/2]; β ≥ γ/2 ≥ 1/4 for unconditional stability. β = 0 needs a solve with M only.
    pub beta: f64,
    /// γ \[-\]. Default 1/2 (order 2; γ > 1/2 adds numerical damping at order 1). Valid: [1/2, 1].
    pub gamma: f64,
    /// Adapt the step with the Zienkiewicz–Xie local error estimate. Default true.
    pub adaptive: bool,
}

impl Default for NewmarkSettings {
    fn default() -> Self {
        Self {
            beta: 0.25,
            gamma: 0.5,
            adaptive: true,
        }
    }
}

impl NewmarkSettings {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(0.0..=0.5).contains(&self.beta) {
            return Err(range_err("newmark.beta", self.beta, "must be in [0, 0.5]"));
        }
        if !(0.5..=1.0).contains(&self.gamma) {
            return Err(range_err(
                "newmark.gamma",
                self.gamma,
                "must be in [0.5, 1]",
            ));
        }
        Ok(())
    }
}

/// HHT-α (Hilber–Hughes–Taylor) parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HhtSettings {
    /// α as a magnitude \[-\] (Hilber's α = −alpha): forces are evaluated at t_{n+1−α}; β and γ
    /// follow as β = (1+α)²/4, γ = 1/2 + α. Default 0.05. Valid: [0, 1/3]; 0 is the average
    /// acceleration rule, larger values damp high frequencies more (ρ∞ = (1−α)/(1+α)).
    pub alpha: f64,
    /// Adapt the step with the Zienkiewicz–Xie local error estimate. Default true.
    pub adaptive: bool,
}

impl Default for HhtSettings {
    fn default() -> Self {
        Self {
            alpha: 0.05,
            adaptive: true,
        }
    }
}

impl HhtSettings {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(0.0..=1.0 / 3.0).contains(&self.alpha) {
            return Err(range_err(
                "hht_alpha.alpha",
                self.alpha,
                "must be in [0, 1/3]",
            ));
        }
        Ok(())
    }
}

/// Generalized-α (Chung & Hulbert 1993) parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeneralizedAlphaSettings {
    /// Spectral radius at infinite frequency ρ∞ \[-\]: 1 = no damping (average acceleration),
    /// 0 = annihilate the highest frequencies in one step. Default 0.8. Valid: [0, 1].
    pub rho_inf: f64,
    /// Adapt the step with the Zienkiewicz–Xie local error estimate. Default true.
    pub adaptive: bool,
}

impl Default for GeneralizedAlphaSettings {
    fn default() -> Self {
        Self {
            rho_inf: 0.8,
            adaptive: true,
        }
    }
}

impl GeneralizedAlphaSettings {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(0.0..=1.0).contains(&self.rho_inf) {
            return Err(range_err(
                "generalized_alpha.rho_inf",
                self.rho_inf,
                "must be in [0, 1]",
            ));
        }
        Ok(())
    }
}

/// RADAU5-specific parameters (names and defaults of Hairer's code).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Radau5Settings {
    /// Recompute the Jacobian after an accepted step only if the Newton contraction θ exceeded
    /// this \[-\]. Default 0.001 (Hairer's `thet`; use 0.1 when Jacobians are costly). Valid: [0, 1).
    pub thet: f64,
    /// Keep h (and the factorization) if quot1 ≤ h_new/h ≤ quot2. Defaults 1.0 and 1.2.
    pub quot1: f64,
    /// See `quot1`. Valid: quot1 ≤ 1 ≤ quot2.
    pub quot2: f64,
    /// Step-size ratio bounds: 1/fac_l ≤ h_new/h ≤ 1/fac_r. Defaults 5 and 1/8 (Hairer's facl, facr).
    pub fac_l: f64,
    /// See `fac_l`.
    pub fac_r: f64,
    /// Safety factor \[-\]. Default 0.9.
    pub safety: f64,
    /// Gustafsson's predictive step control (true) or the classical one (false). Default true.
    pub predictive: bool,
}

impl Default for Radau5Settings {
    fn default() -> Self {
        Self {
            thet: 0.001,
            quot1: 1.0,
            quot2: 1.2,
            fac_l: 5.0,
            fac_r: 0.125,
            safety: 0.9,
            predictive: true,
        }
    }
}

impl Radau5Settings {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(0.0..1.0).contains(&self.thet) {
            return Err(range_err("radau5.thet", self.thet, "must be in [0, 1)"));
        }
        if !(self.quot1 > 0.0 && self.quot1 <= 1.0) {
            return Err(range_err("radau5.quot1", self.quot1, "must be in (0, 1]"));
        }
        if !(self.quot2 >= 1.0 && self.quot2.is_finite()) {
            return Err(range_err("radau5.quot2", self.quot2, "must be >= 1"));
        }
        if !(self.fac_l > 1.0 && self.fac_l.is_finite()) {
            return Err(range_err("radau5.fac_l", self.fac_l, "must be > 1"));
        }
        if !(self.fac_r > 0.0 && self.fac_r < 1.0) {
            return Err(range_err("radau5.fac_r", self.fac_r, "must be in (0, 1)"));
        }
        if !(self.safety > 0.0 && self.safety <= 1.0) {
            return Err(range_err("radau5.safety", self.safety, "must be in (0, 1]"));
        }
        Ok(())
    }
}

/// The whole integrator block of a scenario: the method and its settings.
///
/// ```yaml
/// integrator:
///   method: radau5
///   common: { rtol: 1.0e-6, atol: 1.0e-9 }
///   radau5: { thet: 0.01 }
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorConfig {
    /// Which method.
    pub method: Method,
    /// Shared settings.
    #[serde(default)]
    pub common: CommonSettings,
    /// Used by `newmark`.
    #[serde(default)]
    pub newmark: NewmarkSettings,
    /// Used by `hht-alpha`.
    #[serde(default)]
    pub hht_alpha: HhtSettings,
    /// Used by `generalized-alpha`.
    #[serde(default)]
    pub generalized_alpha: GeneralizedAlphaSettings,
    /// Used by `radau5`.
    #[serde(default)]
    pub radau5: Radau5Settings,
}

impl Default for IntegratorConfig {
    /// [`IntegratorConfig::radau5`].
    fn default() -> Self {
        Self::radau5()
    }
}

impl IntegratorConfig {
    /// A config for `method` with all defaults.
    pub fn new(method: Method) -> Self {
        Self {
            method,
            common: CommonSettings::default(),
            newmark: NewmarkSettings::default(),
            hht_alpha: HhtSettings::default(),
            generalized_alpha: GeneralizedAlphaSettings::default(),
            radau5: Radau5Settings::default(),
        }
    }

    /// The default: [`Method::Radau5`] with the default settings (rtol 1e-6, atol 1e-8), as
    /// the command line and a scenario without an `integrator` block use.
    pub fn radau5() -> Self {
        Self::new(Method::Radau5)
    }

    /// Validates every block, and that fixed-step methods have a step.
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.common.validate()?;
        self.newmark.validate()?;
        self.hht_alpha.validate()?;
        self.generalized_alpha.validate()?;
        self.radau5.validate()?;
        let adaptive = match self.method {
            Method::Newmark => self.newmark.adaptive,
            Method::HhtAlpha => self.hht_alpha.adaptive,
            Method::GeneralizedAlpha => self.generalized_alpha.adaptive,
            m => m.is_adaptive(),
        };
        if !adaptive && self.common.initial_step.is_none() {
            return Err(SettingsError::MissingStep {
                method: self.method.name().to_string(),
            });
        }
        Ok(())
    }
}
