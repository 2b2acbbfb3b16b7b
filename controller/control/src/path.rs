//! The paper's subdivided straight path, generalised, and the online
//! generator that moves along it.
//!
//! A [`Path`] is the geometry: the tip from where it was to the goal along a
//! straight line, the orientation (for a pose goal) along the matching
//! slerp, both as functions of one fraction `s` in [0, 1]. Its length counts
//! a radian of rotation as `rotation_scale` length units, so the longer of
//! the two sets the pace. A joints goal is the same idea in joint space: the
//! straight line from one posture to another.
//!
//! [`Progress`] moves along a path's length with a one-dimensional
//! jerk-limited time-optimal generator (Ruckig, as the joint output stage
//! uses): speed, acceleration and jerk along the line within their bounds,
//! ending at rest on the goal. It starts from any speed, so a new goal
//! that arrives while the tip moves (a streamed trajectory) takes over the
//! speed it had along the new line instead of starting again from rest. A
//! lowered bound (the speed override) is reached by braking within the
//! acceleration and jerk bounds.

use nalgebra::{UnitQuaternion, Vector3};
use rsruckig::prelude::*;

/// A straight Cartesian path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Path {
    pub from: Vector3<f64>,
    pub to: Vector3<f64>,
    pub from_rotation: UnitQuaternion<f64>,
    pub to_rotation: UnitQuaternion<f64>,
    /// Length units: the distance, or the rotation angle times the
    /// rotation scale, whichever is longer.
    pub length: f64,
    /// The unit direction of motion in (position, rotation x scale) space
    /// (zero for an empty path): how a new path continues the speed of an
    /// old one.
    pub direction: [f64; 6],
}

impl Path {
    /// From a tip pose to another, a radian counted as `rotation_scale`
    /// length units.
    pub fn new(
        from: Vector3<f64>,
        to: Vector3<f64>,
        from_rotation: UnitQuaternion<f64>,
        to_rotation: UnitQuaternion<f64>,
        rotation_scale: f64,
    ) -> Path {
        let dp = to - from;
        let rotation = (to_rotation * from_rotation.inverse()).scaled_axis() * rotation_scale;
        let length = dp.norm().max(rotation.norm());
        let norm = (dp.norm_squared() + rotation.norm_squared()).sqrt();
        let mut direction = [0.0; 6];
        if norm > 0.0 {
            for i in 0..3 {
                direction[i] = dp[i] / norm;
                direction[i + 3] = rotation[i] / norm;
            }
        }
        Path {
            from,
            to,
            from_rotation,
            to_rotation,
            length,
            direction,
        }
    }

    /// On the line at fraction `s` (beyond the end for `s` > 1: a motion
    /// that passes the end and comes back stays on the line).
    pub fn position_at(&self, s: f64) -> Vector3<f64> {
        if s == 1.0 {
            self.to
        } else {
            self.from + (self.to - self.from) * s
        }
    }

    /// The slerp at fraction `s`, held at its ends outside [0, 1].
    pub fn rotation_at(&self, s: f64) -> UnitQuaternion<f64> {
        if s <= 0.0 {
            self.from_rotation
        } else if s >= 1.0 {
            self.to_rotation
        } else {
            self.from_rotation
                .try_slerp(&self.to_rotation, s, 1e-9)
                .unwrap_or(self.to_rotation)
        }
    }

    /// The cosine between this path's direction and `other`'s (0 when
    /// either is empty).
    pub fn alignment(&self, other: &Path) -> f64 {
        (0..6).map(|i| self.direction[i] * other.direction[i]).sum()
    }
}

/// Bounds along a path, in its length unit per second, per second squared
/// and per second cubed (all > 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathBounds {
    pub speed: f64,
    pub acceleration: f64,
    pub jerk: f64,
}

/// Where the motion is along a path of a given length, and the generator
/// that advances it one period at a time.
pub struct Progress {
    otg: Ruckig<1, ThrowErrorHandler>,
    input: InputParameter<1>,
    output: OutputParameter<1>,
    length: f64,
    s: f64,
    v: f64,
    a: f64,
    /// How far past the end the motion aims (a streamed goal the next
    /// sample will replace), and for how long more, s; after that it aims
    /// at the end.
    lead: f64,
    lead_s: f64,
    leg: Leg,
    /// Steps the generator refused (never seen; the motion then holds).
    errors: u64,
}

