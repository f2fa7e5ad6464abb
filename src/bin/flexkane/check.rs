//! `flexkane check`: load a robot and print what flexkane made of it.

use std::fmt::Write as _;
use std::process::ExitCode;

use clap::Args;
use flexkane::io::dh::{dh_parameters, DhRow};
use flexkane::io::LoadedRobot;
use flexkane::model::{CoordKind, JointKind, Model};
use serde_json::{json, Value};

use crate::common::{report_load_error, RobotArgs, EXIT_INVALID};

/// Arguments of `flexkane check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    #[command(flatten)]
    pub robot: RobotArgs,
    /// Print JSON (keys: valid, dof, coordinates, joints, links, flexible_links, dh, warnings)
    /// instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Run the subcommand.
pub fn run(args: &CheckArgs) -> ExitCode {
    match args.robot.load() {
        Ok(robot) => {
            if args.json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&to_json(&robot)).unwrap_or_default()
                );
            } else {
                print!("{}", to_text(&robot));
                for w in &robot.warnings {
                    eprintln!("{w}");
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            if args.json {
                let v = json!({ "valid": false, "diagnostics": e.diagnostics });
                println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
            }
            let code = report_load_error(&e);
            debug_assert_eq!(code, ExitCode::from(EXIT_INVALID));
            code
        }
    }
}

fn hz(rad_s: f64) -> f64 {
    rad_s / (2.0 * std::f64::consts::PI)
}

fn counts(m: &Model) -> (usize, usize, usize) {
    let mut c = (0, 0, 0);
    for k in &m.coordinates.kinds {
        match k {
            CoordKind::Motor { .. } => c.0 += 1,
            CoordKind::Joint { .. } => c.1 += 1,
            CoordKind::Mode { .. } => c.2 += 1,
        }
    }
    c
}

fn opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x}"))
}

fn dh_text(out: &mut String, title: &str, rows: &[DhRow]) {
    let _ = writeln!(out, "  {title}:");
    let _ = writeln!(
        out,
        "    {:<20} {:>10} {:>12} {:>10} {:>12}  variable",
        "joint", "a [m]", "alpha [rad]", "d [m]", "theta [rad]"
    );
    for r in rows {
        let var = if r.kind.is_rotational() { "theta" } else { "d" };
        let _ = writeln!(
            out,
            "    {:<20} {:>10.6} {:>12.6} {:>10.6} {:>12.6}  {var}",
            r.joint,
            clean(r.a),
            clean(r.alpha),
            clean(r.d),
            clean(r.theta)
        );
    }
}

fn pose_text(out: &mut String, title: &str, p: &nalgebra::Isometry3<f64>) {
    let t = p.translation.vector;
    let (r, pi, y) = p.rotation.euler_angles();
    let _ = writeln!(
        out,
        "    {title}: xyz [{:.6}, {:.6}, {:.6}] m, rpy [{:.6}, {:.6}, {:.6}] rad",
        clean(t.x),
        clean(t.y),
        clean(t.z),
        clean(r),
        clean(pi),
        clean(y)
    );
}

/// `x` to 6 significant digits without trailing zeros (`734.82` for 734.8199999999999,
/// `44.2869`, `3800000`), in exponent form below 1e-4 and from 1e7 on: the derived values of
/// the text report (tip loads, masses per length, lengths) without float noise.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    let trim = |t: String| -> String {
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    };
    if (-4..7).contains(&mag) {
        trim(format!("{:.*}", (5 - mag).max(0) as usize, x))
    } else {
        let e = format!("{x:.5e}");
        let (mantissa, exp) = e.split_once('e').unwrap_or((&e, "0"));
        format!("{}e{exp}", trim(mantissa.to_string()))
    }
}

/// Round away float noise so tables print `0` rather than `-1e-17`.
fn clean(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        0.0
    } else {
        x
    }
}

