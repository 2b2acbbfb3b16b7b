//! What a tick publishes: the command, and the Status the shell sends at
//! its rate and on every state change.

use rtik_kinematics::{evaluate_into, smallest_singular_value, Goal, Other, MAX_JOINTS};
use rtik_shared_types::{ClosestKind, FaultReason, RejectReason, Status};

use super::{ControlCore, ShellFigures, Tick};
use crate::Nanos;

impl ControlCore {
    pub(super) fn fill_command(&mut self, t: &Tick) {
        let n = self.model.dof();
        let mode = self.mode();
        let c = &mut self.command;
        c.state = self.state as u32;
        c.tick = t.tick;
        c.deadline_ns = t.deadline.as_nanos();
        c.joint_count = n as u32;
        let (q, qd, qdd) = (self.smoother.q(), self.smoother.qd(), self.smoother.qdd());
        for i in 0..MAX_JOINTS {
            c.q[i] = if i < n { q[i] } else { 0.0 };
            c.qdot[i] = if i < n { qd[i] } else { 0.0 };
            c.qddot[i] = if i < n { qdd[i] } else { 0.0 };
        }
        // The setpoint is for one period after this tick's deadline, on the
        // trajectory's own clock: one period per command.
        let period = self.cfg.period;
        let first = *self
            .first_deadline
            .get_or_insert(t.deadline.saturating_sub(period.saturating_mul(t.tick)));
        c.trajectory_time_ns = first
            .saturating_add(period.saturating_mul(t.tick.saturating_add(1)))
            .as_nanos();
        c.mode = mode as u32;
        c.slowing = self.slowing as u32;
        c.speed_override = self.override_now;
        c.wake_ns = t.wake.as_nanos();
        c.targets_taken = self.counters.received;
        c.states_taken = self.counters.states_received;
        let target = match (&self.stream, &self.active) {
            (Some(s), _) => {
                c.target_sequence = s.sequence;
                c.target_send_ns = s.sent.as_nanos();
                c.target_client_id = self.served_client_id;
                Goal::Position(self.model.tip_position(self.smoother.q()))
            }
            (None, Some(a)) => {
                c.target_sequence = a.sequence;
                c.target_send_ns = a.sent.as_nanos();
                c.target_client_id = self.served_client_id;
                a.target
            }
            (None, None) => Goal::Position(self.model.tip_position(self.smoother.q())),
        };
        evaluate_into(&self.model, &target, self.smoother.q(), &mut self.ev);
        // Length units and radians apart: one norm of both mixes units.
        (c.position_error, c.orientation_error) = if self.active.is_some() {
            (
                self.ev.position_error.norm(),
                self.ev.orientation_error.norm(),
            )
        } else {
            (0.0, 0.0)
        };
        c.sigma_min = smallest_singular_value(&self.ev, &target);
        let tip = self.ev.chain.tip.p;
        c.tip = [tip.x, tip.y, tip.z];
        (
            c.closest_distance,
            c.closest_shape,
            c.closest_other,
            c.closest_kind,
        ) = match self.guard.closest {
            None => (0.0, 0, 0, ClosestKind::None as u32),
            Some(p) => {
                let (other, kind) = match p.other {
                    Other::Shape(j) => (j, ClosestKind::Shape),
                    Other::Obstacle(k) => (k, ClosestKind::Obstacle),
                };
                (p.distance, p.shape as u32, other as u32, kind as u32)
            }
        };
    }

    /// The Status at `now`: the core's own fields, the shell's figures
    /// and the loop's latency percentiles (which starts a new interval).
    /// Each call numbers a new Status.
    pub fn status(
        &mut self,
        now: Nanos,
        shell: &ShellFigures,
        stats: &mut crate::LatencyStats,
    ) -> &Status {
        self.fill_status(now);
        let s = &mut self.status;
        s.pid = shell.pid;
        s.rate_hz = shell.rate_hz;
        s.ticks = shell.ticks;
        s.overruns = shell.overruns;
        s.loop_allocations = shell.loop_allocations;
        s.transport_allocations = shell.transport_allocations;
        s.system_allocations = shell.system_allocations;
        s.pool_high_water_bytes = shell.pool_high_water_bytes;
        s.clock = shell.clock as u32;
        s.targets_lost = shell.targets_lost;
        s.halts_recovered = shell.halts_recovered;
        s.wakeups_ignored = shell.wakeups_ignored;
        s.lateness = stats.lateness.total();
        s.lateness_interval = stats.lateness.take_interval();
        s.compute = stats.compute.total();
        s.compute_interval = stats.compute.take_interval();
        s.sequence = self.status_sequence;
        self.status_sequence += 1;
        &self.status
    }

    /// The core's own Status fields at `now` (state, targets, staleness),
    /// without numbering a Status.
    pub fn peek_status(&mut self, now: Nanos) -> &Status {
        self.fill_status(now);
        &self.status
    }

    fn fill_status(&mut self, now: Nanos) {
        let s = &mut self.status;
        s.time_ns = now.as_nanos();
        s.state = self.state as u32;
        s.joint_count = self.model.dof() as u32;
        s.targets_received = self.counters.received;
        s.targets_rejected = self.counters.rejected;
        s.targets_superseded = self.counters.superseded;
        s.last_reject_reason = self
            .counters
            .last_reject_reason
            .unwrap_or(RejectReason::None) as u32;
        s.target_sequence = self.command.target_sequence;
        s.mode = self.command.mode;
        s.slowing = self.command.slowing;
        s.speed_override = self.override_now;
        s.requested_override = self.override_target;
        s.halts = self.counters.halts;
        s.stream_timeouts = self.counters.stream_timeouts;
        s.states_received = self.counters.states_received;
        s.states_rejected = self.counters.states_rejected;
        s.state_age_ns = self
            .last_state
            .map_or(Nanos::MAX, |t| now.saturating_sub(t))
            .as_nanos();
        s.state_error = self.state_error;
        s.feedback = self.cfg.feedback.mode as u32;
        s.fault_reason = self.watchdog.last_reason.unwrap_or(FaultReason::None) as u32;
        s.faults = self.counters.faults;
        s.resets = self.counters.resets;
        s.states_missed = self.counters.states_missed;
        s.state_sequence = self.watchdog.measured.map_or(0, |m| m.sequence);
        s.state_delay_ns = self.watchdog.delay.as_nanos();
        s.target_client_id = self.served_client_id;
        s.rejected_client_id = self.counters.rejected_client_id;
        s.rejected_sequence = self.counters.rejected_sequence;
        s.stalls = self.counters.stalls;
        let target_age = self
            .last_valid
            .map_or(Nanos::MAX, |t| now.saturating_sub(t));
        s.target_age_ns = target_age.as_nanos();
        s.stale = u32::from(self.last_valid.is_some() && target_age > self.cfg.stale_after);
        let c = &self.command;
        s.closest_distance = c.closest_distance;
        s.closest_shape = c.closest_shape;
        s.closest_other = c.closest_other;
        s.closest_kind = c.closest_kind;
        let g = &self.guard;
        let on = g.checks(&self.model);
        s.stop_distance = if on { g.distances.stop } else { 0.0 };
        s.collision_stops = g.stops;
        s.scene_version = g.scene_version;
        s.collision_shapes = if on {
            self.model.collision().shapes().len() as u32
        } else {
            0
        };
        s.obstacles = g.obstacles().len() as u32;
    }
}
