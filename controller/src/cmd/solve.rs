//! `rtik-controller solve`: IK for one target or a file of targets.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use nalgebra::{Quaternion, Vector3};
use rtik_kinematics::{solve, Goal, Method, SolveOptions, SolveStatus, Tolerance};

use super::{check_pose_method, load_model, parse_method, parse_start, solution_json};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Step method: seed (the paper's), dls, lm.
    #[arg(long, default_value = "lm", value_parser = parse_method)]
    method: Method,
    /// Start posture: home, ready, or Q1,...,Qn in radians.
    #[arg(long, default_value = "home")]
    from: String,
    /// Robot model (.toml or .urdf); the built-in seed arm when not given.
    #[arg(long)]
    model: Option<PathBuf>,
    #[command(flatten)]
    chain: super::ChainArgs,
    /// Converged when the tip is within this distance of the target, in the
    /// model's length unit.
    #[arg(long, default_value_t = 1e-9, value_parser = positive)]
    position_tolerance: f64,
    /// Pose targets: converged when the tip's orientation is within this
    /// angle of the target's, radians.
    #[arg(long, default_value_t = 1e-9, value_parser = positive)]
    orientation_tolerance: f64,
    /// One JSON object per target on stdout.
    #[arg(long)]
    json: bool,
    /// Target orientation as a unit quaternion W,X,Y,Z: solves the full pose.
    #[arg(long, value_name = "W,X,Y,Z")]
    orientation: Option<String>,
    /// A file of targets, one `x y z` per line; `#` starts a comment.
    #[arg(long, conflicts_with = "xyz")]
    targets: Option<PathBuf>,
    /// Target position.
    #[arg(num_args = 3, value_names = ["X", "Y", "Z"], required_unless_present = "targets")]
    xyz: Vec<f64>,
}

/// Reads a targets file: one `x y z` per line, `#` comments, blank lines
/// ignored. Errors name the file and line.
pub fn read_targets(path: &Path) -> Result<Vec<[f64; 3]>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("targets file {}: {e}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let body = line.split('#').next().unwrap_or("").trim();
        if body.is_empty() {
            continue;
        }
        let fields: Vec<&str> = body.split_whitespace().collect();
        let parsed: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
        match parsed {
            Ok(v) if v.len() == 3 => out.push([v[0], v[1], v[2]]),
            _ => {
                return Err(format!(
                    "targets file {} line {}: `{}`: expected three numbers `x y z`",
                    path.display(),
                    i + 1,
                    body
                ))
            }
        }
    }
    Ok(out)
}

/// A tolerance: a finite number above zero.
fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("`{s}`: expected a number above 0, such as 1e-6")),
    }
}

fn parse_quaternion(s: &str) -> Result<Quaternion<f64>, String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if v.len() == 4 => Ok(Quaternion::new(v[0], v[1], v[2], v[3])),
        _ => Err(format!(
            "--orientation {s}: expected W,X,Y,Z (four numbers)"
        )),
    }
}

pub fn run(args: Args) -> Result<ExitCode, String> {
    let model = load_model(args.model.as_deref(), &args.chain.chain())?;
    let start = parse_start(&model, &args.from)?;
    let targets = match &args.targets {
        Some(path) => read_targets(path)?,
        None => vec![[args.xyz[0], args.xyz[1], args.xyz[2]]],
    };
    let orientation = args
        .orientation
        .as_deref()
        .map(parse_quaternion)
        .transpose()?;
    if orientation.is_some() {
        check_pose_method(args.method, "leave out --orientation")?;
    }
    let opts = SolveOptions {
        tolerance: Tolerance {
            position: args.position_tolerance,
            orientation: args.orientation_tolerance,
        },
        ..SolveOptions::with_method(args.method)
    };
    let mut all_converged = true;
    for t in targets {
        let position = Vector3::from(t);
        let target = match orientation {
            Some(q) => Goal::Pose {
                position,
                orientation: q,
            },
            None => Goal::Position(position),
        };
        let sol = solve(&model, &target, &start, &opts);
        all_converged &= sol.status == SolveStatus::Converged;
        if args.json {
            println!("{}", solution_json(&model, t, &sol));
        } else {
            let q_deg: Vec<String> = sol.q.as_slice()[..model.dof()]
                .iter()
                .map(|x| format!("{:.3}", x.to_degrees()))
                .collect();
            match sol.status {
                SolveStatus::Invalid(reason) => println!(
                    "target ({}, {}, {}): invalid: {reason}",
                    t[0], t[1], t[2]
                ),
                _ => println!(
                    "target ({}, {}, {}): {} after {} iterations, tip ({:.6}, {:.6}, {:.6}), position error {:.3e}, orientation error {:.3e} rad\n  q (deg) = [{}]",
                    t[0],
                    t[1],
                    t[2],
                    sol.status.name(),
                    sol.iterations,
                    sol.tip.p.x,
                    sol.tip.p.y,
                    sol.tip.p.z,
                    sol.position_error,
                    sol.orientation_error,
                    q_deg.join(", ")
                ),
            }
        }
    }
    Ok(if all_converged {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
