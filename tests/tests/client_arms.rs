//! rtik-client scenarios on the other shipped arms (the Panda, the UR5e,
//! the iiwa14) and the seed arm, against a real controller process over
//! iceoryx2: the scenarios take the model from the controller.

use rtik_tests::scenario::{assert_passed, assert_passed_or_stalled, client, out_dir, summary};
use rtik_tests::{instance, Controller};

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
