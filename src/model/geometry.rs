//! [`GeometryModel`]: the shapes a robot's links carry, read once from the URDF by the loader,
//! beside the [`Model`](super::Model) (as Pinocchio's `GeometryModel` sits beside its `Model`):
//! every `<collision>` and `<visual>` element of every link, with its origin in the link frame,
//! its shape and (visual) its resolved material colour. The collision world
//! (`collision::CollisionWorld`) and the 3D replay build from it; neither reads the URDF again.

use nalgebra::{Isometry3, Vector3};

/// What a geometry object is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GeometryRole {
    /// A `<collision>` element.
    Collision,
    /// A `<visual>` element.
    Visual,
}

/// A shape as the URDF gives it (dimensions not yet validated: the consumers report bad ones
/// with the link's name).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A box of full side lengths `size` \[m\], centred on its origin.
    Box {
        /// Side lengths along x, y, z \[m\].
        size: Vector3<f64>,
    },
    /// A sphere.
    Sphere {
        /// Radius \[m\].
        radius: f64,
    },
    /// A cylinder along its z axis, centred on its origin.
    Cylinder {
        /// Radius \[m\].
        radius: f64,
        /// Full length \[m\].
        length: f64,
    },
    /// A capsule along its z axis (a cylinder of `length` with hemispherical caps).
    Capsule {
        /// Radius \[m\].
        radius: f64,
        /// Length of the cylindrical part \[m\].
        length: f64,
    },
    /// A mesh file (STL, OBJ or COLLADA), resolved against the URDF's folder and the package
    /// paths when it is loaded.
    Mesh {
        /// The `filename` as written (`package://…`, a relative or absolute path).
        uri: String,
        /// Scale per axis (`None`: 1).
        scale: Option<Vector3<f64>>,
    },
}

/// One `<collision>` or `<visual>` element.
#[derive(Clone, Debug, PartialEq)]
pub struct GeometryObject {
    /// The URDF link it belongs to.
    pub link: String,
    /// Collision or visual.
    pub role: GeometryRole,
    /// Pose of the shape in the link frame.
    pub origin: Isometry3<f64>,
    /// The shape.
    pub shape: Shape,
    /// RGBA of the element's material (its own `<color>`, else the robot-level material of that
    /// name), as written; `None` without one. Visual elements only.
    pub color: Option<[f64; 4]>,
}

/// The geometry of a robot: every link's name and its collision and visual elements.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GeometryModel {
    /// Every URDF link name, in file order (links without geometry included).
    pub links: Vec<String>,
    /// The elements, in link order and, within a link, in file order.
    pub objects: Vec<GeometryObject>,
}

impl GeometryModel {
    /// The elements of `link` with `role`, in file order.
    pub fn of_link<'a>(
        &'a self,
        link: &'a str,
        role: GeometryRole,
    ) -> impl Iterator<Item = &'a GeometryObject> + 'a {
        self.objects
            .iter()
            .filter(move |o| o.link == link && o.role == role)
    }

    /// Whether the robot has a link of that name.
    pub fn has_link(&self, link: &str) -> bool {
        self.links.iter().any(|l| l == link)
    }
}
