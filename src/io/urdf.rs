//! The position-keeping URDF reader: every element flexkane uses is read from a roxmltree
//! document, so each problem can name its line, column and element, and all problems of a file
//! are reported at once. urdf-rs parses the same text once more, for the collision and visual
//! elements of the [`GeometryModel`](crate::model::GeometryModel) (`io::geometry`).

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Translation3, UnitQuaternion, Vector3};
use roxmltree::{Document, Node};

use super::diagnostic::{did_you_mean, Loc, Sink};
use super::flex::{set_joint_key, set_link_key, JointFlex, LinkFlex, Located, Raw};
use crate::model::{JointLimits, Mimic, RigidInertia};

/// Joint type as written.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum XKind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
}

/// A `<link>`.
#[derive(Clone, Debug)]
pub(crate) struct XLink {
    pub name: String,
    pub loc: Loc,
    /// Inertia in the link frame.
    pub inertia: RigidInertia,
    pub flex: Option<LinkFlex>,
    pub flex_loc: Option<Loc>,
    /// Mesh URIs with the place of their `<mesh>` element.
    pub meshes: Vec<(String, Loc)>,
}

/// A `<joint>`.
#[derive(Clone, Debug)]
pub(crate) struct XJoint {
    pub name: String,
    pub loc: Loc,
    /// `None`: unsupported or unreadable type (already reported).
    pub kind: Option<XKind>,
    pub parent: Option<Located<String>>,
    pub child: Option<Located<String>>,
    pub origin: Isometry3<f64>,
    /// As written (not normalized); `None` when zero or unreadable (already reported).
    pub axis: Option<Vector3<f64>>,
    pub limits: JointLimits,
    pub damping: f64,
    pub friction: f64,
    pub mimic: Option<Located<Mimic>>,
    pub flex: Option<JointFlex>,
    pub flex_loc: Option<Loc>,
}

/// A simple `<transmission>`: one joint and its reduction.
#[derive(Clone, Debug)]
pub(crate) struct XTransmission {
    pub joint: Located<String>,
    pub reduction: Located<f64>,
}

/// Everything read from a URDF file.
#[derive(Clone, Debug, Default)]
pub(crate) struct XRobot {
    pub name: String,
    pub loc: Loc,
    pub links: Vec<XLink>,
    pub joints: Vec<XJoint>,
    pub transmissions: Vec<XTransmission>,
    /// Robot-level `<flexibility gravity=".." geometric_stiffening=".."/>`.
    pub gravity: Option<Located<Vector3<f64>>>,
    pub geometric_stiffening: Option<Located<bool>>,
    /// Robot-level `<flexibility kinematics=".."/>`.
    pub kinematics: Option<Located<crate::model::BeamKinematics>>,
}

struct Reader<'a, 'input> {
    doc: &'a Document<'input>,
    lines: LineIndex<'input>,
    file: &'a Path,
    sink: &'a mut Sink,
    /// URDF version ≥ 1.2 (missing limits mean "no limit").
    v12: bool,
}

impl<'a, 'input> Reader<'a, 'input> {
    fn loc(&self, node: Node, element: &str) -> Loc {
        let (row, col) = self.lines.pos(node.range().start);
        Loc::new(self.file, row, col, element)
    }

    fn attr_loc(&self, node: Node, attr: &str, element: &str) -> Loc {
        match node.attributes().find(|a| a.name() == attr) {
            Some(a) => {
                let (row, col) = self.lines.pos(a.range().start);
                Loc::new(self.file, row, col, element)
            }
            None => self.loc(node, element),
        }
    }

    /// A number attribute. `Err(())` when present but invalid (reported); `Ok(None)` when absent.
    fn num(
        &mut self,
        node: Node,
        attr: &str,
        element: &str,
        allow_inf: bool,
    ) -> Result<Option<f64>, ()> {
        let Some(s) = node.attribute(attr) else {
            return Ok(None);
        };
        match s.trim().parse::<f64>() {
            Ok(v) if v.is_finite() || (allow_inf && !v.is_nan()) => Ok(Some(v)),
            Ok(v) => {
                let l = self.attr_loc(node, attr, element);
                self.sink
                    .error(&l, format!("{attr} must be a finite number, got {v}"));
                Err(())
            }
            Err(_) => {
                let l = self.attr_loc(node, attr, element);
                self.sink
                    .error(&l, format!("{attr} must be a number, got \"{s}\""));
                Err(())
            }
        }
    }

