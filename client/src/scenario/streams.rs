//! What `twist` and `jog` share: start from the ready posture, stream
//! velocity samples at a fixed rate, stop sending, and judge on the
//! commands' own trajectory clock (`trajectory_time_ns`: one period per
//! command, so a stalled machine moves neither figure):
//!
//! - the velocity the arm moved at, once the ramp-up is over, against the
//!   one asked: a relative error per command, on the commands whose
//!   `slowing` is `none` (the others are counted by reason); its median
//!   against a tolerance;
//! - the stop: the arm at rest (every qdot 0, `holding`, mode `idle`) no
//!   later than the stream's timeout plus the time the announced limits
//!   need to brake from the fastest each joint went, plus a few periods.

use std::collections::BTreeMap;

use rtik_shared_types::{monotonic_ns, ControllerState, JointCommand, Mode, Slowing};
use serde_json::json;

use crate::connection::{ClientError, Connection};
use crate::limits::{CommandLimits, LimitCheck};
use crate::measure::{non_finite, TickGaps};
use crate::report::Report;
use crate::stall::StallLog;

/// Periods added to a bound for what a tick's granularity adds: the
/// timeout seen at a deadline (up to one period late), the stream's end
/// seen by the tick after, the landing on the reference at rest.
pub const BOUND_PERIODS: u64 = 5;

/// Commands after the first at rest that must stay at rest.
pub const REST_CONFIRM: usize = 20;

/// Trajectory time to wait past the stream's timeout for the arm to come
/// to rest before giving up (far beyond any stopping time of a real arm's
/// limits: only a guard, the verdict is judged against the bound).
pub const GIVE_UP_NS: u64 = 10_000_000_000;

/// How long the move to the ready posture may take in trajectory time
/// before the scenario gives up.
pub const READY_PATIENCE_NS: u64 = 60_000_000_000;

/// The flags `twist` and `jog` share.
#[derive(clap::Args, Clone, Debug)]
pub struct StreamArgs {
    /// Samples per second.
    #[arg(long, default_value_t = 100.0, value_parser = positive)]
    pub rate: f64,
    /// Seconds of streaming.
    #[arg(long, default_value_t = 2.0, value_parser = positive)]
    pub duration: f64,
    /// Each sample's timeout (the dead-man time), ms; 0: the controller's
    /// default (100 ms).
    #[arg(long, default_value_t = 100)]
    pub timeout_ms: u64,
    /// Fail when the median relative velocity error exceeds this.
    #[arg(long, default_value_t = 0.05, value_parser = positive)]
    pub tolerance: f64,
    /// The ramp-up left out before the velocity is judged, ms from the
    /// stream's first command [default: twice the time the limits need to
    /// brake from the fastest velocity each joint had, plus 5 periods].
    #[arg(long)]
    pub ramp_ms: Option<f64>,
}

impl StreamArgs {
    /// The timeout each sample carries (0: the default).
    pub fn timeout_field_ns(&self) -> u64 {
        self.timeout_ms * 1_000_000
    }

    /// The timeout in force, ns.
    pub fn timeout_ns(&self) -> u64 {
        if self.timeout_ms == 0 {
            rtik_shared_types::DEFAULT_TIMEOUT_NS
        } else {
            self.timeout_field_ns()
        }
    }
}

/// A number above zero.
pub fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 => Ok(v),
        Ok(_) => Err("must be positive".into()),
        Err(e) => Err(format!("{e}")),
    }
}

/// `x,y,z`: three numbers.
pub fn vector3(s: &str) -> Result<[f64; 3], String> {
    let v = numbers(s)?;
    v.try_into()
        .map_err(|v: Vec<f64>| format!("expected 3 numbers x,y,z, got {}", v.len()))
}

/// Comma-separated finite numbers.
pub fn numbers(s: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|x| match x.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(format!("`{x}` is not finite")),
            Err(e) => Err(format!("`{x}`: {e}")),
        })
        .collect()
}

