//! Flexibility data: the keys shared by the inline `<flexibility>` element and the YAML overlay,
//! their parsing and range checks, and the YAML key-position index used for diagnostics.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::Vector3;
use serde_norway::Value;

use super::diagnostic::{did_you_mean, Loc, Sink};
use crate::model::{BeamKinematics, ModeShape};

/// Keys accepted for a joint.
pub const JOINT_KEYS: &[&str] = &["stiffness", "damping", "gear_ratio", "rotor_inertia"];

/// Keys accepted for a link.
pub const LINK_KEYS: &[&str] = &[
    "flexural_rigidity",
    "flexural_rigidity_y",
    "flexural_rigidity_z",
    "modes",
    "modes_y",
    "modes_z",
    "mode_shape",
    "tip_mass",
    "tip_inertia",
    "mass_per_length",
    "length",
    "axis",
    "origin",
    "bending_y",
    "damping_ratio",
    "geometric_stiffening",
    "kinematics",
];

/// Top-level keys of the YAML file.
pub const TOP_KEYS: &[&str] = &[
    "joints",
    "links",
    "gravity",
    "geometric_stiffening",
    "kinematics",
];

/// A value with the place it was written.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Located<T> {
    pub value: T,
    pub loc: Loc,
}

/// Flexibility data of one joint (any subset of the keys).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct JointFlex {
    pub stiffness: Option<Located<f64>>,
    pub damping: Option<Located<f64>>,
    pub gear_ratio: Option<Located<f64>>,
    pub rotor_inertia: Option<Located<f64>>,
}

impl JointFlex {
    /// `over` wins key by key.
    pub fn overlaid(self, over: JointFlex) -> JointFlex {
        JointFlex {
            stiffness: over.stiffness.or(self.stiffness),
            damping: over.damping.or(self.damping),
            gear_ratio: over.gear_ratio.or(self.gear_ratio),
            rotor_inertia: over.rotor_inertia.or(self.rotor_inertia),
        }
    }
}

/// Flexibility data of one link (any subset of the keys). Per-direction values already
/// resolved from the one-value forms (`flexural_rigidity`, `modes`).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct LinkFlex {
    pub ei_y: Option<Located<f64>>,
    pub ei_z: Option<Located<f64>>,
    pub modes_y: Option<Located<usize>>,
    pub modes_z: Option<Located<usize>>,
    pub mode_shape: Option<Located<ModeShape>>,
    pub tip_mass: Option<Located<f64>>,
    pub tip_inertia: Option<Located<f64>>,
    pub mass_per_length: Option<Located<f64>>,
    pub length: Option<Located<f64>>,
    pub axis: Option<Located<Vector3<f64>>>,
    pub origin: Option<Located<Vector3<f64>>>,
    pub bending_y: Option<Located<Vector3<f64>>>,
    pub damping_ratio: Option<Located<f64>>,
    pub geometric_stiffening: Option<Located<bool>>,
    pub kinematics: Option<Located<BeamKinematics>>,
    /// A key was given with an invalid value (already reported): no follow-on diagnostics.
    pub invalid: bool,
}

impl LinkFlex {
    /// `over` wins key by key.
    pub fn overlaid(self, over: LinkFlex) -> LinkFlex {
        LinkFlex {
            ei_y: over.ei_y.or(self.ei_y),
            ei_z: over.ei_z.or(self.ei_z),
            modes_y: over.modes_y.or(self.modes_y),
            modes_z: over.modes_z.or(self.modes_z),
            mode_shape: over.mode_shape.or(self.mode_shape),
            tip_mass: over.tip_mass.or(self.tip_mass),
            tip_inertia: over.tip_inertia.or(self.tip_inertia),
            mass_per_length: over.mass_per_length.or(self.mass_per_length),
            length: over.length.or(self.length),
            axis: over.axis.or(self.axis),
            origin: over.origin.or(self.origin),
            bending_y: over.bending_y.or(self.bending_y),
            damping_ratio: over.damping_ratio.or(self.damping_ratio),
            geometric_stiffening: over.geometric_stiffening.or(self.geometric_stiffening),
            kinematics: over.kinematics.or(self.kinematics),
            invalid: self.invalid || over.invalid,
        }
    }

