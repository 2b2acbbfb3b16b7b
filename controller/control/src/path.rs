//! The paper's subdivided straight path, generalised: the tip moves from
//! where it was to the goal along a straight line, the orientation (for
//! pose targets) along the matching slerp, time-scaled so that the motion
//! starts and ends at rest: progress is the quintic `10 t^3 - 15 t^4 +
//! 6 t^5` of normalised time, whose duration keeps the tip's peak speed,
//! acceleration and jerk along the line within the given bounds.

use nalgebra::{UnitQuaternion, Vector3};

/// Peak speed, acceleration and jerk of [`quintic`] over unit time.
pub const QUINTIC_PEAK_SPEED: f64 = 1.875;
pub const QUINTIC_PEAK_ACCELERATION: f64 = 5.773_502_691_896_258;
pub const QUINTIC_PEAK_JERK: f64 = 60.0;

/// `10 t^3 - 15 t^4 + 6 t^5`: from 0 to 1 with zero speed and acceleration
/// at both ends.
pub fn quintic(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// The tip's rate bounds along a path, length units per second, per second
/// squared and cubed (all > 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathBounds {
    pub speed: f64,
    pub acceleration: f64,
    pub jerk: f64,
    /// The quintic time scaling; `false`: constant speed from the start
    /// (acceleration and jerk unbounded), rtik's path before issue 11.
    pub smooth: bool,
}

/// A straight Cartesian path in time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Path {
    pub from: Vector3<f64>,
    pub to: Vector3<f64>,
    pub from_rotation: UnitQuaternion<f64>,
    pub to_rotation: UnitQuaternion<f64>,
    pub start_ns: u64,
    /// 0 for a path with nowhere to go.
    pub duration_ns: u64,
    /// Quintic progress (else linear).
    pub smooth: bool,
}

impl Path {
    /// A path starting at `start_ns` whose tip moves at most at `speed`
    /// (length units per second, > 0), with acceleration and jerk along the
    /// line at most `bounds.acceleration` and `bounds.jerk`. Rotation is
    /// paced the same way, 1 rad counted as `rotation_scale` length units;
    /// the longer of the two sets the duration.
    pub fn new(
        from: Vector3<f64>,
        to: Vector3<f64>,
        from_rotation: UnitQuaternion<f64>,
        to_rotation: UnitQuaternion<f64>,
        bounds: PathBounds,
        rotation_scale: f64,
        start_ns: u64,
    ) -> Path {
        let length = (to - from)
            .norm()
            .max(from_rotation.angle_to(&to_rotation) * rotation_scale);
        // The quintic's peak rates per unit of normalised time.
        let seconds = if !bounds.smooth && bounds.speed > 0.0 {
            length / bounds.speed
        } else if bounds.speed > 0.0 && length > 0.0 {
            (QUINTIC_PEAK_SPEED * length / bounds.speed)
                .max((QUINTIC_PEAK_ACCELERATION * length / bounds.acceleration).sqrt())
                .max((QUINTIC_PEAK_JERK * length / bounds.jerk).cbrt())
        } else {
            0.0
        };
        Path {
            from,
            to,
            from_rotation,
            to_rotation,
            start_ns,
            duration_ns: (seconds * 1e9).min(u64::MAX as f64 / 2.0) as u64,
            smooth: bounds.smooth,
        }
    }

    /// Progress in [0, 1] at `now_ns`.
    pub fn progress(&self, now_ns: u64) -> f64 {
        if self.duration_ns == 0 || now_ns >= self.start_ns + self.duration_ns {
            1.0
        } else if now_ns <= self.start_ns {
            0.0
        } else {
            let t = (now_ns - self.start_ns) as f64 / self.duration_ns as f64;
            if self.smooth {
                quintic(t)
            } else {
                t
            }
        }
    }

    pub fn position_at(&self, s: f64) -> Vector3<f64> {
        if s >= 1.0 {
            self.to
        } else {
            self.from + (self.to - self.from) * s
        }
    }

    pub fn rotation_at(&self, s: f64) -> UnitQuaternion<f64> {
        if s >= 1.0 {
            self.to_rotation
        } else {
            self.from_rotation
                .try_slerp(&self.to_rotation, s, 1e-9)
                .unwrap_or(self.to_rotation)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BOUNDS: PathBounds = PathBounds {
        speed: 5.0,
        acceleration: 1e9,
        jerk: 1e12,
        smooth: true,
    };

    #[test]
    fn moves_along_a_straight_line_at_most_at_the_given_speed() {
        let id = UnitQuaternion::identity();
        let p = Path::new(
            Vector3::zeros(),
            Vector3::new(10.0, 0.0, 0.0),
            id,
            id,
            BOUNDS,
            1.0,
            1000,
        );
        // Peak speed 1.875 L / T = 5 units/s.
        assert_eq!(p.duration_ns, 3_750_000_000);
        assert_eq!(p.progress(0), 0.0);
        assert_eq!(p.progress(1000 + p.duration_ns / 2), 0.5);
        assert_eq!(p.position_at(0.5), Vector3::new(5.0, 0.0, 0.0));
        assert_eq!(p.progress(u64::MAX), 1.0);
        assert_eq!(p.position_at(1.0), p.to);
        // Sampled at 1 ms: speed, acceleration and jerk within the bounds.
        let bounds = PathBounds {
            speed: 5.0,
            acceleration: 3.0,
            jerk: 7.0,
            smooth: true,
        };
        let p = Path::new(
            Vector3::zeros(),
            Vector3::new(10.0, 0.0, 0.0),
            id,
            id,
            bounds,
            1.0,
            0,
        );
        let x: Vec<f64> = (0..=p.duration_ns / 1_000_000 + 3)
            .map(|k| 10.0 * p.progress(k * 1_000_000))
            .collect();
        let d = |v: &[f64]| {
            v.windows(2)
                .map(|w| (w[1] - w[0]) / 1e-3)
                .collect::<Vec<f64>>()
        };
        let (v, a) = (d(&x), d(&d(&x)));
        let j = d(&a);
        let max = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(max(&v) <= 5.0 * (1.0 + 1e-6), "{}", max(&v));
        assert!(max(&a) <= 3.0 * (1.0 + 1e-3), "{}", max(&a));
        assert!(max(&j) <= 7.0 * 1.01, "{}", max(&j));
    }

    #[test]
    fn without_smoothing_the_speed_is_constant_from_the_start() {
        let id = UnitQuaternion::identity();
        let bounds = PathBounds {
            smooth: false,
            ..BOUNDS
        };
        let p = Path::new(
            Vector3::zeros(),
            Vector3::new(10.0, 0.0, 0.0),
            id,
            id,
            bounds,
            1.0,
            1000,
        );
        assert_eq!(p.duration_ns, 2_000_000_000);
        assert_eq!(p.progress(1000 + 1_000_000_000), 0.5);
    }

    #[test]
    fn an_empty_path_is_done_at_once() {
        let id = UnitQuaternion::identity();
        let p = Path::new(Vector3::zeros(), Vector3::zeros(), id, id, BOUNDS, 1.0, 0);
        assert_eq!(p.progress(0), 1.0);
    }
}
