//! The command kinds of wire v7 in the pure core, tick by tick on a
//! simulated clock: joints goals, twists, jogs, halt and resume, the speed
//! override, and what each is refused for.

#![allow(clippy::needless_range_loop)]

use nalgebra::Vector3;
use rtik_control::{ControlCore, CoreConfig, Nanos, Tick, OVERRIDE_RATE};
use rtik_kinematics::{JointVector, Model};
use rtik_shared_types::{
    ControllerState as S, Frame, Kind, Mode, RejectReason as R, Slowing, Target, Task,
};

const PERIOD: Nanos = Nanos::from_millis(1);
const DT: f64 = 1e-3;

struct Run {
    core: ControlCore,
    k: u64,
}

impl Run {
    fn new(model: Model, start: JointVector) -> Run {
        Run {
            core: ControlCore::new(model, CoreConfig::default(), start),
            k: 0,
        }
    }

    fn seed_ready() -> Run {
        let arm = Model::seed_arm();
        let ready = arm.ready();
        Run::new(arm, ready)
    }

    /// The seed arm without its collision shapes: what the joint limits
    /// alone do (fast motion toward its own base would also be slowed).
    fn seed_ready_without_shapes() -> Run {
        let arm = Model::seed_arm()
            .with_collision(Vec::new(), Vec::new())
            .unwrap();
        let ready = arm.ready();
        Run::new(arm, ready)
    }

    fn now(&self) -> Nanos {
        PERIOD * self.k
    }

    fn offer(&mut self, t: Target) -> Result<(), R> {
        let now = self.now();
        self.core.offer(&t, now)
    }

    /// One tick; checks the command's velocity and acceleration bounds.
    fn tick(&mut self) {
        self.core.tick(&Tick::at(self.k, PERIOD * self.k));
        self.k += 1;
        let c = *self.core.command();
        let l = *self.core.smoother().limits();
        for i in 0..self.core.model().dof() {
            assert!(c.q[i].is_finite() && c.qdot[i].is_finite());
            assert!(
                c.qdot[i].abs() <= l.velocity[i] * (1.0 + 1e-9),
                "joint {i} velocity"
            );
            assert!(
                c.qddot[i].abs() <= l.acceleration[i] * (1.0 + 1e-9),
                "joint {i} acceleration"
            );
        }
    }

    fn ticks(&mut self, n: u64) {
        for _ in 0..n {
            self.tick();
        }
    }

    /// Ticks until `state` (at most `limit` ticks); the ticks it took.
    fn until(&mut self, state: S, limit: u64) -> u64 {
        for n in 0..limit {
            if self.core.state() == state {
                return n;
            }
            self.tick();
        }
        panic!("not {state:?} after {limit} ticks: {:?}", self.core.state());
    }

    fn at_rest(&self) -> bool {
        self.core.command().qdot.iter().all(|&v| v == 0.0)
    }

    fn tip(&self) -> Vector3<f64> {
        Vector3::from(self.core.command().tip)
    }
}

