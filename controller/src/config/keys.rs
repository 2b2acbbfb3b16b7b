//! Every configuration key, declared once. From each declaration come its
//! field in [`Overrides`] (the file's key and the flag), its field in
//! [`RunConfig`] (the value in force), its default, its range rule, its row
//! in [`KEYS`] (which `--help`, the dump and the test of
//! `docs/controller.md` read).
//!
//! A declaration reads
//!
//! ```text
//! /// Help text (the flag's --help).
//! name: Value<f64> = default, arg(clap attributes), check(|c| rule);
//! name: Option<usize> = None, unset("what none means"), arg(...);
//! ```
//!
//! `Value<T>` is a key that always has a value; `Option<T>` one that may be
//! left unset, with `unset` saying what that means. The flag is the key
//! with `-` for `_` unless `long = "..."` names it. A `check` returns the
//! refused value and what is allowed ([`Refused`]); the rules run in the
//! order declared, so a key is checked after those its rule reads.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use rtik_kinematics::Method;

use super::{
    allowed_cores, ClockMode, FeedbackMode, Sources, StartPosture, WaitStrategy, MAX_DURATION_S,
    MAX_VELOCITY_SCALE,
};

/// A key that always has a value (beside `Option<T>`, one that may be unset).
pub type Value<T> = T;

/// One key as the tools see it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Key {
    /// The file's key and the field's name.
    pub name: &'static str,
    /// The flag's name without `--`, where it is not the key with `-` for `_`.
    pub long: Option<&'static str>,
    /// What leaving an `Option` key unset means (its default, in words).
    pub unset: Option<&'static str>,
}

impl Key {
    /// The flag that sets it, by its main spelling (`--rate-hz`).
    pub fn flag(&self) -> String {
        match self.long {
            Some(long) => format!("--{long}"),
            None => format!("--{}", self.name.replace('_', "-")),
        }
    }
}

/// A value a rule refused: as shown, and what is allowed.
#[derive(Debug)]
pub(super) struct Refused {
    pub value: String,
    pub allowed: String,
}

fn refuse(value: impl std::fmt::Display, allowed: impl Into<String>) -> Refused {
    Refused {
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// `v` finite and above 0.
fn positive(v: f64, unit: &str) -> Result<(), Refused> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(refuse(v, format!("> 0{unit}")))
    }
}

/// `v` within `lo..=hi` (a NaN is not).
fn within<T: PartialOrd + std::fmt::Display>(
    v: T,
    lo: T,
    hi: T,
    allowed: &str,
) -> Result<(), Refused> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(refuse(v, allowed))
    }
}

/// A joint limit default in degrees within the range every limit keeps
/// (`range` in radians).
fn joint_limit(v: f64, range: (f64, f64), unit: &str) -> Result<(), Refused> {
    let (lo, hi) = (range.0.to_degrees(), range.1.to_degrees());
    within(v, lo, hi, &format!("from {lo:.3} to {hi:.0} {unit}"))
}

/// The control law's own defaults, where a key has one there.
fn core() -> rtik_control::CoreConfig {
    rtik_control::CoreConfig::default()
}

type Rule = fn(&RunConfig) -> Result<(), Refused>;

