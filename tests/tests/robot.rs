//! `rtik-client robot` against real processes. What needs no simulator is
//! checked here: a controller without `--feedback state` is refused with
//! the flag named, and a missing venv says to run `bash sim/setup.sh`.
//! The run with the MuJoCo arm needs `sim/.venv`: the test makes it with
//! `sim/setup.sh` when it is missing, so it never passes without checking.

use std::path::{Path, PathBuf};
use std::process::Command;

use rtik_tests::{instance, serial, Controller};

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rtik-robot-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn sim_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../sim")
}

#[test]
fn an_open_loop_controller_is_refused_with_the_flag_named() {
    let _turn = serial();
    let name = instance("rb-open");
    let _c = Controller::start(&name, &["--cpu", "1"]);
    let dir = out_dir("open");
    let o = rtik_tests::run(
        "rtik-client",
        &["robot", "--instance", &name, "--out", dir.to_str().unwrap()],
    );
    assert_eq!(o.code, Some(2), "{}\n{}", o.stdout, o.stderr);
    assert!(
        o.stderr.contains("feedback `none`") && o.stderr.contains("--feedback state"),
        "{}",
        o.stderr
    );
}

#[test]
fn a_missing_venv_says_to_run_the_setup() {
    // A simulator folder without its venv.
    let dir = out_dir("novenv");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("rtik_sim.py"), "").unwrap();
    let o = rtik_tests::run(
        "rtik-client",
        &[
            "robot",
            "--sim",
            "--instance",
            &instance("rb-novenv"),
            "--sim-dir",
            dir.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
        ],
    );
    assert_eq!(o.code, Some(2), "{}\n{}", o.stdout, o.stderr);
    assert!(o.stderr.contains("run bash sim/setup.sh"), "{}", o.stderr);
    // --clock both needs --sim.
    let o = rtik_tests::run("rtik-client", &["robot", "--clock", "both"]);
    assert_eq!(o.code, Some(2));
    assert!(
        o.stderr.contains("--clock both needs --sim"),
        "{}",
        o.stderr
    );
}

#[test]
fn the_circle_through_the_simulated_arm_on_the_robot_clock() {
    let _turn = serial();
    // The simulator's venv, made if missing (pinned packages from PyPI;
    // idempotent), so the check always runs.
    let setup = Command::new("bash")
        .arg(sim_dir().join("setup.sh"))
        .output()
        .expect("run sim/setup.sh");
    assert!(
        setup.status.success(),
        "sim/setup.sh could not make the simulator's venv (it needs python3 with venv, and PyPI): {}{}",
        String::from_utf8_lossy(&setup.stdout),
        String::from_utf8_lossy(&setup.stderr)
    );
    let dir = out_dir("sim");
    let o = rtik_tests::run(
        "rtik-client",
        &[
            "robot",
            "--sim",
            "--clock",
            "robot",
            "--skip-goals",
            "--duration",
            "2",
            "--instance",
            &instance("rb-sim"),
            "--sim-dir",
            sim_dir().to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json"))
            .unwrap_or_else(|e| panic!("no summary.json ({e}):\n{}\n{}", o.stdout, o.stderr)),
    )
    .unwrap();
    assert!(
        matches!(o.code, Some(0) | Some(3)),
        "{}\n{}",
        o.stdout,
        o.stderr
    );
    let run = &s["values"]["run_robot"];
    assert_eq!(run["clock"], "robot", "{s}");
    assert!(run["joint_states"].as_u64().unwrap() > 1000, "{s}");
    assert_eq!(run["faults"], 0, "{s}");
    assert!(
        run["settled_error_rad"]["circle"].as_f64().unwrap() <= 1e-3,
        "{s}"
    );
    assert!(
        s["values"]["sim_robot"]["steps"].as_u64().unwrap() > 1000,
        "{s}"
    );
    assert!(
        s["histograms"]["measured_tip_error_robot"]["count"]
            .as_u64()
            .unwrap()
            > 100,
        "{s}"
    );
}

/// A watchdog fault in the middle of a wait ends the wait with the reason:
/// the controller holds until a reset, so a wait for `converged` ran to its
/// patience (30 s here) and one for rest (`robot`'s, after each part) never
/// ended: a loaded machine once left `robot` waiting three minutes after a
/// `dropped` fault. Here a driver of the test's own publishes joint states,
/// then goes silent while a goal is under way.
#[test]
fn a_fault_during_a_wait_ends_it_with_the_reason_instead_of_hanging() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{mpsc, Arc};
    use std::time::Duration;

    use rtik_client::{ClientError, Connection};
    use rtik_shared_types::{monotonic_ns, JointState, STATE_POSITION, STATE_VELOCITY};

    let _turn = serial();
    let name = instance("rb-fault");
    let _c = Controller::start(
        &name,
        &["--cpu", "1", "--feedback", "state", "--duration", "120"],
    );
    let silent = Arc::new(AtomicBool::new(false));
    let driver = {
        let (name, silent) = (name.clone(), silent.clone());
        std::thread::spawn(move || {
            let node = rtik_shared_types::node(None).expect("node");
            let publisher = rtik_shared_types::open_joint_state_service(&node, &name)
                .expect("service")
                .publisher_builder()
                .create()
                .expect("publisher");
            let mut s = JointState {
                joint_count: 8,
                valid: STATE_POSITION | STATE_VELOCITY,
                ..Default::default()
            };
            let mut k = 0;
            while !silent.load(Ordering::SeqCst) {
                k += 1;
                s.sequence = k;
                s.stamp_ns = monotonic_ns();
                publisher.send_copy(s).expect("send a joint state");
                std::thread::sleep(Duration::from_millis(1));
            }
        })
    };
    let (tx, rx) = mpsc::channel();
    let waiter = {
        let (name, silent) = (name.clone(), silent.clone());
        std::thread::spawn(move || {
            let mut conn = Connection::open(&name, Duration::from_secs(10)).expect("connect");
            // The driver goes silent with a far goal under way.
            let far = [0.6, -0.5, 0.4, 0.5, -0.3, 0.4, 0.2, -0.3];
            silent.store(true, Ordering::SeqCst);
            let r = conn.go_to_joints(&far, 30_000_000_000, |_| {});
            tx.send(r.map(|d| d.is_some())).unwrap();
        })
    };
    let r = rx
        .recv_timeout(rtik_tests::PATIENCE)
        .expect("the wait ended");
    waiter.join().unwrap();
    driver.join().unwrap();
    match r {
        Err(e @ ClientError::Faulted { .. }) => {
            let ClientError::Faulted { reason, .. } = &e else {
                unreachable!()
            };
            assert_eq!(reason, "no_state", "{e}");
            let m = e.to_string();
            assert!(
                m.contains(&format!("`{name}` faulted (`no_state`)")) && m.contains("reset"),
                "{m}"
            );
        }
        other => panic!("expected a fault, got {other:?}"),
    }
}
