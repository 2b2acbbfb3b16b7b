//! The shapes a streamed trajectory follows and the continuous reference
//! path the samples are drawn from (its ramp up to speed included).

use nalgebra::Vector3;

/// The shape of a streamed trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    Circle,
    Line,
    Figure8,
}

impl Shape {
    pub fn parse(s: &str) -> Option<Shape> {
        match s {
            "circle" => Some(Shape::Circle),
            "line" => Some(Shape::Line),
            "figure8" => Some(Shape::Figure8),
            _ => None,
        }
    }

    /// [`Shape::parse`] with the error `--shape` reports.
    pub(super) fn parse_arg(s: &str) -> Result<Shape, String> {
        Shape::parse(s).ok_or_else(|| "expected circle, line or figure8".to_string())
    }

    /// The point at arclength-ish parameter `d` (length units travelled), on
    /// the seed arm's shape scaled by `scale` (the model's reach over 56).
    fn at_scaled(self, d: f64, scale: f64) -> [f64; 3] {
        let p = self.at(d / scale);
        [p[0] * scale, p[1] * scale, p[2] * scale]
    }

    /// The length of one lap of the seed arm's shape (after it, the shape
    /// repeats).
    fn lap(self) -> f64 {
        match self {
            Shape::Circle => std::f64::consts::TAU * 10.0,
            Shape::Line => 30.0 * std::f64::consts::PI,
            Shape::Figure8 => 61.0,
        }
    }

    /// The point at arclength-ish parameter `d` on the seed arm's shape.
    fn at(self, d: f64) -> [f64; 3] {
        let (cx, cy, cz, r) = (20.0, 0.0, 30.0, 10.0);
        match self {
            Shape::Circle => {
                let a = d / r;
                [cx + r * a.cos(), cy + r * a.sin(), cz]
            }
            Shape::Line => {
                // back and forth over 30 units, turning smoothly at the
                // ends (a reversal at full speed asks an infinite
                // acceleration); at most `speed` fast, in the middle
                [cx - 10.0, -15.0 * (d / 15.0).cos(), cz]
            }
            Shape::Figure8 => {
                // a lemniscate of Gerono in the y-z plane; its length is ~6.1 r
                let a = d / r * (std::f64::consts::TAU / 6.1);
                [cx - 5.0, r * a.sin(), cz + r * a.sin() * a.cos()]
            }
        }
    }
}

/// The time the streamed trajectory takes to reach its speed, s.
pub const RAMP_S: f64 = 0.5;

/// The continuous path the streamed samples are drawn from: the shape at
/// the distance travelled `t` seconds after the stream's start, on the seed
/// arm's geometry scaled by `scale`; before the start, its first point
/// (where the arm waits). The speed rises from 0 to `speed` over the first
/// [`RAMP_S`] (a half cosine, so acceleration too starts and ends at 0):
/// a trajectory that starts at full speed asks an infinite acceleration,
/// and any arm within its limits starts behind it (1.4 units on the seed
/// arm at 20 units/s, measured).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    pub shape: Shape,
    pub speed: f64,
    pub scale: f64,
}

impl Reference {
    pub fn at(&self, t_s: f64) -> [f64; 3] {
        self.shape.at_scaled(self.distance(t_s), self.scale)
    }

    /// The distance travelled `t_s` seconds after the start.
    pub fn distance(&self, t_s: f64) -> f64 {
        let (t, r) = (t_s.max(0.0), RAMP_S);
        if t < r {
            self.speed
                * (t / 2.0
                    - r / (2.0 * std::f64::consts::PI) * (std::f64::consts::PI * t / r).sin())
        } else {
            self.speed * (t - r / 2.0)
        }
    }

    /// The time one lap takes, seconds.
    pub fn lap_s(&self) -> f64 {
        self.shape.lap() * self.scale / self.speed
    }

    /// The distance from `p` to the reference at `t_s`.
    pub fn error(&self, t_s: f64, p: &[f64; 3]) -> f64 {
        (Vector3::from(*p) - Vector3::from(self.at(t_s))).norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_parse_by_name_and_refuse_others() {
        assert_eq!(Shape::parse_arg("figure8"), Ok(Shape::Figure8));
        assert!(Shape::parse_arg("spiral")
            .unwrap_err()
            .contains("circle, line or figure8"));
    }

    fn circle() -> Reference {
        Reference {
            shape: Shape::Circle,
            speed: 20.0,
            scale: 1.0,
        }
    }

    #[test]
    fn the_reference_waits_at_its_start_then_ramps_up_to_its_speed() {
        let r = circle();
        assert_eq!(r.at(-1.0), r.at(0.0));
        assert_eq!(r.at(0.0), [30.0, 0.0, 30.0]);
        // The ramp: half the distance of full speed over it, speed and
        // acceleration continuous at its end.
        assert!((r.distance(RAMP_S) - 20.0 * RAMP_S / 2.0).abs() < 1e-12);
        let v = |t: f64| (r.distance(t + 1e-6) - r.distance(t - 1e-6)) / 2e-6;
        assert!(v(1e-6) < 1e-3 && (v(RAMP_S / 2.0) - 10.0).abs() < 1e-6);
        assert!((v(RAMP_S) - 20.0).abs() < 1e-6 && (v(RAMP_S + 1.0) - 20.0).abs() < 1e-6);
        // 0.1 s at 20 units/s after the ramp: an arc of 2 units on the
        // radius-10 circle.
        let t = RAMP_S + 1.0;
        let chord = r.error(t + 0.1, &r.at(t));
        assert!((chord - 20.0 * (0.1f64).sin()).abs() < 1e-9, "{chord}");
        assert!((r.lap_s() - std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn an_arm_on_the_reference_has_no_tracking_error_but_a_sawtooth_to_the_newest_sample() {
        // At 100 Hz the newest sample is up to 9.5 ms old here: 0.19 units
        // behind an arm exactly on the path, never the error of the arm.
        let r = circle();
        let (mut newest, mut continuous) = (0.0f64, 0.0f64);
        for k in 0..2000 {
            let t = k as f64 * 1e-3 + 0.5e-3;
            let sample = r.at((t / 0.01).floor() * 0.01);
            newest = newest.max(r.error(t, &sample));
            continuous = continuous.max(r.error(t, &r.at(t)));
        }
        assert_eq!(continuous, 0.0);
        assert!(newest > 0.18 && newest < 0.2, "{newest}");
    }
}
