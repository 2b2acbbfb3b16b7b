//! The streamed command kinds through the real controller and client over
//! iceoryx2: `rtik-client twist` and `jog` on the seed arm and the Panda,
//! and the command-kind checks of `rtik-client faults`. Every figure is
//! read from the scenario's `summary.json` and judged here again against
//! what it must be; none is a wall-clock time (the client measures on the
//! commands' trajectory clock).
//!
//! `cargo test -p rtik-tests` alone does not rebuild the binaries it runs:
//! `cargo build --release` first (or run `--workspace`).

use std::path::{Path, PathBuf};

use rtik_tests::{instance, Controller, Finished};
use serde_json::Value;

/// The Panda's model file and tip link.
const PANDA: (&str, &str) = (
    concat!(env!("CARGO_MANIFEST_DIR"), "/../models/panda.urdf"),
    "panda_link8",
);

/// A generous heartbeat: on a shared machine the controller can be off its
/// core for a second; only a hang guard.
const HEARTBEAT_MS: &str = "5000";

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rtik-streams-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json"))
        .expect("JSON")
}

/// A controller of this test on `model` (None: the seed arm).
fn controller(name: &str, model: Option<(&str, &str)>) -> Controller {
    let mut args = vec!["--cpu", "1", "--duration", "600"];
    if let Some((path, tip)) = model {
        args.extend(["--model", path, "--tip-link", tip]);
    }
    Controller::start(name, &args)
}

