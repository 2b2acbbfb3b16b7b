//! Serving a twist or jog stream: the reference moves at the streamed
//! velocity (scaled by the override, damped near singular postures, within
//! the joint velocity limits, slowing before the position limits), reached
//! within the joint acceleration limits, until the stream's timeout; then
//! the output brakes to rest.

use rtik_shared_types::Slowing;

use super::{ControlCore, Pending, Stream, StreamVelocity, Tick};
use crate::velocity::{limit_velocity, twist_velocity};

/// The share of each joint's acceleration limit a stream's reference uses.
const STREAM_MARGIN: f64 = 0.9;

impl ControlCore {
    /// A new stream, or the next sample of the one being served: the
    /// velocity changes and the timeout starts again. A goal being served
    /// ends here (the reference goes on from where it is).
    pub(super) fn start_stream(&mut self, p: &Pending, velocity: StreamVelocity) {
        self.active = None;
        self.search = None;
        // The reference's velocity goes on from the stream's (a next
        // sample), or from the arm's own (a new stream, a goal replaced).
        let qd = match self.stream {
            Some(s) if !s.timed_out => s.qd,
            _ => *self.smoother.qd(),
        };
        self.stream = Some(Stream {
            sequence: p.sequence,
            sent: p.sent,
            velocity,
            expires: p.received.saturating_add(p.timeout),
            timed_out: false,
            qd,
        });
    }

    pub(super) fn advance_stream(&mut self, t: &Tick) {
        let Some(mut s) = self.stream else {
            return;
        };
        if !s.timed_out && t.deadline >= s.expires {
            s.timed_out = true;
            self.counters.stream_timeouts += 1;
        }
        if s.timed_out {
            // The tick brakes the output (see `ControlCore::tick`).
            self.stream = Some(s);
            return;
        }
        let n = self.model.dof();
        let o = self.override_now;
        let (mut qd, slowing) = match s.velocity {
            StreamVelocity::Jog(v) => (v * o, Slowing::None),
            StreamVelocity::Twist { task, frame, twist } => {
                let scaled = twist.map(|x| x * o);
                twist_velocity(&self.model, &self.q, task, frame, &scaled, &self.cfg.twist)
            }
        };
        self.slowing = slowing;
        if limit_velocity(n, &mut qd, &self.smoother.limits().velocity) {
            self.slowing = Slowing::Limit;
        }
        let period_s = self.cfg.period.as_secs_f64();
        let (lower, upper) = (self.model.lower_limits(), self.model.upper_limits());
        let a = self.smoother.limits().acceleration;
        for i in 0..n {
            // No faster toward a position limit than stopping there allows.
            let room = if qd[i] > 0.0 {
                upper[i] - self.q[i]
            } else {
                self.q[i] - lower[i]
            };
            let allowed = (2.0 * STREAM_MARGIN * a[i] * room.max(0.0)).sqrt();
            if qd[i].abs() > allowed {
                qd[i] = qd[i].signum() * allowed;
                self.slowing = Slowing::Limit;
            }
            // The reference's velocity follows, within the acceleration limit.
            let dv = STREAM_MARGIN * a[i] * period_s;
            s.qd[i] += (qd[i] - s.qd[i]).clamp(-dv, dv);
            let next = self.q[i] + s.qd[i] * period_s;
            self.q[i] = next.clamp(lower[i], upper[i]);
            if self.q[i] != next {
                s.qd[i] = 0.0;
                self.slowing = Slowing::Limit;
            }
        }
        self.stream = Some(s);
    }
}