macro_rules! keys {
    ($(
        $(#[doc = $doc:literal])*
        $key:ident : $shape:ident<$ty:ty> = $default:expr
        $(, unset($unset:literal))?
        $(, long = $long:literal)?
        , arg($($arg:tt)*)
        $(, serde_given($($given:tt)*))?
        $(, serde_value($($value:tt)*))?
        $(, check($check:expr))?
        ;
    )*) => {
        /// The settings a file or the flags may give, every one optional:
        /// a file key is its flag's name with `_` for `-`, except where
        /// [`Key::long`] names the flag.
        ///
        /// The flags carry no clap default (an absent flag must stay
        /// `None`, or it would hide the file's value): `--help` shows
        /// [`RunConfig::default`] instead, added by `show_default`.
        #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
        #[cfg_attr(feature = "cli", derive(clap::Args), command(mut_args(super::overrides::show_default)))]
        #[serde(deny_unknown_fields)]
        pub struct Overrides {
            $(
                $(#[doc = $doc])*
                #[cfg_attr(feature = "cli", arg(long $(= $long)?, $($arg)*))]
                $(#[serde($($given)*)])?
                pub $key: Option<$ty>,
            )*
        }

        /// Everything `rtik-controller run` needs. Its serde names are the
        /// file's keys: the merged layers are deserialized into it, missing
        /// keys taking [`RunConfig::default`].
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct RunConfig {
            $(
                $(#[doc = $doc])*
                $(#[serde($($value)*)])?
                pub $key: $shape<$ty>,
            )*
            /// Print nothing but errors (timing runs).
            #[serde(skip)]
            pub quiet: bool,
            /// Where each value came from, for errors and the dump.
            #[serde(skip)]
            pub sources: Sources,
        }

        /// The defaults: the one place they are written. Resolution, the
        /// dump and the `[default: ...]` of `--help` read them from here.
        impl Default for RunConfig {
            fn default() -> Self {
                RunConfig {
                    $($key: $default,)*
                    quiet: false,
                    sources: Sources::default(),
                }
            }
        }

        /// Every key, in the order declared.
        pub const KEYS: &[Key] = &[
            $(Key {
                name: stringify!($key),
                long: keys!(@some $($long)?),
                unset: keys!(@some $($unset)?),
            },)*
        ];

        impl RunConfig {
            /// Each key's rule, in the order declared: the first refused.
            pub(super) fn first_refused(&self) -> Option<(&'static str, Refused)> {
                $($(
                    let rule: Rule = $check;
                    if let Err(refused) = rule(self) {
                        return Some((stringify!($key), refused));
                    }
                )?)*
                None
            }
        }
    };
    (@some) => { None };
    (@some $x:literal) => { Some($x) };
}

keys! {
    /// Instance name: services are <instance>/target, /command, /status.
    instance: Value<String> = rtik_shared_types::DEFAULT_INSTANCE.to_string(),
        arg(),
        check(|c| match rtik_shared_types::check_instance(&c.instance) {
            Ok(_) => Ok(()),
            Err(_) => Err(refuse(format!("{:?}", c.instance), "1 to 64 letters, digits, -, _ or .")),
        });
    /// Robot model (.toml or .urdf).
    model: Option<PathBuf> = None, unset("the built-in seed arm"),
        arg(value_name = "FILE");
    /// URDF models: the chain's first link.
    base_link: Option<String> = None, unset("the tree's root"),
        arg(value_name = "LINK");
    /// URDF models: the chain's last link.
    tip_link: Option<String> = None, unset("the one leaf below the base"),
        arg(value_name = "LINK");
    /// Loop rate, Hz.
    rate_hz: Value<f64> = core().period.as_hz(),
        arg(visible_alias = "rate"),
        check(|c| within(c.rate_hz, 1.0, 100_000.0, "1 to 100000 Hz"));
    /// CPU core for the loop thread.
    cpu: Option<usize> = None, unset("not pinned"),
        arg(),
        check(|c| match c.cpu {
            // The cores this process may run on (its affinity mask:
            // taskset, a container's cpuset), not how many there are.
            Some(cpu) if !allowed_cores().contains(&cpu) => {
                let list: Vec<String> = allowed_cores().iter().map(|c| c.to_string()).collect();
                Err(refuse(cpu, format!(
                    "one of the cores this process may run on: {} (its affinity mask: taskset or a container's cpuset)",
                    list.join(", ")
                )))
            }
            _ => Ok(()),
        });
    /// How the loop thread waits for each deadline.
    wait: Value<WaitStrategy> = WaitStrategy::Hybrid,
        arg(value_enum);
    /// Hybrid wait: spin this many microseconds before each deadline.
    spin_us: Value<f64> = 50.0,
        arg(),
        check(|c| {
            let period_us = 1e6 / c.rate_hz;
            if c.spin_us.is_finite() && c.spin_us >= 0.0 && c.spin_us < period_us {
                Ok(())
            } else {
                Err(refuse(c.spin_us, format!(
                    "0 <= spin_us < the period, {period_us} us at {}", c.rate_from()
                )))
            }
        });
    /// SCHED_FIFO priority (1..99); 0 keeps normal scheduling.
    priority: Value<i32> = 0,
        arg(),
        check(|c| within(c.priority, 0, 99, "0 (normal scheduling) or a SCHED_FIFO priority 1 to 99"));
    /// Do not mlockall (in a file: lock_memory = false).
    lock_memory: Value<bool> = true, long = "no-lock-memory",
        arg(num_args = 0, default_missing_value = "false");
    /// IK method.
    method: Value<Method> = core().step.method,
        arg(value_parser = super::overrides::method_parser()),
        serde_given(default, with = "super::method_by_name::option"),
        serde_value(with = "super::method_by_name");
    /// IK iterations per tick at most.
    iterations_per_tick: Value<usize> = core().iterations_per_tick,
        arg(visible_alias = "iterations"),
        check(|c| within(c.iterations_per_tick, 1, 1000, "1 to 1000"));
    /// Converged when the tip is within this distance of the target
    /// (length units)...
    position_tolerance: Value<f64> = core().tolerance.position,
        arg(),
        check(|c| positive(c.position_tolerance, " length units"));
    /// ...and, for a pose target, within this angle of its orientation
    /// (radians).
    orientation_tolerance: Value<f64> = core().tolerance.orientation,
        arg(),
        check(|c| positive(c.orientation_tolerance, " rad"));
    /// Cartesian speed toward a new target, length units per second.
    cartesian_speed: Value<f64> = core().cartesian_speed,
        arg(visible_alias = "speed"),
        check(|c| positive(c.cartesian_speed, " length units / s"));
    /// Joint velocity limit (deg/s) where the model gives none.
    joint_velocity_deg_s: Value<f64> = core().joint_velocity.to_degrees(),
        arg(visible_alias = "joint-velocity"),
        check(|c| joint_limit(c.joint_velocity_deg_s, rtik_kinematics::LIMIT_RANGE_VELOCITY, "deg/s"));
    /// Joint acceleration limit (deg/s^2) where the model gives none.
    joint_acceleration_deg_s2: Value<f64> = core().joint_acceleration.to_degrees(),
        arg(),
        check(|c| joint_limit(c.joint_acceleration_deg_s2, rtik_kinematics::LIMIT_RANGE_ACCELERATION, "deg/s^2"));
    /// Joint jerk limit (deg/s^3) where the model gives none.
    joint_jerk_deg_s3: Value<f64> = core().joint_jerk.to_degrees(),
        arg(),
        check(|c| joint_limit(c.joint_jerk_deg_s3, rtik_kinematics::LIMIT_RANGE_JERK, "deg/s^3"));
    /// Multiplies the joint velocity, acceleration and jerk limits the
    /// controller commands; above 1 (at most 10) only while no robot is
    /// attached: a dry run of the model goes faster than the arm may.
    velocity_scale: Value<f64> = core().velocity_scale,
        arg(),
        check(|c| {
            let v = c.velocity_scale;
            if v > 0.0 && v <= MAX_VELOCITY_SCALE {
                Ok(())
            } else {
                Err(refuse(v, format!("> 0 and at most {MAX_VELOCITY_SCALE} (1: the joint limits; above 1 exceeds them, for a dry run with no robot)")))
            }
        });
    /// Start posture: home, ready, or Q1,...,Qn in degrees.
    start: Value<StartPosture> = StartPosture::Home,
        arg(allow_hyphen_values = true);
    /// Seconds without a valid target before Status says stale.
    stale_after_s: Value<f64> = core().stale_after.as_secs_f64(),
        arg(visible_alias = "stale-after"),
        check(|c| positive(c.stale_after_s, " s"));
    /// Joint-state feedback: none (open loop) or state (wait for the
    /// driver's first joint state, start from it, watch it).
    feedback: Value<FeedbackMode> = FeedbackMode::None,
        arg(value_enum);
    /// What starts a tick: own (absolute deadlines) or robot (each joint
    /// state; needs feedback state).
    clock: Value<ClockMode> = ClockMode::Own,
        arg(value_enum),
        check(|c| {
            if c.clock == ClockMode::Robot && c.feedback != FeedbackMode::State {
                Err(refuse("robot", "own, unless feedback = \"state\" (the joint states are the robot's clock)"))
            } else {
                Ok(())
            }
        });
    /// Feedback state: fault (no_state) after this many periods without a
    /// joint state.
    state_timeout_periods: Value<u64> = core().feedback.state_timeout_periods,
        arg(),
        check(|c| within(c.state_timeout_periods, 1, 1_000_000, "1 to 1000000 periods"));
    /// Feedback state: fault (delayed) when a joint state is older than
    /// this many periods when it comes.
    max_state_age_periods: Value<u64> = core().feedback.max_state_age_periods,
        arg(),
        check(|c| within(c.max_state_age_periods, 1, 1_000_000, "1 to 1000000 periods"));
    /// Feedback state: fault (dropped) when more consecutive samples than
    /// this are missing.
    max_missed_states: Value<u64> = core().feedback.max_missed_states,
        arg(),
        check(|c| within(c.max_missed_states, 0, 1_000_000, "0 to 1000000 samples"));
    /// Feedback state: fault (diverged) when measured and commanded are
    /// further apart than this (rad, or length units).
    resync_bound: Value<f64> = core().feedback.resync_bound,
        arg(),
        check(|c| positive(c.resync_bound, " rad (or length units)"));
    /// Feedback state: on divergence go on from the measured posture at
    /// once instead of waiting for reset (in a file: auto_resync = true).
    auto_resync: Value<bool> = core().feedback.auto_resync,
        arg(num_args = 0, default_missing_value = "true");
    /// Collision checks every tick, the arm against itself and the cell:
    /// motion slows and stops short of contact (in a file: collision =
    /// true).
    collision: Value<bool> = core().collision.enabled,
        arg(num_args = 0, default_missing_value = "true");
    /// The cell: obstacles in a TOML scene file (docs/collision.md).
    scene: Option<PathBuf> = None, unset("no obstacles"),
        arg(value_name = "FILE");
    /// No pair of the arm and the cell comes nearer than this, in the
    /// model's length units.
    stop_distance: Option<f64> = None, unset("a fiftieth of half the arm's reach"),
        arg(value_name = "LENGTH"),
        check(|c| c.stop_distance.map_or(Ok(()), |v| positive(v, " length units")));
    /// Status messages per second (plus one on every state change).
    status_hz: Value<f64> = 10.0,
        arg(),
        check(|c| {
            if c.status_hz >= 0.1 && c.status_hz <= c.rate_hz {
                Ok(())
            } else {
                Err(refuse(c.status_hz, format!("0.1 Hz up to the loop rate, {}", c.rate_from())))
            }
        });
    /// Stop by itself after this many seconds.
    duration_s: Option<f64> = None, unset("until SIGINT/SIGTERM"),
        arg(visible_alias = "duration"),
        check(|c| match c.duration_s {
            Some(d) if !(d > 0.0 && d <= MAX_DURATION_S) => Err(refuse(
                d,
                "> 0 s and at most 1e9 s (leave it out to run until stopped)",
            )),
            _ => Ok(()),
        });
}

impl RunConfig {
    /// `rate_hz = X from SOURCE`, for the rules that read the rate.
    fn rate_from(&self) -> String {
        format!(
            "rate_hz = {} from {}",
            self.rate_hz,
            self.sources.of("rate_hz")
        )
    }
}

/// The key named `name`.
pub fn key(name: &str) -> Option<&'static Key> {
    KEYS.iter().find(|k| k.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_is_a_field_of_both_structs_and_only_those() {
        let names: Vec<&str> = KEYS.iter().map(|k| k.name).collect();
        let run: Vec<String> = toml::Table::try_from(RunConfig {
            model: Some("m.toml".into()),
            base_link: Some("b".into()),
            tip_link: Some("t".into()),
            cpu: Some(0),
            duration_s: Some(1.0),
            scene: Some("cell.toml".into()),
            stop_distance: Some(0.01),
            ..RunConfig::default()
        })
        .unwrap()
        .keys()
        .cloned()
        .collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(run, sorted);
        assert_eq!(key("lock_memory").unwrap().flag(), "--no-lock-memory");
        assert_eq!(key("rate_hz").unwrap().flag(), "--rate-hz");
        // An unset text exactly where a key may be left unset.
        let unset: Vec<&str> = KEYS
            .iter()
            .filter(|k| k.unset.is_some())
            .map(|k| k.name)
            .collect();
        assert_eq!(
            unset,
            [
                "model",
                "base_link",
                "tip_link",
                "cpu",
                "scene",
                "stop_distance",
                "duration_s"
            ]
        );
    }
}
