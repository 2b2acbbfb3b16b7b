//! The carried state keeps the limits: every command's `q`, `qdot` and
//! `qddot` stay within the position, velocity and acceleration limits, the
//! carried `qddot` changes by at most the jerk limit per period and the
//! carried `qdot` by at most the acceleration limit, and both agree with the
//! finite differences of `q` (a command whose `qdot` says 3 rad/s while `q`
//! stands still is caught). Every mode is ended every way: a goal reached, a
//! halt, a resume in the tick the halt completes, a stream timeout, a
//! fault, a reset (at a limit too), the controller's own stall.

#![allow(clippy::needless_range_loop)]

use proptest::prelude::*;
use rtik_control::{ControlCore, CoreConfig, FeedbackConfig, Nanos, Tick};
use rtik_kinematics::rng::SplitMix64;
use rtik_kinematics::{Goal, JointVector, Model};
use rtik_shared_types::{
    ControllerState, FaultReason, Feedback, Frame, JointState, Kind, Target, Task, STATE_POSITION,
    STATE_VELOCITY,
};

thread_local! {
    /// The loop period of this thread's test, ns (1 kHz unless a test sets it).
    static PERIOD_NS: std::cell::Cell<u64> = const { std::cell::Cell::new(1_000_000) };
}

fn period() -> Nanos {
    Nanos::from_nanos(PERIOD_NS.with(|p| p.get()))
}

fn dt() -> f64 {
    period().as_secs_f64()
}

/// One command's carried state.
#[derive(Clone, Copy, Debug)]
struct Carried {
    q: JointVector,
    qd: JointVector,
    qdd: JointVector,
}

impl Carried {
    fn of(core: &ControlCore) -> Carried {
        let c = core.command();
        let mut s = Carried {
            q: JointVector::zeros(),
            qd: JointVector::zeros(),
            qdd: JointVector::zeros(),
        };
        for i in 0..core.model().dof() {
            s.q[i] = c.q[i];
            s.qd[i] = c.qdot[i];
            s.qdd[i] = c.qddot[i];
        }
        s
    }
}

/// Checks each command against the one before (or the measured state a
/// resync went on from) and returns the worst ratio to its bound seen.
struct Checker {
    prev: Option<Carried>,
    /// The positions since the last rebase (finite differences of `q`).
    history: Vec<JointVector>,
    /// Worst ratio to its bound: |qdot|/v, |qddot|/a, carried acc, carried
    /// jerk, position consistency, velocity consistency, d1, d2, d3 of q.
    worst: [f64; 9],
    /// Where each bound was passed worst (tick, joint, state), for messages.
    worst_at: [String; 9],
    ticks: u64,
}

const NAMES: [&str; 9] = [
    "velocity",
    "acceleration",
    "carried acceleration (qdot step)",
    "carried jerk (qddot step)",
    "q against qdot",
    "qdot against qddot",
    "velocity of q",
    "acceleration of q",
    "jerk of q",
];

impl Checker {
    fn new() -> Checker {
        Checker {
            prev: None,
            history: Vec::new(),
            worst: [0.0; 9],
            worst_at: Default::default(),
            ticks: 0,
        }
    }

    /// The next command goes on from this state (the arm's measured one,
    /// at rest in acceleration), not from the last command.
    fn rebase(&mut self, q: &JointVector, qd: &JointVector) {
        self.prev = Some(Carried {
            q: *q,
            qd: *qd,
            qdd: JointVector::zeros(),
        });
        self.history.clear();
        self.history.push(*q);
    }

    fn note(&mut self, k: usize, ratio: f64, what: impl Fn() -> String) {
        if ratio > self.worst[k] {
            self.worst[k] = ratio;
            if ratio > 1.0 {
                self.worst_at[k] = what();
            }
        }
    }

