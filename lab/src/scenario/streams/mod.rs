//! What `twist` and `jog` share: start from the ready posture, stream
//! velocity samples at a fixed rate, stop sending, and judge on the
//! commands' own trajectory clock (`trajectory_time_ns`: one period per
//! command, so a stalled machine moves neither figure):
//!
//! - the velocity the arm moved at, once the ramp-up is over, against the
//!   one asked: a relative error per command, on the commands whose
//!   `slowing` is `none` (the others are counted by reason); its median
//!   against a tolerance;
//! - the stop: the arm at rest (every qdot 0, `holding`, mode `idle`) no
//!   later than the stream's timeout plus the time the announced limits
//!   need to brake from the fastest each joint went, plus a few periods.
//!
//! This module holds the flags and the [`StreamParams`] they make (what
//! `faults` builds for its own jog), the parsers of the flags' values, the
//! watch kept on every command and the move to the ready posture; [`record`] streams
//! and keeps what came back (`recording`), [`analyse_stop`] times the stop
//! against the braking bound (`stop`), [`judge_velocity`] judges the motion
//! (`velocity`) and [`report`] writes the figures and verdicts
//! (`verdict`).

mod run;
mod stop;
mod velocity;
mod verdict;

#[cfg(test)]
mod fixtures;

pub use run::{record, StreamRun};
pub use stop::{analyse_stop, braking_time, stopping_time, Stop};
pub use velocity::{judge_velocity, ramp_ns, Velocity};
pub use verdict::{judge, report};

use rtik_shared_types::{ControllerState, JointCommand, Mode, TickGaps};
use serde_json::json;

use crate::measure::non_finite;
use crate::report::Report;
use crate::scenario::ScenarioError;
use crate::stall::StallLog;
use rtik_client::limits::{CommandLimits, LimitCheck};
use rtik_client::Connection;

/// Periods added to a bound for what a tick's granularity adds: the
/// timeout seen at a deadline (up to one period late), the stream's end
/// seen by the tick after, the landing on the reference at rest.
pub const BOUND_PERIODS: u64 = 5;

/// Commands after the first at rest that must stay at rest.
pub const REST_CONFIRM: usize = 20;

/// Trajectory time to wait past the stream's timeout for the arm to come
/// to rest before giving up (far beyond any stopping time of a real arm's
/// limits: only a guard, the verdict is judged against the bound).
pub const GIVE_UP_NS: u64 = 10_000_000_000;

/// How long the move to the ready posture may take in trajectory time
/// before the scenario gives up.
pub const READY_PATIENCE_NS: u64 = 60_000_000_000;

/// The flags `twist` and `jog` share.
#[derive(clap::Args, Clone, Debug)]
pub struct StreamArgs {
    /// Samples per second.
    #[arg(long, default_value_t = 100.0, value_parser = positive)]
    pub rate: f64,
    /// Seconds of streaming.
    #[arg(long, default_value_t = 2.0, value_parser = super::seconds)]
    pub duration: f64,
    /// Each sample's timeout (the dead-man time), ms; 0: the controller's
    /// default (100 ms).
    #[arg(long, default_value_t = 100)]
    pub timeout_ms: u64,
    /// Fail when the median relative velocity error exceeds this.
    #[arg(long, default_value_t = 0.05, value_parser = positive)]
    pub tolerance: f64,
    /// The ramp-up left out before the velocity is judged, ms from the
    /// stream's first command [default: twice the time the limits need to
    /// brake from the fastest velocity each joint had, plus 5 periods].
    #[arg(long)]
    pub ramp_ms: Option<f64>,
}

impl StreamArgs {
    /// What a stream takes from these flags.
    pub fn params(&self) -> StreamParams {
        StreamParams {
            rate: self.rate,
            duration: self.duration,
            timeout_ms: self.timeout_ms,
            tolerance: self.tolerance,
            ramp_ms: self.ramp_ms,
        }
    }
}

/// How a twist or jog stream is sent ([`record`]) and judged ([`judge`]).
#[derive(Clone, Copy, Debug)]
pub struct StreamParams {
    /// Samples per second.
    pub rate: f64,
    /// Seconds of streaming.
    pub duration: f64,
    /// Each sample's timeout, ms; 0: the controller's default.
    pub timeout_ms: u64,
    /// The bound on the median relative velocity error.
    pub tolerance: f64,
    /// The ramp-up left out before the velocity is judged, ms from the
    /// stream's first command; `None`: from the limits ([`ramp_ns`]).
    pub ramp_ms: Option<f64>,
}

