//! The scenarios. Each fills a [`Report`] and ends with a verdict.

pub mod pingpong;

use std::path::Path;
use std::time::Duration;

use nalgebra::Vector3;
use rtik::kinematics::{Method, Model, SolveOptions};
use rtik_shared_types::{monotonic_ns, ControllerState, Target};
use serde_json::json;

use crate::connection::{ClientError, Connection};
use crate::report::{latency_histogram, record, Report};

/// Pins the calling thread (the receive loop) to `cpu`.
pub fn pin(cpu: Option<usize>) {
    if let Some(c) = cpu {
        core_affinity::set_for_current(core_affinity::CoreId { id: c });
    }
}

fn state_of(s: u32) -> ControllerState {
    ControllerState::from_u32(s).unwrap_or(ControllerState::Holding)
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

/// The paper's 13 runs over IPC, in order, each from where the previous one
/// left the arm (a fresh controller starts at home); the `seed` method's
/// offline result from home beside it.
pub fn table1(conn: &mut Connection, out: &Path) -> Result<Report, ClientError> {
    let mut r = Report::new(out, "table1", &conn.instance);
    let offline =
        rtik::table1::run_all(&Model::seed_arm(), &SolveOptions::with_method(Method::Seed));
    let mut settle = latency_histogram();
    let mut rows = Vec::new();
    r.line(format!("table1 over IPC on instance `{}`", conn.instance));
    r.line(format!(
        "{:>3}  {:<24} {:<24} {:<24} {:>9} {:<12} {:>10} | {:<24}",
        "run", "desired", "achieved", "paper", "error", "state", "settle ms", "seed offline (home)"
    ));
    let fmt = |v: [f64; 3]| format!("({:6.2}, {:6.2}, {:6.2})", v[0], v[1], v[2]);
    let mut tips = Vec::new();
    for (run, seed) in rtik::table1::RUNS.iter().zip(&offline) {
        let seq = conn.next_sequence();
        let sent = monotonic_ns();
        conn.send(Target::position(seq, sent, run.target))?;
        let done = conn.wait_command(|c| {
            c.command.target_sequence == seq
                && matches!(
                    state_of(c.command.state),
                    ControllerState::Converged | ControllerState::Unreachable
                )
        })?;
        let settle_ns = done.receive_ns - sent;
        record(&mut settle, settle_ns);
        let c = done.command;
        let state = state_of(c.state);
        let seed_tip = [seed.1.tip.p.x, seed.1.tip.p.y, seed.1.tip.p.z];
        r.line(format!(
            "{:>3}  {:<24} {:<24} {:<24} {:>9.2e} {:<12} {:>10.1} | {:<24} {:.2e}",
            run.number,
            fmt(run.target),
            fmt(c.tip),
            fmt(run.paper),
            c.task_error,
            state.name(),
            settle_ns as f64 * 1e-6,
            fmt(seed_tip),
            seed.1.error
        ));
        if run.inside() {
            if state != ControllerState::Converged || c.task_error >= 1e-6 {
                r.fail(format!(
                    "run {}: inside the ball but {} (error {:e})",
                    run.number,
                    state.name(),
                    c.task_error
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
        rows.push(json!({
            "run": run.number, "desired": run.target, "achieved": c.tip, "paper": run.paper,
            "error": c.task_error, "state": state.name(), "settle_ns": settle_ns,
            "q": c.q[..c.joint_count as usize].to_vec(),
            "seed_offline": {"tip": seed_tip, "error": seed.1.error, "status": seed.1.status.name()},
        }));
    }
    let same = (Vector3::from(tips[11]) - Vector3::from(tips[12])).norm();
    if same > 1e-6 {
        r.fail(format!("runs 12 and 13 differ by {same:e}"));
    }
    r.histogram("settle_time", settle);
    r.value("runs", json!(rows));
    Ok(r)
}

/// Latency: IPC (command publish to receive), reaction (target's intended
/// send time to the first command serving it) and settle (to converged),
/// from CLOCK_MONOTONIC stamps, with targets on a fixed schedule; the
/// controller's own lateness and compute time from Status; and a raw
/// iceoryx2 ping-pong of the same payload size as the baseline.
pub fn latency(
    conn: &mut Connection,
    duration: Duration,
    out: &Path,
    echo_cpu: usize,
) -> Result<Report, ClientError> {
    let mut r = Report::new(out, "latency", &conn.instance);
    let baseline = pingpong::measure(
        &format!("{}-pingpong-{}", conn.instance, std::process::id()),
        echo_cpu,
        20_000,
    )
    .map_err(ClientError::Transport)?;
    let (mut ipc, mut reaction, mut settle) = (
        latency_histogram(),
        latency_histogram(),
        latency_histogram(),
    );
    let interval_ns = 50_000_000; // a target every 50 ms
    let start = monotonic_ns();
    let end = start + duration.as_nanos() as u64;
    let mut next_send = start;
    let (mut last_tick, mut missed, mut commands) = (None::<u64>, 0u64, 0u64);
    // (sequence, intended send time, reacted, settled)
    let mut pending: Vec<(u64, u64, bool, bool)> =
        Vec::with_capacity(1 + (duration.as_secs() as usize + 1) * 20);
    let mut k = 0u64;
    while monotonic_ns() < end {
        let now = monotonic_ns();
        if now >= next_send {
            let seq = conn.next_sequence();
            let a = k as f64 * 0.7;
            let p = [20.0 + 2.0 * a.cos(), 2.0 * a.sin(), 30.0];
            // Stamped with the intended send time: no coordinated omission.
            conn.send(Target::position(seq, next_send, p))?;
            pending.push((seq, next_send, false, false));
            k += 1;
            next_send += interval_ns;
        }
        let Some(rcv) = conn.poll_command()? else {
            std::hint::spin_loop();
            continue;
        };
        let c = rcv.command;
        commands += 1;
        record(&mut ipc, rcv.receive_ns.saturating_sub(c.publish_ns));
        if let Some(t) = last_tick {
            missed += c.tick.saturating_sub(t + 1);
        }
        last_tick = Some(c.tick);
        if let Some(p) = pending.iter_mut().find(|p| p.0 == c.target_sequence) {
            if !p.2 {
                p.2 = true;
                record(&mut reaction, rcv.receive_ns.saturating_sub(p.1));
            }
            if !p.3 && state_of(c.state) == ControllerState::Converged {
                p.3 = true;
                record(&mut settle, rcv.receive_ns.saturating_sub(p.1));
            }
        }
    }
    let status = conn.poll_status().unwrap_or_default();
    let ratio = ipc.value_at_quantile(0.5) as f64 / baseline.value_at_quantile(0.5).max(1) as f64;
    r.line(format!(
        "latency on instance `{}` for {duration:?}: {commands} commands, {missed} missed tick(s)",
        conn.instance
    ));
    let row = |name: &str, h: &hdrhistogram::Histogram<u64>| {
        format!(
            "  {name:<34} p50 {:9.2}  p99 {:9.2}  p99.9 {:9.2}  max {:9.2} us  (n = {})",
            us(h.value_at_quantile(0.5)),
            us(h.value_at_quantile(0.99)),
            us(h.value_at_quantile(0.999)),
            us(h.max()),
            h.len()
        )
    };
    r.line(row("ipc (publish -> receive)", &ipc));
    r.line(row("baseline ping-pong (one way)", &baseline));
    r.line(row("reaction (send -> first command)", &reaction));
    r.line(row("settle (send -> converged)", &settle));
    r.line(format!(
        "  controller lateness p50 {:.1} p99 {:.1} p99.9 {:.1} max {:.1} us; compute p50 {:.1} p99 {:.1} max {:.1} us; overruns {}",
        us(status.lateness.p50_ns), us(status.lateness.p99_ns), us(status.lateness.p999_ns), us(status.lateness.max_ns),
        us(status.compute.p50_ns), us(status.compute.p99_ns), us(status.compute.max_ns), status.overruns
    ));
    r.line(format!(
        "  ipc p50 / baseline p50 = {ratio:.2} (goal: within 2x)"
    ));
    if missed > 0 {
        r.fail(format!("{missed} command tick(s) missed"));
    }
    if reaction.is_empty() {
        r.fail("no target was served");
    }
    let p = |p: &rtik_shared_types::Percentiles| json!({"p50": p.p50_ns, "p99": p.p99_ns, "p999": p.p999_ns, "max": p.max_ns});
    r.value("commands", json!(commands));
    r.value("missed_ticks", json!(missed));
    r.value("ipc_over_baseline_p50", json!(ratio));
    r.value("controller_lateness_ns", p(&status.lateness));
    r.value("controller_compute_ns", p(&status.compute));
    r.value("controller_overruns", json!(status.overruns));
    r.histogram("ipc_latency", ipc);
    r.histogram("baseline_pingpong", baseline);
    r.histogram("reaction_latency", reaction);
    r.histogram("settle_time", settle);
    Ok(r)
}
