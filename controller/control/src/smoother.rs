//! The joint output stage: every command keeps each joint's position,
//! velocity, acceleration and jerk limits.
//!
//! The IK moves a *reference* posture (the path follower, the search, the
//! joint move); this stage takes the commanded state (position, velocity,
//! acceleration per joint) one period toward that reference with Ruckig's
//! time-optimal jerk-limited step (`rsruckig`, each joint on its own:
//! `Synchronization::None`), aiming at rest at the point a joint moving
//! with the reference would need to stop (`v^2 / 2a + v a / 2j` ahead of
//! it at its velocity): a reference that moves within the limits is
//! followed closely, without the stopping-distance lag; one that jumps (a
//! new target, a halt) is reached as fast as the limits allow, never
//! faster.
//!
//! The target is clamped into the position limits and at rest, so the
//! output, stopping there at the latest, stays within them.
//!
//! Allocation: `rsruckig` in heap mode allocates its buffers once, in
//! [`JointSmoother::new`], and nothing per step (the counting-allocator
//! test). Its error path formats a message (it allocates): the inputs are
//! checked finite before every call, so it stays out of the tick.

use rsruckig::prelude::*;
use rtik_kinematics::{JointVector, Model};

/// Targets stay this far inside the position limits (rad or length): none.
/// (1e-7 was tried: a solution with a joint on its limit then ended 2.7e-6
/// units short on the seed arm, beyond the 1e-6 tolerance.) Ruckig's own
/// rounding past a limit, about 1e-8, is clamped.
const LIMIT_MARGIN: f64 = 0.0;

/// Per-joint limits the output keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionLimits {
    pub velocity: JointVector,
    pub acceleration: JointVector,
    pub jerk: JointVector,
}

impl MotionLimits {
    /// The model's limits, the given defaults where it has none (or where
    /// they are lower), each multiplied by `scale` (velocity, acceleration
    /// and jerk alike: not a time scaling, whose acceleration and jerk would
    /// grow with its square and cube, where Ruckig's step refused inputs in
    /// the property test at 5 and above).
    pub fn of(
        model: &Model,
        velocity: f64,
        acceleration: f64,
        jerk: f64,
        scale: f64,
    ) -> MotionLimits {
        let mut out = MotionLimits {
            velocity: JointVector::zeros(),
            acceleration: JointVector::zeros(),
            jerk: JointVector::zeros(),
        };
        for i in 0..model.dof() {
            out.velocity[i] = model.velocity_limits()[i].min(velocity) * scale;
            out.acceleration[i] = model.acceleration_limits()[i].min(acceleration) * scale;
            out.jerk[i] = model.jerk_limits()[i].min(jerk) * scale;
        }
        out
    }
}

/// The most jerk per unit of acceleration a joint's limits may ask, 1/s:
/// beyond it the trajectory generator refused steps in the property test
/// (`tests/carried.rs`), as it did above the jerk range's top.
pub const MAX_JERK_PER_ACCELERATION: f64 = 2e3;

/// A joint limit the output cannot keep reliably: outside its range
/// ([`rtik_kinematics::LIMIT_RANGE_VELOCITY`] and the others), or a jerk
/// too large for its acceleration.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "joint {joint}'s {what} limit {value:e} per second{power} is outside {least:e} to {most:e}: \
     give the model (or the joint_*_deg_s* defaults, and velocity_scale, which multiplies them) limits within it"
)]
pub struct LimitError {
    pub joint: usize,
    pub what: &'static str,
    /// `""`, `"^2"` or `"^3"`.
    pub power: &'static str,
    pub value: f64,
    pub least: f64,
    pub most: f64,
}