/// Seconds a joint needs to brake to rest from velocity `v` and
/// acceleration `a0` within the acceleration limit `a` and jerk limit `j`,
/// at most: `|a0| / j` to bring the acceleration to 0 (the speed growing
/// meanwhile by `a0^2 / 2j`), then from that speed `v'` at zero
/// acceleration `v' / a + a / j` (the acceleration ramped to `-a`, held,
/// ramped back; below `v' = a^2 / j` the shorter triangle `2 sqrt(v' / j)`
/// is within it). Infinite limits brake at once (0).
pub fn braking_time(v: f64, a0: f64, a: f64, j: f64) -> f64 {
    if !(a.is_finite() && j.is_finite()) || a <= 0.0 || j <= 0.0 {
        return 0.0;
    }
    let a0 = a0.abs().min(a);
    let v1 = v.abs() + a0 * a0 / (2.0 * j);
    a0 / j + v1 / a + a / j
}

/// The longest [`braking_time`] over the joints (seconds), from each
/// joint's `velocity` and `acceleration`; 0 when the controller keeps the
/// velocity limit only (it may stop at once).
pub fn stopping_time(limits: &CommandLimits, velocity: &[f64], acceleration: &[f64]) -> f64 {
    if !limits.jerk_limited {
        return 0.0;
    }
    (0..limits.velocity.len())
        .map(|i| {
            braking_time(
                velocity.get(i).copied().unwrap_or(0.0),
                acceleration.get(i).copied().unwrap_or(0.0),
                limits.acceleration[i],
                limits.jerk[i],
            )
        })
        .fold(0.0, f64::max)
}

/// A command at rest at the end of a stream: every qdot exactly 0,
/// `holding`, mode `idle`.
pub fn at_rest(c: &JointCommand) -> bool {
    let n = c.joint_count as usize;
    c.qdot[..n].iter().all(|v| *v == 0.0)
        && c.state == ControllerState::Holding as u32
        && c.mode == Mode::Idle as u32
}

/// What a stream left: every command from the first sample's send to the
/// end of the rest check, and the samples' sequence numbers.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    pub commands: Vec<JointCommand>,
    pub first_seq: u64,
    pub last_seq: u64,
    pub sent: u64,
}

impl Recording {
    /// Whether a command serves one of the stream's samples.
    pub fn serves(&self, c: &JointCommand) -> bool {
        c.target_sequence >= self.first_seq && c.target_sequence <= self.last_seq
    }

    /// The command's index where the last sample was first served.
    fn last_taken(&self) -> Option<usize> {
        self.commands
            .iter()
            .position(|c| c.target_sequence == self.last_seq)
    }

    /// The index of the first command of the final stop: the one after the
    /// last command that moved on the stream (not ramping to rest on a
    /// timeout). A stop mid-way (the client's samples stalled past the
    /// timeout) is not the final one.
    fn final_stop(&self) -> Option<usize> {
        self.commands
            .iter()
            .rposition(|c| self.serves(c) && streaming(c) && c.slowing != Slowing::Timeout as u32)
            .map(|i| i + 1)
    }
}

/// A command serving a twist or jog stream.
fn streaming(c: &JointCommand) -> bool {
    c.mode == Mode::Twist as u32 || c.mode == Mode::Jog as u32
}

/// A command of a stream that stopped: ramping to rest on its timeout, or
/// no stream served any more.
fn stopping(c: &JointCommand) -> bool {
    !streaming(c) || c.slowing == Slowing::Timeout as u32
}

impl Recording {}

/// Everything a scenario sees of the command stream, kept as it comes.
pub struct Watch {
    pub check: LimitCheck,
    pub stalls: StallLog,
    pub ticks: TickGaps,
    pub non_finite: u64,
}

impl Watch {
    pub fn new(conn: &mut Connection) -> Watch {
        let period_ns = super::period_ns(conn);
        Watch {
            check: LimitCheck::new(conn.limits().clone(), period_ns as f64 * 1e-9),
            stalls: StallLog::new(period_ns),
            ticks: TickGaps::default(),
            non_finite: 0,
        }
    }

    /// One command received.
    pub fn see(&mut self, c: &JointCommand) {
        self.check.push(c);
        self.stalls.command(c.deadline_ns, c.publish_ns);
        self.ticks.see(c.tick);
        if non_finite(c) {
            self.non_finite += 1;
        }
    }

