//! Every command of a recorded stream against the limits the controller
//! announced, per tick and in wall-clock time.
//!
//! - Per tick (consecutive tick numbers): `q` within the position limits,
//!   `qdot` and `qddot` within the velocity and acceleration limits, the
//!   carried `qdot` changing by at most a period of acceleration and the
//!   carried `qddot` by at most a period of jerk, and `q` agreeing with
//!   `qdot` (the mean velocity over the period within half a period squared
//!   of jerk of the ends' mean).
//! - In wall-clock time (`publish_ns`): over every window of 20 ms or more,
//!   each joint moves at most its velocity limit times the window plus
//!   three periods, and its commanded velocity changes by at most its
//!   acceleration limit times the same. A controller ticked too fast moves
//!   the arm too far in such a window even when every tick looks legal.
//!
//! A tick after which the command legitimately goes on from the measured
//! state (a reset, the first state, the loop's own stall) is a rebase: the
//! per-tick checks skip that step, the wall-clock ones do not.

use rtik_shared_types::{ControllerState, JointCommand, ModelInfo};

/// The announced limits of the first `n` joints.
#[derive(Clone, Debug)]
pub struct Limits {
    pub n: usize,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
    pub jerk: Vec<f64>,
    pub period_s: f64,
}

impl Limits {
    pub fn of(info: &ModelInfo, rate_hz: f64) -> Limits {
        let n = info.joint_count as usize;
        Limits {
            n,
            lower: info.lower[..n].to_vec(),
            upper: info.upper[..n].to_vec(),
            velocity: info.command_max_velocity[..n].to_vec(),
            acceleration: info.command_max_acceleration[..n].to_vec(),
            jerk: info.command_max_jerk[..n].to_vec(),
            period_s: 1.0 / rate_hz,
        }
    }
}

/// What a check found: each violation, described (empty: none), and how
/// many steps and windows were checked.
#[derive(Debug, Default)]
pub struct Verdict {
    pub violations: Vec<String>,
    pub ticks_checked: usize,
    pub windows_checked: usize,
}

impl Verdict {
    /// Panics with the first violations, if any.
    pub fn assert_none(&self, what: &str) {
        assert!(
            self.violations.is_empty(),
            "{what}: {} limit violation(s), e.g.:\n{}",
            self.violations.len(),
            self.violations[..self.violations.len().min(8)].join("\n")
        );
    }
}

fn rebase(prev: &JointCommand, c: &JointCommand) -> bool {
    let resumed =
        |s: u32| s == ControllerState::Waiting as u32 || s == ControllerState::Fault as u32;
    resumed(prev.state) && !resumed(c.state)
}

/// Checks `commands` (in the order published) against `l`. `rebases`:
/// ticks after which the command may go on from elsewhere (besides the
/// resets and first states seen in the stream).
pub fn check(commands: &[JointCommand], l: &Limits, rebases: &[u64]) -> Verdict {
    let mut v = Verdict::default();
    let dt = l.period_s;
    let tol = 1e-6;
    for (k, c) in commands.iter().enumerate() {
        for i in 0..l.n {
            let (q, qd, qdd) = (c.q[i], c.qdot[i], c.qddot[i]);
            if !(q.is_finite() && qd.is_finite() && qdd.is_finite()) {
                v.violations
                    .push(format!("tick {}: joint {i} not finite", c.tick));
                continue;
            }
            if q < l.lower[i] || q > l.upper[i] {
                v.violations.push(format!(
                    "tick {}: joint {i} at {q} outside its limits",
                    c.tick
                ));
            }
            if qd.abs() > l.velocity[i] * (1.0 + tol) {
                v.violations
                    .push(format!("tick {}: joint {i} qdot {qd}", c.tick));
            }
            if qdd.abs() > l.acceleration[i] * (1.0 + tol) {
                v.violations
                    .push(format!("tick {}: joint {i} qddot {qdd}", c.tick));
            }
        }
        let Some(p) = k.checked_sub(1).map(|j| &commands[j]) else {
            continue;
        };
        if c.tick != p.tick + 1 || rebase(p, c) || rebases.contains(&c.tick) {
            continue;
        }
        v.ticks_checked += 1;
        for i in 0..l.n {
            let (a, j) = (l.acceleration[i], l.jerk[i]);
            let dqd = (c.qdot[i] - p.qdot[i]).abs() / dt;
            let dqdd = (c.qddot[i] - p.qddot[i]).abs() / dt;
            let mean_v = (c.q[i] - p.q[i]) / dt;
            let ends_v = 0.5 * (c.qdot[i] + p.qdot[i]);
            if dqd > a * (1.0 + tol) {
                v.violations.push(format!(
                    "tick {}: joint {i} qdot changed at {dqd} /s^2",
                    c.tick
                ));
            }
            if dqdd > j * (1.0 + tol) {
                v.violations.push(format!(
                    "tick {}: joint {i} qddot changed at {dqdd} /s^3",
                    c.tick
                ));
            }
            if (mean_v - ends_v).abs() > 0.5 * j * dt * dt + 1e-9 {
                v.violations.push(format!(
                    "tick {}: joint {i} moved at {mean_v}/s while qdot said {ends_v}",
                    c.tick
                ));
            }
        }
    }
    // Wall-clock windows of at least 20 ms.
    let window_ns = 20_000_000u64;
    let slack = 3.0 * dt;
    let mut j = 0;
    for (k, a) in commands.iter().enumerate() {
        j = j.max(k + 1);
        while j < commands.len() && commands[j].publish_ns < a.publish_ns + window_ns {
            j += 1;
        }
        let Some(b) = commands.get(j) else {
            break;
        };
        v.windows_checked += 1;
        let t = (b.publish_ns - a.publish_ns) as f64 * 1e-9;
        for i in 0..l.n {
            let moved = (b.q[i] - a.q[i]).abs();
            if moved > l.velocity[i] * (t + slack) * (1.0 + tol) {
                v.violations.push(format!(
                    "ticks {}..{}: joint {i} moved {moved} in {t} s of wall time (limit {}/s)",
                    a.tick, b.tick, l.velocity[i]
                ));
            }
            let sped = (b.qdot[i] - a.qdot[i]).abs();
            if sped > l.acceleration[i] * (t + slack) * (1.0 + tol) {
                v.violations.push(format!(
                    "ticks {}..{}: joint {i} velocity changed {sped} in {t} s of wall time (limit {}/s^2)",
                    a.tick, b.tick, l.acceleration[i]
                ));
            }
        }
    }
    v
}
