//! The control law as a pure step, driven tick by tick with a simulated
//! clock: holding, tracking, convergence, rejection, superseding,
//! unreachable targets, limits, staleness and determinism. No shared memory,
//! no sleeping.

use nalgebra::Vector3;
use rtik_control::{ControlCore, CoreConfig, Nanos, Tick};
use rtik_kinematics::{JointVector, Method, Model, StepOptions};
use rtik_shared_types::{ControllerState, RejectReason, Target, LAYOUT_VERSION};

const PERIOD: Nanos = Nanos::from_millis(1); // 1 kHz

fn core_at(start: JointVector) -> ControlCore {
    ControlCore::new(Model::seed_arm(), CoreConfig::default(), start)
}

/// Runs ticks `from..to`, checking the invariants every tick; returns the
/// number of the tick at which the state first became `until` (if any).
fn run(core: &mut ControlCore, from: u64, to: u64, until: Option<ControllerState>) -> Option<u64> {
    let arm = Model::seed_arm();
    let vmax = CoreConfig::default().joint_velocity;
    for k in from..to {
        core.tick(&Tick::at(k, PERIOD * k));
        let c = core.command();
        assert_eq!(c.tick, k);
        assert_eq!(c.joint_count, 8);
        for i in 0..8 {
            assert!(c.q[i].is_finite() && c.qdot[i].is_finite(), "tick {k}: NaN");
            assert!(
                c.q[i] >= arm.lower_limits()[i] && c.q[i] <= arm.upper_limits()[i],
                "tick {k}: joint {i} out of limits"
            );
            assert!(
                c.qdot[i].abs() <= vmax * (1.0 + 1e-9),
                "tick {k}: joint {i} at {} rad/s",
                c.qdot[i]
            );
        }
        if let Some(s) = until {
            if c.state == s as u32 {
                return Some(k);
            }
        }
    }
    None
}

fn state(core: &ControlCore) -> ControllerState {
    core.command().state().unwrap()
}

#[test]
fn before_the_first_target_it_holds_the_start_posture() {
    let start = Model::seed_ready();
    let mut core = core_at(start);
    run(&mut core, 0, 1000, None);
    assert_eq!(state(&core), ControllerState::Holding);
    assert_eq!(core.q(), &start);
    assert!(core.command().qdot.iter().all(|&v| v == 0.0));
    assert_eq!(core.command().target_sequence, 0);
}

#[test]
fn a_reachable_target_converges_and_then_the_arm_holds_still() {
    let mut core = core_at(Model::seed_ready());
    core.offer(&Target::position(5, 0, [20.0, 20.0, 20.0]), Nanos::ZERO)
        .unwrap();
    let at = run(&mut core, 0, 20_000, Some(ControllerState::Converged)).expect("converges");
    let c = *core.command();
    assert_eq!(c.target_sequence, 5);
    assert!(c.position_error < 1e-6, "{}", c.position_error);
    assert_eq!(c.orientation_error, 0.0, "a position target");
    assert!((Vector3::from(c.tip) - Vector3::new(20.0, 20.0, 20.0)).norm() < 1e-6);
    // It never moves on its own: thousands of ticks later, bit-identical q.
    let q = *core.q();
    run(&mut core, at + 1, at + 3000, None);
    assert_eq!(core.q(), &q);
    assert_eq!(state(&core), ControllerState::Converged);
    assert!(core.command().qdot.iter().all(|&v| v == 0.0));
}

