//! A mix for as long as asked, with interval logs, RSS sampling and a verdict.

use std::path::Path;
use std::time::Duration;

use rtik_kinematics::{rng::SplitMix64, Model};
use rtik_shared_types::{monotonic_ns, Frame, Kind, Target, Task, TickGaps};
use serde_json::json;

use super::Common;
use crate::measure::{check_stream, latency_histogram, non_finite, record, us};
use crate::procfs::{cpu_times, rss_kib, steal_fraction};
use crate::report::{Hlog, Report};
use crate::scenario::ScenarioError;
use crate::stall::OverrunLedger;
use rtik_client::{ClientError, Connection};

/// The scenario's name: its subcommand and report folder.
pub const NAME: &str = "soak";

/// One second, the length of an interval of the `.hlog`.
const SECOND_NS: u64 = 1_000_000_000;

/// Flags of `soak`: the duration and the thresholds of its verdict.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
    /// Seconds.
    #[arg(long, default_value_t = 60.0, value_parser = super::seconds)]
    pub duration: f64,
    /// Largest allowed RSS growth of the controller, KiB.
    #[arg(long, default_value_t = 1024)]
    pub max_rss_growth_kib: u64,
    /// Largest allowed fraction of overrun ticks.
    #[arg(long, default_value_t = 0.01)]
    pub max_overrun_fraction: f64,
    /// Survive controller restarts: wait up to this many seconds for it to come back.
    #[arg(long, value_parser = super::seconds)]
    pub tolerate_restarts: Option<f64>,
}

/// Samples (at 50 Hz) in one cycle of the mix.
const CYCLE: u64 = 500;

/// The `k`-th sample of the mix (50 Hz), if one is due: a cycle of 10 s of
/// every command kind. A streamed circle (goals, 3 s), a random jump inside
/// the workspace, a bad target (NaN), a twist stream in a random direction
/// (1 s, then its timeout ramps the arm to rest), a jog stream (0.5 s, some
/// joints asked beyond their velocity limits), a random joints goal halted
/// mid-motion and resumed, and a speed override changed and restored.
fn target(k: u64, seq: u64, at_ns: u64, model: &Model, rng: &mut SplitMix64) -> Option<Target> {
    // The seed arm's circle, scaled to the model's reach.
    let s = super::workspace_scale(model);
    let n = model.dof();
    let c = k % CYCLE;
    let random = |rng: &mut SplitMix64, scale: f64| (rng.next_f64() - 0.5) * 2.0 * scale;
    Some(match c {
        0..=149 => {
            let a = k as f64 * 0.02;
            Target::position(
                seq,
                at_ns,
                [s * (20.0 + 10.0 * a.cos()), s * 10.0 * a.sin(), s * 30.0],
            )
        }
        150 => {
            let p = model.tip_position(&model.random_configuration(rng));
            Target::position(seq, at_ns, [p.x, p.y, p.z])
        }
        225 => Target::position(seq, at_ns, [f64::NAN, 0.0, 0.0]),
        250..=299 => {
            // One direction per stream (drawn at its first sample).
            let mut stream = SplitMix64::new(k / CYCLE);
            let l = 0.1 * model.length_scale();
            let twist = [
                random(&mut stream, l),
                random(&mut stream, l),
                random(&mut stream, l),
                random(&mut stream, 0.3),
                random(&mut stream, 0.3),
                random(&mut stream, 0.3),
            ];
            let frame = if (k / CYCLE).is_multiple_of(2) {
                Frame::Base
            } else {
                Frame::Tool
            };
            Target::twist(seq, at_ns, Task::Pose, frame, twist, 0)
        }
        325..=349 => {
            let mut stream = SplitMix64::new(1000 + k / CYCLE);
            let v = model.velocity_limits();
            let qd: Vec<f64> = (0..n)
                .map(|i| random(&mut stream, 1.5 * v[i].min(std::f64::consts::PI)))
                .collect();
            Target::jog(seq, at_ns, &qd, 0)
        }
        375 => {
            let q = model.random_configuration(rng);
            Target::joints(seq, at_ns, &q.as_slice()[..n])
        }
        400 => Target::of_kind(Kind::Halt, seq, at_ns),
        425 => Target::of_kind(Kind::Resume, seq, at_ns),
        450 => Target::speed_override(seq, at_ns, 0.2 + 0.8 * rng.next_f64()),
        475 => Target::speed_override(seq, at_ns, 1.0),
        _ => return None,
    })
}