/// The legs of a motion along a path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Leg {
    /// Toward a point `lead` past the end, at rest there.
    Lead,
    /// To the end (or back to it), at rest there.
    Stop,
}

impl Progress {
    /// At rest at the end of an empty path.
    pub fn new(period_s: f64) -> Progress {
        Progress {
            otg: Ruckig::new(None, period_s),
            input: InputParameter::new(None),
            output: OutputParameter::new(None),
            length: 0.0,
            s: 0.0,
            v: 0.0,
            a: 0.0,
            lead: 0.0,
            lead_s: 0.0,
            leg: Leg::Stop,
            errors: 0,
        }
    }

    /// A new path of `length` (>= 0), from its start at speed `v0` and
    /// acceleration `a0` along it, ending at rest.
    pub fn restart(&mut self, length: f64, v0: f64, a0: f64) {
        self.restart_streamed(length, v0, a0, 0.0, 0.0);
    }

    /// A new path whose motion first aims at rest `lead` past its end, for
    /// `lead_s` seconds (a streamed goal: the next sample is due by then,
    /// and the stopping distance ahead keeps the motion at the stream's
    /// speed, not braking for every sample), then at rest on the end: if
    /// no new goal came, it comes back to it. Within the bounds throughout.
    pub fn restart_streamed(&mut self, length: f64, v0: f64, a0: f64, lead: f64, lead_s: f64) {
        self.length = length.max(0.0);
        self.s = 0.0;
        self.v = if v0.is_finite() { v0 } else { 0.0 };
        self.a = if a0.is_finite() { a0 } else { 0.0 };
        let streamed = lead.is_finite() && lead > 0.0 && lead_s > 0.0;
        self.lead = if streamed { lead } else { 0.0 };
        self.lead_s = if streamed { lead_s } else { 0.0 };
        self.leg = if streamed { Leg::Lead } else { Leg::Stop };
    }

    /// Length travelled.
    pub fn position(&self) -> f64 {
        self.s
    }

    /// Speed along the path.
    pub fn speed(&self) -> f64 {
        self.v
    }

    pub fn acceleration(&self) -> f64 {
        self.a
    }

    pub fn length(&self) -> f64 {
        self.length
    }

    pub fn errors(&self) -> u64 {
        self.errors
    }

    /// At the end and at rest.
    pub fn done(&self) -> bool {
        self.s >= self.length && self.v == 0.0 && self.a == 0.0
    }

    /// The fraction of the path done (1 for an empty path): in [0, 1]
    /// but while passing the end.
    pub fn fraction(&self) -> f64 {
        if self.length > 0.0 {
            self.s / self.length
        } else {
            1.0
        }
    }

    /// One period along the path within `bounds`, the speed bound scaled by
    /// `speed_scale` (the override, 0 to 1); returns the fraction done. A
    /// scale of (nearly) 0 brakes to rest where the motion is and waits
    /// there. The motion may pass the end and come back (a new path shorter
    /// than the distance its speed needs to stop); it ends on the end.
    pub fn step(&mut self, bounds: &PathBounds, speed_scale: f64) -> f64 {
        if self.done() {
            return 1.0;
        }
        let brake = speed_scale <= BRAKE_SCALE;
        if brake && self.v == 0.0 && self.a == 0.0 {
            return self.fraction();
        }
        let speed = bounds.speed * speed_scale.clamp(BRAKE_SCALE, 1.0);
        let target = if self.leg == Leg::Lead {
            self.lead_s -= self.otg.delta_time;
            if self.lead_s <= 0.0 {
                self.leg = Leg::Stop;
            }
            self.length + self.lead
        } else {
            self.length
        };
        let result = self.update(bounds, speed, target, brake);
        match result {
            Some(Ok(RuckigResult::Finished)) if !brake && self.leg == Leg::Lead => {
                // At rest past the end: now back to it.
                self.s = target;
                self.v = 0.0;
                self.a = 0.0;
                self.leg = Leg::Stop;
            }
            Some(Ok(RuckigResult::Finished)) if !brake => {
                self.s = self.length;
                self.v = 0.0;
                self.a = 0.0;
            }
            Some(Ok(RuckigResult::Finished)) => {
                self.s = self.output.new_position[0];
                self.v = 0.0;
                self.a = 0.0;
            }
            Some(Ok(RuckigResult::Working)) => {
                self.s = self.output.new_position[0];
                self.v = self.output.new_velocity[0];
                self.a = self.output.new_acceleration[0];
            }
            _ => {
                // Not expected (finite inputs within the bounds): hold.
                self.errors += 1;
                self.v = 0.0;
                self.a = 0.0;
            }
        }
        self.fraction()
    }

