//! The controller's run configuration: the defaults ([`RunConfig::default`]),
//! then a TOML file (`--config FILE`), then command-line flags (flags win).
//!
//! Every key is declared once, in `keys.rs`: its help, type, default and
//! range rule; [`KEYS`] lists them (docs/controller.md's table is tested
//! against it).
//!
//! One [`Overrides`] struct (every field optional) is read from the file and
//! parsed from the flags; each layer is laid over the defaults by one
//! generic merge (see `overrides.rs`), which also records where every value
//! came from, so that a range error names its file and line, or its flag.
//!
//! The library does not need clap: the flag derives sit behind the `cli`
//! feature (on by default; the binary requires it).

use serde::{Deserialize, Serialize};

use rtik_kinematics::{JointVector, Model};

mod dump;
mod keys;
mod overrides;
mod validate;

pub use keys::{key, Key, Overrides, RunConfig, Value, KEYS};
pub use overrides::{default_shown, RunArgs};
pub use validate::{allowed_cores, ConfigError, Source, Sources};

/// The longest `duration_s` accepted (about 31 years): keeps deadline
/// arithmetic in range.
pub const MAX_DURATION_S: f64 = 1e9;

/// The largest `velocity_scale`: a dry run of the model (no robot) at up to
/// 10 times its joint limits (the trajectory generator's property test
/// holds there; at 50 it refused steps).
pub const MAX_VELOCITY_SCALE: f64 = 10.0;

/// How the loop thread waits for its next deadline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum WaitStrategy {
    /// `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` to the deadline.
    Sleep,
    /// Busy-wait on the clock (burns the core; lowest lateness).
    Spin,
    /// Sleep until `spin_us` before the deadline, then spin.
    Hybrid,
}

impl WaitStrategy {
    pub fn name(self) -> &'static str {
        match self {
            WaitStrategy::Sleep => "sleep",
            WaitStrategy::Spin => "spin",
            WaitStrategy::Hybrid => "hybrid",
        }
    }
}

impl std::fmt::Display for WaitStrategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Where the controller's joint state comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum FeedbackMode {
    /// Open loop: the controller integrates its own commands.
    None,
    /// The measured joint state (`<instance>/joint_state`): wait for the
    /// first, start from it, watch it (the watchdog).
    State,
}

/// What starts a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum ClockMode {
    /// The controller's own absolute deadlines at `rate_hz`.
    Own,
    /// Each joint state's arrival (the driver's `joint_state_ready` event).
    Robot,
}

impl FeedbackMode {
    pub fn wire(self) -> rtik_shared_types::Feedback {
        match self {
            FeedbackMode::None => rtik_shared_types::Feedback::None,
            FeedbackMode::State => rtik_shared_types::Feedback::State,
        }
    }
}

impl ClockMode {
    pub fn wire(self) -> rtik_shared_types::Clock {
        match self {
            ClockMode::Own => rtik_shared_types::Clock::Own,
            ClockMode::Robot => rtik_shared_types::Clock::Robot,
        }
    }
}

/// The start posture: `home`, `ready`, or joint values.
///
/// Not a `clap::ValueEnum` (it carries values): the command line parses it
/// with [`FromStr`](std::str::FromStr) (`home`, `ready` or `Q1,...,Qn`), a
/// file with serde (`"home"`, `"ready"` or `[q1, ..., qn]`).
#[derive(Clone, Debug, PartialEq)]
pub enum StartPosture {
    Home,
    Ready,
    /// Degrees (revolute) as given; converted when the model is known.
    Given(Vec<f64>),
}

const START_ALLOWED: &str = "home, ready, or joint angles in degrees";

impl std::str::FromStr for StartPosture {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "home" => Ok(StartPosture::Home),
            "ready" => Ok(StartPosture::Ready),
            list => list
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<Vec<f64>, _>>()
                .map(StartPosture::Given)
                .map_err(|_| format!("`{list}`: expected {START_ALLOWED} as Q1,...,Qn")),
        }
    }
}

