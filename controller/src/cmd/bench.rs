//! `rtik-controller ik-bench`: the standard IK benchmark protocol (TRAC-IK's):
//! n random configurations uniform within the limits, FK, solve from the
//! ready posture; success = error below 1e-5 within a 5 ms budget. Reports
//! success rate, solve-time percentiles (failures included) and mean
//! iterations.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use rtik_kinematics::rng::SplitMix64;
use rtik_kinematics::{
    solve, Goal, JointVector, Method, Model, SolveOptions, SolveStatus, Tolerance,
};

use super::{check_pose_method, load_model, parse_method};

#[derive(clap::Args)]
pub struct Args {
    /// Number of random targets (1 to 100,000,000).
    #[arg(long, default_value_t = 10_000,
          value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
    n: u64,
    /// Seed of the target generator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long, default_value = "lm", value_parser = parse_method)]
    method: Method,
    /// position (3-D) or pose (6-D).
    #[arg(long, default_value = "position", value_parser = ["position", "pose"])]
    task: String,
    #[arg(long)]
    model: Option<PathBuf>,
    #[command(flatten)]
    chain: super::ChainArgs,
    /// Where every solve starts: `ready` (the model's ready posture; a URDF
    /// model's is home) or `mid` (the middle of every joint's limits, as
    /// TRAC-IK's published protocol does).
    #[arg(long, default_value = "ready", value_parser = ["ready", "mid"])]
    start: String,
    /// One JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// The start posture `--start` names.
fn start_posture(model: &Model, start: &str) -> JointVector {
    match start {
        "mid" => {
            let mut q = JointVector::zeros();
            for i in 0..model.dof() {
                q[i] = 0.5 * (model.lower_limits()[i] + model.upper_limits()[i]);
            }
            q
        }
        _ => model.ready(),
    }
}

/// Success threshold of the protocol, on position (length units) and on
/// orientation (radians) alike.
pub const SUCCESS_ERROR: f64 = 1e-5;
/// Time budget of the protocol.
pub const BUDGET: Duration = Duration::from_millis(5);

/// The solve options of the protocol: its tolerance, and restarts until an
/// iteration budget that takes longer than [`BUDGET`] on this machine
/// (10,000 iterations at 0.5 to 1 us each), as TRAC-IK restarts until its
/// time runs out; a solve that converges after the time budget still counts
/// as a failure. An iteration budget rather than a clock keeps every solve
/// a pure function of its inputs.
pub fn protocol_options(method: Method) -> SolveOptions {
    SolveOptions {
        tolerance: Tolerance::both(SUCCESS_ERROR),
        max_iterations: 10_000,
        max_restarts: 10_000,
        ..SolveOptions::with_method(method)
    }
}

#[derive(Debug)]
pub struct BenchResult {
    pub n: usize,
    pub successes: usize,
    pub times_us: Vec<f64>,
    pub iterations: Vec<usize>,
}

pub fn bench(
    model: &Model,
    n: usize,
    seed: u64,
    opts: &SolveOptions,
    pose: bool,
    start: &JointVector,
) -> BenchResult {
    let mut rng = SplitMix64::new(seed);
    let start = &start.as_slice()[..model.dof()];
    let mut res = BenchResult {
        n,
        successes: 0,
        times_us: Vec::with_capacity(n),
        iterations: Vec::with_capacity(n),
    };
    for _ in 0..n {
        let q = model.random_configuration(&mut rng);
        let tip = model.tip(&q);
        let target = if pose {
            Goal::pose_of(&tip)
        } else {
            Goal::Position(tip.p)
        };
        let t0 = Instant::now();
        let sol = solve(model, &target, start, opts);
        let dt = t0.elapsed();
        if sol.status == SolveStatus::Converged && dt <= BUDGET {
            res.successes += 1;
        }
        res.times_us.push(dt.as_secs_f64() * 1e6);
        res.iterations.push(sol.iterations);
    }
    res
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

pub fn run(args: Args) -> Result<ExitCode, String> {
    if args.n == 0 {
        return Err("--n must be at least 1".into());
    }
    let model = load_model(args.model.as_deref(), &args.chain.chain())?;
    let pose = args.task == "pose";
    if pose {
        check_pose_method(args.method, "--task position")?;
    }
    let opts = protocol_options(args.method);
    let start = start_posture(&model, &args.start);
    let res = bench(&model, args.n as usize, args.seed, &opts, pose, &start);
    let mut sorted = res.times_us.clone();
    sorted.sort_by(f64::total_cmp);
    let mean = sorted.iter().sum::<f64>() / sorted.len() as f64;
    let mean_it = res.iterations.iter().sum::<usize>() as f64 / res.n as f64;
    let rate = res.successes as f64 / res.n as f64;
    let (p50, p99, max) = (
        percentile(&sorted, 50.0),
        percentile(&sorted, 99.0),
        sorted[sorted.len() - 1],
    );
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "success_rate": rate, "mean_us": mean, "p50_us": p50, "p99_us": p99, "max_us": max,
                "mean_iterations": mean_it, "n": res.n, "method": args.method.name(), "task": args.task,
                "model": model.name, "seed": args.seed, "start": args.start,
            })
        );
    } else {
        println!(
            "ik-bench: model {}, method {}, task {}, n {}, seed {}, start {}",
            model.name, args.method, args.task, res.n, args.seed, args.start
        );
        println!(
            "  success {:.2}% (error < {:e} within {} ms)",
            rate * 100.0,
            SUCCESS_ERROR,
            BUDGET.as_millis()
        );
        println!("  solve time (us): mean {mean:.2}  p50 {p50:.2}  p99 {p99:.2}  max {max:.2}");
        println!("  mean iterations {mean_it:.2}");
    }
    Ok(ExitCode::SUCCESS)
}
