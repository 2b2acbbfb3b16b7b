//! `replay`: a recording's targets ([`crate::recording`]) sent to a running
//! controller at their recorded times (relative to the first; `--speed`
//! scales), each with a new `send_time_ns` and this client's id, the
//! recorded sequence kept. The report compares the rejections the
//! controller counted with the recording's.
//!
//! This is the online replay: a live controller ticks on its own clock, so
//! its commands match the recording's only as far as timing allows. The
//! offline replay through the control core, with the recorded tick times,
//! reproduces them bit for bit (`tests/tests/replay.rs`).

use std::path::{Path, PathBuf};
use std::time::Duration;

use rtik_shared_types::monotonic_ns;
use serde_json::json;

use super::Common;
use crate::report::Report;
use crate::scenario::ScenarioError;
use rtik_client::Connection;

/// The longest time between two recorded targets that replay waits out.
pub const MAX_GAP_NS: u64 = 3_600_000_000_000;

/// The scenario's name: its subcommand and report folder.
pub const NAME: &str = "replay";

/// Flags of `replay`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
    /// The recording (from `rtik-client record`).
    #[arg(long, default_value = "rtik-recording.mcap")]
    pub file: PathBuf,
    /// Time scale: 2 sends twice as fast as recorded.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
}

/// Sends the recording's targets; the report.
pub fn run(conn: &mut Connection, args: &Args, out: &Path) -> Result<Report, ScenarioError> {
    let mut r = Report::new(out, NAME, &conn.instance);
    // What cannot run is exit 2 (could not run), never a verdict on the
    // software.
    if !(args.speed.is_finite() && args.speed > 0.0) {
        return Err(ScenarioError::Input(format!(
            "--speed {}: must be a number above 0 (2 replays twice as fast)",
            args.speed
        )));
    }
    let rec =
        crate::recording::read(&args.file).map_err(|e| ScenarioError::Input(e.to_string()))?;
    let Some(&(first_log, _)) = rec.targets.first() else {
        return Err(ScenarioError::Input(format!(
            "{}: no targets recorded: record while a client sends targets",
            args.file.display()
        )));
    };
    if let Some(why) = &rec.ends_early {
        r.line(format!("  {}: {why}", args.file.display()));
    }
    // The model the targets were sent to: another one would take them to
    // other postures (or refuse them all).
    if let Some((_, m)) = rec.models.first() {
        if m.hash != conn.model_hash() {
            return Err(ScenarioError::Unsupported(format!(
                "{} was recorded with model `{}` (hash {:#018x}); the controller on `{}` runs model `{}` (hash {:#018x}): replay it to a controller of the same model",
                args.file.display(),
                m.name(),
                m.hash,
                conn.instance,
                conn.model().name,
                conn.model_hash()
            )));
        }
    }
    // The times between targets as recorded (the recorder's receive
    // times): a jump back or of over an hour is not a recording's.
    for (k, w) in rec.targets.windows(2).enumerate() {
        let (a, b) = (w[0].0, w[1].0);
        if b < a || b - a > MAX_GAP_NS {
            return Err(ScenarioError::Input(format!(
                "{}: targets {} and {} were received {:.3} s apart: not times a recorder wrote (the file was altered, or its clock jumped); replay needs gaps of 0 to {} s",
                args.file.display(),
                k + 1,
                k + 2,
                (b as f64 - a as f64) * 1e-9,
                MAX_GAP_NS / 1_000_000_000
            )));
        }
    }
    let recorded_rejections = match (rec.status.first(), rec.status.last()) {
        // A controller restarted mid-recording starts its counts again.
        (Some((_, a)), Some((_, b))) => b.targets_rejected.checked_sub(a.targets_rejected),
        _ => None,
    };
    let before = conn.poll_status().map(|s| s.targets_rejected);
    let t0 = monotonic_ns();
    for (log, t) in &rec.targets {
        let due = t0 + ((log - first_log) as f64 / args.speed) as u64;
        while monotonic_ns() < due {
            while conn.poll_command()?.is_some() {}
            std::thread::sleep(Duration::from_micros(200));
        }
        let mut t = *t;
        t.send_time_ns = monotonic_ns();
        conn.send(t)?;
    }
    // Let the last ones be taken, then read the controller's count.
    let settle = monotonic_ns() + 300_000_000;
    let mut last = None;
    while monotonic_ns() < settle {
        while conn.poll_command()?.is_some() {}
        if let Some(s) = conn.poll_status() {
            last = Some(s);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let rejected = match (before, last) {
        (Some(a), Some(s)) => s.targets_rejected.checked_sub(a),
        _ => None,
    };
    r.value("targets_sent", json!(rec.targets.len()));
    r.value("recorded_rejections", json!(recorded_rejections));
    r.value("replay_rejections", json!(rejected));
    r.line(format!(
        "replayed {} targets from {} at {}x: {} rejected (recorded: {})",
        rec.targets.len(),
        args.file.display(),
        args.speed,
        rejected.map_or("?".into(), |n| n.to_string()),
        recorded_rejections.map_or("?".into(), |n| n.to_string()),
    ));
    Ok(r)
}
