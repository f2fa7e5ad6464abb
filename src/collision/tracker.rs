//! Clearance over a run: the minimum distance of every checked pair, when it happened, and the
//! first contact, accumulated from successive [`CollisionReport`]s (for a simulation's summary).

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{de_name, ser_name, CollisionReport, PairKind};

/// Summary of one pair over a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairSummary {
    /// First link.
    #[serde(serialize_with = "ser_name", deserialize_with = "de_name")]
    pub a: Arc<str>,
    /// Second link or obstacle.
    #[serde(serialize_with = "ser_name", deserialize_with = "de_name")]
    pub b: Arc<str>,
    /// Link–link or link–obstacle.
    pub kind: PairKind,
    /// Smallest signed distance seen \[m\] (negative: deepest penetration), `None` if the pair
    /// never came within the margin.
    pub min_distance: Option<f64>,
    /// Time of `min_distance` \[s\].
    pub min_distance_time: Option<f64>,
    /// Time of the first recorded contact (distance ≤ 0) \[s\].
    pub first_contact_time: Option<f64>,
}

/// The first contact of a run: when, and which pair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FirstContact {
    /// Time \[s\].
    pub t: f64,
    /// First link.
    pub link_a: String,
    /// Second link or obstacle.
    pub link_b: String,
}

/// What a run's collision checks found (`extra.collisions` in `summary.json`; fields in the
/// docs of `study::collisions`). Fields in alphabetical order, as the file has them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CollisionSummary {
    /// When the checks ran (`output_samples`).
    pub checked_at: String,
    /// Contact rows written to `collisions.csv`.
    pub contact_rows: usize,
    /// Whether every pair's distance was computed however far.
    pub exact_distances: bool,
    /// The first contact, if any.
    pub first_contact: Option<FirstContact>,
    /// Distances were reported below this \[m\].
    pub margin: f64,
    /// Smallest distance over all pairs and samples \[m\] (`None`: no pair came within the
    /// margin).
    pub min_distance: Option<f64>,
    /// Every checked pair.
    pub pairs: Vec<PairSummary>,
    /// Samples checked.
    pub samples: usize,
    /// Warnings of building the geometry (meshes replaced, shapes skipped).
    pub warnings: Vec<String>,
}

/// Accumulates [`CollisionReport`]s; `record` does not allocate.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ClearanceTracker {
    /// One entry per checked pair, in report order.
    pub pairs: Vec<PairSummary>,
    /// Index into `pairs` of the first pair in contact, and the time \[s\].
    pub first_contact: Option<(usize, f64)>,
    /// Number of reports recorded.
    pub samples: usize,
}

impl ClearanceTracker {
    /// A tracker for the pairs of `report` (any report of the world to be tracked).
    pub fn new(report: &CollisionReport) -> Self {
        ClearanceTracker {
            pairs: report
                .pairs
                .iter()
                .map(|p| PairSummary {
                    a: p.a.clone(),
                    b: p.b.clone(),
                    kind: p.kind,
                    min_distance: None,
                    min_distance_time: None,
                    first_contact_time: None,
                })
                .collect(),
            first_contact: None,
            samples: 0,
        }
    }

    /// Record the report of the configuration at time `t` \[s\]. Reports must come from the same
    /// world (same pair order); extra or missing pairs are ignored.
    pub fn record(&mut self, t: f64, report: &CollisionReport) {
        self.samples += 1;
        for (k, (s, p)) in self.pairs.iter_mut().zip(&report.pairs).enumerate() {
            let Some(d) = p.distance else { continue };
            if s.min_distance.is_none_or(|m| d < m) {
                s.min_distance = Some(d);
                s.min_distance_time = Some(t);
            }
            if d <= 0.0 && s.first_contact_time.is_none() {
                s.first_contact_time = Some(t);
                if self.first_contact.is_none() {
                    self.first_contact = Some((k, t));
                }
            }
        }
    }

    /// The pair with the smallest distance over the run, if any came within the margin.
    pub fn closest(&self) -> Option<&PairSummary> {
        self.pairs
            .iter()
            .filter(|p| p.min_distance.is_some())
            .min_by(|x, y| {
                x.min_distance
                    .unwrap_or(f64::INFINITY)
                    .total_cmp(&y.min_distance.unwrap_or(f64::INFINITY))
            })
    }
}