    /// A required number attribute (reported when missing).
    fn req_num(&mut self, node: Node, attr: &str, element: &str, what: &str) -> Option<f64> {
        match self.num(node, attr, element, false) {
            Ok(Some(v)) => Some(v),
            Ok(None) => {
                let l = self.loc(node, element);
                self.sink.error(
                    &l,
                    format!(
                        "<{}> needs a {attr} attribute ({what})",
                        node.tag_name().name()
                    ),
                );
                None
            }
            Err(()) => None,
        }
    }

    /// A three-number attribute like `xyz="0 0 1"`.
    fn vec3(&mut self, node: Node, attr: &str, element: &str) -> Result<Option<Vector3<f64>>, ()> {
        let Some(s) = node.attribute(attr) else {
            return Ok(None);
        };
        let parts: Vec<&str> = s.split_whitespace().collect();
        let vals: Option<Vec<f64>> = parts.iter().map(|p| p.parse::<f64>().ok()).collect();
        match vals {
            Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => {
                Ok(Some(Vector3::new(v[0], v[1], v[2])))
            }
            _ => {
                let l = self.attr_loc(node, attr, element);
                self.sink.error(
                    &l,
                    format!("{attr} must be three finite numbers \"x y z\", got \"{s}\""),
                );
                Err(())
            }
        }
    }

    /// `<origin xyz rpy>` child of `node` (identity when absent).
    fn origin(&mut self, node: Node, element: &str) -> Isometry3<f64> {
        let Some(o) = child(node, "origin") else {
            return Isometry3::identity();
        };
        let el = format!("{element} <origin>");
        let xyz = self.vec3(o, "xyz", &el).ok().flatten().unwrap_or_default();
        let rpy = self.vec3(o, "rpy", &el).ok().flatten().unwrap_or_default();
        // URDF 1.1: `quat_xyzw` instead of `rpy` (ignored by older versions, as urdfdom does).
        if let (Some(q), true) = (o.attribute("quat_xyzw"), self.v11()) {
            let l = self.attr_loc(o, "quat_xyzw", &el);
            if o.attribute("rpy").is_some() {
                self.sink
                    .error(&l, "both rpy and quat_xyzw given: expected one of them");
                return pose(xyz, rpy);
            }
            let v: Option<Vec<f64>> = q
                .split_whitespace()
                .map(|p| p.parse::<f64>().ok().filter(|x| x.is_finite()))
                .collect();
            match v.filter(|v| v.len() == 4) {
                Some(v) => {
                    let quat = nalgebra::Quaternion::new(v[3], v[0], v[1], v[2]);
                    if quat.norm() > 0.0 {
                        return Isometry3::from_parts(
                            Translation3::from(xyz),
                            UnitQuaternion::from_quaternion(quat),
                        );
                    }
                    self.sink.error(
                        &l,
                        "quat_xyzw is zero: expected a non-zero quaternion \"x y z w\"",
                    );
                }
                None => self.sink.error(
                    &l,
                    format!("quat_xyzw must be four finite numbers \"x y z w\", got \"{q}\""),
                ),
            }
        }
        pose(xyz, rpy)
    }

    fn v11(&self) -> bool {
        self.doc
            .root_element()
            .attribute("version")
            .and_then(|v| {
                v.trim()
                    .split_once('.')
                    .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
            })
            .is_some_and(|(a, b)| (a, b) >= (1, 1))
    }

    fn name(&mut self, node: Node, what: &str) -> Option<String> {
        match node.attribute("name") {
            Some(n) if !n.trim().is_empty() => Some(n.to_string()),
            _ => {
                let l = self.loc(node, &format!("<{what}>"));
                self.sink
                    .error(&l, format!("<{what}> needs a non-empty name attribute"));
                None
            }
        }
    }