impl MotionLimits {
    /// Every limit of the first `dof` joints within its range, and each
    /// jerk at most [`MAX_JERK_PER_ACCELERATION`] times its acceleration.
    pub fn check(&self, dof: usize) -> Result<(), LimitError> {
        use rtik_kinematics::{LIMIT_RANGE_ACCELERATION, LIMIT_RANGE_JERK, LIMIT_RANGE_VELOCITY};
        for joint in 0..dof {
            let a = self.acceleration[joint];
            let checks = [
                ("velocity", "", self.velocity[joint], LIMIT_RANGE_VELOCITY),
                ("acceleration", "^2", a, LIMIT_RANGE_ACCELERATION),
                ("jerk", "^3", self.jerk[joint], LIMIT_RANGE_JERK),
                (
                    "jerk (for its acceleration)",
                    "^3",
                    self.jerk[joint],
                    (0.0, MAX_JERK_PER_ACCELERATION * a),
                ),
            ];
            for (what, power, value, (least, most)) in checks {
                if !(value >= least && value <= most) {
                    return Err(LimitError {
                        joint,
                        what,
                        power,
                        value,
                        least,
                        most,
                    });
                }
            }
        }
        Ok(())
    }
}

/// The commanded joint state and the generator that advances it.
pub struct JointSmoother {
    otg: Ruckig<0, ThrowErrorHandler>,
    input: InputParameter<0>,
    output: OutputParameter<0>,
    dof: usize,
    lower: JointVector,
    upper: JointVector,
    limits: MotionLimits,
    q: JointVector,
    qd: JointVector,
    qdd: JointVector,
    period_s: f64,
    /// Steps the generator refused (never seen; the state then brakes).
    errors: u64,
}

impl JointSmoother {
    /// At rest at `q`; `period_s` is the loop period.
    pub fn new(
        model: &Model,
        limits: MotionLimits,
        period_s: f64,
        q: &JointVector,
    ) -> JointSmoother {
        let dof = model.dof();
        let mut input = InputParameter::new(Some(dof));
        input.synchronization = Synchronization::None;
        for i in 0..dof {
            input.max_velocity[i] = limits.velocity[i];
            input.max_acceleration[i] = limits.acceleration[i];
            input.max_jerk[i] = limits.jerk[i];
        }
        // Ruckig's own position limits (`min_position`, `max_position`) are
        // not set: with them the port refused steps near a limit (tried).
        // Targets at rest within the limits keep the output within them.
        JointSmoother {
            otg: Ruckig::new(Some(dof), period_s),
            input,
            output: OutputParameter::new(Some(dof)),
            dof,
            lower: *model.lower_limits(),
            upper: *model.upper_limits(),
            limits,
            q: *q,
            qd: JointVector::zeros(),
            qdd: JointVector::zeros(),
            period_s,
            errors: 0,
        }
    }

    pub fn limits(&self) -> &MotionLimits {
        &self.limits
    }

    /// Commanded positions.
    pub fn q(&self) -> &JointVector {
        &self.q
    }

    /// Commanded velocities.
    pub fn qd(&self) -> &JointVector {
        &self.qd
    }

    /// Commanded accelerations.
    pub fn qdd(&self) -> &JointVector {
        &self.qdd
    }

    pub fn errors(&self) -> u64 {
        self.errors
    }

    /// On `reference` (as clamped into the limits) and at rest, or so near
    /// that landing on it exactly, at rest, in one period keeps every limit
    /// with a margin of four: the position within a quarter of what one
    /// period of jerk, acceleration or velocity moves it, the velocity
    /// within a quarter of what one period of jerk or acceleration changes
    /// it, the acceleration within a quarter of one period of jerk.
    /// (Ruckig stops refining below about 1e-8 rad, so an exact test would
    /// wait for ever.)
    pub fn settled_at(&self, reference: &JointVector) -> bool {
        (0..self.dof).all(|i| {
            let (dq, dv, da) = self.landing(i);
            (self.q[i] - self.target_of(reference[i], i)).abs() <= dq
                && self.qd[i].abs() <= dv
                && self.qdd[i].abs() <= da
        })
    }