    /// One generator update from the current state (not yet taken).
    fn update(
        &mut self,
        bounds: &PathBounds,
        speed: f64,
        target: f64,
        brake: bool,
    ) -> Option<Result<RuckigResult, RuckigError>> {
        let i = &mut self.input;
        i.control_interface = if brake {
            ControlInterface::Velocity
        } else {
            ControlInterface::Position
        };
        i.current_position[0] = self.s;
        i.current_velocity[0] = self.v;
        // Rounding can leave it a hair beyond the bound, which validation
        // refuses; a real excess (a lowered bound) is braked.
        i.current_acceleration[0] = self.a.clamp(-bounds.acceleration, bounds.acceleration);
        i.target_position[0] = target;
        i.target_velocity[0] = 0.0;
        i.target_acceleration[0] = 0.0;
        i.max_velocity[0] = speed;
        i.max_acceleration[0] = bounds.acceleration;
        i.max_jerk[0] = bounds.jerk;
        let finite = [self.s, self.v, self.a, target, speed]
            .iter()
            .all(|x| x.is_finite());
        // Refused unchecked (a non-finite input would make the generator
        // format an error message: an allocation).
        finite.then(|| self.otg.update(&self.input, &mut self.output))
    }
}

/// A speed scale at or below this brakes the motion to rest instead (the
/// generator refuses a speed bound far below the current speed).
const BRAKE_SCALE: f64 = 1e-6;

#[cfg(test)]
mod tests {
    use super::*;

    const BOUNDS: PathBounds = PathBounds {
        speed: 5.0,
        acceleration: 3.0,
        jerk: 7.0,
    };

    fn run(p: &mut Progress, bounds: &PathBounds, scale: f64, ticks: usize) -> Vec<f64> {
        (0..ticks)
            .map(|_| {
                p.step(bounds, scale);
                p.position()
            })
            .collect()
    }

    fn d(v: &[f64]) -> Vec<f64> {
        v.windows(2).map(|w| (w[1] - w[0]) / 1e-3).collect()
    }

    fn max(v: &[f64]) -> f64 {
        v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
    }

