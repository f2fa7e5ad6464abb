//! Metrics of a tracking study, accumulated sample by sample ([`MetricsRecorder`]) and
//! reported as a serializable [`TrackingMetrics`].
//!
//! - Tracking error `e = θ_d − θ` per joint (link-side angle against the reference), RMS and
//!   max |e| over all samples (samples are assumed equally spaced).
//! - Max |tip deflection| per flexible link (Euclidean norm of the elastic (y, z) tip
//!   displacement in the beam frame) over all samples.
//! - Residual vibration, over the settle window `t ≥ motion_end`: per flexible link the RMS of
//!   the tip deflection about its window mean (the oscillation, without the static sag), and
//!   per joint the RMS link-angle error (static offset included) and its RMS about its mean.
//! - Per actuator, the time spent at its effort limit \[s\] (ticks × period); QP status counts and
//!   the number of ticks that used the fallback.

use std::collections::BTreeMap;

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use super::allocation::QpStatus;
use super::reference::RefSample;
use super::JointMap;
use crate::kane;
use crate::model::Model;

/// Results of a tracking run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackingMetrics {
    /// Joint names (order of the per-joint vectors).
    pub joints: Vec<String>,
    /// RMS tracking error per joint \[rad\].
    pub rms_error: Vec<f64>,
    /// Max |tracking error| per joint \[rad\].
    pub max_error: Vec<f64>,
    /// Flexible link names (order of the per-link vectors).
    pub links: Vec<String>,
    /// Max |tip deflection| per flexible link \[m\].
    pub max_tip_deflection: Vec<f64>,
    /// Start of the settle window \[s\] (end of the reference motion).
    pub motion_end: f64,
    /// Samples in the settle window.
    pub settle_samples: usize,
    /// RMS of the tip deflection about its window mean, per flexible link \[m\].
    pub residual_tip_rms: Vec<f64>,
    /// RMS link-angle error in the settle window, per joint \[rad\].
    pub residual_error_rms: Vec<f64>,
    /// RMS of the link-angle error about its window mean, per joint \[rad\].
    pub residual_error_oscillation: Vec<f64>,
    /// Actuator names.
    pub actuators: Vec<String>,
    /// Time each actuator spent at its effort limit \[s\].
    pub time_at_limit: Vec<f64>,
    /// Control ticks.
    pub ticks: usize,
    /// Ticks whose QP did not solve (fallback used).
    pub qp_failures: usize,
    /// Count of each QP status.
    pub qp_status: BTreeMap<String, usize>,
}

#[derive(Clone, Debug, Default)]
struct Acc {
    n: usize,
    sum: f64,
    sum2: f64,
}

impl Acc {
    fn add(&mut self, x: f64) {
        self.n += 1;
        self.sum += x;
        self.sum2 += x * x;
    }
    fn rms(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum2 / self.n as f64).sqrt()
        }
    }
    fn mean(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.sum / self.n as f64
        }
    }
    fn std(&self) -> f64 {
        let m = self.mean();
        if self.n == 0 {
            0.0
        } else {
            (self.sum2 / self.n as f64 - m * m).max(0.0).sqrt()
        }
    }
}

/// Accumulates [`TrackingMetrics`].
#[derive(Clone, Debug)]
pub struct MetricsRecorder {
    map: JointMap,
    links: Vec<String>,
    motion_end: f64,
    err: Vec<Acc>,
    max_err: Vec<f64>,
    max_tip: Vec<f64>,
    settle: usize,
    res_err: Vec<Acc>,
    /// Per link: (y, z) accumulators in the window.
    res_tip: Vec<[Acc; 2]>,
    actuators: Vec<String>,
    at_limit: Vec<f64>,
    ticks: usize,
    failures: usize,
    status: BTreeMap<String, usize>,
}

impl MetricsRecorder {
    /// A recorder for `model` with the settle window starting at `motion_end` \[s\] and the given
    /// actuator names.
    pub fn new(model: &Model, motion_end: f64, actuators: Vec<String>) -> Self {
        let map = JointMap::new(model);
        let nj = map.len();
        let links: Vec<String> = model
            .flexible_bodies()
            .map(|(_, b)| b.name.clone())
            .collect();
        let nl = links.len();
        MetricsRecorder {
            map,
            motion_end,
            err: vec![Acc::default(); nj],
            max_err: vec![0.0; nj],
            max_tip: vec![0.0; nl],
            settle: 0,
            res_err: vec![Acc::default(); nj],
            res_tip: vec![[Acc::default(), Acc::default()]; nl],
            links,
            at_limit: vec![0.0; actuators.len()],
            actuators,
            ticks: 0,
            failures: 0,
            status: BTreeMap::new(),
        }
    }

    /// Record a state sample (q of the plant) against the reference sample at the same time.
    pub fn record_sample(
        &mut self,
        model: &Model,
        t: f64,
        q: &DVector<f64>,
        reference: &RefSample,
    ) {
        let settle = t >= self.motion_end - 1e-12;
        if settle {
            self.settle += 1;
        }
        for i in 0..self.map.len() {
            let e = reference.q[i] - q[self.map.joint[i]];
            self.err[i].add(e);
            self.max_err[i] = self.max_err[i].max(e.abs());
            if settle {
                self.res_err[i].add(e);
            }
        }
        for (k, d) in kane::tip_deflections_of(model, q).enumerate() {
            let (y, z) = (d.displacement_beam.y, d.displacement_beam.z);
            self.max_tip[k] = self.max_tip[k].max((y * y + z * z).sqrt());
            if settle {
                self.res_tip[k][0].add(y);
                self.res_tip[k][1].add(z);
            }
        }
    }

    /// Record a control tick of length `dt` \[s\]: the QP status and the allocated efforts `u`
    /// with their effort limits.
    pub fn record_tick(
        &mut self,
        dt: f64,
        status: QpStatus,
        u: &DVector<f64>,
        efforts: &[Option<f64>],
    ) {
        self.ticks += 1;
        if !status.is_ok() {
            self.failures += 1;
        }
        *self.status.entry(status.name().to_string()).or_insert(0) += 1;
        for (j, e) in efforts.iter().enumerate().take(self.at_limit.len()) {
            if let Some(e) = e {
                if u[j].abs() >= e * (1.0 - 1e-6) {
                    self.at_limit[j] += dt;
                }
            }
        }
    }

    /// The metrics so far.
    pub fn finish(&self) -> TrackingMetrics {
        TrackingMetrics {
            joints: self.map.names.clone(),
            rms_error: self.err.iter().map(Acc::rms).collect(),
            max_error: self.max_err.clone(),
            links: self.links.clone(),
            max_tip_deflection: self.max_tip.clone(),
            motion_end: self.motion_end,
            settle_samples: self.settle,
            residual_tip_rms: self
                .res_tip
                .iter()
                .map(|[y, z]| (y.std().powi(2) + z.std().powi(2)).sqrt())
                .collect(),
            residual_error_rms: self.res_err.iter().map(Acc::rms).collect(),
            residual_error_oscillation: self.res_err.iter().map(Acc::std).collect(),
            actuators: self.actuators.clone(),
            time_at_limit: self.at_limit.clone(),
            ticks: self.ticks,
            qp_failures: self.failures,
            qp_status: self.status.clone(),
        }
    }
}
