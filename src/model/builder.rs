//! [`ModelBuilder`]: the one way a [`Model`] is made.

use nalgebra::{Isometry3, Matrix3, Vector3};

use super::{
    Beam, BeamModes, Body, CoordKind, CoordinateLayout, Joint, JointKind, Model, RigidInertia,
};
use crate::error::ModelError;

/// Everything needed to add one moving body to a [`ModelBuilder`].
#[derive(Clone, Debug)]
pub struct BodySpec {
    /// Name of the URDF link whose frame is the body frame.
    pub name: String,
    /// Index of the parent body (0 = root); must be an already added body.
    pub parent: usize,
    /// Joint from the parent.
    pub joint: Joint,
    /// Rigid-body inertia in the body frame (the URDF `<inertial>`, fixed children merged).
    pub inertia: RigidInertia,
    /// Elastic data for a flexible link.
    pub beam: Option<Beam>,
    /// URDF links merged into this body, with poses in the body frame. Empty means just `name`.
    pub links: Vec<(String, Isometry3<f64>)>,
}

impl BodySpec {
    /// A rigid body with the given joint and inertia.
    pub fn new(name: &str, parent: usize, joint: Joint, inertia: RigidInertia) -> Self {
        BodySpec {
            name: name.to_string(),
            parent,
            joint,
            inertia,
            beam: None,
            links: Vec::new(),
        }
    }

    /// Make the body flexible.
    pub fn with_beam(mut self, beam: Beam) -> Self {
        self.beam = Some(beam);
        self
    }
}

/// Root link name, inertia and merged links.
type RootSpec = (String, RigidInertia, Vec<(String, Isometry3<f64>)>);

/// Builds a [`Model`]: set the root, add bodies parent-first, then [`ModelBuilder::build`].
///
/// ```
/// use flexkane::model::*;
/// use nalgebra::{Isometry3, Matrix3, Vector3};
/// let mut b = ModelBuilder::new("pendulum");
/// b.root("base", RigidInertia::zero());
/// let joint = Joint::revolute("hinge", Isometry3::identity(), Vector3::y());
/// let inertia = RigidInertia { mass: 1.0, com: Vector3::new(0.0, 0.0, -1.0), inertia_com: Matrix3::zeros() };
/// b.add_body(BodySpec::new("bob", 0, joint, inertia));
/// let model = b.build().unwrap();
/// assert_eq!(model.coordinates.names, ["hinge"]);
/// ```
#[derive(Clone, Debug)]
pub struct ModelBuilder {
    name: String,
    gravity: Vector3<f64>,
    root: Option<RootSpec>,
    specs: Vec<BodySpec>,
}

