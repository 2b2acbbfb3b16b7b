//! Every command keeps each joint's position, velocity, acceleration and
//! jerk limits, checked on the command stream itself (finite differences at
//! the loop period): random sequences of commands (goals, some out of
//! reach, joint goals, twists, jogs beyond the limits, halts, resumes and
//! overrides) switched at random ticks mid-motion, from random states, on
//! the seed arm and the Panda, never break one, never give a NaN, and
//! always end at rest when the inputs stop.

#![allow(clippy::needless_range_loop)]

use proptest::prelude::*;
use rtik_control::{ControlCore, CoreConfig, Nanos, Tick};
use rtik_kinematics::rng::SplitMix64;
use rtik_kinematics::{Goal, Model, UrdfChain};
use rtik_shared_types::{ControllerState, Frame, Kind, Target, Task};

const PERIOD: Nanos = Nanos::from_millis(1);
const DT: f64 = 1e-3;
const SCALE_FAST: f64 = 10.0;

fn panda() -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/panda.urdf");
    let chain = UrdfChain {
        base_link: None,
        tip_link: Some("panda_link8".into()),
    };
    Model::from_file(&path, &chain).unwrap()
}

/// Checks the stream of commanded positions against the limits; returns
/// the worst ratio of (velocity, acceleration, jerk) to its limit.
struct Checker {
    history: Vec<Vec<f64>>,
    worst: [f64; 3],
}

impl Checker {
    fn push(&mut self, core: &ControlCore) {
        let dof = core.model().dof();
        let c = core.command();
        let lim = core.smoother().limits();
        let (lo, hi) = (core.model().lower_limits(), core.model().upper_limits());
        let q: Vec<f64> = c.q[..dof].to_vec();
        for i in 0..dof {
            assert!(
                q[i].is_finite() && c.qdot[i].is_finite(),
                "NaN in the command"
            );
            assert!(
                q[i] >= lo[i] && q[i] <= hi[i],
                "joint {i} at {} outside [{}, {}]",
                q[i],
                lo[i],
                hi[i]
            );
            assert!(
                c.qdot[i].abs() <= lim.velocity[i] * (1.0 + 1e-9),
                "joint {i} reported at {} rad/s",
                c.qdot[i]
            );
        }
        self.history.push(q);
        let h = &self.history;
        let n = h.len();
        for i in 0..dof {
            let limits = [lim.velocity[i], lim.acceleration[i], lim.jerk[i]];
            // k-th backward difference over the last k+1 commands.
            let d1 = |a: usize| (h[a][i] - h[a - 1][i]) / DT;
            let d2 = |a: usize| (d1(a) - d1(a - 1)) / DT;
            let d3 = |a: usize| (d2(a) - d2(a - 1)) / DT;
            let diffs = [
                (n >= 2).then(|| d1(n - 1)),
                (n >= 3).then(|| d2(n - 1)),
                (n >= 4).then(|| d3(n - 1)),
            ];
            for k in 0..3 {
                if let Some(d) = diffs[k] {
                    self.worst[k] = self.worst[k].max(d.abs() / limits[k]);
                }
            }
        }
    }
}

/// Drives `n` random targets, each switched after a random number of ticks
/// (or when it ends), then waits for rest.
fn drive(model: Model, seed: u64, n: usize, scale: f64) -> [f64; 3] {
    let cfg = CoreConfig {
        velocity_scale: scale,
        ..CoreConfig::default()
    };
    let mut rng = SplitMix64::new(seed);
    let mut core = ControlCore::new(model.clone(), cfg, model.ready());
    let mut check = Checker {
        history: Vec::new(),
        worst: [0.0; 3],
    };
    let mut k = 0u64;
    let mut halted = false;
    for seq in 1..=n as u64 {
        let target = random_command(&model, &mut rng, seq, halted);
        match target.check() {
            Ok(Kind::Halt) => halted = true,
            Ok(Kind::Resume) => halted = false,
            _ => {}
        }
        core.offer(&target, PERIOD * k).unwrap();
        let switch_after = (rng.next_f64() * 400.0) as u64;
        let stream = matches!(target.check(), Ok(Kind::Twist | Kind::Jog));
        for j in 0..switch_after {
            // A stream is kept alive (every 10 ms) for a random while.
            if stream && j % 10 == 0 && j < switch_after / 2 {
                let mut again = target;
                again.send_time_ns = (PERIOD * k).as_nanos();
                let _ = core.offer(&again, PERIOD * k);
            }
            core.tick(&Tick::at(k, PERIOD * k));
            check.push(&core);
            k += 1;
        }
    }
    // The inputs stop: a resume and the full speed back, so that a goal
    // halted or slowed to a crawl ends too.
    let end = n as u64 + 1;
    core.offer(&Target::of_kind(Kind::Resume, end, 0), PERIOD * k)
        .unwrap();
    core.offer(&Target::speed_override(end + 1, 0, 1.0), PERIOD * k)
        .unwrap();
    // The targets stop: the arm comes to rest, within the limits.
    let mut rest_for = 0;
    for _ in 0..120_000 {
        core.tick(&Tick::at(k, PERIOD * k));
        check.push(&core);
        k += 1;
        let still = core.command().qdot.iter().all(|&v| v == 0.0);
        let done = !matches!(
            core.state(),
            ControllerState::Tracking | ControllerState::Halting
        );
        rest_for = if still && done { rest_for + 1 } else { 0 };
        if rest_for == 100 {
            break;
        }
    }
    assert_eq!(
        rest_for,
        100,
        "not at rest after the targets stopped: {:?}",
        core.state()
    );
    assert_eq!(core.smoother().errors(), 0, "the generator refused a step");
    assert_eq!(
        core.progress().errors(),
        0,
        "the path generator refused a step"
    );
    let c = core.counters();
    eprintln!(
        "{} ticks, {} halts, {} stream timeouts, {} rejected, {} searches",
        k, c.halts, c.stream_timeouts, c.rejected, c.searches
    );
    check.worst
}