    /// The limit and stream checks into the report: counts, and a failure
    /// for each kind of break.
    pub fn report(&self, r: &mut Report, limits: &CommandLimits) {
        let c = &self.check;
        r.line(format!(
            "  {} commands checked: {} outside the position limits, {} above the velocity limits, {} above the acceleration limits, {} above the jerk limits{}; missed ticks {}; non-finite {}",
            c.commands, c.position, c.velocity, c.acceleration, c.jerk,
            if limits.jerk_limited { "" } else { " (the controller limits velocity only: acceleration and jerk not checked)" },
            self.ticks.missed, self.non_finite
        ));
        if c.violations() > 0 {
            r.fail(format!(
                "{} command(s) beyond the announced joint limits",
                c.violations()
            ));
        }
        crate::measure::check_stream(r, self.ticks.missed, self.non_finite);
        r.value("limit_violations", json!(c.violations()));
        r.value("limit_checks", c.summary());
        r.value("missed_ticks", json!(self.ticks.missed));
        r.value("non_finite", json!(self.non_finite));
    }
}

/// Sends a joints goal to the model's ready posture and waits for
/// `converged`; false when it did not (the scenario fails).
pub fn go_ready(conn: &mut Connection, w: &mut Watch) -> Result<bool, ClientError> {
    let n = conn.model().dof();
    let ready = conn.model().ready();
    let done = conn.go_to_joints(&ready.as_slice()[..n], READY_PATIENCE_NS, |c| {
        w.see(&c.command)
    })?;
    Ok(done.is_some())
}

/// Streams samples (`send` sends one, returning its sequence) at
/// `args.rate` for `args.duration`, then stops and receives until the arm
/// is at rest on the last sample's stream and stays so for
/// [`REST_CONFIRM`] commands, or [`GIVE_UP_NS`] of trajectory time past
/// the timeout have gone by.
pub fn record(
    conn: &mut Connection,
    args: &StreamArgs,
    w: &mut Watch,
    mut send: impl FnMut(&mut Connection) -> Result<u64, ClientError>,
) -> Result<Recording, ClientError> {
    let interval = (1e9 / args.rate) as u64;
    let mut rec = Recording {
        commands: Vec::with_capacity(((args.duration + 2.0) * 1100.0) as usize),
        ..Recording::default()
    };
    let start = monotonic_ns();
    let end = start + (args.duration * 1e9) as u64;
    let mut next_send = start;
    while monotonic_ns() < end {
        let now = monotonic_ns();
        if now >= next_send {
            w.stalls.late(next_send, now);
            let seq = send(conn)?;
            if rec.sent == 0 {
                rec.first_seq = seq;
            }
            rec.last_seq = seq;
            rec.sent += 1;
            next_send += interval;
        }
        if let Some(c) = conn.poll_command()? {
            w.see(&c.command);
            rec.commands.push(c.command);
        } else {
            std::hint::spin_loop();
        }
    }
    // Stopped sending: on to rest, on the trajectory clock.
    let give_up_after = args.timeout_ns() + GIVE_UP_NS;
    let mut since = rec.commands.last().map(|c| c.trajectory_time_ns);
    let mut rest_seen = None::<usize>;
    loop {
        let c = conn.wait_command(|_| true)?.command;
        w.see(&c);
        rec.commands.push(c);
        let t0 = *since.get_or_insert(c.trajectory_time_ns);
        if rest_seen.is_none() && c.target_sequence == rec.last_seq && at_rest(&c) {
            rest_seen = Some(rec.commands.len() - 1);
        }
        if rest_seen.is_some_and(|i| rec.commands.len() > i + REST_CONFIRM) {
            break;
        }
        if c.trajectory_time_ns.saturating_sub(t0) > give_up_after {
            break;
        }
    }
    Ok(rec)
}

/// The stop after a stream, on the trajectory clock.
#[derive(Clone, Debug, PartialEq)]
pub struct Stop {
    /// From the tick that took the last sample to the first command
    /// ramping to rest (`slowing` timeout), ns.
    pub timeout_after_ns: Option<u64>,
    /// From the tick that took the last sample to the first command at rest
    /// ([`at_rest`]), ns.
    pub rest_after_ns: Option<u64>,
    /// The commands after the first at rest stayed at rest on the same
    /// posture.
    pub stayed_at_rest: bool,
    /// The bound: the timeout, plus [`stopping_time`] from the fastest each
    /// joint went during the stream (and the acceleration it had when the
    /// ramp to rest began), plus [`BOUND_PERIODS`] periods.
    pub bound_ns: u64,
    /// The stopping time in that bound, ns.
    pub stopping_ns: u64,
    /// The largest |qdot| each joint had while the stream was served.
    pub peak_velocity: Vec<f64>,
    /// How far each joint went past the posture it came to rest at, in the
    /// direction it moved when the stop began (0: it never passed it).
    pub overshoot: Vec<f64>,
    /// The joints whose velocity turned against the motion during the stop
    /// (they went past the rest posture and came back).
    pub reversed: Vec<usize>,
}