impl ModelBuilder {
    /// A builder for a robot called `name`, gravity (0, 0, −9.81) m/s².
    pub fn new(name: &str) -> Self {
        ModelBuilder {
            name: name.to_string(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
            root: None,
            specs: Vec::new(),
        }
    }

    /// Set gravity [m/s²] in the world (root) frame.
    pub fn gravity(&mut self, g: Vector3<f64>) -> &mut Self {
        self.gravity = g;
        self
    }

    /// Set the root body (fixed to the world; its frame is the world frame).
    pub fn root(&mut self, link: &str, inertia: RigidInertia) -> &mut Self {
        self.root = Some((link.to_string(), inertia, Vec::new()));
        self
    }

    /// Set the root body with the links merged into it.
    pub fn root_with_links(
        &mut self,
        link: &str,
        inertia: RigidInertia,
        links: Vec<(String, Isometry3<f64>)>,
    ) -> &mut Self {
        self.root = Some((link.to_string(), inertia, links));
        self
    }

    /// Add a body; returns its index (the root is 0, the first added body 1, …).
    pub fn add_body(&mut self, spec: BodySpec) -> usize {
        self.specs.push(spec);
        self.specs.len()
    }

    /// Validate and build the model: coordinates are laid out, modal integrals computed and the
    /// joints placed on their parents' beams.
    pub fn build(self) -> Result<Model, ModelError> {
        let (root_name, root_inertia, root_links) = self.root.ok_or(ModelError::NoRoot)?;
        let mut bodies = vec![Body {
            name: root_name.clone(),
            parent: None,
            joint: None,
            inertia: root_inertia,
            beam: None,
            modes: None,
            links: if root_links.is_empty() {
                vec![(root_name, Isometry3::identity())]
            } else {
                root_links
            },
            children: Vec::new(),
            joint_coord: None,
            motor_coord: None,
            mode_coords: (0, 0),
            attachment: Vec::new(),
            attachment_x: 0.0,
        }];
        let tips = outboard_tip_loads(&self.specs);
        for (i, spec) in self.specs.into_iter().enumerate() {
            let index = i + 1;
            if spec.parent >= index {
                return Err(ModelError::BadParent {
                    body: spec.name,
                    parent: spec.parent,
                });
            }
            validate_joint(&spec.joint)?;
            if let Some(beam) = &spec.beam {
                validate_beam(&spec.name, beam)?;
            }
            if !(spec.inertia.mass >= 0.0) || !spec.inertia.mass.is_finite() {
                return Err(ModelError::Invalid {
                    element: format!("link \"{}\"", spec.name),
                    message: format!(
                        "mass must be non-negative and finite, got {}",
                        spec.inertia.mass
                    ),
                });
            }
            let modes = spec.beam.as_ref().map(|b| BeamModes::new(b, tips[i]));
            let mut spec = spec;
            if let (Some(beam), Some(m)) = (&spec.beam, &modes) {
                if spec.inertia.mass == 0.0
                    && spec.inertia.inertia_com == nalgebra::Matrix3::zeros()
                {
                    // No <inertial>: the link is its beam.
                    spec.inertia = line_mass_inertia(beam, m);
                }
                check_line_mass(&spec.name, &spec.inertia, beam, m)?;
            }
            bodies[spec.parent].children.push(index);
            let links = if spec.links.is_empty() {
                vec![(spec.name.clone(), Isometry3::identity())]
            } else {
                spec.links
            };
            bodies.push(Body {
                name: spec.name,
                parent: Some(spec.parent),
                joint: Some(spec.joint),
                inertia: spec.inertia,
                beam: spec.beam,
                modes,
                links,
                children: Vec::new(),
                joint_coord: None,
                motor_coord: None,
                mode_coords: (0, 0),
                attachment: Vec::new(),
                attachment_x: 0.0,
            });
        }
        // Joints placed on flexible parents.
        for i in 1..bodies.len() {
            let parent = bodies[i].parent.unwrap_or(0);
            if let Some(modes) = &bodies[parent].modes {
                let origin = bodies[i]
                    .joint
                    .as_ref()
                    .map(|j| j.origin.translation.vector)
                    .unwrap_or_default();
                let x = (origin - modes.origin)
                    .dot(&modes.axis)
                    .clamp(0.0, modes.length);
                let att = (0..modes.len())
                    .map(|k| modes.mode_at_point(k, &origin))
                    .collect();
                bodies[i].attachment = att;
                bodies[i].attachment_x = x;
            }
        }
        // Coordinates: motors, joints, modes (eqs. 7–9).
        let mut coords = CoordinateLayout::default();
        for (i, b) in bodies.iter_mut().enumerate().skip(1) {
            let j = b.joint.as_ref().expect("non-root body has a joint");
            if j.drive.is_flexible() {
                b.motor_coord =
                    Some(coords.push(format!("{}.motor", j.name), CoordKind::Motor { body: i }));
            }
        }
        for (i, b) in bodies.iter_mut().enumerate().skip(1) {
            let j = b.joint.as_ref().expect("non-root body has a joint");
            if j.kind != JointKind::Fixed {
                b.joint_coord = Some(coords.push(j.name.clone(), CoordKind::Joint { body: i }));
            }
        }
        for (i, b) in bodies.iter_mut().enumerate().skip(1) {
            let start = coords.len();
            if let Some(beam) = &b.beam {
                for k in 1..=beam.modes_y {
                    coords.push(
                        format!("{}.y{k}", b.name),
                        CoordKind::Mode {
                            body: i,
                            direction: 'y',
                            index: k,
                        },
                    );
                }
                for k in 1..=beam.modes_z {
                    coords.push(
                        format!("{}.z{k}", b.name),
                        CoordKind::Mode {
                            body: i,
                            direction: 'z',
                            index: k,
                        },
                    );
                }
            }
            b.mode_coords = (start, coords.len() - start);
        }
        Ok(Model {
            name: self.name,
            bodies,
            coordinates: coords,
            gravity: self.gravity,
        })
    }
}

fn positive(element: &str, what: &'static str, value: f64) -> Result<(), ModelError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::NotPositive {
            element: element.to_string(),
            what,
            value,
        })
    }
}