    fn push(&mut self, core: &ControlCore) {
        self.ticks += 1;
        if !core.publishing() {
            return;
        }
        let n = core.model().dof();
        let lim = *core.smoother().limits();
        let (lo, hi) = (*core.model().lower_limits(), *core.model().upper_limits());
        let c = Carried::of(core);
        let state = core.state();
        for i in 0..n {
            assert!(
                c.q[i].is_finite() && c.qd[i].is_finite() && c.qdd[i].is_finite(),
                "non-finite command"
            );
            assert!(
                c.q[i] >= lo[i] && c.q[i] <= hi[i],
                "joint {i} at {} outside [{}, {}] ({state:?})",
                c.q[i],
                lo[i],
                hi[i]
            );
            let ticks = self.ticks;
            let at = || format!("tick {ticks} joint {i} {state:?}");
            self.note(0, c.qd[i].abs() / lim.velocity[i], at);
            self.note(1, c.qdd[i].abs() / lim.acceleration[i], at);
            if let Some(p) = self.prev {
                let (a, j) = (lim.acceleration[i], lim.jerk[i]);
                self.note(2, (c.qd[i] - p.qd[i]).abs() / dt() / a, at);
                self.note(3, (c.qdd[i] - p.qdd[i]).abs() / dt() / j, at);
                // Over a period of bounded jerk the mean velocity is the
                // mean of the ends' within j dt^2 / 12, and the mean
                // acceleration theirs within j dt / 4; a landing on rest
                // adds at most a quarter period of jerk. Bounds: half.
                let mean_v = (c.q[i] - p.q[i]) / dt();
                let ends_v = 0.5 * (c.qd[i] + p.qd[i]);
                self.note(
                    4,
                    (mean_v - ends_v).abs() / (0.5 * j * dt() * dt() + 1e-9),
                    at,
                );
                let mean_a = (c.qd[i] - p.qd[i]) / dt();
                let ends_a = 0.5 * (c.qdd[i] + p.qdd[i]);
                self.note(5, (mean_a - ends_a).abs() / (0.5 * j * dt() + 1e-9), at);
            }
        }
        self.history.push(c.q);
        let from = self.history.len().saturating_sub(4);
        let h: Vec<JointVector> = self.history[from..].to_vec();
        let m = h.len();
        let ticks = self.ticks;
        for i in 0..n {
            let limits = [lim.velocity[i], lim.acceleration[i], lim.jerk[i]];
            let d1 = |a: usize| (h[a][i] - h[a - 1][i]) / dt();
            let d2 = |a: usize| (d1(a) - d1(a - 1)) / dt();
            let d3 = |a: usize| (d2(a) - d2(a - 1)) / dt();
            let diffs = [
                (m >= 2).then(|| d1(m - 1)),
                (m >= 3).then(|| d2(m - 1)),
                (m >= 4).then(|| d3(m - 1)),
            ];
            for k in 0..3 {
                if let Some(d) = diffs[k] {
                    let at = || format!("tick {ticks} joint {i} {state:?}");
                    self.note(6 + k, d.abs() / limits[k], at);
                }
            }
        }
        self.prev = Some(c);
    }

    /// Fails with the worst ratio beyond its bound.
    fn assert_within(&self) {
        // Rounding only: Ruckig's own steps are exact to ~1e-9 relative.
        let bounds = [
            1.0 + 1e-9,
            1.0 + 1e-9,
            1.0 + 1e-6,
            1.0 + 1e-6,
            1.0,
            1.0,
            1.0 + 1e-6,
            1.0 + 1e-6,
            1.0 + 1e-3,
        ];
        for k in 0..9 {
            assert!(
                self.worst[k] <= bounds[k],
                "{} at {:.4} of its bound (at {})",
                NAMES[k],
                self.worst[k],
                self.worst_at[k]
            );
        }
    }
}

/// A robot driver that follows the command exactly, one state per tick,
/// or holds still where it is (a silent one sends nothing).
struct Driver {
    sequence: u64,
    q: JointVector,
    qd: JointVector,
}

impl Driver {
    fn state(&mut self, dof: usize, stamp_ns: u64) -> JointState {
        self.sequence += 1;
        let mut s = JointState {
            joint_count: dof as u32,
            sequence: self.sequence,
            stamp_ns,
            valid: STATE_POSITION | STATE_VELOCITY,
            ..JointState::default()
        };
        for i in 0..dof {
            s.position[i] = self.q[i];
            s.velocity[i] = self.qd[i];
        }
        s
    }

    fn follow(&mut self, core: &ControlCore) {
        if core.publishing() {
            let c = Carried::of(core);
            self.q = c.q;
            self.qd = c.qd;
        }
    }
}