    /// Joint `i`'s landing bounds: how far position, velocity and
    /// acceleration may be from rest for one period to take them there
    /// within every limit, with a margin of four.
    fn landing(&self, i: usize) -> (f64, f64, f64) {
        let dt = self.period_s;
        let (v, a, j) = (
            self.limits.velocity[i],
            self.limits.acceleration[i],
            self.limits.jerk[i],
        );
        let dq = (j * dt * dt * dt).min(a * dt * dt).min(v * dt);
        let dv = (j * dt * dt).min(a * dt);
        (0.25 * dq, 0.25 * dv, 0.25 * j * dt)
    }

    /// Where the output aims for a reference joint value.
    fn target_of(&self, reference: f64, i: usize) -> f64 {
        reference.clamp(self.lower[i] + LIMIT_MARGIN, self.upper[i] - LIMIT_MARGIN)
    }

    /// One period toward `reference`, which moves at `reference_velocity`.
    /// Once settled on a still reference ([`JointSmoother::settled_at`]) the
    /// state lands on it exactly and stays there, bit for bit.
    pub fn step(&mut self, reference: &JointVector, reference_velocity: &JointVector) {
        let still = (0..self.dof).all(|i| reference_velocity[i] == 0.0);

        if still && self.settled_at(reference) {
            for i in 0..self.dof {
                self.q[i] = self.target_of(reference[i], i);
                self.qd[i] = 0.0;
                self.qdd[i] = 0.0;
            }
            return;
        }
        self.load_current();
        for i in 0..self.dof {
            let (v_max, a_max) = (self.limits.velocity[i], self.limits.acceleration[i]);
            // Where the reference would be once the output, moving with
            // it, could stop: v / 2a + a / 2j ahead at its velocity.
            let v = reference_velocity[i].clamp(-v_max, v_max);
            let lead = v * (v.abs() / (2.0 * a_max) + a_max / (2.0 * self.limits.jerk[i]));
            self.input.target_position[i] = self.target_of(reference[i] + lead, i);
            // At rest there, no velocity feed-forward: with the reference's
            // velocity as the target's, a time-optimal step to a target
            // just ahead backs off first for a run-up (seen: a joint driven
            // into its limit; tried again with the smooth path: refused
            // steps). Aiming at the reference itself lagged it by the
            // stopping distance (the tip 0.24 units off a straight line, 1
            // unit behind a streamed circle); the lead takes that out.
            self.input.target_velocity[i] = 0.0;
            self.input.target_acceleration[i] = 0.0;
        }
        self.input.control_interface = ControlInterface::Position;
        if !self.run() {
            // A refused step (not expected: the inputs are finite and within
            // the limits): brake, which the velocity interface always can.
            self.errors += 1;
            self.input.control_interface = ControlInterface::Velocity;
            for i in 0..self.dof {
                self.input.target_velocity[i] = 0.0;
            }
            if !self.run() {
                // Hold the previous state as it was (no motion step).
                return;
            }
        }
        self.take_output();
    }

    /// The commanded state as the generator's current state: the state it
    /// gave last step, on its limits to the last bit (rounding can put it 1
    /// ulp beyond, which validation refuses).
    fn load_current(&mut self) {
        for i in 0..self.dof {
            let (v_max, a_max) = (self.limits.velocity[i], self.limits.acceleration[i]);
            self.input.current_position[i] = self.q[i];
            self.input.current_velocity[i] = self.qd[i].clamp(-v_max, v_max);
            self.input.current_acceleration[i] = self.qdd[i].clamp(-a_max, a_max);
        }
    }

    /// The generator's new state as the commanded one, its position clamped
    /// into the limits (a clamp at rounding size, < 1e-7).
    fn take_output(&mut self) {
        for i in 0..self.dof {
            self.q[i] = self.output.new_position[i].clamp(self.lower[i], self.upper[i]);
            self.qd[i] = self.output.new_velocity[i];
            self.qdd[i] = self.output.new_acceleration[i];
        }
    }

    /// The commanded state (positions, velocities, accelerations).
    pub(crate) fn snapshot(&self) -> [JointVector; 3] {
        [self.q, self.qd, self.qdd]
    }

