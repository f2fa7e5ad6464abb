//! From the read URDF and flexibility data to a [`Model`]: tree checks, fixed-joint merging,
//! drives, beams.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Rotation3, Unit, Vector3};

use super::diagnostic::{did_you_mean, Diagnostic, LoadError, Loc, Severity, Sink};
use super::flex::{self, FlexFile, JointFlex, LinkFlex, Located};
use super::urdf::{self, XJoint, XKind, XRobot};
use super::{mesh, LoadedRobot};
use crate::model::{
    Beam, BeamKinematics, BodySpec, Drive, Joint, JointKind, ModeShape, ModelBuilder, RigidInertia,
};

pub(crate) fn load_from_str(
    text: &str,
    file: &Path,
    yaml: Option<(&Path, &str)>,
    package_paths: &[PathBuf],
    require_meshes: bool,
) -> Result<LoadedRobot, LoadError> {
    let mut sink = Sink::default();
    let xr = urdf::read(text, file, &mut sink);
    let ff = yaml.map(|(p, t)| flex::parse_yaml(t, p, &mut sink));
    let mut model = None;
    let mut gravity = None;
    if let Some(xr) = &xr {
        let urdf_dir = file.parent().unwrap_or(Path::new("."));
        let out = build(
            xr,
            ff.as_ref(),
            &mut sink,
            urdf_dir,
            package_paths,
            require_meshes,
        );
        model = out.0;
        gravity = out.1;
    }
    let parsed = if sink.has_errors() {
        None
    } else {
        match urdf_rs::read_from_string(text) {
            Ok(r) => Some(r),
            Err(e) => {
                let mut loc = xr
                    .as_ref()
                    .map(|x| x.loc.clone())
                    .unwrap_or_else(|| Loc::file_only(file, "robot"));
                // RustyXML errors carry "Line: N, Column: M".
                let msg = e.to_string();
                let num_after = |key: &str| {
                    let i = msg.find(key)? + key.len();
                    msg[i..]
                        .split(|c: char| !c.is_ascii_digit())
                        .next()?
                        .parse::<usize>()
                        .ok()
                };
                if let (Some(l), Some(c)) = (num_after("Line: "), num_after("Column: ")) {
                    loc.line = Some(l);
                    loc.column = Some(c);
                    loc.element = "XML".into();
                }
                sink.error(&loc, format!("urdf-rs cannot read the file: {e}"));
                None
            }
        }
    };
    let yaml_file = yaml.map(|(p, _)| p.to_path_buf());
    match (model, parsed) {
        (Some(model), Some(urdf)) if !sink.has_errors() => Ok(LoadedRobot {
            model,
            geometry: super::geometry::geometry_model(&urdf),
            warnings: sorted(sink.diags, file),
            source: file.to_path_buf(),
            flexibility_source: yaml_file,
            gravity_override: gravity,
        }),
        _ => Err(LoadError {
            diagnostics: sorted(sink.diags, file),
        }),
    }
}

/// Errors first, then warnings; the URDF before the YAML; by line and column.
fn sorted(mut d: Vec<Diagnostic>, urdf: &Path) -> Vec<Diagnostic> {
    d.sort_by_key(|x| {
        (
            x.severity != Severity::Error,
            x.file != urdf,
            x.line.unwrap_or(0),
            x.column.unwrap_or(0),
        )
    });
    d
}

struct BodyAcc {
    link: usize,
    parent: usize,
    joint: Option<usize>,
    origin: Isometry3<f64>,
    inertia: RigidInertia,
    links: Vec<(String, Isometry3<f64>)>,
}

enum Visit {
    Link {
        link: usize,
        body: usize,
        pose: Isometry3<f64>,
    },
    Body {
        joint: usize,
        parent: usize,
        origin: Isometry3<f64>,
    },
}

