//! The real controller process and a test process over real iceoryx2
//! shared memory: targets converge, bad input is rejected while the loop
//! runs on, SIGTERM stops it cleanly, a second controller is refused, and
//! the loop thread allocates nothing of its own.

use rtik_shared_types::{monotonic_ns, ControllerState, RejectReason, Target, LAYOUT_VERSION};
use rtik_tests::{instance, Client, Controller};

fn state(s: u32) -> ControllerState {
    ControllerState::try_from(s).expect("a known state")
}

#[test]
fn targets_sent_over_shared_memory_converge_and_every_tick_is_published() {
    let name = instance("converge");
    let mut c = Controller::start(&name, &["--start", "ready", "--duration", "120"]);
    let client = Client::new(&name);
    let first = client.command_until("at all", |_| true);
    assert_eq!(state(first.state), ControllerState::Holding);
    assert_eq!(first.joint_count, 8);
    client.send(Target::position(1, monotonic_ns(), [20.0, 20.0, 20.0]));
    let mut last_tick = first.tick;
    let mut missed = 0;
    let done = client.command_until("converged on target 1", |cmd| {
        missed += cmd.tick.saturating_sub(last_tick + 1);
        last_tick = cmd.tick;
        assert!(cmd.q.iter().chain(cmd.qdot.iter()).all(|x| x.is_finite()));
        cmd.target_sequence == 1 && state(cmd.state) == ControllerState::Converged
    });
    assert_eq!(missed, 0, "command ticks are consecutive");
    assert!(done.position_error < 1e-6, "{}", done.position_error);
    assert_eq!(done.orientation_error, 0.0, "a position target");
    let tip = nalgebra_free_norm([done.tip[0] - 20.0, done.tip[1] - 20.0, done.tip[2] - 20.0]);
    assert!(tip < 1e-6, "tip {:?}", done.tip);
    assert!(done.publish_ns >= done.deadline_ns);
    c.signal(libc::SIGTERM);
    assert_eq!(c.wait(), Some(0), "{}", c.stderr());
}

fn nalgebra_free_norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[test]
fn bad_targets_are_rejected_with_reasons_while_commands_keep_coming() {
    let name = instance("reject");
    let _c = Controller::start(&name, &["--start", "ready", "--duration", "120"]);
    let client = Client::new(&name);
    client.command_until("at all", |_| true);
    client.send(Target::position(1, monotonic_ns(), [10.0, -20.0, 30.0]));
    client.command_until("serving target 1", |c| c.target_sequence == 1);
    let mut bad_version = Target::position(4, monotonic_ns(), [1.0, 1.0, 1.0]);
    bad_version.layout_version = LAYOUT_VERSION + 7;
    let cases = [
        (
            Target::position(2, monotonic_ns(), [f64::NAN, 0.0, 0.0]),
            RejectReason::NonFinite,
        ),
        (
            Target::pose(3, monotonic_ns(), [1.0, 2.0, 3.0], [0.5, 0.5, 0.0, 0.0]),
            RejectReason::NonUnitQuaternion,
        ),
        (bad_version, RejectReason::LayoutVersion),
        (
            Target::position(5, monotonic_ns(), [f64::INFINITY, 0.0, 0.0]),
            RejectReason::NonFinite,
        ),
    ];
    let mut last_rejection_ns = 0;
    for (i, (t, why)) in cases.iter().enumerate() {
        client.send(*t);
        let s = client.status_until("counting the rejection", |s| {
            s.targets_rejected == i as u64 + 1
        });
        assert_eq!(s.last_reject_reason(), Ok(*why));
        assert_eq!(s.target_sequence, 1, "still serving the last valid target");
        last_rejection_ns = s.time_ns;
    }
    // The loop kept running: commands published after the last rejection
    // was reported, still for target 1, reaching it.
    let c = client.command_until("converged after the bad ones", |c| {
        state(c.state) == ControllerState::Converged && c.publish_ns > last_rejection_ns
    });
    assert_eq!(c.target_sequence, 1);
}

#[test]
fn sigterm_finishes_the_tick_publishes_a_final_stopped_status_and_exits_0() {
    let name = instance("sigterm");
    let mut c = Controller::start(&name, &["--duration", "120"]);
    let client = Client::new(&name);
    client.command_until("at all", |_| true);
    c.signal(libc::SIGTERM);
    let s = client.status_until("stopped", |s| state(s.state) == ControllerState::Stopped);
    assert!(s.ticks > 0);
    let cmd = client.command_until("stopped", |c| state(c.state) == ControllerState::Stopped);
    assert!(cmd.qdot.iter().all(|&v| v == 0.0));
    assert_eq!(c.wait(), Some(0), "{}", c.stderr());
    assert!(c.stdout().contains("stopped after"), "{}", c.stdout());
}

