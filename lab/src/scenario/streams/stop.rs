//! The stop after a stream: how long the announced limits need to brake a
//! joint ([`braking_time`], [`stopping_time`]), and when the arm came to
//! rest against that bound ([`analyse_stop`]).

use rtik_shared_types::Slowing;
use serde_json::json;

use super::{at_rest, StreamRun, BOUND_PERIODS, REST_CONFIRM};
use rtik_client::limits::CommandLimits;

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
    rec: &StreamRun,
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

#[cfg(test)]
mod tests {
    use rtik_shared_types::{ControllerState, Mode};

    use super::super::fixtures::{limits, stream};
    use super::*;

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
}