/// Load phases: names → tree → cycles → flexibility overlay → transmissions → joint checks →
/// meshes → bodies (fixed joints merged) → the model. Every phase reports into `sink`, so one
/// load gives the complete list of problems; the model is built only when none is an error.
fn build(
    xr: &XRobot,
    ff: Option<&FlexFile>,
    sink: &mut Sink,
    urdf_dir: &Path,
    package_paths: &[PathBuf],
    require_meshes: bool,
) -> (Option<crate::model::Model>, Option<Vector3<f64>>) {
    let names = Names::index(xr, sink);
    let mut tree = Tree::link(xr, &names, sink);
    report_cycles(xr, &names, &mut tree, sink);
    let flex = Flex::overlay(xr, ff, &names, sink);
    let reduction = transmissions(xr, &names, sink);
    check_joints(xr, &names, &flex, sink);
    check_meshes(xr, urdf_dir, package_paths, require_meshes, sink);
    if !tree.ok
        || tree.roots.len() != 1
        || xr
            .joints
            .iter()
            .any(|j| j.kind.is_none() || j.parent.is_none() || j.child.is_none())
    {
        // Beam checks that need no tree still run, for a complete report.
        for (li, lf) in flex.link.iter().enumerate() {
            if lf.has_beam_data() {
                let _ = beam_for(
                    xr,
                    li,
                    lf,
                    flex.link_loc[li].as_ref(),
                    &tree.children_of,
                    (flex.stiffening, flex.kinematics),
                    sink,
                    &xr.links[li].inertia,
                );
            }
        }
        return (None, flex.gravity);
    }
    let (bodies, merged_via) = collect_bodies(xr, &names, &tree, &flex);
    let parts = Parts {
        names: &names,
        tree: &tree,
        flex: &flex,
        reduction: &reduction,
    };
    let model = assemble_model(xr, &parts, &bodies, &merged_via, sink);
    (model, flex.gravity)
}

/// The link and joint indices by name (the first of duplicates; later ones are errors).
struct Names<'a> {
    link: HashMap<&'a str, usize>,
    joint: HashMap<&'a str, usize>,
}

impl<'a> Names<'a> {
    fn index(xr: &'a XRobot, sink: &mut Sink) -> Self {
        let mut link_ix: HashMap<&str, usize> = HashMap::new();
        for (i, l) in xr.links.iter().enumerate() {
            if let Some(&first) = link_ix.get(l.name.as_str()) {
                sink.error(
                    &l.loc,
                    format!(
                        "duplicate link name (first defined at line {})",
                        xr.links[first].loc.line.unwrap_or(0)
                    ),
                );
            } else {
                link_ix.insert(&l.name, i);
            }
        }
        let mut joint_ix: HashMap<&str, usize> = HashMap::new();
        for (i, j) in xr.joints.iter().enumerate() {
            if let Some(&first) = joint_ix.get(j.name.as_str()) {
                sink.error(
                    &j.loc,
                    format!(
                        "duplicate joint name (first defined at line {})",
                        xr.joints[first].loc.line.unwrap_or(0)
                    ),
                );
            } else {
                joint_ix.insert(&j.name, i);
            }
        }
        Names {
            link: link_ix,
            joint: joint_ix,
        }
    }

    /// The child link of joint `ji` (which must name an existing link).
    fn child_link(&self, xr: &XRobot, ji: usize) -> usize {
        self.link[xr.joints[ji]
            .child
            .as_ref()
            .map_or("", |c| c.value.as_str())]
    }

    /// The parent link of joint `ji` (which must name an existing link).
    fn parent_link(&self, xr: &XRobot, ji: usize) -> usize {
        self.link[xr.joints[ji]
            .parent
            .as_ref()
            .map_or("", |c| c.value.as_str())]
    }
}

/// The kinematic tree: each link's parent joint and child joints, the roots, and whether it is
/// one well-formed tree so far.
struct Tree {
    ok: bool,
    parent_of: Vec<Option<usize>>,
    children_of: Vec<Vec<usize>>,
    roots: Vec<usize>,
}

impl Tree {
    /// Connect the links through the joints (unknown links, self-loops, second parents and
    /// several roots are errors).
    fn link(xr: &XRobot, names: &Names<'_>, sink: &mut Sink) -> Self {
        let mut tree_ok = true;
        let mut parent_of: Vec<Option<usize>> = vec![None; xr.links.len()];
        let mut children_of: Vec<Vec<usize>> = vec![Vec::new(); xr.links.len()];
        for (ji, j) in xr.joints.iter().enumerate() {
            if names.joint.get(j.name.as_str()) != Some(&ji) {
                tree_ok = false;
                continue;
            }
            let mut find = |r: &Option<Located<String>>, what: &str| -> Option<usize> {
                let r = r.as_ref()?;
                match names.link.get(r.value.as_str()) {
                    Some(&i) => Some(i),
                    None => {
                        sink.error(
                            &r.loc,
                            format!(
                                "{what} link \"{}\" does not exist{}",
                                r.value,
                                did_you_mean(&r.value, xr.links.iter().map(|l| l.name.as_str()))
                            ),
                        );
                        None
                    }
                }
            };
            let p = find(&j.parent, "parent");
            let c = find(&j.child, "child");
            let (Some(p), Some(c)) = (p, c) else {
                tree_ok = false;
                continue;
            };
            if p == c {
                sink.error(
                    &j.loc,
                    format!("the joint connects link \"{}\" to itself", xr.links[p].name),
                );
                tree_ok = false;
                continue;
            }
            if let Some(prev) = parent_of[c] {
                let pj = &xr.joints[prev];
                sink.error(
                &j.child.as_ref().map(|c| c.loc.clone()).unwrap_or_else(|| j.loc.clone()),
                format!(
                    "link \"{}\" already has a parent joint (\"{}\", line {}): a link has at most one parent",
                    xr.links[c].name,
                    pj.name,
                    pj.loc.line.unwrap_or(0)
                ),
            );
                tree_ok = false;
                continue;
            }
            parent_of[c] = Some(ji);
            children_of[p].push(ji);
        }

        let roots: Vec<usize> = (0..xr.links.len())
            .filter(|&i| {
                parent_of[i].is_none() && names.link.get(xr.links[i].name.as_str()) == Some(&i)
            })
            .collect();
        if xr.links.is_empty() {
            sink.error(&xr.loc, "the robot has no <link>");
            tree_ok = false;
        } else if roots.len() > 1 && tree_ok {
            let list: Vec<String> = roots
                .iter()
                .map(|&r| {
                    format!(
                        "\"{}\" (line {})",
                        xr.links[r].name,
                        xr.links[r].loc.line.unwrap_or(0)
                    )
                })
                .collect();
            sink.error(
            &xr.loc,
            format!(
                "several root links: {}; a URDF is one tree: connect them with joints (a fixed joint to the base)",
                list.join(", ")
            ),
        );
            tree_ok = false;
        }
        Tree {
            ok: tree_ok,
            parent_of,
            children_of,
            roots,
        }
    }
}

