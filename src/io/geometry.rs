//! The URDF's `<collision>` and `<visual>` elements made into the [`GeometryModel`] the loader
//! hands out beside the model: the one place that reads them (through urdf-rs's parse of the
//! same text).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::model::{GeometryModel, GeometryObject, GeometryRole, Shape};

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

fn shape(g: &urdf_rs::Geometry) -> Shape {
    match g {
        urdf_rs::Geometry::Box { size } => Shape::Box {
            size: Vector3::new(size[0], size[1], size[2]),
        },
        urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
        urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Mesh { filename, scale } => Shape::Mesh {
            uri: filename.clone(),
            scale: scale.map(|s| Vector3::new(s[0], s[1], s[2])),
        },
    }
}

/// The element's own colour, else that of the robot-level material it names.
fn color(m: Option<&urdf_rs::Material>, robot: &urdf_rs::Robot) -> Option<[f64; 4]> {
    let m = m?;
    m.color.as_ref().map(|c| c.rgba.0).or_else(|| {
        robot
            .materials
            .iter()
            .find(|x| x.name == m.name && !m.name.is_empty())
            .and_then(|x| x.color.as_ref().map(|c| c.rgba.0))
    })
}

/// Every link's collision and visual elements of `robot` (what [`load_robot`](super::load_robot) puts
/// in [`LoadedRobot::geometry`](super::LoadedRobot::geometry); for a robot parsed by urdf-rs
/// directly).
pub fn geometry_model(robot: &urdf_rs::Robot) -> GeometryModel {
    let mut objects = Vec::new();
    for link in &robot.links {
        for c in &link.collision {
            objects.push(GeometryObject {
                link: link.name.clone(),
                role: GeometryRole::Collision,
                origin: pose(&c.origin),
                shape: shape(&c.geometry),
                color: None,
            });
        }
        for v in &link.visual {
            objects.push(GeometryObject {
                link: link.name.clone(),
                role: GeometryRole::Visual,
                origin: pose(&v.origin),
                shape: shape(&v.geometry),
                color: color(v.material.as_ref(), robot),
            });
        }
    }
    GeometryModel {
        links: robot.links.iter().map(|l| l.name.clone()).collect(),
        objects,
    }
}