#[test]
fn the_tip_follows_the_straight_path_within_the_configured_speed() {
    let arm = Model::seed_arm();
    let ready = arm.ready();
    let from = arm.tip_position(&ready);
    let to = Vector3::new(10.0, -30.0, 25.0);
    let speed = 20.0;
    let cfg = CoreConfig {
        cartesian_speed: speed,
        ..CoreConfig::default()
    };
    let mut core = ControlCore::new(arm, cfg, ready);
    core.offer(&Target::position(1, 0, to.into()), Nanos::ZERO)
        .unwrap();
    let length = (to - from).norm();
    let dir = (to - from) / length;
    // The path is time-optimal within its bounds (speed, acceleration 4 x
    // speed per second, jerk 40 x speed per second squared), starting and
    // ending at rest: it cruises at `speed` and takes L / v + v / a + a / j.
    let duration_ticks = ((length / speed + 0.25 + 0.1) * 1000.0) as u64;
    let (mut last, mut worst_off, mut top_speed, mut back) = (0.0, 0.0f64, 0.0f64, 0.0f64);
    let mut k = 0;
    while state(&core) != ControllerState::Converged {
        core.tick(&Tick::at(k, PERIOD * k));
        let tip = Vector3::from(core.command().tip);
        let along = (tip - from).dot(&dir);
        let off = ((tip - from) - dir * along).norm();
        worst_off = worst_off.max(off);
        top_speed = top_speed.max((along - last) * 1000.0);
        // The output re-plans toward the moving reference every tick and
        // may dither by a fraction of a millimetre-equivalent, no more.
        back = back.max(last - along);
        if k == duration_ticks / 2 {
            // Half way in time is half way along, less the output's lag.
            assert!(
                (along - length / 2.0).abs() < 0.05 * length,
                "tick {k}: {along} of {length}"
            );
        }
        last = along;
        k += 1;
        assert!(k < 20 * duration_ticks, "not converged after {k} ticks");
    }
    // The reference is on the line (the IK at each waypoint); the command
    // follows it, each joint on its own jerk-limited profile aiming a
    // stopping distance ahead of the reference, which takes the tip up to
    // 0.04 units (of a 56-unit reach) off the line (measured; 0.24 when it
    // aimed at the reference itself), and lets it dither back by < 1e-3.
    assert!(worst_off < 0.1, "{worst_off} off the line");
    assert!(back < 1e-3, "the tip went back by {back}");
    // The path's peak is `speed`; the command, catching up its lag, may
    // pass it by a little (measured 1.2%).
    assert!(top_speed <= speed * 1.05, "peak tip speed {top_speed}");
    assert!(
        k >= duration_ticks,
        "took {k} ticks, the path {duration_ticks}"
    );
    eprintln!("straight path: {k} ticks for a {duration_ticks}-tick path, {worst_off:.2e} off the line, back {back:.1e}, peak {top_speed:.2}");
}

#[test]
fn from_the_singular_home_posture_targets_still_converge() {
    // (The base's origin itself is no target: the tip would sit in the
    // base's motor, and the collision guard stops the arm short of it.)
    for t in [
        [20.0, 0.0, 10.0],
        [40.0, 13.0, 0.0],
        [0.0, 6.0, 32.0],
        [-50.0, 22.0, 5.0],
    ] {
        let mut core = core_at(JointVector::zeros());
        core.offer(&Target::position(1, 0, t), Nanos::ZERO).unwrap();
        assert!(
            run(&mut core, 0, 60_000, Some(ControllerState::Converged)).is_some(),
            "target {t:?}: {:?}, position error {}",
            state(&core),
            core.command().position_error
        );
    }
}

#[test]
fn an_unreachable_target_ends_at_the_nearest_point_and_holds() {
    let mut core = core_at(Model::seed_ready());
    let t = Vector3::new(56.0, 56.0, 56.0);
    core.offer(&Target::position(9, 0, t.into()), Nanos::ZERO)
        .unwrap();
    let at = run(&mut core, 0, 60_000, Some(ControllerState::Unreachable))
        .expect("reported unreachable");
    let c = *core.command();
    let nearest = t * (56.0 / t.norm());
    assert!(
        (Vector3::from(c.tip) - nearest).norm() < 1e-3,
        "{:?}",
        c.tip
    );
    assert!((c.position_error - (t.norm() - 56.0)).abs() < 1e-3);
    assert_eq!(c.orientation_error, 0.0);
    let q = *core.q();
    run(&mut core, at + 1, at + 1000, None);
    assert_eq!(core.q(), &q, "holds");
}