fn validate_joint(j: &Joint) -> Result<(), ModelError> {
    let el = format!("joint \"{}\"", j.name);
    if j.kind == JointKind::Fixed && (j.drive.is_flexible() || j.drive.rotor_inertia != 0.0) {
        return Err(ModelError::Invalid {
            element: el,
            message: "a fixed joint cannot have a drive (stiffness or rotor data)".into(),
        });
    }
    if let Some(k) = j.drive.stiffness {
        positive(&el, "stiffness", k)?;
    }
    if j.drive.gear_ratio == 0.0 || !j.drive.gear_ratio.is_finite() {
        return Err(ModelError::Invalid {
            element: el,
            message: format!(
                "gear_ratio must be non-zero and finite, got {}",
                j.drive.gear_ratio
            ),
        });
    }
    for (what, v) in [
        ("rotor_inertia", j.drive.rotor_inertia),
        ("damping", j.drive.spring_damping),
        ("dynamics damping", j.damping),
    ] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(ModelError::Invalid {
                element: el,
                message: format!("{what} must be non-negative and finite, got {v}"),
            });
        }
    }
    Ok(())
}

/// The rigid remainder of a flexible link (its `<inertial>` minus the beam's undeformed line
/// mass) must be a physical inertia, or the mass matrix is indefinite.
fn check_line_mass(
    link: &str,
    inertia: &RigidInertia,
    beam: &Beam,
    modes: &BeamModes,
) -> Result<(), ModelError> {
    let line = line_mass_inertia(beam, modes);
    let m_res = inertia.mass - line.mass;
    let scale = inertia.mass.max(line.mass);
    let inertia_scale = inertia
        .inertia_origin()
        .norm()
        .max(line.inertia_origin().norm());
    let tol = 1e-9;
    let mut problem = None;
    if m_res < -tol * scale {
        problem = Some(format!(
            "the beam's line mass mass_per_length × length = {:.6} kg exceeds the link's <inertial> mass {:.6} kg",
            line.mass, inertia.mass
        ));
    } else {
        // Residual 6×6 spatial inertia about the origin: [[m, −[mc]×], [[mc]×, I_o]].
        let mc = inertia.com * inertia.mass - line.com * line.mass;
        let io = inertia.inertia_origin() - line.inertia_origin();
        let mut sp = nalgebra::Matrix6::zeros();
        sp.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(nalgebra::Matrix3::identity() * m_res));
        let k = crate::kane::so3::skew(&mc);
        sp.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-k));
        sp.fixed_view_mut::<3, 3>(3, 0).copy_from(&k);
        sp.fixed_view_mut::<3, 3>(3, 3).copy_from(&io);
        let min = sp.symmetric_eigenvalues().min();
        if min < -1e-9 * (scale + inertia_scale) {
            problem = Some(format!(
                "the link's <inertial> (mass {:.6} kg, centre of mass {:?}) is smaller than its own beam's line mass ({:.6} kg along the neutral axis) in some direction (residual spatial inertia has eigenvalue {:.3e})",
                inertia.mass,
                inertia.com.as_slice(),
                line.mass,
                min
            ));
        }
    }
    match problem {
        None => Ok(()),
        Some(p) => Err(ModelError::Invalid {
            element: format!("link \"{link}\""),
            message: format!(
                "{p}; expected an inertial that contains the beam (lower mass_per_length, or correct the <inertial>)"
            ),
        }),
    }
}

