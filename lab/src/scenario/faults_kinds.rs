//! The fault checks of the command kinds (wire v7), run by `faults` after
//! its rejections: a jog above the velocity limit (clamped, not
//! rejected), a speed override inside 0..1 (followed at a bounded rate), a
//! motion while halted (rejected), and a halt during a fast motion (braked
//! within the limits and the time they allow; resumed, the goal
//! converges). Every command of these checks goes through the limit check.

use rtik_kinematics::JointVector;
use rtik_shared_types::{
    monotonic_ns, ControllerState, JointCommand, RejectReason, Slowing, Status,
};
use serde_json::{json, Value};

use super::streams::{self, StreamParams, Watch, BOUND_PERIODS};
use crate::report::Report;
use crate::scenario::ScenarioError;
use rtik_client::Connection;

/// How long `faults` waits for a Status that shows a reaction, while
/// commands keep coming (the heartbeat catches a dead controller sooner):
/// fifty status periods at the default 10 Hz, so only a controller that did
/// not react fails it, not a slow machine.
pub(super) const STATUS_WINDOW_NS: u64 = 5_000_000_000;

/// How fast the override in force may follow the one asked, per second
/// (docs/protocol.md: "at most 2 per second").
pub const OVERRIDE_RATE: f64 = 2.0;

/// The override asked for inside 0..1.
const OVERRIDE: f64 = 0.5;

/// The jog above the limit: this many times the joint's velocity limit.
const JOG_OVER_LIMIT: f64 = 3.0;

/// Trajectory time any one step of these checks may take before it gives
/// up (a guard: the checks judge what they saw).
const PATIENCE_NS: u64 = 20_000_000_000;

/// A halt is sent once a joint of the fast motion reaches this fraction of
/// its velocity limit.
const FAST: f64 = 0.9;

/// One check's outcome, as `faults` keeps them.
pub struct Check {
    pub case: &'static str,
    pub expected: String,
    pub got: String,
    pub ok: bool,
}

impl Check {
    pub fn to_json(&self) -> Value {
        json!({"case": self.case, "expected": self.expected, "got": self.got, "ok": self.ok})
    }
}

/// Receives commands (each through `w`, and into `seen` if given) until one
/// satisfies `pred`, or [`PATIENCE_NS`] of trajectory time went by (None).
fn until(
    conn: &mut Connection,
    w: &mut Watch,
    mut seen: Option<&mut Vec<JointCommand>>,
    mut pred: impl FnMut(&JointCommand, ControllerState) -> bool,
) -> Result<Option<JointCommand>, ScenarioError> {
    let mut t0 = None::<u64>;
    loop {
        let r = conn.wait_command(|_| true)?;
        let c = r.command;
        w.see(&c);
        if let Some(v) = seen.as_deref_mut() {
            v.push(c);
        }
        if pred(&c, r.state) {
            return Ok(Some(c));
        }
        let start = *t0.get_or_insert(c.trajectory_time_ns);
        if c.trajectory_time_ns.saturating_sub(start) > PATIENCE_NS {
            return Ok(None);
        }
    }
}

/// The next command, through `w`.
fn next(conn: &mut Connection, w: &mut Watch) -> Result<JointCommand, ScenarioError> {
    let c = conn.wait_command(|_| true)?.command;
    w.see(&c);
    Ok(c)
}

/// The newest Status once it satisfies `pred` (or the last one seen, after
/// `faults`' status window), and whether it did; every command meanwhile
/// goes through `w`.
fn status(
    conn: &mut Connection,
    w: &mut Watch,
    pred: impl Fn(&Status) -> bool,
) -> Result<(Status, bool), ScenarioError> {
    let t0 = monotonic_ns();
    loop {
        let st = conn.poll_status();
        if let Some(s) = st.filter(|s| pred(s)) {
            return Ok((s, true));
        }
        if let Some(c) = conn.poll_command()? {
            w.see(&c.command);
        }
        if monotonic_ns() - t0 > STATUS_WINDOW_NS {
            return Ok((st.unwrap_or_default(), false));
        }
    }
}

