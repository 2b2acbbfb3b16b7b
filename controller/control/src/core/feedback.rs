//! The measured joint state in the loop, and its watchdog.
//!
//! With `feedback = state` the core starts in `waiting`: no command goes
//! out until the first valid joint state, and the first command is that
//! posture. Each later state is checked; a check broken trips the watchdog:
//!
//! | check | reason |
//! |---|---|
//! | no state for `state_timeout_periods` (checked every tick) | `no_state` |
//! | arrival minus `stamp_ns` above `max_state_age_periods` | `delayed` |
//! | more than `max_missed_states` consecutive `sequence` numbers missing | `dropped` |
//! | the same `stamp_ns` as the state before | `frozen` |
//! | a `stamp_ns` before the state before's | `stamp_backwards` |
//! | a NaN or infinite position (or a valid velocity) | `non_finite` |
//! | a position beyond a limit by more than `limit_margin` | `out_of_limits` |
//! | measured further than `resync_bound` from the command | `diverged` |
//!
//! A trip puts the core in `fault` at the next tick: the motion is dropped
//! and the command brakes to rest within the limits and holds (it never
//! jumps). `reset` (or, for `diverged` with `auto_resync`, the trip itself)
//! takes the command to the measured posture and velocity, and the core
//! holds there; IK goes on from it. A reset needs a fresh state that broke
//! no check, or it is rejected (`no_state`).

use rtik_kinematics::JointVector;
use rtik_shared_types::{
    ControllerState, FaultReason, Feedback, JointState, RejectReason, LAYOUT_VERSION,
    STATE_POSITION, STATE_VELOCITY,
};

use super::ControlCore;
use crate::Nanos;

/// A forward jump of a driver's sequence numbers larger than this is a
/// renumbering, not states missed (a driver at 1 MHz would need over an
/// hour to miss so many).
const RENUMBERED: u64 = 1 << 32;

/// Why a joint state was refused before any check of the watchdog: it is
/// not a state of this controller's arm, or not a measurement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateRefusal {
    /// Another `layout_version` (this one's is [`LAYOUT_VERSION`]).
    LayoutVersion(u32),
    /// Another `joint_count` than the model's.
    JointCount { got: u32, model: u32 },
    /// `valid` lacks the position bit.
    NoPosition,
    /// A NaN or infinite position (or velocity, where valid).
    NonFinite,
}

impl StateRefusal {
    /// A small number per kind (for telling each kind once).
    pub fn kind(self) -> u32 {
        match self {
            StateRefusal::LayoutVersion(_) => 0,
            StateRefusal::JointCount { .. } => 1,
            StateRefusal::NoPosition => 2,
            StateRefusal::NonFinite => 3,
        }
    }
}

impl std::fmt::Display for StateRefusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StateRefusal::LayoutVersion(v) => write!(
                f,
                "layout_version {v}, this controller's is {LAYOUT_VERSION}: build the driver against the same rtik"
            ),
            StateRefusal::JointCount { got, model } => write!(
                f,
                "joint_count {got}, the model has {model} joints: does the driver run the model the controller runs?"
            ),
            StateRefusal::NoPosition => write!(
                f,
                "no position (bit 1 of `valid` not set): a driver must send measured positions"
            ),
            StateRefusal::NonFinite => write!(
                f,
                "a NaN or infinite position or velocity: the driver's measurement is broken"
            ),
        }
    }
}

/// The last joint state taken, and what the watchdog remembers of it.
#[derive(Clone, Copy, Debug)]
pub(super) struct Measured {
    pub q: JointVector,
    /// Measured velocities (zero when the driver gives none).
    pub qd: JointVector,
    pub sequence: u64,
    /// Its `stamp_ns`.
    pub stamp: Nanos,
    /// When the controller took it.
    pub arrived: Nanos,
    /// It broke no check: a reset may start from it.
    pub sound: bool,
}