impl Stop {
    /// Within its bound, and stayed at rest.
    pub fn ok(&self) -> bool {
        self.stayed_at_rest && self.rest_after_ns.is_some_and(|t| t <= self.bound_ns)
    }

    pub fn to_json(&self) -> serde_json::Value {
        json!({
            "timeout_after_ns": self.timeout_after_ns,
            "rest_after_ns": self.rest_after_ns,
            "bound_ns": self.bound_ns,
            "stopping_ns": self.stopping_ns,
            "stayed_at_rest": self.stayed_at_rest,
            "peak_velocity": self.peak_velocity,
            "overshoot": self.overshoot,
            "reversed_joints": self.reversed,
        })
    }
}

/// The stop of a recorded stream (`timeout_ns`: the timeout in force).
pub fn analyse_stop(
    rec: &Recording,
    limits: &CommandLimits,
    period_ns: u64,
    timeout_ns: u64,
) -> Stop {
    let n = limits.velocity.len();
    let mut peak = vec![0.0f64; n];
    for c in rec.commands.iter().filter(|c| rec.serves(c)) {
        for (i, p) in peak.iter_mut().enumerate() {
            *p = p.max(c.qdot[i].abs());
        }
    }
    let taken = rec.last_taken();
    // The tick that took the last sample: its deadline, one period before
    // the setpoint time of its command.
    let taken_ns = taken.map(|i| rec.commands[i].trajectory_time_ns.saturating_sub(period_ns));
    let after = |i: usize| taken_ns.map(|t| rec.commands[i].trajectory_time_ns.saturating_sub(t));
    let from = rec
        .final_stop()
        .unwrap_or(rec.commands.len())
        .max(taken.unwrap_or(rec.commands.len()));
    let timeout_at = (from..rec.commands.len()).find(|&i| {
        rec.commands[i].target_sequence == rec.last_seq
            && rec.commands[i].slowing == Slowing::Timeout as u32
    });
    let rest_at = (from..rec.commands.len())
        .find(|&i| rec.commands[i].target_sequence == rec.last_seq && at_rest(&rec.commands[i]));
    // The acceleration each joint had as the ramp to rest began.
    let a0: Vec<f64> = timeout_at
        .and_then(|i| i.checked_sub(1))
        .map(|i| (0..n).map(|k| rec.commands[i].qddot[k]).collect())
        .unwrap_or_else(|| vec![0.0; n]);
    let stopping_ns = (stopping_time(limits, &peak, &a0) * 1e9).ceil() as u64;
    let stayed = rest_at.is_some_and(|i| {
        let q = rec.commands[i].q;
        let rest = &rec.commands[i..];
        rest.len() > REST_CONFIRM && rest.iter().all(|c| at_rest(c) && c.q == q)
    });
    // The stop's path: from the last command moving on the stream to rest.
    let (mut overshoot, mut reversed) = (vec![0.0; n], Vec::new());
    if let (Some(rest), Some(start)) = (rest_at, from.checked_sub(1)) {
        let (q_rest, c0) = (rec.commands[rest].q, &rec.commands[start]);
        for i in 0..n {
            let d = c0.qdot[i].signum();
            if c0.qdot[i] == 0.0 {
                continue;
            }
            let path = &rec.commands[start..=rest];
            overshoot[i] = path
                .iter()
                .map(|c| (c.q[i] - q_rest[i]) * d)
                .fold(0.0, f64::max);
            if path.iter().any(|c| c.qdot[i] * d < 0.0) {
                reversed.push(i);
            }
        }
    }
    Stop {
        timeout_after_ns: timeout_at.and_then(after),
        rest_after_ns: rest_at.and_then(after),
        stayed_at_rest: stayed,
        bound_ns: timeout_ns + stopping_ns + BOUND_PERIODS * period_ns,
        stopping_ns,
        peak_velocity: peak,
        overshoot,
        reversed,
    }
}