/// Links not reachable from a root lie on a cycle (or below one): report each cycle once, by
/// its joints; a tree without a root is an error too.
fn report_cycles(xr: &XRobot, names: &Names<'_>, tree: &mut Tree, sink: &mut Sink) {
    let mut reached = vec![false; xr.links.len()];
    let mut stack: Vec<usize> = tree.roots.clone();
    while let Some(l) = stack.pop() {
        if reached[l] {
            continue;
        }
        reached[l] = true;
        for &j in &tree.children_of[l] {
            stack.push(names.child_link(xr, j));
        }
    }
    let mut in_reported = vec![false; xr.links.len()];
    for start in 0..xr.links.len() {
        if reached[start]
            || in_reported[start]
            || names.link.get(xr.links[start].name.as_str()) != Some(&start)
        {
            continue;
        }
        // Walk up the parents until a link repeats: that is the cycle.
        let mut seen: Vec<usize> = Vec::new();
        let mut on_path = vec![false; xr.links.len()];
        let mut l = start;
        while !on_path[l] {
            on_path[l] = true;
            seen.push(l);
            match tree.parent_of[l] {
                Some(j) => l = names.parent_link(xr, j),
                None => break,
            }
        }
        if tree.parent_of[l].is_none() || in_reported[l] {
            continue;
        }
        let Some(pos) = seen.iter().position(|&x| x == l) else {
            continue;
        };
        let cycle: Vec<usize> = seen[pos..].to_vec();
        if cycle.iter().any(|&c| in_reported[c]) {
            continue;
        }
        let mut joints: Vec<usize> = cycle.iter().filter_map(|&c| tree.parent_of[c]).collect();
        joints.sort();
        let joint_list: Vec<String> = joints
            .iter()
            .map(|&j| format!("\"{}\"", xr.joints[j].name))
            .collect();
        let last = *joints.last().unwrap_or(&0);
        sink.error(
            &xr.joints[last].loc,
            format!(
                "the joints {} form a cycle (link \"{}\" is its own ancestor): a URDF must be a tree",
                joint_list.join(", "),
                xr.links[l].name
            ),
        );
        // Mark the cycle and everything below it.
        let mut st = cycle.clone();
        while let Some(c) = st.pop() {
            if in_reported[c] {
                continue;
            }
            in_reported[c] = true;
            for &j in &tree.children_of[c] {
                st.push(names.child_link(xr, j));
            }
        }
        tree.ok = false;
    }
    if tree.roots.is_empty() && !xr.links.is_empty() && tree.ok {
        sink.error(&xr.loc, "no root link: every link has a parent joint");
        tree.ok = false;
    }
}

/// The flexibility data of every joint and link, inline overlaid by the YAML key by key, with
/// where each entry was given, and the global settings.
struct Flex {
    joint: Vec<JointFlex>,
    joint_loc: Vec<Option<Loc>>,
    link: Vec<LinkFlex>,
    link_loc: Vec<Option<Loc>>,
    stiffening: bool,
    kinematics: BeamKinematics,
    gravity: Option<Vector3<f64>>,
}

