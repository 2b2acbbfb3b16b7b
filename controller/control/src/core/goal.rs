//! Serving a goal: the straight Cartesian path (or joint-space line), and,
//! when the path is stuck, the search and joint move of `motion.rs`.

use nalgebra::UnitQuaternion;
use rtik_kinematics::{
    evaluate_into, step, Goal, JointVector, NullSpace, Objective, Search, StepOptions, Tolerance,
};
use rtik_shared_types::{ControllerState, Slowing, Task};

use super::{Active, ControlCore, Tick};
use crate::motion::{self, Phase};
use crate::path::{Path, PathBounds};
use crate::velocity::joint_rate;
use crate::Nanos;

/// The path's acceleration bound per unit of its speed bound (1/s): full
/// speed in a quarter of a second or more (the joints' limits lower it
/// where they need: `joint_bounded`).
const CARTESIAN_ACCELERATION_PER_SPEED: f64 = 4.0;
/// The path's jerk bound per unit of its speed bound (1/s^2).
const CARTESIAN_JERK_PER_SPEED: f64 = 40.0;
/// The same for a streamed goal, whose motion aims a stopping distance past
/// each sample: with 4 and 40 that distance (it grows as v/a and a/j) made
/// a streamed line and figure-8 overshoot their turns by 1.4 and 1.8
/// units; with these, 0.5 and 0.7 (the seed arm at 20 units/s). For a
/// single goal they let the commanded tip pass `cartesian_speed` by 8.6%
/// (the output catching up a harder start), so a goal of its own keeps the
/// gentler ones.
const STREAM_ACCELERATION_PER_SPEED: f64 = 10.0;
const STREAM_JERK_PER_SPEED: f64 = 200.0;
/// The share of each joint limit a Cartesian path may ask of a joint (the
/// rest covers the sensitivity's change along the path).
const JOINT_PATH_MARGIN: f64 = 0.7;
/// How much of the joints' rate per unit of path a tick keeps in mind: the
/// path's bounds fall at once where the joints need it and rise again by at
/// most 0.5% a tick (rising and falling at once, the generator chased them
/// in a cycle; never rising, a path from a singular posture crawled all the
/// way).
const JOINT_RATE_DECAY: f64 = 0.995;
/// Turns back along one path before it counts as stuck (see `Active::turns`).
const MAX_TURNS: u32 = 2;
/// The least share of its own bounds a Cartesian path keeps.
const JOINT_PATH_FLOOR: f64 = 0.05;
/// Goals sent at most this far apart are a stream (a trajectory sampled
/// at 10 Hz or faster).
const STREAM_GAP: Nanos = Nanos::from_millis(100);
/// A joint-space line keeps this fraction of each joint's limits, so the
/// reference itself is a motion the output stage can follow.
const JOINT_LINE_MARGIN: f64 = 0.98;