/// A core, its driver (with feedback `state`), the checker and the clock.
struct Rig {
    core: ControlCore,
    driver: Option<Driver>,
    check: Checker,
    k: u64,
    /// The deadline of the next tick.
    now: Nanos,
    silent: bool,
    /// How late the next tick wakes (a stall).
    late: Nanos,
    seq: u64,
    resets: u64,
    stalls: u64,
}

impl Rig {
    fn new(model: &Model, cfg: CoreConfig, start: JointVector) -> Rig {
        let feedback = cfg.feedback.mode == Feedback::State;
        let core = ControlCore::new(model.clone(), cfg, start);
        Rig {
            driver: feedback.then(|| Driver {
                sequence: 0,
                q: start,
                qd: JointVector::zeros(),
            }),
            core,
            check: Checker::new(),
            k: 0,
            now: Nanos::from_secs(1),
            silent: false,
            late: Nanos::ZERO,
            seq: 0,
            resets: 0,
            stalls: 0,
        }
    }

    /// A target taken at the next tick's wake-up (late after a stall).
    fn offer(&mut self, mut t: Target) -> bool {
        self.seq += 1;
        t.sequence = self.seq;
        t.send_time_ns = self.now.as_nanos();
        self.core.offer(&t, self.now + self.late).is_ok()
    }

    /// The controller stops for `late` (longer than the state timeout: a
    /// stall of its own) while it sleeps to its next deadline: it wakes
    /// `late` for that deadline, then skips to the grid, as the shell's
    /// schedule does. The arm holds its last command, at rest.
    fn stall(&mut self, late: Nanos) {
        self.late = late;
        if let Some(d) = self.driver.as_mut() {
            d.qd = JointVector::zeros();
        }
    }

    fn tick(&mut self) {
        let publishing = self.core.publishing();
        let dof = self.core.model().dof();
        let wake = self.now + std::mem::take(&mut self.late);
        if let Some(d) = self.driver.as_mut() {
            if !self.silent {
                let s = d.state(dof, wake.as_nanos());
                self.core.offer_state(&s, wake);
            }
        }
        self.core.tick(&Tick {
            tick: self.k,
            deadline: self.now,
            wake,
            stop: false,
        });
        if wake > self.now {
            // The deadlines passed over.
            self.now += period() * ((wake - self.now) / period());
        }
        let resets = self.core.counters().resets;
        let resynced = resets != self.resets || (!publishing && self.core.publishing());
        self.resets = resets;
        let stalls = self.core.counters().stalls;
        if stalls != self.stalls {
            self.stalls = stalls;
            // With feedback the command went on from the arm, at rest
            // where it held; open loop, from itself.
            if let Some(d) = self.driver.as_ref() {
                self.check.rebase(&d.q, &JointVector::zeros());
            }
        }
        if resynced {
            // The command went on from the measured state (taken before
            // this tick): continuity is with that, not the last command.
            let d = self.driver.as_ref().expect("resync needs a driver");
            let (q, qd) = (d.q, d.qd);
            self.check.rebase(&q, &qd);
        }
        self.check.push(&self.core);
        if let Some(d) = self.driver.as_mut() {
            d.follow(&self.core);
        }
        self.k += 1;
        self.now += period();
    }

    fn run(&mut self, ticks: u64) {
        for _ in 0..ticks {
            self.tick();
        }
    }

    /// Ticks until `until` holds (at most `limit` ticks); whether it did.
    fn run_until(&mut self, limit: u64, until: impl Fn(&ControlCore) -> bool) -> bool {
        for _ in 0..limit {
            self.tick();
            if until(&self.core) {
                return true;
            }
        }
        false
    }
}

fn feedback_cfg() -> CoreConfig {
    CoreConfig {
        feedback: FeedbackConfig {
            mode: Feedback::State,
            ..FeedbackConfig::default()
        },
        ..CoreConfig::default()
    }
}

fn at_rest(core: &ControlCore) -> bool {
    core.command().qdot.iter().all(|&v| v == 0.0) && core.command().qddot.iter().all(|&a| a == 0.0)
}