#[test]
fn sigint_stops_it_the_same_way() {
    let name = instance("sigint");
    let mut c = Controller::start(&name, &["--duration", "120"]);
    let client = Client::new(&name);
    client.command_until("at all", |_| true);
    c.signal(libc::SIGINT);
    let s = client.status_until("stopped", |s| state(s.state) == ControllerState::Stopped);
    assert!(s.ticks > 0);
    let cmd = client.command_until("stopped", |c| state(c.state) == ControllerState::Stopped);
    assert!(cmd.qdot.iter().all(|&v| v == 0.0));
    assert_eq!(c.wait(), Some(0), "{}", c.stderr());
    assert!(c.stdout().contains("stopped after"), "{}", c.stdout());
}

#[test]
fn a_second_controller_on_the_same_instance_is_refused_and_the_first_runs_on() {
    let name = instance("second");
    let mut first = Controller::start(&name, &["--duration", "120"]);
    let client = Client::new(&name);
    client.command_until("from the first", |_| true);
    let mut second = Controller::start(&name, &["--duration", "120"]);
    assert_eq!(second.wait(), Some(1));
    let err = second.stderr();
    assert!(
        err.contains("another controller already serves instance"),
        "{err}"
    );
    assert!(err.contains(&format!("pid {}", first.pid())), "{err}");
    // The first serves on after the refusal: commands published after the
    // second exited, with consecutive ticks.
    let refused_ns = monotonic_ns();
    let start = client
        .command_until("after the refusal", |c| c.publish_ns > refused_ns)
        .tick;
    let mut last = start;
    let after = client.command_until("100 ticks on", |c| {
        assert_eq!(c.tick, last + 1, "no tick missed");
        last = c.tick;
        c.tick >= start + 100
    });
    assert_eq!(state(after.state), ControllerState::Holding);
    assert!(first.is_running(), "the first controller is still running");
}

#[test]
fn the_loop_thread_never_calls_the_system_allocator_over_a_minute() {
    let _turn = rtik_tests::serial();
    let name = instance("alloc");
    let _c = Controller::start(
        &name,
        &["--start", "ready", "--cpu", "1", "--duration", "120"],
    );
    let client = Client::new(&name);
    let first = client.command_until("at all", |_| true);
    // Work the loop for a minute of deadlines: targets, a rejection,
    // tracking, converging, and clients coming and going.
    client.send(Target::position(1, monotonic_ns(), [20.0, 20.0, 20.0]));
    client.command_until("converged", |c| {
        state(c.state) == ControllerState::Converged
    });
    client.send(Target::position(2, monotonic_ns(), [f64::NAN, 0.0, 0.0]));
    let mut sequence = 3;
    let mut last = first;
    while last.deadline_ns < first.deadline_ns + 60_000_000_000 {
        let a = sequence as f64 * 0.05;
        client.send(Target::position(
            sequence,
            monotonic_ns(),
            [20.0 + 5.0 * a.cos(), 20.0 + 5.0 * a.sin(), 20.0],
        ));
        if sequence.is_multiple_of(50) {
            drop(Client::new(&name)); // a client comes and goes
        }
        sequence += 1;
        std::thread::sleep(std::time::Duration::from_millis(100));
        last = client.latest_command();
    }
    let s = client.status_until("a minute on", |s| s.time_ns > last.deadline_ns);
    assert_eq!(
        s.loop_allocations, 0,
        "rtik's own allocations on the loop thread"
    );
    // iceoryx2 0.10 allocates one Rc per loaned sample: about one per tick,
    // all of them served by the pool.
    assert!(s.transport_allocations >= s.ticks / 2, "{s:?}");
    assert_eq!(
        s.system_allocations, 0,
        "calls into the system allocator from the loop thread: {s:?}"
    );
    assert!(s.pool_high_water_bytes > 0, "{s:?}");
    println!(
        "{} ticks: {} allocations in iceoryx2, pool high-water {} bytes, {} system-allocator calls",
        s.ticks, s.transport_allocations, s.pool_high_water_bytes, s.system_allocations
    );
}

#[test]
fn an_unreachable_target_is_reported_and_held() {
    let name = instance("unreachable");
    let _c = Controller::start(&name, &["--start", "ready", "--duration", "120"]);
    let client = Client::new(&name);
    // Targets sent before the controller subscribes are not kept (history 0).
    client.command_until("at all", |_| true);
    client.send(Target::position(1, monotonic_ns(), [56.0, 56.0, 56.0]));
    let c = client.command_until("unreachable", |c| {
        state(c.state) == ControllerState::Unreachable
    });
    let n = nalgebra_free_norm(c.tip);
    assert!((n - 56.0).abs() < 1e-3, "tip {:?} at |{n}|", c.tip);
    let s = client.status_until("says unreachable", |s| {
        state(s.state) == ControllerState::Unreachable
    });
    assert_eq!(s.target_sequence, 1);
}