#[test]
fn invalid_targets_are_rejected_with_a_reason_and_the_last_valid_one_is_kept() {
    let mut core = core_at(Model::seed_ready());
    core.offer(&Target::position(1, 0, [20.0, 20.0, 20.0]), Nanos::ZERO)
        .unwrap();
    run(&mut core, 0, 10, None);
    let mut bad_version = Target::position(2, 0, [0.0, 0.0, 0.0]);
    bad_version.layout_version = LAYOUT_VERSION + 1;
    let mut bad_task = Target::position(3, 0, [0.0, 0.0, 0.0]);
    bad_task.task = 7;
    let mut bad_speed = Target::position(4, 0, [1.0, 1.0, 1.0]);
    bad_speed.max_speed = -1.0;
    let mut crawl = Target::position(10, 0, [1.0, 1.0, 1.0]);
    crawl.max_speed = 1e-300;
    let cases = [
        (
            Target::position(5, 0, [f64::NAN, 0.0, 0.0]),
            RejectReason::NonFinite,
        ),
        (
            Target::position(6, 0, [0.0, f64::INFINITY, 0.0]),
            RejectReason::NonFinite,
        ),
        (
            Target::pose(7, 0, [1.0, 2.0, 3.0], [1.0, 1.0, 0.0, 0.0]),
            RejectReason::NonUnitQuaternion,
        ),
        (
            Target::pose(8, 0, [1.0, 2.0, 3.0], [f64::NAN, 0.0, 0.0, 0.0]),
            RejectReason::NonFinite,
        ),
        (
            Target::position(9, 0, [1e300, 0.0, 0.0]),
            RejectReason::OutOfRange,
        ),
        (bad_version, RejectReason::LayoutVersion),
        (bad_task, RejectReason::UnknownTask),
        (bad_speed, RejectReason::BadSpeed),
        (crawl, RejectReason::BadSpeed),
    ];
    for (i, (t, why)) in cases.iter().enumerate() {
        assert_eq!(core.offer(t, Nanos::ZERO), Err(*why));
        assert_eq!(core.counters().last_reject_reason, Some(*why));
        assert_eq!(core.counters().rejected, i as u64 + 1);
        run(&mut core, 10 + i as u64 * 10, 20 + i as u64 * 10, None);
        assert_eq!(
            core.command().target_sequence,
            1,
            "still serving the last valid target"
        );
    }
    assert!(run(&mut core, 200, 20_000, Some(ControllerState::Converged)).is_some());
}

#[test]
fn newer_targets_supersede_older_ones() {
    let mut core = core_at(Model::seed_ready());
    // three came before the tick ran: each replaces the one waiting
    for (sequence, x) in [(2, 5.0), (3, 10.0), (4, 15.0)] {
        core.offer(&Target::position(sequence, 0, [x, 10.0, 10.0]), Nanos::ZERO)
            .unwrap();
    }
    let c = core.counters();
    assert_eq!((c.received, c.superseded, c.rejected), (3, 2, 0));
    run(&mut core, 0, 1, None);
    assert_eq!(core.command().target_sequence, 4);
}

#[test]
fn a_pose_target_converges_in_position_and_orientation() {
    let arm = Model::seed_arm();
    let mut q = arm.ready();
    q[0] = 0.4;
    q[2] = -0.3;
    q[5] = 0.5;
    let want = arm.tip(&q);
    let quat = nalgebra::UnitQuaternion::from_matrix(&want.r);
    let mut core = core_at(Model::seed_ready());
    let t = Target::pose(1, 0, want.p.into(), [quat.w, quat.i, quat.j, quat.k]);
    core.offer(&t, Nanos::ZERO).unwrap();
    assert!(run(&mut core, 0, 60_000, Some(ControllerState::Converged)).is_some());
    let got = arm.tip(core.q());
    assert!((got.p - want.p).norm() < 1e-6 && (got.r - want.r).norm() < 1e-6);
    let c = core.command();
    assert!(c.position_error < 1e-6, "{}", c.position_error);
    assert!(c.orientation_error < 1e-6, "{}", c.orientation_error);
}

#[test]
fn position_and_orientation_errors_are_reported_apart_in_their_own_units() {
    let arm = Model::seed_arm();
    let ready = arm.ready();
    let tip = arm.tip(&ready);
    let mut core = core_at(ready);
    assert_eq!(
        (
            core.command().position_error,
            core.command().orientation_error
        ),
        (0.0, 0.0),
        "before the first target"
    );
    // 3 length units away and turned 0.5 rad about z (in the base frame).
    let turn = nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5);
    let goal = turn * nalgebra::UnitQuaternion::from_matrix(&tip.r);
    let position = tip.p + Vector3::new(3.0, 0.0, 0.0);
    let t = Target::pose(1, 0, position.into(), [goal.w, goal.i, goal.j, goal.k]);
    core.offer(&t, Nanos::ZERO).unwrap();
    // The first tick is at the path's start: the arm has not moved yet.
    core.tick(&Tick::at(0, Nanos::ZERO));
    assert_eq!(core.q(), &ready);
    let c = core.command();
    assert!(
        (c.position_error - 3.0).abs() < 1e-9,
        "{}",
        c.position_error
    );
    assert!(
        (c.orientation_error - 0.5).abs() < 1e-9,
        "{}",
        c.orientation_error
    );
}