/// A random command of any kind.
fn random_command(model: &Model, rng: &mut SplitMix64) -> Target {
    let n = model.dof();
    match (rng.next_f64() * 9.0) as u32 {
        0 | 1 => {
            let tip = model.tip(&model.random_configuration(rng));
            let p = tip.p * if rng.next_f64() < 0.15 { 1.5 } else { 1.0 };
            match Goal::pose_of(&tip) {
                Goal::Pose { orientation: o, .. } if rng.next_f64() < 0.5 => {
                    Target::pose(0, 0, [p.x, p.y, p.z], [o.w, o.i, o.j, o.k])
                }
                _ => Target::position(0, 0, [p.x, p.y, p.z]),
            }
        }
        2 => {
            let q = model.random_configuration(rng);
            Target::joints(0, 0, &q.as_slice()[..n])
        }
        3 => {
            let s = model.length_scale();
            let mut tw = [0.0; 6];
            for (i, x) in tw.iter_mut().enumerate() {
                *x = (rng.next_f64() - 0.5) * 2.0 * if i < 3 { s } else { 1.0 };
            }
            let task = [Task::Pose, Task::Position][(rng.next_f64() * 2.0) as usize];
            let frame = [Frame::Tool, Frame::Base][(rng.next_f64() * 2.0) as usize];
            Target::twist(0, 0, task, frame, tw, 20_000_000)
        }
        4 => {
            let qd: Vec<f64> = (0..n)
                .map(|_| (rng.next_f64() - 0.5) * 6.0 * std::f64::consts::PI)
                .collect();
            Target::jog(0, 0, &qd, (rng.next_f64() * 60e6) as u64 + 1_000_000)
        }
        5 => Target::of_kind(Kind::Halt, 0, 0),
        6 => Target::speed_override(0, 0, (rng.next_f64() * 1.2).clamp(0.01, 1.0)),
        7 => Target::of_kind(Kind::Resume, 0, 0),
        _ => Target::of_kind(Kind::Reset, 0, 0),
    }
}

/// Random commands at random ticks; with a driver, random silences (a
/// fault), resets, and stalls of the controller's own; then rest.
fn drive(model: &Model, cfg: CoreConfig, seed: u64, commands: usize) -> Checker {
    drive_and_end(model, cfg, seed, commands, true)
}

/// [`drive`]; `rest`: the arm must come to rest at the end.
fn drive_and_end(
    model: &Model,
    cfg: CoreConfig,
    seed: u64,
    commands: usize,
    rest: bool,
) -> Checker {
    let mut rng = SplitMix64::new(seed);
    let mut rig = Rig::new(model, cfg, model.ready());
    let feedback = rig.driver.is_some();
    rig.run(3);
    for _ in 0..commands {
        let t = random_command(model, &mut rng);
        let stream = matches!(t.check(), Ok(Kind::Twist | Kind::Jog));
        rig.offer(t);
        let ticks = (rng.next_f64() * 300.0) as u64;
        for j in 0..ticks {
            if stream && j % 10 == 0 && j < ticks / 2 {
                rig.offer(t);
            }
            // A client that resumes as soon as it sees the halt complete,
            // or while it brakes.
            if rig.core.state() == ControllerState::Halting && rng.next_f64() < 0.02 {
                rig.offer(Target::of_kind(Kind::Resume, 0, 0));
            }
            if rng.next_f64() < 0.0005 {
                // The controller's own stall, 60 ms to 2 s.
                rig.stall(Nanos::from_nanos((60e6 + rng.next_f64() * 2e9) as u64));
            }
            if feedback && rng.next_f64() < 0.002 {
                // The driver goes silent past the state timeout, then back.
                rig.silent = true;
                rig.run(60);
                rig.silent = false;
            }
            if feedback && rig.core.state() == ControllerState::Fault && rng.next_f64() < 0.05 {
                rig.offer(Target::of_kind(Kind::Reset, 0, 0));
            }
            rig.tick();
        }
    }
    rig.offer(Target::of_kind(Kind::Resume, 0, 0));
    rig.offer(Target::speed_override(0, 0, 1.0));
    if !rest {
        rig.run(2000);
        assert_eq!(
            rig.core.smoother().errors(),
            0,
            "the generator refused a step"
        );
        return rig.check;
    }
    let mut still = 0;
    for _ in 0..120_000 {
        rig.tick();
        let done = !matches!(
            rig.core.state(),
            ControllerState::Tracking | ControllerState::Halting
        );
        still = if done && at_rest(&rig.core) {
            still + 1
        } else {
            0
        };
        if still == 100 {
            break;
        }
    }
    assert_eq!(
        still,
        100,
        "not at rest at the end: {:?}, mode {:?}, {:?}, qdot {:?}",
        rig.core.state(),
        rig.core.mode(),
        rig.core.counters(),
        &rig.core.command().qdot[..model.dof()]
    );
    assert_eq!(
        rig.core.smoother().errors(),
        0,
        "the generator refused a step"
    );
    rig.check
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn every_mode_ended_every_way_keeps_the_carried_state_within_the_limits(
        seed in any::<u64>(),
        feedback in any::<bool>(),
        scale in prop_oneof![Just(1.0), Just(0.1), Just(10.0)],
    ) {
        let model = Model::seed_arm();
        let cfg = CoreConfig {
            velocity_scale: scale,
            ..if feedback { feedback_cfg() } else { CoreConfig::default() }
        };
        drive(&model, cfg, seed, 14).assert_within();
    }
}