    /// Number of modes in y and z: as given, else 1 in each direction that has a flexural
    /// rigidity, else 0.
    pub fn mode_counts(&self) -> (usize, usize) {
        let default = |ei: &Option<Located<f64>>| usize::from(ei.is_some());
        (
            self.modes_y
                .as_ref()
                .map_or(default(&self.ei_y), |m| m.value),
            self.modes_z
                .as_ref()
                .map_or(default(&self.ei_z), |m| m.value),
        )
    }

    /// True when the data asks for a flexible link (at least one mode), or when a beam key was
    /// given with an invalid value (so the link is reported, not silently rigid).
    pub fn has_beam_data(&self) -> bool {
        let (y, z) = self.mode_counts();
        y + z > 0 || self.invalid
    }
}

/// The contents of a flexibility YAML file.
#[derive(Clone, Debug, Default)]
pub(crate) struct FlexFile {
    pub joints: Vec<(Located<String>, JointFlex)>,
    pub links: Vec<(Located<String>, LinkFlex)>,
    pub gravity: Option<Located<Vector3<f64>>>,
    pub geometric_stiffening: Option<Located<bool>>,
    pub kinematics: Option<Located<BeamKinematics>>,
}

/// A raw value: an XML attribute string or a YAML node.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Raw<'a> {
    Attr(&'a str),
    Yaml(&'a Value),
}

impl Raw<'_> {
    fn describe(&self) -> String {
        match self {
            Raw::Attr(s) => format!("\"{s}\""),
            Raw::Yaml(v) => describe_yaml(v),
        }
    }
}

fn describe_yaml(v: &Value) -> String {
    match v {
        Value::Null => "nothing".into(),
        Value::Bool(b) => format!("{b}"),
        Value::Number(n) => format!("{n}"),
        Value::String(s) => format!("the string \"{s}\""),
        Value::Sequence(s) => format!("a list of {}", s.len()),
        Value::Mapping(_) => "a mapping".into(),
        Value::Tagged(_) => "a tagged value".into(),
    }
}

fn yaml_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        _ => None,
    }
}

fn parse_f64(raw: Raw) -> Option<f64> {
    match raw {
        Raw::Attr(s) => s.trim().parse::<f64>().ok(),
        Raw::Yaml(v) => yaml_f64(v),
    }
}

fn parse_vec3(raw: Raw) -> Option<Vector3<f64>> {
    let vals: Vec<f64> = match raw {
        Raw::Attr(s) => {
            let parts: Vec<&str> = s
                .split(|c: char| c.is_whitespace() || c == ',')
                .filter(|p| !p.is_empty())
                .collect();
            parts
                .iter()
                .map(|p| p.parse::<f64>().ok())
                .collect::<Option<Vec<_>>>()?
        }
        Raw::Yaml(Value::Sequence(seq)) => seq.iter().map(yaml_f64).collect::<Option<Vec<_>>>()?,
        Raw::Yaml(_) => return None,
    };
    (vals.len() == 3).then(|| Vector3::new(vals[0], vals[1], vals[2]))
}

/// Range a number must fall in.
#[derive(Clone, Copy)]
enum Range {
    Positive,
    NonNegative,
    NonZero,
}

fn number(raw: Raw, loc: &Loc, unit: &str, range: Range, sink: &mut Sink) -> Option<Located<f64>> {
    let Some(v) = parse_f64(raw) else {
        sink.error(
            loc,
            format!("expected a number{unit}, got {}", raw.describe()),
        );
        return None;
    };
    let (ok, want) = match range {
        Range::Positive => (v > 0.0 && v.is_finite(), "positive and finite"),
        Range::NonNegative => (v >= 0.0 && v.is_finite(), "non-negative and finite"),
        Range::NonZero => (v != 0.0 && v.is_finite(), "non-zero and finite"),
    };
    if !ok {
        sink.error(loc, format!("must be {want}{unit}, got {v}"));
        return None;
    }
    Some(Located {
        value: v,
        loc: loc.clone(),
    })
}

