//! The controller's per-tick decision, pure and allocation-free.
//!
//! Every command keeps each joint's position, velocity, acceleration and
//! jerk limits: the motion modes move a *reference* posture (`q`) and the
//! output stage ([`JointSmoother`]) takes the commanded state toward it
//! within the limits, or brakes it (a halt).
//!
//! - a Cartesian goal: the reference follows the straight path (`goal.rs`),
//!   moved along by a jerk-limited [`Progress`]; a search and a joint move
//!   when the path is stuck (`motion.rs`);
//! - a joints goal: the reference moves along the straight joint-space line;
//! - a twist or jog (`stream.rs`): the reference moves at the streamed
//!   velocity until the stream's timeout, then stops;
//! - a halt: the output brakes, the reference follows it, then holds;
//! - the speed override scales the speed of each of these;
//! - with joint-state feedback (`feedback.rs`): the first state starts it,
//!   a watchdog trips `fault`, and `reset` goes on from the measured posture.

use rtik_shared_types::{
    ControllerState, Feedback, Frame, JointCommand, Kind, Mode, RejectReason, Slowing, Status,
    Target, Task,
};

use nalgebra::{Quaternion, Vector3};
use rtik_kinematics::{Evaluation, Goal, JointVector, Model, Search};

use crate::motion::Phase;
use crate::path::{Path, PathBounds, Progress};
use crate::smoother::{JointSmoother, MotionLimits};
use crate::Nanos;

mod config;
mod feedback;
mod goal;
mod guard;
mod report;
mod stream;

pub use config::{CoreConfig, FeedbackConfig};
pub use feedback::StateRefusal;
pub use guard::{CollisionConfig, GuardDistances};

/// How fast the override in force follows the one asked for, per second.
pub const OVERRIDE_RATE: f64 = 2.0;

/// One tick as the scheduler hands it over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tick {
    pub tick: u64,
    pub deadline: Nanos,
    /// When the tick woke and took its inputs (the `now` given to
    /// [`ControlCore::offer`] and [`ControlCore::offer_state`]); reported in
    /// the command so a replay can give the core the same.
    pub wake: Nanos,
    /// The last tick: the controller is shutting down, and this tick's
    /// command and status say `stopped`.
    pub stop: bool,
}

impl Tick {
    /// An ordinary tick.
    pub fn at(tick: u64, deadline: Nanos) -> Tick {
        Tick {
            tick,
            deadline,
            wake: deadline,
            stop: false,
        }
    }
}

/// What a tick produced, beside its command ([`ControlCore::command`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TickOutput {
    /// The state changed this tick (a Status goes out at once).
    pub changed: bool,
    /// The state after the tick.
    pub state: ControllerState,
    /// The command goes out (not while waiting for the first joint state).
    pub publish: bool,
}

/// What only the shell knows, for a [`Status`]: who it is and what it
/// measured. The core fills every other field.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShellFigures {
    pub pid: u32,
    pub rate_hz: f64,
    /// Ticks run, overruns (from the [`crate::Schedule`]).
    pub ticks: u64,
    pub overruns: u64,
    pub loop_allocations: u64,
    pub transport_allocations: u64,
    pub system_allocations: u64,
    pub pool_high_water_bytes: u64,
    /// What starts a tick.
    pub clock: rtik_shared_types::Clock,
    /// From the shell's [`rtik_shared_types::Intake`]: targets missing by their
    /// sequence numbers, and halts and resumes taken from their copy.
    pub targets_lost: u64,
    pub halts_recovered: u64,
    /// From its [`crate::RobotClock`]: wake-ups that were not ticks.
    pub wakeups_ignored: u64,
}

/// Target bookkeeping.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    pub received: u64,
    pub rejected: u64,
    pub superseded: u64,
    pub last_reject_reason: Option<RejectReason>,
    /// Targets whose Cartesian path got stuck, so a search ran (see
    /// `motion.rs`)...
    pub searches: u64,
    /// ...and of those, the ones reached by a joint move to its posture.
    pub joint_moves: u64,
    /// Halts taken.
    pub halts: u64,
    /// Twist and jog streams whose timeout passed.
    pub stream_timeouts: u64,
    /// Joint states taken (valid or not), and those refused.
    pub states_received: u64,
    pub states_rejected: u64,
    /// Watchdog trips (automatic resyncs too), resets taken, and joint
    /// states missing by their sequence numbers.
    pub faults: u64,
    pub resets: u64,
    pub states_missed: u64,
    /// The loop's own stalls: ticks after a gap longer than the state
    /// timeout.
    pub stalls: u64,
    /// The last target rejected: its sender and sequence.
    pub rejected_client_id: u64,
    pub rejected_sequence: u64,
}