/// The joint with the most room to travel from `q`, its direction, and that
/// room.
fn roomiest(conn: &Connection, q: &JointVector) -> (usize, f64, f64) {
    let l = conn.limits();
    let mut best = (0, 1.0, 0.0);
    for i in 0..l.velocity.len() {
        let (up, down) = (l.upper[i] - q[i], q[i] - l.lower[i]);
        let (dir, room) = if up >= down { (1.0, up) } else { (-1.0, down) };
        // Room in seconds at the velocity limit, so a slow joint counts.
        if room / l.velocity[i] > best.2 / l.velocity[best.0] {
            best = (i, dir, room);
        }
    }
    best
}

/// Runs the checks into `r`; their outcomes, in order.
pub fn run(conn: &mut Connection, r: &mut Report) -> Result<Vec<Check>, ScenarioError> {
    let mut w = Watch::new(conn);
    let limits = conn.limits().clone();
    let period_ns = super::period_ns(conn);
    let mut checks = Vec::new();
    if !streams::go_ready(conn, &mut w)? {
        r.fail("command kinds: the joints goal to the ready posture did not converge");
        w.report(r, &limits);
        return Ok(checks);
    }
    checks.push(jog_above_the_limit(conn, r, &mut w, period_ns)?);
    checks.push(override_inside(conn, r, &mut w, period_ns)?);
    checks.push(motion_while_halted(conn, r, &mut w)?);
    checks.push(halt_during_a_fast_motion(conn, r, &mut w, period_ns)?);
    w.report(r, &limits);
    for c in &checks {
        r.line(format!(
            "  {:<30} -> {} {}",
            c.case,
            c.got,
            if c.ok { "ok" } else { "FAIL" }
        ));
        if !c.ok {
            r.fail(format!(
                "{}: expected {}, got {}",
                c.case, c.expected, c.got
            ));
        }
    }
    Ok(checks)
}

/// A jog of [`JOG_OVER_LIMIT`] times a joint's velocity limit: taken (not
/// rejected), scaled down to the limit (`slowing` limit on every command
/// while it streams, the joint at its limit velocity and no faster), then
/// at rest within the bound after the stream.
fn jog_above_the_limit(
    conn: &mut Connection,
    r: &mut Report,
    w: &mut Watch,
    period_ns: u64,
) -> Result<Check, ScenarioError> {
    let limits = conn.limits().clone();
    let n = limits.velocity.len();
    let q = conn.model().ready();
    let (joint, dir, room) = roomiest(conn, &q);
    let v_limit = limits.velocity[joint];
    // Long enough to reach the limit velocity, short enough to stay (at
    // half the room) clear of the position limit.
    let reach_s = streams::stopping_time(&limits, &[v_limit], &[0.0]);
    let duration = (reach_s + 0.3).min(0.5 * room / v_limit);
    let mut jog = vec![0.0; n];
    jog[joint] = dir * JOG_OVER_LIMIT * v_limit;
    let rejected0 = conn.poll_status().map(|s| s.targets_rejected).unwrap_or(0);
    let stream = StreamParams {
        rate: 100.0,
        duration,
        timeout_ms: 100,
        tolerance: 1.0,
        ramp_ms: Some(0.0),
    };
    let before = w.check.violations();
    let rec = streams::record(conn, &stream, w, |c| c.send_jog(&jog, 100_000_000))?;
    let (st, _) = status(conn, w, |s| s.time_ns > 0)?;
    let rejected = st.targets_rejected.saturating_sub(rejected0);
    let served = rec.commands.iter().filter(|c| rec.serves(c)).count();
    let v = streams::judge_velocity(&rec, 0, |_, _| 0.0);
    let limited = v.slowed.get("limit").copied().unwrap_or(0);
    let other = v.judged.len() as u64 + v.slowed.values().sum::<u64>() - limited;
    let stop = streams::analyse_stop(&rec, &limits, period_ns, stream.timeout_ns());
    let peak = stop.peak_velocity[joint];
    let violations = w.check.violations() - before;
    // The limit velocity is reached when the stream lasts long enough.
    let reached = peak >= FAST * v_limit || duration < reach_s + 0.05;
    let ok = rejected == 0
        && served > 0
        && limited > 0
        && other == 0
        && violations == 0
        && reached
        && stop.ok();
    r.value(
        "jog_above_limit",
        json!({
            "joint": joint, "jog": jog[joint], "velocity_limit": v_limit,
            "peak_velocity": peak, "duration_s": duration, "commands_served": served,
            "slowing_limit": limited, "slowing_other": other, "rejected": rejected,
            "limit_violations": violations, "stop": stop.to_json(),
        }),
    );
    Ok(Check {
        case: "jog above the velocity limit",
        expected: "not rejected; slowing limit on every command while it streams; qdot within the limits (at the limit); at rest within the bound".into(),
        got: format!(
            "{rejected} rejected; slowing limit on {limited} commands, other on {other}; joint {joint} peak {peak:.4} of limit {v_limit:.4}; {violations} limit violations; at rest after {} (bound {:.1} ms)",
            stop.rest_after_ns.map(|t| format!("{:.1} ms", t as f64 * 1e-6)).unwrap_or_else(|| "never".into()),
            stop.bound_ns as f64 * 1e-6
        ),
        ok,
    })
}