fn count(raw: Raw, loc: &Loc, sink: &mut Sink) -> Option<Located<usize>> {
    let parsed: Result<i64, String> = match raw {
        Raw::Attr(s) => s.trim().parse::<i64>().map_err(|_| raw.describe()),
        Raw::Yaml(Value::Number(n)) => n.as_i64().ok_or_else(|| raw.describe()),
        Raw::Yaml(_) => Err(raw.describe()),
    };
    match parsed {
        Ok(n) if (0..=64).contains(&n) => Some(Located {
            value: n as usize,
            loc: loc.clone(),
        }),
        Ok(n) => {
            sink.error(
                loc,
                format!("number of modes must be an integer from 0 to 64, got {n}"),
            );
            None
        }
        Err(got) => {
            sink.error(
                loc,
                format!("expected a non-negative integer number of modes, got {got}"),
            );
            None
        }
    }
}

fn vector(raw: Raw, loc: &Loc, nonzero: bool, sink: &mut Sink) -> Option<Located<Vector3<f64>>> {
    let Some(v) = parse_vec3(raw) else {
        let form = match raw {
            Raw::Attr(_) => "three numbers \"x y z\"",
            Raw::Yaml(_) => "a list of three numbers [x, y, z]",
        };
        sink.error(loc, format!("expected {form} [m], got {}", raw.describe()));
        return None;
    };
    if !v.iter().all(|c| c.is_finite()) {
        sink.error(
            loc,
            format!("components must be finite, got [{}, {}, {}]", v.x, v.y, v.z),
        );
        return None;
    }
    if nonzero && v.norm() == 0.0 {
        sink.error(loc, "must be a non-zero direction, got [0, 0, 0]");
        return None;
    }
    Some(Located {
        value: v,
        loc: loc.clone(),
    })
}

fn boolean(raw: Raw, loc: &Loc, sink: &mut Sink) -> Option<Located<bool>> {
    let b = match raw {
        Raw::Attr(s) => match s.trim() {
            "true" | "1" => Some(true),
            "false" | "0" => Some(false),
            _ => None,
        },
        Raw::Yaml(Value::Bool(b)) => Some(*b),
        Raw::Yaml(_) => None,
    };
    if b.is_none() {
        sink.error(
            loc,
            format!("expected true or false, got {}", raw.describe()),
        );
    }
    b.map(|value| Located {
        value,
        loc: loc.clone(),
    })
}

/// One of a fixed set of names: `parse` maps the text to a value; `what` and `names` word the
/// error.
fn named<T>(
    raw: Raw,
    loc: &Loc,
    sink: &mut Sink,
    parse: fn(&str) -> Option<T>,
    what: &str,
    names: &[&str],
) -> Option<Located<T>> {
    let s = match raw {
        Raw::Attr(s) => Some(s.trim()),
        Raw::Yaml(Value::String(s)) => Some(s.as_str()),
        Raw::Yaml(_) => None,
    };
    match s.and_then(parse) {
        Some(value) => Some(Located {
            value,
            loc: loc.clone(),
        }),
        None => {
            sink.error(
                loc,
                format!(
                    "unknown {what} {}: expected one of {}",
                    raw.describe(),
                    names.join(", ")
                ),
            );
            None
        }
    }
}

fn mode_shape(raw: Raw, loc: &Loc, sink: &mut Sink) -> Option<Located<ModeShape>> {
    named(
        raw,
        loc,
        sink,
        ModeShape::parse,
        "mode shape",
        ModeShape::NAMES,
    )
}

/// Parse a beam kinematics name (`exact`, `second-order`, `linear`).
pub(crate) fn kinematics(raw: Raw, loc: &Loc, sink: &mut Sink) -> Option<Located<BeamKinematics>> {
    named(
        raw,
        loc,
        sink,
        BeamKinematics::parse,
        "beam kinematics",
        BeamKinematics::NAMES,
    )
}

