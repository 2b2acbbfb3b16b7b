//! Random reachable targets: success rate and settle-time histogram.

use std::path::Path;

use rtik_kinematics::rng::SplitMix64;
use rtik_kinematics::Goal;
use rtik_shared_types::{monotonic_ns, ControllerState, Target};
use serde_json::json;

use super::{Common, Cores};
use crate::measure::{latency_histogram, ms, record};
use crate::report::Report;
use crate::scenario::ScenarioError;
use crate::stall::{split_spans, CatchUp, StallLog, Steal};
use rtik_client::limits::LimitCheck;
use rtik_client::Connection;

/// The scenario's name: its subcommand and report folder.
pub const NAME: &str = "random";

/// Flags of `random`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
    #[arg(long, default_value_t = 100)]
    pub n: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Fail below this success rate.
    #[arg(long, default_value_t = 0.99)]
    pub min_success: f64,
    /// position: the tip's position only; pose: its position and
    /// orientation.
    #[arg(long, default_value = "position", value_parser = ["position", "pose"])]
    pub task: String,
}

impl Args {
    /// What [`run`] takes from these flags.
    pub fn params(&self) -> Params {
        Params {
            n: self.n,
            seed: self.seed,
            min_success: self.min_success,
            // clap lets only `position` and `pose` through.
            task: if self.task == "pose" {
                Task::Pose
            } else {
                Task::Position
            },
            cores: self.common.cores(),
        }
    }
}

/// What a run of `random` takes.
#[derive(Clone, Copy, Debug)]
pub struct Params {
    /// Targets to send.
    pub n: usize,
    /// The seed of the random configurations.
    pub seed: u64,
    /// Fail below this success rate.
    pub min_success: f64,
    pub task: Task,
    pub cores: Cores,
}

/// What each target asks of the tip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Task {
    /// Its position only.
    Position,
    /// Its position and orientation.
    Pose,
}

impl Task {
    /// Its `--task` value, as the report names it.
    pub fn name(self) -> &'static str {
        match self {
            Task::Position => "position",
            Task::Pose => "pose",
        }
    }
}

/// FK of configurations uniform within the controller's model's limits
/// (its tip position, or its whole pose), sent one after another: success
/// rate and settle time.
pub fn run(conn: &mut Connection, params: &Params, out: &Path) -> Result<Report, ScenarioError> {
    let &Params {
        n,
        seed,
        min_success,
        task,
        cores,
    } = params;
    let pose = task == Task::Pose;
    let mut r = Report::new(out, NAME, &conn.instance);
    let mut stalls = StallLog::new(super::period_ns(conn));
    let steal = Steal::start(cores.controller, cores.client);
    let mut settles: Vec<(u64, u64, f64)> = Vec::new();
    // Random targets from the controller's own model.
    let model = conn.model().clone();
    let mut rng = SplitMix64::new(seed);
    let mut settle = latency_histogram();
    let (mut converged, mut other) = (0usize, Vec::new());
    // Every command is checked against the limits the controller announced.
    let period_s = super::period_ns(conn) as f64 * 1e-9;
    let mut check = LimitCheck::new(conn.limits().clone(), period_s);
    for _ in 0..n {
        let tip = model.tip(&model.random_configuration(&mut rng));
        let p = tip.p;
        let seq = conn.next_sequence();
        let sent = monotonic_ns();
        let target = match Goal::pose_of(&tip) {
            Goal::Pose { orientation: o, .. } if pose => {
                Target::pose(seq, sent, [p.x, p.y, p.z], [o.w, o.i, o.j, o.k])
            }
            _ => Target::position(seq, sent, [p.x, p.y, p.z]),
        };
        conn.send(target)?;
        let me = conn.client_id();
        let done = conn.wait_command(|c| {
            stalls.command(c.command.deadline_ns, c.command.publish_ns);
            check.push(&c.command);
            c.command.serves(me, seq)
                && matches!(
                    c.state,
                    ControllerState::Converged | ControllerState::Unreachable
                )
        })?;
        if done.state == ControllerState::Converged {
            converged += 1;
            record(&mut settle, done.receive_ns - sent);
            settles.push((
                sent,
                done.receive_ns,
                (done.receive_ns - sent) as f64 * 1e-6,
            ));
        } else {
            let c = &done.command;
            other.push(json!({
                "target": [p.x, p.y, p.z],
                "position_error": c.position_error,
                "orientation_error": c.orientation_error,
            }));
        }
    }
    let rate = converged as f64 / n.max(1) as f64;
    r.line(format!("random on instance `{}`: {n} reachable {} targets (seed {seed}), {converged} converged ({:.2}%)", conn.instance, task.name(), rate * 100.0));
    r.line(format!(
        "  settle time p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        ms(settle.value_at_quantile(0.5)),
        ms(settle.value_at_quantile(0.99)),
        ms(settle.max())
    ));
    // Settle times over the targets no stall of the machine touched (no
    // bound: reported, not judged; convergence does not depend on time).
    let f = split_spans(&settles, stalls.stalls(), CatchUp::default());
    r.figure("settle", "ms", &f, None);
    r.machine(&stalls, &steal);
    r.limits(&check);
    if rate < min_success {
        r.fail(format!(
            "success {:.2}% below {:.2}%",
            rate * 100.0,
            min_success * 100.0
        ));
    }
    r.value("n", json!(n));
    r.value("seed", json!(seed));
    r.value("task", json!(task.name()));
    r.value("success_rate", json!(rate));
    r.value("not_converged", json!(other));
    r.histogram_plotted(
        "settle_time",
        "settle time by percentile (random targets)",
        "settle",
        settle,
    );
    Ok(r)
}