/// A random command: mostly goals (positions, poses, some out of reach),
/// joint goals, twists and jogs (some beyond the velocity limits), halts,
/// resumes and overrides.
fn random_command(model: &Model, rng: &mut SplitMix64, seq: u64, halted: bool) -> Target {
    let n = model.dof();
    let u = rng.next_f64();
    if halted && u < 0.5 {
        return Target::of_kind(Kind::Resume, seq, 0);
    }
    let halted_ok = |t: Target| {
        if halted {
            Target::of_kind(Kind::Resume, seq, 0)
        } else {
            t
        }
    };
    let pick = (rng.next_f64() * 8.0) as u32;
    match pick {
        0 | 1 => {
            let tip = model.tip(&model.random_configuration(rng));
            let p = tip.p * if rng.next_f64() < 0.15 { 1.5 } else { 1.0 };
            halted_ok(match Goal::pose_of(&tip) {
                Goal::Pose { orientation: o, .. } if rng.next_f64() < 0.5 => {
                    Target::pose(seq, 0, [p.x, p.y, p.z], [o.w, o.i, o.j, o.k])
                }
                _ => Target::position(seq, 0, [p.x, p.y, p.z]),
            })
        }
        2 => {
            let q = model.random_configuration(rng);
            halted_ok(Target::joints(seq, 0, &q.as_slice()[..n]))
        }
        3 => {
            let s = model.length_scale();
            let mut tw = [0.0; 6];
            for (i, x) in tw.iter_mut().enumerate() {
                let unit = if i < 3 { s } else { 1.0 };
                *x = (rng.next_f64() - 0.5) * 2.0 * unit;
            }
            let task = if rng.next_f64() < 0.5 {
                Task::Pose
            } else {
                Task::Position
            };
            let frame = if rng.next_f64() < 0.5 {
                Frame::Tool
            } else {
                Frame::Base
            };
            halted_ok(Target::twist(seq, 0, task, frame, tw, 20_000_000))
        }
        4 => {
            // Up to three times the velocity limits: scaled down.
            let qd: Vec<f64> = (0..n)
                .map(|_| (rng.next_f64() - 0.5) * 6.0 * std::f64::consts::PI)
                .collect();
            halted_ok(Target::jog(seq, 0, &qd, 30_000_000))
        }
        5 => Target::of_kind(Kind::Halt, seq, 0),
        6 => Target::speed_override(seq, 0, (rng.next_f64() * 1.2).min(1.0)),
        _ => Target::of_kind(Kind::Resume, seq, 0),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    #[test]
    fn random_goals_twists_jogs_halts_and_overrides_never_break_a_joint_limit(seed in any::<u64>(), panda_arm in any::<bool>(), fast in any::<bool>()) {
        let model = if panda_arm { panda() } else { Model::seed_arm() };
        let worst = drive(model, seed, 16, if fast { SCALE_FAST } else { 1.0 });
        // Finite differences of a jerk-limited stream stay within the
        // limits up to rounding; the landing on a settled reference is
        // sized to a quarter of the jerk limit.
        prop_assert!(worst[0] <= 1.0 + 1e-6, "velocity at {:.6} of its limit", worst[0]);
        prop_assert!(worst[1] <= 1.0 + 1e-6, "acceleration at {:.6} of its limit", worst[1]);
        prop_assert!(worst[2] <= 1.0 + 1e-3, "jerk at {:.6} of its limit", worst[2]);
    }
}

#[test]
fn the_command_carries_accelerations_and_the_trajectory_time() {
    let model = Model::seed_arm();
    let mut core = ControlCore::new(model.clone(), CoreConfig::default(), model.ready());
    core.offer(&Target::position(1, 0, [20.0, 20.0, 20.0]), Nanos::ZERO)
        .unwrap();
    let start = Nanos::from_secs(5);
    let (mut moved, mut last_qdot) = (false, [0.0; 16]);
    for k in 0..2000u64 {
        // An overrun skipped 3 deadlines after tick 1000: the trajectory
        // clock does not jump.
        let deadline = start + PERIOD * k + if k > 1000 { PERIOD * 3 } else { Nanos::ZERO };
        core.tick(&Tick::at(k, deadline));
        let c = core.command();
        assert_eq!(c.trajectory_time_ns, (start + PERIOD * (k + 1)).as_nanos());
        let lim = core.smoother().limits();
        for i in 0..8 {
            assert!(c.qddot[i].abs() <= lim.acceleration[i] * (1.0 + 1e-12));
            // The reported acceleration is the velocity's rate of change.
            let fd = (c.qdot[i] - last_qdot[i]) / DT;
            assert!(
                (fd - c.qddot[i]).abs() <= lim.jerk[i] * DT * 1.01,
                "joint {i}: {fd} against {}",
                c.qddot[i]
            );
            moved |= c.qddot[i] != 0.0;
        }
        last_qdot = c.qdot;
    }
    assert!(moved, "the arm accelerated");
}