impl StartPosture {
    /// The posture for `model`: home, ready, or the values given (degrees
    /// for revolute joints, length units for prismatic ones) within its
    /// limits; else what is allowed, naming the joint. The one reading of
    /// a start posture: `run --start`, a file's `start`, `solve --from`.
    pub fn joints(&self, model: &Model) -> Result<JointVector, String> {
        let v = match self {
            StartPosture::Home => return Ok(model.home()),
            StartPosture::Ready => return Ok(model.ready()),
            StartPosture::Given(v) => v,
        };
        if v.len() != model.dof() {
            return Err(format!(
                "one value per joint: {} values given, the model `{}` has {} joints ({START_ALLOWED})",
                v.len(),
                model.name,
                model.dof()
            ));
        }
        let revolute = |j: &rtik_kinematics::Joint| j.kind == rtik_kinematics::JointKind::Revolute;
        let rad: Vec<f64> = v
            .iter()
            .zip(model.joints())
            .map(|(x, j)| if revolute(j) { x.to_radians() } else { *x })
            .collect();
        let q = model.joint_vector(&rad).expect("length checked");
        let (lo, hi) = (model.lower_limits(), model.upper_limits());
        if let Some((i, j)) = model
            .joints()
            .iter()
            .enumerate()
            .find(|(i, _)| !(q[*i] >= lo[*i] && q[*i] <= hi[*i]))
        {
            let (lo, hi, unit) = if revolute(j) {
                (lo[i].to_degrees(), hi[i].to_degrees(), "deg")
            } else {
                (lo[i], hi[i], "length units")
            };
            return Err(format!(
                "a posture within the joint limits of model `{}`: joint {} (`{}`) = {} {unit} is outside [{lo:.2}, {hi:.2}] {unit}",
                model.name,
                i + 1,
                j.name,
                v[i]
            ));
        }
        Ok(q)
    }
}

impl std::fmt::Display for StartPosture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StartPosture::Home => f.write_str("home"),
            StartPosture::Ready => f.write_str("ready"),
            StartPosture::Given(v) => write!(f, "{v:?}"),
        }
    }
}

