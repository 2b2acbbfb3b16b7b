//! IPC, reaction and settle latency, controller timing, ping-pong baseline.

use std::path::Path;
use std::time::Duration;

use rtik_shared_types::{monotonic_ns, ControllerState, Percentiles, Target, TickGaps};
use serde_json::json;

use super::{pingpong, Common, Cores};
use crate::measure::{check_stream, latency_histogram, percentile_row, record, us};
use crate::report::Report;
use crate::scenario::ScenarioError;
use crate::stall::{split, CatchUp, StallLog, Steal};
use rtik_client::Connection;

/// The scenario's name: its subcommand and report folder.
pub const NAME: &str = "latency";

/// A target every 300 ms: a 2-unit step within the joint limits
/// (acceleration and jerk too) settles in 0.1 to 0.2 s, and targets this
/// far apart are goals of their own, not a stream.
const TARGET_INTERVAL_NS: u64 = 300_000_000;

/// Flags of `latency`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
    /// Seconds to measure (each path).
    #[arg(long, default_value_t = 10.0, value_parser = super::seconds)]
    pub duration: f64,
    /// Measure the same again through this instance, a bridge's mirror of
    /// `--instance` (`rtik-bridge mirror`), and report it beside the
    /// shared-memory path.
    #[arg(long)]
    pub via: Option<String>,
}

impl Args {
    /// What [`run`] takes from these flags.
    pub fn params(&self) -> Params {
        Params {
            duration: self.duration,
            via: self.via.clone(),
            cores: self.common.cores(),
            heartbeat: self.common.heartbeat(),
        }
    }
}

/// What a run of `latency` takes.
#[derive(Clone, Debug)]
pub struct Params {
    /// Seconds to measure (each path).
    pub duration: f64,
    /// A bridge's mirror of the instance to measure through as well.
    pub via: Option<String>,
    /// The ping-pong baseline's echo side runs on the controller's core.
    pub cores: Cores,
    /// The heartbeat timeout of the connection to `via`.
    pub heartbeat: Duration,
}

/// A target's progress: (sequence, intended send time, reacted, settled).
type Pending = (u64, u64, bool, bool);

/// One path's figures: through shared memory, or through a bridge.
struct PathFigures {
    ipc: hdrhistogram::Histogram<u64>,
    reaction: hdrhistogram::Histogram<u64>,
    settle: hdrhistogram::Histogram<u64>,
    reaction_at: Vec<(u64, f64)>,
    settle_at: Vec<(u64, f64)>,
    ticks: TickGaps,
    commands: u64,
    stalls: StallLog,
    limits: rtik_client::limits::LimitCheck,
}

/// Targets on the fixed schedule for `duration` through `conn`, and
/// every command that comes back.
fn measure(conn: &mut Connection, duration: Duration) -> Result<PathFigures, ScenarioError> {
    let mut f = PathFigures {
        ipc: latency_histogram(),
        reaction: latency_histogram(),
        settle: latency_histogram(),
        reaction_at: Vec::new(),
        settle_at: Vec::new(),
        ticks: TickGaps::default(),
        commands: 0,
        stalls: StallLog::new(super::period_ns(conn)),
        // Every command against the limits the controller announced.
        limits: super::limit_check(conn),
    };
    // Commands published before the measurement (while the baseline ran,
    // or the other path was measured) wait in the subscriber's buffer:
    // taken now, their age is not an IPC latency.
    while conn.poll_command()?.is_some() {}
    let start = monotonic_ns();
    let end = start + duration.as_nanos() as u64;
    let mut next_send = start;
    let mut pending: Vec<Pending> = Vec::with_capacity(1 + (duration.as_secs() as usize + 1) * 20);
    let mut k = 0u64;
    while monotonic_ns() < end {
        let now = monotonic_ns();
        if now >= next_send {
            f.stalls.late(next_send, now);
            let seq = conn.next_sequence();
            let a = k as f64 * 0.7;
            let p = [20.0 + 2.0 * a.cos(), 2.0 * a.sin(), 30.0];
            // Stamped with the intended send time: no coordinated omission.
            conn.send(Target::position(seq, next_send, p))?;
            pending.push((seq, next_send, false, false));
            k += 1;
            next_send += TARGET_INTERVAL_NS;
        }
        let Some(rcv) = conn.poll_command()? else {
            std::hint::spin_loop();
            continue;
        };
        let c = rcv.command;
        f.commands += 1;
        record(&mut f.ipc, rcv.receive_ns.saturating_sub(c.publish_ns));
        f.ticks.see(c.tick);
        f.limits.push(&c);
        f.stalls.command(c.deadline_ns, c.publish_ns);
        // The client off its core: commands wait in its buffer.
        f.stalls.late(c.publish_ns, rcv.receive_ns);
        if let Some(p) = pending.iter_mut().find(|p| p.0 == c.target_sequence) {
            if !p.2 {
                p.2 = true;
                let ns = rcv.receive_ns.saturating_sub(p.1);
                record(&mut f.reaction, ns);
                f.reaction_at.push((rcv.receive_ns, ns as f64 * 1e-6));
            }
            if !p.3 && rcv.state == ControllerState::Converged {
                p.3 = true;
                let ns = rcv.receive_ns.saturating_sub(p.1);
                record(&mut f.settle, ns);
                f.settle_at.push((rcv.receive_ns, ns as f64 * 1e-6));
            }
        }
    }
    Ok(f)
}