    fn link(&mut self, node: Node) -> Option<XLink> {
        let name = self.name(node, "link")?;
        let el = format!("link \"{name}\"");
        let loc = self.loc(node, &el);
        let mut inertia = RigidInertia::zero();
        let inertials: Vec<Node> = children(node, "inertial").collect();
        if inertials.len() > 1 {
            let l = self.loc(inertials[1], &format!("{el} <inertial>"));
            self.sink.error(&l, "a link has at most one <inertial>");
        }
        if let Some(inode) = inertials.first().copied() {
            inertia = self
                .inertial(inode, &format!("{el} <inertial>"))
                .unwrap_or(inertia);
        }
        let mut meshes = Vec::new();
        for tag in ["visual", "collision"] {
            for v in children(node, tag) {
                let vel = format!("{el} <{tag}>");
                self.single(v, &["origin", "geometry", "material"], &vel);
                self.origin(v, &vel);
                let Some(g) = child(v, "geometry") else {
                    let l = self.loc(v, &vel);
                    self.sink.error(&l, format!("<{tag}> needs a <geometry>"));
                    continue;
                };
                let Some(shape) = g.children().find(|c| c.is_element()) else {
                    let l = self.loc(g, &vel);
                    self.sink.error(
                        &l,
                        "<geometry> needs one of <box>, <cylinder>, <capsule>, <sphere>, <mesh>",
                    );
                    continue;
                };
                let sel = format!("{vel} <{}>", shape.tag_name().name());
                match shape.tag_name().name() {
                    "box" => {
                        if self.vec3(shape, "size", &sel) == Ok(None) {
                            let l = self.loc(shape, &sel);
                            self.sink
                                .error(&l, "<box> needs a size attribute \"x y z\" [m]");
                        }
                    }
                    "cylinder" | "capsule" => {
                        self.req_num(shape, "radius", &sel, "[m]");
                        self.req_num(shape, "length", &sel, "[m]");
                    }
                    "sphere" => {
                        self.req_num(shape, "radius", &sel, "[m]");
                    }
                    "mesh" => {
                        let _ = self.vec3(shape, "scale", &sel);
                        match shape.attribute("filename") {
                            Some(f) => meshes.push((f.to_string(), self.loc(shape, &sel))),
                            None => {
                                let l = self.loc(shape, &sel);
                                self.sink.error(&l, "<mesh> needs a filename attribute");
                            }
                        }
                    }
                    other => {
                        let l = self.loc(shape, &sel);
                        self.sink.error(
                            &l,
                            format!("unknown geometry <{other}>: expected <box>, <cylinder>, <capsule>, <sphere> or <mesh>"),
                        );
                    }
                }
                if let Some(m) = child(v, "material") {
                    if m.attribute("name").is_none() {
                        let l = self.loc(m, &format!("{vel} <material>"));
                        self.sink.error(&l, "<material> needs a name attribute");
                    }
                }
            }
        }
        let (flex, flex_loc) = match self.flex_element(node, &el) {
            Some((n, l)) => {
                let mut f = LinkFlex::default();
                for a in n.attributes() {
                    let kl = self.attr_key_loc(a, &format!("{el} <flexibility {}>", a.name()));
                    set_link_key(
                        &mut f,
                        a.name(),
                        Raw::Attr(a.value()),
                        &kl,
                        &|_| kl.clone(),
                        self.sink,
                    );
                }
                (Some(f), Some(l))
            }
            None => (None, None),
        };
        Some(XLink {
            name,
            loc,
            inertia,
            flex,
            flex_loc,
            meshes,
        })
    }

    /// Report a second occurrence of an element URDF allows once (`<origin>`, `<mass>`, …).
    fn single(&mut self, node: Node, tags: &[&str], el: &str) {
        for tag in tags {
            if let Some(second) = children(node, tag).nth(1) {
                let l = self.loc(second, &format!("{el} <{tag}>"));
                self.sink.error(
                    &l,
                    format!("<{tag}> appears more than once: expected at most one"),
                );
            }
        }
    }

    fn attr_key_loc(&self, a: roxmltree::Attribute, element: &str) -> Loc {
        let (row, col) = self.lines.pos(a.range().start);
        Loc::new(self.file, row, col, element)
    }

    fn flex_element<'n, 'i>(
        &mut self,
        node: Node<'n, 'i>,
        el: &str,
    ) -> Option<(Node<'n, 'i>, Loc)> {
        let all: Vec<Node> = children(node, "flexibility").collect();
        if all.len() > 1 {
            let l = self.loc(all[1], &format!("{el} <flexibility>"));
            self.sink
                .error(&l, "at most one <flexibility> element per joint or link");
        }
        all.first()
            .map(|n| (*n, self.loc(*n, &format!("{el} <flexibility>"))))
    }