/// An override of [`OVERRIDE`] and back to 1: the one in force
/// (`JointCommand::speed_override`) moves toward it by at most
/// [`OVERRIDE_RATE`] x period per command, never away, and gets there;
/// Status shows the one asked at once and the one in force.
fn override_inside(
    conn: &mut Connection,
    r: &mut Report,
    w: &mut Watch,
    period_ns: u64,
) -> Result<Check, ScenarioError> {
    let step = OVERRIDE_RATE * period_ns as f64 * 1e-9;
    let mut got = Vec::new();
    let mut ok = true;
    let mut legs = Vec::new();
    for target in [OVERRIDE, 1.0] {
        conn.send_override(target)?;
        let mut seen = Vec::new();
        let mut prev = None::<JointCommand>;
        let (mut largest, mut away) = (0.0f64, 0u64);
        let reached = until(conn, w, Some(&mut seen), |c, _| {
            if let Some(p) = prev.filter(|p| p.tick + 1 == c.tick) {
                let d = c.speed_override - p.speed_override;
                largest = largest.max(d.abs());
                if d * (target - p.speed_override) < 0.0 {
                    away += 1;
                }
            }
            prev = Some(*c);
            c.speed_override == target
        })?;
        let commands = seen.len();
        let (st, shown) = status(conn, w, |s| {
            s.speed_override == target && s.requested_override == target
        })?;
        let leg_ok = reached.is_some() && largest <= step * (1.0 + 1e-9) && away == 0 && shown;
        ok &= leg_ok;
        got.push(format!(
            "to {target}: reached {} after {commands} commands, largest change {largest:.6} per command, {away} away; Status {}/{}",
            reached.is_some(), st.speed_override, st.requested_override
        ));
        legs.push(json!({
            "to": target, "reached": reached.is_some(), "commands": commands,
            "largest_change": largest, "changes_away": away,
            "status_override": st.speed_override, "status_requested": st.requested_override,
        }));
    }
    r.value("override", json!({"step_bound": step, "legs": legs}));
    Ok(Check {
        case: "override inside 0..1",
        expected: format!(
            "followed by at most {step} per command, never away, reached; Status shows it"
        ),
        got: got.join("; "),
        ok,
    })
}

