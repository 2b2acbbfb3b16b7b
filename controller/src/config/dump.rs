//! The configuration dump printed at start: what is in force, and what was
//! set other than by default, and where.

use rtik_kinematics::Model;

use super::{ClockMode, FeedbackMode, RunConfig, StartPosture, WaitStrategy};

impl RunConfig {
    /// The dump printed at start: what is in force.
    pub fn dump(&self, model: &Model) -> String {
        let start = match &self.start {
            StartPosture::Given(v) => format!("{v:?} deg"),
            named => named.to_string(),
        };
        let set: Vec<String> = self
            .sources
            .explicit()
            .map(|(key, source)| format!("{key} from {source}"))
            .collect();
        format!(
            "rtik-controller configuration in force:\n\
             \x20 instance            {}\n\
             \x20 model               {} ({} joints{})\n\
             \x20 rate                {} Hz (period {} ns)\n\
             \x20 loop thread cpu     {}\n\
             \x20 wait                {}{}\n\
             \x20 scheduling          {}\n\
             \x20 memory lock         {}\n\
             \x20 method              {} ({} iterations per tick{})\n\
             \x20 tolerance           {:e} length units, {:e} rad\n\
             \x20 cartesian speed     {} units/s\n\
             \x20 joint velocity      {} deg/s, {} deg/s^2, {} deg/s^3 where the model gives none, x {} (every command keeps the position, velocity, acceleration and jerk limits)\n\
             \x20 start posture       {}\n\
             \x20 stale after         {} s\n\
             \x20 feedback            {}\n\
             \x20 status              {} Hz and on every state change\n\
             \x20 duration            {}\n\
             \x20 not defaults        {}",
            self.instance,
            model.name,
            model.dof(),
            self.model_path
                .as_ref()
                .map(|p| {
                    let link = |l: &Option<String>| l.clone().unwrap_or_else(|| "default".into());
                    if self.base_link.is_some() || self.tip_link.is_some() {
                        format!(
                            ", from {}, chain {} -> {}",
                            p.display(),
                            link(&self.base_link),
                            link(&self.tip_link)
                        )
                    } else {
                        format!(", from {}", p.display())
                    }
                })
                .unwrap_or_else(|| ", built in".into()),
            self.rate_hz,
            self.period().as_nanos(),
            self.cpu
                .map(|c| c.to_string())
                .unwrap_or_else(|| "not pinned".into()),
            self.wait,
            if self.wait == WaitStrategy::Hybrid {
                format!(" (spin the last {} us)", self.spin_us)
            } else {
                String::new()
            },
            if self.priority > 0 {
                format!("SCHED_FIFO priority {}", self.priority)
            } else {
                "normal (SCHED_OTHER)".into()
            },
            if self.lock_memory { "mlockall" } else { "off" },
            self.method,
            self.iterations_per_tick,
            if self.method.solves_pose() {
                ""
            } else {
                "; position targets only: pose targets are rejected"
            },
            self.position_tolerance,
            self.orientation_tolerance,
            self.cartesian_speed,
            self.joint_velocity_deg_s,
            self.joint_acceleration_deg_s2,
            self.joint_jerk_deg_s3,
            self.velocity_scale,
            start,
            self.stale_after_s,
            self.feedback_line(),
            self.status_hz,
            self.duration_s
                .map(|d| format!("{d} s"))
                .unwrap_or_else(|| "until SIGINT/SIGTERM".into()),
            if set.is_empty() {
                "none".to_string()
            } else {
                set.join("; ")
            },
        )
    }
}

impl RunConfig {
    fn feedback_line(&self) -> String {
        match self.feedback {
            FeedbackMode::None => "none (open loop: the commands are the joint state)".into(),
            FeedbackMode::State => format!(
                "the measured joint state, clock {}; fault after {} periods without one, a state older than {} periods, more than {} missing in a row, or {} rad from the command{}",
                match self.clock {
                    ClockMode::Own => "own",
                    ClockMode::Robot => "robot (each joint state starts a tick)",
                },
                self.state_timeout_periods,
                self.max_state_age_periods,
                self.max_missed_states,
                self.resync_bound,
                if self.auto_resync {
                    " (then at once go on from the measured posture)"
                } else {
                    "; reset to go on"
                }
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::overrides::tests::file;
    use super::*;

    #[test]
    fn the_dump_says_what_is_in_force() {
        let d = RunConfig::default().dump(&Model::seed_arm());
        for part in [
            "instance            rtik",
            "1000 Hz",
            "hybrid",
            "lm",
            "home",
            "built in",
            "not defaults        none",
        ] {
            assert!(d.contains(part), "{part} missing from\n{d}");
        }
    }

    #[test]
    fn the_dump_says_where_each_value_not_a_default_came_from() {
        let (path, cfg) = file("rate_hz = 500\n\nwait = \"spin\"\n");
        let d = cfg.unwrap().dump(&Model::seed_arm());
        let want = format!(
            "not defaults        rate_hz from {0}, line 1; wait from {0}, line 3",
            path.display()
        );
        assert!(d.contains(&want), "{want} missing from\n{d}");
    }

    #[test]
    fn the_dump_says_a_position_only_method_rejects_pose_targets() {
        let note = "position targets only: pose targets are rejected";
        assert!(!RunConfig::default().dump(&Model::seed_arm()).contains(note));
        let (_, cfg) = file("method = \"dls\"\n");
        let d = cfg.unwrap().dump(&Model::seed_arm());
        assert!(
            d.contains(&format!("dls (4 iterations per tick; {note})")),
            "{d}"
        );
    }
}