    fn inertial(&mut self, node: Node, el: &str) -> Option<RigidInertia> {
        self.single(node, &["origin", "mass", "inertia"], el);
        let frame = self.origin(node, el);
        let mass_node = child(node, "mass");
        let inertia_node = child(node, "inertia");
        let mass = match mass_node {
            Some(m) => self.req_num(m, "value", &format!("{el} <mass>"), "[kg]"),
            None => {
                let l = self.loc(node, el);
                self.sink
                    .error(&l, "<inertial> needs a <mass value=\"..\"/> [kg]");
                None
            }
        };
        let Some(inode) = inertia_node else {
            let l = self.loc(node, el);
            self.sink.error(
                &l,
                "<inertial> needs an <inertia ixx ixy ixz iyy iyz izz/> [kg·m²]",
            );
            return None;
        };
        let iel = format!("{el} <inertia>");
        let mut v = [0.0; 6];
        let mut ok = true;
        for (i, k) in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]
            .iter()
            .enumerate()
        {
            match self.req_num(inode, k, &iel, "[kg·m²]") {
                Some(x) => v[i] = x,
                None => ok = false,
            }
        }
        let mass = mass?;
        if mass < 0.0 {
            let l = self.attr_loc(mass_node?, "value", &format!("{el} <mass>"));
            self.sink
                .error(&l, format!("mass must be non-negative [kg], got {mass}"));
            return None;
        }
        if !ok {
            return None;
        }
        let i = Matrix3::new(v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5]);
        if let Err(msg) = check_inertia(&i) {
            let l = self.loc(inode, &iel);
            self.sink.error(&l, msg);
            return None;
        }
        let r = frame.rotation.to_rotation_matrix();
        Some(RigidInertia {
            mass,
            com: frame.translation.vector,
            inertia_com: r.matrix() * i * r.matrix().transpose(),
        })
    }

    fn joint(&mut self, node: Node) -> Option<XJoint> {
        let name = self.name(node, "joint")?;
        let el = format!("joint \"{name}\"");
        let loc = self.loc(node, &el);
        self.single(
            node,
            &[
                "origin",
                "parent",
                "child",
                "axis",
                "limit",
                "dynamics",
                "mimic",
                "calibration",
                "safety_controller",
            ],
            &el,
        );
        let kind = self.joint_kind(node, &el, &loc);
        let parent = self.joint_link(node, "parent", &el, &loc);
        let child_link = self.joint_link(node, "child", &el, &loc);
        let origin = self.origin(node, &el);
        let axis = self.joint_axis(node, &el, kind.as_ref());
        let limits = self.joint_limits(node, &el, kind.as_ref());
        let (damping, friction) = self.joint_dynamics(node, &el);
        let mimic = self.joint_mimic(node, &el);
        let (flex, flex_loc) = self.joint_flex(node, &el);
        Some(XJoint {
            name,
            loc,
            kind,
            parent,
            child: child_link,
            origin,
            axis,
            limits,
            damping,
            friction,
            mimic,
            flex,
            flex_loc,
        })
    }

    /// The joint's `type` attribute; `None` (reported) when missing, unknown or not supported.
    fn joint_kind(&mut self, node: Node, el: &str, loc: &Loc) -> Option<XKind> {
        match node.attribute("type") {
            Some("revolute") => Some(XKind::Revolute),
            Some("continuous") => Some(XKind::Continuous),
            Some("prismatic") => Some(XKind::Prismatic),
            Some("fixed") => Some(XKind::Fixed),
            Some(t @ ("floating" | "planar" | "spherical")) => {
                let l = self.attr_loc(node, "type", el);
                self.sink.error(
                    &l,
                    format!("{t} joints are not supported yet: use revolute, continuous, prismatic or fixed"),
                );
                None
            }
            Some(t) => {
                let l = self.attr_loc(node, "type", el);
                self.sink.error(
                    &l,
                    format!("unknown joint type \"{t}\": expected revolute, continuous, prismatic or fixed"),
                );
                None
            }
            None => {
                self.sink.error(
                    loc,
                    "<joint> needs a type attribute (revolute, continuous, prismatic or fixed)",
                );
                None
            }
        }
    }

    /// The link named by the joint's `<parent link>` or `<child link>` (`tag`), located at its
    /// `link` attribute; `None` (reported) when the element or the attribute is missing.
    fn joint_link(
        &mut self,
        node: Node,
        tag: &str,
        el: &str,
        loc: &Loc,
    ) -> Option<Located<String>> {
        match child(node, tag) {
            Some(n) => match n.attribute("link") {
                Some(l) => Some(Located {
                    value: l.to_string(),
                    loc: self.attr_loc(n, "link", el),
                }),
                None => {
                    let l = self.loc(n, el);
                    self.sink
                        .error(&l, format!("<{tag}> needs a link attribute"));
                    None
                }
            },
            None => {
                self.sink
                    .error(loc, format!("<joint> needs a <{tag} link=\"..\"/>"));
                None
            }
        }
    }

    /// The joint axis as written in `<axis xyz>` (joint frame, not normalized; x when there is
    /// no `<axis>`); `None` when unreadable or zero (a zero axis is reported unless the joint is
    /// fixed).
    fn joint_axis(&mut self, node: Node, el: &str, kind: Option<&XKind>) -> Option<Vector3<f64>> {
        let Some(a) = child(node, "axis") else {
            return Some(Vector3::x());
        };
        let ael = format!("{el} <axis>");
        match self.vec3(a, "xyz", &ael) {
            Ok(Some(v)) if v.norm() > 0.0 => Some(v),
            Ok(Some(_)) => {
                if kind.is_some_and(|k| *k != XKind::Fixed) {
                    let l = self.attr_loc(a, "xyz", &ael);
                    self.sink.error(&l, "the axis is zero: expected a non-zero direction \"x y z\" (it is normalized)");
                }
                None
            }
            Ok(None) => {
                let l = self.loc(a, &ael);
                self.sink.error(&l, "<axis> needs an xyz attribute");
                None
            }
            Err(()) => None,
        }
    }

    /// The joint's `<limit>`: position limits \[rad or m\] (none for a continuous joint; 0 when
    /// missing before URDF 1.2; infinite values mean no limit), effort \[N·m or N\] and velocity
    /// \[rad/s or m/s\]; negative effort or velocity, a missing velocity (before 1.2) and crossed
    /// limits are reported.
    fn joint_limits(&mut self, node: Node, el: &str, kind: Option<&XKind>) -> JointLimits {
        let mut limits = JointLimits::default();
        let Some(l) = child(node, "limit") else {
            return limits;
        };
        let lel = format!("{el} <limit>");
        let default = if self.v12 { None } else { Some(0.0) };
        let lower = self.num(l, "lower", &lel, true).ok().flatten();
        let upper = self.num(l, "upper", &lel, true).ok().flatten();
        let effort = self.num(l, "effort", &lel, true).ok().flatten();
        let velocity = self.num(l, "velocity", &lel, true).ok().flatten();
        for (n, v) in [("effort", effort), ("velocity", velocity)] {
            if v.is_some_and(|v| v < 0.0) {
                let ll = self.attr_loc(l, n, &lel);
                self.sink.error(
                    &ll,
                    format!("{n} must be non-negative, got {}", v.unwrap_or_default()),
                );
            }
        }
        if !self.v12 && l.attribute("velocity").is_none() {
            let ll = self.loc(l, &lel);
            self.sink
                .error(&ll, "<limit> needs a velocity attribute [rad/s or m/s]");
        }
        let continuous = kind == Some(&XKind::Continuous);
        limits.lower = lower.or(default).filter(|v| v.is_finite());
        limits.upper = upper.or(default).filter(|v| v.is_finite());
        if let (Some(lo), Some(hi)) = (limits.lower, limits.upper) {
            if hi < lo && !continuous {
                let ll = self.loc(l, &lel);
                self.sink
                    .error(&ll, format!("upper limit {hi} is below lower limit {lo}"));
            }
        }
        limits.effort = effort.filter(|v| v.is_finite());
        limits.velocity = velocity.filter(|v| v.is_finite());
        if continuous {
            limits.lower = None;
            limits.upper = None;
        }
        limits
    }

    /// The joint's `<dynamics>`: viscous damping \[N·m·s/rad or N·s/m\] and friction \[N·m or
    /// N\], 0 when not given; negative values are reported (and read as 0).
    fn joint_dynamics(&mut self, node: Node, el: &str) -> (f64, f64) {
        let (mut damping, mut friction) = (0.0, 0.0);
        if let Some(d) = child(node, "dynamics") {
            let del = format!("{el} <dynamics>");
            for (attr, slot) in [("damping", &mut damping), ("friction", &mut friction)] {
                if let Ok(Some(v)) = self.num(d, attr, &del, false) {
                    if v < 0.0 {
                        let l = self.attr_loc(d, attr, &del);
                        self.sink
                            .error(&l, format!("{attr} must be non-negative, got {v}"));
                    } else {
                        *slot = v;
                    }
                }
            }
        }
        (damping, friction)
    }

    /// The joint's `<mimic joint multiplier offset>` (multiplier 1 and offset 0 by default),
    /// located at the element; `None` when absent, or (reported) without a joint attribute.
    fn joint_mimic(&mut self, node: Node, el: &str) -> Option<Located<Mimic>> {
        let m = child(node, "mimic")?;
        let mel = format!("{el} <mimic>");
        let mloc = self.loc(m, &mel);
        let multiplier = self
            .num(m, "multiplier", &mel, false)
            .ok()
            .flatten()
            .unwrap_or(1.0);
        let offset = self
            .num(m, "offset", &mel, false)
            .ok()
            .flatten()
            .unwrap_or(0.0);
        match m.attribute("joint") {
            Some(j) => Some(Located {
                value: Mimic {
                    joint: j.to_string(),
                    multiplier,
                    offset,
                },
                loc: mloc,
            }),
            None => {
                self.sink.error(&mloc, "<mimic> needs a joint attribute");
                None
            }
        }
    }

    /// The joint's inline `<flexibility .../>` (its attributes as flexibility keys) and the
    /// element's location; `(None, None)` without one.
    fn joint_flex(&mut self, node: Node, el: &str) -> (Option<JointFlex>, Option<Loc>) {
        match self.flex_element(node, el) {
            Some((n, l)) => {
                let mut f = JointFlex::default();
                for a in n.attributes() {
                    let kl = self.attr_key_loc(a, &format!("{el} <flexibility {}>", a.name()));
                    set_joint_key(&mut f, a.name(), Raw::Attr(a.value()), &kl, self.sink);
                }
                (Some(f), Some(l))
            }
            None => (None, None),
        }
    }

    fn transmission(&mut self, node: Node) -> Option<XTransmission> {
        let tname = node.attribute("name").unwrap_or("");
        let el = format!("transmission \"{tname}\"");
        let joints: Vec<Node> = children(node, "joint").collect();
        let mut reductions: Vec<Node> = children(node, "mechanicalReduction").collect();
        for a in children(node, "actuator") {
            reductions.extend(children(a, "mechanicalReduction"));
        }
        for j in &joints {
            reductions.extend(children(*j, "mechanicalReduction"));
        }
        let r = *reductions.first()?;
        let rel = format!("{el} <mechanicalReduction>");
        let rloc = self.loc(r, &rel);
        let text = r.text().unwrap_or("").trim();
        let value = match text.parse::<f64>() {
            Ok(v) if v != 0.0 && v.is_finite() => v,
            Ok(v) => {
                self.sink.error(
                    &rloc,
                    format!("the gear ratio must be non-zero and finite, got {v}"),
                );
                return None;
            }
            Err(_) => {
                self.sink
                    .error(&rloc, format!("expected a number, got \"{text}\""));
                return None;
            }
        };
        if joints.len() != 1 {
            let l = self.loc(node, &el);
            self.sink.warn(
                &l,
                format!("a transmission with {} joints is not a simple gear: its mechanicalReduction is ignored", joints.len()),
            );
            return None;
        }
        let j = joints[0];
        let jname = j.attribute("name")?;
        Some(XTransmission {
            joint: Located {
                value: jname.to_string(),
                loc: self.attr_loc(j, "name", &el),
            },
            reduction: Located { value, loc: rloc },
        })
    }
}