impl StreamParams {
    /// The timeout each sample carries (0: the default).
    pub fn timeout_field_ns(&self) -> u64 {
        self.timeout_ms * 1_000_000
    }

    /// The timeout in force, ns.
    pub fn timeout_ns(&self) -> u64 {
        if self.timeout_ms == 0 {
            rtik_shared_types::DEFAULT_TIMEOUT_NS
        } else {
            self.timeout_field_ns()
        }
    }
}

/// A number above zero.
pub fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 => Ok(v),
        Ok(_) => Err("must be positive".into()),
        Err(e) => Err(format!("{e}")),
    }
}

/// `x,y,z`: three numbers.
pub fn vector3(s: &str) -> Result<[f64; 3], String> {
    let v = numbers(s)?;
    v.try_into()
        .map_err(|v: Vec<f64>| format!("expected 3 numbers x,y,z, got {}", v.len()))
}

/// Comma-separated finite numbers.
pub fn numbers(s: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|x| match x.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(format!("`{x}` is not finite")),
            Err(e) => Err(format!("`{x}`: {e}")),
        })
        .collect()
}

/// A command at rest at the end of a stream: every qdot exactly 0,
/// `holding`, mode `idle`.
pub fn at_rest(c: &JointCommand) -> bool {
    let n = c.joint_count as usize;
    c.qdot[..n].iter().all(|v| *v == 0.0)
        && c.state == ControllerState::Holding as u32
        && c.mode == Mode::Idle as u32
}

/// Everything a scenario sees of the command stream, kept as it comes.
pub struct Watch {
    pub check: LimitCheck,
    pub stalls: StallLog,
    pub ticks: TickGaps,
    pub non_finite: u64,
}

impl Watch {
    pub fn new(conn: &mut Connection) -> Watch {
        let period_ns = super::period_ns(conn);
        Watch {
            check: LimitCheck::new(conn.limits().clone(), period_ns as f64 * 1e-9),
            stalls: StallLog::new(period_ns),
            ticks: TickGaps::default(),
            non_finite: 0,
        }
    }

    /// One command received.
    pub fn see(&mut self, c: &JointCommand) {
        self.check.push(c);
        self.stalls.command(c.deadline_ns, c.publish_ns);
        self.ticks.see(c.tick);
        if non_finite(c) {
            self.non_finite += 1;
        }
    }

    /// The limit and stream checks into the report: counts, and a failure
    /// for each kind of break.
    pub fn report(&self, r: &mut Report, limits: &CommandLimits) {
        let c = &self.check;
        r.line(format!(
            "  {} commands checked: {} outside the position limits, {} above the velocity limits, {} above the acceleration limits, {} above the jerk limits{}; missed ticks {}; non-finite {}",
            c.commands, c.position, c.velocity, c.acceleration, c.jerk,
            if limits.jerk_limited { "" } else { " (the controller limits velocity only: acceleration and jerk not checked)" },
            self.ticks.missed, self.non_finite
        ));
        if c.violations() > 0 {
            r.fail(format!(
                "{} command(s) beyond the announced joint limits",
                c.violations()
            ));
        }
        crate::measure::check_stream(r, self.ticks.missed, self.non_finite);
        r.value("limit_violations", json!(c.violations()));
        r.value("limit_checks", crate::report::limit_checks(c));
        r.value("missed_ticks", json!(self.ticks.missed));
        r.value("non_finite", json!(self.non_finite));
    }
}

/// Sends a joints goal to the model's ready posture and waits for
/// `converged`; false when it did not (the scenario fails).
pub fn go_ready(conn: &mut Connection, w: &mut Watch) -> Result<bool, ScenarioError> {
    let n = conn.model().dof();
    let ready = conn.model().ready();
    let done = conn.go_to_joints(&ready.as_slice()[..n], READY_PATIENCE_NS, |c| {
        w.see(&c.command)
    })?;
    Ok(done.is_some())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_rates_and_durations_must_be_positive() {
        assert_eq!(positive("2.5"), Ok(2.5));
        assert!(positive("0").is_err() && positive("-1").is_err() && positive("x").is_err());
    }

    #[test]
    fn vectors_parse_and_refuse_what_is_not_three_finite_numbers() {
        assert_eq!(vector3("1, -2,3.5"), Ok([1.0, -2.0, 3.5]));
        assert!(
            vector3("1,2").is_err() && vector3("1,2,x").is_err() && vector3("1,2,inf").is_err()
        );
    }
}
