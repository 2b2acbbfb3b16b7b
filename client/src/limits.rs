//! Every command checked against the limits the controller announced: joint
//! positions within the model's limits, the reported velocity within the
//! velocity limits, and, when the controller is jerk limited, the finite
//! differences of consecutive commands (one loop period apart) within the
//! velocity, acceleration and jerk limits.

use rtik_shared_types::{JointCommand, ModelInfo};

/// The limits of the controller's announcement.
#[derive(Clone, Debug, PartialEq)]
pub struct CommandLimits {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
    pub jerk: Vec<f64>,
    pub jerk_limited: bool,
}

impl CommandLimits {
    pub fn of(info: &ModelInfo) -> CommandLimits {
        let n = (info.joint_count as usize).min(info.lower.len());
        CommandLimits {
            lower: info.lower[..n].to_vec(),
            upper: info.upper[..n].to_vec(),
            velocity: info.command_max_velocity[..n].to_vec(),
            acceleration: info.command_max_acceleration[..n].to_vec(),
            jerk: info.command_max_jerk[..n].to_vec(),
            jerk_limited: info.jerk_limited == 1,
        }
    }
}

/// Counts the commands that break a limit. Rounding allowances: 1e-9 on
/// the reported velocity, 1e-6 on the finite-difference velocity and
/// acceleration, 1e-3 on the jerk (the third difference of positions near
/// 3 rad carries about 1e-6 rad/s^3 of rounding).
#[derive(Clone, Debug)]
pub struct LimitCheck {
    limits: CommandLimits,
    period_s: f64,
    /// The last commands of consecutive ticks, newest last.
    recent: Vec<(u64, Vec<f64>)>,
    pub commands: u64,
    pub position: u64,
    pub velocity: u64,
    pub acceleration: u64,
    pub jerk: u64,
}

impl LimitCheck {
    pub fn new(limits: CommandLimits, period_s: f64) -> LimitCheck {
        LimitCheck {
            limits,
            period_s,
            recent: Vec::with_capacity(4),
            commands: 0,
            position: 0,
            velocity: 0,
            acceleration: 0,
            jerk: 0,
        }
    }

    /// The limits it checks against.
    pub fn limits(&self) -> &CommandLimits {
        &self.limits
    }

    /// Violations found: commands outside the position limits, plus those
    /// above the velocity, acceleration and jerk limits (a command that
    /// breaks two counts twice).
    pub fn violations(&self) -> u64 {
        self.position + self.velocity + self.acceleration + self.jerk
    }

    pub fn push(&mut self, c: &JointCommand) {
        let n = (c.joint_count as usize).min(self.limits.lower.len());
        let l = &self.limits;
        self.commands += 1;
        let q = &c.q[..n];
        if (0..n).any(|i| !(q[i] >= l.lower[i] && q[i] <= l.upper[i])) {
            self.position += 1;
        }
        if (0..n).any(|i| c.qdot[i].is_nan() || c.qdot[i].abs() > l.velocity[i] * (1.0 + 1e-9)) {
            self.velocity += 1;
        }
        if !l.jerk_limited {
            return;
        }
        // Differences only over consecutive ticks (a command the client
        // did not see breaks the chain).
        if self.recent.last().is_some_and(|(t, _)| *t + 1 != c.tick) {
            self.recent.clear();
        }
        if self.recent.len() == 4 {
            self.recent.remove(0);
        }
        self.recent.push((c.tick, q.to_vec()));
        let h = &self.recent;
        let dt = self.period_s;
        let m = h.len();
        let d1 = |a: usize, i: usize| (h[a].1[i] - h[a - 1].1[i]) / dt;
        let d2 = |a: usize, i: usize| (d1(a, i) - d1(a - 1, i)) / dt;
        let d3 = |a: usize, i: usize| (d2(a, i) - d2(a - 1, i)) / dt;
        if m >= 2 && (0..n).any(|i| d1(m - 1, i).abs() > l.velocity[i] * (1.0 + 1e-6)) {
            self.velocity += 1;
        }
        if m >= 3 && (0..n).any(|i| d2(m - 1, i).abs() > l.acceleration[i] * (1.0 + 1e-6)) {
            self.acceleration += 1;
        }
        if m >= 4 && (0..n).any(|i| d3(m - 1, i).abs() > l.jerk[i] * (1.0 + 1e-3)) {
            self.jerk += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> CommandLimits {
        CommandLimits {
            lower: vec![-1.0],
            upper: vec![1.0],
            velocity: vec![2.0],
            acceleration: vec![10.0],
            jerk: vec![100.0],
            jerk_limited: true,
        }
    }

    fn command(tick: u64, q: f64, qdot: f64) -> JointCommand {
        let mut c = JointCommand {
            tick,
            joint_count: 1,
            ..JointCommand::default()
        };
        c.q[0] = q;
        c.qdot[0] = qdot;
        c
    }

    #[test]
    fn a_smooth_stream_passes_and_each_kind_of_break_is_counted() {
        // q = j t^3 / 6 with j = 50: within every limit for 40 ms.
        let mut ok = LimitCheck::new(limits(), 1e-3);
        for k in 0..40u64 {
            let t = k as f64 * 1e-3;
            ok.push(&command(k, 50.0 * t * t * t / 6.0, 25.0 * t * t));
        }
        assert_eq!((ok.commands, ok.violations()), (40, 0));
        // A step of 1 mrad from rest: velocity 1 rad/s is fine, the
        // acceleration (1000 rad/s^2) and jerk are not.
        let mut step = LimitCheck::new(limits(), 1e-3);
        for (k, q) in [0.0, 0.0, 0.0, 0.001].iter().enumerate() {
            step.push(&command(k as u64, *q, 0.0));
        }
        assert_eq!((step.velocity, step.acceleration, step.jerk), (0, 1, 1));
        // Outside the position limits, and a reported velocity too high.
        let mut bad = LimitCheck::new(limits(), 1e-3);
        bad.push(&command(0, 1.5, 3.0));
        assert_eq!((bad.position, bad.velocity), (1, 1));
        // A gap in the ticks restarts the differences.
        let mut gap = LimitCheck::new(limits(), 1e-3);
        for (k, q) in [(0, 0.0), (1, 0.0), (2, 0.0), (9, 0.001)] {
            gap.push(&command(k, q, 0.0));
        }
        assert_eq!(gap.violations(), 0);
    }
}
