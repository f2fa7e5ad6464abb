//! Characteristic magnitudes of the state, from the model alone: what an absolute integration
//! tolerance is measured against (`atol: {scaled: f}`, the default of scenario files; README,
//! "Integrators").
//!
//! A modal coordinate is a tip deflection in metres, so "resolved" means resolved at a fraction
//! of the deflection the link actually has. The scale of a flexible link, per bending
//! direction d, is the static tip deflection of a cantilever under its own weight and the weight
//! of everything it carries:
//!
//! δ_d = g (ρA L⁴ / (8 EI_d) + m_out L³ / (3 EI_d))  \[m\],
//!
//! with g = |gravity| (standard gravity, 9.80665 m/s², when the model has none: a space arm's
//! deflections come from its motion, and the weight on Earth is the natural yardstick of its
//! stiffness) and m_out the mass of every body outboard of the link. Every modal coordinate of
//! the link in direction d, and its rate, gets δ_d (the rate per second). Joint, motor and
//! prismatic coordinates and their rates get the smallest δ of the model: an angle of δ rad
//! moves a point 1 m away by δ m. A model without flexible links gets 1e-5 everywhere (so the
//! default `scaled: 1e-3` is the former absolute tolerance 1e-8).

use super::Model;

/// Standard gravity \[m/s²\]: the load a model without gravity is scaled by.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// The scale of every state component of a model without flexible links \[rad, m, per s\].
pub const RIGID_STATE_SCALE: f64 = 1e-5;

impl Model {
    /// The mass of every body outboard of body `b` (its descendants, not `b` itself) \[kg\].
    pub fn outboard_mass(&self, b: usize) -> f64 {
        self.bodies[b]
            .children
            .iter()
            .map(|&c| self.bodies[c].inertia.mass + self.outboard_mass(c))
            .sum()
    }

    /// The characteristic tip deflection of body `b`'s beam per bending direction `[y, z]` \[m\]
    /// (module docs); `None` for a rigid body.
    pub fn characteristic_deflection(&self, b: usize) -> Option<[f64; 2]> {
        let beam = self.bodies[b].beam.as_ref()?;
        let g = self.gravity.norm();
        let g = if g > 0.0 { g } else { STANDARD_GRAVITY };
        let l = beam.length;
        let m_out = self.outboard_mass(b);
        let load = g * (beam.mass_per_length * l.powi(4) / 8.0 + m_out * l.powi(3) / 3.0);
        Some([
            load / beam.flexural_rigidity_y,
            load / beam.flexural_rigidity_z,
        ])
    }

    /// The characteristic magnitude of every component of the state `[q; v]` (length 2·dof), in
    /// its units (m or rad, and per second for the rates; module docs). Every entry is > 0 and
    /// finite.
    pub fn state_scale(&self) -> Vec<f64> {
        let n = self.dof();
        let mut modal = vec![f64::NAN; n];
        let mut smallest = f64::INFINITY;
        for (b, body) in self.bodies.iter().enumerate() {
            let (Some(beam), Some(delta)) = (&body.beam, self.characteristic_deflection(b)) else {
                continue;
            };
            let (first, count) = body.mode_coords;
            for k in 0..count {
                let d = if k < beam.modes_y { delta[0] } else { delta[1] };
                modal[first + k] = d;
            }
            if beam.modes_y > 0 {
                smallest = smallest.min(delta[0]);
            }
            if beam.modes_z > 0 {
                smallest = smallest.min(delta[1]);
            }
        }
        let fill = if smallest.is_finite() && smallest > 0.0 {
            smallest
        } else {
            RIGID_STATE_SCALE
        };
        let q: Vec<f64> = modal
            .into_iter()
            .map(|d| if d.is_finite() && d > 0.0 { d } else { fill })
            .collect();
        q.iter().chain(q.iter()).copied().collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::io::{load_robot, LoadOptions};
    use std::path::Path;

    /// The paper robot's link 1 (7.11 m, EI 3.8e6 N·m², 44.29 kg/m, carrying 734.82 kg):
    /// qL⁴/8EI + PL³/3EI by hand.
    #[test]
    fn paper_link1_scale_is_its_cantilever_deflection() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/paper");
        let opts = LoadOptions {
            flexibility: Some(root.join("paper_flex_defaults.yaml")),
            ..Default::default()
        };
        let robot = load_robot(&root.join("paper.urdf"), &opts).expect("paper robot loads");
        let m = &robot.model;
        let b = m.bodies.iter().position(|b| b.name == "link1").unwrap();
        let rho = m.bodies[b].beam.as_ref().unwrap().mass_per_length;
        let (l, ei, p) = (7.11_f64, 3.8e6, 734.82);
        let by_hand = 9.81 * (rho * l.powi(4) / (8.0 * ei) + p * l.powi(3) / (3.0 * ei));
        let d = m.characteristic_deflection(b).unwrap();
        assert!(
            (d[0] - by_hand).abs() < 1e-3 * by_hand,
            "{d:?} vs {by_hand}"
        );
        assert!((m.outboard_mass(b) - p).abs() < 1e-9);
        let s = m.state_scale();
        assert_eq!(s.len(), 2 * m.dof());
        let first = m.bodies[b].mode_coords.0;
        assert_eq!(s[first], d[0]);
        assert_eq!(s[m.dof() + first], d[0]);
        // joint angles get the smallest link scale (link 2's, which carries less)
        let smallest = s.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(smallest < d[0] && s[0] == smallest);
    }
}