/// The velocity the arm moved at against the one asked, command by
/// command (relative errors), over the stream once the ramp-up is over.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Velocity {
    /// `(trajectory time from the stream's first command, ns; relative
    /// error)` of every command judged (`slowing` none).
    pub judged: Vec<(u64, f64)>,
    /// Commands of the stream not judged because they were slowed, by
    /// reason (`slowing` name).
    pub slowed: BTreeMap<&'static str, u64>,
    /// Commands of the ramp-up, not judged.
    pub ramp: u64,
    /// The ramp-up's length from the stream's first command, ns.
    pub ramp_ns: u64,
}

/// Percentiles of a set of values (nearest rank).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Percentiles {
    pub n: usize,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
}

impl Percentiles {
    pub fn of(values: &[f64]) -> Percentiles {
        if values.is_empty() {
            return Percentiles::default();
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Percentiles {
            n: v.len(),
            p50: at(0.5),
            p90: at(0.9),
            p99: at(0.99),
            max: v[v.len() - 1],
        }
    }

    pub fn to_json(self) -> serde_json::Value {
        json!({"n": self.n, "p50": self.p50, "p90": self.p90, "p99": self.p99, "max": self.max})
    }
}

impl Velocity {
    pub fn errors(&self) -> Percentiles {
        Percentiles::of(&self.judged.iter().map(|s| s.1).collect::<Vec<_>>())
    }
}

/// Judges each pair of consecutive commands of the stream (`error(prev,
/// cur)`, the relative error of what moved from `prev` to `cur`) from
/// `ramp_ns` after the stream's first command up to the ramp to rest at its
/// end; the ramp-up starts again where the stream had stopped mid-way (a
/// timeout: those commands count as slowed by it). `slowing` of `cur`
/// other than none: counted, not judged.
pub fn judge_velocity(
    rec: &Recording,
    ramp_ns: u64,
    mut error: impl FnMut(&JointCommand, &JointCommand) -> f64,
) -> Velocity {
    let mut v = Velocity {
        ramp_ns,
        ..Velocity::default()
    };
    let Some(first) = rec.commands.iter().position(|c| rec.serves(c)) else {
        return v;
    };
    let t0 = rec.commands[first].trajectory_time_ns;
    let end = rec.final_stop().unwrap_or(rec.commands.len());
    // Where the current stretch of the stream began: its first command, or
    // the first after the stream had stopped mid-way (its timeout passed
    // when the client's samples stalled): each stretch ramps up anew.
    let mut stretch = t0;
    for k in (first + 1)..end {
        let (prev, cur) = (&rec.commands[k - 1], &rec.commands[k]);
        if !rec.serves(cur) {
            continue;
        }
        if stopping(prev) && !stopping(cur) {
            stretch = cur.trajectory_time_ns;
        }
        if cur.tick != prev.tick + 1 {
            continue;
        }
        if !streaming(cur) {
            // At rest after a stream that stopped mid-way.
            *v.slowed.entry(Slowing::Timeout.name()).or_insert(0) += 1;
            continue;
        }
        if cur.trajectory_time_ns.saturating_sub(stretch) < ramp_ns {
            v.ramp += 1;
            continue;
        }
        let t = cur.trajectory_time_ns.saturating_sub(t0);
        match Slowing::try_from(cur.slowing) {
            Ok(Slowing::None) => v.judged.push((t, error(prev, cur))),
            Ok(s) => *v.slowed.entry(s.name()).or_insert(0) += 1,
            Err(_) => *v.slowed.entry("unknown").or_insert(0) += 1,
        }
    }
    v
}

/// The ramp-up to leave out before judging a stream's velocity, ns: twice
/// the time the limits need to reach (or leave) the fastest velocity each
/// joint had, from rest (the output accelerates, then closes the lag it
/// built up), plus [`BOUND_PERIODS`] periods.
pub fn ramp_ns(
    args: &StreamArgs,
    limits: &CommandLimits,
    peak_velocity: &[f64],
    period_ns: u64,
) -> u64 {
    if let Some(ms) = args.ramp_ms {
        return (ms.max(0.0) * 1e6) as u64;
    }
    let n = peak_velocity.len();
    let t = stopping_time(limits, peak_velocity, &vec![0.0; n]);
    (2.0 * t * 1e9).ceil() as u64 + BOUND_PERIODS * period_ns
}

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

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(n: usize) -> CommandLimits {
        CommandLimits {
            lower: vec![-3.0; n],
            upper: vec![3.0; n],
            velocity: vec![2.0; n],
            acceleration: vec![10.0; n],
            jerk: vec![100.0; n],
            jerk_limited: true,
        }
    }

