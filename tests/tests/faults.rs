//! Faults injected into real processes: joint states that lie about their
//! time or number, an extra notifier on the robot's clock, a flood of
//! targets with a halt in it, the controller and the driver stopped
//! (SIGSTOP) mid-motion. Each test asserts the documented outcome, that a
//! reset recovers where one is needed, and that every command (its carried
//! `qdot` and `qddot` too) kept the limits, per tick and in wall-clock time
//! (`rtik_tests::limits`). Waits are hang guards, never bounds on speed.

use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use rtik_shared_types::{
    monotonic_ns, ControllerState, FaultReason, JointCommand, JointState, Kind, ModelInfo,
    RejectReason, Status, Target, STATE_POSITION,
};
use rtik_tests::driver::Driver;
use rtik_tests::limits::{check, Limits};
use rtik_tests::{instance, serial, Client, Controller, PATIENCE};

/// A client that keeps every command it receives (for the limit checks)
/// and the last Status.
struct Watch {
    client: Client,
    commands: Vec<JointCommand>,
    status: Option<Status>,
    model: ModelInfo,
    sequence: u64,
    /// This sender's `client_id` (sequence gaps are counted per sender).
    client_id: u64,
}

impl Watch {
    fn new(instance: &str) -> Watch {
        let client = Client::new(instance);
        let t0 = Instant::now();
        let model = loop {
            if let Ok(Some(m)) = client.model.receive() {
                break *m.payload();
            }
            assert!(t0.elapsed() < PATIENCE, "no model from the controller");
            std::thread::sleep(Duration::from_millis(2));
        };
        Watch {
            client,
            commands: Vec::new(),
            status: None,
            model,
            sequence: 0,
            client_id: u64::from(std::process::id()) << 32 | u64::from(next_client()),
        }
    }

    fn ready(&self) -> Vec<f64> {
        self.model.ready[..self.model.joint_count as usize].to_vec()
    }

    fn poll(&mut self) {
        while let Ok(Some(c)) = self.client.commands.receive() {
            self.commands.push(*c.payload());
        }
        while let Ok(Some(s)) = self.client.status.receive() {
            self.status = Some(*s.payload());
        }
    }

    /// Polls until `pred` holds for the last Status.
    fn until(&mut self, what: &str, pred: impl Fn(&Status) -> bool) -> Status {
        let t0 = Instant::now();
        loop {
            self.poll();
            if let Some(s) = self.status.filter(|s| pred(s)) {
                return s;
            }
            assert!(
                t0.elapsed() < PATIENCE,
                "no status {what} within {PATIENCE:?}; last: {}",
                self.status.map_or("none".into(), |s| format!(
                    "state {} fault {} reject {} (target {} of client {:#x}) serving {}",
                    s.state,
                    s.fault_reason,
                    s.last_reject_reason,
                    s.rejected_sequence,
                    s.rejected_client_id,
                    s.target_sequence
                ))
            );
            std::thread::sleep(Duration::from_micros(500));
        }
    }