/// A halt at rest, then a joints goal while halted: rejected `halted`,
/// the arm stays halted; resume ends the halt.
fn motion_while_halted(
    conn: &mut Connection,
    r: &mut Report,
    w: &mut Watch,
) -> Result<Check, ScenarioError> {
    let halts0 = conn.poll_status().map(|s| s.halts).unwrap_or(0);
    conn.send_halt()?;
    let halted = until(conn, w, None, |_, s| s == ControllerState::Halted)?.is_some();
    let rejected0 = conn.poll_status().map(|s| s.targets_rejected).unwrap_or(0);
    let n = conn.model().dof();
    let ready = conn.model().ready();
    let seq = conn.send_joints(&ready.as_slice()[..n])?;
    let (st, seen) = status(conn, w, |s| s.targets_rejected > rejected0)?;
    let reason = seen.then(|| st.last_reject_reason().ok()).flatten();
    // Still halted, not serving the goal.
    let c = next(conn, w)?;
    let still = c.state == ControllerState::Halted as u32 && c.target_sequence != seq;
    conn.send_resume()?;
    let resumed = until(conn, w, None, |_, s| {
        !matches!(s, ControllerState::Halted | ControllerState::Halting)
    })?
    .is_some();
    let halts = conn.poll_status().map(|s| s.halts).unwrap_or(0) - halts0;
    let ok = halted && reason == Some(RejectReason::Halted) && still && resumed && halts == 1;
    r.value(
        "motion_while_halted",
        json!({"halted": halted, "reason": reason.map(|x| x.name()), "stayed_halted": still,
               "resumed": resumed, "halts_counted": halts}),
    );
    Ok(Check {
        case: "motion while halted",
        expected: "halted; the joints goal rejected halted; still halted; resumed; 1 halt counted"
            .into(),
        got: format!(
            "halted {halted}; {}; still halted {still}; resumed {resumed}; {halts} halt(s) counted",
            reason.map(|x| x.name()).unwrap_or("no rejection seen")
        ),
        ok,
    })
}