    #[test]
    fn the_braking_time_bounds_the_jerk_limited_stop() {
        // From 2 rad/s at zero acceleration: 2/10 + 10/100 = 0.3 s.
        assert!((braking_time(2.0, 0.0, 10.0, 100.0) - 0.3).abs() < 1e-12);
        // Below a^2/j the triangle 2 sqrt(v/j) is shorter than the bound.
        let v = 0.5;
        assert!(2.0 * (v / 100.0f64).sqrt() <= braking_time(v, 0.0, 10.0, 100.0));
        // An acceleration along the motion takes longer.
        assert!(braking_time(2.0, 5.0, 10.0, 100.0) > 0.3);
        assert_eq!(braking_time(2.0, 0.0, f64::INFINITY, 100.0), 0.0);
        // Simulated: jerk-limited braking from 2 rad/s stops within it.
        let (mut vel, mut acc, mut t, dt) = (2.0f64, 0.0f64, 0.0, 1e-5);
        while vel > 0.0 {
            // Bang-bang on the jerk toward -a until the velocity left
            // equals what ramping the acceleration back to 0 removes.
            let ramp_back = acc * acc / (2.0 * 100.0);
            let j = if vel <= ramp_back { 100.0 } else { -100.0 };
            acc = (acc + j * dt).clamp(-10.0, 10.0);
            vel += acc * dt;
            t += dt;
        }
        assert!(t <= 0.3 + 1e-3, "{t}");
        let l = limits(2);
        assert!((stopping_time(&l, &[2.0, 1.0], &[0.0, 0.0]) - 0.3).abs() < 1e-12);
        let velocity_only = CommandLimits {
            jerk_limited: false,
            ..l
        };
        assert_eq!(stopping_time(&velocity_only, &[2.0, 1.0], &[0.0, 0.0]), 0.0);
    }

    fn command(tick: u64, seq: u64, qdot: f64, state: ControllerState, mode: Mode) -> JointCommand {
        let mut c = JointCommand {
            tick,
            joint_count: 1,
            target_sequence: seq,
            trajectory_time_ns: (tick + 1) * 1_000_000,
            state: state as u32,
            mode: mode as u32,
            ..JointCommand::default()
        };
        c.qdot[0] = qdot;
        c.q[0] = 0.001 * tick as f64;
        c
    }

    /// A jog stream of samples 1..=3 at 1 rad/s from tick 10; the last
    /// sample taken at tick 30; the timeout at tick 130; `rest` ticks later
    /// at rest.
    fn stream(rest: u64, error_at: Option<u64>) -> Recording {
        let mut commands = Vec::new();
        for k in 0..10 {
            commands.push(command(k, 0, 0.0, ControllerState::Converged, Mode::Joint));
        }
        for k in 10..130 {
            let seq = if k < 20 {
                1
            } else if k < 30 {
                2
            } else {
                3
            };
            let mut c = command(k, seq, 1.0, ControllerState::Tracking, Mode::Jog);
            if Some(k) == error_at {
                c.qdot[0] = 2.0;
            }
            commands.push(c);
        }
        for k in 130..130 + rest {
            let mut c = command(k, 3, 0.5, ControllerState::Tracking, Mode::Jog);
            c.slowing = Slowing::Timeout as u32;
            commands.push(c);
        }
        let q = commands.last().unwrap().q[0];
        for k in 130 + rest..130 + rest + 25 {
            let mut c = command(k, 3, 0.0, ControllerState::Holding, Mode::Idle);
            c.q[0] = q;
            commands.push(c);
        }
        Recording {
            commands,
            first_seq: 1,
            last_seq: 3,
            sent: 3,
        }
    }