/// The watchdog's state between ticks.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Watchdog {
    pub measured: Option<Measured>,
    /// A check broken this tick: the next tick enters `fault`.
    pub trip: Option<FaultReason>,
    /// The last fault's reason (`None` before the first).
    pub last_reason: Option<FaultReason>,
    /// A reset was asked (or an automatic resync is due).
    pub reset: bool,
    /// Commands go out: open loop, or the first state came.
    pub started: bool,
    /// Arrival minus stamp of the last state taken.
    pub delay: Nanos,
}

impl ControlCore {
    /// `periods` loop periods (saturating).
    fn periods(&self, periods: u64) -> Nanos {
        self.cfg.period.saturating_mul(periods)
    }

    /// A joint state from the robot's driver, taken this tick. Refused and
    /// counted: another layout version or joint count, no position, a NaN
    /// or infinite value. With feedback `state` it is also checked (see the
    /// module's table); every valid one is compared with the last command
    /// (Status: `state_error`).
    pub fn offer_state(&mut self, s: &JointState, now: Nanos) -> bool {
        self.counters.states_received += 1;
        let n = self.model.dof();
        let with_velocity = s.valid & STATE_VELOCITY != 0;
        let refusal = if s.layout_version != LAYOUT_VERSION {
            Some(StateRefusal::LayoutVersion(s.layout_version))
        } else if s.joint_count as usize != n {
            Some(StateRefusal::JointCount {
                got: s.joint_count,
                model: n as u32,
            })
        } else if s.valid & STATE_POSITION == 0 {
            Some(StateRefusal::NoPosition)
        } else if !(s.position[..n].iter().all(|p| p.is_finite())
            && (!with_velocity || s.velocity[..n].iter().all(|v| v.is_finite())))
        {
            Some(StateRefusal::NonFinite)
        } else {
            None
        };
        if let Some(r) = refusal {
            self.counters.states_rejected += 1;
            self.last_state_refusal = Some(r);
            self.refused_since_valid = true;
            if r == StateRefusal::NonFinite && self.cfg.feedback.mode == Feedback::State {
                self.trip(FaultReason::NonFinite);
            }
            return false;
        }
        let q = self.smoother.q();
        self.state_error = (0..n).fold(0.0, |m, i| m.max((s.position[i] - q[i]).abs()));
        self.last_state = Some(now);
        self.refused_since_valid = false;
        if self.cfg.feedback.mode == Feedback::None {
            return true;
        }
        self.check_state(s, now)
    }

