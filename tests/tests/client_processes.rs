//! rtik-client among other processes, real ones over iceoryx2: a demo
//! that starts its controller, runs and stops it (and takes it along when
//! killed), a controller that dies or that the machine stops mid-run, and a
//! service of another payload type in the way.

use rtik_tests::scenario::{
    assert_limits_kept, assert_passed_or_stalled, client, out_dir, summary,
};
use rtik_tests::{instance, Controller, Proc};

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
    let venv = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../sim/.venv/bin/python");
    let had_venv = venv.exists();
    let o = rtik_tests::Proc::start(
        "rtik-client",
        &["demo", "--instance", &name, "--out", dir.to_str().unwrap()],
    )
    .finish_within(std::time::Duration::from_secs(120));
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
    // The robot part runs (both clock modes, no watchdog fault): the demo
    // made the simulator's venv if it was missing (this machine has
    // python3 and PyPI, as CI's), and said so with its time.
    if !had_venv {
        assert!(
            o.stdout.contains("making it with bash")
                && o.stdout.contains("robot: made the simulator's venv in"),
            "{}",
            o.stdout
        );
    }
    assert!(venv.exists(), "{}", o.stdout);
    let robot = summary(&dir.join("robot"));
    // A fault the machine caused ends that clock's run early and makes it
    // inconclusive (its evidence is in the reasons): then there are no
    // run figures to hold to the bounds.
    if robot["verdict"] != "inconclusive" {
        for clock in ["own", "robot"] {
            let run = &robot["values"][format!("run_{clock}")];
            assert!(run["joint_states"].as_u64().unwrap_or(0) > 1000, "{robot}");
            assert_eq!(run["faults"], 0, "{robot}");
        }
    }
}

/// Where the simulator's venv cannot be made (here: no such Python), the
/// demo runs its other parts and skips the robot, with the set-up script's
/// reason and what to do; it does not fail for it.
#[test]
fn a_demo_that_cannot_make_the_simulators_venv_skips_the_robot_saying_why() {
    let _turn = rtik_tests::serial();
    let real = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../sim");
    let sim = out_dir("demo-nopython-sim");
    std::fs::create_dir_all(&sim).unwrap();
    for f in ["setup.sh", "requirements.txt"] {
        std::fs::copy(real.join(f), sim.join(f)).unwrap();
    }
    std::fs::write(sim.join("rtik_sim.py"), "").unwrap();
    let name = instance("c-demo-nopy");
    let dir = out_dir("demo-nopython");
    let o = rtik_tests::Proc::start_with(
        rtik_tests::binary("rtik-client"),
        &[
            "demo",
            "--instance",
            &name,
            "--sim-dir",
            sim.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ],
        &[("PYTHON", "/nonexistent/python3")],
        None,
    )
    .finish();
    let s = summary(&dir);
    assert_passed_or_stalled(&o, &s);
    let reason = "no '/nonexistent/python3' on PATH: install Python 3.10 or newer";
    assert!(o.stdout.contains("making it with bash"), "{}", o.stdout);
    assert!(
        o.stdout.contains("robot: skipped: ")
            && o.stdout.contains(reason)
            && o.stdout.contains("then run bash"),
        "{}",
        o.stdout
    );
    assert!(
        s["values"]["robot_skipped"]
            .as_str()
            .unwrap()
            .contains(reason),
        "{s}"
    );
    assert!(!dir.join("robot").exists() && !sim.join(".venv").exists());
    assert_eq!(summary(&dir.join("table1"))["verdict"], "pass");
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
fn a_demo_whose_controller_cannot_start_says_why() {
    let name = instance("demo-nostart");
    let dir = out_dir("demo-nostart");
    let o = client(&[
        "demo",
        "--instance",
        &name,
        "--controller-cpu",
        "4095",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.code, Some(2), "{}\n{}", o.stdout, o.stderr);
    assert!(
        o.stderr
            .contains("the controller this demo started exited (code 2) before it served")
            && o.stderr.contains("cpu = 4095"),
        "{}",
        o.stderr
    );
}
