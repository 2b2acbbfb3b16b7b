//! No heap allocation in FK, Jacobians, a step of any method, a whole
//! solve, or a tick of the control core in any of its modes: a counting
//! global allocator watches this thread while they run.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::{Quaternion, Vector3};
use rtik_kinematics::{
    evaluate, smallest_singular_value, solve, step, ChainState, Goal, JointVector, Method, Model,
    NullSpace, Objective, SolveOptions, StepOptions,
};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards every call unchanged to `System`; counting touches only a
// thread-local cell.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: the caller's layout, forwarded unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: `ptr` came from `System` with this layout.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(|c| c.get());
    f();
    ALLOCATIONS.with(|c| c.get()) - before
}

fn targets() -> Vec<Goal> {
    vec![
        Goal::Position(Vector3::new(20.0, 20.0, 20.0)),
        Goal::Position(Vector3::new(0.0, 0.0, 0.0)), // singular from home: restarts
        Goal::Position(Vector3::new(56.0, 56.0, 56.0)), // unreachable
        Goal::Position(Vector3::new(f64::NAN, 0.0, 0.0)), // invalid
        Goal::Pose {
            position: Vector3::new(10.0, -30.0, 20.0),
            orientation: Quaternion::new(0.8, 0.0, 0.6, 0.0),
        },
    ]
}

#[test]
fn the_allocator_counts() {
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 64]))) >= 1);
}

#[test]
fn fk_and_jacobians_do_not_allocate() {
    let arm = Model::seed_arm();
    let q = arm.ready();
    let mut state = ChainState::default();
    let n = allocations_during(|| {
        for _ in 0..1000 {
            arm.forward_into(std::hint::black_box(&q), &mut state);
            std::hint::black_box(state.position_jacobian());
            std::hint::black_box(state.pose_jacobian());
            std::hint::black_box(arm.tip(&q));
        }
    });
    assert_eq!(n, 0);
}

#[test]
fn a_step_of_every_method_does_not_allocate() {
    let arm = Model::seed_arm();
    let mut variants: Vec<StepOptions> = Method::ALL
        .iter()
        .map(|&m| StepOptions::with_method(m))
        .collect();
    variants.push(StepOptions {
        null_space: Some(NullSpace {
            objective: Objective::RestPosture(arm.ready()),
            gain: 0.1,
        }),
        max_joint_step: Some(JointVector::repeat(0.01)),
        ..StepOptions::default()
    });
    let targets = targets();
    let n = allocations_during(|| {
        for opts in &variants {
            for t in &targets {
                if opts.method == Method::Seed && !matches!(t, Goal::Position(_)) {
                    continue;
                }
                let mut q = arm.ready();
                for _ in 0..50 {
                    let ev = evaluate(&arm, t, &q);
                    std::hint::black_box(smallest_singular_value(&ev, t));
                    step(&arm, t, &ev, &mut q, opts);
                }
            }
        }
    });
    assert_eq!(n, 0);
}

#[test]
fn a_whole_solve_does_not_allocate() {
    let arm = Model::seed_arm();
    let home = [0.0; 8];
    let targets = targets();
    let mut seed = SolveOptions::with_method(Method::Seed);
    seed.seed_substeps = 500;
    let all = [
        SolveOptions::default(),
        SolveOptions::with_method(Method::Dls),
        seed,
    ];
    let n = allocations_during(|| {
        for opts in &all {
            for t in &targets {
                std::hint::black_box(solve(&arm, t, &home, opts));
            }
        }
    });
    assert_eq!(n, 0);
}

#[test]
fn an_iceoryx2_log_line_is_queued_without_allocating() {
    use iceoryx2_log::{Log, LogLevel};
    use rtik_controller::iox_log::QueueLogger;
    let logger = QueueLogger::new(4);
    let peer = 42u64;
    let n = allocations_during(|| {
        logger.log(
            LogLevel::Error,
            format_args!("Subscriber {{ id: {peer} }}"),
            format_args!("connection to publisher {peer} failed: {:?}", "gone"),
        );
        // a full queue drops, also without allocating
        for _ in 0..10 {
            logger.log(LogLevel::Warn, format_args!("x"), format_args!("y"));
        }
    });
    assert_eq!(n, 0);
    assert_eq!(
        logger.pop().unwrap().text(),
        "Subscriber { id: 42 }: connection to publisher 42 failed: \"gone\""
    );
    assert_eq!(logger.dropped(), 7);
}