    #[test]
    fn the_stop_is_timed_from_the_last_sample_on_the_trajectory_clock() {
        let l = limits(1);
        // 1 rad/s: 1/10 + 10/100 = 0.2 s to brake; timeout 100 ms.
        let s = analyse_stop(&stream(150, None), &l, 1_000_000, 100_000_000);
        assert_eq!(s.peak_velocity, vec![1.0]);
        assert_eq!(s.stopping_ns, 200_000_000);
        assert_eq!(s.bound_ns, 100_000_000 + 200_000_000 + 5_000_000);
        // Taken at tick 30 (deadline 30 ms); timeout at tick 130 (setpoint
        // 131 ms): 101 ms; at rest at tick 280 (setpoint 281 ms): 251 ms.
        assert_eq!(s.timeout_after_ns, Some(101_000_000));
        assert_eq!(s.rest_after_ns, Some(251_000_000));
        assert!(s.stayed_at_rest && s.ok());
        assert!(s.reversed.is_empty() && s.overshoot == vec![0.0], "{s:?}");
        // A stop mid-way (the samples stalled past the timeout, the arm at
        // rest a while) is not the final one.
        let mut rec = stream(150, None);
        for c in &mut rec.commands[60..70] {
            c.slowing = Slowing::Timeout as u32;
        }
        for c in &mut rec.commands[70..80] {
            c.qdot[0] = 0.0;
            c.mode = Mode::Idle as u32;
            c.state = ControllerState::Holding as u32;
        }
        assert_eq!(analyse_stop(&rec, &l, 1_000_000, 100_000_000), s);
        // A stop that goes past its rest posture and comes back.
        let mut back = stream(150, None);
        let q_end = back.commands[279].q[0];
        for k in 250..280 {
            back.commands[k].qdot[0] = -0.5;
            back.commands[k].q[0] = q_end + 0.001 * (280 - k) as f64;
        }
        let s = analyse_stop(&back, &l, 1_000_000, 100_000_000);
        assert_eq!(s.reversed, vec![0]);
        assert!((s.overshoot[0] - 0.030).abs() < 1e-9, "{s:?}");
        // Too slow a stop fails.
        let slow = analyse_stop(&stream(400, None), &l, 1_000_000, 100_000_000);
        assert!(!slow.ok(), "{slow:?}");
        // Never at rest: no time, not ok.
        let mut never = stream(150, None);
        never.commands.truncate(200);
        let s = analyse_stop(&never, &l, 1_000_000, 100_000_000);
        assert_eq!(s.rest_after_ns, None);
        assert!(!s.ok());
    }

    #[test]
    fn the_velocity_is_judged_after_the_ramp_and_before_the_stop() {
        let rec = stream(150, Some(100));
        let v = judge_velocity(&rec, 20_000_000, |_, c| (c.qdot[0] - 1.0).abs());
        // Stream commands from tick 10 to 129: the pairs from tick 11 on;
        // 20 ms of ramp from tick 10 (setpoint 11 ms): ticks 11..=29.
        assert_eq!(v.ramp, 19);
        assert_eq!(v.judged.len(), 100);
        let e = v.errors();
        assert_eq!((e.p50, e.max), (0.0, 1.0));
        assert!(v.slowed.is_empty());
        // Slowed commands are counted by reason, not judged.
        let mut rec = stream(150, None);
        for c in &mut rec.commands[60..70] {
            c.slowing = Slowing::Limit as u32;
        }
        let v = judge_velocity(&rec, 20_000_000, |_, _| 0.0);
        assert_eq!(v.slowed.get("limit"), Some(&10));
        assert_eq!(v.judged.len(), 90);
        // A stream that stopped mid-way (ticks 60..70 ramping to rest,
        // 70..80 at rest): those count as timeout, and ticks 80..=99 ramp up
        // again.
        let mut rec = stream(150, None);
        for c in &mut rec.commands[60..70] {
            c.slowing = Slowing::Timeout as u32;
        }
        for c in &mut rec.commands[70..80] {
            c.mode = Mode::Idle as u32;
            c.state = ControllerState::Holding as u32;
        }
        let v = judge_velocity(&rec, 20_000_000, |_, _| 0.0);
        assert_eq!(v.slowed.get("timeout"), Some(&20));
        assert_eq!(v.ramp, 19 + 20);
        assert_eq!(v.judged.len(), 100 - 20 - 20);
    }

    #[test]
    fn vectors_parse_and_refuse_what_is_not_three_finite_numbers() {
        assert_eq!(vector3("1, -2,3.5"), Ok([1.0, -2.0, 3.5]));
        assert!(
            vector3("1,2").is_err() && vector3("1,2,x").is_err() && vector3("1,2,inf").is_err()
        );
    }
}