/// Rigid-body inertia of a beam's undeformed line mass, in the body frame.
pub fn line_mass_inertia(beam: &Beam, modes: &BeamModes) -> RigidInertia {
    let m = beam.mass_per_length * beam.length;
    let com = modes.origin + modes.axis * (beam.length / 2.0);
    let t = m * beam.length * beam.length / 12.0;
    let a = modes.axis;
    RigidInertia {
        mass: m,
        com,
        inertia_com: (nalgebra::Matrix3::identity() - a * a.transpose()) * t,
    }
}

fn validate_beam(link: &str, b: &Beam) -> Result<(), ModelError> {
    let el = format!("link \"{link}\"");
    positive(&el, "length", b.length)?;
    positive(&el, "mass_per_length", b.mass_per_length)?;
    if b.modes_y > 0 {
        positive(&el, "flexural_rigidity_y", b.flexural_rigidity_y)?;
    }
    if b.modes_z > 0 {
        positive(&el, "flexural_rigidity_z", b.flexural_rigidity_z)?;
    }
    if !(b.damping_ratio >= 0.0 && b.damping_ratio.is_finite()) {
        return Err(ModelError::Invalid {
            element: el,
            message: format!(
                "damping_ratio must be non-negative and finite, got {}",
                b.damping_ratio
            ),
        });
    }
    Ok(())
}

impl Joint {
    /// A rigid revolute joint with no limits, damping or drive data (programmatic models, tests).
    /// `axis` need not be unit; it must not be zero.
    pub fn revolute(name: &str, origin: Isometry3<f64>, axis: Vector3<f64>) -> Joint {
        Joint {
            name: name.to_string(),
            kind: JointKind::Revolute,
            origin,
            axis: nalgebra::Unit::new_normalize(axis),
            limits: Default::default(),
            damping: 0.0,
            friction: 0.0,
            drive: Default::default(),
            mimic: None,
        }
    }

    /// A fixed joint (see [`JointKind::Fixed`]).
    pub fn fixed(name: &str, origin: Isometry3<f64>) -> Joint {
        Joint {
            kind: JointKind::Fixed,
            ..Joint::revolute(name, origin, Vector3::x())
        }
    }

    /// A rigid prismatic joint (see [`Joint::revolute`]).
    pub fn prismatic(name: &str, origin: Isometry3<f64>, axis: Vector3<f64>) -> Joint {
        Joint {
            kind: JointKind::Prismatic,
            ..Joint::revolute(name, origin, axis)
        }
    }
}

impl Beam {
    /// A beam along the body frame's x axis from the body origin, clamped-free modes, no damping,
    /// exact kinematics.
    pub fn along_x(
        length: f64,
        ei: f64,
        mass_per_length: f64,
        modes_y: usize,
        modes_z: usize,
    ) -> Beam {
        Beam {
            length,
            origin: Vector3::zeros(),
            rotation: nalgebra::Rotation3::identity(),
            flexural_rigidity_y: ei,
            flexural_rigidity_z: ei,
            mass_per_length,
            modes_y,
            modes_z,
            mode_shape: super::ModeShape::ClampedFree,
            tip_mass: None,
            tip_inertia: None,
            damping_ratio: 0.0,
            geometric_stiffening: true,
            kinematics: super::BeamKinematics::Exact,
        }
    }

    /// The beam frame for a neutral axis `axis` (body frame): the body frame turned by the
    /// smallest rotation taking its x axis onto `axis`. Returns `None` for a zero axis.
    pub fn frame_for_axis(axis: &Vector3<f64>) -> Option<nalgebra::Rotation3<f64>> {
        let n = axis.norm();
        if !(n > 0.0) || !n.is_finite() {
            return None;
        }
        let a = axis / n;
        Some(
            nalgebra::Rotation3::rotation_between(&Vector3::x(), &a)
                // Anti-parallel: half a turn about z keeps y and z in the body's y–z plane.
                .unwrap_or_else(|| {
                    nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
                }),
        )
    }
}

