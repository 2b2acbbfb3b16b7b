//! The paper's 13 runs over IPC, with the `seed` method's offline result.

use std::path::Path;

use nalgebra::Vector3;
use rtik_kinematics::{Method, Model, SolveOptions};
use rtik_shared_types::{monotonic_ns, ControllerState, Target};
use serde_json::json;

use super::{wait_finished, Common, Cores};
use crate::measure::{latency_histogram, ms, record};
use crate::plot::Pose;
use crate::report::Report;
use crate::scenario::ScenarioError;
use crate::stall::{split_spans, CatchUp, StallLog, Steal};
use rtik_client::Connection;

/// The scenario's name: its subcommand and report folder.
pub const NAME: &str = "table1";

/// Flags of `table1`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
}

impl Args {
    /// What [`run`] takes from these flags.
    pub fn params(&self) -> Params {
        Params {
            cores: self.common.cores(),
        }
    }
}

/// What a run of `table1` takes: the runs themselves are fixed (the
/// paper's), so only where it runs.
#[derive(Clone, Copy, Debug)]
pub struct Params {
    pub cores: Cores,
}

/// The 13 runs in order, each from where the previous one left the arm (a
/// fresh controller starts at home); the `seed` method's offline result from
/// home beside it.
pub fn run(conn: &mut Connection, params: &Params, out: &Path) -> Result<Report, ScenarioError> {
    if !is_seed_arm(conn.model()) {
        return Err(ScenarioError::Unsupported(format!(
            "table1 is the seed paper's experiment on its 8-joint arm; the controller on `{}` runs `{}` ({} joints): start one on the seed arm (the default model), or use `random` or `track`",
            conn.instance,
            conn.model().name,
            conn.model().dof()
        )));
    }
    let mut r = Report::new(out, NAME, &conn.instance);
    let mut stalls = StallLog::new(super::period_ns(conn));
    let steal = Steal::start(params.cores.controller, params.cores.client);
    let mut settles: Vec<(u64, u64, f64)> = Vec::new();
    // Every command against the limits the controller announced.
    let mut limits = super::limit_check(conn);
    let offline = rtik_kinematics::table1::run_all(
        &Model::seed_arm(),
        &SolveOptions::with_method(Method::Seed),
    );
    let mut settle = latency_histogram();
    let mut rows = Vec::new();
    r.line(format!("table1 over IPC on instance `{}`", conn.instance));
    r.line(format!(
        "{:>3}  {:<24} {:<24} {:<24} {:>9} {:<12} {:>10} | {:<24}",
        "run",
        "desired",
        "achieved",
        "paper",
        "pos error",
        "state",
        "settle ms",
        "seed offline (home)"
    ));
    let fmt = |v: [f64; 3]| format!("({:6.2}, {:6.2}, {:6.2})", v[0], v[1], v[2]);
    let mut tips = Vec::new();
    let model = conn.model().clone();
    let seed_arm = true;
    let mut poses = Vec::new();
    for (run, seed) in rtik_kinematics::table1::RUNS.iter().zip(&offline) {
        let seq = conn.next_sequence();
        let sent = monotonic_ns();
        conn.send(Target::position(seq, sent, run.target))?;
        let done = wait_finished(conn, seq, &mut stalls, &mut limits)?;
        let settle_ns = done.receive_ns - sent;
        record(&mut settle, settle_ns);
        settles.push((sent, done.receive_ns, settle_ns as f64 * 1e-6));
        let c = done.command;
        let state = done.state;
        let seed_tip = [seed.1.tip.p.x, seed.1.tip.p.y, seed.1.tip.p.z];
        r.line(format!(
            "{:>3}  {:<24} {:<24} {:<24} {:>9.2e} {:<12} {:>10.1} | {:<24} {:.2e}",
            run.number,
            fmt(run.target),
            fmt(c.tip),
            fmt(run.paper),
            c.position_error,
            state.name(),
            ms(settle_ns),
            fmt(seed_tip),
            seed.1.position_error
        ));
        if run.inside() {
            if state != ControllerState::Converged || c.position_error >= 1e-6 {
                r.fail(format!(
                    "run {}: inside the ball but {} (position error {:e})",
                    run.number,
                    state.name(),
                    c.position_error
                ));
            }
        } else {
            let off = (Vector3::from(c.tip) - run.nearest_reachable()).norm();
            if state != ControllerState::Unreachable || off >= 1e-3 {
                r.fail(format!(
                    "run {}: outside the ball but {} ({off:.2e} from the nearest point)",
                    run.number,
                    state.name()
                ));
            }
        }
        tips.push(c.tip);
        if seed_arm {
            if let Some(q) = model.joint_vector(&c.q[..c.joint_count as usize]) {
                let chain = model.forward(&q);
                let mut points: Vec<[f64; 3]> = chain.origins[..model.dof()]
                    .iter()
                    .map(|o| [o.x, o.y, o.z])
                    .collect();
                points.dedup();
                points.push(c.tip);
                poses.push(Pose {
                    label: format!(
                        "run {}: {} ({:.2e})",
                        run.number,
                        state.name(),
                        c.position_error
                    ),
                    points,
                    target: run.target,
                });
            }
        }
        rows.push(json!({
            "run": run.number, "desired": run.target, "achieved": c.tip, "paper": run.paper,
            "position_error": c.position_error, "orientation_error": c.orientation_error,
            "state": state.name(), "settle_ns": settle_ns,
            "q": c.q[..c.joint_count as usize].to_vec(),
            "seed_offline": {"tip": seed_tip, "error": seed.1.position_error, "status": seed.1.status.name()},
        }));
    }
    let same = (Vector3::from(tips[11]) - Vector3::from(tips[12])).norm();
    if same > 1e-6 {
        r.fail(format!("runs 12 and 13 differ by {same:e}"));
    }
    if !poses.is_empty() {
        r.svg(
            "arm_poses",
            crate::plot::arm_poses(
                "Table I over IPC: the arm at each run's end (x = target)",
                &poses,
                56.0,
            ),
        );
    }
    r.histogram("settle_time", settle);
    r.value("runs", json!(rows));
    // Settle times over the runs no stall of the machine touched (reported,
    // not judged: the states and end points are what table1 checks).
    let f = split_spans(&settles, stalls.stalls(), CatchUp::default());
    r.figure("settle", "ms", &f, None);
    r.machine(&stalls, &steal);
    r.limits(&limits);
    Ok(r)
}

/// Whether `m` is the seed arm: 8 joints, its limits, and the built-in arm's
/// FK at a few configurations (a model file of it passes too).
pub(super) fn is_seed_arm(m: &Model) -> bool {
    let seed = Model::seed_arm();
    if m.dof() != 8
        || m.lower_limits() != seed.lower_limits()
        || m.upper_limits() != seed.upper_limits()
    {
        return false;
    }
    let mut rng = rtik_kinematics::rng::SplitMix64::new(3);
    (0..20).all(|_| {
        let q = seed.random_configuration(&mut rng);
        (seed.tip_position(&q) - m.tip_position(&q)).norm() < 1e-9
    })
}
