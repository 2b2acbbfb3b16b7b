//! Every command keeps each joint's position, velocity, acceleration and
//! jerk limits, checked on the command stream itself (finite differences at
//! the loop period): random sequences of targets (positions, poses, some
//! out of reach) switched at random ticks mid-motion, on the seed arm and
//! the Panda, always end at rest when the targets stop.

#![allow(clippy::needless_range_loop)]

use proptest::prelude::*;
use rtik_control::{ControlCore, CoreConfig, Tick};
use rtik_kinematics::rng::SplitMix64;
use rtik_kinematics::{Goal, Model, UrdfChain};
use rtik_shared_types::{ControllerState, Target};

const PERIOD: u64 = 1_000_000;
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
        jerk_limited: true,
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
    for seq in 1..=n as u64 {
        let tip = model.tip(&model.random_configuration(&mut rng));
        let p = tip.p * if rng.next_f64() < 0.15 { 1.5 } else { 1.0 };
        let target = match Goal::pose_of(&tip) {
            Goal::Pose { orientation: o, .. } if rng.next_f64() < 0.5 => {
                Target::pose(seq, 0, [p.x, p.y, p.z], [o.w, o.i, o.j, o.k])
            }
            _ => Target::position(seq, 0, [p.x, p.y, p.z]),
        };
        core.offer(&target, 0, k * PERIOD).unwrap();
        let switch_after = (rng.next_f64() * 400.0) as u64;
        for _ in 0..switch_after {
            core.tick(&Tick::at(k, k * PERIOD));
            check.push(&core);
            k += 1;
        }
    }
    // The targets stop: the arm comes to rest, within the limits.
    let mut rest_for = 0;
    for _ in 0..120_000 {
        core.tick(&Tick::at(k, k * PERIOD));
        check.push(&core);
        k += 1;
        let still = core.command().qdot.iter().all(|&v| v == 0.0);
        let done = core.state() != ControllerState::Tracking;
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
    check.worst
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn random_targets_switched_mid_motion_never_break_a_joint_limit(seed in any::<u64>(), panda_arm in any::<bool>(), fast in any::<bool>()) {
        let model = if panda_arm { panda() } else { Model::seed_arm() };
        let worst = drive(model, seed, 6, if fast { SCALE_FAST } else { 1.0 });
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
    let cfg = CoreConfig {
        jerk_limited: true,
        ..CoreConfig::default()
    };
    let mut core = ControlCore::new(model.clone(), cfg, model.ready());
    core.offer(&Target::position(1, 0, [20.0, 20.0, 20.0]), 0, 0)
        .unwrap();
    let start = 5_000_000_000;
    let (mut moved, mut last_qdot) = (false, [0.0; 16]);
    for k in 0..2000u64 {
        // An overrun skipped 3 deadlines after tick 1000: the trajectory
        // clock does not jump.
        let deadline = start + k * PERIOD + if k > 1000 { 3 * PERIOD } else { 0 };
        core.tick(&Tick::at(k, deadline));
        let c = core.command();
        assert_eq!(c.trajectory_time_ns, start + (k + 1) * PERIOD);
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
    // Without jerk limiting the command has no acceleration to report.
    let mut plain = ControlCore::new(model.clone(), CoreConfig::default(), model.ready());
    plain
        .offer(&Target::position(1, 0, [20.0, 20.0, 20.0]), 0, 0)
        .unwrap();
    plain.tick(&Tick::at(0, 0));
    plain.tick(&Tick::at(1, PERIOD));
    assert!(plain.command().qdot.iter().any(|&v| v != 0.0));
    assert!(plain.command().qddot.iter().all(|&a| a == 0.0));
}
