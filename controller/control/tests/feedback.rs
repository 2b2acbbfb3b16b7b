//! Joint-state feedback in the pure core, tick by tick on a simulated clock:
//! the wait for the first state, each watchdog reason, the fault's braking,
//! reset and the automatic resync. The "robot" here is a perfect follower
//! (measured = the last command) unless a test moves it.

#![allow(clippy::needless_range_loop)]

use nalgebra::Vector3;
use rtik_control::{ControlCore, CoreConfig, FeedbackConfig, Nanos, Tick};
use rtik_kinematics::{JointVector, Model};
use rtik_shared_types::{
    ControllerState as S, FaultReason as F, Feedback, JointState, Kind, RejectReason as R, Target,
    STATE_POSITION, STATE_VELOCITY,
};

const PERIOD: Nanos = Nanos::from_millis(1);

struct Robot {
    core: ControlCore,
    k: u64,
    /// The measured posture the "driver" publishes.
    q: JointVector,
    sequence: u64,
    /// The command's positions of the last tick (None before the first
    /// published one).
    last: Option<JointVector>,
    /// Resets counted before the last tick.
    resets: u64,
    /// The last sample's stamp.
    stamp: u64,
}

fn config(f: impl FnOnce(&mut FeedbackConfig)) -> CoreConfig {
    let mut cfg = CoreConfig::default();
    cfg.feedback.mode = Feedback::State;
    f(&mut cfg.feedback);
    cfg
}

impl Robot {
    /// The seed arm, the core started from home, the driver's arm at
    /// `measured`.
    fn new(cfg: CoreConfig, measured: JointVector) -> Robot {
        let arm = Model::seed_arm();
        let home = arm.home();
        Robot {
            core: ControlCore::new(arm, cfg, home),
            k: 0,
            q: measured,
            sequence: 0,
            last: None,
            resets: 0,
            stamp: 0,
        }
    }

    fn now(&self) -> Nanos {
        PERIOD * self.k
    }

    fn sample(&mut self) -> JointState {
        self.sequence += 1;
        let mut s = JointState {
            joint_count: 8,
            sequence: self.sequence,
            stamp_ns: self.now().as_nanos().max(self.stamp + 1),
            valid: STATE_POSITION,
            ..JointState::default()
        };
        s.position[..8].copy_from_slice(&self.q.as_slice()[..8]);
        self.stamp = s.stamp_ns;
        s
    }

    fn offer(&mut self, t: Target) -> Result<(), R> {
        let now = self.now();
        self.core.offer(&t, now)
    }

    /// One tick after the state `s` (if any) came; checks that a published
    /// command never moves further in a period than the velocity limit
    /// allows (no jump), and returns whether it was published.
    fn tick_with(&mut self, s: Option<JointState>) -> bool {
        let now = self.now();
        if let Some(s) = s {
            self.core.offer_state(&s, now);
        }
        let out = self.core.tick(&Tick::at(self.k, now));
        self.k += 1;
        if !out.publish {
            return false;
        }
        let c = *self.core.command();
        let l = *self.core.smoother().limits();
        let mut q = JointVector::zeros();
        for i in 0..8 {
            assert!(c.q[i].is_finite() && c.qdot[i].is_finite());
            assert!(c.qdot[i].abs() <= l.velocity[i] * (1.0 + 1e-9));
            q[i] = c.q[i];
        }
        if let Some(last) = self.last {
            // A reset may move the command onto the measured posture; every
            // other step stays within the velocity limit.
            if self.core.counters().resets == self.resets {
                for i in 0..8 {
                    let step = (q[i] - last[i]).abs();
                    assert!(
                        step <= l.velocity[i] * 1e-3 * (1.0 + 1e-9),
                        "tick {}: joint {i} jumped {step}",
                        self.k
                    );
                }
            }
        }
        self.last = Some(q);
        self.resets = self.core.counters().resets;
        true
    }

    /// A tick with a fresh state, the arm following the command exactly.
    fn follow(&mut self) -> bool {
        let s = self.sample();
        let published = self.tick_with(Some(s));
        if published {
            for i in 0..8 {
                self.q[i] = self.core.command().q[i];
            }
        }
        published
    }

