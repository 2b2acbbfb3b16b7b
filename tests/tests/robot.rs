//! `rtik-client robot` against real processes. What needs no simulator is
//! checked here: a controller without `--feedback state` is refused with
//! the flag named, and a missing venv says to run `bash sim/setup.sh`.
//! The runs with the MuJoCo arm need `sim/.venv`: the tests make it with
//! `sim/setup.sh` when it is missing, so they never pass without checking.
//! Two of them do to the simulator what a machine or a hung driver would:
//! starve it of CPU (the run ends inconclusive, naming the evidence) or
//! stop it (the run still fails). Neither needs root: lowering one's own
//! child to SCHED_IDLE and signalling it are a user's.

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

/// The simulator's venv, made if missing (pinned packages from PyPI;
/// idempotent), so the checks that need it always run.
fn make_venv() {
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
}

#[test]
fn the_circle_through_the_simulated_arm_on_the_robot_clock() {
    let _turn = serial();
    make_venv();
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

/// A `robot --sim --clock robot` run whose simulator the test then does
/// something to, once the scenario watches it.
struct SimRun {
    client: rtik_tests::Proc,
    dir: PathBuf,
    sim_pid: i32,
}

impl SimRun {
    fn start(name: &str) -> SimRun {
        make_venv();
        let name = instance(name);
        let dir = out_dir(&name);
        let client = rtik_tests::Proc::start(
            "rtik-client",
            &[
                "robot",
                "--sim",
                "--clock",
                "robot",
                "--skip-goals",
                "--duration",
                "3",
                "--instance",
                &name,
                "--sim-dir",
                sim_dir().to_str().unwrap(),
                "--out",
                dir.to_str().unwrap(),
            ],
        );
        // Wait (a hang guard, not a time bound) until the scenario watches
        // the simulator (its `rtik-watch` thread) and the simulator steps
        // in its loop, the controller's watchdog armed: the simulator has
        // taken the controller's first command, which the controller sends
        // after its first joint state.
        let t0 = std::time::Instant::now();
        let sim_instance = format!("{name}-robot");
        let sim_log = dir.join("robot/sim.log");
        let sim_pid = loop {
            let watching = std::fs::read_dir(format!("/proc/{}/task", client.pid()))
                .map(|d| {
                    d.flatten().any(|t| {
                        std::fs::read_to_string(t.path().join("comm"))
                            .is_ok_and(|c| c.trim_end() == "rtik-watch")
                    })
                })
                .unwrap_or(false);
            let stepping =
                std::fs::read_to_string(&sim_log).is_ok_and(|l| l.contains("first JointCommand"));
            if watching && stepping {
                if let Some(pid) = pid_with_args(&["rtik_sim.py", "--instance", &sim_instance]) {
                    break pid;
                }
            }
            assert!(
                t0.elapsed() < rtik_tests::PATIENCE,
                "the scenario never watched a simulator:\n{}\n{}",
                client.stdout(),
                client.stderr()
            );
            std::thread::sleep(std::time::Duration::from_millis(10));
        };
        SimRun {
            client,
            dir,
            sim_pid,
        }
    }

    /// The simulator's threads.
    fn sim_threads(&self) -> Vec<i32> {
        std::fs::read_dir(format!("/proc/{}/task", self.sim_pid))
            .unwrap()
            .flatten()
            .filter_map(|t| t.file_name().to_str()?.parse().ok())
            .collect()
    }

    /// Whether the controller's log says its watchdog faulted.
    fn controller_faulted(&self) -> bool {
        std::fs::read_to_string(self.dir.join("robot/controller.log"))
            .is_ok_and(|l| l.contains("fault: "))
    }

    fn finish(self) -> (rtik_tests::Finished, serde_json::Value) {
        let o = self.client.finish();
        let s = serde_json::from_str(
            &std::fs::read_to_string(self.dir.join("summary.json"))
                .unwrap_or_else(|e| panic!("no summary.json ({e}):\n{}\n{}", o.stdout, o.stderr)),
        )
        .unwrap();
        (o, s)
    }
}

/// The pid of the process whose command line holds `args` in a row.
fn pid_with_args(args: &[&str]) -> Option<i32> {
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
        let pid: i32 = e.file_name().to_str()?.parse().ok()?;
        let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
        let words: Vec<String> = cmd
            .split(|&b| b == 0)
            .map(|w| String::from_utf8_lossy(w).into_owned())
            .collect();
        let holds =
            |w: &[String]| w.len() >= args.len() && w.iter().zip(args).all(|(a, b)| a.ends_with(b));
        (0..words.len()).any(|k| holds(&words[k..])).then_some(pid)
    })
}

