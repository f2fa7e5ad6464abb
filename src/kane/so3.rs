//! Rotation helpers: the exponential map used for the elastic rotation of a joint's attachment
//! point (the paper's `φ` of eq. 3, taken as a proper rotation), its left Jacobian (angular
//! velocity of `exp(φ)` is `J_l(φ)·φ̇`, in the parent frame) and the velocity-product term
//! `J̇_l(φ)·φ̇`.

use nalgebra::{Matrix3, Vector3};

/// Skew-symmetric cross-product matrix `[v]×`.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Axial vector of the antisymmetric part of `P`: `∫ r × ψ dm` from `P = ∫ r ψᵀ dm`.
#[inline]
pub fn axial(p: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        p[(1, 2)] - p[(2, 1)],
        p[(2, 0)] - p[(0, 2)],
        p[(0, 1)] - p[(1, 0)],
    )
}

/// Coefficients `a = (1 − cos θ)/θ²`, `b = (θ − sin θ)/θ³`, `a'/θ`, `b'/θ` (series for small θ).
#[inline]
fn coefficients(theta: f64) -> (f64, f64, f64, f64) {
    if theta < 1e-2 {
        let t2 = theta * theta;
        (
            0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
            -1.0 / 12.0 + t2 / 180.0 - t2 * t2 / 6720.0,
            -1.0 / 60.0 + t2 / 1260.0 - t2 * t2 / 60480.0,
        )
    } else {
        let (s, c) = theta.sin_cos();
        coefficients_from(theta, s, c)
    }
}

/// [`coefficients`] for `θ ≥ 1e-2` from `s = sin θ`, `c = cos θ`.
#[inline]
fn coefficients_from(theta: f64, s: f64, c: f64) -> (f64, f64, f64, f64) {
    let t2 = theta * theta;
    let a = (1.0 - c) / t2;
    let b = (theta - s) / (t2 * theta);
    let da = (theta * s - 2.0 * (1.0 - c)) / (t2 * t2);
    let db = (theta * (1.0 - c) - 3.0 * (theta - s)) / (t2 * t2 * theta);
    (a, b, da, db)
}

/// `exp([φ]×)` (Rodrigues), the rotation by the rotation vector `φ` \[rad\].
#[inline]
pub fn exp(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta = phi.norm();
    let k = skew(phi);
    let (s_over, a) = if theta < 1e-2 {
        let t2 = theta * theta;
        (
            1.0 - t2 / 6.0 + t2 * t2 / 120.0,
            0.5 - t2 / 24.0 + t2 * t2 / 720.0,
        )
    } else {
        (theta.sin() / theta, (1.0 - theta.cos()) / (theta * theta))
    };
    Matrix3::identity() + k * s_over + k * k * a
}

/// `exp([φ]×)`, the left Jacobian `J_l(φ)` and the coefficients `(b, a'/θ, b'/θ)` that
/// [`left_jacobian_dot_times_with`] takes, from one evaluation of sin and cos of `θ = |φ|`: what
/// [`exp`], [`left_jacobian`] and [`left_jacobian_dot_times`] give, bit for bit, at a third of
/// their trigonometry.
#[inline]
pub fn exp_and_left_jacobian(phi: &Vector3<f64>) -> (Matrix3<f64>, Matrix3<f64>, [f64; 3]) {
    let theta = phi.norm();
    let k = skew(phi);
    let k2 = k * k;
    let (s_over, (a, b, da, db)) = if theta < 1e-2 {
        let t2 = theta * theta;
        (1.0 - t2 / 6.0 + t2 * t2 / 120.0, coefficients(theta))
    } else {
        let (s, c) = theta.sin_cos();
        (s / theta, coefficients_from(theta, s, c))
    };
    let exp = Matrix3::identity() + k * s_over + k2 * a;
    let jl = Matrix3::identity() + k * a + k2 * b;
    (exp, jl, [b, da, db])
}

