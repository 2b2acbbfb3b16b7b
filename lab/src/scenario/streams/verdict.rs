//! The velocity and stop figures of a stream into the report: lines, the
//! verdicts, the values of `summary.json` and the error's plot.

use serde_json::json;

use rtik_client::Connection;
use rtik_shared_types::JointCommand;

use super::{
    analyse_stop, judge_velocity, ramp_ns, Stop, StreamParams, StreamRun, Velocity, Watch,
    BOUND_PERIODS, GIVE_UP_NS,
};
use crate::report::Report;
use crate::stall::Steal;

/// The velocity and stop figures into the report, and their verdicts.
pub fn report(
    r: &mut Report,
    what: &str,
    v: &Velocity,
    stop: &Stop,
    tolerance: f64,
    stream_timeouts: Option<u64>,
) {
    let e = v.errors();
    let slowed: u64 = v.slowed.values().sum();
    let reasons = if v.slowed.is_empty() {
        "none".to_string()
    } else {
        v.slowed
            .iter()
            .map(|(k, n)| format!("{n} by {k}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    r.line(format!(
        "  {what} relative error over {} commands (after a ramp-up of {:.1} ms, {} commands): p50 {:.4}, p90 {:.4}, p99 {:.4}, max {:.4} (tolerance on the median {tolerance})",
        e.n, v.ramp_ns as f64 * 1e-6, v.ramp, e.p50, e.p90, e.p99, e.max
    ));
    let above: Vec<u64> = v
        .judged
        .iter()
        .filter(|(_, x)| *x > tolerance)
        .map(|(t, _)| *t)
        .collect();
    r.line(format!(
        "  above the tolerance: {} commands{}; slowed, not judged: {slowed} ({reasons})",
        above.len(),
        above
            .last()
            .map(|t| format!(
                ", the last {:.1} ms after the stream's first command",
                *t as f64 * 1e-6
            ))
            .unwrap_or_default()
    ));
    if e.n == 0 {
        r.fail(format!(
            "no command to judge the {what} on: every one of the stream was slowed ({reasons}) or in the ramp-up"
        ));
    } else if e.p50 > tolerance {
        r.fail(format!(
            "{what} median relative error {:.4} above {tolerance} over {} commands",
            e.p50, e.n
        ));
    }
    let ms = |t: Option<u64>| {
        t.map(|t| format!("{:.1} ms", t as f64 * 1e-6))
            .unwrap_or_else(|| "never".into())
    };
    r.line(format!(
        "  stop: ramping to rest {} after the last sample was taken, at rest {} (bound {:.1} ms: timeout, {:.1} ms to brake from the fastest velocities within the limits, {BOUND_PERIODS} periods); stayed at rest: {}",
        ms(stop.timeout_after_ns),
        ms(stop.rest_after_ns),
        stop.bound_ns as f64 * 1e-6,
        stop.stopping_ns as f64 * 1e-6,
        stop.stayed_at_rest
    ));
    if !stop.reversed.is_empty() {
        r.line(format!(
            "  stop: joint(s) {:?} went past the posture they came to rest at and back (by {:?})",
            stop.reversed,
            stop.reversed
                .iter()
                .map(|&i| format!("{:.2e}", stop.overshoot[i]))
                .collect::<Vec<_>>()
        ));
    }
    match stop.rest_after_ns {
        None => r.fail(format!(
            "the arm never came to rest (every qdot 0, holding, idle) after the stream, within {:.0} s of trajectory time",
            GIVE_UP_NS as f64 * 1e-9
        )),
        Some(t) if t > stop.bound_ns => r.fail(format!(
            "at rest {:.1} ms after the last sample, beyond the {:.1} ms the timeout and the limits allow",
            t as f64 * 1e-6,
            stop.bound_ns as f64 * 1e-6
        )),
        Some(_) if !stop.stayed_at_rest => {
            r.fail("the arm did not stay at rest after the stream stopped")
        }
        Some(_) => {}
    }
    if let Some(n) = stream_timeouts {
        r.line(format!("  stream timeouts the controller counted: {n} (1: only the stream's end; more: the client's sends stalled past the timeout)"));
    }
    r.value(
        "velocity_error",
        json!({
            "all": e.to_json(),
            "ramp_ns": v.ramp_ns,
            "ramp_commands": v.ramp,
            "slowed": v.slowed,
            "tolerance": tolerance,
            "above_tolerance": above.len(),
            "last_above_tolerance_ns": above.last(),
        }),
    );
    r.value("stop", stop.to_json());
    r.value("stream_timeouts", json!(stream_timeouts));
    r.svg(
        "velocity_error",
        crate::plot::time_plot(
            &format!("{what} relative error over time"),
            "relative error",
            &[crate::plot::Curve {
                label: "judged commands",
                points: &v
                    .judged
                    .iter()
                    .map(|(t, e)| (*t as f64 * 1e-9, *e))
                    .collect::<Vec<_>>(),
            }],
            &[crate::plot::Level {
                label: "tolerance (median)".into(),
                value: tolerance,
            }],
            None,
        ),
    );
}

/// A stream that ran, judged: its stop, its velocity against the one asked
/// (`error` of the command before and the command, once the ramp-up is
/// over) and the stream timeouts the Status counted since `timeouts0`,
/// said under `what`; then the limit checks, the machine's stalls and the
/// figures every stream's summary carries.
#[allow(clippy::too_many_arguments)]
pub fn judge(
    conn: &mut Connection,
    r: &mut Report,
    w: &Watch,
    steal: &Steal,
    stream: &StreamParams,
    rec: &StreamRun,
    period_ns: u64,
    timeouts0: Option<u64>,
    what: &str,
    error: impl FnMut(&JointCommand, &JointCommand) -> f64,
) {
    let limits = conn.limits().clone();
    let stop = analyse_stop(rec, &limits, period_ns, stream.timeout_ns());
    let ramp = ramp_ns(stream, &limits, &stop.peak_velocity, period_ns);
    let v = judge_velocity(rec, ramp, error);
    let timeouts = conn
        .poll_status()
        .zip(timeouts0)
        .map(|(s, t0)| s.stream_timeouts.saturating_sub(t0));
    r.line(format!(
        "  {} samples sent, {} commands received",
        rec.sent,
        rec.commands.len()
    ));
    report(r, what, &v, &stop, stream.tolerance, timeouts);
    w.report(r, &limits);
    r.machine(&w.stalls, steal);
    r.value("rate_hz", json!(stream.rate));
    r.value("duration_s", json!(stream.duration));
    r.value("timeout_ns", json!(stream.timeout_ns()));
    r.value("samples_sent", json!(rec.sent));
    r.value("commands", json!(rec.commands.len()));
}