/// Line starts of a text, for byte offset → (line, column) in O(log n) (roxmltree's own
/// `text_pos_at` scans from the start, quadratic over a file's elements).
struct LineIndex<'t> {
    text: &'t str,
    starts: Vec<usize>,
}

impl<'t> LineIndex<'t> {
    fn new(text: &'t str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        LineIndex { text, starts }
    }

    /// 1-based line and column (in characters) of a byte offset.
    fn pos(&self, offset: usize) -> (usize, usize) {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.starts.partition_point(|&s| s <= offset).max(1);
        let start = self.starts[line - 1];
        (line, self.text[start..offset].chars().count() + 1)
    }
}

fn child<'a, 'input>(node: Node<'a, 'input>, tag: &str) -> Option<Node<'a, 'input>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == tag)
}

fn children<'a, 'input: 'a>(
    node: Node<'a, 'input>,
    tag: &'a str,
) -> impl Iterator<Item = Node<'a, 'input>> + 'a {
    node.children()
        .filter(move |c| c.is_element() && c.tag_name().name() == tag)
}

/// URDF pose: translation `xyz`, rotation `Rz(yaw)·Ry(pitch)·Rx(roll)`.
pub(crate) fn pose(xyz: Vector3<f64>, rpy: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(xyz),
        UnitQuaternion::from_euler_angles(rpy.x, rpy.y, rpy.z),
    )
}

