//! A streamed trajectory in the pure core: a circle sampled at 100 Hz (the
//! `track` scenario's, on the seed arm) is followed by the command, which
//! keeps every joint limit, close to the continuous circle once the arm
//! has caught up with a trajectory that starts at full speed.

use nalgebra::Vector3;
use rtik_control::{ControlCore, CoreConfig, Nanos, Tick};
use rtik_kinematics::Model;
use rtik_shared_types::{ControllerState, Target};

const PERIOD: Nanos = Nanos::from_millis(1);

fn circle(d: f64) -> Vector3<f64> {
    let (cx, cy, cz, r) = (20.0, 0.0, 30.0, 10.0);
    let a = d / r;
    Vector3::new(cx + r * a.cos(), cy + r * a.sin(), cz)
}

fn percentile(v: &[f64], p: f64) -> f64 {
    let mut w = v.to_vec();
    w.sort_by(|a, b| a.partial_cmp(b).unwrap());
    w[((w.len() - 1) as f64 * p) as usize]
}

#[test]
fn a_circle_streamed_at_100_hz_is_followed_close_to_its_continuous_path() {
    let arm = Model::seed_arm();
    let ready = arm.ready();
    let mut core = ControlCore::new(arm, CoreConfig::default(), ready);
    core.offer(&Target::position(1, 1, circle(0.0).into()), Nanos::ZERO)
        .unwrap();
    let mut k = 0u64;
    while core.state() != ControllerState::Converged {
        core.tick(&Tick::at(k, PERIOD * k));
        k += 1;
        // A bound, so that a goal never reached fails instead of hanging.
        assert!(
            k < 60_000,
            "not at the circle's start after 60 s: {:?}",
            core.state()
        );
    }
    let (start, speed) = (k, 20.0);
    let mut errors = Vec::new();
    for j in 0..3000u64 {
        let now = PERIOD * (start + j);
        let t = j as f64 * 1e-3;
        if j % 10 == 0 {
            let p = circle(speed * t);
            core.offer(&Target::position(2 + j, now.as_nanos(), p.into()), now)
                .unwrap();
        }
        core.tick(&Tick::at(start + j, now));
        // The command is the setpoint for one period on.
        let want = circle(speed * (t + 1e-3));
        errors.push((Vector3::from(core.command().tip) - want).norm());
    }
    let settled = &errors[1000..];
    let (p50, p99, max) = (
        percentile(settled, 0.5),
        percentile(settled, 0.99),
        percentile(settled, 1.0),
    );
    eprintln!(
        "circle at 20 units/s, after 1 s: p50 {p50:.3} p99 {p99:.3} max {max:.3} units; first 1 s max {:.3}",
        percentile(&errors[..1000], 1.0)
    );
    // Measured: p50 0.30, max 0.45 (docs/measurements.md). A sample is 0.2
    // units on from the last at 20 units/s; the same circle aimed at each
    // sample from rest lagged 2 units.
    assert!(p50 < 0.4 && max < 0.6, "p50 {p50}, max {max}");
}