impl ControlCore {
    /// A Cartesian goal: a straight path from the reference's tip. A goal
    /// that replaces one being served carries the speed it had along the
    /// old path into the new one (as far as the two lines agree), so a
    /// streamed trajectory is followed without stopping at every sample.
    pub(super) fn start_goal(&mut self, sequence: u64, sent: Nanos, target: Goal, speed: f64) {
        let (goal_position, beyond_reach) = self.model.reach_projection(&target.position());
        let goal = match target {
            Goal::Position(_) => Goal::Position(goal_position),
            Goal::Pose { orientation, .. } => Goal::Pose {
                position: goal_position,
                orientation,
            },
        };
        let speed = if speed > 0.0 {
            speed.min(self.cfg.cartesian_speed)
        } else {
            self.cfg.cartesian_speed
        };
        let previous = self
            .active
            .filter(|a| a.joint_goal.is_none() && a.phase == Phase::Path && !a.at_goal);
        let path = self.cartesian_path(&goal);
        let mut bounds = PathBounds {
            speed,
            acceleration: CARTESIAN_ACCELERATION_PER_SPEED * speed,
            jerk: CARTESIAN_JERK_PER_SPEED * speed,
        };
        match previous {
            Some(old) if self.state == ControllerState::Tracking => {
                let c = old.path.alignment(&path).max(0.0);
                let (v0, a0) = (self.progress.speed() * c, self.progress.acceleration() * c);
                // A stream: the goal moves at the samples' velocity; the
                // motion aims at rest as far past it as it needs to stop
                // from that speed (so it keeps the speed instead of braking
                // for every sample) until the next sample is due, a period
                // and a half on; then at the goal itself.
                let (lead, lead_s) = match self.stream_velocity(&old, &goal, sent) {
                    Some((velocity, period_s)) => {
                        bounds.acceleration = STREAM_ACCELERATION_PER_SPEED * speed;
                        bounds.jerk = STREAM_JERK_PER_SPEED * speed;
                        let along: f64 = (0..6).map(|i| velocity[i] * path.direction[i]).sum();
                        let v = along.clamp(0.0, speed);
                        let stop = v * v / (2.0 * bounds.acceleration)
                            + v * bounds.acceleration / (2.0 * bounds.jerk);
                        (stop, 1.5 * period_s)
                    }
                    None => (0.0, 0.0),
                };
                self.progress
                    .restart_streamed(path.length, v0, a0, lead, lead_s);
            }
            _ => self.progress.restart(path.length, 0.0, 0.0),
        }
        let mut a = Active::new(sequence, sent, target, path, bounds, self.q);
        a.goal = goal;
        a.beyond_reach = beyond_reach;
        self.active = Some(a);
        self.search = None;
    }

    /// The velocity of a stream of goals, from the one served to the new
    /// one (in path space: length units, rotation x the rotation scale, per
    /// second), and the stream's period: when both carry send times less
    /// than [`STREAM_GAP`] apart.
    fn stream_velocity(&self, old: &Active, new: &Goal, sent: Nanos) -> Option<([f64; 6], f64)> {
        let gap = sent.checked_sub(old.sent)?;
        if old.sent == Nanos::ZERO || gap == Nanos::ZERO || gap > STREAM_GAP {
            return None;
        }
        let dt = gap.as_secs_f64();
        let dp = (new.position() - old.goal.position()) / dt;
        let scale = self
            .cfg
            .rotation_scale
            .unwrap_or_else(|| self.model.length_scale());
        let dr = match (old.goal, new) {
            (Goal::Pose { orientation: a, .. }, Goal::Pose { orientation: b, .. }) => {
                let (a, b) = (
                    UnitQuaternion::from_quaternion(a),
                    UnitQuaternion::from_quaternion(*b),
                );
                (b * a.inverse()).scaled_axis() * (scale / dt)
            }
            _ => nalgebra::Vector3::zeros(),
        };
        Some(([dp.x, dp.y, dp.z, dr.x, dr.y, dr.z], dt))
    }

    /// The straight path from the reference's tip to `goal` (for a position
    /// goal, the orientation stays).
    fn cartesian_path(&self, goal: &Goal) -> Path {
        let tip = self.model.tip(&self.q);
        let here = UnitQuaternion::from_matrix(&tip.r);
        let to = match goal {
            Goal::Position(_) => here,
            Goal::Pose { orientation, .. } => UnitQuaternion::from_quaternion(*orientation),
        };
        let scale = self
            .cfg
            .rotation_scale
            .unwrap_or_else(|| self.model.length_scale());
        Path::new(tip.p, goal.position(), here, to, scale)
    }