/// Every command kind through the core (goals stuck and searched, a joints
/// goal, twists at and away from the singular home, jogs beyond the limits,
/// halts, resumes, overrides, a stream's timeout, rejections): once the
/// core exists, neither `offer` nor `tick` allocates.
#[test]
fn a_tick_of_the_control_core_in_every_mode_does_not_allocate() {
    use rtik_control::{ControlCore, CoreConfig, Nanos, Tick};
    use rtik_shared_types::{Frame, Kind, Target, Task};
    let arm = Model::seed_arm();
    let mut core = ControlCore::new(arm.clone(), CoreConfig::default(), JointVector::zeros());
    let ready = arm.ready();
    let mut bad_twist = Target::twist(0, 0, Task::Pose, Frame::Tool, [1.0; 6], 0);
    bad_twist.twist[2] = f64::NAN;
    let script: Vec<(u64, Target)> = vec![
        (
            0,
            Target::twist(
                1,
                0,
                Task::Position,
                Frame::Base,
                [5.0, 5.0, 0.0, 0.0, 0.0, 0.0],
                0,
            ),
        ),
        (300, Target::position(2, 0, [0.0, 0.0, 0.0])),
        (
            900,
            Target::pose(3, 0, [10.0, -30.0, 20.0], [0.8, 0.0, 0.6, 0.0]),
        ),
        (1500, Target::of_kind(Kind::Halt, 4, 0)),
        (1600, Target::position(5, 0, [20.0, 20.0, 20.0])), // halted: rejected
        (1700, Target::of_kind(Kind::Resume, 6, 0)),
        (1800, Target::speed_override(7, 0, 0.3)),
        (2000, Target::joints(8, 0, &ready.as_slice()[..8])),
        (2600, Target::jog(9, 0, &[9.0; 8], 50_000_000)),
        (2700, bad_twist),
        (2800, Target::speed_override(10, 0, 2.0)), // rejected
        (2900, Target::position(11, 0, [56.0, 56.0, 56.0])), // beyond reach
        (
            3000,
            Target::twist(
                12,
                0,
                Task::Pose,
                Frame::Tool,
                [2.0, 0.0, 0.0, 0.0, 0.0, 0.3],
                0,
            ),
        ),
    ];
    let mut next = 0;
    let n = allocations_during(|| {
        for k in 0..5000u64 {
            let now = Nanos::from_millis(1) * k;
            while next < script.len() && script[next].0 == k {
                let _ = core.offer(&script[next].1, now);
                next += 1;
            }
            if k % 7 == 0 {
                let mut st = rtik_shared_types::JointState {
                    joint_count: 8,
                    sequence: k + 1,
                    valid: 7,
                    ..Default::default()
                };
                st.position[..8].copy_from_slice(&core.q().as_slice()[..8]);
                core.offer_state(&st, now);
            }
            core.tick(&Tick::at(k, now));
        }
    });
    assert_eq!(n, 0);
    let c = core.counters();
    assert!(
        c.halts == 1 && c.rejected == 3 && c.stream_timeouts >= 1,
        "{c:?}"
    );
}