fn to_text(r: &LoadedRobot) -> String {
    let m = &r.model;
    let mut s = String::new();
    let _ = writeln!(s, "robot \"{}\" ({})", m.name, r.source.display());
    if let Some(f) = &r.flexibility_source {
        let _ = writeln!(s, "flexibility: {}", f.display());
    }
    let _ = writeln!(
        s,
        "gravity: [{}, {}, {}] m/s²",
        m.gravity.x, m.gravity.y, m.gravity.z
    );
    let _ = writeln!(s, "\nbodies ({}; fixed joints merged):", m.bodies.len());
    for b in &m.bodies {
        let parent = b
            .parent
            .map_or("world".to_string(), |p| m.bodies[p].name.clone());
        let merged: Vec<&str> = b.links.iter().skip(1).map(|(n, _)| n.as_str()).collect();
        let _ = write!(
            s,
            "  {:<20} on {:<20} mass {:>10.4} kg",
            b.name, parent, b.inertia.mass
        );
        if b.beam.is_some() {
            s.push_str("  flexible");
        }
        if let Some(j) = b.joint.as_ref().filter(|j| j.kind == JointKind::Fixed) {
            let _ = write!(
                s,
                "  fixed joint \"{}\" (rides on the flexible parent)",
                j.name
            );
        }
        if !merged.is_empty() {
            let _ = write!(s, "  merged: {}", merged.join(", "));
        }
        s.push('\n');
    }
    let _ = writeln!(s, "\njoints ({}):", m.n_joints());
    let _ = writeln!(
        s,
        "  {:<20} {:<11} {:<9} {:>12} {:>10} {:>12}",
        "name", "type", "drive", "k [N·m/rad]", "N", "I_r [kg·m²]"
    );
    for (_, j) in m.joints() {
        let kind = format!("{:?}", j.kind).to_lowercase();
        let drive = if j.drive.is_flexible() {
            "flexible"
        } else {
            "rigid"
        };
        let _ = write!(
            s,
            "  {:<20} {:<11} {:<9} {:>12} {:>10} {:>12}",
            j.name,
            kind,
            drive,
            opt(j.drive.stiffness),
            j.drive.gear_ratio,
            j.drive.rotor_inertia
        );
        if let Some(mm) = &j.mimic {
            let _ = write!(s, "  mimics {}", mm.joint);
        }
        s.push('\n');
    }
    let flex: Vec<_> = m.flexible_bodies().collect();
    let _ = writeln!(s, "\nflexible links ({}):", flex.len());
    for (bi, b) in &flex {
        let (Some(beam), Some(modes)) = (&b.beam, &b.modes) else {
            continue;
        };
        let f: Vec<String> = modes
            .frequencies
            .iter()
            .map(|w| format!("{:.4}", hz(*w)))
            .collect();
        let family = match beam.mode_shape {
            flexkane::model::ModeShape::ClampedFree => "clamped-free".to_string(),
            flexkane::model::ModeShape::ClampedMass => format!(
                "clamped-mass (tip {} kg, {} / {} kg·m²)",
                sig(modes.tip.mass),
                sig(modes.tip.inertia[0]),
                sig(modes.tip.inertia[1])
            ),
        };
        let _ = writeln!(
            s,
            "  {:<20} L {} m, EI y {} z {} N·m², modes y {} z {}, {} kg/m, kinematics {}\n  {:<20} {family} frequencies [Hz]: {}",
            b.name,
            sig(beam.length),
            sig(beam.flexural_rigidity_y),
            sig(beam.flexural_rigidity_z),
            beam.modes_y,
            beam.modes_z,
            sig(beam.mass_per_length),
            match (beam.kinematics, beam.geometric_stiffening) {
                (flexkane::model::BeamKinematics::Linear, true) => "linear + stiffening term",
                (k, _) => k.name(),
            },
            "",
            if f.is_empty() { "-".to_string() } else { f.join(", ") }
        );
        if let Some([dy, dz]) = m.characteristic_deflection(*bi) {
            let _ = writeln!(
                s,
                "  {:<20} deflection scale y {dy:.4e} z {dz:.4e} m (g·(ρA L⁴/8EI + m_out L³/3EI), m_out {} kg; the default atol is 1e-3 of it)",
                "",
                sig(m.outboard_mass(*bi))
            );
        }
    }
    let (nm, nj, nq) = counts(m);
    let _ = writeln!(
        s,
        "\ncoordinates ({} = {nm} motor + {nj} joint + {nq} modal):",
        m.dof()
    );
    for (i, n) in m.coordinates.names.iter().enumerate() {
        let _ = writeln!(s, "  {i:>3}  {n}");
    }
    s.push_str("\nDH parameters:\n");
    match dh_parameters(m) {
        Ok(t) => {
            dh_text(&mut s, "standard", &t.standard);
            pose_text(&mut s, "base (root → DH frame 0)", &t.base_standard);
            pose_text(&mut s, "tool (DH frame n → last link)", &t.tool_standard);
            dh_text(&mut s, "modified", &t.modified);
            pose_text(&mut s, "base (root → DH frame 0)", &t.base_modified);
            pose_text(&mut s, "tool (DH frame n → last link)", &t.tool_modified);
        }
        Err(why) => {
            let _ = writeln!(s, "  none: {why}");
        }
    }
    s
}