    /// The watchdog's checks of a well-formed, finite state; keeps it.
    fn check_state(&mut self, s: &JointState, now: Nanos) -> bool {
        let f = self.cfg.feedback;
        let n = self.model.dof();
        let stamp = Nanos::from_nanos(s.stamp_ns);
        let mut broken = None;
        // Our own stall, not the driver's fault: the states it sent
        // meanwhile were overwritten in our buffer, and those left are old.
        let ours = self.stalled_at(now);
        if stamp > now.saturating_add(self.cfg.period) {
            // Measured in the future: a clock that is not ours, or a lie.
            // Kept, it would make every true state after it look backwards.
            broken = Some(FaultReason::StampAhead);
        } else if let Some(prev) = &self.watchdog.measured {
            if stamp == prev.stamp {
                broken = Some(FaultReason::Frozen);
            } else if stamp < prev.stamp {
                broken = Some(FaultReason::StampBackwards);
            } else if let Some(gap) = s
                .sequence
                .checked_sub(prev.sequence)
                .filter(|&g| g > 1 && g <= RENUMBERED)
            {
                // A lower number is a driver that restarted (or wrapped), a
                // jump past `RENUMBERED` one that renumbered: no gap.
                let missed = gap - 1;
                self.counters.states_missed = self.counters.states_missed.saturating_add(missed);
                if missed > f.max_missed_states && !ours {
                    broken = Some(FaultReason::Dropped);
                }
            }
        }
        if matches!(
            broken,
            Some(FaultReason::Frozen | FaultReason::StampBackwards | FaultReason::StampAhead)
        ) {
            // Not a new measurement: refused, the one before is kept.
            self.counters.states_rejected += 1;
            self.trip(broken.unwrap_or(FaultReason::Frozen));
            return false;
        }
        self.watchdog.delay = now.saturating_sub(stamp);
        if self.watchdog.delay > self.periods(f.max_state_age_periods) && !ours {
            broken = broken.or(Some(FaultReason::Delayed));
        }
        let (lower, upper) = (self.model.lower_limits(), self.model.upper_limits());
        let outside = (0..n).any(|i| {
            s.position[i] < lower[i] - f.limit_margin || s.position[i] > upper[i] + f.limit_margin
        });
        if outside {
            broken = broken.or(Some(FaultReason::OutOfLimits));
        }
        let mut m = Measured {
            q: JointVector::zeros(),
            qd: JointVector::zeros(),
            sequence: s.sequence,
            stamp,
            arrived: now,
            sound: broken.is_none(),
        };
        let with_velocity = s.valid & STATE_VELOCITY != 0;
        for i in 0..n {
            m.q[i] = s.position[i];
            m.qd[i] = if with_velocity { s.velocity[i] } else { 0.0 };
        }
        self.watchdog.measured = Some(m);
        let following = !matches!(
            self.state,
            ControllerState::Waiting | ControllerState::Fault
        );
        if broken.is_none() && following && self.state_error > f.resync_bound {
            if f.auto_resync {
                // Counted as a fault, and gone on from at once.
                self.counters.faults += 1;
                self.watchdog.last_reason = Some(FaultReason::Diverged);
                self.watchdog.reset = true;
            } else {
                broken = Some(FaultReason::Diverged);
            }
        }
        if let Some(reason) = broken {
            self.trip(reason);
        }
        true
    }

    /// A check broken: the next tick enters `fault` (the first reason of a
    /// tick counts; none while already in fault).
    fn trip(&mut self, reason: FaultReason) {
        if self.state != ControllerState::Fault && self.watchdog.trip.is_none() {
            self.watchdog.trip = Some(reason);
        }
    }

    /// Whether a reset may start from the last state: one came within the
    /// state timeout and broke no check (else `no_state`), and the arm can
    /// be brought to rest from it within the limits (else `cannot_stop`).
    pub(super) fn can_reset(&self, now: Nanos) -> Result<(), RejectReason> {
        let timeout = self.periods(self.cfg.feedback.state_timeout_periods);
        let m = self
            .watchdog
            .measured
            .filter(|m| m.sound && now.saturating_sub(m.arrived) <= timeout)
            .ok_or(RejectReason::NoState)?;
        self.smoother
            .can_stop_from(&m.q, &m.qd)
            .map_err(|_| RejectReason::CannotStop)
    }

    /// The loop's own stall bound: a gap between ticks longer than the
    /// state timeout.
    pub(super) fn stall_bound(&self) -> Nanos {
        self.periods(self.cfg.feedback.state_timeout_periods)
    }

    /// Whether `now` comes after a stall of the loop's own (a gap since
    /// the last tick's wake-up longer than [`Self::stall_bound`]).
    pub(super) fn stalled_at(&self, now: Nanos) -> bool {
        self.last_wake
            .is_some_and(|w| now.saturating_sub(w) > self.stall_bound())
    }

    /// After a stall of its own, counted: with feedback `state` the command
    /// goes on from where the arm is, not from the command sent before the
    /// gap (the arm held that, and came to rest): from the measured state
    /// when a fresh one came, else at rest on the last command; and the
    /// core faults (`stall`). Open loop, it cannot know what the arm did:
    /// the command goes on from itself, one period on, as before the gap.
    pub(super) fn after_stall(&mut self, wake: Nanos) {
        self.counters.stalls += 1;
        self.last_stall = self
            .last_wake
            .map_or(Nanos::ZERO, |w| wake.saturating_sub(w));
        if self.cfg.feedback.mode != Feedback::State || self.state == ControllerState::Waiting {
            return;
        }
        // Whatever else the driver seemed to do meanwhile was ours.
        self.watchdog.trip = Some(FaultReason::Stall);
        let fresh = self
            .watchdog
            .measured
            .filter(|m| self.last_wake.is_some_and(|w| m.arrived > w));
        let (q, qd) = match fresh {
            Some(m) => (m.q, m.qd),
            None => (*self.smoother.q(), JointVector::zeros()),
        };
        // Only the commanded state: the motion's reference stays where its
        // mode put it (the fault's brake then holds it where the arm is).
        self.smoother.reset(&q, &qd);
    }

