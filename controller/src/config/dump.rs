//! The configuration dump printed at start: every key in force, one line
//! each in the file's own syntax, with where a value not a default came
//! from and what follows from it.

use rtik_kinematics::Model;

use super::overrides::table;
use super::{FeedbackMode, RunConfig, StartPosture, KEYS};

impl RunConfig {
    /// The dump printed at start: every key of [`KEYS`], in their order.
    pub fn dump(&self, model: &Model) -> String {
        let values = table(self);
        let mut out = String::from(
            "rtik-controller configuration in force (as a config file would give it):\n",
        );
        for key in KEYS {
            let entry = match values.get(key.name) {
                Some(value) => format!("{} = {value}", key.name),
                None => format!("# {}: {}", key.name, key.unset.unwrap_or("not set")),
            };
            let mut notes: Vec<String> = self.notes(key.name, model);
            if let Some((_, source)) = self.sources.explicit().find(|(k, _)| *k == key.name) {
                notes.insert(0, format!("from {source}"));
            }
            if notes.is_empty() {
                out.push_str(&format!("  {entry}\n"));
            } else {
                out.push_str(&format!("  {entry:<38} # {}\n", notes.join("; ")));
            }
        }
        out.pop();
        out
    }

    /// What follows from the value of `key`, where that is not plain.
    fn notes(&self, key: &str, model: &Model) -> Vec<String> {
        let note = match key {
            "model" => Some(format!("{}, {} joints", model.name, model.dof())),
            "rate_hz" => Some(format!("period {} ns", self.period().as_nanos())),
            "priority" if self.priority == 0 => Some("normal scheduling (SCHED_OTHER)".into()),
            "method" if !self.method.solves_pose() => {
                Some("position targets only: pose targets are rejected".into())
            }
            "joint_velocity_deg_s" | "joint_acceleration_deg_s2" | "joint_jerk_deg_s3" => {
                Some("where the model gives none, times velocity_scale".into())
            }
            "start" if matches!(self.start, StartPosture::Given(_)) => Some("degrees".into()),
            "state_timeout_periods"
            | "max_state_age_periods"
            | "max_missed_states"
            | "resync_bound"
            | "auto_resync"
                if self.feedback == FeedbackMode::None =>
            {
                Some("unused: feedback = \"none\"".into())
            }
            _ => None,
        };
        note.into_iter().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::super::overrides::tests::file;
    use super::*;

    #[test]
    fn the_dump_gives_every_key_in_force_in_the_file_syntax() {
        let d = RunConfig::default().dump(&Model::seed_arm());
        for part in [
            "instance = \"rtik\"\n",
            "rate_hz = 1000.0                       # period 1000000 ns\n",
            "wait = \"hybrid\"\n",
            "method = \"lm\"\n",
            "start = \"home\"\n",
            "# model: the built-in seed arm         # seed-arm, 8 joints\n",
            "# duration_s: until SIGINT/SIGTERM",
        ] {
            assert!(d.contains(part), "{part:?} missing from\n{d}");
        }
        assert_eq!(d.lines().count(), KEYS.len() + 1, "{d}");
        assert!(!d.contains("from "), "{d}");
    }

    #[test]
    fn the_dump_says_where_each_value_not_a_default_came_from() {
        let (path, cfg) = file("rate_hz = 500\n\nwait = \"spin\"\n");
        let d = cfg.unwrap().dump(&Model::seed_arm());
        for want in [
            format!(
                "rate_hz = 500.0                        # from {}, line 1; period 2000000 ns",
                path.display()
            ),
            format!(
                "wait = \"spin\"                          # from {}, line 3",
                path.display()
            ),
        ] {
            assert!(d.contains(&want), "{want} missing from\n{d}");
        }
    }

    #[test]
    fn the_dump_says_a_position_only_method_rejects_pose_targets() {
        let note = "position targets only: pose targets are rejected";
        assert!(!RunConfig::default().dump(&Model::seed_arm()).contains(note));
        let (_, cfg) = file("method = \"dls\"\n");
        let d = cfg.unwrap().dump(&Model::seed_arm());
        assert!(d.contains("method = \"dls\"") && d.contains(note), "{d}");
    }

    #[test]
    fn the_dump_is_a_config_file_that_runs_the_same() {
        let (_, cfg) = file("rate_hz = 500\nstart = [0, 30, 0, 30, 0, 30, 0, 30]\ncpu = 0\n");
        let cfg = cfg.unwrap();
        let text: String = cfg
            .dump(&Model::seed_arm())
            .lines()
            .skip(1)
            .map(|l| format!("{}\n", l.split(" # ").next().unwrap().trim()))
            .collect();
        let (_, again) = file(&text);
        let mut again = again.unwrap();
        again.sources = cfg.sources.clone();
        assert_eq!(again, cfg, "{text}");
    }
}