    fn follow_for(&mut self, ticks: u64) {
        for _ in 0..ticks {
            self.follow();
        }
    }

    fn status(&mut self) -> rtik_shared_types::Status {
        let now = self.now();
        *self.core.peek_status(now)
    }
}

fn ready() -> JointVector {
    Model::seed_arm().ready()
}

#[test]
fn it_waits_for_the_first_state_and_starts_from_it() {
    let mut r = Robot::new(config(|_| {}), ready());
    assert_eq!(r.core.state(), S::Waiting);
    assert!(!r.core.publishing());
    // No state: no command, and a motion is refused (no_state).
    for _ in 0..100 {
        assert!(!r.tick_with(None), "no command before the first state");
    }
    assert_eq!(r.core.state(), S::Waiting, "waiting has no timeout");
    let goal = Target::joints(1, 0, &[0.0; 8]);
    assert_eq!(r.offer(goal), Err(R::NoState));
    // The first state: the first command is that posture, at rest.
    assert!(r.follow());
    assert_eq!(r.core.state(), S::Holding);
    let c = *r.core.command();
    assert_eq!(
        &c.q[..8],
        &ready().as_slice()[..8],
        "first command = measured"
    );
    assert!(c.qdot[..8].iter().all(|v| *v == 0.0));
    let st = r.status();
    assert_eq!((st.feedback, st.faults, st.resets), (1, 0, 0));
    assert_eq!(st.state_sequence, 1);
}

#[test]
fn a_goal_is_reached_from_the_measured_posture() {
    let mut r = Robot::new(config(|_| {}), ready());
    r.follow();
    let tip = r.core.model().tip_position(&ready()) + Vector3::new(2.0, -1.0, 1.0);
    r.offer(Target::position(1, 0, [tip.x, tip.y, tip.z]))
        .unwrap();
    let mut ticks = 0;
    while r.core.state() != S::Converged {
        r.follow();
        ticks += 1;
        assert!(ticks < 20_000, "no convergence in 20 s simulated");
    }
    let reached = r.core.model().tip_position(&r.q);
    assert!((reached - tip).norm() < 1e-5, "{}", (reached - tip).norm());
    assert_eq!(r.core.counters().faults, 0);
}

/// Runs to holding, moving, then applies `fault` and checks the reason,
/// the count and that the command brakes to rest and holds.
fn trips(cfg: CoreConfig, want: F, fault: impl Fn(&mut Robot) -> Option<JointState>) -> Robot {
    let mut r = Robot::new(cfg, ready());
    r.follow_for(10);
    // Moving fast, so the fault has something to brake.
    let mut q = ready();
    q[1] += 1.0;
    r.offer(Target::joints(1, 0, &q.as_slice()[..8])).unwrap();
    r.follow_for(300);
    assert!(
        r.core.smoother().qd().norm() > 0.1,
        "moving when the fault comes"
    );
    let mut ticks = 0;
    while r.core.state() != S::Fault {
        let s = fault(&mut r);
        r.tick_with(s);
        ticks += 1;
        assert!(ticks < 1_000, "no {want:?} fault within 1000 ticks");
    }
    let st = r.status();
    assert_eq!(st.fault_reason, want as u32, "reason");
    assert_eq!(st.faults, 1);
    // Braked to rest within the limits (tick_with checks each step), then
    // held; a motion is refused until reset.
    for _ in 0..2_000 {
        r.tick_with(None);
    }
    assert!(r.core.smoother().at_rest(), "at rest after braking");
    assert_eq!(r.core.state(), S::Fault);
    let held = *r.core.q();
    r.tick_with(None);
    assert_eq!(r.core.q(), &held, "holds");
    assert_eq!(r.offer(Target::joints(2, 0, &[0.0; 8])), Err(R::Faulted));
    r
}