    /// The tick's watchdog work, before any motion: a trip or a silent
    /// driver enters `fault`; the first state, a reset (at the first tick
    /// a state came for) or an automatic resync takes the command to the
    /// measured posture.
    pub(super) fn watch(&mut self, deadline: Nanos, prev_wake: Option<Nanos>) {
        if self.cfg.feedback.mode == Feedback::None || self.state == ControllerState::Stopped {
            return;
        }
        let timeout = self.periods(self.cfg.feedback.state_timeout_periods);
        let silent = self.watchdog.measured.is_some_and(|m| {
            self.state != ControllerState::Waiting && deadline.saturating_sub(m.arrived) > timeout
        });
        if silent {
            self.trip(FaultReason::NoState);
        }
        if let Some(reason) = self.watchdog.trip.take() {
            self.enter_fault(reason);
            return;
        }
        let first = self.state == ControllerState::Waiting && self.watchdog.measured.is_some();
        // A reset goes on from a state that came for this tick: one from
        // an earlier tick is where the arm was then, and the command from
        // it would jump back by the motion since. Until one comes the reset
        // waits (and a driver silent past the timeout faults `no_state`).
        let fresh = self
            .watchdog
            .measured
            .is_some_and(|m| prev_wake.is_none_or(|w| m.arrived > w));
        if first || (self.watchdog.reset && fresh) {
            self.watchdog.reset = false;
            let stoppable = self
                .watchdog
                .measured
                .is_some_and(|m| self.smoother.can_stop_from(&m.q, &m.qd).is_ok());
            if !stoppable {
                // No command the arm could follow within the limits: none
                // from this state (a first one: no command at all).
                self.enter_fault(FaultReason::CannotStop);
                return;
            }
            if !first {
                self.counters.resets += 1;
            }
            self.resync();
        }
    }

    fn enter_fault(&mut self, reason: FaultReason) {
        self.counters.faults += 1;
        self.watchdog.last_reason = Some(reason);
        self.watchdog.reset = false;
        self.pending = None;
        self.active = None;
        self.stream = None;
        self.search = None;
        self.state = ControllerState::Fault;
    }

    /// The command and the reference to the measured state; the motion
    /// dropped; holding there.
    fn resync(&mut self) {
        self.watchdog.reset = false;
        let Some(m) = self.watchdog.measured else {
            return;
        };
        self.smoother.reset(&m.q, &m.qd);
        self.q = *self.smoother.q();
        self.q_prev = self.q;
        self.pending = None;
        self.active = None;
        self.stream = None;
        self.search = None;
        self.watchdog.started = true;
        self.state = ControllerState::Holding;
    }

    /// The last fault's reason, if any.
    pub fn fault_reason(&self) -> Option<FaultReason> {
        self.watchdog.last_reason
    }

    /// Why the last joint state refused as malformed was, if one was.
    pub fn last_state_refusal(&self) -> Option<StateRefusal> {
        self.last_state_refusal
    }

    /// The last malformed joint state's refusal, if one came after the
    /// last valid state: why a `no_state` fault saw no valid one.
    pub fn refusal_since_valid(&self) -> Option<StateRefusal> {
        self.last_state_refusal.filter(|_| self.refused_since_valid)
    }

    /// Whether commands go out (with feedback `state`, from the first
    /// joint state on).
    pub fn publishing(&self) -> bool {
        self.watchdog.started
    }
}