fn to_json(r: &LoadedRobot) -> Value {
    let m = &r.model;
    let (nm, nj, nq) = counts(m);
    let joints: Vec<Value> = m
        .joints()
        .map(|(bi, j)| {
            let b = &m.bodies[bi];
            json!({
                "name": j.name,
                "type": j.kind,
                "parent": m.bodies[b.parent.unwrap_or(0)].name,
                "child": b.name,
                "flexible": j.drive.is_flexible(),
                "stiffness": j.drive.stiffness,
                "spring_damping": j.drive.spring_damping,
                "gear_ratio": j.drive.gear_ratio,
                "rotor_inertia": j.drive.rotor_inertia,
                "reflected_inertia": j.drive.reflected_inertia(),
                "damping": j.damping,
                "friction": j.friction,
                "limits": j.limits,
                "mimic": j.mimic,
                "axis": [j.axis.x, j.axis.y, j.axis.z],
            })
        })
        .collect();
    let links: Vec<Value> = m
        .bodies
        .iter()
        .map(|b| {
            json!({
                "name": b.name,
                "parent": b.parent.map(|p| m.bodies[p].name.clone()),
                "joint": b.joint.as_ref().map(|j| j.name.clone()),
                "mass": b.inertia.mass,
                "com": [b.inertia.com.x, b.inertia.com.y, b.inertia.com.z],
                "merged_links": b.links.iter().skip(1).map(|(n, _)| n.clone()).collect::<Vec<_>>(),
                "flexible": b.beam.is_some(),
            })
        })
        .collect();
    let flexible: Vec<Value> = m
        .flexible_bodies()
        .filter_map(|(bi, b)| {
            let (beam, modes) = (b.beam.as_ref()?, b.modes.as_ref()?);
            let scale = m.characteristic_deflection(bi);
            Some(json!({
                "name": b.name,
                "length": beam.length,
                "flexural_rigidity_y": beam.flexural_rigidity_y,
                "flexural_rigidity_z": beam.flexural_rigidity_z,
                "mass_per_length": beam.mass_per_length,
                "modes_y": beam.modes_y,
                "modes_z": beam.modes_z,
                "mode_shape": beam.mode_shape,
                "tip_load": { "mass": modes.tip.mass, "inertia_y_modes": modes.tip.inertia[0], "inertia_z_modes": modes.tip.inertia[1] },
                "damping_ratio": beam.damping_ratio,
                "geometric_stiffening": beam.geometric_stiffening,
                "kinematics": beam.kinematics,
                "axis": [modes.axis.x, modes.axis.y, modes.axis.z],
                "frequencies_hz": modes.frequencies.iter().map(|w| hz(*w)).collect::<Vec<_>>(),
                "outboard_mass": m.outboard_mass(bi),
                "deflection_scale_m": scale,
            }))
        })
        .collect();
    let dh = match dh_parameters(m) {
        Ok(t) => json!({ "standard": t.standard, "modified": t.modified }),
        Err(why) => json!({ "none": why }),
    };
    json!({
        "valid": true,
        "robot": m.name,
        "source": r.source,
        "flexibility": r.flexibility_source,
        "gravity": [m.gravity.x, m.gravity.y, m.gravity.z],
        "dof": m.dof(),
        "counts": { "motor": nm, "joint": nj, "modal": nq },
        "coordinates": m.coordinates.names,
        "joints": joints,
        "links": links,
        "flexible_links": flexible,
        "dh": dh,
        "warnings": r.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::sig;

    #[test]
    fn sig_rounds_float_noise_to_six_digits() {
        assert_eq!(sig(734.8199999999999), "734.82");
        assert_eq!(sig(44.28691983122363), "44.2869");
        assert_eq!(sig(14012.770550218525), "14012.8");
        assert_eq!(sig(3_800_000.0), "3800000");
        assert_eq!(sig(7.11), "7.11");
        assert_eq!(sig(0.1), "0.1");
        assert_eq!(sig(-2.5e-6), "-2.5e-6");
        assert_eq!(sig(1.234567e9), "1.23457e9");
        assert_eq!(sig(0.0), "0");
    }
}