    /// Polls until a command serves target `goal` with some joint moving
    /// faster than 0.5 per second.
    fn moving_toward(&mut self, goal: u64) {
        let t0 = Instant::now();
        while !self
            .commands
            .last()
            .is_some_and(|c| c.target_sequence == goal && self.fastest() > 0.5)
        {
            self.poll();
            assert!(t0.elapsed() < PATIENCE, "never moving toward target {goal}");
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// Polls for `d` (collecting commands).
    fn for_a_while(&mut self, d: Duration) {
        let t0 = Instant::now();
        while t0.elapsed() < d {
            self.poll();
            std::thread::sleep(Duration::from_micros(500));
        }
    }

    fn send(&mut self, mut t: Target) -> u64 {
        self.sequence += 1;
        t.sequence = self.sequence;
        t.client_id = self.client_id;
        t.send_time_ns = monotonic_ns();
        self.client.send(t);
        self.sequence
    }

    /// A joints goal `delta` from the ready posture on every joint, within
    /// the limits.
    fn joints_goal(&mut self, delta: f64) -> u64 {
        let n = self.model.joint_count as usize;
        let q: Vec<f64> = (0..n)
            .map(|i| (self.model.ready[i] + delta).clamp(self.model.lower[i], self.model.upper[i]))
            .collect();
        self.send(Target::joints(0, 0, &q))
    }

    fn limits(&self) -> Limits {
        Limits::of(&self.model, 1000.0)
    }

    fn fastest(&self) -> f64 {
        let n = self.model.joint_count as usize;
        self.commands
            .last()
            .map_or(0.0, |c| c.qdot[..n].iter().fold(0.0, |m, v| m.max(v.abs())))
    }
}

fn next_client() -> u32 {
    static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(1);
    N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

fn state_is(s: &Status, st: ControllerState) -> bool {
    s.state == st as u32
}

/// A publisher of joint states beside the driver's (a second, hostile or
/// broken one).
struct Intruder {
    _node: Node<ipc::Service>,
    states: iceoryx2::port::publisher::Publisher<ipc::Service, JointState, ()>,
}

impl Intruder {
    fn new(instance: &str) -> Intruder {
        let node = rtik_shared_types::node(None).expect("node");
        let states = rtik_shared_types::open_joint_state_service(&node, instance)
            .expect("joint_state service")
            .publisher_builder()
            .create()
            .expect("a second joint_state publisher");
        Intruder {
            _node: node,
            states,
        }
    }

    fn send(&self, q: &[f64], sequence: u64, stamp_ns: u64) {
        let mut s = JointState {
            joint_count: q.len() as u32,
            sequence,
            stamp_ns,
            valid: STATE_POSITION,
            ..JointState::default()
        };
        s.position[..q.len()].copy_from_slice(q);
        self.states.send_copy(s).expect("send a joint state");
    }
}

fn feedback_controller(name: &str, extra: &[&str]) -> Controller {
    let mut args = vec!["--cpu", "1", "--feedback", "state", "--start", "ready"];
    args.extend_from_slice(extra);
    Controller::start(name, &args)
}

#[test]
fn joint_states_stamped_ahead_or_backwards_or_wrapped_never_wedge_the_controller() {
    let _turn = serial();
    let name = instance("stamps");
    let _controller = feedback_controller(&name, &[]);
    let mut w = Watch::new(&name);
    let driver = Driver::start(&name, &w.ready());
    w.until("holding at the first state", |s| {
        state_is(s, ControllerState::Holding)
    });
    let intruder = Intruder::new(&name);
    let here = w.commands.last().expect("a command").q[..w.model.joint_count as usize].to_vec();
    // Far in the future (2^64 - 10), then 10 s ahead: each refused with its
    // own reason, never the reference true states are judged against.
    for (k, stamp) in [(1u64, u64::MAX - 10), (2, monotonic_ns() + 10_000_000_000)] {
        intruder.send(&here, 1_000_000 + k, stamp);
        let s = w.until("fault stamp_ahead", |s| {
            state_is(s, ControllerState::Fault) && s.fault_reason == FaultReason::StampAhead as u32
        });
        // The driver's true states are taken again at once: a reset works.
        let (received, rejected) = (s.states_received, s.states_rejected);
        w.until("true states taken again", |s| {
            s.states_received > received + 20 && s.states_rejected == rejected
        });
        w.send(Target::of_kind(Kind::Reset, 0, 0));
        w.until("holding after the reset", |s| {
            state_is(s, ControllerState::Holding) && s.resets >= k
        });
    }
    // Stamped before the last true one: stamp_backwards, and a reset again.
    intruder.send(&here, 2_000_000, 1);
    w.until("fault stamp_backwards", |s| {
        state_is(s, ControllerState::Fault) && s.fault_reason == FaultReason::StampBackwards as u32
    });
    w.send(Target::of_kind(Kind::Reset, 0, 0));
    w.until("holding after the reset", |s| {
        state_is(s, ControllerState::Holding) && s.resets >= 3
    });
    // The largest sequence number there is, then the driver's own again (a
    // wrap, or a restarted driver): no gap is counted, nothing overflows.
    // (The driver pauses around it, so no state of its own stamped before
    // it comes after it.)
    driver.pause(true);
    w.for_a_while(Duration::from_millis(5));
    let missed = w.status.expect("a status").states_missed;
    intruder.send(&here, u64::MAX, monotonic_ns());
    w.for_a_while(Duration::from_millis(5));
    driver.pause(false);
    w.for_a_while(Duration::from_millis(100));
    let s = w.status.expect("a status");
    assert!(
        s.states_missed < missed + 1000,
        "states_missed went from {missed} to {}",
        s.states_missed
    );
    // And the arm still moves when asked.
    let goal = w.joints_goal(0.3);
    w.until("the joints goal converged", |s| {
        state_is(s, ControllerState::Converged) && s.target_sequence == goal
    });
    drop(driver);
    let v = check(&w.commands, &w.limits(), &[]);
    v.assert_none("commands around lying joint states");
    assert!(v.ticks_checked > 500, "{v:?}");
}

#[test]
fn an_extra_notifier_on_the_robots_clock_cannot_speed_the_arm_up() {
    let _turn = serial();
    let name = instance("notifier");
    let _controller = feedback_controller(&name, &["--clock", "robot"]);
    let mut w = Watch::new(&name);
    let _driver = Driver::start(&name, &w.ready());
    w.until("holding at the first state", |s| {
        state_is(s, ControllerState::Holding)
    });
    let node = rtik_shared_types::node(None).expect("node");
    let extra = rtik_shared_types::open_joint_state_ready_service(&node, &name)
        .expect("joint_state_ready")
        .notifier_builder()
        .create()
        .expect("a second notifier");
    // A long joints goal at full speed, with the extra notifier busy the
    // whole time.
    let goal = w.joints_goal(-1.5);
    let t0 = Instant::now();
    let mut notified = 0u64;
    while t0.elapsed() < Duration::from_millis(1500) {
        for _ in 0..50 {
            let _ = extra.notify();
            notified += 1;
        }
        w.poll();
    }
    w.until("the goal reached", |s| {
        state_is(s, ControllerState::Converged) && s.target_sequence == goal
    });
    let s = w.status.expect("a status");
    assert!(notified > 10_000, "{notified} notifications");
    assert!(
        s.wakeups_ignored > 1000,
        "the extra notifications were not ignored: {} of {notified}",
        s.wakeups_ignored
    );
    // No more ticks than the wall clock allows, over the whole run.
    let (first, last) = (&w.commands[0], w.commands.last().unwrap());
    let wall_periods = (last.publish_ns - first.publish_ns) as f64 / 1e6;
    let ticks = (last.tick - first.tick) as f64;
    assert!(
        ticks <= wall_periods + 3.0,
        "{ticks} ticks in {wall_periods} periods of wall time"
    );
    assert!(w.fastest() < 1e-9, "at rest at the end");
    let v = check(&w.commands, &w.limits(), &[]);
    v.assert_none("commands with an extra notifier");
    assert!(v.windows_checked > 500, "{v:?}");
}

/// Sends a halt, then `flood` goals at once, from the same sender.
fn halt_then_flood(w: &mut Watch, flood: usize) -> u64 {
    let halt = w.send(Target::of_kind(Kind::Halt, 0, 0));
    let n = w.model.joint_count as usize;
    for k in 0..flood {
        let q: Vec<f64> = (0..n)
            .map(|i| w.model.ready[i] + 1e-3 * (k % 7) as f64)
            .collect();
        w.send(Target::joints(0, 0, &q));
    }
    halt
}

#[test]
fn a_halt_followed_by_a_flood_from_the_same_sender_is_never_lost() {
    let _turn = serial();
    let name = instance("flood");
    let controller = Controller::start(&name, &["--cpu", "1", "--start", "ready"]);
    let mut w = Watch::new(&name);
    for round in 1..=3u64 {
        let goal = w.joints_goal(if round % 2 == 1 { -1.0 } else { 0.0 });
        w.moving_toward(goal);
        // The controller stopped while the halt and 300 goals are sent: its
        // buffer keeps the newest 64 of this sender, the halt among the
        // overwritten. Its copy on I/halt is taken in its place.
        controller.pause();
        halt_then_flood(&mut w, 300);
        controller.signal(libc::SIGCONT);
        let s = w.until("halted", |s| state_is(s, ControllerState::Halted));
        assert_eq!(s.halts, round, "every halt taken");
        assert_eq!(s.halts_recovered, round, "each from its copy on I/halt");
        assert_eq!(
            s.targets_lost,
            round * (300 - 64),
            "the overwritten goals counted"
        );
        assert_eq!(
            s.last_reject_reason,
            RejectReason::Halted as u32,
            "the goals after the halt are refused as such"
        );
        w.send(Target::of_kind(Kind::Resume, 0, 0));
        w.until("not halted", |s| !state_is(s, ControllerState::Halted));
    }
    // Without stopping the controller: a halt, then 2000 goals as fast as
    // they can be sent.
    let goal = w.joints_goal(0.5);
    w.moving_toward(goal);
    halt_then_flood(&mut w, 2000);
    let s = w.until("halted", |s| state_is(s, ControllerState::Halted));
    assert_eq!(s.halts, 4);
    // A SIGSTOP longer than the state timeout was a stall of the loop's
    // own: the command went on from rest there.
    let rebases: Vec<u64> = stall_ticks(&w.commands);
    let v = check(&w.commands, &w.limits(), &rebases);
    v.assert_none("commands around floods");
}

/// The first tick after each gap of over 50 ms in the commands (the
/// controller's own stalls).
fn stall_ticks(commands: &[JointCommand]) -> Vec<u64> {
    commands
        .windows(2)
        .filter(|p| p[1].publish_ns > p[0].publish_ns + 50_000_000)
        .map(|p| p[1].tick)
        .collect()
}

#[test]
fn a_halt_from_another_sender_survives_a_flood() {
    let _turn = serial();
    let name = instance("flood2");
    let _controller = Controller::start(&name, &["--cpu", "1", "--start", "ready"]);
    let mut w = Watch::new(&name);
    let mut other = Watch::new(&name);
    other.sequence = 1_000_000;
    let goal = w.joints_goal(-1.0);
    w.moving_toward(goal);
    other.send(Target::of_kind(Kind::Halt, 0, 0));
    let n = w.model.joint_count as usize;
    for k in 0..2000 {
        let q: Vec<f64> = (0..n)
            .map(|i| w.model.ready[i] + 1e-3 * (k % 5) as f64)
            .collect();
        w.send(Target::joints(0, 0, &q));
    }
    let s = w.until("halted", |s| state_is(s, ControllerState::Halted));
    assert_eq!(s.halts, 1);
    assert_eq!(
        s.halts_recovered, 0,
        "another sender's buffer: nothing overwritten"
    );
    check(&w.commands, &w.limits(), &[]).assert_none("commands around a flood");
}

/// A controller with `--feedback state`, its driver, and a long joints goal
/// up to speed (some joint above 1 rad/s).
fn moving_fast_with_a_driver(name: &str) -> (Controller, Watch, Driver) {
    let controller = feedback_controller(name, &[]);
    let mut w = Watch::new(name);
    let driver = Driver::start(name, &w.ready());
    w.until("holding at the first state", |s| {
        state_is(s, ControllerState::Holding)
    });
    w.joints_goal(-1.5);
    let t0 = Instant::now();
    while w.fastest() < 1.0 {
        w.poll();
        assert!(t0.elapsed() < PATIENCE, "never got up to speed");
    }
    (controller, w, driver)
}

#[test]
fn the_controller_stopped_mid_motion_brakes_from_the_arm_not_its_stale_command() {
    let _turn = serial();
    let name = instance("stop");
    let (controller, mut w, _driver) = moving_fast_with_a_driver(&name);
    let before = *w.commands.last().unwrap();
    controller.pause();
    // The arm (the driver) holds the last command it got, at rest.
    std::thread::sleep(Duration::from_secs(2));
    controller.signal(libc::SIGCONT);
    let s = w.until("fault stall", |s| {
        state_is(s, ControllerState::Fault) && s.fault_reason == FaultReason::Stall as u32
    });
    assert_eq!(s.stalls, 1);
    w.for_a_while(Duration::from_millis(200));
    // The first command after the gap goes on from the arm, at rest.
    let after = w
        .commands
        .iter()
        .find(|c| c.publish_ns > before.publish_ns + 1_000_000_000)
        .expect("commands after the stall");
    let n = w.model.joint_count as usize;
    let lim = w.limits();
    for i in 0..n {
        assert!(
            after.qdot[i].abs() <= lim.acceleration[i] * lim.period_s * 1.01,
            "joint {i} commanded at {} rad/s after the stall (before: {})",
            after.qdot[i],
            before.qdot[i]
        );
    }
    w.send(Target::of_kind(Kind::Reset, 0, 0));
    w.until("holding after the reset", |s| {
        state_is(s, ControllerState::Holding) && s.resets == 1
    });
    let goal = w.joints_goal(0.0);
    w.until("the goal reached", |s| {
        state_is(s, ControllerState::Converged) && s.target_sequence == goal
    });
    let rebases = stall_ticks(&w.commands);
    assert_eq!(rebases.len(), 1, "one stall");
    check(&w.commands, &w.limits(), &rebases).assert_none("commands around a stall");
    let out = controller.stdout();
    assert!(out.contains("stall: this controller did not tick"), "{out}");
    assert!(out.contains("fault: stall"), "{out}");
}

#[test]
fn the_driver_stopped_mid_motion_faults_no_state_and_a_reset_recovers() {
    let _turn = serial();
    let name = instance("driverstop");
    let (_controller, mut w, driver) = moving_fast_with_a_driver(&name);
    driver.pause(true);
    w.until("fault no_state", |s| {
        state_is(s, ControllerState::Fault) && s.fault_reason == FaultReason::NoState as u32
    });
    // Braked to rest within the limits.
    let t0 = Instant::now();
    while w.fastest() > 0.0 {
        w.poll();
        assert!(t0.elapsed() < PATIENCE, "never came to rest");
    }
    // A reset while it is silent is refused.
    w.send(Target::of_kind(Kind::Reset, 0, 0));
    w.until("the reset refused", |s| {
        s.last_reject_reason == RejectReason::NoState as u32
    });
    driver.pause(false);
    w.for_a_while(Duration::from_millis(50));
    w.send(Target::of_kind(Kind::Reset, 0, 0));
    w.until("holding after the reset", |s| {
        state_is(s, ControllerState::Holding) && s.resets == 1
    });
    let goal = w.joints_goal(0.0);
    w.until("the goal reached", |s| {
        state_is(s, ControllerState::Converged) && s.target_sequence == goal
    });
    check(&w.commands, &w.limits(), &[]).assert_none("commands around a silent driver");
}

#[test]
fn joint_states_of_another_arm_are_named_as_such_not_as_a_silent_driver() {
    let _turn = serial();
    let name = instance("otherarm");
    let controller = feedback_controller(&name, &[]);
    let mut w = Watch::new(&name);
    let driver = Driver::start(&name, &w.ready());
    w.until("holding at the first state", |s| {
        state_is(s, ControllerState::Holding)
    });
    // The driver replaced by one of a 7-joint arm, at 1 kHz.
    driver.pause(true);
    let intruder = Intruder::new(&name);
    let seven = vec![0.0; 7];
    let t0 = Instant::now();
    let mut k = 0;
    while !w
        .status
        .is_some_and(|s| state_is(&s, ControllerState::Fault))
    {
        k += 1;
        intruder.send(&seven, k, monotonic_ns());
        w.poll();
        std::thread::sleep(Duration::from_millis(1));
        assert!(t0.elapsed() < PATIENCE, "no fault");
    }
    let s = w.status.unwrap();
    assert_eq!(s.fault_reason, FaultReason::NoState as u32);
    assert!(s.states_rejected > 10);
    w.for_a_while(Duration::from_millis(300));
    let out = controller.stdout();
    assert!(
        out.contains("a joint state refused (counted in states_rejected; said once per kind): joint_count 7, the model has 8 joints"),
        "{out}"
    );
    assert!(
        out.contains("joint states came, but none was valid for state_timeout_periods: the last was refused for its joint_count 7"),
        "{out}"
    );
}
