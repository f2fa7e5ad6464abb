//! The collision environment: obstacles with poses, and pairs allowed to touch. Read from a YAML
//! file (or embedded in a scenario file: [`CollisionEnv`] deserializes on its own), and from an
//! SRDF's `<disable_collisions>`.
//!
//! ```yaml
//! obstacles:
//!   - name: table
//!     shape: {box: [1.2, 0.8, 0.05]}          # full side lengths \[m\]
//!     pose: {xyz: [0.6, 0, 0.4], rpy: [0, 0, 0]}
//!   - name: lamp
//!     shape: {sphere: 0.1}                    # radius \[m\]
//!   - name: post
//!     shape: {cylinder: {radius: 0.05, length: 1.0}}   # along the obstacle's z
//!   - name: rail
//!     shape: {capsule: {radius: 0.02, length: 0.5}}
//!   - name: floor
//!     shape: {half_space: {normal: [0, 0, 1]}}  # solid where n·p ≤ 0 in the obstacle frame
//!   - name: shelf
//!     shape: {mesh: {file: shelf.stl, scale: [1, 1, 1], convex: false}}
//! allowed_pairs: [[base_link, floor], [gripper_left, gripper_right]]
//! ```
//! `pose` defaults to the identity; `xyz` \[m\] and `rpy` \[rad\] (URDF convention: roll about x,
//! then pitch about y, then yaw about z, all about fixed axes) default to zeros. Mesh paths are
//! relative to the YAML file's folder; `package://` and `file://` URIs go through the mesh
//! resolver. A mesh obstacle is a triangle mesh (non-convex allowed) unless `convex: true`.
//! Unknown keys are errors.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use super::error::CollisionError;

/// Obstacles and allowed pairs.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionEnv {
    /// Static obstacles in the world frame.
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// Pairs of names (links or obstacles) never checked against each other.
    #[serde(default)]
    pub allowed_pairs: Vec<[String; 2]>,
    /// Folder that relative mesh paths are taken from (set by [`CollisionEnv::from_file`]).
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
    /// Pairs from SRDF files ([`CollisionEnv::add_srdf`]), with the file they came from.
    #[serde(skip)]
    pub srdf_pairs: Vec<(String, String, PathBuf)>,
}

/// One static obstacle.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Unique name (must differ from every link name).
    pub name: String,
    /// Geometry in the obstacle frame.
    pub shape: ObstacleShape,
    /// Pose of the obstacle frame in the world frame.
    #[serde(default)]
    pub pose: PoseSpec,
}

/// Obstacle geometry, in the obstacle frame. Written in YAML as a one-key map:
/// `{box: [x, y, z]}`, `{sphere: r}`, `{cylinder: {radius, length}}`, `{capsule: {radius,
/// length}}`, `{half_space: {normal: [x, y, z]}}`, `{mesh: {file, scale, convex}}`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(try_from = "ShapeMap", into = "ShapeMap")]
pub enum ObstacleShape {
    /// Box of full side lengths \[m\], centred on the origin.
    Box([f64; 3]),
    /// Sphere of this radius \[m\], centred on the origin.
    Sphere(f64),
    /// Cylinder along z, centred on the origin.
    Cylinder {
        /// Radius \[m\].
        radius: f64,
        /// Full length \[m\].
        length: f64,
    },
    /// Capsule along z, centred on the origin (`length` between the cap centres).
    Capsule {
        /// Radius \[m\].
        radius: f64,
        /// Length of the inner segment \[m\].
        length: f64,
    },
    /// The half-space `{p : n·p ≤ 0}` (outward normal `n`), e.g. a floor with `n = [0, 0, 1]`.
    HalfSpace {
        /// Outward normal (need not be unit; must not be zero).
        normal: [f64; 3],
    },
    /// A mesh file (STL, OBJ, COLLADA).
    Mesh {
        /// Path (relative to the YAML file's folder) or `package://` / `file://` URI.
        file: String,
        /// Per-axis scale [-].
        scale: [f64; 3],
        /// Use the mesh's convex hull instead of its triangles.
        convex: bool,
    },
}