    /// The path's bounds, lowered so that the reference's joints, moving
    /// as the path asks of them where the reference is (the damped
    /// pseudo-inverse of the path's direction), stay within a margin of
    /// their velocity, acceleration and jerk limits: the straight path
    /// time-scaled to the joint limits, so the output stage need not lag it
    /// (and leave the line) even when the Cartesian bounds ask for more than
    /// the joints can give. (Curvature terms, the change of that rate along
    /// the path, are left to the margin and, beyond it, to the output
    /// stage, which keeps the limits whatever it is given.)
    fn joint_bounded(&self, a: &mut Active) -> PathBounds {
        let l = self.smoother.limits();
        let mut b = a.bounds;
        let p = &a.path;
        if p.length <= 0.0 {
            return b;
        }
        // The tip's motion per unit of path length, and the joints' for it.
        let v = (p.to - p.from) / p.length;
        let w = (p.to_rotation * p.from_rotation.inverse()).scaled_axis() / p.length;
        let task = match a.goal {
            Goal::Position(_) => Task::Position,
            Goal::Pose { .. } => Task::Pose,
        };
        let (rate, _) = joint_rate(&self.model, &self.q, task, &v, &w, &self.cfg.twist);
        for i in 0..self.model.dof() {
            a.joint_rate[i] = (JOINT_RATE_DECAY * a.joint_rate[i]).max(rate[i].abs());
            let g = a.joint_rate[i];
            if g > 0.0 {
                b.speed = b.speed.min(JOINT_PATH_MARGIN * l.velocity[i] / g);
                b.acceleration = b
                    .acceleration
                    .min(JOINT_PATH_MARGIN * l.acceleration[i] / g);
                b.jerk = b.jerk.min(JOINT_PATH_MARGIN * l.jerk[i] / g);
            }
        }
        // Near a singular posture the sensitivity grows without bound (the
        // stretched arm at the edge of its reach): the path keeps a floor
        // of its own bounds and the output stage keeps the joint limits.
        let floor = JOINT_PATH_FLOOR;
        PathBounds {
            speed: b.speed.max(floor * a.bounds.speed),
            acceleration: b.acceleration.max(floor * a.bounds.acceleration),
            jerk: b.jerk.max(floor * a.bounds.jerk),
        }
    }

    /// A joints goal: the straight joint-space line there.
    pub(super) fn start_joints(&mut self, sequence: u64, sent: Nanos, q: JointVector) {
        let tip = self.model.tip(&q);
        let target = Goal::pose_of(&tip);
        let path = Path::new(
            tip.p,
            tip.p,
            UnitQuaternion::identity(),
            UnitQuaternion::identity(),
            1.0,
        );
        // The line's bounds are set by `begin_joint_move`.
        let unit = PathBounds {
            speed: 1.0,
            acceleration: 1.0,
            jerk: 1.0,
        };
        let mut a = Active::new(sequence, sent, target, path, unit, self.q);
        a.joint_goal = Some(q);
        let from = self.q;
        self.begin_joint_move(&mut a, from, q);
        self.active = Some(a);
        self.search = None;
    }

    /// The joint-space line from `from` to `to`, paced so that no joint
    /// passes (a margin inside) its velocity, acceleration or jerk limit.
    pub(super) fn begin_joint_move(&mut self, a: &mut Active, from: JointVector, to: JointVector) {
        let l = self.smoother.limits();
        let mut b = PathBounds {
            speed: f64::INFINITY,
            acceleration: f64::INFINITY,
            jerk: f64::INFINITY,
        };
        // A move below a nanoradian is no move (its bounds would overflow
        // the generator).
        let far = (0..self.model.dof()).any(|i| (to[i] - from[i]).abs() > 1e-9);
        for i in 0..self.model.dof() {
            let d = (to[i] - from[i]).abs();
            if far && d > 0.0 {
                b.speed = b.speed.min(JOINT_LINE_MARGIN * l.velocity[i] / d);
                b.acceleration = b
                    .acceleration
                    .min(JOINT_LINE_MARGIN * l.acceleration[i] / d);
                b.jerk = b.jerk.min(JOINT_LINE_MARGIN * l.jerk[i] / d);
            }
        }
        let length = if b.speed.is_finite() { 1.0 } else { 0.0 };
        if length == 0.0 {
            b = PathBounds {
                speed: 1.0,
                acceleration: 1.0,
                jerk: 1.0,
            };
        }
        self.progress.restart(length, 0.0, 0.0);
        a.bounds = b;
        a.phase = Phase::Joint { from, to };
    }