/// The longest time any joint needs to stop from the velocities it has now
/// within the limits (v / a + a / j, a bound for a jerk-limited stop), s.
fn stopping_time(core: &ControlCore) -> f64 {
    let l = core.smoother().limits();
    (0..core.model().dof())
        .map(|i| {
            core.smoother().qd()[i].abs() / l.acceleration[i] + 2.0 * l.acceleration[i] / l.jerk[i]
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_joints_goal_ends_on_the_posture_exactly_at_rest() {
    let mut r = Run::seed_ready();
    let mut goal = r.core.model().ready();
    goal[0] += 0.6;
    goal[3] -= 0.4;
    r.offer(Target::joints(1, 0, &goal.as_slice()[..8]))
        .unwrap();
    r.tick();
    assert_eq!(r.core.mode(), Mode::Joint);
    r.until(S::Converged, 20_000);
    assert_eq!(r.core.q(), &goal);
    assert!(r.at_rest());
    assert!(r.core.command().position_error < 1e-9);
}

#[test]
fn joints_goals_are_refused_with_a_reason_for_a_wrong_count_or_beyond_the_limits() {
    let mut r = Run::seed_ready();
    assert_eq!(r.offer(Target::joints(1, 0, &[0.0; 7])), Err(R::JointCount));
    let mut q = [0.0; 8];
    q[2] = 10.0; // beyond +-pi... whatever the seed arm's limit is
    assert!(q[2] > r.core.model().upper_limits()[2]);
    assert_eq!(r.offer(Target::joints(2, 0, &q)), Err(R::JointLimit));
    assert_eq!(r.offer(Target::jog(3, 0, &[0.1; 9], 0)), Err(R::JointCount));
    assert_eq!(r.core.counters().rejected, 3);
    r.ticks(10);
    assert_eq!(r.core.state(), S::Holding, "nothing moved");
}

#[test]
fn a_twist_moves_the_tip_at_its_velocity_then_the_stream_ends_at_rest() {
    let mut r = Run::seed_ready();
    let v = [0.0, 0.0, 5.0, 0.0, 0.0, 0.0];
    let timeout = 50_000_000;
    let mut speeds = Vec::new();
    for k in 0..1500u64 {
        if k % 10 == 0 {
            r.offer(Target::twist(
                k + 1,
                0,
                Task::Position,
                Frame::Base,
                v,
                timeout,
            ))
            .unwrap();
        }
        let before = r.tip();
        r.tick();
        if k > 500 {
            speeds.push((r.tip() - before) / DT);
            assert_eq!(r.core.slowing(), Slowing::None, "tick {k}");
        }
    }
    assert_eq!(r.core.mode(), Mode::Twist);
    // After the ramp the tip moves at the twist (within 1%).
    for s in &speeds {
        assert!((s - Vector3::new(0.0, 0.0, 5.0)).norm() < 0.05, "{s:?}");
    }
    // The stream stops (last sample at tick 1490): the arm is at rest,
    // holding, within the timeout and the stopping time the limits allow.
    let stop_bound = 0.05 + stopping_time(&r.core) + 0.01;
    let last_sample = 1490;
    let n = r.until(S::Holding, 5_000);
    let took = (r.k - last_sample) as f64 * DT;
    assert!(
        took <= stop_bound,
        "at rest after {took} s, bound {stop_bound} s ({n} ticks)"
    );
    assert!(r.at_rest());
    assert_eq!(r.core.mode(), Mode::Idle);
    assert_eq!(r.core.counters().stream_timeouts, 1);
}

#[test]
fn commands_name_the_sender_of_the_target_they_serve_as_numbers_are_per_sender() {
    // Two senders each number their own targets: both send a 1.
    let mut r = Run::seed_ready();
    let mut a = Target::position(1, 0, [20.0, 20.0, 20.0]);
    a.client_id = 0xA;
    let mut b = Target::position(1, 0, [15.0, 25.0, 20.0]);
    b.client_id = 0xB;
    r.offer(a).unwrap();
    r.ticks(10);
    assert!(r.core.command().serves(0xA, 1));
    assert!(!r.core.command().serves(0xB, 1));
    r.offer(b).unwrap();
    r.ticks(10);
    let c = *r.core.command();
    assert!(
        c.serves(0xB, 1) && !c.serves(0xA, 1),
        "{:#x}",
        c.target_client_id
    );
    assert_eq!(
        r.core.counters().superseded,
        0,
        "a new motion, not a repeat"
    );
}

#[test]
fn a_position_twist_ignores_whatever_its_angular_part_holds() {
    // The angular part is unused for the position task: a NaN there is
    // accepted (as any unused field) and must not reach the arithmetic.
    let run = |angular: f64| {
        let mut r = Run::seed_ready();
        for k in 0..300u64 {
            if k % 10 == 0 {
                let v = [2.0, 0.0, 1.0, angular, angular, angular];
                r.offer(Target::twist(k + 1, 0, Task::Position, Frame::Tool, v, 0))
                    .unwrap();
            }
            r.tick(); // checks every command is finite and within the limits
        }
        *r.core.command()
    };
    let (clean, nan) = (run(0.0), run(f64::NAN));
    assert_eq!(clean.q, nan.q);
    assert_eq!(clean.tip, nan.tip);
}

#[test]
fn a_tool_frame_twist_turns_with_the_tip() {
    let mut r = Run::seed_ready();
    let tip = r.core.model().tip(&r.core.model().ready());
    let v = [2.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let start = r.tip();
    for k in 0..300u64 {
        if k % 10 == 0 {
            r.offer(Target::twist(k + 1, 0, Task::Pose, Frame::Tool, v, 0))
                .unwrap();
        }
        r.tick();
    }
    let moved = (r.tip() - start).normalize();
    let tool_x = tip.r.column(0).into_owned();
    assert!(
        moved.dot(&tool_x) > 0.99,
        "moved along {moved:?}, tool x {tool_x:?}"
    );
}

#[test]
fn at_the_singular_home_posture_a_twist_moves_the_arm_without_a_jump() {
    // The seed arm at home is stretched straight up: singular.
    let arm = Model::seed_arm();
    let sigma = rtik_control::task_sigma(&arm, &JointVector::zeros(), Task::Position);
    assert!(sigma < 1e-9, "home is singular: {sigma}");
    let mut r = Run::new(arm, JointVector::zeros());
    let start = r.tip();
    // Diagonally across the stretched arm: at home only the pitch joints
    // move the tip (along y: the Jacobian has rank 1 there), so the y part
    // starts at once; once the arm bends, the x part becomes possible too.
    let v = [5.0, 5.0, 0.0, 0.0, 0.0, 0.0];
    let mut peak = 0.0f64;
    for k in 0..1000u64 {
        if k % 10 == 0 {
            r.offer(Target::twist(k + 1, 0, Task::Position, Frame::Base, v, 0))
                .unwrap();
        }
        r.tick();
        let qd = r.core.command().qdot;
        peak = peak.max(qd.iter().fold(0.0f64, |m, x| m.max(x.abs())));
    }
    let moved = r.tip() - start;
    assert!(
        moved.y > 1.0 && moved.x > 0.5,
        "the tip moved sideways: {moved:?}"
    );
    // Bounded joint velocities throughout (the tick checks the limits; the
    // peak is well inside them).
    assert!(
        peak < 0.5 * CoreConfig::default().joint_velocity,
        "peak {peak} rad/s"
    );
    // Pushing along the stretched arm cannot move the tip (it is at full
    // reach) and moves no joint fast either.
    let mut r = Run::new(Model::seed_arm(), JointVector::zeros());
    let up = [0.0, 0.0, 5.0, 0.0, 0.0, 0.0];
    for k in 0..500u64 {
        if k % 10 == 0 {
            r.offer(Target::twist(k + 1, 0, Task::Position, Frame::Base, up, 0))
                .unwrap();
        }
        r.tick();
    }
    assert!(r.core.command().qdot.iter().all(|v| v.abs() < 0.05));
}

#[test]
fn a_twist_toward_a_singularity_slows_to_a_stop_and_says_so() {
    // From ready, straight out along the arm's reach: the arm stretches
    // toward the singular boundary of its workspace.
    let mut r = Run::seed_ready();
    let tip = r.tip();
    let out = tip.normalize() * 10.0;
    let v = [out.x, out.y, out.z, 0.0, 0.0, 0.0];
    let mut saw_singular = false;
    let mut last_speed = f64::INFINITY;
    for k in 0..8000u64 {
        if k % 10 == 0 {
            r.offer(Target::twist(k + 1, 0, Task::Position, Frame::Base, v, 0))
                .unwrap();
        }
        let before = r.tip();
        r.tick();
        let speed = (r.tip() - before).norm() / DT;
        if r.core.slowing() == Slowing::Singularity {
            saw_singular = true;
        }
        last_speed = speed;
    }
    assert!(saw_singular, "slowing = singularity on the way");
    assert!(
        last_speed < 1.0,
        "the tip all but stops at the boundary: {last_speed}"
    );
    let reach = r.tip().norm();
    assert!(reach < r.core.model().reach() + 1e-9);
    // Not claimed: a steady slowing, nor the twist's speed on the way. About
    // 1.3 s out the tip moves at 51 units/s (the reference's joint velocity
    // lags the streamed one while the posture turns it), and at 1.6 s its
    // speed dips to 0.2 and rises again. Every joint keeps its limits (the
    // property tests); the tip's speed is not bounded by the twist's.
}

#[test]
fn a_jog_beyond_the_limits_is_scaled_down_keeping_its_direction() {
    let mut r = Run::seed_ready_without_shapes();
    let vmax = r.core.smoother().limits().velocity;
    let mut jog = [0.0; 8];
    jog[0] = 3.0 * vmax[0];
    jog[1] = -1.5 * vmax[1];
    for k in 0..800u64 {
        if k % 10 == 0 {
            r.offer(Target::jog(k + 1, 0, &jog, 0)).unwrap();
        }
        r.tick();
        if k > 400 {
            assert_eq!(r.core.slowing(), Slowing::Limit);
        }
    }
    assert_eq!(r.core.mode(), Mode::Jog);
    let qd = r.core.command().qdot;
    // Joint 0 at its limit, joint 1 at half of it: the direction kept.
    // (The output, aiming a stopping distance ahead of the reference,
    // settles on its velocity slowly: within 1.1% after 0.4 s, measured.)
    assert!((qd[0] - vmax[0]).abs() < 2e-2 * vmax[0], "{}", qd[0]);
    assert!((qd[1] + 0.5 * vmax[1]).abs() < 2e-2 * vmax[1], "{}", qd[1]);
}

#[test]
fn a_halt_stops_a_fast_motion_within_the_limits_and_resume_finishes_it() {
    let mut r = Run::seed_ready();
    let goal = [-30.0, -20.0, 20.0];
    r.offer(Target::position(1, 0, goal)).unwrap();
    r.ticks(300);
    assert_eq!(r.core.state(), S::Tracking);
    let bound = stopping_time(&r.core) + 0.005;
    r.offer(Target::of_kind(Kind::Halt, 2, 0)).unwrap();
    r.tick();
    assert_eq!(r.core.state(), S::Halting);
    assert_eq!(r.core.slowing(), Slowing::Halt);
    let n = r.until(S::Halted, 5000);
    assert!(
        (n + 1) as f64 * DT <= bound,
        "halted after {n} ticks, bound {bound} s"
    );
    assert!(r.at_rest());
    let held = *r.core.q();
    // Motions are refused while halted; an override is not.
    assert_eq!(
        r.offer(Target::position(3, 0, [1.0, 2.0, 30.0])),
        Err(R::Halted)
    );
    assert_eq!(r.offer(Target::jog(4, 0, &[0.1; 8], 0)), Err(R::Halted));
    r.offer(Target::speed_override(5, 0, 0.5)).unwrap();
    r.ticks(500);
    assert_eq!(r.core.q(), &held, "held still");
    assert_eq!(r.core.counters().halts, 1);
    r.offer(Target::of_kind(Kind::Resume, 6, 0)).unwrap();
    r.tick();
    assert_eq!(r.core.state(), S::Tracking);
    r.until(S::Converged, 30_000);
    assert!(r.core.command().position_error <= 1e-6);
    assert_eq!(r.core.command().target_sequence, 1, "the halted goal");
}

#[test]
fn the_speed_override_slows_a_motion_and_changes_at_a_bounded_rate() {
    let goal = [-30.0, -20.0, 20.0];
    let duration = |o: f64| {
        let mut r = Run::seed_ready();
        if o < 1.0 {
            r.offer(Target::speed_override(1, 0, o)).unwrap();
            r.ticks(1000);
        }
        // Slow enough that the joint limits do not bound the path.
        let mut t = Target::position(2, 0, goal);
        t.max_speed = 10.0;
        r.offer(t).unwrap();
        r.until(S::Converged, 60_000)
    };
    let (full, half) = (duration(1.0), duration(0.5));
    assert!(
        half as f64 > 1.6 * full as f64,
        "{half} ticks at 0.5 against {full} at 1"
    );
    // The override in force follows the one asked for at OVERRIDE_RATE.
    let mut r = Run::seed_ready();
    r.offer(Target::position(1, 0, goal)).unwrap();
    r.ticks(200);
    r.offer(Target::speed_override(2, 0, 0.0)).unwrap();
    let mut last = r.core.command().speed_override;
    let mut ticks = 0;
    while r.core.command().speed_override > 0.0 {
        r.tick();
        let o = r.core.command().speed_override;
        assert!(last - o <= OVERRIDE_RATE * DT + 1e-12, "{last} -> {o}");
        last = o;
        ticks += 1;
    }
    assert_eq!(ticks, (1.0 / (OVERRIDE_RATE * DT)).round() as u64);
    // At 0 the arm comes to rest short of the goal and waits there.
    r.ticks(2000);
    assert!(r.at_rest() && r.core.state() == S::Tracking);
    assert_eq!(r.core.slowing(), Slowing::Override);
    let (now, asked) = r.core.speed_override();
    assert_eq!((now, asked), (0.0, 0.0));
    // Back to 1: the goal is reached.
    r.offer(Target::speed_override(3, 0, 1.0)).unwrap();
    r.until(S::Converged, 60_000);
    assert_eq!(
        r.offer(Target::speed_override(4, 0, 1.5)),
        Err(R::BadOverride)
    );
}

#[test]
fn a_halt_and_a_goal_in_one_tick_take_effect_in_the_order_sent() {
    let mut r = Run::seed_ready();
    // Goal then halt: the halt drops the goal waiting for the tick.
    r.offer(Target::position(1, 0, [10.0, 10.0, 30.0])).unwrap();
    r.offer(Target::of_kind(Kind::Halt, 2, 0)).unwrap();
    r.tick();
    assert_eq!(r.core.counters().superseded, 1);
    assert!(matches!(r.core.state(), S::Halting | S::Halted));
    // Halt, resume, goal: the goal is served.
    r.offer(Target::of_kind(Kind::Halt, 3, 0)).unwrap();
    r.offer(Target::of_kind(Kind::Resume, 4, 0)).unwrap();
    r.offer(Target::position(5, 0, [10.0, 10.0, 30.0])).unwrap();
    r.tick();
    assert_eq!(r.core.state(), S::Tracking);
    assert_eq!(r.core.command().target_sequence, 5);
    r.until(S::Converged, 30_000);
}

#[test]
fn a_path_the_joints_cannot_follow_at_its_speed_says_it_is_slowed_by_a_limit() {
    let slowed = |max_speed: f64| {
        let mut r = Run::seed_ready();
        let mut t = Target::position(1, 0, [-30.0, -20.0, 20.0]);
        t.max_speed = max_speed;
        r.offer(t).unwrap();
        let mut limit = 0;
        while r.core.state() != S::Converged {
            r.tick();
            limit += u32::from(r.core.slowing() == Slowing::Limit);
            assert!(r.k < 60_000);
        }
        limit
    };
    // 100 units/s (the default) asks more of the joints than their limits.
    assert!(slowed(0.0) > 100, "the fast path was slowed by the joints");
    assert_eq!(slowed(5.0), 0, "a slow path is not");
}

#[test]
fn joint_states_are_counted_compared_with_the_command_and_refused_when_malformed() {
    use rtik_shared_types::{JointState, STATE_POSITION};
    let mut r = Run::seed_ready();
    r.ticks(5);
    let q = *r.core.q();
    let mut s = JointState {
        joint_count: 8,
        sequence: 1,
        valid: STATE_POSITION,
        ..JointState::default()
    };
    s.position[..8].copy_from_slice(&q.as_slice()[..8]);
    s.position[3] += 0.01;
    assert!(r.core.offer_state(&s, Nanos::ZERO));
    let st = *r.core.peek_status(Nanos::from_nanos(1_000));
    assert_eq!((st.states_received, st.states_rejected), (1, 0));
    assert!((st.state_error - 0.01).abs() < 1e-12, "{}", st.state_error);
    assert_eq!(st.state_age_ns, 1_000);
    let bad = [
        JointState {
            layout_version: 0,
            ..s
        },
        JointState {
            joint_count: 7,
            ..s
        },
        JointState { valid: 0, ..s },
        {
            let mut n = s;
            n.position[2] = f64::NAN;
            n
        },
    ];
    for b in &bad {
        assert!(!r.core.offer_state(b, Nanos::ZERO));
    }
    let st = *r.core.peek_status(Nanos::from_nanos(2_000));
    assert_eq!((st.states_received, st.states_rejected), (5, 4));
    assert!(
        (st.state_error - 0.01).abs() < 1e-12,
        "a refused state changes nothing"
    );
    // Open loop (feedback none): it does not move the arm.
    r.ticks(5);
    assert_eq!(r.core.q(), &q);
}