/// The YAML spelling of [`ObstacleShape`]: exactly one key.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct ShapeMap {
    #[serde(rename = "box", default, skip_serializing_if = "Option::is_none")]
    box_: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    sphere: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    cylinder: Option<RadiusLength>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    capsule: Option<RadiusLength>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    half_space: Option<HalfSpaceSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mesh: Option<MeshSpec>,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RadiusLength {
    radius: f64,
    length: f64,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct HalfSpaceSpec {
    normal: [f64; 3],
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct MeshSpec {
    file: String,
    #[serde(default = "unit_scale")]
    scale: [f64; 3],
    #[serde(default)]
    convex: bool,
}

impl TryFrom<ShapeMap> for ObstacleShape {
    type Error = String;
    fn try_from(m: ShapeMap) -> Result<Self, String> {
        let mut found = Vec::new();
        if let Some(b) = m.box_ {
            found.push(ObstacleShape::Box(b));
        }
        if let Some(r) = m.sphere {
            found.push(ObstacleShape::Sphere(r));
        }
        if let Some(c) = m.cylinder {
            found.push(ObstacleShape::Cylinder {
                radius: c.radius,
                length: c.length,
            });
        }
        if let Some(c) = m.capsule {
            found.push(ObstacleShape::Capsule {
                radius: c.radius,
                length: c.length,
            });
        }
        if let Some(h) = m.half_space {
            found.push(ObstacleShape::HalfSpace { normal: h.normal });
        }
        if let Some(s) = m.mesh {
            found.push(ObstacleShape::Mesh {
                file: s.file,
                scale: s.scale,
                convex: s.convex,
            });
        }
        if found.len() != 1 {
            return Err(format!(
                "a shape needs exactly one of box, sphere, cylinder, capsule, half_space, mesh (found {})",
                found.len()
            ));
        }
        Ok(found.remove(0))
    }
}

impl From<ObstacleShape> for ShapeMap {
    fn from(s: ObstacleShape) -> ShapeMap {
        let mut m = ShapeMap::default();
        match s {
            ObstacleShape::Box(b) => m.box_ = Some(b),
            ObstacleShape::Sphere(r) => m.sphere = Some(r),
            ObstacleShape::Cylinder { radius, length } => {
                m.cylinder = Some(RadiusLength { radius, length })
            }
            ObstacleShape::Capsule { radius, length } => {
                m.capsule = Some(RadiusLength { radius, length })
            }
            ObstacleShape::HalfSpace { normal } => m.half_space = Some(HalfSpaceSpec { normal }),
            ObstacleShape::Mesh {
                file,
                scale,
                convex,
            } => {
                m.mesh = Some(MeshSpec {
                    file,
                    scale,
                    convex,
                })
            }
        }
        m
    }
}

fn unit_scale() -> [f64; 3] {
    [1.0; 3]
}

/// A pose written as URDF writes origins.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Translation \[m\].
    #[serde(default)]
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw \[rad\] about the fixed x, y, z axes.
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl PoseSpec {
    /// As an isometry (obstacle frame in the world frame).
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.xyz[0], self.xyz[1], self.xyz[2]),
            UnitQuaternion::from_euler_angles(self.rpy[0], self.rpy[1], self.rpy[2]),
        )
    }
}

impl CollisionEnv {
    /// Parse YAML text; `file` names the source in errors.
    pub fn from_yaml_str(text: &str, file: &Path) -> Result<Self, CollisionError> {
        let env: CollisionEnv = if text.trim().is_empty() {
            CollisionEnv::default()
        } else {
            serde_norway::from_str(text).map_err(|e| CollisionError::File {
                file: file.to_path_buf(),
                message: e.to_string(),
            })?
        };
        Ok(CollisionEnv {
            base_dir: file.parent().map(Path::to_path_buf),
            ..env
        })
    }

    /// Read a YAML file (see the module docs for the format).
    pub fn from_file(path: &Path) -> Result<Self, CollisionError> {
        let text = std::fs::read_to_string(path).map_err(|e| CollisionError::File {
            file: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_yaml_str(&text, path)
    }

    /// Add the `<disable_collisions link1=".." link2=".."/>` pairs of an SRDF file.
    pub fn add_srdf(&mut self, path: &Path) -> Result<(), CollisionError> {
        let text = std::fs::read_to_string(path).map_err(|e| CollisionError::File {
            file: path.to_path_buf(),
            message: e.to_string(),
        })?;
        for (a, b) in parse_srdf_disabled(&text, path)? {
            self.srdf_pairs.push((a, b, path.to_path_buf()));
        }
        Ok(())
    }
}

/// The `(link1, link2)` of every `<disable_collisions>` of SRDF text (other SRDF elements are
/// ignored). `file` names the source in errors.
pub fn parse_srdf_disabled(
    text: &str,
    file: &Path,
) -> Result<Vec<(String, String)>, CollisionError> {
    let err = |message: String| CollisionError::File {
        file: file.to_path_buf(),
        message,
    };
    let doc = roxmltree::Document::parse(text).map_err(|e| err(format!("invalid XML: {e}")))?;
    if doc.root_element().tag_name().name() != "robot" {
        return Err(err(format!(
            "expected an SRDF <robot> root element, found <{}>",
            doc.root_element().tag_name().name()
        )));
    }
    let mut out = Vec::new();
    for n in doc
        .descendants()
        .filter(|n| n.has_tag_name("disable_collisions"))
    {
        let pos = doc.text_pos_at(n.range().start);
        let attr = |name: &str| {
            n.attribute(name).map(str::to_string).ok_or_else(|| {
                err(format!(
                    "line {}, column {}: <disable_collisions> without {name}",
                    pos.row, pos.col
                ))
            })
        };
        out.push((attr("link1")?, attr("link2")?));
    }
    Ok(out)
}