/// Set one joint key. `loc` is the key's place.
pub(crate) fn set_joint_key(f: &mut JointFlex, key: &str, raw: Raw, loc: &Loc, sink: &mut Sink) {
    match key {
        "stiffness" => f.stiffness = number(raw, loc, " [N·m/rad]", Range::Positive, sink),
        "damping" => f.damping = number(raw, loc, " [N·m·s/rad]", Range::NonNegative, sink),
        "gear_ratio" => {
            f.gear_ratio = number(
                raw,
                loc,
                " (negative reverses the direction)",
                Range::NonZero,
                sink,
            )
        }
        "rotor_inertia" => f.rotor_inertia = number(raw, loc, " [kg·m²]", Range::NonNegative, sink),
        _ => sink.error(
            loc,
            format!(
                "unknown joint flexibility key \"{key}\"{}; expected one of {}",
                did_you_mean(key, JOINT_KEYS.iter().copied()),
                JOINT_KEYS.join(", ")
            ),
        ),
    }
}

/// Set one link key. `sub` gives the place of a sub-key (`y`, `z`) of a YAML mapping value.
pub(crate) fn set_link_key(
    f: &mut LinkFlex,
    key: &str,
    raw: Raw,
    loc: &Loc,
    sub: &dyn Fn(&str) -> Loc,
    sink: &mut Sink,
) {
    let before = sink.diags.len();
    set_link_key_inner(f, key, raw, loc, sub, sink);
    if sink.diags.len() > before {
        f.invalid = true;
    }
}

fn set_link_key_inner(
    f: &mut LinkFlex,
    key: &str,
    raw: Raw,
    loc: &Loc,
    sub: &dyn Fn(&str) -> Loc,
    sink: &mut Sink,
) {
    const EI: &str = " [N·m²]";
    match key {
        "flexural_rigidity" | "modes" => {
            let is_ei = key == "flexural_rigidity";
            if let Raw::Yaml(Value::Mapping(m)) = raw {
                if !is_ei {
                    // A per-direction map lists the directions wanted: an omitted one has 0 modes.
                    let zero = |d: &str| {
                        Some(Located {
                            value: 0,
                            loc: sub(d),
                        })
                    };
                    f.modes_y = zero("y");
                    f.modes_z = zero("z");
                }
                for (k, v) in m {
                    let name = k.as_str().unwrap_or("");
                    let l = sub(name);
                    match (name, is_ei) {
                        ("y", true) => f.ei_y = number(Raw::Yaml(v), &l, EI, Range::Positive, sink),
                        ("z", true) => f.ei_z = number(Raw::Yaml(v), &l, EI, Range::Positive, sink),
                        ("y", false) => f.modes_y = count(Raw::Yaml(v), &l, sink),
                        ("z", false) => f.modes_z = count(Raw::Yaml(v), &l, sink),
                        _ => sink.error(
                            &l,
                            format!(
                                "unknown bending direction {}: expected y or z",
                                describe_yaml(k)
                            ),
                        ),
                    }
                }
            } else if is_ei {
                let v = number(raw, loc, EI, Range::Positive, sink);
                f.ei_y = v.clone();
                f.ei_z = v;
            } else {
                let v = count(raw, loc, sink);
                f.modes_y = v.clone();
                f.modes_z = v;
            }
        }
        "flexural_rigidity_y" => f.ei_y = number(raw, loc, EI, Range::Positive, sink),
        "flexural_rigidity_z" => f.ei_z = number(raw, loc, EI, Range::Positive, sink),
        "modes_y" => f.modes_y = count(raw, loc, sink),
        "modes_z" => f.modes_z = count(raw, loc, sink),
        "mode_shape" => f.mode_shape = mode_shape(raw, loc, sink),
        "tip_mass" => f.tip_mass = number(raw, loc, " [kg]", Range::NonNegative, sink),
        "tip_inertia" => f.tip_inertia = number(raw, loc, " [kg·m²]", Range::NonNegative, sink),
        "mass_per_length" => f.mass_per_length = number(raw, loc, " [kg/m]", Range::Positive, sink),
        "length" => f.length = number(raw, loc, " [m]", Range::Positive, sink),
        "damping_ratio" => f.damping_ratio = number(raw, loc, " [-]", Range::NonNegative, sink),
        "axis" => f.axis = vector(raw, loc, true, sink),
        "bending_y" => f.bending_y = vector(raw, loc, true, sink),
        "origin" => f.origin = vector(raw, loc, false, sink),
        "geometric_stiffening" => f.geometric_stiffening = boolean(raw, loc, sink),
        "kinematics" => f.kinematics = kinematics(raw, loc, sink),
        _ => sink.error(
            loc,
            format!(
                "unknown link flexibility key \"{key}\"{}; expected one of {}",
                did_you_mean(key, LINK_KEYS.iter().copied()),
                LINK_KEYS.join(", ")
            ),
        ),
    }
}