/// A mix for as long as asked: a streamed circle, random jumps inside the
/// workspace, and a bad target every few seconds; per-second interval
/// histograms of IPC latency written to an `.hlog`; the controller's RSS
/// sampled from /proc; a progress bar with ETA; a verdict against
/// thresholds: no missed command tick, no NaN, no joint-limit violation, RSS
/// growth and overruns under their bounds, no loop-thread allocation of the
/// controller's own.
pub fn run(conn: &mut Connection, args: &Args, out: &Path) -> Result<Report, ScenarioError> {
    let duration = Duration::from_secs_f64(args.duration);
    let tolerate_restarts = args.tolerate_restarts.map(Duration::from_secs_f64);
    let controller_cpu = args.common.controller_cpu;
    let mut r = Report::new(out, NAME, &conn.instance);
    // The controller's own model: its limits, reach and random targets.
    let model = conn.model().clone();
    // Connection::open waited for the first Status.
    let status0 = conn.poll_status().unwrap_or_default();
    let check_limits = true;
    // Every command against the limits the controller announced (all four
    // when it is jerk limited).
    let mut limits = rtik_client::limits::LimitCheck::new(
        conn.limits().clone(),
        super::period_ns(conn) as f64 * 1e-9,
    );
    let mut pid = status0.pid;
    let mut rss0 = rss_kib(pid);
    let cpu_at_start = cpu_times(controller_cpu);
    let mut outages = Vec::new();
    let mut hlog = Hlog::create(
        &out.join("ipc_latency.hlog"),
        "rtik-client soak: IPC latency (publish -> receive), ns; intervals of 1 s",
    )
    .map_err(|e| ScenarioError::Output(format!("cannot write the .hlog: {e}")))?;
    let bar = indicatif::ProgressBar::new(duration.as_secs().max(1));
    bar.set_style(
        indicatif::ProgressStyle::with_template("soak [{bar:40}] {pos}/{len} s, ETA {eta} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let (mut total, mut interval) = (latency_histogram(), latency_histogram());
    let start = monotonic_ns();
    let end = start + duration.as_nanos() as u64;
    let (mut next_target, mut next_interval) = (start, start + SECOND_NS);
    let (mut bad, mut violations, mut commands) = (0u64, 0u64, 0u64);
    let mut ticks = TickGaps::default();
    // Deadlines with no command: the controller passes over the grid slots
    // an overrun ran into (commands carry their deadline on that grid).
    let period_ns = (1e9 / status0.rate_hz.max(1.0)).round() as u64;
    let (mut last_deadline, mut skipped) = (None::<u64>, 0u64);
    let mut rss = Vec::new();
    let mut ledger = OverrunLedger::default();
    ledger.sample(status0.ticks, status0.overruns, cpu_times(controller_cpu));
    let mut rng = SplitMix64::new(7);
    let mut k = 0u64;
    while monotonic_ns() < end {
        let now = monotonic_ns();
        if now >= next_target {
            let seq = conn.next_sequence();
            if let Some(t) = target(k, seq, next_target, &model, &mut rng) {
                conn.send(t)?;
            }
            k += 1;
            next_target += 20_000_000; // 50 Hz
        }
        if now >= next_interval {
            let _ = hlog.write(
                &interval,
                Duration::from_nanos(next_interval - SECOND_NS - start),
                Duration::from_secs(1),
            );
            interval.reset();
            next_interval += SECOND_NS;
            if let Some(v) = rss_kib(pid) {
                rss.push(v);
            }
            if let Some(st) = conn.poll_status() {
                ledger.sample(st.ticks, st.overruns, cpu_times(controller_cpu));
            }
            bar.set_position((now - start) / SECOND_NS);
            bar.set_message(format!("{commands} commands, {} missed", ticks.missed));
        }
        let polled = match conn.poll_command() {
            Err(ClientError::ControllerGone { silent_for, .. }) if tolerate_restarts.is_some() => {
                let t_gone = monotonic_ns();
                r.line(format!(
                    "controller on `{}` went silent ({silent_for:?} without a command) at {:.1} s; waiting for it to come back",
                    conn.instance,
                    (t_gone - start) as f64 * 1e-9
                ));
                let back = conn.wait_return(tolerate_restarts.unwrap_or_default())?;
                let st = conn.poll_status().unwrap_or_default();
                r.line(format!(
                    "controller back after {:.2} s (pid {}, was {pid})",
                    (back.receive_ns - t_gone) as f64 * 1e-9,
                    st.pid
                ));
                outages.push(json!({"at_s": (t_gone - start) as f64 * 1e-9, "down_s": (back.receive_ns - t_gone) as f64 * 1e-9, "old_pid": pid, "new_pid": st.pid}));
                // A new process: its ticks start again, its memory is new.
                if st.pid != pid {
                    pid = st.pid;
                    rss0 = rss_kib(pid);
                    rss.clear();
                }
                ticks.restart();
                last_deadline = None;
                Some(back)
            }
            other => other?,
        };
        let Some(rcv) = polled else {
            std::hint::spin_loop();
            continue;
        };
        let c = rcv.command;
        commands += 1;
        let lat = rcv.receive_ns.saturating_sub(c.publish_ns);
        record(&mut total, lat);
        record(&mut interval, lat);
        ticks.see(c.tick);
        if let Some(d) = last_deadline {
            skipped +=
                ((c.deadline_ns.saturating_sub(d) + period_ns / 2) / period_ns).saturating_sub(1);
        }
        last_deadline = Some(c.deadline_ns);
        if non_finite(&c) {
            bad += 1;
        }
        let before = limits.violations();
        limits.push(&c);
        if limits.violations() > before {
            violations += 1;
        }
    }
    bar.finish_and_clear();
    let missed = ticks.missed;
    let steal = steal_fraction(cpu_at_start, cpu_times(controller_cpu));
    let status = conn.poll_status().unwrap_or_default();
    let growth = match (rss0, rss.last()) {
        (Some(a), Some(b)) => b.saturating_sub(a),
        _ => 0,
    };
    let overrun_fraction = status.overruns as f64 / status.ticks.max(1) as f64;
    r.line(format!(
        "soak on instance `{}` for {duration:?}: {commands} commands",
        conn.instance
    ));
    let slots = commands + skipped;
    r.line(format!(
        "  deadlines with no command (passed over after overruns): {skipped} of {slots} ({:.3}%)",
        100.0 * skipped as f64 / slots.max(1) as f64
    ));
    r.line(format!("  missed command ticks {missed}, non-finite commands {bad}, joint-limit violations {}",
        if check_limits { violations.to_string() } else { format!("not checked (the controller runs `{}`, this client knows the seed arm's limits only)", status0.model()) }));
    r.line(format!(
        "  controller RSS {} KiB at start, {} KiB at the end (growth {growth} KiB); overruns {} of {} ticks ({:.3}%); loop-thread allocations {} own, {} in iceoryx2",
        rss0.unwrap_or(0),
        rss.last().copied().unwrap_or(0),
        status.overruns,
        status.ticks,
        overrun_fraction * 100.0,
        status.loop_allocations,
        status.transport_allocations
    ));
    r.line(format!(
        "  IPC latency p50 {:.2} p99 {:.2} p99.9 {:.2} max {:.2} us",
        us(total.value_at_quantile(0.5)),
        us(total.value_at_quantile(0.99)),
        us(total.value_at_quantile(0.999)),
        us(total.max())
    ));
    // On a virtual machine the hypervisor may run other guests on our core:
    // the kernel counts that as steal time, and it shows up as overruns.
    match steal {
        Some(f) => r.line(format!(
            "  hypervisor steal on cpu {controller_cpu} (the controller's core): {:.1}% of its time over the run (/proc/stat)",
            f * 100.0
        )),
        None => r.line(format!(
            "  hypervisor steal on cpu {controller_cpu}: unknown (/proc/stat unreadable)"
        )),
    }
    // The mix's commands, as the controller counted them.
    let cycles = k.div_ceil(CYCLE);
    r.line(format!(
        "  the mix: {k} samples in {cycles} cycle(s) of goals, a NaN, twists, jogs, a joints goal, a halt and resume, overrides; the controller counted {} halt(s), {} stream timeout(s), {} rejected",
        status.halts, status.stream_timeouts, status.targets_rejected
    ));
    let lc = crate::report::limit_checks(&limits);
    r.line(format!(
        "  {} commands checked against the announced limits: {} violation(s) of position, velocity, acceleration or jerk",
        lc["commands"], limits.violations()
    ));
    let full = k / CYCLE;
    if status.halts < full || status.stream_timeouts < 2 * full {
        r.fail(format!(
            "the controller took {} halt(s) and {} stream timeout(s) over {full} full cycle(s): expected at least {full} and {}",
            status.halts,
            status.stream_timeouts,
            2 * full
        ));
    }
    check_stream(&mut r, missed, bad);
    if violations > 0 {
        r.fail(format!("{violations} joint-limit violation(s)"));
    }
    if growth > args.max_rss_growth_kib {
        r.fail(format!(
            "controller RSS grew {growth} KiB (bound {} KiB)",
            args.max_rss_growth_kib
        ));
    }
    // Overruns are judged over the seconds in which the hypervisor took no
    // time from the controller's core; at least 10 such seconds (and half
    // of all) are needed.
    r.line(format!(
        "  overruns by second: {} in {} seconds with steal on cpu {controller_cpu} (the machine's), {} in {} ticks of the {} seconds without ({:.3}%)",
        ledger.explained,
        ledger.stolen_seconds,
        ledger.clear_overruns,
        ledger.clear_ticks,
        ledger.clear_seconds,
        100.0 * ledger.clear_overruns as f64 / ledger.clear_ticks.max(1) as f64
    ));
    if overrun_fraction > args.max_overrun_fraction {
        r.judge("overruns", ledger.judge(args.max_overrun_fraction, 10));
    }
    if status.loop_allocations > 0 {
        r.fail(format!(
            "{} allocation(s) of the controller's own on its loop thread",
            status.loop_allocations
        ));
    }
    r.line(format!(
        "  loop-thread pool: {} bytes at most in use, {} system-allocator call(s)",
        status.pool_high_water_bytes, status.system_allocations
    ));
    if status.system_allocations > 0 {
        r.fail(format!(
            "{} system-allocator call(s) from the controller's loop thread (its pool could not serve them)",
            status.system_allocations
        ));
    }
    if commands == 0 {
        r.fail("no command received");
    }
    if !outages.is_empty() {
        r.line(format!("  controller outages survived: {}", outages.len()));
    }
    r.value("outages", json!(outages));
    r.value("halts", json!(status.halts));
    r.value("stream_timeouts", json!(status.stream_timeouts));
    r.value("targets_rejected", json!(status.targets_rejected));
    r.value("commands", json!(commands));
    r.value("missed_ticks", json!(missed));
    r.value("non_finite", json!(bad));
    r.value("limit_violations", json!(violations));
    r.value("limits_checked", json!(check_limits));
    r.value("limit_checks", crate::report::limit_checks(&limits));
    r.value("rss_kib", json!(rss));
    r.value("rss_growth_kib", json!(growth));
    r.value("overruns", json!(status.overruns));
    r.value("ticks", json!(status.ticks));
    r.value("controller_cpu_steal_fraction", json!(steal));
    r.value("skipped_deadlines", json!(skipped));
    r.value(
        "overruns_by_second",
        json!({"explained_by_steal": ledger.explained, "seconds_with_steal": ledger.stolen_seconds,
               "clear_overruns": ledger.clear_overruns, "clear_ticks": ledger.clear_ticks,
               "clear_seconds": ledger.clear_seconds}),
    );
    r.value("loop_allocations", json!(status.loop_allocations));
    r.value("transport_allocations", json!(status.transport_allocations));
    r.value("system_allocations", json!(status.system_allocations));
    r.value("pool_high_water_bytes", json!(status.pool_high_water_bytes));
    r.histogram_plotted(
        "ipc_latency",
        "soak: IPC latency by percentile",
        "ipc (publish -> receive)",
        total,
    );
    Ok(r)
}
