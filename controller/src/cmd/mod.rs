//! The controller binary's subcommands. Each parses its arguments, calls the
//! pure library, and prints.

pub mod bench;
pub mod run;
pub mod solve;
pub mod table1;
pub mod timing;

use std::path::Path;

use rtik_kinematics::{Method, Model, Solution, UrdfChain};

/// `--model FILE`, or the built-in seed arm.
pub fn load_model(path: Option<&Path>, chain: &UrdfChain) -> Result<Model, String> {
    match path {
        None if *chain != UrdfChain::default() => {
            Err("--base-link and --tip-link choose the chain of a URDF model: give one with --model FILE.urdf".into())
        }
        None => Ok(Model::seed_arm()),
        Some(p) => Model::from_file(p, chain).map_err(|e| e.to_string()),
    }
}

/// `--base-link` and `--tip-link` of the offline commands.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct ChainArgs {
    /// URDF models: the chain's first link [default: the tree's root].
    #[arg(long, value_name = "LINK")]
    pub base_link: Option<String>,
    /// URDF models: the chain's last link [default: the one leaf below the base].
    #[arg(long, value_name = "LINK")]
    pub tip_link: Option<String>,
}

impl ChainArgs {
    pub fn chain(&self) -> UrdfChain {
        UrdfChain {
            base_link: self.base_link.clone(),
            tip_link: self.tip_link.clone(),
        }
    }
}

/// `--from home|ready|Q1,...,Qn`: the start posture, read as `run --start`
/// reads it (degrees for revolute joints).
pub fn parse_start(model: &Model, from: &str) -> Result<Vec<f64>, String> {
    let start: rtik_controller::config::StartPosture =
        from.parse().map_err(|e| format!("--from {e}"))?;
    let q = start
        .joints(model)
        .map_err(|allowed| format!("--from {from}: must be {allowed}"))?;
    Ok(q.as_slice()[..model.dof()].to_vec())
}

/// `--method NAME`: the names and the error (which lists them) come from
/// `Method`'s `FromStr`.
pub fn parse_method(s: &str) -> Result<Method, String> {
    s.parse()
        .map_err(|e: rtik_kinematics::UnknownName| e.to_string())
}

/// A pose task under `--method`: refused up front when the method solves
/// position targets only, saying what to use instead (`or_else`: the
/// command's way to a position task).
pub fn check_pose_method(method: Method, or_else: &str) -> Result<(), String> {
    if method.solves_pose() {
        return Ok(());
    }
    Err(format!(
        "the {method} method solves position targets only; use --method {} for pose targets, or {or_else}",
        Method::pose_methods()
    ))
}

/// A solution as the JSON object of `solve --json`.
pub fn solution_json(model: &Model, target: [f64; 3], sol: &Solution) -> serde_json::Value {
    let finite_or_null = |x: f64| {
        if x.is_finite() {
            serde_json::json!(x)
        } else {
            serde_json::Value::Null
        }
    };
    let mut obj = serde_json::json!({
        "target": target.iter().map(|&x| finite_or_null(x)).collect::<Vec<_>>(),
        "status": sol.status.name(),
        "q": sol.q.as_slice()[..model.dof()].to_vec(),
        "tip": [sol.tip.p.x, sol.tip.p.y, sol.tip.p.z],
        "position_error": finite_or_null(sol.position_error),
        "orientation_error": finite_or_null(sol.orientation_error),
        "iterations": sol.iterations,
    });
    if let rtik_kinematics::SolveStatus::Invalid(reason) = sol.status {
        obj["reason"] = serde_json::json!(reason.to_string());
        obj["q"] = serde_json::Value::Null;
        obj["tip"] = serde_json::Value::Null;
    }
    obj
}