/// For each spec, the tip load its `clamped-mass` shapes are built for: the beam's own
/// `tip_mass` / `tip_inertia` where given, else the bodies outboard of it lumped at its tip: their
/// mass, and their rotary inertia about each bending rotation axis through the tip as the joints
/// between them and the tip turn ([`turned_about`]: averaged over each revolute joint's angle,
/// and without the inertia about the axis of a joint with a rigid drive, which passes no moment
/// about its axis but the applied torque). Zero for rigid links.
///
/// The zero configuration alone is often the least representative one: an arm stretched along a
/// bending rotation axis has almost no inertia about it there (the paper robot's link 1 carries
/// 5 kg·m² about the arm's own axis and 32 000 kg·m² once the arm swings down, 16 000 on
/// average), and the shapes built for the small value converge slowly in the other
/// configurations (issue 11: the fall, 35 % with 3 modes per direction, 0.7 % with the average).
fn outboard_tip_loads(specs: &[BodySpec]) -> Vec<super::TipLoad> {
    let n = specs.len();
    // The subtree of every body in its own frame, its joints turned (inward pass; specs are in
    // topological order, body index = spec index + 1).
    let mut subtree: Vec<RigidInertia> = specs.iter().map(|s| s.inertia).collect();
    // Each subtree as its parent sees it: in the parent's frame, its own joint turned too.
    let mut seen: Vec<RigidInertia> = vec![RigidInertia::zero(); n];
    for k in (0..n).rev() {
        let joint = &specs[k].joint;
        let turned = match joint.kind {
            JointKind::Revolute | JointKind::Continuous => turned_about(
                &subtree[k],
                &joint.axis.into_inner(),
                !joint.drive.is_flexible(),
            ),
            JointKind::Prismatic | JointKind::Fixed => subtree[k],
        };
        seen[k] = turned.transformed(&joint.origin);
        let parent = specs[k].parent;
        // (an invalid parent index is reported by `build`, not here)
        if parent >= 1 && parent - 1 < k {
            subtree[parent - 1] = subtree[parent - 1].combined(&seen[k]);
        }
    }
    let mut loads = vec![super::TipLoad::default(); n];
    for (i, spec) in specs.iter().enumerate() {
        let Some(beam) = &spec.beam else { continue };
        let lumped = (i + 1..n)
            .filter(|&k| specs[k].parent == i + 1)
            .fold(RigidInertia::zero(), |acc, k| acc.combined(&seen[k]));
        let r = beam.rotation.matrix();
        let (axis, dy, dz) = (r.column(0), r.column(1), r.column(2));
        let tip = beam.origin + axis * beam.length;
        let about = |n: Vector3<f64>| {
            let d = lumped.com - tip;
            let i_tip = lumped.inertia_com
                + lumped.mass * (Matrix3::identity() * d.dot(&d) - d * d.transpose());
            n.dot(&(i_tip * n))
        };
        loads[i] = super::TipLoad {
            mass: beam.tip_mass.unwrap_or(lumped.mass),
            // y modes rotate about a × d_y = d_z, z modes about a × d_z = −d_y.
            inertia: [
                beam.tip_inertia.unwrap_or_else(|| about(dz.into_owned())),
                beam.tip_inertia.unwrap_or_else(|| about(dy.into_owned())),
            ],
        };
    }
    loads
}

