//! References: desired link-side joint angles θ_d(t) [rad or m], rates and accelerations, one
//! entry per joint ([`super::JointMap`] order).
//!
//! Supported:
//! - [`Quintic`]: point to point, zero speed and acceleration at both ends (minimum-jerk
//!   profile `s = 10τ³ − 15τ⁴ + 6τ⁵`).
//! - [`Trapezoidal`]: point to point with speed and acceleration bounds per joint; all joints
//!   share one normalized profile so they start and arrive together.
//! - [`CubicSpline`]: through waypoints at given times, natural or clamped ends; also built from
//!   a CSV time series ([`CubicSpline::from_csv`]), which gives rates and accelerations too.
//! - Tip position: any 3-dimensional reference of a point on a body (e.g. a [`Quintic`] between
//!   two points \[m\], world frame) converted offline to a joint reference by damped-least-squares
//!   inverse kinematics on the rigid model's kinematics ([`TipIk`]); the result is a cubic spline
//!   through the IK solutions on a time grid (clamped, zero rates at both ends: the tip reference
//!   must start and end at rest). Position only (3 task coordinates); for arms with
//!   more than 3 joints the damped least-squares solution picks the one nearest the previous
//!   grid point.
//!
//! Outside its time span a reference holds its end values with zero rate and acceleration.

use std::path::Path;

use nalgebra::{DMatrix, DVector, Vector3};

use super::{check_finite, check_len, ControlError};
use crate::kane::{self, Data, DynamicsError};
use crate::model::Model;

/// A reference sample: desired positions, rates and accelerations.
#[derive(Clone, Debug, PartialEq)]
pub struct RefSample {
    /// Positions [rad or m].
    pub q: DVector<f64>,
    /// Rates [rad/s or m/s].
    pub v: DVector<f64>,
    /// Accelerations [rad/s² or m/s²].
    pub a: DVector<f64>,
}

impl RefSample {
    /// A zero sample of dimension `n`.
    pub fn zeros(n: usize) -> Self {
        RefSample {
            q: DVector::zeros(n),
            v: DVector::zeros(n),
            a: DVector::zeros(n),
        }
    }
}

/// A desired trajectory. `Send`, so that a simulator following it can move to another thread.
pub trait Reference: Send {
    /// Number of components.
    fn dim(&self) -> usize;
    /// Time at which the motion starts \[s\].
    fn start_time(&self) -> f64;
    /// Time at which the motion ends \[s\] (after it the reference is constant).
    fn end_time(&self) -> f64;
    /// Write the sample at `t` into `out` (sized to `dim`). No heap allocation.
    fn sample(&self, t: f64, out: &mut RefSample);
}

/// Point-to-point quintic (minimum-jerk) move from `q0` to `q1` over `[t0, t0 + duration]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Quintic {
    q0: DVector<f64>,
    q1: DVector<f64>,
    t0: f64,
    duration: f64,
}

impl Quintic {
    /// A move from `q0` to `q1` starting at `t0` \[s\], lasting `duration` \[s\] (> 0).
    pub fn new(
        q0: DVector<f64>,
        q1: DVector<f64>,
        t0: f64,
        duration: f64,
    ) -> Result<Self, ControlError> {
        check_len("q1", q1.len(), q0.len())?;
        check_finite("start time", t0, false)?;
        check_finite("duration", duration, true)?;
        Ok(Quintic {
            q0,
            q1,
            t0,
            duration,
        })
    }
}

impl Reference for Quintic {
    fn dim(&self) -> usize {
        self.q0.len()
    }
    fn start_time(&self) -> f64 {
        self.t0
    }
    fn end_time(&self) -> f64 {
        self.t0 + self.duration
    }
    fn sample(&self, t: f64, out: &mut RefSample) {
        let tau = ((t - self.t0) / self.duration).clamp(0.0, 1.0);
        let (s, sd, sdd) = if t <= self.t0 || t >= self.t0 + self.duration {
            (tau, 0.0, 0.0)
        } else {
            let t2 = tau * tau;
            let t3 = t2 * tau;
            let d = self.duration;
            (
                t3 * (10.0 - 15.0 * tau + 6.0 * t2),
                30.0 * t2 * (1.0 - tau) * (1.0 - tau) / d,
                60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (d * d),
            )
        };
        for i in 0..self.q0.len() {
            let dq = self.q1[i] - self.q0[i];
            out.q[i] = self.q0[i] + dq * s;
            out.v[i] = dq * sd;
            out.a[i] = dq * sdd;
        }
    }
}