/// The machine starves the simulator: its threads at SCHED_IDLE (lowering
/// one's own process needs no privilege) and a busy loop on its core, so
/// it is runnable and gets next to no CPU, as on a VM that another build
/// takes. The watchdog faults, rightly; the scenario attributes it to the
/// machine with the evidence and ends inconclusive, not failed.
#[test]
fn a_simulator_the_machine_starves_makes_the_run_inconclusive_naming_the_evidence() {
    use std::os::unix::process::CommandExt;
    let _turn = serial();
    let run = SimRun::start("rb-starved");
    // SAFETY: cpu_set_t is a plain bit array; all zeros is the empty set.
    let mut cpus: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: sched_getaffinity writes at most the set's size.
    let got = unsafe {
        libc::sched_getaffinity(
            run.sim_pid,
            std::mem::size_of::<libc::cpu_set_t>(),
            &mut cpus,
        )
    };
    assert_eq!(got, 0, "the simulator's CPUs");
    for tid in run.sim_threads() {
        let idle = libc::sched_param { sched_priority: 0 };
        // SAFETY: sets the policy of a thread of a child process of ours.
        let r = unsafe { libc::sched_setscheduler(tid, libc::SCHED_IDLE, &idle) };
        assert_eq!(
            r,
            0,
            "SCHED_IDLE for the simulator's thread {tid}: {}",
            std::io::Error::last_os_error()
        );
    }
    let mut busy = Command::new("sh");
    busy.args(["-c", "while :; do :; done"]);
    // SAFETY: sched_setaffinity is async-signal-safe and touches only the
    // child.
    unsafe {
        busy.pre_exec(move || {
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &cpus);
            Ok(())
        });
    }
    let mut busy = busy.spawn().expect("a busy loop");
    // Until the watchdog faults (a hang guard, not a time bound), then the
    // core is given back so that the simulator can write its report.
    let t0 = std::time::Instant::now();
    while !run.controller_faulted() && t0.elapsed() < rtik_tests::PATIENCE {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let _ = busy.kill();
    let _ = busy.wait();
    let (o, s) = run.finish();
    assert_eq!(o.code, Some(3), "{}\n{}", o.stdout, o.stderr);
    assert_eq!(s["verdict"], "inconclusive", "{s}");
    let why = s["inconclusive"].to_string();
    assert!(
        why.contains("the controller's watchdog tripped")
            && why.contains("the machine held the simulator off its CPU")
            && why.contains("up to the fault"),
        "{why}"
    );
    assert!(o.stdout.contains("watchdog: INCONCLUSIVE"), "{}", o.stdout);
    let machine = &s["values"]["machine_robot"]["simulator"];
    assert!(
        machine["longest_held_ms"].as_f64().unwrap() >= 45.0,
        "{machine}"
    );
    assert!(s["reasons"].as_array().unwrap().is_empty(), "{s}");
}

/// A simulator that stops (SIGSTOP: not runnable, as a hung driver) for
/// a second mid-run: the watchdog faults `no_state`, the machine did not
/// hold it off, and the run fails, saying so.
#[test]
fn a_stopped_simulator_still_fails() {
    let _turn = serial();
    let run = SimRun::start("rb-stopped");
    // SAFETY: kill(2) on a child process of ours.
    unsafe { libc::kill(run.sim_pid, libc::SIGSTOP) };
    std::thread::sleep(std::time::Duration::from_secs(1));
    // SAFETY: as above.
    unsafe { libc::kill(run.sim_pid, libc::SIGCONT) };
    let (o, s) = run.finish();
    assert_eq!(o.code, Some(1), "{}\n{}", o.stdout, o.stderr);
    assert_eq!(s["verdict"], "fail", "{s}");
    let why = s["reasons"].to_string();
    assert!(
        why.contains("the controller's watchdog tripped (`no_state`")
            && why.contains("the machine does not explain `no_state`")
            && why.contains("stopped (not runnable)"),
        "{why}"
    );
    assert!(o.stdout.contains("watchdog: FAIL"), "{}", o.stdout);
}