/// The inertia `x` (given in a joint's child frame, whose origin is on the joint axis) as the
/// joint turns about the unit axis `s`, averaged over the angle: with `P = s sᵀ` and
/// `P⊥ = 1 − P`, the first moment becomes `P h` and the inertia about the origin
/// `P I P + ½ tr(P⊥ I P⊥) P⊥` (exact for a full turn; the average of a rotated 2 × 2 block is half
/// its trace). With `free` (a joint with a rigid drive) the inertia about the axis is dropped as
/// well (the joint passes no moment about its axis), leaving `½ tr(P⊥ I P⊥) P⊥`. Mass unchanged.
fn turned_about(x: &RigidInertia, s: &Vector3<f64>, free: bool) -> RigidInertia {
    let m = x.mass;
    let io = x.inertia_origin();
    let p = s * s.transpose();
    let pp = Matrix3::identity() - p;
    let half = 0.5 * (pp * io * pp).trace();
    let io_avg = if free {
        pp * half
    } else {
        p * io * p + pp * half
    };
    let com = if m > 0.0 { p * x.com } else { Vector3::zeros() };
    RigidInertia {
        mass: m,
        com,
        inertia_com: io_avg - m * (Matrix3::identity() * com.dot(&com) - com * com.transpose()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Joint, ModeShape};

    /// A body whose parent index is not an earlier body is an error, also when a clamped-mass
    /// link would look for its outboard bodies through it (no out-of-range lookup).
    #[test]
    fn bad_parent_is_an_error_not_a_panic() {
        let mut b = ModelBuilder::new("bad");
        b.root("base", RigidInertia::zero());
        let beam = Beam {
            mode_shape: ModeShape::ClampedMass,
            ..Beam::along_x(1.0, 10.0, 1.0, 1, 0)
        };
        let rod = RigidInertia {
            mass: 1.0,
            com: Vector3::new(0.5, 0.0, 0.0),
            inertia_com: nalgebra::Matrix3::from_diagonal(&Vector3::new(1e-3, 0.1, 0.1)),
        };
        b.add_body(
            BodySpec::new(
                "link",
                0,
                Joint::revolute("j1", Isometry3::identity(), Vector3::z()),
                rod,
            )
            .with_beam(beam),
        );
        b.add_body(BodySpec::new(
            "orphan",
            7,
            Joint::revolute("j2", Isometry3::identity(), Vector3::z()),
            rod,
        ));
        assert!(matches!(b.build(), Err(ModelError::BadParent { .. })));
    }

    /// The tip load of a link along x carrying a rod (mass m, length l along x) on a revolute joint
    /// about z at its tip: about y (the z modes' rotation axis) the rod's inertia averaged over the
    /// joint angle, ½(I_xx + I_yy) = m l²/6; about z, m l²/3 through a flexible joint (its spring
    /// passes the moment) and 0 through a rigid-drive joint (no moment about its axis).
    #[test]
    fn tip_inertia_is_averaged_over_the_joint_and_free_about_a_rigid_drive_axis() {
        let (m, l) = (2.0, 0.6);
        for flexible in [false, true] {
            let mut b = ModelBuilder::new("tip");
            b.root("base", RigidInertia::zero());
            let beam = Beam {
                mode_shape: ModeShape::ClampedMass,
                ..Beam::along_x(1.0, 10.0, 1.0, 1, 1)
            };
            let link = RigidInertia {
                mass: 1.0,
                com: Vector3::new(0.5, 0.0, 0.0),
                inertia_com: Matrix3::from_diagonal(&Vector3::new(1e-4, 0.09, 0.09)),
            };
            b.add_body(
                BodySpec::new(
                    "link",
                    0,
                    Joint::revolute("j1", Isometry3::identity(), Vector3::z()),
                    link,
                )
                .with_beam(beam),
            );
            let rod = RigidInertia {
                mass: m,
                com: Vector3::new(l / 2.0, 0.0, 0.0),
                inertia_com: Matrix3::from_diagonal(&Vector3::new(
                    0.0,
                    m * l * l / 12.0,
                    m * l * l / 12.0,
                )),
            };
            let mut j2 = Joint::revolute("j2", Isometry3::translation(1.0, 0.0, 0.0), Vector3::z());
            if flexible {
                j2.drive.stiffness = Some(1e4);
            }
            b.add_body(BodySpec::new("rod", 1, j2, rod));
            let model = b.build().unwrap();
            let tip = model.bodies[1].modes.as_ref().unwrap().tip;
            assert!((tip.mass - m).abs() < 1e-12);
            // [about z (y modes), about y (z modes)]
            let about_z = if flexible { m * l * l / 3.0 } else { 0.0 };
            assert!(
                (tip.inertia[0] - about_z).abs() < 1e-12,
                "{flexible}: {:?}",
                tip.inertia
            );
            assert!(
                (tip.inertia[1] - m * l * l / 6.0).abs() < 1e-12,
                "{flexible}: {:?}",
                tip.inertia
            );
        }
    }
}