/// The collision guard on, in a cell (a floor and a ball the motions run
/// into, and the arm folding onto itself): ticks that slow, brake and hold
/// short of contact allocate nothing either.
#[test]
fn a_tick_with_the_collision_guard_acting_does_not_allocate() {
    use rtik_control::{CollisionConfig, ControlCore, CoreConfig, Nanos, Tick};
    use rtik_kinematics::geometry::{Capsule, Plane};
    use rtik_kinematics::{Obstacle, Scene};
    use rtik_shared_types::{Frame, Slowing, Target, Task};
    let arm = Model::seed_arm();
    let cfg = CoreConfig {
        collision: CollisionConfig {
            enabled: true,
            stop_distance: None,
        },
        ..CoreConfig::default()
    };
    let mut core = ControlCore::new(arm.clone(), cfg, arm.ready());
    let cell = Scene::from_obstacles(&[
        Obstacle::Plane(Plane {
            normal: Vector3::z(),
            offset: -3.0,
        }),
        Obstacle::Capsule(Capsule {
            a: Vector3::new(15.0, 0.0, 30.0),
            b: Vector3::new(15.0, 0.0, 30.0),
            radius: 4.0,
        }),
    ]);
    core.set_scene(&cell).unwrap();
    let mut fold = arm.home();
    fold[3] = 2.0;
    fold[5] = 2.0;
    let script: Vec<(u64, Target)> = vec![
        (0, Target::position(1, 0, [30.0, 0.0, -2.0])), // in the floor
        (
            1500,
            Target::twist(
                2,
                0,
                Task::Position,
                Frame::Base,
                [20.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                0,
            ),
        ),
        (2500, Target::joints(3, 0, &fold.as_slice()[..8])), // onto itself
        (
            4000,
            Target::jog(4, 0, &[0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 500_000_000),
        ),
    ];
    let mut next = 0;
    let mut slowed = 0;
    let n = allocations_during(|| {
        for k in 0..5000u64 {
            let now = Nanos::from_millis(1) * k;
            while next < script.len() && script[next].0 == k {
                let _ = core.offer(&script[next].1, now);
                next += 1;
            }
            core.tick(&Tick::at(k, now));
            if core.slowing() == Slowing::Collision {
                slowed += 1;
            }
        }
    });
    assert_eq!(n, 0);
    assert!(slowed > 100, "the guard acted in {slowed} ticks");
}

/// With joint-state feedback: the wait, the first state, motion, a fault
/// (a silent driver), its braking, a refused and a taken reset, and motion
/// again: neither `offer`, `offer_state` nor `tick` allocates.
#[test]
fn a_tick_with_joint_state_feedback_and_its_faults_does_not_allocate() {
    use rtik_control::{ControlCore, CoreConfig, Nanos, Tick};
    use rtik_shared_types::{ControllerState, Feedback, JointState, Kind, Target};
    let arm = Model::seed_arm();
    let mut cfg = CoreConfig::default();
    cfg.feedback.mode = Feedback::State;
    let mut core = ControlCore::new(arm.clone(), cfg, arm.home());
    let mut q = arm.ready();
    q[1] += 0.8;
    let goal = Target::joints(1, 0, &q.as_slice()[..8]);
    let mut faults_seen = 0;
    let mut sequence = 0;
    let n = allocations_during(|| {
        for k in 0..4000u64 {
            let now = Nanos::from_millis(1) * k;
            match k {
                10 | 1000 => {
                    let _ = core.offer(&goal, now);
                }
                1100 => {
                    let _ = core.offer(&Target::of_kind(Kind::Reset, 2, 0), now);
                    // silent: refused
                }
                1300 => {
                    let _ = core.offer(&Target::of_kind(Kind::Reset, 3, 0), now);
                }
                1400 => {
                    let _ = core.offer(&Target::joints(4, 0, &arm.ready().as_slice()[..8]), now);
                }
                _ => {}
            }
            // The driver falls silent from 500 to 1200 (a fault).
            if !(500..1200).contains(&k) && k >= 5 {
                sequence += 1;
                let mut st = JointState {
                    joint_count: 8,
                    sequence,
                    stamp_ns: now.as_nanos(),
                    valid: 1,
                    ..Default::default()
                };
                st.position[..8].copy_from_slice(&core.q().as_slice()[..8]);
                core.offer_state(&st, now);
            }
            core.tick(&Tick::at(k, now));
            if core.state() == ControllerState::Fault {
                faults_seen += 1;
            }
        }
    });
    assert_eq!(n, 0);
    let c = core.counters();
    assert!(faults_seen > 0 && c.faults == 1 && c.resets == 1, "{c:?}");
    assert_eq!(core.state(), ControllerState::Converged);
}