    #[test]
    fn a_path_is_a_straight_line_and_its_slerp() {
        let id = UnitQuaternion::identity();
        let turn = UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0);
        let p = Path::new(
            Vector3::zeros(),
            Vector3::new(3.0, 4.0, 0.0),
            id,
            turn,
            10.0,
        );
        assert_eq!(p.length, 10.0, "the rotation, 1 rad x 10, is the longer");
        assert_eq!(p.position_at(0.5), Vector3::new(1.5, 2.0, 0.0));
        assert!((p.rotation_at(0.5).angle() - 0.5).abs() < 1e-12);
        assert_eq!(p.position_at(1.0), p.to);
        let n: f64 = p.direction.iter().map(|x| x * x).sum();
        assert!((n - 1.0).abs() < 1e-12);
        assert!((p.alignment(&p) - 1.0).abs() < 1e-12);
        let back = Path::new(p.to, p.from, turn, id, 10.0);
        assert!((p.alignment(&back) + 1.0).abs() < 1e-12);
        let empty = Path::new(p.to, p.to, id, id, 10.0);
        assert_eq!((empty.length, empty.alignment(&p)), (0.0, 0.0));
    }

    #[test]
    fn progress_keeps_its_bounds_and_ends_at_rest_on_the_end() {
        let mut p = Progress::new(1e-3);
        p.restart(10.0, 0.0, 0.0);
        let mut x = vec![0.0];
        x.extend(run(&mut p, &BOUNDS, 1.0, 8000));
        assert!(p.done() && p.fraction() == 1.0 && p.errors() == 0);
        assert_eq!(*x.last().unwrap(), 10.0);
        let (v, a) = (d(&x), d(&d(&x)));
        assert!(max(&v) <= 5.0 * (1.0 + 1e-9), "{}", max(&v));
        assert!(max(&a) <= 3.0 * (1.0 + 1e-6), "{}", max(&a));
        assert!(max(&d(&a)) <= 7.0 * (1.0 + 1e-3), "{}", max(&d(&a)));
        assert!(x.windows(2).all(|w| w[1] >= w[0]), "never backwards");
    }

    #[test]
    fn a_new_path_continues_the_speed_it_is_given() {
        let mut p = Progress::new(1e-3);
        p.restart(100.0, 4.0, 0.0);
        p.step(&BOUNDS, 1.0);
        assert!(p.speed() > 3.99, "{}", p.speed());
        // A path shorter than the speed needs to stop passes its end, within
        // the bounds, and comes back onto it.
        p.restart(0.5, 4.0, 0.0);
        let mut x = vec![0.0];
        x.extend(run(&mut p, &BOUNDS, 1.0, 8000));
        assert!(p.done() && *x.last().unwrap() == 0.5);
        let peak = x.iter().fold(0.0f64, |m, &s| m.max(s));
        // About v^2 / 2a = 2.7 beyond, and the jerk phase.
        assert!(peak > 2.5 && peak < 4.5, "{peak}");
        let a = d(&d(&x)[1..]);
        assert!(max(&a) <= 3.0 * (1.0 + 1e-6), "{}", max(&a));
    }

    #[test]
    fn a_lowered_speed_bound_is_reached_by_braking_and_zero_holds_still() {
        let mut p = Progress::new(1e-3);
        p.restart(100.0, 0.0, 0.0);
        run(&mut p, &BOUNDS, 1.0, 3000);
        assert!((p.speed() - 5.0).abs() < 1e-9);
        let x = run(&mut p, &BOUNDS, 0.2, 3000);
        assert!((p.speed() - 1.0).abs() < 1e-6, "{}", p.speed());
        let a = d(&d(&x));
        assert!(max(&a) <= 3.0 * (1.0 + 1e-6), "{}", max(&a));
        let at = p.position();
        run(&mut p, &BOUNDS, 0.0, 3000);
        let before = p.position();
        run(&mut p, &BOUNDS, 0.0, 1000);
        assert!(p.position() - before < 1e-6 && p.position() > at);
        assert_eq!(p.errors(), 0);
    }

    #[test]
    fn a_streamed_end_is_passed_and_left_for_the_end_at_rest_when_nothing_follows() {
        let mut p = Progress::new(1e-3);
        let b = PathBounds {
            speed: 5.0,
            acceleration: 30.0,
            jerk: 700.0,
        };
        // 0.1 long at 4/s: stopping takes about 0.35.
        p.restart_streamed(0.1, 4.0, 0.0, 0.5, 0.02);
        let mut x = vec![0.0];
        for _ in 0..3000 {
            p.step(&b, 1.0);
            x.push(p.position());
        }
        let peak = x.iter().fold(0.0f64, |m, &s| m.max(s));
        // Past the end (it aimed 0.5 beyond for 20 ms), and back.
        assert!(peak > 0.3 && peak < 0.6, "{peak}");
        assert!(p.done() && p.position() == 0.1 && p.errors() == 0);
        let v = d(&x[1..]);
        let a = d(&v);
        assert!(max(&v) <= 5.0 * (1.0 + 1e-9) && max(&a) <= 30.0 * (1.0 + 1e-6));
        assert!(max(&d(&a)) <= 700.0 * (1.0 + 1e-3), "{}", max(&d(&a)));
    }

    #[test]
    fn an_empty_path_is_done_at_once() {
        let mut p = Progress::new(1e-3);
        p.restart(0.0, 0.0, 0.0);
        assert_eq!(p.step(&BOUNDS, 1.0), 1.0);
        assert!(p.done());
    }
}