/// Latency: IPC (command publish to receive), reaction (target's intended
/// send time to the first command serving it) and settle (to converged),
/// from CLOCK_MONOTONIC stamps, with targets on a fixed schedule; the
/// controller's own lateness and compute time from Status; and a raw
/// iceoryx2 ping-pong of the same payload size as the baseline, its echo
/// side on the controller's core. With `--via`, the same again through a
/// bridge's mirror of the instance (`rtik-bridge mirror`), reported beside
/// the shared-memory path.
pub fn run(conn: &mut Connection, params: &Params, out: &Path) -> Result<Report, ScenarioError> {
    let duration = Duration::from_secs_f64(params.duration);
    let cores = params.cores;
    let mut r = Report::new(out, NAME, &conn.instance);
    let baseline = pingpong::measure(
        &format!("{}-pingpong-{}", conn.instance, std::process::id()),
        cores.controller,
        20_000,
    )
    .map_err(ScenarioError::Output)?;
    let steal = Steal::start(cores.controller, cores.client);
    let local = measure(conn, duration)?;
    let bridged = match &params.via {
        Some(via) => {
            let mut b = Connection::open(via, params.heartbeat)?;
            if b.model_hash() != conn.model_hash() {
                return Err(ScenarioError::Input(format!(
                    "instance `{via}` has another model than `{}`: --via names the bridge's mirror of this instance",
                    conn.instance
                )));
            }
            Some((via.clone(), measure(&mut b, duration)?))
        }
        None => None,
    };
    let PathFigures {
        ipc,
        reaction,
        settle,
        reaction_at,
        settle_at,
        ticks,
        commands,
        stalls,
        limits,
    } = local;
    let missed = ticks.missed;
    let status = conn.poll_status().unwrap_or_default();
    let ratio = ipc.value_at_quantile(0.5) as f64 / baseline.value_at_quantile(0.5).max(1) as f64;
    r.line(format!(
        "latency on instance `{}` for {duration:?}: {commands} commands, {missed} missed tick(s)",
        conn.instance
    ));
    r.line(percentile_row("ipc (publish -> receive)", &ipc));
    r.line(percentile_row("baseline ping-pong (one way)", &baseline));
    r.line(percentile_row(
        "reaction (send -> first command)",
        &reaction,
    ));
    r.line(percentile_row("settle (send -> converged)", &settle));
    // The same two figures over the targets no stall of the machine
    // touched (no bound: they are reported, not judged).
    let catch_up = CatchUp::default();
    for (name, samples) in [("reaction", &reaction_at), ("settle", &settle_at)] {
        let f = split(samples, stalls.stalls(), catch_up);
        r.figure(name, "ms", &f, None);
    }
    r.machine(&stalls, &steal);
    r.line(format!(
        "  controller lateness p50 {:.1} p99 {:.1} p99.9 {:.1} max {:.1} us; compute p50 {:.1} p99 {:.1} max {:.1} us; overruns {}",
        us(status.lateness.p50_ns), us(status.lateness.p99_ns), us(status.lateness.p999_ns), us(status.lateness.max_ns),
        us(status.compute.p50_ns), us(status.compute.p99_ns), us(status.compute.max_ns), status.overruns
    ));
    r.line(ratio_line(ratio));
    check_stream(&mut r, missed, 0);
    r.limits(&limits);
    if let Some((via, b)) = &bridged {
        report_bridged(&mut r, via, b, &ipc, &reaction, &steal);
    }
    if reaction.is_empty() {
        r.fail("no target was served");
    }
    let p = |p: &Percentiles| json!({"p50": p.p50_ns, "p99": p.p99_ns, "p999": p.p999_ns, "max": p.max_ns});
    r.value("commands", json!(commands));
    r.value("missed_ticks", json!(missed));
    r.value("ipc_over_baseline_p50", json!(ratio));
    r.value("controller_lateness_ns", p(&status.lateness));
    r.value("controller_compute_ns", p(&status.compute));
    r.value("controller_overruns", json!(status.overruns));
    r.svg(
        "latency",
        crate::plot::percentile_plot(
            &format!("latency by percentile, instance {}", conn.instance),
            &[
                ("ipc (publish -> receive)", &ipc),
                ("baseline ping-pong, one way", &baseline),
                ("reaction (send -> first command)", &reaction),
            ]
            .into_iter()
            .chain(bridged.iter().flat_map(|(_, b)| {
                [
                    ("bridged ipc (publish -> receive)", &b.ipc),
                    ("bridged reaction (send -> first command)", &b.reaction),
                ]
            }))
            .collect::<Vec<_>>(),
        ),
    );
    r.histogram("ipc_latency", ipc);
    r.histogram("baseline_pingpong", baseline);
    r.histogram("reaction_latency", reaction);
    r.histogram("settle_time", settle);
    if let Some((_, b)) = bridged {
        r.histogram("bridged_ipc_latency", b.ipc);
        r.histogram("bridged_reaction_latency", b.reaction);
        r.histogram("bridged_settle_time", b.settle);
    }
    Ok(r)
}

