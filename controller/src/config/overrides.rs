//! The overrides of the defaults, as a file writes them and as flags give
//! them: one struct for both, and the one merge that lays them over the
//! defaults while noting where each value came from.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{key, ConfigError, Overrides, RunConfig, Source, Sources};
#[cfg(feature = "cli")]
use rtik_kinematics::Method;

/// The arguments of `rtik-controller run`.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct RunArgs {
    /// Configuration file (TOML); its keys are the flags below, with _ for -.
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE"))]
    pub config: Option<PathBuf>,
    #[cfg_attr(feature = "cli", command(flatten))]
    pub overrides: Overrides,
}

#[cfg(feature = "cli")]
pub(super) fn method_parser() -> impl clap::builder::TypedValueParser<Value = Method> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(Method::ALL.map(Method::name))
        .map(|name| name.parse::<Method>().expect("one of Method::ALL's names"))
}

/// Appends `[default: ...]`, from [`RunConfig::default`], to the help of
/// each flag that takes a value.
#[cfg(feature = "cli")]
pub(super) fn show_default(arg: clap::Arg) -> clap::Arg {
    let takes_value = arg.get_num_args().is_none_or(|n| n.takes_values());
    match default_shown(arg.get_id().as_str()) {
        Some(shown) if takes_value => {
            let help = arg.get_help().map(ToString::to_string).unwrap_or_default();
            arg.help(format!("{help} [default: {shown}]"))
        }
        _ => arg,
    }
}

/// The default of `key` as `--help` and docs/controller.md show it: the
/// value of [`RunConfig::default`], or what leaving it unset means.
pub fn default_shown(name: &str) -> Option<String> {
    let unset = key(name)?.unset;
    match table(&RunConfig::default()).get(name) {
        Some(toml::Value::String(s)) => Some(s.clone()),
        Some(toml::Value::Float(x)) => Some(x.to_string()),
        Some(other) => Some(other.to_string()),
        None => unset.map(str::to_string),
    }
}

/// The flag that sets the field `name`.
pub(super) fn flag_of(name: &str) -> String {
    key(name).map_or_else(|| format!("--{}", name.replace('_', "-")), |k| k.flag())
}

/// A value's keys and values, those not set left out: the form in which the
/// layers are merged.
pub(super) fn table(value: &impl Serialize) -> toml::Table {
    toml::Table::try_from(value).expect("the configuration types serialize to a TOML table")
}

/// The layers so far, merged: each key's latest value and its source.
#[derive(Default)]
pub(super) struct Layers {
    merged: toml::Table,
    sources: Sources,
}

impl Layers {
    /// Lays `overrides` over what is there; `source` names each key's origin.
    fn add(&mut self, overrides: &Overrides, source: impl Fn(&str) -> Source) {
        for (key, value) in table(overrides) {
            self.sources.set(&key, source(&key));
            self.merged.insert(key, value);
        }
    }

    pub(super) fn add_file(&mut self, path: &Path) -> Result<(), ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Unreadable {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let overrides: Overrides = toml::from_str(&text).map_err(|e| {
            let line = line_at(&text, e.span().map_or(0, |s| s.start));
            ConfigError::Malformed {
                path: path.to_path_buf(),
                line,
                text: text.lines().nth(line - 1).unwrap_or("").trim().to_string(),
                reason: e.message().trim().to_string(),
            }
        })?;
        let lines = key_lines(&text);
        self.add(&overrides, |key| Source::File {
            path: path.to_path_buf(),
            line: lines.get(key).copied().unwrap_or(1),
        });
        Ok(())
    }

    pub(super) fn add_flags(&mut self, overrides: &Overrides) -> Result<(), ConfigError> {
        // The one value that cannot be written as TOML.
        if let Some(model) = overrides.model.as_ref().filter(|p| p.to_str().is_none()) {
            return Err(ConfigError::OutOfRange {
                field: "model",
                value: model.display().to_string(),
                origin: Source::Flag(flag_of("model")),
                allowed: "a path in UTF-8".into(),
            });
        }
        self.add(overrides, |key| Source::Flag(flag_of(key)));
        Ok(())
    }

    /// The defaults with every layer laid over them.
    pub(super) fn resolve(self) -> RunConfig {
        let mut cfg: RunConfig = self
            .merged
            .try_into()
            .expect("Overrides and RunConfig have the same keys and types");
        cfg.sources = self.sources;
        cfg
    }
}

