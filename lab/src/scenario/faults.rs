//! Bad inputs: each must get its rejection while commands go on; then the
//! command kinds' faults (`faults_kinds.rs`).

use std::path::Path;

use nalgebra::Vector3;
use rtik_shared_types::{
    monotonic_ns, ControllerState, Frame, RejectReason as R, Status, Target, Task, LAYOUT_VERSION,
};
use serde_json::json;

use super::faults_kinds::STATUS_WINDOW_NS;
use super::Common;
use crate::report::Report;
use crate::scenario::ScenarioError;
use rtik_client::Connection;

/// The scenario's name: its subcommand and report folder.
pub const NAME: &str = "faults";

/// Flags of `faults`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
}

/// The bad targets, each with the rejection it must get.
fn cases(conn: &mut Connection) -> Vec<(&'static str, Target, R)> {
    let mk = |seq: u64, p: [f64; 3]| Target::position(seq, monotonic_ns(), p);
    let pose = |seq: u64, q: [f64; 4]| Target::pose(seq, monotonic_ns(), [1.0, 2.0, 3.0], q);
    let mut cases = vec![
        (
            "NaN coordinate",
            mk(conn.next_sequence(), [f64::NAN, 0.0, 0.0]),
            R::NonFinite,
        ),
        (
            "+infinity",
            mk(conn.next_sequence(), [f64::INFINITY, 0.0, 0.0]),
            R::NonFinite,
        ),
        (
            "-infinity",
            mk(conn.next_sequence(), [0.0, f64::NEG_INFINITY, 0.0]),
            R::NonFinite,
        ),
        (
            "non-unit quaternion",
            pose(conn.next_sequence(), [2.0, 0.0, 0.0, 0.0]),
            R::NonUnitQuaternion,
        ),
        (
            "NaN quaternion",
            pose(conn.next_sequence(), [f64::NAN, 0.0, 0.0, 0.0]),
            R::NonFinite,
        ),
        (
            "absurd coordinates",
            mk(conn.next_sequence(), [1e12, -1e12, 0.0]),
            R::OutOfRange,
        ),
    ];
    let mut odd = |name, change: fn(&mut Target), want| {
        let mut t = mk(conn.next_sequence(), [1.0, 1.0, 1.0]);
        change(&mut t);
        cases.push((name, t, want));
    };
    odd(
        "wrong layout version",
        |t| t.layout_version = LAYOUT_VERSION + 1,
        R::LayoutVersion,
    );
    odd("unknown task", |t| t.task = 9, R::UnknownTask);
    odd("negative speed", |t| t.max_speed = -5.0, R::BadSpeed);
    odd("vanishing speed", |t| t.max_speed = 1e-300, R::BadSpeed);
    cases.push((
        "twist with NaN",
        Target::twist(
            conn.next_sequence(),
            monotonic_ns(),
            Task::Position,
            Frame::Base,
            [0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0],
            0,
        ),
        R::NonFinite,
    ));
    for (name, factor) in [("override above 1", 1.5), ("override below 0", -0.5)] {
        cases.push((
            name,
            Target::speed_override(conn.next_sequence(), monotonic_ns(), factor),
            R::BadOverride,
        ));
    }
    cases
}

/// Polls Status (draining commands, so the heartbeat is checked) until one
/// satisfies `pred`, or [`STATUS_WINDOW_NS`] has passed; returns the last
/// one seen and whether it satisfied `pred`.
fn wait_status(
    conn: &mut Connection,
    pred: impl Fn(&Status) -> bool,
) -> Result<(Option<Status>, bool), ScenarioError> {
    let t0 = monotonic_ns();
    loop {
        let st = conn.poll_status();
        if st.as_ref().is_some_and(&pred) {
            return Ok((st, true));
        }
        conn.poll_command()?;
        if monotonic_ns() - t0 > STATUS_WINDOW_NS {
            return Ok((st, false));
        }
    }
}

/// Bad input: each case must get its rejection (or the unreachable state)
/// while the command stream goes on.
pub fn run(conn: &mut Connection, _args: &Args, out: &Path) -> Result<Report, ScenarioError> {
    let mut r = Report::new(out, NAME, &conn.instance);
    r.line(format!("faults on instance `{}`", conn.instance));
    // A valid target first, so there is something to keep serving.
    let good = conn.next_sequence();
    conn.send(Target::position(good, monotonic_ns(), [15.0, -10.0, 30.0]))?;
    conn.wait_command(|c| c.command.target_sequence == good)?;
    let mut checks = Vec::new();
    for (name, target, want) in cases(conn) {
        let before = conn.poll_status().map(|s| s.targets_rejected).unwrap_or(0);
        let tick0 = conn.wait_command(|_| true)?.command.tick;
        conn.send(target)?;
        let (status, rejected) = wait_status(conn, |st| st.targets_rejected > before)?;
        let status = status.filter(|_| rejected);
        let tick1 = conn.wait_command(|_| true)?.command.tick;
        let got = status.and_then(|s| s.last_reject_reason().ok());
        let serving = status.map(|s| s.target_sequence == good).unwrap_or(false);
        let ok = got == Some(want) && tick1 > tick0 && serving;
        r.line(format!(
            "  {name:<22} -> {:<20} {}",
            got.map(|g| g.name()).unwrap_or("no rejection seen"),
            if ok { "ok" } else { "FAIL" }
        ));
        if !ok {
            r.fail(format!("{name}: expected {}, got {:?}; commands went on: {}; still serving the last valid target: {serving}", want.name(), got.map(|g| g.name()), tick1 > tick0));
        }
        checks.push(
            json!({"case": name, "expected": want.name(), "got": got.map(|g| g.name()), "ok": ok}),
        );
    }
    // A burst faster than the loop: all but the newest are superseded.
    let superseded = |s: Option<Status>| s.map(|s| s.targets_superseded).unwrap_or(0);
    let before = superseded(conn.poll_status());
    let mut last = 0;
    for i in 0..50 {
        last = conn.next_sequence();
        conn.send(Target::position(
            last,
            monotonic_ns(),
            [10.0 + 0.1 * i as f64, -10.0, 30.0],
        ))?;
    }
    let served = conn.wait_command(|c| c.command.target_sequence == last)?;
    let after = superseded(wait_status(conn, |s| s.targets_superseded > before)?.0);
    let burst_ok = after > before && served.command.target_sequence == last;
    r.line(format!(
        "  burst of 50 targets     -> {} superseded, newest served: {}",
        after - before,
        if burst_ok { "ok" } else { "FAIL" }
    ));
    if !burst_ok {
        r.fail("a burst did not supersede older targets or serve the newest");
    }
    // The command kinds: a jog above the limits, an override, a motion
    // while halted, a halt during a fast motion.
    for c in super::faults_kinds::run(conn, &mut r)? {
        checks.push(c.to_json());
    }
    // An unreachable target: reported, the stream goes on.
    let far = conn.next_sequence();
    conn.send(Target::position(far, monotonic_ns(), [0.0, 300.0, 0.0]))?;
    let c = conn.wait_command(|c| {
        c.command.target_sequence == far && c.state == ControllerState::Unreachable
    })?;
    let near = (Vector3::from(c.command.tip) - Vector3::new(0.0, 56.0, 0.0)).norm();
    r.line(format!(
        "  unreachable (0,300,0)   -> unreachable, tip {near:.1e} from the nearest point"
    ));
    if near > 1e-3 {
        r.fail(format!(
            "unreachable target: tip {near:e} from the nearest point"
        ));
    }
    r.value("checks", json!(checks));
    r.value("burst_superseded", json!(after - before));
    Ok(r)
}