/// Point-to-point move with a trapezoidal speed profile (triangular when the distance is too
/// short to reach the speed bound), synchronized over the joints.
#[derive(Clone, Debug, PartialEq)]
pub struct Trapezoidal {
    q0: DVector<f64>,
    q1: DVector<f64>,
    t0: f64,
    /// Normalized peak rate [1/s] and acceleration [1/s²] of the path parameter s ∈ [0, 1].
    sd: f64,
    sdd: f64,
    t_acc: f64,
    duration: f64,
}

impl Trapezoidal {
    /// A move from `q0` to `q1` starting at `t0` \[s\] with per-joint speed bounds `v_max`
    /// [rad/s] and acceleration bounds `a_max` [rad/s²] (all > 0). The slowest joint sets the
    /// duration; the others are scaled to arrive with it.
    pub fn new(
        q0: DVector<f64>,
        q1: DVector<f64>,
        t0: f64,
        v_max: &DVector<f64>,
        a_max: &DVector<f64>,
    ) -> Result<Self, ControlError> {
        let n = q0.len();
        check_len("q1", q1.len(), n)?;
        check_len("v_max", v_max.len(), n)?;
        check_len("a_max", a_max.len(), n)?;
        check_finite("start time", t0, false)?;
        let (mut sd, mut sdd) = (f64::INFINITY, f64::INFINITY);
        for i in 0..n {
            check_finite("v_max", v_max[i], true)?;
            check_finite("a_max", a_max[i], true)?;
            let d = (q1[i] - q0[i]).abs();
            if d > 0.0 {
                sd = sd.min(v_max[i] / d);
                sdd = sdd.min(a_max[i] / d);
            }
        }
        if !sd.is_finite() {
            // No motion at all.
            return Ok(Trapezoidal {
                q0,
                q1,
                t0,
                sd: 0.0,
                sdd: 0.0,
                t_acc: 0.0,
                duration: 0.0,
            });
        }
        let (t_acc, duration) = if sd * sd / sdd >= 1.0 {
            // Triangular: accelerate to s = 1/2, decelerate.
            let ta = (1.0 / sdd).sqrt();
            sd = sdd * ta;
            (ta, 2.0 * ta)
        } else {
            let ta = sd / sdd;
            (ta, 1.0 / sd + ta)
        };
        Ok(Trapezoidal {
            q0,
            q1,
            t0,
            sd,
            sdd,
            t_acc,
            duration,
        })
    }

    /// Duration of the move \[s\].
    pub fn duration(&self) -> f64 {
        self.duration
    }
}

impl Reference for Trapezoidal {
    fn dim(&self) -> usize {
        self.q0.len()
    }
    fn start_time(&self) -> f64 {
        self.t0
    }
    fn end_time(&self) -> f64 {
        self.t0 + self.duration
    }
    fn sample(&self, t: f64, out: &mut RefSample) {
        let tt = t - self.t0;
        let (ta, tf) = (self.t_acc, self.duration);
        let (s, sd, sdd) = if tt <= 0.0 || tf == 0.0 {
            (0.0, 0.0, 0.0)
        } else if tt >= tf {
            (1.0, 0.0, 0.0)
        } else if tt < ta {
            (0.5 * self.sdd * tt * tt, self.sdd * tt, self.sdd)
        } else if tt <= tf - ta {
            (0.5 * self.sdd * ta * ta + self.sd * (tt - ta), self.sd, 0.0)
        } else {
            let r = tf - tt;
            (1.0 - 0.5 * self.sdd * r * r, self.sdd * r, -self.sdd)
        };
        for i in 0..self.q0.len() {
            let dq = self.q1[i] - self.q0[i];
            out.q[i] = self.q0[i] + dq * s;
            out.v[i] = dq * sd;
            out.a[i] = dq * sdd;
        }
    }
}

