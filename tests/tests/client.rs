//! rtik-client scenarios against a real controller process over iceoryx2.

use std::path::PathBuf;

use rtik_tests::{instance, Controller, Finished, Proc};

/// Runs `rtik-client <args>` to its end (hang-guarded).
fn client(args: &[&str]) -> Finished {
    rtik_tests::run("rtik-client", args)
}

/// Exit 0, or fail showing what the client printed.
fn assert_passed(o: &Finished) {
    assert_eq!(o.code, Some(0), "{}\n{}", o.stdout, o.stderr);
}

/// Passed, or inconclusive for the machine's sake (exit 3, with its
/// reasons): never failed.
fn assert_passed_or_stalled(o: &Finished, s: &serde_json::Value) {
    match o.code {
        Some(0) => assert_eq!(s["verdict"], "pass", "{s}"),
        Some(3) => {
            assert_eq!(s["verdict"], "inconclusive", "{s}");
            assert!(
                !s["inconclusive"].as_array().unwrap().is_empty(),
                "an inconclusive verdict says why: {s}"
            );
            println!("inconclusive on this machine: {}", s["inconclusive"]);
        }
        _ => panic!("{}\n{}", o.stdout, o.stderr),
    }
}

/// Every command the scenario saw was checked against the four limits the
/// controller announced (it is jerk limited) and none broke one; returns
/// how many were checked.
fn assert_limits_kept(s: &serde_json::Value) -> u64 {
    let v = &s["values"];
    assert_eq!(v["limit_violations"], 0, "{s}");
    let checks = &v["limit_checks"];
    for kind in ["position", "velocity", "acceleration", "jerk"] {
        assert_eq!(checks[kind], 0, "{kind}: {s}");
    }
    assert_eq!(checks["acceleration_and_jerk_checked"], true, "{s}");
    let commands = checks["commands"].as_u64().unwrap();
    assert!(commands > 0, "{s}");
    commands
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rtik-client-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json"))
        .expect("JSON")
}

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
fn a_controller_that_dies_mid_run_ends_the_run_with_a_clear_error_not_a_hang() {
    let _turn = rtik_tests::serial();
    let name = instance("c-gone");
    let c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "300"],
    );
    let dir = out_dir("gone");
    let run = Proc::start(
        "rtik-client",
        &[
            "latency",
            "--instance",
            &name,
            "--duration",
            "60",
            "--heartbeat-ms",
            "500",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    std::thread::sleep(std::time::Duration::from_secs(3));
    c.signal(libc::SIGKILL);
    let out = run.finish();
    assert_eq!(out.code, Some(2));
    assert!(out.stderr.contains("went silent"), "{}", out.stderr);
}

#[test]
fn demo_starts_a_controller_runs_and_stops_it() {
    let _turn = rtik_tests::serial();
    let name = instance("c-demo");
    let dir = out_dir("demo");
    let o = client(&["demo", "--instance", &name, "--out", dir.to_str().unwrap()]);
    assert_passed_or_stalled(&o, &summary(&dir));
    assert!(o.stdout.contains("starting"), "{}", o.stdout);
    assert_eq!(summary(&dir.join("table1"))["verdict"], "pass");
    assert_eq!(summary(&dir.join("latency"))["verdict"], "pass");
    assert_ne!(summary(&dir.join("track"))["verdict"], "fail");
    // Each part checked its commands against the limits; the demo sums them.
    let demo = summary(&dir);
    let mut parts = 0;
    for part in ["table1", "latency", "track"] {
        let commands = assert_limits_kept(&summary(&dir.join(part)));
        assert_eq!(
            demo["values"]["limit_checks"][part]["commands"], commands,
            "{demo}"
        );
        parts += commands;
    }
    assert_eq!(demo["values"]["limit_violations"], 0, "{demo}");
    assert!(parts > 0);
    for plot in [
        "tracking_error",
        "joint_position",
        "joint_velocity",
        "joint_acceleration",
        "joint_jerk",
    ] {
        assert!(
            dir.join("track").join(format!("{plot}.svg")).exists(),
            "{plot}"
        );
    }
    let log = std::fs::read_to_string(dir.join("controller.log")).unwrap();
    assert!(
        log.contains("stopped after"),
        "the demo's controller was stopped cleanly:\n{log}"
    );
    // The robot part runs when the simulator's venv is there (both clock
    // modes, no watchdog fault), and says it was skipped and how to enable
    // it when not.
    let venv = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../sim/.venv/bin/python");
    if venv.exists() {
        let robot = summary(&dir.join("robot"));
        for clock in ["own", "robot"] {
            let run = &robot["values"][format!("run_{clock}")];
            assert!(run["joint_states"].as_u64().unwrap() > 1000, "{robot}");
            assert_eq!(run["faults"], 0, "{robot}");
        }
    } else {
        assert!(
            o.stdout.contains("robot: skipped") && o.stdout.contains("bash sim/setup.sh"),
            "{}",
            o.stdout
        );
    }
}

/// The processes whose command line is `rtik-controller run --instance
/// <name> ...` (from /proc).
fn controllers_of(name: &str) -> Vec<i32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmd
            .split(|&b| b == 0)
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        let zombie = std::fs::read_to_string(format!("/proc/{pid}/stat"))
            .map(|st| st.split(") ").nth(1).is_some_and(|r| r.starts_with('Z')))
            .unwrap_or(true);
        if !zombie
            && args.first().is_some_and(|a| a.ends_with("rtik-controller"))
            && args
                .windows(2)
                .any(|w| w[0] == "--instance" && w[1] == name)
        {
            out.push(pid);
        }
    }
    out
}

