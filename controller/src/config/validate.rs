//! What can be wrong with a configuration, where each value came from, and
//! the range checks.

use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;

use super::RunConfig;

/// Where a value came from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// [`RunConfig::default`].
    Default,
    /// A key of a configuration file.
    File { path: PathBuf, line: usize },
    /// A command-line flag, by its main spelling (`--rate-hz`).
    Flag(String),
    /// Set by a program building its own configuration (`loop-timing`).
    Program(String),
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Source::Default => f.write_str("the default"),
            Source::File { path, line } => write!(f, "{}, line {line}", path.display()),
            Source::Flag(flag) | Source::Program(flag) => f.write_str(flag),
        }
    }
}

/// The source of each field (by its file key); those not named come from
/// `otherwise` (the defaults, unless a program built the configuration).
#[derive(Clone, Debug, PartialEq)]
pub struct Sources {
    by_field: BTreeMap<String, Source>,
    otherwise: Source,
}

impl Default for Sources {
    fn default() -> Self {
        Sources::all(Source::Default)
    }
}

impl Sources {
    /// Every field from `source`.
    pub fn all(source: Source) -> Sources {
        Sources {
            by_field: BTreeMap::new(),
            otherwise: source,
        }
    }

    pub fn of(&self, field: &str) -> &Source {
        self.by_field.get(field).unwrap_or(&self.otherwise)
    }

    pub fn set(&mut self, field: &str, source: Source) {
        self.by_field.insert(field.to_string(), source);
    }

    /// The fields not from `otherwise`, in key order.
    pub fn explicit(&self) -> impl Iterator<Item = (&str, &Source)> {
        self.by_field.iter().map(|(k, s)| (k.as_str(), s))
    }
}

/// A configuration problem, said so the operator can fix it: which file or
/// flag, which field, which value, what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The file named by `--config` cannot be read.
    #[error("cannot read the config file {path} ({reason}): check the path given to --config")]
    Unreadable { path: PathBuf, reason: String },
    /// Not valid TOML, an unknown key, or a value of the wrong type.
    #[error(
        "{path}, line {line}: `{text}`: {reason} (the keys are the flags of \
         `rtik-controller run --help`, with _ for -)"
    )]
    Malformed {
        path: PathBuf,
        line: usize,
        text: String,
        reason: String,
    },
    /// A value outside its range.
    #[error("{field} = {value} (from {origin}): must be {allowed}")]
    OutOfRange {
        field: &'static str,
        value: String,
        /// Where the value came from. Not named `source`: thiserror takes a
        /// field of that name for the error's cause, which a [`Source`] is not.
        origin: Source,
        allowed: String,
    },
}

impl RunConfig {
    /// An [`ConfigError::OutOfRange`] for `field`, naming its source.
    pub(super) fn out_of_range(
        &self,
        field: &'static str,
        value: impl fmt::Display,
        allowed: impl Into<String>,
    ) -> ConfigError {
        ConfigError::OutOfRange {
            field,
            value: value.to_string(),
            origin: self.sources.of(field).clone(),
            allowed: allowed.into(),
        }
    }

    /// The range checks, each key's rule from its declaration; each error
    /// names where its value came from.
    pub fn check(&self) -> Result<(), ConfigError> {
        match self.first_refused() {
            Some((field, refused)) => Err(self.out_of_range(field, refused.value, refused.allowed)),
            None => Ok(()),
        }
    }
}

