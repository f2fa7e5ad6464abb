//! The named layout of the generalized coordinates.

use serde::Serialize;

/// What a generalized coordinate describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum CoordKind {
    /// Motor angle of a flexible joint on the link side (rotor angle / gear ratio; the paper's
    /// `q_i`) \[rad\]. `body` is the body the joint drives.
    Motor {
        /// Body driven by the joint.
        body: usize,
    },
    /// Joint coordinate: link-side angle `θ_i` \[rad\] (or displacement \[m\] for a prismatic joint).
    Joint {
        /// Body driven by the joint.
        body: usize,
    },
    /// Modal coordinate `e_k` of a flexible link \[m\]: with the default normalization the tip
    /// deflection mode `k` alone causes.
    Mode {
        /// The flexible body.
        body: usize,
        /// Bending direction: `'y'` or `'z'` of the beam frame.
        direction: char,
        /// Mode number within its direction, from 1.
        index: usize,
    },
}

/// Names and kinds of the generalized coordinates, in the order of the paper's generalized
/// speeds (eqs. 7–9): motor coordinates of flexible joints (tree order), joint coordinates (tree
/// order), modal coordinates (body by body; y modes then z modes).
///
/// Names: a flexible joint `J` has `J` (link-side angle θ) and `J.motor`; a rigid joint has `J`;
/// a flexible link `L` has `L.y1 … L.yn, L.z1 … L.zm`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CoordinateLayout {
    /// Coordinate names in order.
    pub names: Vec<String>,
    /// Coordinate kinds in order.
    pub kinds: Vec<CoordKind>,
}

impl CoordinateLayout {
    /// Number of coordinates.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// True when there are no coordinates (a robot with only fixed joints).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Index of a coordinate by name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    pub(crate) fn push(&mut self, name: String, kind: CoordKind) -> usize {
        self.names.push(name);
        self.kinds.push(kind);
        self.names.len() - 1
    }
}