    /// A halted goal taken up again from where the arm stopped: a new
    /// Cartesian path, or the rest of the joint-space line.
    pub(super) fn restart_goal(&mut self, a: &Active) {
        match (a.joint_goal, a.phase) {
            (Some(q), _) => self.start_joints(a.sequence, a.sent, q),
            (None, Phase::Joint { to, .. }) => {
                let mut a = *a;
                let from = self.q;
                self.begin_joint_move(&mut a, from, to);
                self.active = Some(a);
            }
            (None, _) => {
                self.start_goal(a.sequence, a.sent, a.target, a.bounds.speed);
            }
        }
    }

    pub(super) fn advance(&mut self, t: &Tick) {
        let Some(mut a) = self.active else {
            return;
        };
        let o = self.override_now;
        let mut blocked = false;
        let done = match a.phase {
            _ if a.at_goal => true,
            Phase::Path => {
                let bounds = self.joint_bounded(&mut a);
                if bounds != a.bounds {
                    // The joints' limits, not the path's own bounds, pace it.
                    self.slowing = Slowing::Limit;
                }
                let before = self.progress.speed();
                let s = self.progress.step(&bounds, o);
                if before * self.progress.speed() < 0.0 {
                    a.turns += 1;
                }
                self.follow_path(&a, s);
                blocked = self.slow_reference(false);
                if a.turns > MAX_TURNS {
                    // Swinging about the end: the path cannot be followed
                    // to rest there; the reference stops, and the search
                    // (as for a stuck path) decides.
                    self.begin_search(&a.goal, &a.start_q);
                    a.phase = Phase::Search;
                }
                self.progress.done()
            }
            Phase::Joint { from, to } => {
                let s = self.progress.step(&a.bounds, o);
                if self.progress.done() {
                    self.q = to;
                } else {
                    self.q = from + (to - from) * s;
                }
                blocked = self.slow_reference(true);
                self.progress.done()
            }
            Phase::Search => {
                if let Some(search) = &mut self.search {
                    search.run(&self.model, self.cfg.search_iterations_per_tick);
                }
                true
            }
        };
        // Held short of a contact, the reference is not where the goal
        // put it: no settling on it (the guard decides, `guarded_step`).
        if !blocked && done {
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
        if motion::limit_step(&self.model, &q0, &mut self.q, &self.max_step) {
            self.slowing = Slowing::Limit;
        }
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
        if a.joint_goal.is_some() {
            // On the posture exactly once the line is done: nothing to search.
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
            Phase::Joint { to, .. } => self.q == to,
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
                        let from = self.q;
                        self.begin_joint_move(a, from, found.q);
                        self.counters.joint_moves += 1;
                        a.best_error = f64::INFINITY;
                        a.no_progress = 0;
                    } else {
                        self.search_here_or_give_up(a);
                    }
                }
            }
            Phase::Joint { .. } if stuck => {
                // At the posture the search found, short of the goal.
                self.search_here_or_give_up(a);
            }
            _ => {}
        }
    }
}

impl Active {
    /// A goal at the start of its motion, along the path: no search yet,
    /// no progress window open; the goal is the target (in reach).
    fn new(
        sequence: u64,
        sent: Nanos,
        target: Goal,
        path: Path,
        bounds: PathBounds,
        start_q: JointVector,
    ) -> Active {
        Active {
            sequence,
            sent,
            target,
            goal: target,
            joint_goal: None,
            beyond_reach: false,
            path,
            bounds,
            start_q,
            phase: Phase::Path,
            searched_here: false,
            at_goal: false,
            window_error: f64::INFINITY,
            window_tick: 0,
            best_error: f64::INFINITY,
            no_progress: 0,
            turns: 0,
            joint_rate: JointVector::zeros(),
        }
    }
}
