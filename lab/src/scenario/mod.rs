//! The scenarios, one module each, all of one shape: an `Args` (the
//! scenario's own flags with [`Common`] flattened in) and a `run`. The
//! scenarios another one runs ([`table1`], [`latency`], [`random`],
//! [`track`], [`robot`]) run from plain parameters: their `run` takes a
//! `Params`, no clap in it and what it needs of [`Common`] given as
//! values (its [`Cores`], say); the command line makes it with
//! `Args::params`, a scenario that runs another builds it. The rest take
//! their `Args`:
//!
//! ```
//! use std::path::Path;
//! use rtik_client::Connection;
//! use rtik_lab::report::Report;
//! use rtik_lab::scenario::ScenarioError;
//! use rtik_lab::scenario::{faults, jog, latency, random, soak, table1, track, twist, Run};
//!
//! let run: fn(&mut Connection, &table1::Params, &Path) -> Result<Report, ScenarioError> =
//!     table1::run;
//! let _: Run<table1::Params> = run;
//! let _: Run<latency::Params> = latency::run;
//! let _: Run<random::Params> = random::run;
//! let _: Run<track::Params> = track::run;
//! let _: Run<soak::Args> = soak::run;
//! let _: Run<faults::Args> = faults::run;
//! let _: Run<twist::Args> = twist::run;
//! let _: Run<jog::Args> = jog::run;
//! ```
//!
//! which drives the scenario over `conn`, fills a [`Report`](crate::report::Report)
//! for the folder `out` and ends with its verdict; the caller writes it.
//! Three differ, because of what they are: [`monitor`] writes no report
//! (`run(conn, args)`); [`robot`] opens its own connections (with
//! `--sim`, to the controller and simulator it starts per clock mode;
//! `run(params)`); and [`demo`] opens its own connection (starting a
//! controller if none serves the instance) and runs four others
//! (`run(args)`).

pub mod demo;
pub mod faults;
mod faults_kinds;
pub mod jog;
pub mod latency;
pub mod monitor;
pub mod pingpong;
pub mod processes;
pub mod random;
pub mod record;
pub mod replay;
pub mod robot;
mod robot_analysis;
pub mod soak;
pub mod streams;
pub mod table1;
pub mod track;
pub mod twist;

use std::path::{Path, PathBuf};

use rtik_shared_types::ControllerState;

use rtik_client::{ClientError, Connection, LimitCheck, Received};

use crate::report::Report;

/// What stops a scenario: the connection, its input, or a controller it
/// cannot run against; each says what to do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error(transparent)]
    Client(#[from] ClientError),
    /// The scenario's input (a file, a flag) cannot be used: said why.
    #[error("{0}")]
    Input(String),
    /// The scenario cannot run against this controller (its model).
    #[error("{0}")]
    Unsupported(String),
    /// A report file or a baseline's own ports could not be made.
    #[error("{0}")]
    Output(String),
}

impl From<rtik_shared_types::UnknownValue> for ScenarioError {
    fn from(e: rtik_shared_types::UnknownValue) -> Self {
        ScenarioError::Client(e.into())
    }
}

/// The shape of a scenario's `run` (all but [`monitor`], [`robot`] and
/// [`demo`]): drive the scenario over the connection with these
/// parameters (a `Params`, or the flags), fill the report for this folder.
pub type Run<A> = fn(&mut Connection, &A, &Path) -> Result<Report, ScenarioError>;

/// The flags every scenario takes.
#[derive(clap::Args, Clone, Debug)]
pub struct Common {
    /// Controller instance.
    #[arg(long, default_value = rtik_shared_types::DEFAULT_INSTANCE)]
    pub instance: String,
    /// Report folder (default rtik-report/<scenario>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the scenario's summary.json to stdout as well.
    #[arg(long)]
    pub json: bool,
    /// Core for the client's receive loop.
    #[arg(long, default_value_t = 0)]
    pub cpu: usize,
    /// The controller's core (the ping-pong baseline's echo side runs there).
    #[arg(long, default_value_t = 1)]
    pub controller_cpu: usize,
    /// No command for this long means the controller is gone, ms.
    #[arg(long, default_value_t = 1000)]
    pub heartbeat_ms: u64,
}