/// End conditions of a cubic spline.
#[derive(Clone, Debug, PartialEq)]
pub enum SplineEnds {
    /// Zero second derivative at both ends.
    Natural,
    /// Given first derivatives at the start and the end [units/s].
    Clamped {
        /// Rates at the first waypoint.
        start: DVector<f64>,
        /// Rates at the last waypoint.
        end: DVector<f64>,
    },
}

/// A C² cubic spline through waypoints at given times, every component independently.
#[derive(Clone, Debug, PartialEq)]
pub struct CubicSpline {
    times: Vec<f64>,
    /// Waypoint values, `points[(k, i)]` = component i at time k.
    points: DMatrix<f64>,
    /// Second derivatives at the waypoints, same layout.
    second: DMatrix<f64>,
}

impl CubicSpline {
    /// A spline through `points[k]` at `times[k]` (strictly increasing, at least 2).
    pub fn new(
        times: Vec<f64>,
        points: &[DVector<f64>],
        ends: SplineEnds,
    ) -> Result<Self, ControlError> {
        let m = times.len();
        check_len("waypoint list", points.len(), m)?;
        if m < 2 {
            return Err(ControlError::Invalid {
                what: "waypoints".into(),
                reason: "need at least 2".into(),
            });
        }
        if let Some(k) = times.windows(2).position(|w| {
            w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater)
                || !w[0].is_finite()
                || !w[1].is_finite()
        }) {
            return Err(ControlError::Invalid {
                what: "waypoint times".into(),
                reason: format!(
                    "must be finite and strictly increasing (waypoints {} and {})",
                    k + 1,
                    k + 2
                ),
            });
        }
        let n = points[0].len();
        for (k, p) in points.iter().enumerate() {
            check_len(&format!("waypoint {}", k + 1), p.len(), n)?;
            if p.iter().any(|x| !x.is_finite()) {
                return Err(ControlError::Invalid {
                    what: format!("waypoint {}", k + 1),
                    reason: "not finite".into(),
                });
            }
        }
        if let SplineEnds::Clamped { start, end } = &ends {
            check_len("clamped start rates", start.len(), n)?;
            check_len("clamped end rates", end.len(), n)?;
        }
        let pts = DMatrix::from_fn(m, n, |k, i| points[k][i]);
        let mut second = DMatrix::zeros(m, n);
        // Tridiagonal system for the second derivatives M_k (Thomas algorithm), per component.
        let h: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let (mut lo, mut di, mut up, mut rhs) =
            (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        for i in 0..n {
            for k in 1..m - 1 {
                lo[k] = h[k - 1];
                di[k] = 2.0 * (h[k - 1] + h[k]);
                up[k] = h[k];
                rhs[k] = 6.0
                    * ((pts[(k + 1, i)] - pts[(k, i)]) / h[k]
                        - (pts[(k, i)] - pts[(k - 1, i)]) / h[k - 1]);
            }
            match &ends {
                SplineEnds::Natural => {
                    di[0] = 1.0;
                    up[0] = 0.0;
                    rhs[0] = 0.0;
                    lo[m - 1] = 0.0;
                    di[m - 1] = 1.0;
                    rhs[m - 1] = 0.0;
                }
                SplineEnds::Clamped { start, end } => {
                    di[0] = 2.0 * h[0];
                    up[0] = h[0];
                    rhs[0] = 6.0 * ((pts[(1, i)] - pts[(0, i)]) / h[0] - start[i]);
                    let l = m - 1;
                    lo[l] = h[l - 1];
                    di[l] = 2.0 * h[l - 1];
                    rhs[l] = 6.0 * (end[i] - (pts[(l, i)] - pts[(l - 1, i)]) / h[l - 1]);
                }
            }
            // Forward sweep.
            let (mut c, mut d) = (vec![0.0; m], vec![0.0; m]);
            c[0] = up[0] / di[0];
            d[0] = rhs[0] / di[0];
            for k in 1..m {
                let den = di[k] - lo[k] * c[k - 1];
                c[k] = if k + 1 < m { up[k] / den } else { 0.0 };
                d[k] = (rhs[k] - lo[k] * d[k - 1]) / den;
            }
            second[(m - 1, i)] = d[m - 1];
            for k in (0..m - 1).rev() {
                second[(k, i)] = d[k] - c[k] * second[(k + 1, i)];
            }
        }
        Ok(CubicSpline {
            times,
            points: pts,
            second,
        })
    }