/// A joints goal under `override_`, halted after `halt_after` ticks.
fn halted_joint_goal(override_: f64, halt_after: u64) -> Rig {
    let model = Model::seed_arm();
    let mut rig = Rig::new(&model, CoreConfig::default(), model.ready());
    rig.offer(Target::speed_override(0, 0, override_));
    let mut goal = model.ready();
    for i in 0..model.dof() {
        goal[i] += 0.8;
    }
    model.clamp(&mut goal);
    rig.offer(Target::joints(0, 0, &goal.as_slice()[..model.dof()]));
    rig.run(halt_after);
    rig.offer(Target::of_kind(Kind::Halt, 0, 0));
    rig
}

#[test]
fn a_resume_in_the_tick_the_halt_completes_keeps_the_jerk_limit() {
    for override_ in [0.05, 0.1, 0.3, 1.0] {
        for halt_after in [150, 400, 900] {
            // The tick the halt completes, from a first run (the core is
            // deterministic); then the resume offered for that tick and
            // the ticks around it.
            let mut first = halted_joint_goal(override_, halt_after);
            assert!(first.run_until(20_000, |c| c.state() == ControllerState::Halted));
            let halted_tick = first.k - 1;
            for resume_at in halted_tick - 2..=halted_tick + 1 {
                let mut rig = halted_joint_goal(override_, halt_after);
                while rig.k < resume_at {
                    rig.tick();
                }
                rig.offer(Target::of_kind(Kind::Resume, 0, 0));
                assert!(rig.run_until(60_000, |c| matches!(
                    c.state(),
                    ControllerState::Holding | ControllerState::Converged
                )));
                rig.check.assert_within();
            }
        }
    }
}

#[test]
fn the_end_of_a_stream_timeout_brake_keeps_the_jerk_limit() {
    let model = Model::seed_arm();
    for (speed, scale) in [(0.2, 1.0), (1.0, 1.0), (3.0, 1.0), (0.2, 0.1), (1.0, 0.1)] {
        let cfg = CoreConfig {
            velocity_scale: scale,
            ..CoreConfig::default()
        };
        let mut rig = Rig::new(&model, cfg, model.ready());
        // A different speed per joint: their brakes end in different ticks,
        // some with the acceleration at its landing bound.
        let qd: Vec<f64> = (0..model.dof())
            .map(|i| speed * (1.0 + 0.37 * i as f64))
            .collect();
        rig.offer(Target::jog(0, 0, &qd, 200_000_000));
        rig.run(100);
        assert!(rig.run_until(20_000, |c| c.state() == ControllerState::Holding));
        assert!(rig.core.counters().stream_timeouts >= 1);
        rig.run(50);
        rig.check.assert_within();
    }
}

/// A driver whose arm moves at `qd` at posture `q` when the controller
/// first hears of it (or resets).
fn measured(
    dof: usize,
    sequence: u64,
    stamp: u64,
    q: &JointVector,
    qd: &JointVector,
) -> JointState {
    let mut s = JointState {
        joint_count: dof as u32,
        sequence,
        stamp_ns: stamp,
        valid: STATE_POSITION | STATE_VELOCITY,
        ..JointState::default()
    };
    for i in 0..dof {
        s.position[i] = q[i];
        s.velocity[i] = qd[i];
    }
    s
}