#[test]
fn a_silent_driver_faults_no_state_after_the_timeout() {
    let cfg = config(|f| f.state_timeout_periods = 20);
    let mut r = Robot::new(cfg, ready());
    r.follow_for(10);
    for k in 0..20 {
        r.tick_with(None);
        assert_ne!(r.core.state(), S::Fault, "not before 20 periods ({k})");
    }
    r.tick_with(None);
    assert_eq!(r.core.state(), S::Fault);
    trips(cfg, F::NoState, |_| None);
}

#[test]
fn a_delayed_state_faults_delayed() {
    let cfg = config(|f| f.max_state_age_periods = 5);
    // The driver's samples come later and later: each stamped 1 ns after
    // the one before, so its age grows by a period a tick.
    trips(cfg, F::Delayed, |r| {
        let prev = r.stamp;
        let mut s = r.sample();
        s.stamp_ns = prev + 1;
        r.stamp = prev + 1;
        Some(s)
    });
}

#[test]
fn missing_samples_are_counted_and_too_many_in_a_row_fault_dropped() {
    let cfg = config(|f| f.max_missed_states = 3);
    let mut r = Robot::new(cfg, ready());
    r.follow_for(5);
    // Three missing: counted, no fault.
    r.sequence += 3;
    r.follow();
    assert_eq!(r.status().states_missed, 3);
    assert_ne!(r.core.state(), S::Fault);
    // A restarted driver numbers from 1 again: not a gap.
    r.sequence = 0;
    r.follow_for(3);
    assert_eq!(r.status().states_missed, 3);
    assert_ne!(r.core.state(), S::Fault);
    let mut r = trips(cfg, F::Dropped, |r| {
        r.sequence += 4;
        Some(r.sample())
    });
    assert!(r.status().states_missed >= 4);
}

#[test]
fn a_repeated_sample_faults_frozen_and_is_not_taken() {
    let cfg = config(|_| {});
    let mut r = trips(cfg, F::Frozen, |r| {
        let mut s = r.sample();
        s.stamp_ns = (r.now() - PERIOD).as_nanos(); // the previous sample's stamp
        Some(s)
    });
    assert!(r.status().states_rejected >= 1);
}

#[test]
fn a_stamp_going_backwards_faults_stamp_backwards() {
    trips(config(|_| {}), F::StampBackwards, |r| {
        let mut s = r.sample();
        s.stamp_ns = (r.now() - PERIOD * 10).as_nanos();
        Some(s)
    });
}

#[test]
fn a_state_stamped_ahead_faults_stamp_ahead_and_a_fresh_state_and_reset_recover() {
    // 2^64 - 10 (a wedge for good if kept), 10 s ahead (a wedge for 10 s).
    for ahead in [u64::MAX - 10, 10_000_000_000] {
        let mut r = trips(config(|_| {}), F::StampAhead, |r| {
            let mut s = r.sample();
            s.stamp_ns = r.now().as_nanos().saturating_add(ahead);
            Some(s)
        });
        // It never became the reference: the driver's true states after it
        // are taken, not `stamp_backwards`, and a reset goes on from them.
        for _ in 0..3 {
            let s = r.sample();
            r.tick_with(Some(s));
        }
        assert_eq!(r.status().fault_reason, F::StampAhead as u32);
        r.offer(Target::of_kind(Kind::Reset, 9, 0)).unwrap();
        r.follow_for(3);
        assert_eq!(r.core.state(), S::Holding, "{ahead} ns ahead: recovered");
    }
}

#[test]
fn a_nan_position_or_velocity_faults_non_finite() {
    trips(config(|_| {}), F::NonFinite, |r| {
        let mut s = r.sample();
        s.position[3] = f64::NAN;
        Some(s)
    });
    trips(config(|_| {}), F::NonFinite, |r| {
        let mut s = r.sample();
        s.valid |= STATE_VELOCITY;
        s.velocity[0] = f64::INFINITY;
        Some(s)
    });
}

#[test]
fn a_position_beyond_the_limits_faults_out_of_limits() {
    trips(config(|_| {}), F::OutOfLimits, |r| {
        let mut s = r.sample();
        s.position[2] = r.core.model().upper_limits()[2] + 0.02;
        Some(s)
    });
}