    /// A natural spline through a CSV time series: a header row with a `t` column \[s\] and one
    /// column per name in `columns` (other columns are ignored); one row per sample.
    pub fn from_csv(path: &Path, columns: &[&str]) -> Result<Self, ControlError> {
        let err = |message: String| ControlError::Csv {
            path: path.display().to_string(),
            message,
        };
        let mut rd = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(|e| err(e.to_string()))?;
        let headers = rd.headers().map_err(|e| err(e.to_string()))?.clone();
        let find = |name: &str| headers.iter().position(|h| h == name);
        let tcol = find("t").ok_or_else(|| err("no \"t\" column".into()))?;
        let cols: Vec<usize> = columns
            .iter()
            .map(|c| {
                find(c).ok_or_else(|| {
                    err(format!(
                        "no column \"{c}\" (header: {})",
                        headers.iter().collect::<Vec<_>>().join(", ")
                    ))
                })
            })
            .collect::<Result<_, _>>()?;
        let (mut times, mut points) = (Vec::new(), Vec::new());
        for (row, rec) in rd.records().enumerate() {
            let rec = rec.map_err(|e| err(e.to_string()))?;
            let num = |c: usize| -> Result<f64, ControlError> {
                let s = rec.get(c).unwrap_or("");
                s.parse::<f64>()
                    .map_err(|_| err(format!("row {}: \"{s}\" is not a number", row + 2)))
            };
            times.push(num(tcol)?);
            points.push(DVector::from_iterator(
                cols.len(),
                cols.iter()
                    .map(|&c| num(c))
                    .collect::<Result<Vec<_>, _>>()?,
            ));
        }
        Self::new(times, &points, SplineEnds::Natural).map_err(|e| err(e.to_string()))
    }
}

impl Reference for CubicSpline {
    fn dim(&self) -> usize {
        self.points.ncols()
    }
    fn start_time(&self) -> f64 {
        self.times[0]
    }
    fn end_time(&self) -> f64 {
        self.times[self.times.len() - 1]
    }
    fn sample(&self, t: f64, out: &mut RefSample) {
        let m = self.times.len();
        let n = self.points.ncols();
        if t <= self.times[0] || t >= self.times[m - 1] {
            let k = if t <= self.times[0] { 0 } else { m - 1 };
            for i in 0..n {
                out.q[i] = self.points[(k, i)];
                out.v[i] = 0.0;
                out.a[i] = 0.0;
            }
            return;
        }
        // Interval k with times[k] <= t < times[k+1].
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let h = self.times[k + 1] - self.times[k];
        let (a, b) = ((self.times[k + 1] - t) / h, (t - self.times[k]) / h);
        for i in 0..n {
            let (y0, y1) = (self.points[(k, i)], self.points[(k + 1, i)]);
            let (m0, m1) = (self.second[(k, i)], self.second[(k + 1, i)]);
            out.q[i] =
                a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
            out.v[i] =
                (y1 - y0) / h + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
            out.a[i] = a * m0 + b * m1;
        }
    }
}

/// Damped-least-squares inverse kinematics of a point on a body, on a rigid model (use
/// [`super::rigid_model`] or [`Model::rigid_counterpart`] for a flexible robot: the IK ignores
/// deformation).
pub struct TipIk {
    model: Model,
    data: Data,
    body: usize,
    point: Vector3<f64>,
    /// Damping λ \[m\] of the least-squares step `Δq = Jᵀ(JJᵀ + λ²I)⁻¹e`. Default 1e-2.
    pub damping: f64,
    /// Position tolerance \[m\]. Default 1e-9.
    pub tolerance: f64,
    /// Iterations per solve. Default 200.
    pub max_iterations: usize,
}