impl Flex {
    fn overlay(xr: &XRobot, ff: Option<&FlexFile>, names: &Names<'_>, sink: &mut Sink) -> Self {
        let mut joint_flex: Vec<JointFlex> = xr
            .joints
            .iter()
            .map(|j| j.flex.clone().unwrap_or_default())
            .collect();
        let mut joint_flex_loc: Vec<Option<Loc>> =
            xr.joints.iter().map(|j| j.flex_loc.clone()).collect();
        let mut link_flex: Vec<LinkFlex> = xr
            .links
            .iter()
            .map(|l| l.flex.clone().unwrap_or_default())
            .collect();
        let mut link_flex_loc: Vec<Option<Loc>> =
            xr.links.iter().map(|l| l.flex_loc.clone()).collect();
        if let Some(ff) = ff {
            for (name, jf) in &ff.joints {
                match names.joint.get(name.value.as_str()) {
                    Some(&j) => {
                        joint_flex[j] = std::mem::take(&mut joint_flex[j]).overlaid(jf.clone());
                        joint_flex_loc[j] = Some(name.loc.clone());
                    }
                    None => {
                        let hint = if names.link.contains_key(name.value.as_str()) {
                            format!(" (\"{}\" is a link: put it under links)", name.value)
                        } else {
                            did_you_mean(&name.value, xr.joints.iter().map(|j| j.name.as_str()))
                        };
                        sink.error(
                            &name.loc,
                            format!("the URDF has no joint named \"{}\"{hint}", name.value),
                        );
                    }
                }
            }
            for (name, lf) in &ff.links {
                match names.link.get(name.value.as_str()) {
                    Some(&l) => {
                        link_flex[l] = std::mem::take(&mut link_flex[l]).overlaid(lf.clone());
                        link_flex_loc[l] = Some(name.loc.clone());
                    }
                    None => {
                        let hint = if names.joint.contains_key(name.value.as_str()) {
                            format!(" (\"{}\" is a joint: put it under joints)", name.value)
                        } else {
                            did_you_mean(&name.value, xr.links.iter().map(|l| l.name.as_str()))
                        };
                        sink.error(
                            &name.loc,
                            format!("the URDF has no link named \"{}\"{hint}", name.value),
                        );
                    }
                }
            }
        }
        let global_stiffening = ff
            .and_then(|f| f.geometric_stiffening.as_ref())
            .or(xr.geometric_stiffening.as_ref())
            .is_none_or(|b| b.value);
        let global_kinematics = ff
            .and_then(|f| f.kinematics.as_ref())
            .or(xr.kinematics.as_ref())
            .map_or(BeamKinematics::Exact, |k| k.value);
        let gravity = ff
            .and_then(|f| f.gravity.as_ref())
            .or(xr.gravity.as_ref())
            .map(|g| g.value);

        Flex {
            joint: joint_flex,
            joint_loc: joint_flex_loc,
            link: link_flex,
            link_loc: link_flex_loc,
            stiffening: global_stiffening,
            kinematics: global_kinematics,
            gravity,
        }
    }
}

/// Gear reductions of the `<transmission>` elements, by joint index (unknown joints warned).
fn transmissions(xr: &XRobot, names: &Names<'_>, sink: &mut Sink) -> HashMap<usize, f64> {
    let mut reduction: HashMap<usize, f64> = HashMap::new();
    for t in &xr.transmissions {
        match names.joint.get(t.joint.value.as_str()) {
            Some(&j) => {
                reduction.insert(j, t.reduction.value);
            }
            None => sink.warn(
                &t.joint.loc,
                format!(
                    "the transmission's joint \"{}\" does not exist{}; transmission ignored",
                    t.joint.value,
                    did_you_mean(&t.joint.value, xr.joints.iter().map(|j| j.name.as_str()))
                ),
            ),
        }
    }

    reduction
}

/// Joint-level checks that do not need the tree: flexibility on fixed joints, damping without
/// a spring, mimic joints.
fn check_joints(xr: &XRobot, names: &Names<'_>, flex: &Flex, sink: &mut Sink) {
    for (ji, j) in xr.joints.iter().enumerate() {
        let jf = &flex.joint[ji];
        let has_flex = jf.stiffness.is_some()
            || jf.damping.is_some()
            || jf.gear_ratio.is_some()
            || jf.rotor_inertia.is_some();
        if j.kind == Some(XKind::Fixed) && has_flex {
            let loc = flex.joint_loc[ji].clone().unwrap_or_else(|| j.loc.clone());
            sink.error(&loc, format!("joint \"{}\" is fixed: flexibility data needs a revolute, continuous or prismatic joint", j.name));
        }
        if jf.stiffness.is_none() {
            if let Some(d) = &jf.damping {
                sink.warn(
                    &d.loc,
                    "damping acts in parallel to the joint spring, and this joint has no stiffness: ignored (use <dynamics damping> for viscous joint friction)",
                );
            }
        }
        if let Some(m) = &j.mimic {
            if names.joint.contains_key(m.value.joint.as_str()) {
                sink.warn(
                    &m.loc,
                    format!(
                        "mimics joint \"{}\": flexkane keeps \"{}\" as its own coordinate (as Pinocchio does); the relation is not enforced",
                        m.value.joint, j.name
                    ),
                );
            } else {
                sink.error(
                    &m.loc,
                    format!(
                        "the mimicked joint \"{}\" does not exist{}",
                        m.value.joint,
                        did_you_mean(&m.value.joint, xr.joints.iter().map(|j| j.name.as_str()))
                    ),
                );
            }
        }
    }
}