/// A demo killed outright (SIGKILL: no chance to clean up) takes the
/// controller it started with it: the controller gets SIGTERM when its
/// parent dies and exits, instead of running on, unowned.
#[test]
fn a_killed_demo_takes_its_controller_with_it() {
    let _turn = rtik_tests::serial();
    let name = instance("c-demo-kill");
    let dir = out_dir("demo-kill");
    let mut demo = rtik_tests::Proc::start(
        "rtik-client",
        &["demo", "--instance", &name, "--out", dir.to_str().unwrap()],
    );
    let t0 = std::time::Instant::now();
    let pid = loop {
        if let Some(&pid) = controllers_of(&name).first() {
            break pid;
        }
        assert!(
            demo.is_running(),
            "the demo ended before starting a controller"
        );
        assert!(t0.elapsed() < rtik_tests::PATIENCE, "no controller started");
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    demo.signal(libc::SIGKILL);
    let _ = demo.wait_within(std::time::Duration::ZERO);
    let t0 = std::time::Instant::now();
    while !controllers_of(&name).is_empty() {
        assert!(
            t0.elapsed() < rtik_tests::PATIENCE,
            "the killed demo's controller {pid} still runs"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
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
fn a_service_of_another_payload_type_is_refused_with_a_clear_error() {
    let _turn = rtik_tests::serial();
    use iceoryx2::prelude::*;
    let name = instance("c-mismatch");
    let node = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap();
    let service_name: ServiceName = format!("{name}/target").as_str().try_into().unwrap();
    let _foreign = node
        .service_builder(&service_name)
        .publish_subscribe::<u64>()
        .open_or_create()
        .unwrap();
    let o = client(&["table1", "--instance", &name, "--heartbeat-ms", "300"]);
    assert_eq!(o.code, Some(2));
    let e = &o.stderr;
    assert!(
        e.contains(&format!("{name}/target")) && e.contains("another payload type"),
        "{e}"
    );
}

#[test]
fn a_controller_the_machine_stops_is_not_blamed_for_the_tracking_error() {
    let _turn = rtik_tests::serial();
    let name = instance("c-stopped");
    let c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "300"],
    );
    // Warm: the arm on the path.
    let dir = out_dir("stopped-warm");
    let o = client(&[
        "track",
        "--instance",
        &name,
        "--duration",
        "0.5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_ne!(o.code, Some(1), "{}\n{}", o.stdout, o.stderr);
    // The "machine" takes the controller's core: SIGSTOP for 60 ms every
    // 100 ms while a circle streams, as a hypervisor stall would.
    let stopper = {
        let pid = c.pid();
        std::thread::spawn(move || {
            for _ in 0..30 {
                std::thread::sleep(std::time::Duration::from_millis(40));
                // SAFETY: kill(2) on our own child's pid.
                unsafe { libc::kill(pid, libc::SIGSTOP) };
                std::thread::sleep(std::time::Duration::from_millis(60));
                // SAFETY: as above.
                unsafe { libc::kill(pid, libc::SIGCONT) };
            }
        })
    };
    let dir = out_dir("stopped");
    let o = client(&[
        "track",
        "--instance",
        &name,
        "--duration",
        "2.5",
        "--heartbeat-ms",
        "2000",
        "--out",
        dir.to_str().unwrap(),
    ]);
    stopper.join().unwrap();
    let s = summary(&dir);
    // The stalls are seen, the error they cause is above the bound over all
    // commands, and the verdict does not blame the software for it.
    assert!(s["values"]["stalls"].as_u64().unwrap() >= 10, "{s}");
    assert!(
        s["values"]["longest_stall_ms"].as_f64().unwrap() >= 50.0,
        "{s}"
    );
    assert!(
        s["values"]["tracking_error"]["all"]["max"]
            .as_f64()
            .unwrap()
            > 0.8,
        "a 60 ms stop at 20 units/s leaves the arm 1.2 units behind: {s}"
    );
    assert_eq!(
        o.code,
        Some(3),
        "too few undisturbed commands remain: {}\n{}",
        o.stdout,
        o.stderr
    );
    assert_eq!(s["verdict"], "inconclusive");
    assert!(o.stdout.contains("INCONCLUSIVE"), "{}", o.stdout);
    // Stopped or not, every command keeps the limits.
    assert_limits_kept(&s);
}

#[test]
fn scenarios_take_the_model_from_the_controller() {
    let _turn = rtik_tests::serial();
    let panda = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/panda.urdf");
    let name = instance("c-panda");
    let _c = Controller::start(
        &name,
        &[
            "--cpu",
            "1",
            "--model",
            panda,
            "--tip-link",
            "panda_link8",
            "--duration",
            "300",
        ],
    );
    // Random reachable targets from the Panda's own FK and limits: in metres
    // (targets in the seed arm's units, 20-56, never would converge).
    let dir = out_dir("panda-random");
    let o = client(&[
        "random",
        "--instance",
        &name,
        "--n",
        "20",
        "--min-success",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_passed(&o);
    assert_eq!(summary(&dir)["values"]["success_rate"], 1.0, "{}", o.stdout);
    // A soak checks the Panda's joint limits.
    let dir = out_dir("panda-soak");
    let o = client(&[
        "soak",
        "--instance",
        &name,
        "--duration",
        "3",
        "--max-overrun-fraction",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let s = summary(&dir);
    assert_ne!(o.code, Some(1), "{}\n{}", o.stdout, o.stderr);
    assert_eq!(s["values"]["limits_checked"], true);
    assert_eq!(s["values"]["limit_violations"], 0);
    // Table I is the seed arm's experiment: refused with the reason.
    let o = client(&[
        "table1",
        "--instance",
        &name,
        "--out",
        out_dir("panda-t1").to_str().unwrap(),
    ]);
    assert_eq!(o.code, Some(2), "{}", o.stdout);
    assert!(
        o.stderr.contains("seed paper's experiment") && o.stderr.contains("panda"),
        "{}",
        o.stderr
    );
}

/// Issue 10's in-the-loop bar: 200 random reachable poses (FK of
/// configurations uniform within the limits) sent over shared memory to the
/// real controller, one after another, on every shipped arm: all converge.
/// The controller runs a dry run at 10 times the joint limits (velocity,
/// acceleration, jerk: the most it allows) and a tenfold Cartesian speed;
/// each motion, on the straight line time-scaled to those limits, takes
/// about a second, so 20 poses per arm (the pure core drives 200 per arm in
/// `controller/control/tests/real_arms.rs`); the client's verdict checks
/// every command against the announced position, velocity, acceleration
/// and jerk limits, and the loop thread allocates nothing meanwhile.
#[test]
fn random_reachable_poses_converge_through_the_controller_on_every_shipped_arm() {
    let _turn = rtik_tests::serial();
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/");
    for (label, model, tip) in [
        ("seed", None, None),
        ("panda", Some("panda.urdf"), Some("panda_link8")),
        ("ur5e", Some("ur5e.urdf"), Some("tool0")),
        ("iiwa14", Some("iiwa14.urdf"), Some("tool0")),
    ] {
        let name = instance(&format!("poses-{label}"));
        let path = model.map(|m| format!("{models}{m}"));
        let mut args = vec![
            "--cpu",
            "1",
            "--velocity-scale",
            "10",
            "--cartesian-speed",
            "1000",
            "--duration",
            "600",
        ];
        if let (Some(p), Some(t)) = (&path, tip) {
            args.extend(["--model", p.as_str(), "--tip-link", t]);
        }
        let _c = Controller::start(&name, &args);
        let dir = out_dir(&format!("poses-{label}"));
        let o = client(&[
            "random",
            "--instance",
            &name,
            "--task",
            "pose",
            "--n",
            "20",
            "--seed",
            "10",
            "--min-success",
            "1",
            "--out",
            dir.to_str().unwrap(),
        ]);
        let s = summary(&dir);
        assert_eq!(s["values"]["success_rate"], 1.0, "{label}: {}", o.stdout);
        assert_eq!(s["values"]["task"], "pose");
        assert_eq!(s["values"]["limit_violations"], 0, "{label}: {}", o.stdout);
        // Every command: position, velocity, acceleration and jerk.
        let checks = &s["values"]["limit_checks"];
        assert_eq!(checks["acceleration_and_jerk_checked"], true, "{s}");
        assert_passed_or_stalled(&o, &s);
        // The searches and joint moves ran inside the tick: still nothing
        // allocated there.
        let st = rtik_tests::Client::new(&name).status_until("a status", |_| true);
        assert_eq!(
            (st.loop_allocations, st.system_allocations),
            (0, 0),
            "{label}"
        );
        println!("{label}: {}", o.stdout.lines().next().unwrap_or(""));
    }
}
