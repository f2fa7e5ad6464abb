//! Input shaping (Singer & Seering 1990): the reference is convolved with a train of impulses
//! timed and sized so that the residual vibration of a mode of frequency ω and damping ratio ζ
//! cancels. ZV: amplitudes `[1, K]/(1 + K)` at `[0, T/2]`; ZVD: `[1, 2K, K²]/(1 + K)²` at
//! `[0, T/2, T]`, with `K = exp(−ζπ/√(1 − ζ²))` and `T/2 = π/ω_d` (half the damped period).
//! Several modes: the shapers are convolved. The shaped move is longer by the shaper's
//! duration.
//!
//! [`Shaper::from_modes`] takes the frequencies from the linearized modes of the model
//! ([`crate::kane::natural_modes`]) at a configuration, with the motors locked (a stiff servo).

use nalgebra::DVector;
use serde::Serialize;

use super::reference::{RefSample, Reference};
use super::{check_finite, ControlError};
use crate::kane::{self, Data, Motors};
use crate::model::Model;

/// Which shaper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShaperKind {
    /// Zero vibration (2 impulses; sensitive to frequency error).
    Zv,
    /// Zero vibration and derivative (3 impulses; robust to ±15 % frequency error at twice the
    /// delay).
    Zvd,
}

/// An impulse train: times \[s\] from the start and amplitudes (summing to 1).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Shaper {
    /// Impulse times \[s\], ascending, first 0.
    pub times: Vec<f64>,
    /// Impulse amplitudes [-], sum 1.
    pub amplitudes: Vec<f64>,
}

impl Shaper {
    /// The identity (one unit impulse at 0).
    pub fn identity() -> Self {
        Shaper {
            times: vec![0.0],
            amplitudes: vec![1.0],
        }
    }

    /// A shaper for one mode of natural frequency `frequency_hz` \[Hz\] (> 0) and damping ratio
    /// `zeta` [-] in [0, 1).
    pub fn for_mode(kind: ShaperKind, frequency_hz: f64, zeta: f64) -> Result<Self, ControlError> {
        check_finite("shaper frequency", frequency_hz, true)?;
        if !(0.0..1.0).contains(&zeta) {
            return Err(ControlError::Invalid {
                what: "shaper damping ratio".into(),
                reason: format!("{zeta} not in [0, 1)"),
            });
        }
        let wd = 2.0 * std::f64::consts::PI * frequency_hz * (1.0 - zeta * zeta).sqrt();
        let half = std::f64::consts::PI / wd;
        let k = (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
        Ok(match kind {
            ShaperKind::Zv => Shaper {
                times: vec![0.0, half],
                amplitudes: vec![1.0 / (1.0 + k), k / (1.0 + k)],
            },
            ShaperKind::Zvd => {
                let d = (1.0 + k) * (1.0 + k);
                Shaper {
                    times: vec![0.0, half, 2.0 * half],
                    amplitudes: vec![1.0 / d, 2.0 * k / d, k * k / d],
                }
            }
        })
    }

    /// Convolution of two shapers (cancels the modes of both).
    pub fn convolve(&self, other: &Shaper) -> Shaper {
        let mut pairs: Vec<(f64, f64)> = Vec::new();
        for (t1, a1) in self.times.iter().zip(&self.amplitudes) {
            for (t2, a2) in other.times.iter().zip(&other.amplitudes) {
                pairs.push((t1 + t2, a1 * a2));
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut out = Shaper {
            times: Vec::new(),
            amplitudes: Vec::new(),
        };
        for (t, a) in pairs {
            match out.times.last() {
                Some(&last) if (t - last).abs() < 1e-12 => {
                    *out.amplitudes.last_mut().expect("non-empty") += a
                }
                _ => {
                    out.times.push(t);
                    out.amplitudes.push(a);
                }
            }
        }
        out
    }

    /// Duration \[s\] (time of the last impulse).
    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// A shaper for the `n_modes` lowest linearized modes of `model` at configuration `q`
    /// (motors locked), each with damping ratio `zeta`. Modes below `min_hz` \[Hz\] (rigid-body
    /// or unstable directions) are skipped. Returns the shaper and the frequencies used \[Hz\].
    pub fn from_modes(
        model: &Model,
        q: &DVector<f64>,
        kind: ShaperKind,
        n_modes: usize,
        zeta: f64,
        min_hz: f64,
    ) -> Result<(Shaper, Vec<f64>), ControlError> {
        let mut data = Data::new(model);
        let modes = kane::natural_modes(model, &mut data, q, Motors::Locked)?;
        let freqs: Vec<f64> = modes
            .iter()
            .map(|m| m.frequency_hz)
            .filter(|&f| f > min_hz)
            .take(n_modes)
            .collect();
        let mut s = Shaper::identity();
        for &f in &freqs {
            s = s.convolve(&Shaper::for_mode(kind, f, zeta)?);
        }
        Ok((s, freqs))
    }
}

/// A reference shaped by a [`Shaper`]: `r_s(t) = Σ A_i · r(t − t_i)`.
pub struct Shaped<R> {
    inner: R,
    shaper: Shaper,
    scratch: std::cell::RefCell<RefSample>,
}

impl<R: Reference> Shaped<R> {
    /// Shape `inner` with `shaper`.
    pub fn new(inner: R, shaper: Shaper) -> Self {
        let n = inner.dim();
        Shaped {
            inner,
            shaper,
            scratch: std::cell::RefCell::new(RefSample::zeros(n)),
        }
    }

    /// The shaper.
    pub fn shaper(&self) -> &Shaper {
        &self.shaper
    }
}

impl<R: Reference> Reference for Shaped<R> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn start_time(&self) -> f64 {
        self.inner.start_time()
    }
    fn end_time(&self) -> f64 {
        self.inner.end_time() + self.shaper.duration()
    }
    fn sample(&self, t: f64, out: &mut RefSample) {
        out.q.fill(0.0);
        out.v.fill(0.0);
        out.a.fill(0.0);
        let mut s = self.scratch.borrow_mut();
        for (ti, ai) in self.shaper.times.iter().zip(&self.shaper.amplitudes) {
            self.inner.sample(t - ti, &mut s);
            out.q.axpy(*ai, &s.q, 1.0);
            out.v.axpy(*ai, &s.v, 1.0);
            out.a.axpy(*ai, &s.a, 1.0);
        }
    }
}
