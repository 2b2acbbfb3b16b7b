//! Serving a twist or jog stream: the reference moves at the streamed
//! velocity (scaled by the override, damped near singular postures, within
//! the joint velocity limits, stopped at the position limits) until the
//! stream's timeout; then it stops and the arm comes to rest on it.

use rtik_shared_types::{ControllerState, Slowing};

use super::{ControlCore, Pending, Stream, StreamVelocity, Tick};
use crate::velocity::{limit_velocity, twist_velocity};

impl ControlCore {
    /// A new stream, or the next sample of the one being served: the
    /// velocity changes and the timeout starts again. A goal being served
    /// ends here (the reference goes on from where it is).
    pub(super) fn start_stream(&mut self, p: &Pending, velocity: StreamVelocity) {
        self.active = None;
        self.search = None;
        self.stream = Some(Stream {
            sequence: p.sequence,
            send_ns: p.send_ns,
            velocity,
            expires_ns: p.received_ns.saturating_add(p.timeout_ns),
            timed_out: false,
        });
    }

    pub(super) fn advance_stream(&mut self, t: &Tick) {
        let Some(mut s) = self.stream else {
            return;
        };
        if !s.timed_out && t.deadline_ns >= s.expires_ns {
            s.timed_out = true;
            self.counters.stream_timeouts += 1;
        }
        if s.timed_out {
            self.slowing = Slowing::Timeout;
            if self.smoother.settled_at(&self.q) {
                self.stream = None;
                self.state = ControllerState::Holding;
            } else {
                self.stream = Some(s);
            }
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
        let period_s = self.cfg.period_ns as f64 * 1e-9;
        let (lower, upper) = (self.model.lower_limits(), self.model.upper_limits());
        for i in 0..n {
            let next = self.q[i] + qd[i] * period_s;
            self.q[i] = next.clamp(lower[i], upper[i]);
            if self.q[i] != next {
                self.slowing = Slowing::Limit;
            }
        }
        self.stream = Some(s);
    }
}