/// A motion asked for, checked, waiting for the next tick: a goal (a
/// Cartesian one or a joint posture) or a stream's velocity.
#[derive(Clone, Copy, Debug)]
enum Request {
    Goal { target: Goal, speed: f64 },
    Joints(JointVector),
    Stream(StreamVelocity),
}

#[derive(Clone, Copy, Debug)]
struct Pending {
    sequence: u64,
    client_id: u64,
    /// The target's `send_time_ns`.
    sent: Nanos,
    request: Request,
    /// When it was taken, and how long a stream lives after.
    received: Nanos,
    timeout: Nanos,
}

/// A goal being served (Cartesian, or a joint posture).
#[derive(Clone, Copy, Debug)]
struct Active {
    sequence: u64,
    sent: Nanos,
    /// What the client asked for (for a joints goal: the tip pose there).
    target: Goal,
    /// Where the arm goes: the target, or its projection into reach.
    goal: Goal,
    /// A joints goal's posture.
    joint_goal: Option<JointVector>,
    beyond_reach: bool,
    path: Path,
    /// The bounds of the current phase's [`Progress`].
    bounds: PathBounds,
    /// The posture the motion began at (where a search starts).
    start_q: JointVector,
    phase: Phase,
    /// A search from the arm's own posture ran (after one from `start_q`).
    searched_here: bool,
    /// The reference met the tolerances and stays put while the arm
    /// settles on it.
    at_goal: bool,
    /// The error (see [`crate::motion::measure`]) at the start of the
    /// current progress window, and that window's first tick.
    window_error: f64,
    window_tick: u64,
    best_error: f64,
    no_progress: u64,
    /// Times the motion along the current path turned back (its speed
    /// changed sign): once past the end and back is a short new path; more
    /// is a path the joints' bounds cannot bring to rest on its end.
    turns: u32,
    /// How far each joint has had to move per unit of path length lately
    /// along the current path (see `goal.rs`, `joint_bounded`): the most,
    /// fading by 0.5% a tick.
    joint_rate: JointVector,
}

/// A twist or jog stream being served.
#[derive(Clone, Copy, Debug)]
struct Stream {
    sequence: u64,
    sent: Nanos,
    velocity: StreamVelocity,
    expires: Nanos,
    /// The timeout passed: the output brakes to rest (the reference with
    /// it), as for a halt.
    timed_out: bool,
    /// The reference's joint velocity: it follows the streamed one within
    /// the joint acceleration limits, so the reference the output stage
    /// leads is smooth (a jump made the output overshoot the jog by 36%).
    qd: JointVector,
}

/// The velocity a twist or jog stream asks for.
#[derive(Clone, Copy, Debug)]
enum StreamVelocity {
    Twist {
        task: Task,
        frame: Frame,
        twist: [f64; 6],
    },
    Jog(JointVector),
}

/// Checks a goal from the wire and turns it into a kinematics goal and its
/// speed cap (0: none).
pub fn validate_wire_target(t: &Target) -> Result<(Goal, f64), RejectReason> {
    if t.check()? != Kind::Goal {
        return Err(RejectReason::UnknownKind);
    }
    goal_of(t)
}

/// The kinematics goal and speed cap of a target already checked as a goal.
fn goal_of(t: &Target) -> Result<(Goal, f64), RejectReason> {
    let position = Vector3::from(t.position);
    let [w, x, y, z] = t.orientation;
    let target = match t.task()? {
        Task::Position => Goal::Position(position),
        Task::Pose => Goal::Pose {
            position,
            orientation: Quaternion::new(w, x, y, z),
        },
    };
    Ok((target, t.max_speed))
}