/// The line (from 1) of byte offset `at`.
fn line_at(text: &str, at: usize) -> usize {
    let at = at.min(text.len());
    text.as_bytes()[..at]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The line of each top-level key of a valid TOML text.
fn key_lines(text: &str) -> BTreeMap<String, usize> {
    let Ok(doc) = toml::de::DeTable::parse(text) else {
        return BTreeMap::new();
    };
    doc.get_ref()
        .keys()
        .map(|k| (k.get_ref().to_string(), line_at(text, k.span().start)))
        .collect()
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::config::WaitStrategy;
    #[cfg(not(feature = "cli"))]
    use rtik_kinematics::Method;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Writes `text` to a fresh `c.toml` and resolves it with `args`.
    pub fn file_and_flags(text: &str, args: RunArgs) -> (PathBuf, Result<RunConfig, ConfigError>) {
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("rtik-config-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.toml");
        std::fs::write(&path, text).unwrap();
        let args = RunArgs {
            config: Some(path.clone()),
            ..args
        };
        (path, RunConfig::resolve(&args))
    }

    pub fn file(text: &str) -> (PathBuf, Result<RunConfig, ConfigError>) {
        file_and_flags(text, RunArgs::default())
    }

    #[cfg(feature = "cli")]
    pub fn parse(args: &[&str]) -> Result<RunArgs, clap::Error> {
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            run: RunArgs,
        }
        use clap::Parser;
        Cli::try_parse_from(["rtik-controller"].iter().chain(args)).map(|c| c.run)
    }

    #[cfg(feature = "cli")]
    pub fn flags(args: &[&str]) -> Result<RunConfig, ConfigError> {
        RunConfig::resolve(&parse(args).unwrap())
    }

    #[test]
    fn a_file_value_replaces_the_default_and_names_its_line() {
        let (path, cfg) = file("wait = \"sleep\"\nstart = [0, 30, 0, 30, 0, 30, 0, 30]\n");
        let cfg = cfg.unwrap();
        assert_eq!(cfg.wait, WaitStrategy::Sleep);
        let q = cfg
            .start_posture(&rtik_kinematics::Model::seed_arm())
            .unwrap();
        assert_eq!(q, rtik_kinematics::Model::seed_ready());
        assert_eq!(cfg.sources.of("start"), &Source::File { path, line: 2 });
    }

    #[test]
    fn a_value_set_nowhere_keeps_the_default() {
        let (_, cfg) = file("rate_hz = 500\n");
        let cfg = cfg.unwrap();
        assert_eq!(cfg.rate_hz, 500.0);
        let default = RunConfig::default();
        assert_eq!((cfg.spin_us, cfg.method), (default.spin_us, default.method));
        assert_eq!(cfg.sources.of("spin_us"), &Source::Default);
        assert_eq!(RunConfig::resolve(&RunArgs::default()).unwrap(), default);
    }

    #[cfg(feature = "cli")]
    #[test]
    fn a_flag_wins_over_the_file() {
        let args = parse(&["--rate-hz", "2000", "--method", "dls"]).unwrap();
        let (path, cfg) = file_and_flags("rate_hz = 500\nwait = \"spin\"\n", args);
        let cfg = cfg.unwrap();
        assert_eq!((cfg.rate_hz, cfg.method), (2000.0, Method::Dls));
        assert_eq!(cfg.wait, WaitStrategy::Spin);
        assert_eq!(cfg.sources.of("rate_hz"), &Source::Flag("--rate-hz".into()));
        assert_eq!(cfg.sources.of("wait"), &Source::File { path, line: 2 });
    }

    #[cfg(feature = "cli")]
    #[test]
    fn old_flag_spellings_are_aliases_of_the_new() {
        let old = parse(&[
            "--rate",
            "500",
            "--iterations",
            "7",
            "--speed",
            "20",
            "--joint-velocity",
            "90",
            "--stale-after",
            "2",
            "--duration",
            "3",
            "--no-lock-memory",
        ])
        .unwrap();
        let new = parse(&[
            "--rate-hz",
            "500",
            "--iterations-per-tick",
            "7",
            "--cartesian-speed",
            "20",
            "--joint-velocity-deg-s",
            "90",
            "--stale-after-s",
            "2",
            "--duration-s",
            "3",
            "--no-lock-memory",
        ])
        .unwrap();
        assert_eq!(old, new);
        let cfg = RunConfig::resolve(&old).unwrap();
        assert_eq!((cfg.rate_hz, cfg.iterations_per_tick), (500.0, 7));
        assert_eq!(
            (cfg.cartesian_speed, cfg.joint_velocity_deg_s),
            (20.0, 90.0)
        );
        assert_eq!((cfg.stale_after_s, cfg.duration_s), (2.0, Some(3.0)));
        assert!(!cfg.lock_memory);
        assert_eq!(parse(&[]).unwrap().overrides.lock_memory, None);
    }

    #[cfg(feature = "cli")]
    #[test]
    fn a_bad_flag_value_is_refused_with_the_allowed_names() {
        let e = parse(&["--wait", "nap"]).unwrap_err().to_string();
        assert!(
            e.contains("'nap'") && e.contains("sleep, spin, hybrid"),
            "{e}"
        );
        let e = parse(&["--method", "newton"]).unwrap_err().to_string();
        assert!(e.contains("'newton'") && e.contains("seed, dls, lm"), "{e}");
    }

    #[cfg(feature = "cli")]
    #[test]
    fn every_flag_is_its_file_key_and_reaches_the_run_config() {
        use clap::Args;
        let cmd = RunArgs::augment_args(clap::Command::new("run"));
        let mut args = vec![];
        for arg in cmd.get_arguments().filter(|a| a.get_id() != "config") {
            let (key, long) = (arg.get_id().as_str(), arg.get_long().unwrap());
            assert_eq!(flag_of(key), format!("--{long}"));
            let value = match key {
                "lock_memory" | "auto_resync" | "collision" => None,
                "instance" => Some("other"),
                "feedback" => Some("state"),
                "clock" => Some("robot"),
                "model" => Some("arm.urdf"),
                "wait" => Some("spin"),
                "method" => Some("seed"),
                "start" => Some("ready"),
                "duration_s" => Some("5"),
                "scene" => Some("cell.toml"),
                _ => Some("2"),
            };
            args.push(format!("--{long}"));
            args.extend(value.map(String::from));
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let overrides = parse(&args).unwrap().overrides;
        assert_eq!(
            table(&overrides).len(),
            33,
            "every field set: {overrides:?}"
        );
        let mut layers = Layers::default();
        layers.add_flags(&overrides).unwrap();
        let cfg = layers.resolve();
        let default = table(&RunConfig::default());
        let unchanged: Vec<String> = table(&cfg)
            .into_iter()
            .filter(|(key, value)| default.get(key) == Some(value))
            .map(|(key, _)| key)
            .collect();
        assert!(
            unchanged.is_empty(),
            "flags that did not arrive: {unchanged:?}"
        );
    }

    #[cfg(feature = "cli")]
    #[test]
    fn the_help_shows_the_defaults_and_the_old_spellings() {
        use clap::Args;
        let help = RunArgs::augment_args(clap::Command::new("run"))
            .render_help()
            .to_string();
        for part in [
            "--rate-hz <RATE_HZ>",
            "[default: 1000]",
            "[alias: --rate]",
            "[default: hybrid]",
            "[default: lm]",
            "[default: home]",
            "[default: rtik]",
            "[default: 0.000001]",
            "--no-lock-memory",
            "Multiplies the joint velocity, acceleration and jerk limits",
        ] {
            assert!(help.contains(part), "{part} missing from\n{help}");
        }
    }

    #[test]
    fn an_unknown_file_key_names_the_file_line_and_the_keys() {
        let (path, e) = file("rate_hz = 500\nrate = 10\n");
        let e = e.unwrap_err().to_string();
        let want = format!(
            "{}, line 2: `rate = 10`: unknown field `rate`",
            path.display()
        );
        assert!(e.starts_with(&want) && e.contains("`rate_hz`"), "{e}");
    }

    #[test]
    fn a_file_value_of_the_wrong_type_or_name_names_its_line() {
        for (text, says) in [
            (
                "rate_hz = \"fast\"",
                "invalid type: string \"fast\", expected f64",
            ),
            (
                "wait = \"nap\"",
                "unknown variant `nap`, expected one of `sleep`, `spin`, `hybrid`",
            ),
            ("method = \"newton\"", "expected one of seed, dls, lm"),
            (
                "start = \"sideways\"",
                "expected \"home\", \"ready\" or [q1, ..., qn]",
            ),
            ("rate_hz = ", "string values must be quoted"),
        ] {
            let (path, e) = file(&format!("\n{text}\n"));
            let e = e.unwrap_err().to_string();
            let at = format!("{}, line 2: `{}`: ", path.display(), text.trim());
            assert!(e.starts_with(&at) && e.contains(says), "{e}");
        }
    }

    #[test]
    fn an_unreadable_file_names_its_path() {
        let args = RunArgs {
            config: Some("/nonexistent/rtik.toml".into()),
            ..RunArgs::default()
        };
        let e = RunConfig::resolve(&args).unwrap_err().to_string();
        assert!(
            e.starts_with("cannot read the config file /nonexistent/rtik.toml (")
                && e.ends_with("check the path given to --config"),
            "{e}"
        );
    }
}