/// Every mesh must resolve (an error when collision needs meshes, else a warning).
fn check_meshes(
    xr: &XRobot,
    urdf_dir: &Path,
    package_paths: &[PathBuf],
    require_meshes: bool,
    sink: &mut Sink,
) {
    for l in &xr.links {
        for (uri, loc) in &l.meshes {
            if let Err(msg) = mesh::resolve_mesh_path(uri, urdf_dir, package_paths) {
                if require_meshes {
                    sink.error(loc, msg);
                } else {
                    sink.warn(
                        loc,
                        format!("{msg}; the dynamics does not need it, collision checking does"),
                    );
                }
            }
        }
    }
}

/// The bodies, depth-first from the root, parent-first, fixed joints merged into their parent
/// (except on a flexible link, whose fixed children ride on the deflected beam); and for every
/// merged link the fixed joint it was merged through.
fn collect_bodies(
    xr: &XRobot,
    names: &Names<'_>,
    tree: &Tree,
    flex: &Flex,
) -> (Vec<BodyAcc>, Vec<Option<usize>>) {
    let root = tree.roots[0];
    let mut bodies: Vec<BodyAcc> = Vec::new();
    let mut merged_via: Vec<Option<usize>> = vec![None; xr.links.len()];
    bodies.push(BodyAcc {
        link: root,
        parent: 0,
        joint: None,
        origin: Isometry3::identity(),
        inertia: RigidInertia::zero(),
        links: Vec::new(),
    });
    let mut visits = vec![Visit::Link {
        link: root,
        body: 0,
        pose: Isometry3::identity(),
    }];
    while let Some(v) = visits.pop() {
        let (link, body, pose) = match v {
            Visit::Body {
                joint,
                parent,
                origin,
            } => {
                let link = names.child_link(xr, joint);
                bodies.push(BodyAcc {
                    link,
                    parent,
                    joint: Some(joint),
                    origin,
                    inertia: RigidInertia::zero(),
                    links: Vec::new(),
                });
                (link, bodies.len() - 1, Isometry3::identity())
            }
            Visit::Link { link, body, pose } => (link, body, pose),
        };
        let li = xr.links[link].inertia.transformed(&pose);
        let b = &mut bodies[body];
        b.inertia = if b.links.is_empty() {
            li
        } else {
            b.inertia.combined(&li)
        };
        b.links.push((xr.links[link].name.clone(), pose));
        // A fixed child of a flexible link stays a body of its own (it rides on the deflected
        // beam); fixed children of rigid links are merged.
        let flexible_parent =
            body != 0 && bodies[body].links.len() == 1 && flex.link[link].has_beam_data();
        for &j in tree.children_of[link].iter().rev() {
            let origin = pose * xr.joints[j].origin;
            let c = names.child_link(xr, j);
            if xr.joints[j].kind == Some(XKind::Fixed) && !flexible_parent {
                merged_via[c] = Some(j);
                visits.push(Visit::Link {
                    link: c,
                    body,
                    pose: origin,
                });
            } else {
                visits.push(Visit::Body {
                    joint: j,
                    parent: body,
                    origin,
                });
            }
        }
    }

    (bodies, merged_via)
}

/// What the phases before the bodies found.
struct Parts<'p, 'a> {
    names: &'p Names<'a>,
    tree: &'p Tree,
    flex: &'p Flex,
    reduction: &'p HashMap<usize, f64>,
}