    /// Back to a state [`JointSmoother::snapshot`] took.
    pub(crate) fn restore(&mut self, s: &[JointVector; 3]) {
        [self.q, self.qd, self.qdd] = *s;
    }

    /// Takes the commanded state to a measured one: positions clamped into
    /// the limits, velocities into the velocity limits, no acceleration (a
    /// resync: the command goes on from where the arm is, without a jump
    /// for the arm).
    pub fn reset(&mut self, q: &JointVector, qd: &JointVector) {
        for i in 0..self.dof {
            let v = self.limits.velocity[i];
            self.q[i] = q[i].clamp(self.lower[i], self.upper[i]);
            self.qd[i] = qd[i].clamp(-v, v);
            self.qdd[i] = 0.0;
        }
    }

    /// Whether a command taking over a state at `q` moving at `qd`
    /// (acceleration 0, as [`JointSmoother::reset`] takes a measured state,
    /// its velocity clamped into the limits) can bring it to rest within
    /// every limit: inside the position limits, and braking at the
    /// acceleration and jerk limits stops it before a position limit. `Err`
    /// names the first joint that cannot.
    pub fn can_stop_from(&self, q: &JointVector, qd: &JointVector) -> Result<(), usize> {
        for i in 0..self.dof {
            let (v, a, j) = (
                self.limits.velocity[i],
                self.limits.acceleration[i],
                self.limits.jerk[i],
            );
            let speed = qd[i].abs().min(v);
            if !(q[i] >= self.lower[i] && q[i] <= self.upper[i] && qd[i].is_finite()) {
                return Err(i);
            }
            // The jerk-limited stop from rest in acceleration: exactly this
            // where the speed reaches a^2/j, an upper bound below it.
            let distance = speed * speed / (2.0 * a) + speed * a / (2.0 * j);
            let room = if qd[i] > 0.0 {
                self.upper[i] - q[i]
            } else {
                q[i] - self.lower[i]
            };
            if distance > room {
                return Err(i);
            }
        }
        Ok(())
    }

    /// At rest to rounding (velocity and acceleration within the landing
    /// bounds of [`JointSmoother::settled_at`]), wherever it is.
    pub fn at_rest(&self) -> bool {
        (0..self.dof).all(|i| {
            let (_, dv, da) = self.landing(i);
            self.qd[i].abs() <= dv && self.qdd[i].abs() <= da
        })
    }

    /// Exactly at rest: no velocity, no acceleration.
    pub fn still(&self) -> bool {
        (0..self.dof).all(|i| self.qd[i] == 0.0 && self.qdd[i] == 0.0)
    }

    /// One period of braking to rest as fast as the acceleration and jerk
    /// limits allow, each joint on its own (a halt); once at rest the state
    /// stays there, bit for bit.
    pub fn brake(&mut self) {
        if self.at_rest() {
            for i in 0..self.dof {
                self.qd[i] = 0.0;
                self.qdd[i] = 0.0;
            }
            return;
        }
        self.load_current();
        for i in 0..self.dof {
            self.input.target_position[i] = self.q[i];
            self.input.target_velocity[i] = 0.0;
            self.input.target_acceleration[i] = 0.0;
        }
        self.input.control_interface = ControlInterface::Velocity;
        if !self.run() {
            self.errors += 1;
            return;
        }
        // At rest to rounding now, it lands on exact rest at the next call
        // (or the next `step`), never in this one: the generator's step
        // already used this period's jerk.
        self.take_output();
    }

    fn run(&mut self) -> bool {
        let finite = (0..self.dof).all(|i| {
            self.input.current_position[i].is_finite()
                && self.input.current_velocity[i].is_finite()
                && self.input.current_acceleration[i].is_finite()
                && self.input.target_position[i].is_finite()
        });
        if !finite {
            return false;
        }
        let r = self.otg.update(&self.input, &mut self.output);
        matches!(r, Ok(RuckigResult::Working) | Ok(RuckigResult::Finished))
    }
}