#[test]
fn status_says_stale_after_the_configured_silence_and_the_arm_keeps_holding() {
    let mut core = core_at(Model::seed_ready());
    let s = *core.peek_status(Nanos::ZERO);
    assert_eq!(s.stale, 0, "no target yet is not stale");
    assert_eq!(s.target_age_ns, u64::MAX);
    core.offer(&Target::position(1, 0, [20.0, 20.0, 20.0]), Nanos::ZERO)
        .unwrap();
    let at = run(&mut core, 0, 20_000, Some(ControllerState::Converged)).unwrap();
    let q = *core.q();
    let later = PERIOD * (at + 2000);
    run(&mut core, at + 1, at + 2000, None);
    let s = *core.peek_status(later);
    assert_eq!(s.stale, 1);
    assert_eq!(s.target_age_ns, later.as_nanos());
    assert_eq!(core.q(), &q);
}

#[test]
fn identical_inputs_give_identical_command_streams() {
    let mut a = core_at(JointVector::zeros());
    let mut b = core_at(JointVector::zeros());
    for core in [&mut a, &mut b] {
        core.offer(&Target::position(1, 0, [-30.0, 22.0, 42.0]), Nanos::ZERO)
            .unwrap();
    }
    for k in 0..3000 {
        a.tick(&Tick::at(k, PERIOD * k));
        b.tick(&Tick::at(k, PERIOD * k));
        assert_eq!(a.command(), b.command());
        if k == 1500 {
            a.offer(&Target::position(2, 0, [0.0, 6.0, 32.0]), Nanos::ZERO)
                .unwrap();
            b.offer(&Target::position(2, 0, [0.0, 6.0, 32.0]), Nanos::ZERO)
                .unwrap();
        }
    }
}

#[test]
fn a_new_target_while_tracking_starts_a_new_path_from_where_the_tip_is() {
    let mut core = core_at(Model::seed_ready());
    core.offer(&Target::position(1, 0, [20.0, 20.0, 20.0]), Nanos::ZERO)
        .unwrap();
    run(&mut core, 0, 100, None);
    assert_eq!(state(&core), ControllerState::Tracking);
    core.offer(&Target::position(2, 0, [-20.0, 10.0, 30.0]), Nanos::ZERO)
        .unwrap();
    assert!(run(&mut core, 100, 30_000, Some(ControllerState::Converged)).is_some());
    assert_eq!(core.command().target_sequence, 2);
    assert!((Vector3::from(core.command().tip) - Vector3::new(-20.0, 10.0, 30.0)).norm() < 1e-6);
}

#[test]
fn a_pose_target_is_refused_when_the_controller_runs_a_position_only_method() {
    for method in [Method::Seed, Method::Dls] {
        let cfg = CoreConfig {
            step: StepOptions::with_method(method),
            ..CoreConfig::default()
        };
        let mut core = ControlCore::new(Model::seed_arm(), cfg, Model::seed_ready());
        let pose = Target::pose(1, 0, [20.0, 20.0, 20.0], [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(
            core.offer(&pose, Nanos::ZERO),
            Err(RejectReason::UnsupportedTask),
            "{method}"
        );
        run(&mut core, 0, 2, None);
        assert_eq!(core.command().target_sequence, 0, "{method}");
        assert_eq!(state(&core), ControllerState::Holding, "{method}");
        assert_eq!(
            core.counters().last_reject_reason,
            Some(RejectReason::UnsupportedTask)
        );
        // Position targets are what these methods do.
        core.offer(&Target::position(2, 0, [20.0, 20.0, 20.0]), Nanos::ZERO)
            .unwrap();
        run(&mut core, 2, 4, None);
        assert_eq!(core.command().target_sequence, 2, "{method}");
    }
    // The default method, lm, takes the same pose.
    let mut core = core_at(Model::seed_ready());
    let pose = Target::pose(3, 0, [20.0, 20.0, 20.0], [1.0, 0.0, 0.0, 0.0]);
    assert_eq!(core.config().step.method, Method::Lm);
    assert_eq!(core.offer(&pose, Nanos::ZERO), Ok(()));
}
