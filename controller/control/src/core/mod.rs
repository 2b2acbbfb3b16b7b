//! The controller's per-tick decision, pure and allocation-free.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rtik_shared_types::{
    ControllerState, JointCommand, RejectReason, Status, Target, Task,
    MAX_JOINTS as WIRE_MAX_JOINTS,
};

use crate::path::{Path, PathBounds};

/// The path's acceleration bound per unit of its speed bound (1/s): full
/// speed in a quarter of a second or more.
const CARTESIAN_ACCELERATION_PER_SPEED: f64 = 4.0;
/// The path's jerk bound per unit of its speed bound (1/s^2).
const CARTESIAN_JERK_PER_SPEED: f64 = 40.0;
use rtik_kinematics::{
    evaluate_into, step, Evaluation, Goal, JointVector, Model, NullSpace, Objective, Search,
    StepOptions, Tolerance, MAX_JOINTS,
};

use crate::motion::{self, Phase};
use crate::smoother::{JointSmoother, MotionLimits};

mod config;
mod report;

pub use config::CoreConfig;

const _: () = assert!(
    MAX_JOINTS == WIRE_MAX_JOINTS,
    "wire and model joint capacity agree"
);

/// One tick as the scheduler hands it over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tick {
    pub tick: u64,
    pub deadline_ns: u64,
    /// The last tick: the controller is shutting down, and this tick's
    /// command and status say `stopped`.
    pub stop: bool,
}