/// The IPC median over the ping-pong baseline's, as the report states it:
/// reported, not judged, and not called a goal. Both medians are about a
/// microsecond, measured one after the other (the baseline first, for a
/// fraction of a second; the IPC over the whole run) on cores the machine
/// shares, so their ratio moves with the cache, the clock and whoever else
/// runs there: runs of the same build that passed everything else gave
/// 0.6 to 2.45 on the project's 2-core VM. A bound on it would judge the
/// machine, and the undisturbed split the other bounds get does not apply:
/// a stall moves a median little, and the baseline has no stall log.
pub fn ratio_line(ratio: f64) -> String {
    format!(
        "  ipc p50 / baseline p50 = {ratio:.2} (reported, not judged: two medians of about a microsecond measured apart on shared cores; 0.6-2.45 in passing runs)"
    )
}

/// The bridged path beside the shared-memory one: the same rows, the
/// ratios of the medians, its own stream and limit checks.
fn report_bridged(
    r: &mut Report,
    via: &str,
    b: &PathFigures,
    ipc: &hdrhistogram::Histogram<u64>,
    reaction: &hdrhistogram::Histogram<u64>,
    steal: &Steal,
) {
    r.line(format!(
        "bridged through instance `{via}` for the same time: {} commands, {} missed tick(s)",
        b.commands, b.ticks.missed
    ));
    r.line(percentile_row("bridged ipc (publish -> receive)", &b.ipc));
    r.line(percentile_row(
        "bridged reaction (send -> first cmd)",
        &b.reaction,
    ));
    r.line(percentile_row(
        "bridged settle (send -> converged)",
        &b.settle,
    ));
    let split_catch_up = CatchUp::default();
    for (name, samples) in [
        ("bridged reaction", &b.reaction_at),
        ("bridged settle", &b.settle_at),
    ] {
        let f = split(samples, b.stalls.stalls(), split_catch_up);
        r.figure(name, "ms", &f, None);
    }
    let p50 = |h: &hdrhistogram::Histogram<u64>| h.value_at_quantile(0.5) as f64;
    let ipc_ratio = p50(&b.ipc) / p50(ipc).max(1.0);
    let reaction_ratio = p50(&b.reaction) / p50(reaction).max(1.0);
    r.line(format!(
        "  bridged / shared memory, p50: ipc {ipc_ratio:.1}x, reaction {reaction_ratio:.2}x (reported, not judged: the bridge adds two hops and a network)"
    ));
    r.machine(&b.stalls, steal);
    check_stream(r, b.ticks.missed, 0);
    r.limits(&b.limits);
    if b.reaction.is_empty() {
        r.fail(format!("no target sent through `{via}` was served"));
    }
    let h = |h: &hdrhistogram::Histogram<u64>| {
        json!({"p50": h.value_at_quantile(0.5), "p99": h.value_at_quantile(0.99),
               "p999": h.value_at_quantile(0.999), "max": h.max(), "n": h.len()})
    };
    r.value(
        "bridged",
        json!({
            "via": via,
            "commands": b.commands,
            "missed_ticks": b.ticks.missed,
            "ipc_ns": h(&b.ipc),
            "reaction_ns": h(&b.reaction),
            "settle_ns": h(&b.settle),
            "ipc_over_shared_memory_p50": ipc_ratio,
            "reaction_over_shared_memory_p50": reaction_ratio,
        }),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_baseline_ratio_is_reported_and_never_called_a_goal_nor_judged() {
        let dir = std::env::temp_dir().join(format!("rtik-ratio-{}", std::process::id()));
        for ratio in [0.6, 2.4, 10.0] {
            let line = ratio_line(ratio);
            assert!(line.contains(&format!("= {ratio:.2}")), "{line}");
            assert!(line.contains("reported, not judged"), "{line}");
            assert!(!line.contains("goal"), "{line}");
            let mut r = Report::new(&dir, NAME, "x");
            r.line(line);
            assert!(r.passed(), "a ratio of {ratio} alone fails nothing");
        }
    }
}