/// The model from the collected bodies: beams, joints and drives, through [`ModelBuilder`]; its
/// errors are pointed at the element they name.
fn assemble_model(
    xr: &XRobot,
    parts: &Parts<'_, '_>,
    bodies: &[BodyAcc],
    merged_via: &[Option<usize>],
    sink: &mut Sink,
) -> Option<crate::model::Model> {
    let Parts {
        names,
        tree,
        flex,
        reduction,
    } = *parts;
    let mut builder = ModelBuilder::new(&xr.name);
    if let Some(g) = flex.gravity {
        builder.gravity(g);
    }
    let mut ok = true;
    for (bi, b) in bodies.iter().enumerate() {
        let lf = &flex.link[b.link];
        let mut beam = None;
        if lf.has_beam_data() {
            let where_ = flex.link_loc[b.link]
                .clone()
                .unwrap_or_else(|| xr.links[b.link].loc.clone());
            if bi == 0 {
                sink.error(
                    &where_,
                    format!(
                        "link \"{}\" is the root, fixed to the world: it cannot be flexible",
                        xr.links[b.link].name
                    ),
                );
                ok = false;
            } else {
                beam = beam_for(
                    xr,
                    b.link,
                    lf,
                    flex.link_loc[b.link].as_ref(),
                    &tree.children_of,
                    (flex.stiffening, flex.kinematics),
                    sink,
                    &xr.links[b.link].inertia,
                );
                ok &= beam.is_some();
            }
        }
        for (name, _) in b.links.iter().skip(1) {
            let l = names.link[name.as_str()];
            if flex.link[l].has_beam_data() {
                let j = merged_via[l]
                    .map(|j| xr.joints[j].name.as_str())
                    .unwrap_or("");
                let where_ = flex.link_loc[l]
                    .clone()
                    .unwrap_or_else(|| xr.links[l].loc.clone());
                sink.error(
                    &where_,
                    format!(
                        "link \"{name}\" hangs on fixed joint \"{j}\" and is merged into \"{}\": a flexible link needs a moving joint",
                        xr.links[b.link].name
                    ),
                );
                ok = false;
            }
        }
        if bi == 0 {
            builder.root_with_links(&xr.links[b.link].name, b.inertia, b.links.clone());
            continue;
        }
        let Some(ji) = b.joint else { continue };
        let Some(joint) = make_joint(
            &xr.joints[ji],
            b.origin,
            &flex.joint[ji],
            reduction.get(&ji).copied(),
        ) else {
            ok = false;
            continue;
        };
        let mut spec = BodySpec::new(&xr.links[b.link].name, b.parent, joint, b.inertia);
        spec.links = b.links.clone();
        spec.beam = beam;
        builder.add_body(spec);
    }
    if !ok || sink.has_errors() {
        return None;
    }
    match builder.build() {
        Ok(m) => Some(m),
        Err(e) => {
            // Point at the element the model builder names (a link's flexibility entry first:
            // that is where beam data usually needs fixing).
            let text = e.to_string();
            let (element, message) = text.split_once(": ").unwrap_or(("", text.as_str()));
            let name = element.split('"').nth(1).unwrap_or("");
            let loc = if element.starts_with("link ") {
                names.link.get(name).map(|&l| {
                    flex.link_loc[l]
                        .clone()
                        .unwrap_or_else(|| xr.links[l].loc.clone())
                })
            } else if element.starts_with("joint ") {
                names.joint.get(name).map(|&j| xr.joints[j].loc.clone())
            } else {
                None
            };
            match loc {
                Some(mut l) => {
                    if !l.element.starts_with(element) {
                        l.element = format!("{element} ({})", l.element);
                    }
                    sink.error(&l, message.to_string());
                }
                None => sink.error(&xr.loc, format!("the model cannot be built: {text}")),
            }
            None
        }
    }
}

fn make_joint(
    j: &XJoint,
    origin: Isometry3<f64>,
    jf: &JointFlex,
    reduction: Option<f64>,
) -> Option<Joint> {
    let kind = match j.kind.as_ref()? {
        XKind::Revolute => JointKind::Revolute,
        XKind::Continuous => JointKind::Continuous,
        XKind::Prismatic => JointKind::Prismatic,
        XKind::Fixed => return Some(Joint::fixed(&j.name, origin)),
    };
    let axis = j.axis?;
    let drive = Drive {
        gear_ratio: jf
            .gear_ratio
            .as_ref()
            .map(|g| g.value)
            .or(reduction)
            .unwrap_or(1.0),
        rotor_inertia: jf.rotor_inertia.as_ref().map_or(0.0, |r| r.value),
        stiffness: jf.stiffness.as_ref().map(|k| k.value),
        spring_damping: if jf.stiffness.is_some() {
            jf.damping.as_ref().map_or(0.0, |d| d.value)
        } else {
            0.0
        },
    };
    Some(Joint {
        name: j.name.clone(),
        kind,
        origin,
        axis: Unit::new_normalize(axis),
        limits: j.limits,
        damping: j.damping,
        friction: j.friction,
        drive,
        mimic: j.mimic.as_ref().map(|m| m.value.clone()),
    })
}