impl Tick {
    /// An ordinary tick.
    pub fn at(tick: u64, deadline_ns: u64) -> Tick {
        Tick {
            tick,
            deadline_ns,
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
}

#[derive(Clone, Copy, Debug)]
struct Pending {
    sequence: u64,
    send_ns: u64,
    target: Goal,
    speed: f64,
}

#[derive(Clone, Copy, Debug)]
struct Active {
    sequence: u64,
    send_ns: u64,
    /// What the client asked for.
    target: Goal,
    /// Where the arm goes: the target, or its projection into reach.
    goal: Goal,
    beyond_reach: bool,
    path: Path,
    /// The posture the motion began at (where a search starts).
    start_q: JointVector,
    phase: Phase,
    /// A search from the arm's own posture ran (after one from `start_q`).
    searched_here: bool,
    /// The reference met the tolerances and stays put while the arm
    /// settles on it.
    at_goal: bool,
    /// The error (see [`motion::measure`]) at the start of the current
    /// progress window, and that window's first tick.
    window_error: f64,
    window_tick: u64,
    best_error: f64,
    no_progress: u64,
}

/// Checks a target from the wire and turns it into a kinematics goal and
/// its speed cap (0: none).
pub fn validate_wire_target(t: &Target) -> Result<(Goal, f64), RejectReason> {
    let task = t.check()?;
    let position = Vector3::from(t.position);
    let [w, x, y, z] = t.orientation;
    let target = match task {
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
    /// The IK's reference posture; the arm follows it through `smoother`.
    q: JointVector,
    /// The reference one tick ago (its velocity feeds the smoother).
    q_prev: JointVector,
    /// The commanded joint state, within every joint limit.
    smoother: JointSmoother,
    state: ControllerState,
    pending: Option<Pending>,
    active: Option<Active>,
    counters: Counters,
    last_valid_ns: Option<u64>,
    ev: Evaluation,
    /// The current target's search for a joint posture, once started (in
    /// the core, not in [`Active`], so a tick does not copy it).
    search: Option<Search>,
    command: JointCommand,
    /// The deadline of tick 0 (the trajectory clock's origin).
    first_deadline_ns: Option<u64>,
    status: Status,
    status_sequence: u64,
}

impl ControlCore {
    /// A core holding `start` (clamped into the limits).
    pub fn new(model: Model, cfg: CoreConfig, start: JointVector) -> ControlCore {
        let mut q = start;
        model.clamp(&mut q);
        let period_s = cfg.period_ns as f64 * 1e-9;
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
        let mut core = ControlCore {
            model,
            cfg,
            rest,
            max_step,
            q,
            q_prev: q,
            smoother,
            state: ControllerState::Holding,
            pending: None,
            active: None,
            counters: Counters::default(),
            last_valid_ns: None,
            ev: Evaluation::default(),
            search: None,
            command: JointCommand::default(),
            first_deadline_ns: None,
            status: Status::default(),
            status_sequence: 0,
        };
        core.status.set_model(&core.model.name);
        core.fill_command(&Tick::at(0, 0));
        // That command is a placeholder: the clock starts at the first tick.
        core.first_deadline_ns = None;
        core
    }

    pub fn config(&self) -> &CoreConfig {
        &self.cfg
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn state(&self) -> ControllerState {
        self.state
    }

    /// The commanded joint positions (what the arm is told).
    pub fn q(&self) -> &JointVector {
        self.smoother.q()
    }

    /// The IK's reference posture, which the command follows within the
    /// joint limits.
    pub fn reference(&self) -> &JointVector {
        &self.q
    }

    /// The commanded joint state and the limits it keeps.
    pub fn smoother(&self) -> &JointSmoother {
        &self.smoother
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
    pub fn stamp_publish(&mut self, publish_ns: u64) -> &JointCommand {
        self.command.publish_ns = publish_ns;
        &self.command
    }

    /// The newest target taken this tick; `superseded` older ones came
    /// with it and are dropped unseen. An invalid target is rejected with a
    /// reason and the last valid one keeps being served.
    pub fn offer(&mut self, t: &Target, superseded: u64, now_ns: u64) -> Result<(), RejectReason> {
        self.counters.received += 1 + superseded;
        self.counters.superseded += superseded;
        let checked = validate_wire_target(t).and_then(|(target, speed)| {
            if !self.cfg.step.method.solves_pose() && matches!(target, Goal::Pose { .. }) {
                Err(RejectReason::UnsupportedTask)
            } else {
                Ok((target, speed))
            }
        });
        match checked {
            Ok((target, speed)) => {
                if self.pending.is_some() {
                    self.counters.superseded += 1;
                }
                self.pending = Some(Pending {
                    sequence: t.sequence,
                    send_ns: t.send_time_ns,
                    target,
                    speed,
                });
                self.last_valid_ns = Some(now_ns);
                Ok(())
            }
            Err(reason) => {
                self.counters.rejected += 1;
                self.counters.last_reject_reason = Some(reason);
                Err(reason)
            }
        }
    }

    /// Runs one tick: the reference moves (toward the target), then the
    /// commanded state one period toward it within every joint limit. A
    /// stopping tick still moves (its command is the motion of this period)
    /// and says `stopped`.
    pub fn tick(&mut self, t: &Tick) -> TickOutput {
        let before = self.state;
        self.q_prev = self.q;
        if let Some(p) = self.pending.take() {
            self.start(p, t.deadline_ns);
        }
        if self.state == ControllerState::Tracking {
            self.advance(t);
        }
        let period_s = self.cfg.period_ns as f64 * 1e-9;
        let velocity = (self.q - self.q_prev) / period_s;
        if self.cfg.jerk_limited {
            self.smoother.step(&self.q, &velocity);
        } else {
            self.smoother.pass_through(&self.q, &velocity);
        }
        if t.stop {
            self.state = ControllerState::Stopped;
        }
        self.fill_command(t);
        TickOutput {
            changed: before != self.state,
            state: self.state,
        }
    }

    fn start(&mut self, p: Pending, now_ns: u64) {
        let tip = self.model.tip(&self.q);
        let (goal_position, beyond_reach) = self.model.reach_projection(&p.target.position());
        let current_rotation = UnitQuaternion::from_matrix(&tip.r);
        let (goal, to_rotation) = match p.target {
            Goal::Position(_) => (Goal::Position(goal_position), current_rotation),
            Goal::Pose { orientation, .. } => (
                Goal::Pose {
                    position: goal_position,
                    orientation,
                },
                UnitQuaternion::from_quaternion(orientation),
            ),
        };
        let speed = if p.speed > 0.0 {
            p.speed.min(self.cfg.cartesian_speed)
        } else {
            self.cfg.cartesian_speed
        };
        let path = Path::new(
            tip.p,
            goal_position,
            current_rotation,
            to_rotation,
            PathBounds {
                speed,
                acceleration: CARTESIAN_ACCELERATION_PER_SPEED * speed,
                jerk: CARTESIAN_JERK_PER_SPEED * speed,
                smooth: self.cfg.jerk_limited,
            },
            self.cfg
                .rotation_scale
                .unwrap_or_else(|| self.model.length_scale()),
            now_ns,
        );
        self.active = Some(Active {
            sequence: p.sequence,
            send_ns: p.send_ns,
            target: p.target,
            goal,
            beyond_reach,
            path,
            start_q: self.q,
            phase: Phase::Path,
            searched_here: false,
            at_goal: false,
            window_error: f64::INFINITY,
            window_tick: 0,
            best_error: f64::INFINITY,
            no_progress: 0,
        });
        self.state = ControllerState::Tracking;
    }

    fn advance(&mut self, t: &Tick) {
        let Some(mut a) = self.active else {
            return;
        };
        let s = match a.phase {
            _ if a.at_goal => 1.0,
            Phase::Path => {
                let s = a.path.progress(t.deadline_ns);
                self.follow_path(&a, s);
                s
            }
            Phase::Joint(goal_q) => {
                motion::toward(&self.model, &mut self.q, &goal_q, &self.max_step);
                1.0
            }
            Phase::Search => {
                if let Some(search) = &mut self.search {
                    search.run(&self.model, self.cfg.search_iterations_per_tick);
                }
                1.0
            }
        };
        if s >= 1.0 {
            self.settle(&mut a, t);
        }
        self.active = Some(a);
    }

    fn begin_search(&mut self, goal: &Goal, from: &JointVector) {
        self.search = Some(motion::start_search(
            &self.model,
            goal,
            from,
            &self.cfg.tolerance,
        ));
        self.counters.searches += 1;
    }

    /// The search from the motion's start found nothing nearer, or its
    /// posture fell short: a second search from where the arm stands (a
    /// start the first may not have tried), then `unreachable`: no search
    /// from either posture found anything nearer.
    fn search_here_or_give_up(&mut self, a: &mut Active) {
        if a.searched_here {
            // Declared once the arm is at rest there (until then the next
            // tick asks again).
            if self.smoother.settled_at(&self.q) {
                self.state = ControllerState::Unreachable;
            }
        } else {
            a.searched_here = true;
            let here = self.q;
            self.begin_search(&a.goal, &here);
            a.phase = Phase::Search;
        }
    }

    /// One tick along the Cartesian path: a few IK steps toward the
    /// waypoint at progress `s`, within the joint velocity limits.
    fn follow_path(&mut self, a: &Active, s: f64) {
        let waypoint = match a.goal {
            Goal::Position(_) => Goal::Position(a.path.position_at(s)),
            Goal::Pose { .. } => Goal::Pose {
                position: a.path.position_at(s),
                orientation: *a.path.rotation_at(s).quaternion(),
            },
        };
        let opts = StepOptions {
            max_joint_step: Some(self.max_step),
            // Only along the path: at its end the task alone settles, and a
            // pull toward the ready posture would fight a stretched arm.
            null_space: (self.cfg.null_space_gain > 0.0 && s < 1.0).then_some(NullSpace {
                objective: Objective::RestPosture(self.rest),
                gain: self.cfg.null_space_gain,
            }),
            ..self.cfg.step
        };
        let inner = Tolerance {
            position: 0.5 * self.cfg.tolerance.position,
            orientation: 0.5 * self.cfg.tolerance.orientation,
        };
        let q0 = self.q;
        for _ in 0..self.cfg.iterations_per_tick {
            evaluate_into(&self.model, &waypoint, &self.q, &mut self.ev);
            if inner.met(&self.ev) {
                break;
            }
            step(&self.model, &waypoint, &self.ev, &mut self.q, &opts);
        }
        // The velocity limit holds for the tick as a whole.
        motion::limit_step(&self.model, &q0, &mut self.q, &self.max_step);
    }

    /// At the path's end: converged, still settling, stuck (then a search
    /// for a joint posture and a joint move to it), or unreachable.
    fn settle(&mut self, a: &mut Active, t: &Tick) {
        evaluate_into(&self.model, &a.goal, &self.q, &mut self.ev);
        if self.cfg.tolerance.met(&self.ev) {
            // The reference is there and stays; the arm settles on it, and
            // the tick after it has (the reference still), this tick's
            // output step lands the arm on the reference exactly.
            let held = a.at_goal;
            a.at_goal = true;
            if !held || !self.smoother.settled_at(&self.q) {
                return;
            }
            self.state = if a.beyond_reach {
                ControllerState::Unreachable
            } else {
                ControllerState::Converged
            };
            return;
        }
        let error = motion::measure(&self.model, &self.ev);
        if error < a.best_error * (1.0 - 1e-9) {
            a.best_error = error;
            a.no_progress = 0;
        } else {
            a.no_progress += 1;
        }
        let stuck = match a.phase {
            Phase::Path => {
                let window =
                    motion::progress_window(&mut a.window_error, &mut a.window_tick, t.tick, error);
                window || a.no_progress >= self.cfg.settle_ticks
            }
            Phase::Joint(goal_q) => self.q == goal_q,
            Phase::Search => false,
        };
        match a.phase {
            Phase::Path if stuck => {
                // The path cannot be followed (a joint limit, a local
                // minimum): search from where the motion began.
                self.begin_search(&a.goal, &a.start_q);
                a.phase = Phase::Search;
            }
            Phase::Search => {
                if let Some(found) = self.search.as_ref().and_then(Search::solution) {
                    let found_error = motion::solution_measure(&self.model, &a.goal, &found.q);
                    if found_error < error * (1.0 - 1e-6) {
                        a.phase = Phase::Joint(found.q);
                        self.counters.joint_moves += 1;
                        a.best_error = f64::INFINITY;
                        a.no_progress = 0;
                    } else {
                        self.search_here_or_give_up(a);
                    }
                }
            }
            Phase::Joint(_) if stuck => {
                // At the posture the search found, short of the goal.
                self.search_here_or_give_up(a);
            }
            _ => {}
        }
    }
}