/// Parse a flexibility YAML file. Problems go to `sink`; what could be read is returned.
pub(crate) fn parse_yaml(text: &str, file: &Path, sink: &mut Sink) -> FlexFile {
    let mut out = FlexFile::default();
    let value: Value = match serde_norway::from_str(text) {
        Ok(v) => v,
        Err(e) => {
            let mut msg = e.to_string();
            if let Some(i) = msg.rfind(" at line ") {
                msg.truncate(i);
            }
            let loc = match e.location() {
                Some(l) => Loc::new(file, l.line(), l.column(), "YAML"),
                None => Loc::file_only(file, "YAML"),
            };
            sink.error(&loc, format!("malformed YAML: {msg}"));
            return out;
        }
    };
    let index = KeyIndex::new(text);
    let at = |path: &str| index.loc(file, path);
    let top = match &value {
        Value::Null => return out,
        Value::Mapping(m) => m,
        other => {
            sink.error(
                &Loc::new(file, 1, 1, "YAML"),
                format!(
                    "expected a mapping with keys {}, got {}",
                    TOP_KEYS.join(", "),
                    describe_yaml(other)
                ),
            );
            return out;
        }
    };
    for (k, v) in top {
        let Some(key) = k.as_str() else {
            sink.error(
                &Loc::new(file, 1, 1, "YAML"),
                format!("top-level keys must be strings, got {}", describe_yaml(k)),
            );
            continue;
        };
        let loc = at(key);
        match key {
            "joints" | "links" => {
                let entries = match v {
                    Value::Null => continue,
                    Value::Mapping(m) => m,
                    other => {
                        sink.error(
                            &loc,
                            format!(
                                "expected a mapping from {key} names to their data, got {}",
                                describe_yaml(other)
                            ),
                        );
                        continue;
                    }
                };
                for (name, data) in entries {
                    let Some(name) = yaml_name(name) else {
                        sink.error(
                            &loc,
                            format!("{key} names must be strings, got {}", describe_yaml(name)),
                        );
                        continue;
                    };
                    let path = format!("{key}.{name}");
                    let name_loc = at(&path);
                    let map = match data {
                        Value::Null => None,
                        Value::Mapping(m) => Some(m),
                        other => {
                            sink.error(
                                &name_loc,
                                format!(
                                    "expected a mapping of flexibility keys, got {}",
                                    describe_yaml(other)
                                ),
                            );
                            continue;
                        }
                    };
                    let mut jf = JointFlex::default();
                    let mut lf = LinkFlex::default();
                    for (dk, dv) in map.into_iter().flatten() {
                        let Some(dkey) = dk.as_str() else {
                            sink.error(
                                &name_loc,
                                format!("keys must be strings, got {}", describe_yaml(dk)),
                            );
                            continue;
                        };
                        let kpath = format!("{path}.{dkey}");
                        let kloc = at(&kpath);
                        if key == "joints" {
                            set_joint_key(&mut jf, dkey, Raw::Yaml(dv), &kloc, sink);
                        } else {
                            let sub = |s: &str| at(&format!("{kpath}.{s}"));
                            set_link_key(&mut lf, dkey, Raw::Yaml(dv), &kloc, &sub, sink);
                        }
                    }
                    let lname = Located {
                        value: name,
                        loc: name_loc,
                    };
                    if key == "joints" {
                        out.joints.push((lname, jf));
                    } else {
                        out.links.push((lname, lf));
                    }
                }
            }
            "gravity" => {
                let g = vector(Raw::Yaml(v), &loc, false, sink);
                out.gravity = g.map(|mut g| {
                    g.loc.element = "gravity".into();
                    g
                });
            }
            "geometric_stiffening" => out.geometric_stiffening = boolean(Raw::Yaml(v), &loc, sink),
            "kinematics" => out.kinematics = kinematics(Raw::Yaml(v), &loc, sink),
            _ => sink.error(
                &loc,
                format!(
                    "unknown top-level key \"{key}\"{}; expected one of {}",
                    did_you_mean(key, TOP_KEYS.iter().copied()),
                    TOP_KEYS.join(", ")
                ),
            ),
        }
    }
    out
}