/// The beam of flexible link `li` (the body's own link, so link frame = body frame).
#[allow(clippy::too_many_arguments)]
fn beam_for(
    xr: &XRobot,
    li: usize,
    lf: &LinkFlex,
    entry: Option<&Loc>,
    children_of: &[Vec<usize>],
    (global_stiffening, global_kinematics): (bool, BeamKinematics),
    sink: &mut Sink,
    inertia: &RigidInertia,
) -> Option<Beam> {
    if lf.invalid {
        return None;
    }
    let link = &xr.links[li];
    let entry = entry.cloned().unwrap_or_else(|| link.loc.clone());
    let (modes_y, modes_z) = lf.mode_counts();
    let mut ok = check_flexural_rigidities(lf, (modes_y, modes_z), &entry, sink);
    let origin = lf.origin.as_ref().map_or(Vector3::zeros(), |o| o.value);
    let (axis, length) = neutral_axis(xr, lf, origin, &children_of[li], &entry, sink)?;
    let rotation = beam_rotation(lf, &axis, sink)?;
    let mass_per_length = beam_mass_per_length(lf, inertia, length, &entry, sink)?;
    let clamped_mass = lf
        .mode_shape
        .as_ref()
        .is_none_or(|m| m.value == ModeShape::ClampedMass);
    let kinematics = lf
        .kinematics
        .as_ref()
        .map_or(global_kinematics, |k| k.value);
    if kinematics != BeamKinematics::Linear {
        ok &= check_second_order(lf, kinematics, (modes_y, modes_z), &entry, sink);
    }
    if !ok {
        return None;
    }
    if !clamped_mass {
        warn_tip_load_unused(lf, sink);
    }
    Some(Beam {
        length,
        origin,
        rotation,
        flexural_rigidity_y: lf.ei_y.as_ref().map_or(0.0, |e| e.value),
        flexural_rigidity_z: lf.ei_z.as_ref().map_or(0.0, |e| e.value),
        mass_per_length,
        modes_y,
        modes_z,
        mode_shape: lf
            .mode_shape
            .as_ref()
            .map_or(ModeShape::default(), |m| m.value),
        tip_mass: lf.tip_mass.as_ref().map(|m| m.value),
        tip_inertia: lf.tip_inertia.as_ref().map(|m| m.value),
        damping_ratio: lf.damping_ratio.as_ref().map_or(0.0, |d| d.value),
        geometric_stiffening: lf
            .geometric_stiffening
            .as_ref()
            .map_or(global_stiffening, |g| g.value),
        kinematics,
    })
}

/// Report each bending direction that has modes (`modes_y`, `modes_z`) but no flexural rigidity
/// (at its `modes_*` key, else at `entry`); false when one was reported.
fn check_flexural_rigidities(
    lf: &LinkFlex,
    (modes_y, modes_z): (usize, usize),
    entry: &Loc,
    sink: &mut Sink,
) -> bool {
    let mut ok = true;
    for (dir, n, ei, mloc) in [
        ("y", modes_y, &lf.ei_y, &lf.modes_y),
        ("z", modes_z, &lf.ei_z, &lf.modes_z),
    ] {
        if n > 0 && ei.is_none() {
            let loc = mloc.as_ref().map_or(entry, |m| &m.loc);
            sink.error(
                loc,
                format!("{n} mode(s) in {dir} need a flexural rigidity: give flexural_rigidity (or flexural_rigidity_{dir}) [N·m²]"),
            );
            ok = false;
        }
    }
    ok
}

/// The beam's neutral axis from `origin` (body frame \[m\]): its unit direction and length
/// \[m\], as given, or from the origin of the one child joint (`kids`, the link's child joints)
/// where the axis or the length is missing; `None` (reported) when neither gives it.
fn neutral_axis(
    xr: &XRobot,
    lf: &LinkFlex,
    origin: Vector3<f64>,
    kids: &[usize],
    entry: &Loc,
    sink: &mut Sink,
) -> Option<(Vector3<f64>, f64)> {
    let child_vec =
        (kids.len() == 1).then(|| xr.joints[kids[0]].origin.translation.vector - origin);
    let modes_loc = lf
        .modes_y
        .as_ref()
        .or(lf.modes_z.as_ref())
        .map_or(entry, |m| &m.loc)
        .clone();
    let why_none = || {
        if kids.is_empty() {
            "it is a leaf link (no child joint to end the neutral axis)".to_string()
        } else {
            format!(
                "it has {} child joints, so the neutral axis end is ambiguous",
                kids.len()
            )
        }
    };
    match (
        lf.axis.as_ref().map(|a| a.value),
        lf.length.as_ref().map(|l| l.value),
        child_vec,
    ) {
        (Some(a), Some(l), _) => Some((a.normalize(), l)),
        (None, Some(l), Some(c)) if c.norm() > 0.0 => Some((c.normalize(), l)),
        (Some(a), None, Some(c)) => {
            let a = a.normalize();
            let l = c.dot(&a);
            if l.is_nan() || l <= 0.0 {
                let loc = lf.axis.as_ref().map_or(entry, |x| &x.loc);
                sink.error(
                    loc,
                    format!("the child joint origin is not ahead along the axis (projection {l} m): give length [m]"),
                );
                return None;
            }
            Some((a, l))
        }
        (None, None, Some(c)) if c.norm() > 0.0 => Some((c.normalize(), c.norm())),
        (_, _, Some(_)) => {
            sink.error(
                &modes_loc,
                "modes on a link without a length: the child joint origin coincides with the start of the neutral axis; give length [m] and axis [x, y, z]",
            );
            None
        }
        (a, l, None) => {
            let missing = match (a, l) {
                (None, None) => "length [m] and axis [x, y, z]",
                (None, Some(_)) => "axis [x, y, z]",
                _ => "length [m]",
            };
            sink.error(
                &modes_loc,
                format!(
                    "modes on a link without a length: {}; give {missing}",
                    why_none()
                ),
            );
            None
        }
    }
}