/// The controller's state between ticks.
pub struct ControlCore {
    model: Model,
    cfg: CoreConfig,
    rest: JointVector,
    max_step: JointVector,
    /// The reference posture the modes move; the arm follows it through
    /// `smoother`.
    q: JointVector,
    /// The reference one tick ago (its velocity feeds the smoother).
    q_prev: JointVector,
    /// The commanded joint state, within every joint limit.
    smoother: JointSmoother,
    /// Where the current goal's motion is along its path.
    progress: Progress,
    state: ControllerState,
    pending: Option<Pending>,
    active: Option<Active>,
    stream: Option<Stream>,
    /// A halt is asked for (until a resume).
    halt: bool,
    /// The state a halt interrupted (what a resume goes back to).
    halted_from: ControllerState,
    /// The speed override asked for, and the one in force.
    override_target: f64,
    override_now: f64,
    slowing: Slowing,
    counters: Counters,
    last_valid: Option<Nanos>,
    /// When the last valid joint state came, and its largest difference
    /// from the command of that tick.
    last_state: Option<Nanos>,
    state_error: f64,
    watchdog: feedback::Watchdog,
    /// The sender of the motion served (or last served).
    served_client_id: u64,
    ev: Evaluation,
    /// The current target's search for a joint posture, once started (in
    /// the core, not in [`Active`], so a tick does not copy it).
    search: Option<Search>,
    command: JointCommand,
    /// The deadline of tick 0 (the trajectory clock's origin).
    first_deadline: Option<Nanos>,
    /// The last tick's wake-up (a gap since it longer than the state
    /// timeout is the loop's own stall), and the last stall's length.
    last_wake: Option<Nanos>,
    last_stall: Nanos,
    /// Why the last malformed joint state was refused.
    last_state_refusal: Option<feedback::StateRefusal>,
    /// A malformed joint state was refused after the last valid one.
    refused_since_valid: bool,
    status: Status,
    status_sequence: u64,
    /// Slows and stops motion near a contact.
    guard: guard::Guard,
}

impl ControlCore {
    /// A core holding `start` (clamped into the limits).
    pub fn new(model: Model, cfg: CoreConfig, start: JointVector) -> ControlCore {
        let mut q = start;
        model.clamp(&mut q);
        let period_s = cfg.period.as_secs_f64();
        let limits = MotionLimits::of(
            &model,
            cfg.joint_velocity,
            cfg.joint_acceleration,
            cfg.joint_jerk,
            cfg.velocity_scale,
        );
        let max_step = limits.velocity * period_s;
        let smoother = JointSmoother::new(&model, limits, period_s, &q);
        let rest = model.ready();
        let guard = guard::Guard::new(&model, &cfg.collision);
        let mut core = ControlCore {
            model,
            cfg,
            rest,
            max_step,
            q,
            q_prev: q,
            smoother,
            progress: Progress::new(period_s),
            state: ControllerState::Holding,
            pending: None,
            active: None,
            stream: None,
            halt: false,
            halted_from: ControllerState::Holding,
            override_target: 1.0,
            override_now: 1.0,
            slowing: Slowing::None,
            counters: Counters::default(),
            last_valid: None,
            last_state: None,
            state_error: 0.0,
            watchdog: feedback::Watchdog::default(),
            served_client_id: 0,
            ev: Evaluation::default(),
            search: None,
            command: JointCommand::default(),
            first_deadline: None,
            last_wake: None,
            last_stall: Nanos::ZERO,
            last_state_refusal: None,
            refused_since_valid: false,
            status: Status::default(),
            status_sequence: 0,
            guard,
        };
        core.status.set_model(&core.model.name);
        if core.cfg.feedback.mode == Feedback::State {
            core.state = ControllerState::Waiting;
        } else {
            core.watchdog.started = true;
        }
        core.fill_command(&Tick::at(0, Nanos::ZERO));
        // That command is a placeholder: the clock starts at the first tick.
        core.first_deadline = None;
        core
    }