/// An inertia tensor must be symmetric positive semi-definite and its principal moments must
/// satisfy the triangle inequality (`A + B ≥ C`), within rounding of the printed values.
pub(crate) fn check_inertia(i: &Matrix3<f64>) -> Result<(), String> {
    let scale = i.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if scale == 0.0 {
        return Ok(());
    }
    let tol = 1e-6 * scale;
    let eig = SymmetricEigen::new(*i).eigenvalues;
    let mut e = [eig[0], eig[1], eig[2]];
    e.sort_by(f64::total_cmp);
    if e[0] < -tol {
        return Err(format!(
            "the inertia tensor is not positive semi-definite (principal moments {:.6e}, {:.6e}, {:.6e} kg·m²): expected all ≥ 0",
            e[0], e[1], e[2]
        ));
    }
    if e[0] + e[1] < e[2] - tol {
        return Err(format!(
            "the principal moments {:.6e}, {:.6e}, {:.6e} kg·m² violate the triangle inequality (A + B ≥ C): no rigid body has this inertia",
            e[0], e[1], e[2]
        ));
    }
    Ok(())
}

/// Where a malformed document went wrong, in words: the tag left without its closing `>`, or the
/// innermost element still open at the error (its name and `name` attribute, and where it
/// opened). Scans the text up to the error position (1-based `row`, `col` in characters);
/// empty when nothing useful is found.
fn xml_context(text: &str, row: usize, col: usize) -> String {
    let Some(line_start) = text
        .split_inclusive('\n')
        .take(row.saturating_sub(1))
        .map(str::len)
        .try_fold(0usize, |a, l| Some(a + l))
    else {
        return String::new();
    };
    let end = text[line_start..]
        .char_indices()
        .nth(col.saturating_sub(1))
        .map_or(text.len(), |(i, _)| line_start + i);
    let pos = |offset: usize| {
        let before = &text[..offset];
        let line = before.matches('\n').count() + 1;
        let col = before[before.rfind('\n').map_or(0, |i| i + 1)..]
            .chars()
            .count()
            + 1;
        (line, col)
    };
    let bytes = text.as_bytes();
    // (name, `name` attribute, offset of '<')
    let mut open: Vec<(String, Option<String>, usize)> = Vec::new();
    let mut i = 0;
    while i < end {
        if bytes[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &text[i..];
        let skip_to = |close: &str| rest.find(close).map(|k| i + k + close.len());
        let next = if rest.starts_with("<!--") {
            skip_to("-->")
        } else if rest.starts_with("<![CDATA[") {
            skip_to("]]>")
        } else if rest.starts_with("<?") {
            skip_to("?>")
        } else if rest.starts_with("<!") {
            skip_to(">")
        } else {
            // A tag: find its '>' outside quotes.
            let mut quote = None;
            let mut close = None;
            for (k, c) in rest.char_indices().skip(1) {
                match (quote, c) {
                    (Some(q), c) if c == q => quote = None,
                    (Some(_), _) => {}
                    (None, '"' | '\'') => quote = Some(c),
                    (None, '>') => {
                        close = Some(k);
                        break;
                    }
                    (None, '<') => break,
                    _ => {}
                }
            }
            match close {
                Some(k) if i + k < end => {
                    let tag = &rest[1..k];
                    if let Some(name) = tag.strip_prefix('/') {
                        let name = name.trim();
                        if let Some(p) = open.iter().rposition(|(n, _, _)| n == name) {
                            open.truncate(p);
                        }
                    } else if !tag.ends_with('/') {
                        let name: String = tag
                            .chars()
                            .take_while(|c| !c.is_whitespace() && *c != '/')
                            .collect();
                        let attr = tag.find("name=").and_then(|a| {
                            let v = &tag[a + 5..];
                            let q = v.chars().next().filter(|q| matches!(q, '"' | '\''))?;
                            let v = &v[1..];
                            Some(v[..v.find(q)?].chars().take(60).collect::<String>())
                        });
                        open.push((name, attr, i));
                    }
                    Some(i + k + 1)
                }
                _ => {
                    let (l, c) = pos(i);
                    let head: String = std::iter::once('<')
                        .chain(
                            rest[1..]
                                .chars()
                                .take_while(|c| !c.is_whitespace() && !matches!(c, '<' | '>')),
                        )
                        .take(40)
                        .collect();
                    return format!(" (the tag `{head}` at {l}:{c} has no closing '>')");
                }
            }
        };
        match next {
            Some(n) => i = n,
            None => break,
        }
    }
    match open.last() {
        Some((name, attr, at)) => {
            let (l, c) = pos(*at);
            let named = attr
                .as_ref()
                .map_or(String::new(), |a| format!(" name=\"{a}\""));
            format!(" (inside <{name}{named}> opened at {l}:{c})")
        }
        None => String::new(),
    }
}

/// Read a URDF document. Returns `None` when the XML itself is malformed (reported).
pub(crate) fn read(text: &str, file: &Path, sink: &mut Sink) -> Option<XRobot> {
    let opts = roxmltree::ParsingOptions {
        allow_dtd: true,
        nodes_limit: 10_000_000,
        ..Default::default()
    };
    let doc = match Document::parse_with_options(text, opts) {
        Ok(d) => d,
        Err(e) => {
            let p = e.pos();
            let mut msg = e.to_string();
            if let Some(i) = msg.rfind(" at ") {
                if msg[i + 4..].chars().all(|c| c.is_ascii_digit() || c == ':') {
                    msg.truncate(i);
                }
            }
            let context = xml_context(text, p.row as usize, p.col as usize);
            sink.error(
                &Loc::new(file, p.row as usize, p.col as usize, "XML"),
                format!("malformed XML: {msg}{context}"),
            );
            return None;
        }
    };
    let root = doc.root_element();
    let v12 = root
        .attribute("version")
        .and_then(|v| {
            v.trim()
                .split_once('.')
                .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
        })
        .is_some_and(|(a, b)| (a, b) >= (1, 2));
    let mut r = Reader {
        lines: LineIndex::new(text),
        doc: &doc,
        file,
        sink,
        v12,
    };
    let rloc = r.loc(root, "robot");
    if root.tag_name().name() != "robot" {
        r.sink.error(
            &rloc,
            format!(
                "the root element is <{}>: expected <robot>",
                root.tag_name().name()
            ),
        );
        return None;
    }
    let mut out = XRobot {
        name: root.attribute("name").unwrap_or("").to_string(),
        loc: rloc,
        ..Default::default()
    };
    for n in root.children().filter(|c| c.is_element()) {
        match n.tag_name().name() {
            "link" => {
                if let Some(l) = r.link(n) {
                    out.links.push(l);
                }
            }
            "joint" => {
                if let Some(j) = r.joint(n) {
                    out.joints.push(j);
                }
            }
            "transmission" => {
                if let Some(t) = r.transmission(n) {
                    out.transmissions.push(t);
                }
            }
            "flexibility" => {
                for a in n.attributes() {
                    let kl = r.attr_key_loc(a, &format!("robot <flexibility {}>", a.name()));
                    match a.name() {
                        "gravity" => match parse_three(a.value()) {
                            Some(g) => out.gravity = Some(Located { value: g, loc: kl }),
                            None => r.sink.error(&kl, format!("expected three finite numbers \"x y z\" [m/s²], got \"{}\"", a.value())),
                        },
                        "geometric_stiffening" => match a.value().trim() {
                            "true" | "1" => out.geometric_stiffening = Some(Located { value: true, loc: kl }),
                            "false" | "0" => out.geometric_stiffening = Some(Located { value: false, loc: kl }),
                            v => r.sink.error(&kl, format!("expected true or false, got \"{v}\"")),
                        },
                        "kinematics" => {
                            out.kinematics = super::flex::kinematics(super::flex::Raw::Attr(a.value()), &kl, r.sink)
                        }
                        k => r.sink.error(
                            &kl,
                            format!(
                                "unknown robot flexibility key \"{k}\"{}; expected gravity, geometric_stiffening or kinematics",
                                did_you_mean(k, ["gravity", "geometric_stiffening", "kinematics"])
                            ),
                        ),
                    }
                }
            }
            _ => {}
        }
    }
    Some(out)
}

fn parse_three(s: &str) -> Option<Vector3<f64>> {
    let v: Vec<f64> = s
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|p| !p.is_empty())
        .map(|p| p.parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect::<Option<Vec<_>>>()?;
    (v.len() == 3).then(|| Vector3::new(v[0], v[1], v[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertia_checks() {
        assert!(check_inertia(&Matrix3::zeros()).is_ok());
        assert!(check_inertia(&Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 2.0))).is_ok());
        assert!(
            check_inertia(&Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 2.1)))
                .unwrap_err()
                .contains("triangle")
        );
        assert!(
            check_inertia(&Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, 1.0)))
                .unwrap_err()
                .contains("semi-definite")
        );
        // Off-diagonal terms: symmetric, eigenvalues 0.5, 1.5, 1 → valid.
        let i = Matrix3::new(1.0, 0.5, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(check_inertia(&i).is_ok());
    }
}