/// The beam frame in the body frame: x along the neutral `axis`, y along `bending_y` (its part
/// across the axis) when given, else [`Beam::frame_for_axis`]; `None` (reported) when
/// `bending_y` is parallel to the axis.
fn beam_rotation(lf: &LinkFlex, axis: &Vector3<f64>, sink: &mut Sink) -> Option<Rotation3<f64>> {
    match &lf.bending_y {
        Some(by) => {
            let y = by.value - axis * by.value.dot(axis);
            if y.norm() < 1e-9 * by.value.norm() {
                sink.error(
                    &by.loc,
                    "bending_y is parallel to the neutral axis: expected a direction across it",
                );
                return None;
            }
            let y = y.normalize();
            let z = axis.cross(&y);
            Some(Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
                *axis, y, z,
            ])))
        }
        None => Beam::frame_for_axis(axis),
    }
}

/// The beam's mass per length \[kg/m\]: as given, else the link's mass over the beam `length`
/// \[m\]; `None` (reported at `entry`) for a massless link without it.
fn beam_mass_per_length(
    lf: &LinkFlex,
    inertia: &RigidInertia,
    length: f64,
    entry: &Loc,
    sink: &mut Sink,
) -> Option<f64> {
    match &lf.mass_per_length {
        Some(m) => Some(m.value),
        None if inertia.mass > 0.0 => Some(inertia.mass / length),
        None => {
            sink.error(entry, "the link has no mass, so mass_per_length cannot default to mass / length: give mass_per_length [kg/m]");
            None
        }
    }
}

/// Checks of a beam with second-order or exact kinematics: a `geometric_stiffening` key is a
/// warning (no effect), more than [`MAX_SECOND_ORDER_MODES`] modes in a direction an error; false
/// when an error was reported.
fn check_second_order(
    lf: &LinkFlex,
    kinematics: BeamKinematics,
    (modes_y, modes_z): (usize, usize),
    entry: &Loc,
    sink: &mut Sink,
) -> bool {
    if let Some(g) = &lf.geometric_stiffening {
        sink.warn(
            &g.loc,
            format!("has no effect with {} kinematics (the geometric stiffness is part of the kinematics): set kinematics: linear to use the add-on term", kinematics.name()),
        );
    }
    let mut ok = true;
    for (dir, n, mloc) in [("y", modes_y, &lf.modes_y), ("z", modes_z, &lf.modes_z)] {
        if n > MAX_SECOND_ORDER_MODES {
            let loc = mloc.as_ref().map_or(entry, |m| &m.loc);
            sink.error(
                loc,
                format!("{n} modes in {dir} with {} kinematics: at most {MAX_SECOND_ORDER_MODES} per direction (its quartic modal integrals grow as n⁴); use fewer modes or kinematics: linear", kinematics.name()),
            );
            ok = false;
        }
    }
    ok
}

/// Warn at each given tip load (`tip_mass`, `tip_inertia`) that it has no effect: for a beam
/// with clamped-free mode shapes.
fn warn_tip_load_unused(lf: &LinkFlex, sink: &mut Sink) {
    for given in [&lf.tip_mass, &lf.tip_inertia].into_iter().flatten() {
        sink.warn(
            &given.loc,
            "has no effect with clamped-free shapes: set mode_shape: clamped-mass to build the modes for this tip load",
        );
    }
}

/// Most modes per bending direction with second-order kinematics.
pub const MAX_SECOND_ORDER_MODES: usize = 16;