    pub fn config(&self) -> &CoreConfig {
        &self.cfg
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The cell, in the model's base frame (outside the tick: it copies
    /// it). Refused, with a message naming both, where an obstacle overlaps
    /// a link beyond the first at the home posture.
    pub fn set_scene(&mut self, scene: &rtik_kinematics::Scene) -> Result<(), String> {
        self.guard
            .set_obstacles(&self.model, scene.obstacles(), scene.names())
    }

    pub fn obstacles(&self) -> &[rtik_kinematics::Obstacle] {
        self.guard.obstacles()
    }

    /// Per obstacle, the shapes allowed to touch it (bit `i`: shape `i`):
    /// those that touch it at the model's home posture.
    pub fn obstacle_allowed(&self) -> &[u32] {
        self.guard.allowed()
    }

    /// The closest pair at the commanded posture after the last tick (of
    /// the arm's shapes, and of them and the cell); `None` for an arm
    /// without collision shapes.
    pub fn closest(&self) -> Option<rtik_kinematics::Closest> {
        self.guard.closest
    }

    /// Where motion slows and stops near a contact.
    pub fn guard_distances(&self) -> GuardDistances {
        self.guard.distances
    }

    /// Times the guard's shield began to brake the arm short of a contact.
    pub fn collision_stops(&self) -> u64 {
        self.guard.stops
    }

    pub fn state(&self) -> ControllerState {
        self.state
    }

    /// The kind of motion served.
    pub fn mode(&self) -> Mode {
        match (&self.stream, &self.active) {
            (Some(s), _) => match s.velocity {
                StreamVelocity::Twist { .. } => Mode::Twist,
                StreamVelocity::Jog(_) => Mode::Jog,
            },
            (None, Some(a)) if a.joint_goal.is_some() => Mode::Joint,
            (None, Some(_)) => Mode::Cartesian,
            (None, None) => Mode::Idle,
        }
    }

    /// Why the arm moved slower than asked in the last tick.
    pub fn slowing(&self) -> Slowing {
        self.slowing
    }

    /// The length of the loop's last stall of its own (zero: none yet).
    pub fn last_stall(&self) -> Nanos {
        self.last_stall
    }

    /// The speed override in force, and the one asked for.
    pub fn speed_override(&self) -> (f64, f64) {
        (self.override_now, self.override_target)
    }

    /// The commanded joint positions (what the arm is told).
    pub fn q(&self) -> &JointVector {
        self.smoother.q()
    }

    /// The reference posture, which the command follows within the joint
    /// limits.
    pub fn reference(&self) -> &JointVector {
        &self.q
    }

    /// The commanded joint state and the limits it keeps.
    pub fn smoother(&self) -> &JointSmoother {
        &self.smoother
    }

    /// Where the current goal's motion is along its path.
    pub fn progress(&self) -> &Progress {
        &self.progress
    }

    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The command of the last tick.
    pub fn command(&self) -> &JointCommand {
        &self.command
    }

    /// Stamps the command with the time of its publication, the one field
    /// the core cannot know (the shell calls this right after the loan).
    pub fn stamp_publish(&mut self, publish: Nanos) -> &JointCommand {
        self.command.publish_ns = publish.as_nanos();
        &self.command
    }

    /// A target taken this tick, in the order sent. An invalid one is rejected with
    /// a reason and changes nothing. A goal, joints, twist or jog replaces
    /// the motion waiting for the tick (which counts as superseded); halt,
    /// resume and override take effect at the next tick.
    pub fn offer(&mut self, t: &Target, now: Nanos) -> Result<(), RejectReason> {
        self.counters.received += 1;
        match self.accept(t, now) {
            Ok(()) => {
                self.last_valid = Some(now);
                Ok(())
            }
            Err(reason) => {
                self.counters.rejected += 1;
                self.counters.last_reject_reason = Some(reason);
                self.counters.rejected_client_id = t.client_id;
                self.counters.rejected_sequence = t.sequence;
                Err(reason)
            }
        }
    }

    fn accept(&mut self, t: &Target, now: Nanos) -> Result<(), RejectReason> {
        let request = match t.check()? {
            Kind::Halt => {
                self.halt = true;
                if self.pending.take().is_some() {
                    self.counters.superseded += 1;
                }
                return Ok(());
            }
            Kind::Resume => {
                self.halt = false;
                return Ok(());
            }
            Kind::Override => {
                self.override_target = t.speed_override;
                return Ok(());
            }
            Kind::Reset => {
                if self.cfg.feedback.mode == Feedback::State {
                    self.can_reset(now)?;
                    self.watchdog.reset = true;
                }
                return Ok(());
            }
            _ if self.state == ControllerState::Waiting => return Err(RejectReason::NoState),
            _ if self.state == ControllerState::Fault => return Err(RejectReason::Faulted),
            _ if self.halt => return Err(RejectReason::Halted),
            Kind::Goal => {
                let (target, speed) = goal_of(t)?;
                if !self.cfg.step.method.solves_pose() && matches!(target, Goal::Pose { .. }) {
                    return Err(RejectReason::UnsupportedTask);
                }
                Request::Goal { target, speed }
            }
            Kind::Joints => {
                let q = self.joint_values(t)?;
                if !self.model.within_limits(&q) {
                    return Err(RejectReason::JointLimit);
                }
                Request::Joints(q)
            }
            Kind::Twist => {
                let task = t.task()?;
                let mut twist = t.twist;
                if task == Task::Position {
                    // Unused, so unchecked: never let it into the arithmetic.
                    twist[3..].fill(0.0);
                }
                Request::Stream(StreamVelocity::Twist {
                    task,
                    frame: t.frame(),
                    twist,
                })
            }
            Kind::Jog => Request::Stream(StreamVelocity::Jog(self.joint_values(t)?)),
        };
        if self.pending.is_some() {
            self.counters.superseded += 1;
        }
        self.pending = Some(Pending {
            sequence: t.sequence,
            client_id: t.client_id,
            sent: Nanos::from_nanos(t.send_time_ns),
            request,
            received: now,
            timeout: Nanos::from_nanos(t.timeout()),
        });
        Ok(())
    }

    /// A target's joint values as a vector of the model's joint count.
    fn joint_values(&self, t: &Target) -> Result<JointVector, RejectReason> {
        if t.joint_count as usize != self.model.dof() {
            return Err(RejectReason::JointCount);
        }
        let mut q = JointVector::zeros();
        for (i, v) in t.joint_values().iter().enumerate() {
            q[i] = *v;
        }
        Ok(q)
    }

    /// Runs one tick: halt and resume, a new motion, the reference one
    /// period on, then the commanded state one period toward it within
    /// every joint limit (or braking). A stopping tick still moves (its
    /// command is the motion of this period) and says `stopped`.
    pub fn tick(&mut self, t: &Tick) -> TickOutput {
        let before = self.state;
        self.q_prev = self.q;
        self.slowing = Slowing::None;
        self.guard.slowed = false;
        let period_s = self.cfg.period.as_secs_f64();
        let step = OVERRIDE_RATE * period_s;
        self.override_now += (self.override_target - self.override_now).clamp(-step, step);
        if self.stalled_at(t.wake) && self.watchdog.started {
            self.after_stall(t.wake);
        }
        let prev_wake = self.last_wake.replace(t.wake);
        self.watch(t.deadline, prev_wake);
        let halted = matches!(
            self.state,
            ControllerState::Halting | ControllerState::Halted
        );
        let waiting_or_fault = matches!(
            self.state,
            ControllerState::Waiting | ControllerState::Fault | ControllerState::Stopped
        );
        if self.halt && !halted && !waiting_or_fault {
            self.begin_halt();
        } else if !self.halt && halted {
            self.resume();
        }
        if let Some(p) = self.pending.take() {
            self.start(p);
        }
        if self.state == ControllerState::Tracking {
            if let Some(s) = self.stream {
                self.advance_stream(t);
                let jog = matches!(s.velocity, StreamVelocity::Jog(_));
                if self.slow_reference(jog) {
                    // The stream's own velocity as slowed (the cap is on
                    // speed, so it does not compound), so that it turns
                    // back at once when asked.
                    if let Some(s) = &mut self.stream {
                        s.qd = (self.q - self.q_prev) / period_s;
                    }
                }
            } else {
                self.advance(t);
            }
        }
        let timed_out = self.stream.is_some_and(|s| s.timed_out);
        let fault = self.state == ControllerState::Fault;
        if self.state == ControllerState::Halting || timed_out || fault {
            // Braking to rest as fast as the limits allow, the reference
            // following the output (stopping the reference instead, the
            // output, level with it, passed it and came back).
            self.smoother.brake();
            self.q = *self.smoother.q();
            self.slowing = if timed_out {
                Slowing::Timeout
            } else {
                Slowing::Halt
            };
            // Exactly at rest: the brake lands there the tick after it
            // reached rest to rounding.
            if self.smoother.still() && !fault {
                if timed_out {
                    self.stream = None;
                    self.state = ControllerState::Holding;
                } else {
                    self.state = ControllerState::Halted;
                }
            }
            self.guard.measure(&self.model, self.smoother.q());
        } else if self.state != ControllerState::Waiting {
            self.guarded_step(period_s);
        }
        if self.slowing == Slowing::None
            && self.override_now < 1.0
            && self.state == ControllerState::Tracking
        {
            self.slowing = Slowing::Override;
        }
        if t.stop {
            self.state = ControllerState::Stopped;
        }
        self.fill_command(t);
        TickOutput {
            changed: before != self.state,
            state: self.state,
            publish: self.watchdog.started,
        }
    }

    /// The output one period toward the reference, the collision guard on
    /// both: the reference's steps toward a contact slowed, and the output
    /// braking instead where it could not stop short of one.
    fn guarded_step(&mut self, period_s: f64) {
        let velocity = (self.q - self.q_prev) / period_s;
        let before = self.smoother.snapshot();
        self.smoother.step(&self.q, &velocity);
        let (q, qd, qdd) = (
            *self.smoother.q(),
            *self.smoother.qd(),
            *self.smoother.qdd(),
        );
        let limits = *self.smoother.limits();
        if self.guard.can_stop(&self.model, &limits, &q, &qd, &qdd) {
            self.guard.braking = false;
        } else {
            // Braking from the state before, which could stop in time.
            self.smoother.restore(&before);
            self.smoother.brake();
            self.q = *self.smoother.q();
            if !self.guard.braking {
                self.guard.stops += 1;
            }
            // The reference left where the goal put it: the goal goes on
            // from here (not settled on a posture it is not at).
            if let Some(a) = &mut self.active {
                a.at_goal = false;
            }
            self.guard.braking = true;
            let q = *self.smoother.q();
            self.guard.measure(&self.model, &q);
        }
        // A goal held back at rest: it cannot be reached without contact.
        let goal = self.stream.is_none() && self.active.is_some();
        let held = self.guard.slowed || self.guard.braking;
        self.guard.held = if goal && held && self.state == ControllerState::Tracking {
            self.guard.held + 1
        } else {
            0
        };
        if self.guard.held >= guard::HELD_TICKS && self.smoother.at_rest() {
            self.state = ControllerState::Unreachable;
            self.guard.blocked = true;
            self.guard.held = 0;
        }
        if held || self.guard.blocked {
            self.slowing = Slowing::Collision;
        }
    }

    /// Layer 1 of the guard on this tick's reference step (see
    /// `guard.rs`); whether it slowed it.
    fn slow_reference(&mut self, per_joint: bool) -> bool {
        let from = self.q_prev;
        let limits = *self.smoother.limits();
        let period_s = self.cfg.period.as_secs_f64();
        let (qd, qdd) = (*self.smoother.qd(), *self.smoother.qdd());
        let slowed = self.guard.slow_step(
            &self.model,
            &limits,
            period_s,
            (&qd, &qdd),
            &from,
            &mut self.q,
            per_joint,
        );
        self.guard.slowed |= slowed;
        slowed
    }

    /// A halt: the stream (if any) ends; a goal waits for the resume.
    fn begin_halt(&mut self) {
        self.counters.halts += 1;
        self.halted_from = self.state;
        if self.stream.take().is_some() {
            self.halted_from = ControllerState::Holding;
        }
        self.state = ControllerState::Halting;
    }

    /// The end of a halt: an unfinished goal goes on from here, on a new
    /// path; otherwise the state the halt interrupted.
    fn resume(&mut self) {
        self.state = match (self.halted_from, self.active) {
            (ControllerState::Tracking, Some(a)) => {
                self.restart_goal(&a);
                ControllerState::Tracking
            }
            (ControllerState::Converged | ControllerState::Unreachable, Some(_)) => {
                self.halted_from
            }
            _ => ControllerState::Holding,
        };
    }

    fn start(&mut self, p: Pending) {
        self.served_client_id = p.client_id;
        self.guard.blocked = false;
        match p.request {
            Request::Goal { target, speed } => {
                self.stream = None;
                self.start_goal(p.sequence, p.sent, target, speed);
            }
            Request::Joints(q) => {
                self.stream = None;
                self.start_joints(p.sequence, p.sent, q);
            }
            Request::Stream(velocity) => self.start_stream(&p, velocity),
        }
        self.state = ControllerState::Tracking;
    }
}