#[test]
fn a_first_state_at_a_limit_moving_outward_is_a_fault_that_sends_nothing() {
    let model = Model::seed_arm();
    let n = model.dof();
    let mut core = ControlCore::new(model.clone(), feedback_cfg(), model.ready());
    let mut q = model.ready();
    q[2] = model.upper_limits()[2];
    let mut qd = JointVector::zeros();
    qd[2] = 3.0;
    let t0 = Nanos::from_secs(1);
    core.offer_state(&measured(n, 1, t0.as_nanos(), &q, &qd), t0);
    core.tick(&Tick::at(0, t0));
    assert_eq!(core.state(), ControllerState::Fault);
    assert_eq!(core.fault_reason(), Some(FaultReason::CannotStop));
    assert!(!core.publishing(), "no command the arm could not follow");
    // The arm came to rest inside its limits: a reset starts from it.
    q[2] -= 0.1;
    let qd = JointVector::zeros();
    let t1 = t0 + period();
    core.offer_state(&measured(n, 2, t1.as_nanos(), &q, &qd), t1);
    core.offer(&Target::of_kind(Kind::Reset, 1, t1.as_nanos()), t1)
        .expect("a reset from a state that can stop");
    core.tick(&Tick::at(1, t1));
    assert_eq!(core.state(), ControllerState::Holding);
    assert!(core.publishing());
    assert_eq!(core.command().q[2], q[2]);
}

#[test]
fn a_reset_at_a_limit_moving_outward_is_refused_and_the_brake_goes_on() {
    let model = Model::seed_arm();
    let n = model.dof();
    let mut rig = Rig::new(&model, feedback_cfg(), model.ready());
    rig.run(5);
    // The driver goes silent: fault.
    rig.silent = true;
    assert!(rig.run_until(200, |c| c.state() == ControllerState::Fault));
    rig.silent = false;
    // It comes back with the arm at a limit, moving outward fast.
    let mut q = model.ready();
    q[1] = model.lower_limits()[1];
    let mut qd = JointVector::zeros();
    qd[1] = -3.0;
    let d = rig.driver.as_mut().unwrap();
    d.q = q;
    d.qd = qd;
    d.sequence += 1;
    let s = measured(n, d.sequence, rig.now.as_nanos(), &q, &qd);
    rig.core.offer_state(&s, rig.now);
    let refused = rig.core.offer(
        &Target::of_kind(Kind::Reset, 99, rig.now.as_nanos()),
        rig.now,
    );
    assert_eq!(refused, Err(rtik_shared_types::RejectReason::CannotStop));
    rig.core.tick(&Tick::at(rig.k, rig.now));
    assert_eq!(rig.core.state(), ControllerState::Fault);
    rig.check.push(&rig.core);
    rig.check.assert_within();
}

/// A rig running a joints goal from the ready posture, up to speed.
fn moving_fast(cfg: CoreConfig) -> Rig {
    let model = Model::seed_arm();
    let mut rig = Rig::new(&model, cfg, model.ready());
    rig.run(3);
    // The cone joints turn: the arm sweeps round, folding no further onto
    // itself (the collision guard would slow that).
    let mut goal = model.ready();
    for i in (0..model.dof()).step_by(2) {
        goal[i] -= 2.0;
    }
    model.clamp(&mut goal);
    assert!(rig.offer(Target::joints(0, 0, &goal.as_slice()[..model.dof()])));
    rig.run(400);
    let fast = rig
        .core
        .command()
        .qdot
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(fast > 1.0, "moving at {fast} rad/s");
    rig
}

#[test]
fn after_its_own_stall_the_controller_brakes_from_the_measured_state() {
    let mut rig = moving_fast(feedback_cfg());
    // Stopped for 2 s; the arm held its last command and came to rest; the
    // driver's numbers went on meanwhile.
    let held = Carried::of(&rig.core).q;
    rig.driver.as_mut().unwrap().sequence += 2000;
    rig.stall(Nanos::from_secs(2));
    rig.tick();
    assert_eq!(rig.core.state(), ControllerState::Fault);
    assert_eq!(rig.core.fault_reason(), Some(FaultReason::Stall));
    assert_eq!(rig.core.counters().stalls, 1);
    // Braking from the arm at rest, not from the 2 s old command.
    let c = rig.core.command();
    for i in 0..rig.core.model().dof() {
        assert_eq!(c.qdot[i], 0.0, "joint {i}");
        assert_eq!(c.q[i], held[i], "joint {i}");
    }
    rig.run(50);
    rig.check.assert_within();
    // A reset goes on from the arm.
    assert!(rig.offer(Target::of_kind(Kind::Reset, 0, 0)));
    rig.run(5);
    assert_eq!(rig.core.state(), ControllerState::Holding);
}

