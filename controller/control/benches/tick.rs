//! One tick of the control core in each mode, on the seed arm (8 joints) at
//! the defaults: a streamed Cartesian goal (a new one every 10 ticks, as
//! `track` sends them), a twist stream, a jog stream, and a halted arm. The
//! tick is the whole per-period work of the core (path, IK, output stage,
//! the command), without the transport; each with the collision guard off
//! and on (the arm's 8 shapes against each other and a floor).

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use rtik_control::{CollisionConfig, ControlCore, CoreConfig, Nanos, Tick};
use rtik_kinematics::geometry::Plane;
use rtik_kinematics::{Model, Obstacle, Scene};
use rtik_shared_types::{Frame, Kind, Target, Task};

fn bench(c: &mut Criterion) {
    let arm = Model::seed_arm();
    type Script = fn(u64, u64) -> Option<Target>;
    let modes: [(&str, Script); 4] = [
        ("goal_stream", |k, now| {
            let a = k as f64 * 0.002;
            (k % 10 == 0).then(|| {
                Target::position(k + 1, now, [20.0 + 10.0 * a.cos(), 10.0 * a.sin(), 30.0])
            })
        }),
        ("twist", |k, now| {
            let s = (k as f64 * 0.001).sin();
            (k % 10 == 0).then(|| {
                Target::twist(
                    k + 1,
                    now,
                    Task::Pose,
                    Frame::Tool,
                    [2.0 * s, 1.0, 0.0, 0.0, 0.0, 0.1],
                    0,
                )
            })
        }),
        ("jog", |k, now| {
            let s = (k as f64 * 0.001).sin();
            (k % 10 == 0).then(|| {
                Target::jog(
                    k + 1,
                    now,
                    &[0.2 * s, 0.1, -0.1, 0.1, 0.0, 0.1, 0.0, 0.1],
                    0,
                )
            })
        }),
        ("halted", |k, now| {
            (k == 0).then(|| Target::of_kind(Kind::Halt, 1, now))
        }),
    ];
    let floor = Scene::from_obstacles(&[Obstacle::Plane(Plane {
        normal: Vector3::z(),
        offset: -3.0,
    })]);
    for ((name, script), guard) in modes.iter().flat_map(|m| [(*m, false), (*m, true)]) {
        let cfg = CoreConfig {
            collision: CollisionConfig {
                enabled: guard,
                stop_distance: None,
            },
            ..CoreConfig::default()
        };
        let mut core = ControlCore::new(arm.clone(), cfg, arm.ready());
        core.set_scene(&floor).expect("a floor below the base");
        let mut k = 0u64;
        let suffix = if guard { "_guarded" } else { "" };
        c.bench_function(&format!("tick_{name}_seed_arm{suffix}"), |b| {
            b.iter(|| {
                // 1 kHz.
                let now = Nanos::from_millis(1) * k;
                if let Some(t) = script(k, now.as_nanos()) {
                    let _ = core.offer(&t, now);
                }
                core.tick(&Tick::at(k, now));
                k += 1;
                core.command().q[0]
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