fn yaml_name(v: &Value) -> Option<String> {
    match v {
        Value::String(s) => Some(s.clone()),
        Value::Number(n) => Some(n.to_string()),
        Value::Bool(b) => Some(b.to_string()),
        _ => None,
    }
}

/// Positions of the keys of a block-style YAML file, by dotted path (`links.forearm.modes`),
/// including the keys of one-line flow mappings (`modes: {y: 2, z: 1}`). Best effort: a path it
/// cannot find falls back to its nearest ancestor.
#[derive(Debug, Default)]
pub(crate) struct KeyIndex {
    paths: HashMap<String, (usize, usize)>,
}

impl KeyIndex {
    pub fn new(text: &str) -> Self {
        let mut paths = HashMap::new();
        let mut stack: Vec<(usize, String)> = Vec::new();
        for (lineno, raw_line) in text.lines().enumerate() {
            let line = strip_comment(raw_line);
            let trimmed = line.trim_start_matches(' ');
            if trimmed.trim().is_empty() || trimmed.starts_with("---") || trimmed.starts_with("...")
            {
                continue;
            }
            let indent = line.len() - trimmed.len();
            if trimmed.starts_with('-') {
                continue;
            }
            let Some((key, rest_start)) = split_key(trimmed) else {
                continue;
            };
            while stack.last().is_some_and(|(i, _)| *i >= indent) {
                stack.pop();
            }
            let mut path: Vec<&str> = stack.iter().map(|(_, k)| k.as_str()).collect();
            path.push(&key);
            let full = path.join(".");
            let col = line[..indent].chars().count() + 1;
            paths.entry(full.clone()).or_insert((lineno + 1, col));
            // One-line flow mapping after the key.
            let rest = &trimmed[rest_start..];
            let rest_trim = rest.trim_start();
            if rest_trim.starts_with('{') {
                let offset = indent + rest_start + (rest.len() - rest_trim.len());
                index_flow(
                    &line[offset..],
                    &full,
                    lineno + 1,
                    line[..offset].chars().count() + 1,
                    &mut paths,
                );
            }
            stack.push((indent, key));
        }
        KeyIndex { paths }
    }

    /// The place of `path` (or its nearest ancestor) in `file`, element = `path`.
    pub fn loc(&self, file: &Path, path: &str) -> Loc {
        let mut p = path;
        loop {
            if let Some(&(l, c)) = self.paths.get(p) {
                return Loc::new(file, l, c, path);
            }
            match p.rfind('.') {
                Some(i) => p = &p[..i],
                None => return Loc::file_only(file, path),
            }
        }
    }
}

fn strip_comment(line: &str) -> &str {
    let mut prev_space = true;
    let mut quote: Option<char> = None;
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' && prev_space => return &line[..i],
            None => {}
        }
        prev_space = c.is_whitespace();
    }
    line
}

/// `key: rest` → (key, byte index of rest in `s`).
fn split_key(s: &str) -> Option<(String, usize)> {
    if let Some(q) = s.chars().next().filter(|c| *c == '"' || *c == '\'') {
        let end = s[1..].find(q)? + 1;
        let key = s[1..end].to_string();
        let after = &s[end + 1..];
        let colon = after.find(':')?;
        if !after[..colon].trim().is_empty() {
            return None;
        }
        return Some((key, end + 1 + colon + 1));
    }
    let bytes = s.as_bytes();
    for (i, &b) in bytes.iter().enumerate() {
        if b == b':' && (i + 1 == bytes.len() || bytes[i + 1] == b' ' || bytes[i + 1] == b'\t') {
            let key = s[..i].trim();
            if key.is_empty() || key.starts_with('{') || key.starts_with('[') {
                return None;
            }
            return Some((key.to_string(), i + 1));
        }
    }
    None
}