/// Runs `rtik-client <scenario> --instance <name> --out <dir> <extra>`;
/// its output and summary.
fn client(scenario: &str, name: &str, label: &str, extra: &[&str]) -> (Finished, Value) {
    let dir = out_dir(label);
    let mut args = vec![
        scenario,
        "--instance",
        name,
        "--heartbeat-ms",
        HEARTBEAT_MS,
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = rtik_tests::run("rtik-client", &args);
    assert!(
        dir.join("summary.json").exists(),
        "`rtik-client {}` wrote no summary (exit {:?}):\n{}\n{}",
        args.join(" "),
        o.code,
        o.stdout,
        o.stderr
    );
    let s = summary(&dir);
    (o, s)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn u(v: &Value) -> u64 {
    v.as_u64()
        .unwrap_or_else(|| panic!("not an unsigned integer: {v}"))
}

/// What a passing twist or jog must show: the verdict, the velocity error's
/// median within the tolerance over most of the stream, nothing slowed
/// (the default motions keep away from limits and singular postures), the
/// stop within its bound and after the timeout, every command within the
/// four limits.
fn assert_stream_passed(label: &str, o: &Finished, s: &Value) {
    let v = &s["values"];
    assert_eq!(o.code, Some(0), "{label}:\n{}\n{}", o.stdout, o.stderr);
    assert_eq!(s["verdict"], "pass", "{label}: {s}");
    let e = &v["velocity_error"];
    let tolerance = f(&e["tolerance"]);
    assert_eq!(tolerance, 0.05, "{label}: the default tolerance");
    assert!(f(&e["all"]["p50"]) <= tolerance, "{label}: {e}");
    // Most of the stream's commands are judged: all but the ramp-up (tens
    // to a few hundred ms of a 2 s stream) and the stop.
    assert!(
        2 * u(&e["all"]["n"]) >= u(&v["commands"]),
        "{label}: {e}, {} commands",
        v["commands"]
    );
    // Nothing slowed but, on this shared machine, a stream that stopped
    // mid-way because the client's samples stalled past the timeout (the
    // controller then counts more than the one timeout of the stream's end).
    let slowed = e["slowed"].as_object().unwrap();
    let mid_way = slowed.get("timeout").map_or(0, u);
    assert!(
        slowed.keys().all(|k| k == "timeout"),
        "{label}: slowed: {e}"
    );
    assert!(
        mid_way == 0 || u(&v["stream_timeouts"]) >= 2,
        "{label}: {e}, {} stream timeouts",
        v["stream_timeouts"]
    );
    let stop = &v["stop"];
    let rest = u(&stop["rest_after_ns"]);
    let timeout = u(&v["timeout_ns"]);
    assert_eq!(timeout, 100_000_000, "{label}");
    assert!(rest <= u(&stop["bound_ns"]), "{label}: {stop}");
    // The ramp to rest begins when the timeout has passed (on the
    // controller's deadlines, which run ahead of the trajectory clock by
    // any deadline an overrun skipped: not before it, but maybe fewer
    // trajectory periods after), and the arm is at rest only after braking.
    let ramping = u(&stop["timeout_after_ns"]);
    assert!(
        ramping > 0 && ramping <= timeout + 5_000_000 && ramping < rest,
        "{label}: {stop}"
    );
    assert_eq!(stop["stayed_at_rest"], true, "{label}: {stop}");
    // The bound is the timeout plus a braking time from a real velocity.
    assert!(u(&stop["stopping_ns"]) > 0, "{label}: {stop}");
    assert!(
        stop["peak_velocity"]
            .as_array()
            .unwrap()
            .iter()
            .any(|p| f(p) > 0.0),
        "{label}: {stop}"
    );
    assert_eq!(v["limit_violations"], 0, "{label}");
    let checks = &v["limit_checks"];
    assert_eq!(checks["acceleration_and_jerk_checked"], true, "{label}");
    assert!(
        u(&checks["commands"]) >= u(&v["commands"]),
        "{label}: {checks}"
    );
    assert_eq!(v["missed_ticks"], 0, "{label}");
    assert_eq!(v["non_finite"], 0, "{label}");
    assert!(u(&v["samples_sent"]) > 0, "{label}");
    // The controller counted the stream's end (more when the client's
    // sends stalled past the timeout on this shared machine).
    assert!(u(&v["stream_timeouts"]) >= 1, "{label}");
}

/// The twist asked and the one the defaults give: 0.1 x the length scale
/// (half the reach) per second along the base x axis.
fn assert_default_twist(s: &Value, reach: f64) {
    let t = s["values"]["twist"].as_array().unwrap();
    assert!((f(&t[0]) - 0.05 * reach).abs() <= 1e-12 * reach, "{t:?}");
    assert!(t[1..].iter().all(|x| f(x) == 0.0), "{t:?}");
}

#[test]
fn a_twist_moves_the_tip_as_asked_and_stops_within_the_limits_on_the_seed_arm() {
    let _turn = rtik_tests::serial();
    let name = instance("s-twist-seed");
    let _c = controller(&name, None);
    let (o, s) = client("twist", &name, "twist-seed", &[]);
    assert_stream_passed("seed twist", &o, &s);
    assert_default_twist(&s, 56.0);
    assert_eq!(s["values"]["task"], "position");
    assert_eq!(s["values"]["frame"], "base");
    // The same twist in the tool frame (turning with the tip).
    let (o, s) = client("twist", &name, "twist-seed-tool", &["--frame", "tool"]);
    assert_stream_passed("seed twist, tool frame", &o, &s);
    assert_eq!(s["values"]["frame"], "tool");
}

#[test]
fn a_twist_moves_the_tip_as_asked_and_stops_within_the_limits_on_the_panda() {
    let _turn = rtik_tests::serial();
    let name = instance("s-twist-panda");
    let _c = controller(&name, Some(PANDA));
    let (o, s) = client("twist", &name, "twist-panda", &[]);
    assert_stream_passed("panda twist", &o, &s);
    // In metres: 0.1 x half the Panda's reach bound per second, well under
    // the seed arm's 2.8 units/s.
    let vx = f(&s["values"]["twist"][0]);
    assert!(vx > 0.01 && vx < 0.2, "{vx}");
}

#[test]
fn a_jog_moves_the_joint_as_asked_and_stops_within_the_limits_on_the_seed_arm() {
    let _turn = rtik_tests::serial();
    let name = instance("s-jog-seed");
    let _c = controller(&name, None);
    let (o, s) = client("jog", &name, "jog-seed", &[]);
    assert_stream_passed("seed jog", &o, &s);
    // 20% of the 180 deg/s default limit on joint 0, toward its farther
    // limit (both equally far from 0: upward); the others still.
    let jog = s["values"]["jog"].as_array().unwrap();
    assert_eq!(jog.len(), 8);
    assert!(
        (f(&jog[0]) - 0.2 * std::f64::consts::PI).abs() < 1e-12,
        "{jog:?}"
    );
    assert!(jog[1..].iter().all(|x| f(x) == 0.0), "{jog:?}");
    // Joint 0 reached the jog; the rest did not move.
    let peak = s["values"]["stop"]["peak_velocity"].as_array().unwrap();
    assert!(f(&peak[0]) >= 0.95 * f(&jog[0]), "{peak:?}");
    assert!(peak[1..].iter().all(|x| f(x) == 0.0), "{peak:?}");
}

#[test]
fn a_jog_moves_the_joints_as_asked_and_stops_within_the_limits_on_the_panda() {
    let _turn = rtik_tests::serial();
    let name = instance("s-jog-panda");
    let _c = controller(&name, Some(PANDA));
    let (o, s) = client("jog", &name, "jog-panda", &[]);
    assert_stream_passed("panda jog", &o, &s);
    // The Panda's own joint 0 limit: 2.175 rad/s (from the URDF).
    let jog = s["values"]["jog"].as_array().unwrap();
    assert_eq!(jog.len(), 7);
    assert!((f(&jog[0]).abs() - 0.2 * 2.175).abs() < 1e-9, "{jog:?}");
    // Two joints at once, given velocity by velocity.
    let (o, s) = client(
        "jog",
        &name,
        "jog-panda-two",
        &["--velocities", "0.3,0,0,-0.3,0,0,0"],
    );
    assert_stream_passed("panda jog of two joints", &o, &s);
    // Both reached their jog (the output's chase overshoots it a little on
    // the way: not bounded here, the judged median is), the others still.
    let peak = s["values"]["stop"]["peak_velocity"].as_array().unwrap();
    assert!(
        f(&peak[0]) >= 0.95 * 0.3 && f(&peak[3]) >= 0.95 * 0.3,
        "{peak:?}"
    );
    assert!(
        [1, 2, 4, 5, 6].iter().all(|&i| f(&peak[i]) == 0.0),
        "{peak:?}"
    );
}

#[test]
fn a_jog_of_the_wrong_length_cannot_run() {
    let _turn = rtik_tests::serial();
    let name = instance("s-jog-usage");
    let _c = controller(&name, None);
    let dir = out_dir("jog-usage");
    let o = rtik_tests::run(
        "rtik-client",
        &[
            "jog",
            "--instance",
            &name,
            "--velocities",
            "0.1,0.2",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    assert_eq!(o.code, Some(2), "{}\n{}", o.stdout, o.stderr);
    assert!(o.stderr.contains("8 joints"), "{}", o.stderr);
}

/// One of `faults`' checks by name.
fn check<'a>(s: &'a Value, case: &str) -> &'a Value {
    s["values"]["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["case"] == case)
        .unwrap_or_else(|| panic!("no check `{case}`: {s}"))
}

#[test]
fn faults_of_the_command_kinds_are_rejected_clamped_or_braked_within_the_limits() {
    let _turn = rtik_tests::serial();
    let name = instance("s-faults");
    let _c = controller(&name, None);
    let (o, s) = client("faults", &name, "faults", &[]);
    assert_eq!(o.code, Some(0), "{}\n{}", o.stdout, o.stderr);
    assert_eq!(s["verdict"], "pass", "{s}");
    let v = &s["values"];
    // Rejections, each with its reason.
    for (case, reason) in [
        ("twist with NaN", "non_finite"),
        ("override above 1", "bad_override"),
        ("override below 0", "bad_override"),
    ] {
        let c = check(&s, case);
        assert_eq!(c["got"], reason, "{c}");
        assert_eq!(c["ok"], true, "{c}");
    }
    // A jog at 3x the limit: taken, scaled to the limit, never beyond.
    assert_eq!(check(&s, "jog above the velocity limit")["ok"], true);
    let j = &v["jog_above_limit"];
    let limit = f(&j["velocity_limit"]);
    assert!((f(&j["jog"]).abs() / limit - 3.0).abs() < 1e-12, "{j}");
    assert_eq!(j["rejected"], 0, "{j}");
    assert!(f(&j["peak_velocity"]) <= limit * (1.0 + 1e-9), "{j}");
    assert!(f(&j["peak_velocity"]) >= 0.9 * limit, "{j}");
    assert!(
        u(&j["slowing_limit"]) > 0 && u(&j["slowing_other"]) == 0,
        "{j}"
    );
    assert_eq!(j["limit_violations"], 0, "{j}");
    assert!(
        u(&j["stop"]["rest_after_ns"]) <= u(&j["stop"]["bound_ns"]),
        "{j}"
    );
    // The override: 0.002 per command at most (2/s at 1 kHz), there and back.
    assert_eq!(check(&s, "override inside 0..1")["ok"], true);
    let ov = &v["override"];
    assert!((f(&ov["step_bound"]) - 0.002).abs() < 1e-15, "{ov}");
    let legs = ov["legs"].as_array().unwrap();
    assert_eq!(legs.len(), 2);
    for (leg, to) in legs.iter().zip([0.5, 1.0]) {
        assert_eq!(f(&leg["to"]), to, "{leg}");
        assert_eq!(leg["reached"], true, "{leg}");
        assert!(f(&leg["largest_change"]) <= 0.002 * (1.0 + 1e-9), "{leg}");
        assert!(f(&leg["largest_change"]) > 0.0, "{leg}");
        assert_eq!(leg["changes_away"], 0, "{leg}");
        // 0.5 of change at 0.002 a command: no fewer than 250 commands.
        assert!(u(&leg["commands"]) >= 250, "{leg}");
        assert_eq!(f(&leg["status_override"]), to, "{leg}");
        assert_eq!(f(&leg["status_requested"]), to, "{leg}");
    }
    // A motion while halted.
    assert_eq!(check(&s, "motion while halted")["ok"], true);
    let h = &v["motion_while_halted"];
    assert_eq!(h["reason"], "halted", "{h}");
    assert_eq!(h["stayed_halted"], true, "{h}");
    assert_eq!(h["halts_counted"], 1, "{h}");
    // A halt during a fast motion.
    assert_eq!(check(&s, "halt during a fast motion")["ok"], true);
    let h = &v["halt"];
    assert!(f(&h["speed_at_halt"]) >= 0.9, "{h}");
    assert_eq!(h["states_in_order"], true, "{h}");
    assert!(u(&h["halting_commands"]) > 0, "{h}");
    assert_eq!(h["slowing_halt"], true, "{h}");
    assert!(u(&h["rest_after_ns"]) <= u(&h["bound_ns"]), "{h}");
    // Braking from ~0.9 x 180 deg/s at 600 deg/s^2 takes a few hundred ms.
    assert!(u(&h["stopping_ns"]) > 100_000_000, "{h}");
    assert_eq!(h["limit_violations"], 0, "{h}");
    assert_eq!(h["resumed_converged"], true, "{h}");
    assert!(f(&h["final_joint_error"]) <= 1e-9, "{h}");
    assert_eq!(h["halts_counted"], 1, "{h}");
    // Every command of these checks within the four limits.
    assert_eq!(v["limit_violations"], 0);
    assert_eq!(v["limit_checks"]["acceleration_and_jerk_checked"], true);
    assert!(u(&v["limit_checks"]["commands"]) > 1000);
}
