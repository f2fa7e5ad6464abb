//! `flexkane collide`: check one state of a robot for self-collision and collision with an
//! environment.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use flexkane::collision::{CollisionOptions, CollisionReport, CollisionWorld, PairKind};
use flexkane::kane::Data;
use flexkane::state::NamedState;
use flexkane::study::collisions::{body_poses_world, mesh_resolver, CollisionConfig};
use nalgebra::Isometry3;
use serde_json::json;

use crate::common::{report_load_error, RobotArgs, EXIT_INVALID};

/// Exit code when some pair is in contact.
pub const EXIT_COLLIDING: u8 = 1;

/// Text appended to `flexkane collide --help`.
pub const COLLIDE_EXIT_CODES: &str = "\
Exit codes:
  0  checked: no pair in contact
  1  checked: at least one pair in contact (distance <= 0)
  2  usage error (unknown option, missing argument)
  3  invalid input: the URDF, flexibility, state, environment or SRDF file has errors,
     or a mesh cannot be found or read (the message names the file and the link)";

/// Arguments of `flexkane collide`.
#[derive(Debug, Args)]
pub struct CollideArgs {
    #[command(flatten)]
    pub robot: RobotArgs,
    /// State file: {"q": {name: value}, "v": {...}} as for `dynamics`; names left out are 0
    /// (modal coordinates deform the flexible links).
    #[arg(long, value_name = "S.json")]
    pub state: PathBuf,
    /// Environment YAML: obstacles (box, sphere, cylinder, capsule, half_space, mesh) with poses
    /// and allowed pairs.
    #[arg(long, value_name = "ENV.yaml")]
    pub env: Option<PathBuf>,
    /// SRDF file: its <disable_collisions> pairs are not checked.
    #[arg(long, value_name = "FILE.srdf")]
    pub srdf: Option<PathBuf>,
    /// Replace every mesh by its bounding box (with a warning).
    #[arg(long)]
    pub no_meshes: bool,
    /// Compute every checked pair's distance however far (otherwise pairs farther apart than
    /// --margin are listed as beyond it).
    #[arg(long)]
    pub exact: bool,
    /// Distances are computed for pairs closer than this [m].
    #[arg(long, value_name = "M", default_value_t = CollisionOptions::default().margin)]
    pub margin: f64,
    /// Check parent–child link pairs too (they touch at their joint; excluded by default).
    #[arg(long)]
    pub include_adjacent: bool,
    /// Print JSON: {"in_collision", "colliding": [...], "pairs": [...], "closest", "margin",
    /// "exact_distances", "warnings"}; points in the world frame [m].
    #[arg(long)]
    pub json: bool,
}

fn invalid(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("{msg}");
    ExitCode::from(EXIT_INVALID)
}

/// Run `flexkane collide`.
pub fn run(args: &CollideArgs) -> ExitCode {
    let robot = match args.robot.load() {
        Ok(r) => r,
        Err(e) => return report_load_error(&e),
    };
    let model = &robot.model;
    let (q, _) = match NamedState::from_json_file(&args.state)
        .and_then(|s| s.to_vectors(model, &args.state.display().to_string()))
    {
        Ok(s) => s,
        Err(e) => return invalid(e),
    };
    let config = CollisionConfig {
        env: args.env.clone(),
        srdf: args.srdf.clone(),
        margin: args.margin,
        exact: args.exact,
        no_meshes: args.no_meshes,
        ..CollisionConfig::default()
    };
    if let Err((key, message)) = config.validate() {
        return invalid(format!(
            "error: --{}: {message}",
            key.trim_start_matches("collision.")
        ));
    }
    let env = match config.environment() {
        Ok(e) => e,
        Err(e) => return invalid(format!("error: {e}")),
    };
    let urdf_dir = args
        .robot
        .urdf
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .to_path_buf();
    let resolve = mesh_resolver(&urdf_dir, &args.robot.package_path);
    let options = CollisionOptions {
        exclude_adjacent: !args.include_adjacent,
        ..config.options()
    };
    let mut world = match CollisionWorld::new(model, &robot.geometry, &env, &resolve, options) {
        Ok(w) => w,
        Err(e) => return invalid(format!("error: {e}")),
    };
    for w in world.warnings() {
        eprintln!("warning: {w}");
    }
    let mut data = Data::new(model);
    let mut poses = vec![Isometry3::identity(); model.bodies.len()];
    if let Err(e) = body_poses_world(model, &mut data, &q, &mut poses) {
        return invalid(format!("error: {e}"));
    }
    let warnings = world.warnings().to_vec();
    let report = match world.try_check(&poses, &q) {
        Ok(r) => r,
        Err(e) => return invalid(format!("error: {e}")),
    };
    if args.json {
        let mut out = serde_json::to_value(report).unwrap_or_default();
        out["in_collision"] = json!(report.in_collision());
        out["warnings"] = json!(warnings);
        let text = serde_json::to_string_pretty(&out).unwrap_or_default();
        let _ = writeln!(std::io::stdout(), "{text}");
    } else {
        print_text(&model.name, report);
    }
    if report.in_collision() {
        ExitCode::from(EXIT_COLLIDING)
    } else {
        ExitCode::SUCCESS
    }
}

fn kind(k: PairKind) -> &'static str {
    match k {
        PairKind::SelfCollision => "self",
        PairKind::Environment => "environment",
    }
}

/// The text report (written whole; a closed stdout is not an error worth a panic).
fn print_text(robot: &str, r: &CollisionReport) {
    let mut o = String::new();
    macro_rules! out {
        ($($t:tt)*) => {{
            o.push_str(&format!($($t)*));
            o.push('\n');
        }};
    }
    if r.colliding.is_empty() {
        out!(
            "\"{robot}\": no collision ({} pairs checked)",
            r.pairs.len()
        );
    } else {
        out!("\"{robot}\": {} pair(s) in collision", r.colliding.len());
        out!(
            "  {:<24} {:<24} {:<11} {:>10}  witness points (world) [m]",
            "a",
            "b",
            "kind",
            "depth [m]"
        );
        for c in &r.colliding {
            let (a, b) = (&c.point_a, &c.point_b);
            out!(
                "  {:<24} {:<24} {:<11} {:>10.6}  a ({:.4}, {:.4}, {:.4})  b ({:.4}, {:.4}, {:.4})",
                &*c.link_a,
                &*c.link_b,
                kind(c.kind),
                c.depth,
                a.x,
                a.y,
                a.z,
                b.x,
                b.y,
                b.z
            );
        }
    }
    out!(
        "minimum distance of every checked pair{}:",
        if r.exact_distances {
            String::new()
        } else {
            format!(" (margin {} m; --exact for all)", r.margin)
        }
    );
    out!(
        "  {:<24} {:<24} {:<11} {:>12}",
        "a",
        "b",
        "kind",
        "distance [m]"
    );
    let mut order: Vec<usize> = (0..r.pairs.len()).collect();
    order.sort_by(|&i, &j| {
        let d = |k: usize| r.pairs[k].distance.unwrap_or(f64::INFINITY);
        d(i).total_cmp(&d(j))
    });
    for k in order {
        let p = &r.pairs[k];
        let d = match p.distance {
            Some(d) => format!("{d:>12.6}"),
            None => format!("{:>12}", format!("> {}", r.margin)),
        };
        out!("  {:<24} {:<24} {:<11} {d}", &*p.a, &*p.b, kind(p.kind));
    }
    let _ = std::io::stdout().write_all(o.as_bytes());
}
