//! The collision guard in the pure core: jogs, twists and goals aimed at
//! the floor, a box and the arm itself slow down and stop short of the
//! stop distance within every joint limit, and can leave again.

use nalgebra::Vector3;
use rtik_control::{CollisionConfig, ControlCore, CoreConfig, Nanos, Tick};
use rtik_kinematics::geometry::{capsule_capsule, Cuboid, Plane};
use rtik_kinematics::{JointVector, Model, Obstacle, Other, Scene, UrdfChain};
use rtik_shared_types::{ControllerState, Frame, Slowing, Target, Task};

const PERIOD: Nanos = Nanos::from_millis(1);

fn guarded() -> CoreConfig {
    CoreConfig {
        collision: CollisionConfig {
            enabled: true,
            stop_distance: None,
        },
        ..CoreConfig::default()
    }
}

fn panda() -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/panda.urdf");
    let chain = UrdfChain {
        base_link: None,
        tip_link: Some("panda_hand_tcp".into()),
    };
    Model::from_urdf_file(&path, &chain).unwrap()
}

/// MoveIt's "ready" posture of the Panda (its panda_arm.srdf): the elbow up,
/// the hand down in front.
fn ready(arm: &Model) -> JointVector {
    arm.joint_vector(&[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
        .unwrap()
}

/// The least distance at `q` over every checked pair, computed afresh from
/// the shapes (not from the guard's record): the arm's pairs, and each
/// moving shape and obstacle but those touching at home.
fn least(model: &Model, obstacles: &[Obstacle], q: &JointVector) -> f64 {
    let (w, home) = (model.world_shapes(q), model.world_shapes(&model.home()));
    let c = model.collision();
    let mut d = f64::INFINITY;
    for (i, j) in c.pairs() {
        d = d.min(capsule_capsule(&w[i], &w[j]).0);
    }
    for (i, s) in c.shapes().iter().enumerate() {
        if s.body > 0 {
            for o in obstacles {
                if o.distance(&home[i]).0 > 0.0 {
                    d = d.min(o.distance(&w[i]).0);
                }
            }
        }
    }
    d
}

/// The guard's stop distance for `arm`.
fn stop_of(arm: &Model) -> f64 {
    ControlCore::new(arm.clone(), guarded(), arm.home())
        .guard_distances()
        .stop
}

struct Run {
    core: ControlCore,
    obstacles: Vec<Obstacle>,
    k: u64,
    least: f64,
    slowed: u64,
}

impl Run {
    fn new(model: Model, obstacles: Vec<Obstacle>, start: JointVector) -> Run {
        let mut core = ControlCore::new(model, guarded(), start);
        core.set_scene(&Scene::from_obstacles(&obstacles)).unwrap();
        Run {
            core,
            obstacles,
            k: 0,
            least: f64::INFINITY,
            slowed: 0,
        }
    }

    fn offer(&mut self, t: Target) {
        self.core.offer(&t, PERIOD * self.k).unwrap();
    }

    fn ticks(&mut self, n: u64) {
        let limits = *self.core.smoother().limits();
        for _ in 0..n {
            self.core.tick(&Tick::at(self.k, PERIOD * self.k));
            self.k += 1;
            let q = *self.core.q();
            let model = self.core.model();
            assert!(model.within_limits(&q));
            for j in 0..model.dof() {
                assert!(self.core.smoother().qd()[j].abs() <= limits.velocity[j] * (1.0 + 1e-9));
                assert!(
                    self.core.smoother().qdd()[j].abs() <= limits.acceleration[j] * (1.0 + 1e-9)
                );
            }
            self.least = self.least.min(least(model, &self.obstacles, &q));
            if self.core.slowing() == Slowing::Collision {
                self.slowed += 1;
            }
        }
    }

    fn still(&self) -> bool {
        self.core.smoother().still()
    }
}

fn floor(z: f64) -> Obstacle {
    Obstacle::Plane(Plane {
        normal: Vector3::z(),
        offset: z,
    })
}

#[test]
fn a_jog_into_the_floor_stops_short_of_the_stop_distance() {
    let arm = panda();
    let stop = stop_of(&arm);
    // Joint 2 forward at full speed folds the arm down onto a table 20 cm
    // up (below the shoulder, which link 2's capsule reaches at 27 cm).
    let table = 0.2;
    let mut run = Run::new(arm.clone(), vec![floor(table)], ready(&arm));
    let mut qd = vec![0.0; 7];
    qd[1] = 2.0;
    for _ in 0..40 {
        run.offer(Target::jog(1, 0, &qd, 200_000_000));
        run.ticks(50);
    }
    assert!(
        run.still(),
        "not at rest against the floor: qd {:?} slowing {:?} state {:?}",
        run.core.smoother().qd(),
        run.core.slowing(),
        run.core.state()
    );
    assert!(
        run.least >= stop * 0.99,
        "came within {} (stop {stop})",
        run.least
    );
    assert!(run.least < stop * 3.0, "stopped far off: {}", run.least);
    assert!(run.slowed > 0);
    assert_eq!(run.core.slowing(), Slowing::Collision);
    let c = run.core.closest().unwrap();
    assert!(matches!(c.other, Other::Obstacle(0)), "{c:?}");
    // Backing away is free.
    let before = least(run.core.model(), &run.obstacles, run.core.q());
    qd[1] = -1.0;
    run.offer(Target::jog(2, 0, &qd, 200_000_000));
    run.ticks(300);
    let after = least(run.core.model(), &run.obstacles, run.core.q());
    assert!(
        after > before + 0.03,
        "{before} -> {after}: {:?} {:?}",
        run.core.q(),
        run.core.closest()
    );
}

#[test]
fn a_twist_down_into_a_box_slows_and_stops_above_it() {
    let arm = panda();
    let stop = stop_of(&arm);
    let tip = arm.tip(&ready(&arm)).p;
    let table = Obstacle::Cuboid(Cuboid {
        centre: Vector3::new(tip.x, tip.y, 0.1),
        r: nalgebra::Matrix3::identity(),
        half: Vector3::new(1.0, 1.0, 0.05),
    });
    let mut run = Run::new(arm.clone(), vec![table], ready(&arm));
    for s in 0..60 {
        run.offer(Target::twist(
            s + 1,
            0,
            Task::Position,
            Frame::Base,
            [0.0, 0.0, -0.5, 0.0, 0.0, 0.0],
            200_000_000,
        ));
        run.ticks(50);
    }
    assert!(
        run.least >= stop * 0.99,
        "came within {} (stop {stop})",
        run.least
    );
    assert!(run.slowed > 0);
    // The tip ended above the box's top (z 0.15), short of it.
    assert!(
        run.core.command().tip[2] > 0.15,
        "{:?}",
        run.core.command().tip
    );
}

#[test]
fn a_joints_goal_through_the_floor_stops_short_and_holds() {
    let arm = panda();
    let stop = stop_of(&arm);
    let mut goal = ready(&arm);
    goal[1] = 1.5; // folded down through a table 20 cm up
    let table = 0.2;
    let mut run = Run::new(arm.clone(), vec![floor(table)], ready(&arm));
    run.offer(Target::joints(1, 0, &goal.as_slice()[..7]));
    run.ticks(5000);
    assert!(
        run.least >= stop * 0.99,
        "came within {} (stop {stop})",
        run.least
    );
    assert_ne!(run.core.state(), ControllerState::Converged);
    assert!(run.still());
    assert!(
        (run.core.q()[1] - goal[1]).abs() > 0.1,
        "{:?}",
        run.core.q()
    );
    eprintln!(
        "state {:?} ref {:?} q {:?}",
        run.core.state(),
        run.core.reference(),
        run.core.q()
    );
    assert_eq!(run.core.slowing(), Slowing::Collision);
}

#[test]
fn folding_the_seed_arm_onto_itself_stops_before_contact() {
    let arm = Model::seed_arm();
    let stop = stop_of(&arm);
    let mut run = Run::new(arm.clone(), vec![], arm.home());
    let mut qd = vec![0.0; 8];
    qd[3] = 1.5;
    qd[5] = 1.5;
    for _ in 0..40 {
        run.offer(Target::jog(1, 0, &qd, 200_000_000));
        run.ticks(50);
    }
    assert!(
        run.least >= stop * 0.99,
        "came within {} (stop {stop})",
        run.least
    );
    assert!(run.slowed > 0);
    let c = run.core.closest().unwrap();
    assert!(matches!(c.other, Other::Shape(_)), "{c:?}");
}

#[test]
fn without_obstacles_or_shapes_nothing_is_slowed() {
    // The UR5e has no shapes yet: the guard does nothing.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/ur5e.urdf");
    let chain = UrdfChain {
        base_link: None,
        tip_link: Some("tool0".into()),
    };
    let ur = Model::from_urdf_file(&path, &chain).unwrap();
    assert!(ur.collision().is_empty());
    let mut run = Run::new(ur.clone(), vec![floor(10.0)], ur.ready());
    let mut qd = vec![0.0; 6];
    qd[1] = 1.0;
    run.offer(Target::jog(1, 0, &qd, 100_000_000));
    run.ticks(100);
    assert_eq!(run.slowed, 0);
    assert!(run.core.closest().is_none());
}

#[test]
fn switched_off_the_guard_lets_a_jog_through_the_floor() {
    // The control: the same jog as above without the guard goes through.
    let arm = panda();
    let mut core = ControlCore::new(arm.clone(), CoreConfig::default(), ready(&arm));
    core.set_scene(&Scene::from_obstacles(&[floor(0.2)]))
        .unwrap();
    let mut qd = vec![0.0; 7];
    qd[1] = 2.0;
    let mut lowest = f64::INFINITY;
    for k in 0..2000u64 {
        if k % 50 == 0 {
            core.offer(&Target::jog(1, 0, &qd, 200_000_000), PERIOD * k)
                .unwrap();
        }
        core.tick(&Tick::at(k, PERIOD * k));
        lowest = lowest.min(least(&arm, &[floor(0.2)], core.q()));
    }
    assert!(lowest < 0.0, "{lowest}");
    assert_ne!(core.slowing(), Slowing::Collision);
}