/// Index `{a: 1, b: {c: 2}}` starting at `s` (which begins with `{`), character column `col0`.
fn index_flow(
    s: &str,
    prefix: &str,
    line: usize,
    col0: usize,
    paths: &mut HashMap<String, (usize, usize)>,
) {
    let mut stack: Vec<String> = vec![prefix.to_string()];
    let mut token_start: Option<usize> = None;
    let mut last_key: Option<String> = None;
    let chars: Vec<(usize, char)> = s.char_indices().collect();
    for (ci, &(bi, c)) in chars.iter().enumerate() {
        match c {
            '{' => {
                if ci > 0 {
                    if let Some(k) = last_key.take() {
                        let top = stack.last().cloned().unwrap_or_default();
                        stack.push(format!("{top}.{k}"));
                    } else {
                        let top = stack.last().cloned().unwrap_or_default();
                        stack.push(top);
                    }
                }
                token_start = None;
            }
            '}' => {
                if stack.len() > 1 {
                    stack.pop();
                }
                token_start = None;
                last_key = None;
            }
            ',' => {
                token_start = None;
                last_key = None;
            }
            ':' => {
                if let Some(ts) = token_start.take() {
                    let key = s[ts..bi]
                        .trim()
                        .trim_matches(|c| c == '"' || c == '\'')
                        .to_string();
                    let top = stack.last().cloned().unwrap_or_default();
                    let col = col0 + chars.iter().take_while(|(b, _)| *b < ts).count();
                    paths.entry(format!("{top}.{key}")).or_insert((line, col));
                    last_key = Some(key);
                }
            }
            c if c.is_whitespace() => {}
            _ => {
                if token_start.is_none() && last_key.is_none() {
                    token_start = Some(bi);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_index_block_and_flow() {
        let t = "# c\njoints:\n  elbow:\n    stiffness: 1   # k\nlinks:\n  forearm:\n    modes: {y: 2, z: 1}\n    \"length\": 3\n";
        let ix = KeyIndex::new(t);
        let f = Path::new("f.yaml");
        let l = ix.loc(f, "joints.elbow.stiffness");
        assert_eq!((l.line, l.column), (Some(4), Some(5)));
        let l = ix.loc(f, "links.forearm.modes.z");
        assert_eq!((l.line, l.column), (Some(7), Some(19)));
        let l = ix.loc(f, "links.forearm.length");
        assert_eq!(l.line, Some(8));
        let l = ix.loc(f, "links.forearm.nothing");
        assert_eq!(l.line, Some(6));
        assert_eq!(l.element, "links.forearm.nothing");
    }

    #[test]
    fn yaml_reports_every_problem() {
        let t = "joints:\n  a:\n    stiffnes: 1\n    gear_ratio: 0\nlinks:\n  b:\n    modes: -1\n    flexural_rigidity: .nan\nextra: 1\n";
        let mut sink = Sink::default();
        parse_yaml(t, Path::new("f.yaml"), &mut sink);
        let msgs: Vec<String> = sink.diags.iter().map(|d| d.to_string()).collect();
        assert_eq!(msgs.len(), 5, "{msgs:#?}");
        assert!(
            msgs[0]
                .starts_with("f.yaml:3:5: error: joints.a.stiffnes: unknown joint flexibility key"),
            "{}",
            msgs[0]
        );
        assert!(msgs[0].contains("did you mean \"stiffness\""));
        assert!(msgs[1].contains("joints.a.gear_ratio: must be non-zero"));
        assert!(msgs[2].contains("links.b.modes"));
        assert!(msgs[3].contains("got NaN"));
        assert!(
            msgs[4].starts_with("f.yaml:9:1: error: extra: unknown top-level key"),
            "{}",
            msgs[4]
        );
        assert!(
            !msgs[4].contains("did you mean"),
            "no suggestion when nothing is close"
        );
    }
}