/// The cores this process may run on (`sched_getaffinity`); all the
/// machine's when it cannot be asked.
pub fn allowed_cores() -> Vec<usize> {
    let mut set = std::mem::MaybeUninit::<libc::cpu_set_t>::zeroed();
    // SAFETY: `set` is a cpu_set_t of the size passed; read only on success.
    let ok = unsafe {
        libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), set.as_mut_ptr())
    } == 0;
    if !ok {
        let n = std::thread::available_parallelism().map_or(1, |n| n.get());
        return (0..n).collect();
    }
    // SAFETY: sched_getaffinity returned 0, so it filled the set.
    let set = unsafe { set.assume_init() };
    (0..libc::CPU_SETSIZE as usize)
        // SAFETY: CPU_ISSET reads bit `c` of a set of CPU_SETSIZE bits.
        .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::overrides::tests::file;
    #[cfg(feature = "cli")]
    use super::super::overrides::tests::flags;
    use super::*;

    #[cfg(feature = "cli")]
    #[test]
    fn a_range_error_from_a_flag_names_the_flag() {
        let e = flags(&["--rate-hz", "0"]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "rate_hz = 0 (from --rate-hz): must be 1 to 100000 Hz"
        );
    }

    #[test]
    fn a_range_error_from_the_file_names_the_file_and_line() {
        let (path, e) = file("# a comment\n\nrate_hz = 0\n");
        let e = e.unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "rate_hz = 0 (from {}, line 3): must be 1 to 100000 Hz",
                path.display()
            )
        );
    }

    #[cfg(feature = "cli")]
    #[test]
    fn a_range_error_from_a_default_says_so_and_names_the_other_value() {
        let e = flags(&["--rate-hz", "5"]).unwrap_err().to_string();
        assert_eq!(
            e,
            "status_hz = 10 (from the default): must be 0.1 Hz up to the loop rate, \
             rate_hz = 5 from --rate-hz"
        );
    }

    #[test]
    fn a_range_error_of_a_program_built_configuration_names_the_program() {
        let cfg = RunConfig {
            priority: 120,
            sources: Sources::all(Source::Program("loop-timing".into())),
            ..RunConfig::default()
        };
        let e = cfg.check().unwrap_err().to_string();
        assert!(
            e.starts_with("priority = 120 (from loop-timing): must be 0"),
            "{e}"
        );
    }

    #[test]
    fn every_range_rule_names_field_value_source_and_what_is_allowed() {
        for (text, message) in [
            ("spin_us = 5000", "spin_us = 5000 (from c.toml, line 1): must be 0 <= spin_us < the period, 1000 us at rate_hz = 1000 from the default"),
            ("priority = 120", "priority = 120 (from c.toml, line 1): must be 0 (normal scheduling) or a SCHED_FIFO priority 1 to 99"),
            ("iterations_per_tick = 0", "iterations_per_tick = 0 (from c.toml, line 1): must be 1 to 1000"),
            ("position_tolerance = -1", "position_tolerance = -1 (from c.toml, line 1): must be > 0 length units"),
            ("orientation_tolerance = 0", "orientation_tolerance = 0 (from c.toml, line 1): must be > 0 rad"),
            ("velocity_scale = 11", "velocity_scale = 11 (from c.toml, line 1): must be > 0 and at most 10 (1: the joint limits; above 1 exceeds them, for a dry run with no robot)"),
            ("cartesian_speed = 0", "cartesian_speed = 0 (from c.toml, line 1): must be > 0 length units / s"),
            ("joint_velocity_deg_s = nan", "joint_velocity_deg_s = NaN (from c.toml, line 1): must be from 0.057 to 57296 deg/s"),
            ("joint_velocity_deg_s = inf", "joint_velocity_deg_s = inf (from c.toml, line 1): must be from 0.057 to 57296 deg/s"),
            ("joint_acceleration_deg_s2 = 0", "joint_acceleration_deg_s2 = 0 (from c.toml, line 1): must be from 0.573 to 5729578 deg/s^2"),
            ("joint_jerk_deg_s3 = -3", "joint_jerk_deg_s3 = -3 (from c.toml, line 1): must be from 57.296 to 1718873 deg/s^3"),
            ("joint_jerk_deg_s3 = 1e-10", "joint_jerk_deg_s3 = 0.0000000001 (from c.toml, line 1): must be from 57.296 to 1718873 deg/s^3"),
            ("stale_after_s = 0", "stale_after_s = 0 (from c.toml, line 1): must be > 0 s"),
            ("status_hz = 0.01", "status_hz = 0.01 (from c.toml, line 1): must be 0.1 Hz up to the loop rate, rate_hz = 1000 from the default"),
            ("duration_s = 1e11", "duration_s = 100000000000 (from c.toml, line 1): must be > 0 s and at most 1e9 s (leave it out to run until stopped)"),
            ("instance = \"a/b\"", "instance = \"a/b\" (from c.toml, line 1): must be 1 to 64 letters, digits, -, _ or ."),
            ("clock = \"robot\"", "clock = robot (from c.toml, line 1): must be own, unless feedback = \"state\" (the joint states are the robot's clock)"),
            ("state_timeout_periods = 0", "state_timeout_periods = 0 (from c.toml, line 1): must be 1 to 1000000 periods"),
            ("max_state_age_periods = 2000000", "max_state_age_periods = 2000000 (from c.toml, line 1): must be 1 to 1000000 periods"),
            ("max_missed_states = 2000000", "max_missed_states = 2000000 (from c.toml, line 1): must be 0 to 1000000 samples"),
            ("resync_bound = 0", "resync_bound = 0 (from c.toml, line 1): must be > 0 rad (or length units)"),
        ] {
            let (path, e) = file(&format!("{text}\n"));
            let shown = e.unwrap_err().to_string();
            assert_eq!(shown, message.replace("c.toml", &path.display().to_string()));
        }
        let (_, e) = file("cpu = 4096\n");
        let e = e.unwrap_err().to_string();
        assert!(
            e.contains("cpu = 4096 (from ")
                && e.contains("one of the cores this process may run on"),
            "{e}"
        );
    }
}