#[test]
fn without_feedback_a_stall_is_counted_and_the_command_goes_on_from_itself() {
    let mut rig = moving_fast(CoreConfig::default());
    let before = Carried::of(&rig.core);
    rig.stall(Nanos::from_secs(2));
    rig.tick();
    assert_eq!(rig.core.counters().stalls, 1);
    assert_eq!(rig.core.last_stall(), Nanos::from_nanos(2_001_000_000));
    // Open loop it cannot know what the arm did: one period on from its
    // own command (the checker saw no rebase: continuity per tick).
    let after = Carried::of(&rig.core);
    assert!(after
        .qd
        .iter()
        .zip(before.qd.iter())
        .any(|(a, b)| a != &0.0 && b != &0.0));
    assert!(rig.run_until(20_000, |c| c.state() == ControllerState::Converged));
    rig.check.assert_within();
}

#[test]
fn a_stall_at_any_point_of_a_goal_never_wedges_it() {
    let model = Model::seed_arm();
    let goal = Target::position(0, 0, [20.0, 20.0, 20.0]);
    for feedback in [false, true] {
        let cfg = if feedback {
            feedback_cfg()
        } else {
            CoreConfig::default()
        };
        let mut first = Rig::new(&model, cfg, model.ready());
        first.run(3);
        first.offer(goal);
        assert!(first.run_until(20_000, |c| c.state() == ControllerState::Converged));
        let converged_at = first.k;
        for stall_at in (4..converged_at + 5).step_by(37) {
            let mut rig = Rig::new(&model, cfg, model.ready());
            rig.run(3);
            rig.offer(goal);
            while rig.k < stall_at {
                rig.tick();
            }
            rig.stall(Nanos::from_millis(100));
            rig.tick();
            if feedback {
                assert_eq!(rig.core.fault_reason(), Some(FaultReason::Stall));
                assert!(rig.offer(Target::of_kind(Kind::Reset, 0, 0)));
                rig.run(2);
                assert!(rig.offer(goal), "the goal again after the reset");
            }
            assert!(
                rig.run_until(40_000, |c| c.state() == ControllerState::Converged),
                "stalled at tick {stall_at} (feedback {feedback}): {:?}",
                rig.core.state()
            );
            rig.check.assert_within();
        }
    }
}

#[test]
fn repeated_stalls_while_a_goal_runs_never_wedge_it() {
    let model = Model::seed_arm();
    let tip = model.tip_position(&model.ready());
    let near = [tip.x + 0.01, tip.y - 0.02, tip.z];
    for (k, goal) in [
        [20.0, 20.0, 20.0],
        [-10.0, 25.0, 30.0],
        [30.0, -5.0, 10.0],
        near,
    ]
    .into_iter()
    .enumerate()
    {
        for offset in [0, 5, 13, 27] {
            let mut rig = Rig::new(&model, CoreConfig::default(), model.ready());
            rig.run(3 + offset);
            rig.offer(Target::position(0, 0, goal));
            // 60 ms stopped every 100 ms, 30 times, as a loaded machine would.
            for _ in 0..30 {
                rig.run(40);
                rig.stall(Nanos::from_millis(60));
            }
            assert!(
                rig.run_until(40_000, |c| c.state() == ControllerState::Converged),
                "goal {k}: {:?} mode {:?} progress {} of {}",
                rig.core.state(),
                rig.core.mode(),
                rig.core.progress().position(),
                rig.core.progress().length()
            );
            rig.check.assert_within();
        }
    }
}

