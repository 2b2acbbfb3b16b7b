//! The shipped URDF arms through the pure control core: random reachable
//! poses (FK of configurations uniform within the limits) all converge,
//! within the joint limits and velocity limits at every tick. The same
//! through the real controller over shared memory is
//! `tests/tests/controller.rs`. The arms here have no collision shapes:
//! these are the IK's figures (a random posture can be in contact with
//! the arm itself, or reached only through one; `tests/collision.rs` has
//! the guard).

use rtik_control::{ControlCore, CoreConfig, Nanos, Tick};
use rtik_kinematics::rng::SplitMix64;
use rtik_kinematics::{Goal, Model, UrdfChain};
use rtik_shared_types::{ControllerState, Target};

const PERIOD: Nanos = Nanos::from_millis(1);

fn arm(file: &str, tip: Option<&str>) -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models")
        .join(file);
    let chain = UrdfChain {
        base_link: None,
        tip_link: tip.map(String::from),
    };
    Model::from_file(&path, &chain)
        .unwrap()
        .with_collision(Vec::new(), Vec::new())
        .unwrap()
}

/// Sends `n` random reachable poses one after another, each from where the
/// last ended; returns the core for its counters.
fn random_poses(model: Model, n: usize, seed: u64) -> ControlCore {
    let cfg = CoreConfig {
        // Faster than the arm may go (a dry run), so the test is quick; the
        // limits checked below are the scaled ones.
        velocity_scale: 10.0,
        cartesian_speed: std::env::var("CS")
            .map(|s| s.parse().unwrap())
            .unwrap_or(100.0),
        ..CoreConfig::default()
    };
    let dof = model.dof();
    let mut vmax = model.velocity_limits().clone_owned();
    for i in 0..dof {
        vmax[i] = vmax[i].min(cfg.joint_velocity) * cfg.velocity_scale;
    }
    let (lo, hi) = (*model.lower_limits(), *model.upper_limits());
    let mut rng = SplitMix64::new(seed);
    let mut core = ControlCore::new(model.clone(), cfg, model.ready());
    let mut k = 0;
    for n_target in 0..n {
        let q = model.random_configuration(&mut rng);
        let goal = Goal::pose_of(&model.tip(&q));
        let Goal::Pose {
            position,
            orientation,
        } = goal
        else {
            unreachable!()
        };
        let target = Target::pose(
            n_target as u64 + 1,
            0,
            [position.x, position.y, position.z],
            [orientation.w, orientation.i, orientation.j, orientation.k],
        );
        core.offer(&target, PERIOD * k).unwrap();
        let first = k;
        loop {
            core.tick(&Tick::at(k, PERIOD * k));
            k += 1;
            let c = *core.command();
            for i in 0..dof {
                assert!(
                    c.q[i] >= lo[i] && c.q[i] <= hi[i],
                    "{}: joint {i} out of limits: q {} in [{}, {}], qd {}, qdd {}, reference {}, smoother errors {}, tick {}",
                    model.name, c.q[i], lo[i], hi[i], c.qdot[i], core.smoother().qdd()[i], core.reference()[i], core.smoother().errors(), k - first
                );
                assert!(
                    c.qdot[i].abs() <= vmax[i] * (1.0 + 1e-9),
                    "{}: joint {i} too fast",
                    model.name
                );
            }
            let state = c.state().unwrap();
            if state != ControllerState::Tracking {
                assert_eq!(
                    state,
                    ControllerState::Converged,
                    "{}: target {n_target} (FK of {:?}) ended {state:?} after {} ticks, errors {} and {} rad",
                    model.name,
                    &q.as_slice()[..dof],
                    k - first,
                    c.position_error,
                    c.orientation_error
                );
                break;
            }
            assert!(
                k - first < 60_000,
                "{}: target {n_target} still tracking after 60 s: progress {:.4}/{:.4} at {:.3e}, errors {} {}, q {:?} ref {:?} qd {:?} smoother errors {} counters {:?}",
                model.name, core.progress().position(), core.progress().length(), core.progress().speed(), c.position_error, c.orientation_error, &c.q[..dof], &core.reference().as_slice()[..dof], &c.qdot[..dof], core.smoother().errors(), core.counters()
            );
        }
    }
    eprintln!("{}: {n} targets in {k} ticks", model.name);
    core
}

#[test]
fn two_hundred_random_reachable_poses_converge_on_every_shipped_arm() {
    for (file, tip) in [
        ("seed-arm.toml", None),
        ("panda.urdf", Some("panda_link8")),
        ("ur5e.urdf", Some("tool0")),
        ("iiwa14.urdf", Some("tool0")),
    ] {
        let core = random_poses(arm(file, tip), 200, 7);
        let c = core.counters();
        eprintln!(
            "{file}: 200 converged; {} searches, {} joint moves",
            c.searches, c.joint_moves
        );
    }
}

/// `unreachable` means what it says: for a pose the Panda cannot reach
/// (inside its reach bound, but beyond the arm's true reach), the core ends
/// `unreachable`, and the offline solver from the posture the motion began
/// at finds nothing nearer than where the arm stopped.
#[test]
fn unreachable_means_the_offline_solver_from_the_same_start_finds_nothing_better() {
    use rtik_kinematics::{evaluate, solve, SolveOptions, SolveStatus, Tolerance};
    let model = arm("panda.urdf", Some("panda_link8"));
    let position = [0.0, 0.95 * model.reach(), 0.2];
    assert!(
        nalgebra::Vector3::from(position).norm() < model.reach(),
        "inside the reach bound"
    );
    let target = Target::pose(1, 0, position, [0.0, 1.0, 0.0, 0.0]);
    let cfg = CoreConfig {
        velocity_scale: 10.0,
        ..CoreConfig::default()
    };
    let start = model.ready();
    let mut core = ControlCore::new(model.clone(), cfg, start);
    core.offer(&target, Nanos::ZERO).unwrap();
    let mut k = 0;
    while core.state() == ControllerState::Tracking || k == 0 {
        core.tick(&Tick::at(k, PERIOD * k));
        k += 1;
        assert!(k < 60_000, "still tracking after 60 s");
    }
    assert_eq!(core.state(), ControllerState::Unreachable);
    // The stuck path ran a search from the start, then one from where the
    // arm stood.
    assert_eq!(core.counters().searches, 2);
    let goal = Goal::Pose {
        position: position.into(),
        orientation: nalgebra::Quaternion::new(0.0, 1.0, 0.0, 0.0),
    };
    let scaled = |q: &rtik_kinematics::JointVector| {
        evaluate(&model, &goal, q).scaled_error(model.length_scale())
    };
    let opts = SolveOptions {
        tolerance: Tolerance::both(5e-7),
        ..SolveOptions::default()
    };
    let offline = solve(&model, &goal, &start.as_slice()[..model.dof()], &opts);
    assert_ne!(offline.status, SolveStatus::Converged);
    let (at_core, at_offline) = (scaled(core.q()), scaled(&offline.q));
    assert!(
        at_offline >= at_core * (1.0 - 1e-6),
        "offline found {at_offline}, nearer than the core's {at_core}"
    );
    eprintln!(
        "unreachable pose: core error {at_core:.4}, offline {at_offline:.4} ({:?})",
        offline.status
    );
}
