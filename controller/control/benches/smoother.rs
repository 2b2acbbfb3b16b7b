//! The jerk-limited output stage: one step of the commanded state toward a
//! reference that moves every tick (a sine per joint), on the seed arm (8
//! joints) and the UR5e (6), at the default limits.

use criterion::{criterion_group, criterion_main, Criterion};
use rtik_control::{JointSmoother, MotionLimits};
use rtik_kinematics::{JointVector, Model, UrdfChain};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    let ur5e = Model::from_file(
        &models.join("ur5e.urdf"),
        &UrdfChain {
            base_link: None,
            tip_link: Some("tool0".into()),
        },
    )
    .expect("the shipped UR5e");
    for model in [Model::seed_arm(), ur5e] {
        // The controller's defaults: 180 deg/s, 600 deg/s^2, 30000 deg/s^3.
        let d = rtik_control::CoreConfig::default();
        let limits = MotionLimits::of(
            &model,
            d.joint_velocity,
            d.joint_acceleration,
            d.joint_jerk,
            1.0,
        );
        let start = model.ready();
        let mut s = JointSmoother::new(&model, limits, 1e-3, &start);
        let zero = JointVector::zeros();
        let mut k = 0u64;
        c.bench_function(
            &format!("smoother_step_{}_{}joints", model.name, model.dof()),
            |b| {
                b.iter(|| {
                    k += 1;
                    let t = k as f64 * 1e-3;
                    let mut reference = start;
                    for i in 0..model.dof() {
                        reference[i] += 0.5 * (t * (1.0 + 0.1 * i as f64)).sin();
                    }
                    s.step(black_box(&reference), &zero);
                    s.q()[0]
                })
            },
        );
    }
}

criterion_group! {
    name = smoother;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(smoother);
