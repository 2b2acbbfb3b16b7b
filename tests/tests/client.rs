//! rtik-client scenarios against a real controller process over iceoryx2,
//! on the seed arm: table1, latency, random, faults, track, soak and
//! monitor, each run to its verdict and its report read back. The client
//! among other processes is in `client_processes.rs`, the other arms in
//! `client_arms.rs`. The client library meets a controller waiting for its
//! driver here too.

use rtik_tests::scenario::{
    assert_limits_kept, assert_passed, assert_passed_or_stalled, client, out_dir, summary,
};
use rtik_tests::{instance, Controller};

#[test]
fn table1_over_ipc_passes_and_writes_its_report() {
    let _turn = rtik_tests::serial();
    let name = instance("c-table1");
    let _c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "home", "--duration", "300"],
    );
    let dir = out_dir("table1");
    let o = client(&[
        "table1",
        "--instance",
        &name,
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_passed(&o);
    let s = summary(&dir);
    assert_eq!(s["scenario"], "table1");
    assert_eq!(s["verdict"], "pass");
    let runs = s["values"]["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 13);
    assert_eq!(runs[7]["state"], "unreachable");
    assert_eq!(runs[8]["state"], "converged");
    assert_eq!(s["histograms"]["settle_time"]["count"], 13);
    assert!(dir.join("settle_time.hgrm").exists());
    let svg = std::fs::read_to_string(dir.join("arm_poses.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.matches("run ").count() >= 13);
    // At least a tick per run, every one within the limits.
    assert!(assert_limits_kept(&s) >= 13);
}

#[test]
fn latency_reports_ipc_reaction_settle_and_its_own_baseline() {
    let _turn = rtik_tests::serial();
    let name = instance("c-latency");
    let _c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "300"],
    );
    let dir = out_dir("latency");
    let o = client(&[
        "latency",
        "--instance",
        &name,
        "--duration",
        "2",
        "--out",
        dir.to_str().unwrap(),
        "--json",
    ]);
    assert_passed(&o);
    let s = summary(&dir);
    assert_eq!(s["verdict"], "pass");
    for h in [
        "ipc_latency",
        "baseline_pingpong",
        "reaction_latency",
        "settle_time",
    ] {
        assert!(s["histograms"][h]["count"].as_u64().unwrap() > 0, "{h}");
        assert!(dir.join(format!("{h}.hgrm")).exists(), "{h}.hgrm");
    }
    assert_eq!(s["values"]["missed_ticks"], 0);
    // Every command received was checked.
    assert_eq!(
        assert_limits_kept(&s),
        s["values"]["commands"].as_u64().unwrap()
    );
    assert!(std::fs::read_to_string(dir.join("latency.svg"))
        .unwrap()
        .contains("<polyline"));
    // The ratio reported is the ratio of the two histograms' medians.
    let h = &s["histograms"];
    let ratio =
        h["ipc_latency"]["p50"].as_f64().unwrap() / h["baseline_pingpong"]["p50"].as_f64().unwrap();
    let reported = s["values"]["ipc_over_baseline_p50"].as_f64().unwrap();
    assert!(
        (reported - ratio).abs() <= 1e-9 * ratio,
        "{reported} vs {ratio}"
    );
    // --json printed the same summary
    assert!(o.stdout.contains("\"schema\": \"rtik-client-summary/2\""));
}

#[test]
fn random_reachable_targets_all_converge() {
    let _turn = rtik_tests::serial();
    let name = instance("c-random");
    // A dry run at 10x the joint limits: at the limits themselves a random
    // target takes seconds (docs/measurements.md), 20 of them past the
    // client's one-minute hang guard.
    let _c = Controller::start(
        &name,
        &[
            "--cpu",
            "1",
            "--start",
            "ready",
            "--velocity-scale",
            "10",
            "--duration",
            "300",
        ],
    );
    let dir = out_dir("random");
    let o = client(&[
        "random",
        "--instance",
        &name,
        "--n",
        "20",
        "--seed",
        "3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_passed(&o);
    let s = summary(&dir);
    assert_eq!(s["values"]["success_rate"], 1.0);
    assert_eq!(s["histograms"]["settle_time"]["count"], 20);
    assert!(dir.join("settle_time.svg").exists());
    assert_limits_kept(&s);
}

#[test]
fn faults_get_their_rejections_while_commands_go_on() {
    let _turn = rtik_tests::serial();
    let name = instance("c-faults");
    let _c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "300"],
    );
    let dir = out_dir("faults");
    let o = client(&[
        "faults",
        "--instance",
        &name,
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.code, Some(0), "{}\n{}", o.stdout, o.stderr);
    let s = summary(&dir);
    let checks = s["values"]["checks"].as_array().unwrap();
    // Ten bad goals, a NaN twist and two overrides outside 0..1, then the
    // four checks of the command kinds (tests/tests/streams.rs looks at
    // those closer).
    assert_eq!(checks.len(), 17);
    assert!(checks.iter().all(|c| c["ok"] == true), "{checks:?}");
    assert!(s["values"]["burst_superseded"].as_u64().unwrap() >= 1);
}

#[test]
fn a_streamed_trajectory_is_tracked_within_bounds_for_every_shape() {
    let _turn = rtik_tests::serial();
    let name = instance("c-track");
    let _c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "300"],
    );
    for shape in ["circle", "line", "figure8"] {
        let dir = out_dir(&format!("track-{shape}"));
        let o = client(&[
            "track",
            "--instance",
            &name,
            "--shape",
            shape,
            "--duration",
            "1.5",
            "--out",
            dir.to_str().unwrap(),
        ]);
        let s = summary(&dir);
        assert_passed_or_stalled(&o, &s);
        let v = &s["values"];
        for h in ["tracking_error", "error_to_newest_sample"] {
            assert_eq!(s["histograms"][h]["unit"], "1e-9 length units", "{h}");
            assert!(s["histograms"][h]["count"].as_u64().unwrap() > 100, "{h}");
        }
        // The judged error is the tip's distance to the continuous
        // reference, one per command of the stream; on the seed arm its
        // bound is 1 unit.
        assert_eq!(v["max_error"], 1.0);
        let e = &v["tracking_error"];
        let (all, undisturbed) = (&e["all"], &e["undisturbed"]);
        let n = all["n"].as_u64().unwrap();
        assert_eq!(s["histograms"]["tracking_error"]["count"], n);
        let judged = undisturbed["n"].as_u64().unwrap();
        if judged >= 100 && 2 * judged >= n {
            assert!(
                undisturbed["p99"].as_f64().unwrap() <= 1.0,
                "{shape}: tracking error p99 above the bound: {s}"
            );
        }
        // Beside it, the same with the best-fitting constant lag removed
        // (over the same commands), and the old error to the newest sample.
        assert_eq!(v["lag_compensated_error"]["all"]["n"], n);
        let lag = v["lag_ms"].as_f64().unwrap();
        assert!((0.0..=1000.0).contains(&lag), "{lag}");
        assert!(v["error_to_newest_sample"]["all"]["n"].as_u64().unwrap() > 100);
        // Every command, the approach to the shape's start included, within
        // the four limits.
        assert!(assert_limits_kept(&s) > n);
        // 180 deg/s at 1 kHz: the controller's default joint velocity limit
        assert!(
            v["max_joint_step_rad"].as_f64().unwrap()
                <= std::f64::consts::PI / 1000.0 * (1.0 + 1e-9)
        );
        let svg = std::fs::read_to_string(dir.join("tracking_error.svg")).unwrap();
        assert!(svg.contains("continuous reference") && svg.contains(">bound 1.000<"));
        // Each joint's motion against its two limits, one panel per joint
        // of the seed arm's 8.
        for plot in [
            "joint_position",
            "joint_velocity",
            "joint_acceleration",
            "joint_jerk",
        ] {
            let svg = std::fs::read_to_string(dir.join(format!("{plot}.svg")))
                .unwrap_or_else(|e| panic!("{plot}.svg: {e}"));
            assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
            assert!(svg.matches("<polyline").count() >= 8, "{plot}");
            assert_eq!(svg.matches(">limit ").count(), 16, "{plot}");
            assert!(!svg.contains("NaN") && !svg.contains("inf"), "{plot}");
        }
    }
    let o = client(&["track", "--instance", &name, "--shape", "spiral"]);
    assert_eq!(o.code, Some(2));
}

#[test]
fn a_short_soak_passes_and_writes_an_interval_log() {
    let _turn = rtik_tests::serial();
    let name = instance("c-soak");
    let _c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "300"],
    );
    let dir = out_dir("soak");
    // Overruns depend on this shared machine; the bound here only keeps the
    // verdict about correctness (ticks, NaN, limits, memory, allocations).
    let o = client(&[
        "soak",
        "--instance",
        &name,
        "--duration",
        "4",
        "--max-overrun-fraction",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_passed(&o);
    let s = summary(&dir);
    assert_eq!(s["values"]["missed_ticks"], 0);
    assert_eq!(s["values"]["limit_violations"], 0);
    assert_eq!(s["values"]["limits_checked"], true);
    assert_eq!(s["values"]["loop_allocations"], 0);
    assert!(!s["values"]["rss_kib"].as_array().unwrap().is_empty());
    let hlog = std::fs::read_to_string(dir.join("ipc_latency.hlog")).unwrap();
    assert!(hlog.contains("\"StartTimestamp\""));
    assert!(
        hlog.lines()
            .filter(|l| !l.starts_with('#') && l.contains(",HIST"))
            .count()
            >= 3,
        "{hlog}"
    );
}

#[test]
fn monitor_shows_the_status_live() {
    let _turn = rtik_tests::serial();
    let name = instance("c-monitor");
    let _c = Controller::start(&name, &["--cpu", "1", "--duration", "300"]);
    let o = client(&["monitor", "--instance", &name, "--duration", "1"]);
    assert_eq!(o.code, Some(0));
    let text = &o.stdout;
    assert!(
        text.contains("rtik monitor: instance")
            && text.contains("state holding")
            && text.contains("lateness"),
        "{text}"
    );
}

#[test]
fn a_client_connects_to_a_controller_waiting_for_its_driver_and_hears_it_alive() {
    use rtik_client::{ClientError, Connection};
    use rtik_shared_types::{ControllerState, RejectReason};
    use std::time::{Duration, Instant};
    // Under feedback `state` and no driver, no command ever goes out: the
    // client connects on the Status, which says `waiting`.
    for clock in ["own", "robot"] {
        let _turn = rtik_tests::serial();
        let name = instance(&format!("wait-{clock}"));
        let _c = Controller::start(
            &name,
            &["--feedback", "state", "--clock", clock, "--duration", "600"],
        );
        let heartbeat = Duration::from_millis(500);
        let mut conn = {
            let t0 = Instant::now();
            loop {
                match Connection::open(&name, heartbeat) {
                    Ok(conn) => break conn,
                    Err(ClientError::Wait(rtik_shared_types::WaitError::NoController {
                        ..
                    })) if t0.elapsed() < rtik_tests::PATIENCE => continue,
                    Err(e) => panic!("clock {clock}: {e}"),
                }
            }
        };
        let st = conn.poll_status().expect("connected on a Status");
        assert_eq!(st.state, ControllerState::Waiting as u32, "clock {clock}");
        // Three heartbeats without a command: still heard (its Status).
        let t0 = Instant::now();
        while t0.elapsed() < 3 * heartbeat {
            match conn.poll_command() {
                Ok(None) => std::thread::sleep(Duration::from_millis(5)),
                other => panic!("clock {clock}: {other:?}"),
            }
        }
        // A motion now is refused, and the Status says why.
        let seq = conn.send_position([20.0, 20.0, 20.0]).unwrap();
        let t0 = Instant::now();
        let refused = loop {
            let st = conn.poll_status().unwrap();
            if st.rejected_sequence == seq {
                break st;
            }
            assert!(t0.elapsed() < rtik_tests::PATIENCE, "clock {clock}: {st:?}");
            std::thread::sleep(Duration::from_millis(5));
        };
        assert_eq!(
            refused.last_reject_reason,
            RejectReason::NoState as u32,
            "clock {clock}"
        );
    }
}