impl Common {
    /// `--out`, or `rtik-report/<scenario>`.
    pub fn out_dir(&self, scenario: &str) -> PathBuf {
        self.out
            .clone()
            .unwrap_or_else(|| PathBuf::from("rtik-report").join(scenario))
    }

    /// The heartbeat timeout.
    pub fn heartbeat(&self) -> std::time::Duration {
        std::time::Duration::from_millis(self.heartbeat_ms)
    }

    /// `--cpu` and `--controller-cpu`.
    pub fn cores(&self) -> Cores {
        Cores {
            client: self.cpu,
            controller: self.controller_cpu,
        }
    }
}

/// The two cores a scenario runs on: the client's receive loop and the
/// controller's. Scenarios read the CPU steal on both from them, and the
/// ping-pong baseline runs its echo side on the controller's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cores {
    /// The client's receive loop (`--cpu`).
    pub client: usize,
    /// The controller's (`--controller-cpu`).
    pub controller: usize,
}

/// Pins the calling thread (the receive loop) to `cpu`. The CPUs this
/// process may use are read first ([`allowed_cpus`]), before any pinning
/// narrows them.
pub fn pin(cpu: usize) {
    allowed_cpus();
    core_affinity::set_for_current(core_affinity::CoreId { id: cpu });
}

/// The CPUs this process was started on (its affinity, as `taskset` or a
/// cpuset gave it), read once, before [`pin`] narrows the thread's.
pub fn allowed_cpus() -> &'static [usize] {
    static ALLOWED: std::sync::OnceLock<Vec<usize>> = std::sync::OnceLock::new();
    ALLOWED.get_or_init(|| {
        // SAFETY: gettid has no preconditions.
        crate::procfs::affinity(unsafe { libc::gettid() } as u32)
    })
}

/// Waits for the first command that has finished with target `seq`:
/// converged or unreachable. Every command on the way goes to `stalls`
/// and to the limit check.
fn wait_finished(
    conn: &mut Connection,
    seq: u64,
    stalls: &mut crate::stall::StallLog,
    limits: &mut LimitCheck,
) -> Result<Received, ClientError> {
    let me = conn.client_id();
    conn.wait_command(|c| {
        stalls.command(c.command.deadline_ns, c.command.publish_ns);
        limits.push(&c.command);
        c.command.serves(me, seq)
            && matches!(
                c.state,
                ControllerState::Converged | ControllerState::Unreachable
            )
    })
}

/// The seed arm's scenario geometry (circles, lines) scaled to `model`: its
/// reach over the seed arm's 56 units.
pub fn workspace_scale(model: &rtik_kinematics::Model) -> f64 {
    model.reach() / rtik_kinematics::Model::seed_arm().reach()
}

/// A check of every command against the limits the controller announced,
/// at its loop period.
fn limit_check(conn: &mut Connection) -> LimitCheck {
    let period_s = period_ns(conn) as f64 * 1e-9;
    LimitCheck::new(conn.limits().clone(), period_s)
}

/// The controller's loop period from its Status (1 ms if none came yet).
fn period_ns(conn: &mut Connection) -> u64 {
    conn.poll_status()
        .map(|st| (1e9 / st.rate_hz.max(1.0)) as u64)
        .unwrap_or(1_000_000)
}

/// A number of seconds for a flag: finite, above 0, at most 1e9 (about
/// 31 years; a `Duration` from anything else panics).
pub fn seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1e9 => Ok(v),
        Ok(v) => Err(format!(
            "{v} s: give a number of seconds above 0, at most 1e9"
        )),
        Err(e) => Err(format!(
            "`{s}`: {e}; give a number of seconds above 0, at most 1e9"
        )),
    }
}