#[test]
fn iceoryx2s_own_log_lines_leave_the_loop_thread_through_the_queue() {
    // At trace level iceoryx2 logs from inside the loop thread's receive and
    // loan calls; the controller prints those lines from its main thread.
    let name = instance("iox-log");
    let mut c = Controller::start_with_env(
        &name,
        &["--start", "ready", "--duration", "120"],
        &[("IOX2_LOG_LEVEL", "trace")],
    );
    let client = Client::new(&name);
    client.command_until("at all", |_| true);
    client.send(Target::position(1, monotonic_ns(), [20.0, 20.0, 20.0]));
    client.command_until("converged", |c| {
        state(c.state) == ControllerState::Converged
    });
    let s = client.status_until("1000 ticks on", |s| s.ticks > 1000);
    assert_eq!(s.loop_allocations, 0);
    c.signal(libc::SIGTERM);
    assert_eq!(c.wait(), Some(0), "{}", c.stderr());
    let err = c.stderr();
    assert!(
        err.contains("iceoryx2 [Trace]") || err.contains("iceoryx2 [Debug]"),
        "{err}"
    );
}

#[test]
fn the_controller_announces_its_model_to_clients_that_come_later() {
    use rtik_kinematics::{Model, UrdfChain};
    let ur = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/ur5e.urdf");
    let name = instance("model");
    let _c = Controller::start(
        &name,
        &["--model", ur, "--tip-link", "tool0", "--duration", "60"],
    );
    let first = Client::new(&name);
    first.command_until("at all", |_| true);
    // A client that connects after the announcement gets it from the history.
    std::thread::sleep(std::time::Duration::from_millis(300));
    let late = Client::new(&name);
    let t0 = std::time::Instant::now();
    let info = loop {
        if let Ok(Some(s)) = late.model.receive() {
            break *s.payload();
        }
        assert!(t0.elapsed() < rtik_tests::PATIENCE, "no model announced");
        std::thread::sleep(std::time::Duration::from_millis(1));
    };
    assert_eq!(info.layout_version, LAYOUT_VERSION);
    assert_eq!(info.hash, info.compute_hash());
    assert_eq!((info.name(), info.joint_count), ("ur5e", 6));
    assert_eq!(info.joint_name(0), "shoulder_pan_joint");
    assert_eq!(info.joint_name(5), "wrist_3_joint");
    // The same model as this process loads from the same file, bit for bit,
    // and a client rebuilds it with the same FK.
    let chain = UrdfChain {
        base_link: None,
        tip_link: Some("tool0".into()),
    };
    let local = Model::from_file(std::path::Path::new(ur), &chain).unwrap();
    // With the limits every command keeps, at the default configuration:
    // the model's velocity limits (the UR5e's are 180 deg/s, as the default),
    // and the default 600 deg/s^2 and 30000 deg/s^3 (a URDF gives none).
    let n = local.dof();
    let mut expected = local.to_wire();
    expected.set_command_limits(
        &local.velocity_limits().as_slice()[..n],
        &vec![600f64.to_radians(); n],
        &vec![30_000f64.to_radians(); n],
        true,
    );
    assert_eq!(expected, info);
    let remote = Model::from_wire(&info).unwrap();
    let mut rng = rtik_kinematics::rng::SplitMix64::new(9);
    for _ in 0..100 {
        let q = local.random_configuration(&mut rng);
        assert!((local.tip_position(&q) - remote.tip_position(&q)).norm() < 1e-12);
    }
    assert_eq!(remote.upper_limits(), local.upper_limits());
    assert_eq!(remote.velocity_limits(), local.velocity_limits());
}

/// A robot driver's joint states over shared memory: the controller takes
/// them, counts them and reports how far they are from its command (layout
/// 9; it does not act on them yet), and counts a malformed one as refused.
#[test]
fn joint_states_from_a_driver_are_taken_counted_and_compared_with_the_command() {
    let name = instance("joint-state");
    let _c = Controller::start(&name, &["--start", "ready", "--duration", "120"]);
    let client = Client::new(&name);
    let first = client.command_until("a command", |_| true);
    let node = rtik_shared_types::node(None).expect("node");
    let svc = rtik_shared_types::open_joint_state_service(&node, &name).expect("service");
    let publisher = svc.publisher_builder().create().expect("publisher");
    let mut s = rtik_shared_types::JointState {
        joint_count: first.joint_count,
        valid: rtik_shared_types::STATE_POSITION,
        ..Default::default()
    };
    s.position = first.q;
    s.position[2] += 0.02;
    for k in 1..=50u64 {
        s.sequence = k;
        s.stamp_ns = monotonic_ns();
        publisher.send_copy(s).expect("send");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let mut bad = s;
    bad.joint_count = 3;
    publisher.send_copy(bad).expect("send");
    let st = client.status_until("the 51 states taken", |st| st.states_received >= 51);
    assert_eq!(st.states_received, 51);
    assert_eq!(st.states_rejected, 1);
    assert!((st.state_error - 0.02).abs() < 1e-9, "{}", st.state_error);
    assert!(st.state_age_ns < u64::MAX);
    assert_eq!(st.loop_allocations, 0);
}
