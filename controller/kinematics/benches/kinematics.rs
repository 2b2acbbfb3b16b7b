//! Criterion benches of the kinematics hot paths on the seed arm: FK, the
//! Jacobians, one step of each method, one full iteration of the default
//! method (FK + Jacobian + step), and whole solves; and one iteration,
//! position and pose, on every shipped arm (6, 7 and 8 joints); and the
//! signed distances of the collision shapes (capsule to capsule, plane and
//! box), alone and as the pass over an arm of 10 capsules would make it.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use rtik_kinematics::geometry::{Cuboid, Plane};
use rtik_kinematics::rng::SplitMix64;
use rtik_kinematics::{
    evaluate, evaluate_into, solve, step, ChainState, Evaluation, Goal, Method, Model,
    SolveOptions, StepOptions, UrdfChain,
};
use rtik_kinematics::{Frame, Obstacle, MAX_JOINTS};
use std::hint::black_box;

mod cell;

fn benches(c: &mut Criterion) {
    let arm = Model::seed_arm();
    let q = arm.ready();
    let target = Goal::Position(Vector3::new(20.0, 20.0, 20.0));
    let mut state = ChainState::default();

    c.bench_function("fk", |b| {
        b.iter(|| arm.forward_into(black_box(&q), &mut state))
    });
    arm.forward_into(&q, &mut state);
    c.bench_function("jacobian_position", |b| {
        b.iter(|| black_box(&state).position_jacobian())
    });
    c.bench_function("jacobian_pose", |b| {
        b.iter(|| black_box(&state).pose_jacobian())
    });

    let ev = evaluate(&arm, &target, &q);
    for method in Method::ALL {
        let opts = StepOptions::with_method(method);
        c.bench_function(&format!("step_{method}"), |b| {
            b.iter(|| {
                let mut qq = q;
                step(&arm, black_box(&target), black_box(&ev), &mut qq, &opts);
                qq
            })
        });
    }
    let pose = Goal::pose_of(&arm.tip(&(q * 0.5)));
    let ev_pose = evaluate(&arm, &pose, &q);
    c.bench_function("step_lm_pose", |b| {
        b.iter(|| {
            let mut qq = q;
            step(
                &arm,
                black_box(&pose),
                black_box(&ev_pose),
                &mut qq,
                &StepOptions::default(),
            );
            qq
        })
    });

    // One iteration of the default method as the controller runs it:
    // FK + error, Jacobian and step.
    let opts = StepOptions::default();
    let mut ev_buf = Evaluation::default();
    c.bench_function("iteration_lm_position", |b| {
        b.iter(|| {
            let mut qq = q;
            evaluate_into(&arm, black_box(&target), &qq, &mut ev_buf);
            step(&arm, &target, &ev_buf, &mut qq, &opts);
            qq
        })
    });

    let start = &q.as_slice()[..arm.dof()];
    let solve_opts = SolveOptions::default();
    c.bench_function("solve_lm_position_from_ready", |b| {
        b.iter(|| solve(&arm, black_box(&target), start, &solve_opts))
    });
    c.bench_function("solve_lm_pose_from_ready", |b| {
        b.iter(|| solve(&arm, black_box(&pose), start, &solve_opts))
    });
    let home = [0.0; 8];
    c.bench_function("solve_lm_position_from_home_singular", |b| {
        b.iter(|| {
            solve(
                &arm,
                black_box(&Goal::Position(Vector3::zeros())),
                &home,
                &solve_opts,
            )
        })
    });
}

/// One `lm` iteration (FK + error + Jacobian + step) on each shipped arm,
/// position and pose, from the middle of the limits toward the FK of a
/// random posture.
fn per_arm(c: &mut Criterion) {
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    for (file, tip) in [
        ("ur5e.urdf", Some("tool0")),
        ("panda.urdf", Some("panda_link8")),
        ("iiwa14.urdf", Some("tool0")),
        ("seed-arm.toml", None),
    ] {
        let chain = UrdfChain {
            base_link: None,
            tip_link: tip.map(String::from),
        };
        let arm = Model::from_file(&models.join(file), &chain).expect("a shipped model");
        let mut q = arm.home();
        for i in 0..arm.dof() {
            q[i] = 0.5 * (arm.lower_limits()[i] + arm.upper_limits()[i]);
        }
        let tip = arm.tip(&arm.random_configuration(&mut SplitMix64::new(3)));
        let opts = StepOptions::default();
        let mut ev = Evaluation::default();
        for (task, goal) in [
            ("position", Goal::Position(tip.p)),
            ("pose", Goal::pose_of(&tip)),
        ] {
            let name = format!("iteration_lm_{task}_{}_{}joints", arm.name, arm.dof());
            c.bench_function(&name, |b| {
                b.iter(|| {
                    let mut qq = q;
                    evaluate_into(&arm, black_box(&goal), &qq, &mut ev);
                    step(&arm, &goal, &ev, &mut qq, &opts);
                    qq
                })
            });
        }
        if !arm.collision().is_empty() {
            // The pass a tick makes: every body's frame, the shapes placed,
            // the closest pair of the arm and of the arm and a floor and a box.
            let (_, floor, table) = cell::cell();
            let scale = arm.length_scale();
            let obstacles = [
                Obstacle::Plane(Plane {
                    offset: floor.offset - 0.05 * scale,
                    ..floor
                }),
                Obstacle::Cuboid(Cuboid {
                    centre: table.centre * scale,
                    half: table.half * scale,
                    ..table
                }),
            ];
            let name = format!(
                "collision_pass_{}_{}shapes_{}pairs",
                arm.name,
                arm.collision().shapes().len(),
                arm.collision().pairs().count()
            );
            let mut state = ChainState::default();
            let mut bodies = [Frame::IDENTITY; MAX_JOINTS + 1];
            let mut world = arm.world_shapes(&q);
            c.bench_function(&name, |b| {
                b.iter(|| {
                    arm.forward_bodies_into(black_box(&q), &mut state, &mut bodies);
                    arm.collision().place(&bodies, &mut world);
                    arm.collision()
                        .closest(&world, &obstacles)
                        .map(|c| c.distance)
                })
            });
        }
    }
}

fn distances(c: &mut Criterion) {
    use rtik_kinematics::geometry::{capsule_capsule, capsule_cuboid, capsule_plane};
    let (capsules, floor, table) = cell::cell();
    let mut g = c.benchmark_group("distance");
    g.bench_function("capsule_capsule", |b| {
        b.iter(|| capsule_capsule(black_box(&capsules[0]), black_box(&capsules[1])).0)
    });
    g.bench_function("capsule_plane", |b| {
        b.iter(|| capsule_plane(black_box(&capsules[0]), black_box(&floor)).0)
    });
    g.bench_function("capsule_cuboid", |b| {
        b.iter(|| capsule_cuboid(black_box(&capsules[0]), black_box(&table)).0)
    });
    g.bench_function("arm_of_10_in_a_cell", |b| {
        b.iter(|| cell::pass(black_box(&capsules), &floor, &table))
    });
    g.finish();
}

criterion_group! {
    name = kinematics;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benches, per_arm, distances
}
criterion_main!(kinematics);