/// A joints goal far off; once a joint moves at [`FAST`] of its velocity
/// limit, a halt: `halting`, then `halted` at rest (every qdot 0) no later
/// than the time the limits need to brake from the state the halt met,
/// plus [`BOUND_PERIODS`] periods; every command within the limits. Then
/// resume: the goal converges, on its posture.
fn halt_during_a_fast_motion(
    conn: &mut Connection,
    r: &mut Report,
    w: &mut Watch,
    period_ns: u64,
) -> Result<Check, ScenarioError> {
    let limits = conn.limits().clone();
    let n = limits.velocity.len();
    let here = next(conn, w)?;
    // Each joint to a quarter of its range from the limit farther away.
    let mut goal = vec![0.0; n];
    for (i, g) in goal.iter_mut().enumerate() {
        let (lo, hi) = (limits.lower[i], limits.upper[i]);
        let (a, b) = (lo + 0.25 * (hi - lo), lo + 0.75 * (hi - lo));
        *g = if (here.q[i] - a).abs() > (here.q[i] - b).abs() {
            a
        } else {
            b
        };
    }
    let before = w.check.violations();
    let halts0 = conn.poll_status().map(|s| s.halts).unwrap_or(0);
    let seq = conn.send_joints(&goal)?;
    let mut last = None::<JointCommand>;
    let fast = until(conn, w, None, |c, s| {
        last = Some(*c);
        c.target_sequence == seq
            && (s == ControllerState::Converged
                || (0..n).any(|i| c.qdot[i].abs() >= FAST * limits.velocity[i]))
    })?;
    let fast = fast.filter(|c| c.state == ControllerState::Tracking as u32);
    conn.send_halt()?;
    let mut seen = Vec::new();
    let rest = until(conn, w, Some(&mut seen), |c, s| {
        s == ControllerState::Halted && (0..n).all(|i| c.qdot[i] == 0.0)
    })?;
    // The state the halt met: the last command before braking began.
    let first_halting = seen
        .iter()
        .position(|c| c.state == ControllerState::Halting as u32);
    let met = match first_halting {
        Some(0) => last,
        Some(k) => Some(seen[k - 1]),
        None => None,
    };
    // States from the halt on: tracking until it is taken, then halting,
    // then halted, nothing else.
    let mut order_ok = first_halting.is_some();
    let mut phase = 0;
    for c in &seen {
        let p = match ControllerState::try_from(c.state) {
            Ok(ControllerState::Tracking) => 0,
            Ok(ControllerState::Halting) => 1,
            Ok(ControllerState::Halted) => 2,
            _ => 3,
        };
        if p < phase || p == 3 {
            order_ok = false;
        }
        phase = p;
    }
    let (stopping_ns, rest_after_ns) = match (met, rest) {
        (Some(m), Some(rest)) => {
            let v: Vec<f64> = (0..n).map(|i| m.qdot[i]).collect();
            let a: Vec<f64> = (0..n).map(|i| m.qddot[i]).collect();
            let t = streams::stopping_time(&limits, &v, &a);
            (
                Some((t * 1e9).ceil() as u64),
                Some(rest.trajectory_time_ns.saturating_sub(m.trajectory_time_ns)),
            )
        }
        _ => (None, None),
    };
    let bound_ns = stopping_ns.map(|t| t + BOUND_PERIODS * period_ns);
    let halting_commands = seen
        .iter()
        .filter(|c| c.state == ControllerState::Halting as u32)
        .count();
    let braking_slowed = seen
        .iter()
        .filter(|c| c.state == ControllerState::Halting as u32)
        .all(|c| c.slowing == Slowing::Halt as u32);
    let violations = w.check.violations() - before;
    // Resume: the goal goes on and converges on its posture.
    conn.send_resume()?;
    let done = until(conn, w, None, |c, s| {
        c.target_sequence == seq && s == ControllerState::Converged
    })?;
    let off = done.map(|c| (0..n).map(|i| (c.q[i] - goal[i]).abs()).fold(0.0, f64::max));
    let halts = conn.poll_status().map(|s| s.halts).unwrap_or(0) - halts0;
    let within = matches!((rest_after_ns, bound_ns), (Some(t), Some(b)) if t <= b);
    let ok = fast.is_some()
        && order_ok
        && halting_commands > 0
        && braking_slowed
        && within
        && violations == 0
        && off.is_some_and(|e| e <= 1e-9)
        && halts == 1;
    let peak = met
        .map(|m| {
            (0..n)
                .map(|i| m.qdot[i].abs() / limits.velocity[i])
                .fold(0.0, f64::max)
        })
        .unwrap_or(0.0);
    let ms = |t: Option<u64>| {
        t.map(|t| format!("{:.1} ms", t as f64 * 1e-6))
            .unwrap_or_else(|| "never".into())
    };
    r.value(
        "halt",
        json!({
            "fast": fast.is_some(), "speed_at_halt": peak, "states_in_order": order_ok,
            "halting_commands": halting_commands, "slowing_halt": braking_slowed,
            "rest_after_ns": rest_after_ns, "bound_ns": bound_ns, "stopping_ns": stopping_ns,
            "limit_violations": violations, "halts_counted": halts,
            "resumed_converged": done.is_some(), "final_joint_error": off,
        }),
    );
    Ok(Check {
        case: "halt during a fast motion",
        expected: "halting then halted, slowing halt, at rest within the braking time the limits allow, within the limits; resumed, the goal converges on its posture".into(),
        got: format!(
            "halted at {:.0}% of a velocity limit; states in order {order_ok}; {halting_commands} halting commands (slowing halt: {braking_slowed}); at rest after {} (bound {}); {violations} limit violations; resumed: {}; {halts} halt(s) counted",
            peak * 100.0,
            ms(rest_after_ns),
            ms(bound_ns),
            match off {
                Some(e) => format!("converged {e:.1e} from the posture"),
                None => "did not converge".into(),
            }
        ),
        ok,
    })
}