impl Serialize for StartPosture {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            StartPosture::Home => s.serialize_str("home"),
            StartPosture::Ready => s.serialize_str("ready"),
            StartPosture::Given(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for StartPosture {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = StartPosture;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"home\", \"ready\" or [q1, ..., qn] in degrees")
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<StartPosture, E> {
                match s {
                    "home" => Ok(StartPosture::Home),
                    "ready" => Ok(StartPosture::Ready),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(s), &self)),
                }
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<StartPosture, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(StartPosture::Given(v))
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// `Method` in a file goes by the names its `FromStr` and `name()` use, so
/// an unknown one is refused with that list.
mod method_by_name {
    use rtik_kinematics::Method;
    use serde::{de::Error, Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(m: &Method, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(m.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Method, D::Error> {
        String::deserialize(d)?.parse().map_err(D::Error::custom)
    }

    pub mod option {
        use super::*;

        pub fn serialize<S: Serializer>(m: &Option<Method>, s: S) -> Result<S::Ok, S::Error> {
            match m {
                Some(m) => s.serialize_some(m.name()),
                None => s.serialize_none(),
            }
        }

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Method>, D::Error> {
            super::deserialize(d).map(Some)
        }
    }
}

impl RunConfig {
    /// Defaults, then the file named by `--config` (if any), then the flags;
    /// then the range checks, each error naming where its value came from.
    pub fn resolve(args: &RunArgs) -> Result<RunConfig, ConfigError> {
        let mut layers = overrides::Layers::default();
        if let Some(path) = &args.config {
            layers.add_file(path)?;
        }
        layers.add_flags(&args.overrides)?;
        let cfg = layers.resolve();
        cfg.check()?;
        Ok(cfg)
    }

    /// The control core's settings this configuration runs (the loop and a
    /// replay of a recording build the core from the same).
    pub fn core_config(&self) -> rtik_control::CoreConfig {
        rtik_control::CoreConfig {
            period: self.period(),
            step: rtik_kinematics::StepOptions::with_method(self.method),
            iterations_per_tick: self.iterations_per_tick,
            tolerance: rtik_kinematics::Tolerance {
                position: self.position_tolerance,
                orientation: self.orientation_tolerance,
            },
            velocity_scale: self.velocity_scale,
            cartesian_speed: self.cartesian_speed,
            joint_velocity: self.joint_velocity_deg_s.to_radians(),
            joint_acceleration: self.joint_acceleration_deg_s2.to_radians(),
            joint_jerk: self.joint_jerk_deg_s3.to_radians(),
            stale_after: rtik_control::Nanos::from_secs_f64(self.stale_after_s),
            feedback: rtik_control::FeedbackConfig {
                mode: self.feedback.wire(),
                state_timeout_periods: self.state_timeout_periods,
                max_state_age_periods: self.max_state_age_periods,
                max_missed_states: self.max_missed_states,
                resync_bound: self.resync_bound,
                auto_resync: self.auto_resync,
                ..rtik_control::FeedbackConfig::default()
            },
            collision: rtik_control::CollisionConfig {
                enabled: self.collision,
                stop_distance: self.stop_distance,
            },
            ..rtik_control::CoreConfig::default()
        }
    }

    /// The loop period: one over `rate_hz`, to the nearest nanosecond.
    pub fn period(&self) -> rtik_control::Nanos {
        rtik_control::Nanos::from_hz_rounded(self.rate_hz)
    }

    /// The URDF chain the configuration names.
    pub fn urdf_chain(&self) -> rtik_kinematics::UrdfChain {
        rtik_kinematics::UrdfChain {
            base_link: self.base_link.clone(),
            tip_link: self.tip_link.clone(),
        }
    }

    /// The start posture for `model`, within its limits.
    pub fn start_posture(&self, model: &Model) -> Result<JointVector, ConfigError> {
        self.start
            .joints(model)
            .map_err(|allowed| self.out_of_range("start", &self.start, allowed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_start_posture_must_fit_the_model() {
        let mut cfg = RunConfig {
            start: StartPosture::Given(vec![0.0; 3]),
            ..RunConfig::default()
        };
        let e = cfg.start_posture(&Model::seed_arm()).unwrap_err();
        assert!(
            e.to_string()
                .contains("3 values given, the model `seed-arm` has 8 joints"),
            "{e}"
        );
        cfg.start = StartPosture::Given(vec![0.0, 170.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let e = cfg.start_posture(&Model::seed_arm()).unwrap_err();
        assert!(e.to_string().contains("within the joint limits"), "{e}");
    }

    #[test]
    fn start_postures_parse_from_a_flag_and_from_a_file() {
        assert_eq!("ready".parse(), Ok(StartPosture::Ready));
        assert_eq!(
            "0, 30,-1.5".parse(),
            Ok(StartPosture::Given(vec![0.0, 30.0, -1.5]))
        );
        assert!("sideways"
            .parse::<StartPosture>()
            .unwrap_err()
            .contains("home, ready"));
        let from_file = |text: &str| toml::from_str::<Overrides>(text).map(|o| o.start);
        assert_eq!(from_file("start = \"home\""), Ok(Some(StartPosture::Home)));
        assert_eq!(
            from_file("start = [0, 1.5]"),
            Ok(Some(StartPosture::Given(vec![0.0, 1.5])))
        );
        let e = from_file("start = \"sideways\"").unwrap_err().to_string();
        assert!(
            e.contains("sideways") && e.contains("\"home\", \"ready\""),
            "{e}"
        );
    }
}