#[test]
fn an_arm_moved_away_faults_diverged_and_reset_goes_on_from_where_it_is() {
    let cfg = config(|f| f.resync_bound = 0.1);
    let mut r = trips(cfg, F::Diverged, |r| {
        r.q[4] += 0.01; // someone pushes joint 5 away, 0.01 rad a tick
        Some(r.sample())
    });
    // Reset refused while the driver is silent past the timeout...
    for _ in 0..60 {
        r.tick_with(None);
    }
    assert_eq!(r.offer(Target::of_kind(Kind::Reset, 3, 0)), Err(R::NoState));
    // ...taken with a fresh state: the command goes to the measured posture.
    let s = r.sample();
    r.tick_with(Some(s));
    r.offer(Target::of_kind(Kind::Reset, 4, 0)).unwrap();
    let s = r.sample();
    r.tick_with(Some(s));
    assert_eq!(r.core.state(), S::Holding);
    assert_eq!(
        &r.core.command().q[..8],
        &r.q.as_slice()[..8],
        "the command is the measured posture"
    );
    let st = r.status();
    assert_eq!((st.faults, st.resets), (1, 1));
    // And moves again from there.
    let mut goal = r.q;
    goal[0] += 0.2;
    r.offer(Target::joints(5, 0, &goal.as_slice()[..8]))
        .unwrap();
    for _ in 0..3_000 {
        r.follow();
    }
    assert_eq!(r.core.state(), S::Converged);
    assert!((r.q - goal).norm() < 1e-9);
}

#[test]
fn a_reset_is_refused_after_a_state_that_broke_a_check() {
    let mut r = trips(config(|_| {}), F::OutOfLimits, |r| {
        let mut s = r.sample();
        s.position[2] = r.core.model().upper_limits()[2] + 0.02;
        Some(s)
    });
    let mut s = r.sample();
    s.position[2] = r.core.model().upper_limits()[2] + 0.02;
    r.tick_with(Some(s));
    assert_eq!(r.offer(Target::of_kind(Kind::Reset, 9, 0)), Err(R::NoState));
    // Back within the limits (the arm moved back): taken.
    let s = r.sample();
    r.tick_with(Some(s));
    r.offer(Target::of_kind(Kind::Reset, 10, 0)).unwrap();
    r.follow();
    assert_eq!(r.core.state(), S::Holding);
}

#[test]
fn with_auto_resync_a_divergence_goes_on_from_the_measured_posture_at_once() {
    let cfg = config(|f| f.auto_resync = true);
    let mut r = Robot::new(cfg, ready());
    r.follow_for(10);
    let mut goal = ready();
    goal[1] += 0.5;
    r.offer(Target::joints(1, 0, &goal.as_slice()[..8]))
        .unwrap();
    r.follow_for(100);
    // A push: the measured posture leaves the command by 0.3 rad.
    r.q[5] += 0.3;
    let pushed = r.q;
    r.follow();
    assert_eq!(r.core.state(), S::Holding, "resynced, the motion dropped");
    let st = r.status();
    assert_eq!(
        (st.faults, st.resets, st.fault_reason),
        (1, 1, F::Diverged as u32)
    );
    assert_eq!(&r.core.command().q[..8], &pushed.as_slice()[..8]);
    // It takes motions at once.
    r.offer(Target::joints(2, 0, &goal.as_slice()[..8]))
        .unwrap();
    r.follow_for(3_000);
    assert_eq!(r.core.state(), S::Converged);
}

#[test]
fn open_loop_ignores_the_watchdog_and_a_reset_changes_nothing() {
    let arm = Model::seed_arm();
    let home = arm.home();
    let mut core = ControlCore::new(arm, CoreConfig::default(), home);
    assert_eq!(core.state(), S::Holding);
    assert!(core.publishing());
    core.offer(&Target::of_kind(Kind::Reset, 1, 0), Nanos::ZERO)
        .unwrap();
    for k in 0..200 {
        let out = core.tick(&Tick::at(k, PERIOD * k));
        assert!(out.publish);
    }
    assert_eq!(core.state(), S::Holding);
    assert_eq!(core.q(), &home);
    assert_eq!(core.counters().faults, 0);
}