#[test]
fn stalls_during_a_stream_of_goals_then_a_goal_never_wedge_it() {
    let model = Model::seed_arm();
    let mut rng = SplitMix64::new(99);
    for case in 0..40 {
        let mut rig = Rig::new(&model, CoreConfig::default(), model.ready());
        rig.run(3);
        let c = [
            20.0 + 10.0 * rng.next_f64(),
            5.0 * rng.next_f64(),
            25.0 + 5.0 * rng.next_f64(),
        ];
        let r = 2.0 + 3.0 * rng.next_f64();
        rig.offer(Target::position(0, 0, [c[0] + r, c[1], c[2]]));
        assert!(rig.run_until(20_000, |c| c.state() == ControllerState::Converged));
        // A circle streamed at 100 Hz, then one goal, with stalls of 60 ms
        // every 100 ms from a random point on.
        let stall_from = (rng.next_f64() * 600.0) as u64;
        let mut k = 0u64;
        let total = 500 + (rng.next_f64() * 300.0) as u64;
        while k < total + 3000 {
            if k < total && k.is_multiple_of(10) {
                let a = k as f64 * 1e-3 * 2.0;
                rig.offer(Target::position(
                    0,
                    0,
                    [c[0] + r * a.cos(), c[1] + r * a.sin(), c[2]],
                ));
            }
            if k == total {
                rig.offer(Target::position(0, 0, [c[0] + r, c[1], c[2]]));
            }
            if k >= stall_from && (k - stall_from).is_multiple_of(40) && k < stall_from + 1200 {
                rig.stall(Nanos::from_millis(60));
            }
            rig.tick();
            k += 1;
        }
        assert!(
            rig.run_until(40_000, |c| c.state() == ControllerState::Converged),
            "case {case}: {:?} error {}",
            rig.core.state(),
            rig.core.command().position_error
        );
        rig.check.assert_within();
    }
}

/// A value log-uniform in [lo, hi].
fn log_uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    (lo.ln() + rng.next_f64() * (hi.ln() - lo.ln())).exp()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    /// Limits anywhere in their allowed ranges, the jerk at most
    /// `MAX_JERK_PER_ACCELERATION` times the acceleration (beyond it, and
    /// above the jerk range's top, the trajectory generator refused steps:
    /// 40 of 532 motions at 4000 times, none of 2566 at 2000, measured with
    /// this harness).
    #[test]
    fn limits_anywhere_in_their_allowed_ranges_are_kept(seed in any::<u64>(), feedback in any::<bool>()) {
        use rtik_kinematics::{LIMIT_RANGE_ACCELERATION as A, LIMIT_RANGE_JERK as J, LIMIT_RANGE_VELOCITY as V};
        let mut rng = SplitMix64::new(seed ^ 0x5eed);
        let model = Model::seed_arm();
        let base = if feedback { feedback_cfg() } else { CoreConfig::default() };
        let acceleration = log_uniform(&mut rng, A.0, A.1);
        let cfg = CoreConfig {
            joint_velocity: log_uniform(&mut rng, V.0, V.1),
            joint_acceleration: acceleration,
            joint_jerk: log_uniform(&mut rng, J.0, J.1)
                .min(rtik_control::MAX_JERK_PER_ACCELERATION * acceleration),
            ..base
        };
        // Slow limits take hours to end a motion: the limits are checked,
        // not the time to rest.
        drive_and_end(&model, cfg, seed, 6, false).assert_within();
    }
}

/// A case the property test above found: with feedback, a reset taken
/// while the driver went silent went on from the state of the tick before,
/// where the arm was a period earlier, and the command's `q` jumped back
/// against its `qdot` (1240 times the bound).
#[test]
fn a_reset_while_the_driver_is_silent_in_a_random_run_keeps_the_limits() {
    let model = Model::seed_arm();
    drive(&model, feedback_cfg(), 1267025014861795962, 14).assert_within();
}

#[test]
fn a_reset_waits_for_a_state_that_came_for_its_tick() {
    let mut rig = moving_fast(feedback_cfg());
    let resets = rig.core.counters().resets;
    // The last state came for the tick before; the driver is silent now.
    rig.silent = true;
    let now = rig.now;
    assert!(rig.offer(Target::of_kind(Kind::Reset, 0, now.as_nanos())));
    rig.run(3);
    assert_eq!(
        rig.core.counters().resets,
        resets,
        "went on from an old state"
    );
    assert_eq!(rig.core.state(), ControllerState::Tracking);
    // The next state is the arm's as it is: the reset is done from it, and
    // the command goes on from there with no jump.
    rig.silent = false;
    rig.run(1);
    assert_eq!(rig.core.counters().resets, resets + 1);
    assert_eq!(rig.core.state(), ControllerState::Holding);
    rig.run(2000);
    rig.check.assert_within();
}