/// [`left_jacobian_dot_times`] with the coefficients `(b, a'/θ, b'/θ)` of
/// [`exp_and_left_jacobian`] at the same `φ`.
#[inline]
pub fn left_jacobian_dot_times_with(
    phi: &Vector3<f64>,
    phi_dot: &Vector3<f64>,
    [b, da, db]: [f64; 3],
) -> Vector3<f64> {
    let pd = phi.dot(phi_dot);
    let c = phi.cross(phi_dot);
    c * (da * pd) + phi.cross(&c) * (db * pd) + phi_dot.cross(&c) * b
}

/// Left Jacobian `J_l(φ) = I + a [φ]× + b [φ]×²`.
#[inline]
pub fn left_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let (a, b, _, _) = coefficients(phi.norm());
    let k = skew(phi);
    Matrix3::identity() + k * a + k * k * b
}

/// `J̇_l(φ)·φ̇ = ȧ (φ × φ̇) + ḃ φ × (φ × φ̇) + b φ̇ × (φ × φ̇)`, the part of the angular
/// acceleration of `exp(φ)` that does not contain `φ̈`.
#[inline]
pub fn left_jacobian_dot_times(phi: &Vector3<f64>, phi_dot: &Vector3<f64>) -> Vector3<f64> {
    let (_, b, da, db) = coefficients(phi.norm());
    left_jacobian_dot_times_with(phi, phi_dot, [b, da, db])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The position pass takes exp, J_l and the coefficients of J̇_l·φ̇ from one sin/cos: the
    /// same numbers, to the bit, as the three functions each with its own, on both sides of
    /// the series' switch at |φ| = 1e-2.
    #[test]
    fn exp_and_left_jacobian_are_the_separate_functions_bit_for_bit() {
        let phi_dot = Vector3::new(0.3, -0.7, 1.1);
        for phi in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1e-4, -3e-3, 2e-3),
            Vector3::new(0.02, 0.05, -0.01),
            Vector3::new(0.4, -1.2, 2.0),
        ] {
            let (e, jl, coefficients) = exp_and_left_jacobian(&phi);
            assert_eq!(e, exp(&phi), "exp at {phi:?}");
            assert_eq!(jl, left_jacobian(&phi), "J_l at {phi:?}");
            assert_eq!(
                left_jacobian_dot_times_with(&phi, &phi_dot, coefficients),
                left_jacobian_dot_times(&phi, &phi_dot),
                "J̇_l·φ̇ at {phi:?}"
            );
        }
    }

    /// The angular velocity of R(t) = exp(φ(t)) satisfies Ṙ Rᵀ = [J_l φ̇]×, and its derivative
    /// matches J_l φ̈ + J̇_l φ̇ (central differences along a smooth path), for small and large φ.
    #[test]
    fn left_jacobian_gives_angular_velocity_and_acceleration() {
        for scale in [1e-4, 3e-3, 0.5, 2.0] {
            let path = |t: f64| Vector3::new(0.3 + t, -0.2 + 0.5 * t * t, 0.1 - 0.7 * t) * scale;
            let dpath = |t: f64| Vector3::new(1.0, t, -0.7) * scale;
            let ddpath = |_t: f64| Vector3::new(0.0, 1.0, 0.0) * scale;
            let t = 0.2;
            let h = 1e-5;
            let rdot = (exp(&path(t + h)) - exp(&path(t - h))) / (2.0 * h);
            let w_fd = rdot * exp(&path(t)).transpose();
            let w = left_jacobian(&path(t)) * dpath(t);
            let w_skew = skew(&w);
            assert!(
                (w_fd - w_skew).norm() < 1e-8 * scale.max(1e-3),
                "scale {scale}"
            );
            let omega = |t: f64| left_jacobian(&path(t)) * dpath(t);
            let wd_fd = (omega(t + h) - omega(t - h)) / (2.0 * h);
            let wd =
                left_jacobian(&path(t)) * ddpath(t) + left_jacobian_dot_times(&path(t), &dpath(t));
            assert!(
                (wd_fd - wd).norm() < 1e-7 * scale,
                "scale {scale}: {wd_fd} vs {wd}"
            );
        }
    }

    #[test]
    fn exp_is_orthonormal() {
        let r = exp(&Vector3::new(0.4, -1.2, 2.0));
        assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-14);
        assert!((r.determinant() - 1.0).abs() < 1e-14);
    }
}