impl TipIk {
    /// IK of `point` \[m\] (body frame) on `body` of a rigid `model`.
    pub fn new(model: Model, body: usize, point: Vector3<f64>) -> Result<Self, ControlError> {
        if body >= model.bodies.len() {
            return Err(ControlError::Invalid {
                what: "IK body".into(),
                reason: format!("index {body} out of range"),
            });
        }
        if model.dof() != model.n_joints() {
            return Err(ControlError::Invalid {
                what: "IK model".into(),
                reason: "must be rigid (one coordinate per joint): use Model::rigid_counterpart"
                    .into(),
            });
        }
        let data = Data::new(&model);
        Ok(TipIk {
            model,
            data,
            body,
            point,
            damping: 1e-2,
            tolerance: 1e-9,
            max_iterations: 200,
        })
    }

    /// World position of the point at joint angles `q` \[m\].
    ///
    /// # Errors
    /// [`DynamicsError::Dimension`] for a `q` of the wrong length.
    pub fn position(&mut self, q: &DVector<f64>) -> Result<Vector3<f64>, DynamicsError> {
        kane::forward_kinematics(&self.model, &mut self.data, q)?;
        let b = &self.data.bodies[self.body];
        Ok(b.pos_world + b.rot_world * self.point)
    }

    /// Joint angles placing the point at `target` [m, world], starting from `q` (updated in
    /// place). Returns the final residual \[m\] (≤ tolerance on success).
    ///
    /// # Errors
    /// [`DynamicsError::Dimension`] for a `q` of the wrong length.
    pub fn solve(
        &mut self,
        target: &Vector3<f64>,
        q: &mut DVector<f64>,
    ) -> Result<f64, DynamicsError> {
        let n = q.len();
        let mut jac = DMatrix::zeros(3, n);
        let mut err = target - self.position(q)?;
        for _ in 0..self.max_iterations {
            if err.norm() <= self.tolerance {
                break;
            }
            for j in 0..n {
                let h = 1e-7;
                let qj = q[j];
                q[j] = qj + h;
                let p = self.position(q)?;
                q[j] = qj - h;
                let m = self.position(q)?;
                q[j] = qj;
                jac.set_column(j, &((p - m) / (2.0 * h)));
            }
            let jjt =
                &jac * jac.transpose() + DMatrix::identity(3, 3) * self.damping * self.damping;
            let Some(y) = jjt.lu().solve(&DVector::from_column_slice(err.as_slice())) else {
                break;
            };
            *q += jac.transpose() * y;
            err = target - self.position(q)?;
        }
        Ok(err.norm())
    }

    /// A joint-space reference that makes the point follow `tip` (3 components: world x, y, z
    /// \[m\]): IK on the grid `t_start, t_start + dt, …, t_end` from `q_start`, then a natural
    /// cubic spline through the solutions.
    pub fn joint_reference(
        &mut self,
        tip: &dyn Reference,
        q_start: &DVector<f64>,
        dt: f64,
    ) -> Result<CubicSpline, ControlError> {
        check_len("tip reference", tip.dim(), 3)?;
        check_len("q_start", q_start.len(), self.model.dof())?;
        check_finite("IK grid step", dt, true)?;
        let (t0, t1) = (tip.start_time(), tip.end_time());
        let steps = (((t1 - t0) / dt).ceil() as usize).max(1);
        let mut s = RefSample::zeros(3);
        let mut q = q_start.clone();
        let (mut times, mut points) =
            (Vec::with_capacity(steps + 1), Vec::with_capacity(steps + 1));
        for k in 0..=steps {
            let t = t0 + (t1 - t0) * k as f64 / steps as f64;
            tip.sample(t, &mut s);
            let target = Vector3::new(s.q[0], s.q[1], s.q[2]);
            let residual = self.solve(&target, &mut q)?;
            if residual > self.tolerance.max(1e-6) {
                return Err(ControlError::Ik { t, residual });
            }
            times.push(t);
            points.push(q.clone());
        }
        CubicSpline::new(
            times,
            &points,
            SplineEnds::Clamped {
                start: DVector::zeros(q.len()),
                end: DVector::zeros(q.len()),
            },
        )
    }
}

/// A boxed reference is a reference (so wrappers such as [`crate::control::Shaped`] take one).
impl<R: Reference + ?Sized> Reference for Box<R> {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn start_time(&self) -> f64 {
        (**self).start_time()
    }
    fn end_time(&self) -> f64 {
        (**self).end_time()
    }
    fn sample(&self, t: f64, out: &mut RefSample) {
        (**self).sample(t, out)
    }
}
