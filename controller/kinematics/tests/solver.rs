//! IK solvers: Table I from home, singular starts, limits, invalid input,
//! determinism, the null-space objective and the per-step joint bound.

use nalgebra::{Quaternion, Vector3};
use proptest::prelude::*;
use rtik_kinematics::rng::SplitMix64;
use rtik_kinematics::table1::{run_all, RUNS};
use rtik_kinematics::{
    evaluate, solve, step, Goal, InvalidInput, JointVector, Method, Model, NullSpace, Objective,
    SolveOptions, SolveStatus, StepOptions, Tolerance,
};

fn start_of(model: &Model, q: &JointVector) -> Vec<f64> {
    q.as_slice()[..model.dof()].to_vec()
}

#[test]
fn table1_default_method_reaches_every_target_inside_the_ball() {
    let arm = Model::seed_arm();
    let mut inside = 0;
    for (run, sol) in run_all(&arm, &SolveOptions::default()) {
        if run.inside() {
            inside += 1;
            assert_eq!(sol.status, SolveStatus::Converged, "run {}", run.number);
            assert!(
                sol.position_error < 1e-6,
                "run {}: error {}",
                run.number,
                sol.position_error
            );
            assert!((sol.tip.p - run.target_vector()).norm() < 1e-6);
        }
    }
    assert_eq!(inside, 8, "13 runs, 5 of them outside the 56-ball");
}

#[test]
fn table1_targets_outside_the_ball_end_at_the_nearest_point_reported_unreachable() {
    let arm = Model::seed_arm();
    let mut outside = 0;
    for (run, sol) in run_all(&arm, &SolveOptions::default()) {
        if !run.inside() {
            outside += 1;
            assert_eq!(sol.status, SolveStatus::Unreachable, "run {}", run.number);
            let nearest = run.nearest_reachable();
            assert!(
                (sol.tip.p - nearest).norm() < 1e-3,
                "run {}: tip {:?}, nearest {:?}",
                run.number,
                sol.tip.p,
                nearest
            );
            let residual = run.target_vector().norm() - 56.0;
            assert!((sol.position_error - residual).abs() < 1e-3);
        }
    }
    assert_eq!(outside, 5, "runs 4, 5, 6, 8, 11 lie outside the 56-ball");
}

#[test]
fn table1_runs_12_and_13_are_bit_identical() {
    let arm = Model::seed_arm();
    for method in Method::ALL {
        let rows = run_all(&arm, &SolveOptions::with_method(method));
        assert_eq!(RUNS[11].target, RUNS[12].target);
        let (a, b) = (&rows[11].1, &rows[12].1);
        assert_eq!(a, b, "{method}");
        for i in 0..arm.dof() {
            assert_eq!(a.q[i].to_bits(), b.q[i].to_bits());
        }
    }
}

#[test]
fn seed_method_shows_the_papers_residuals_on_its_good_runs() {
    // The paper's good runs end ~0.02-0.08 short: the loop stops at the last
    // sub-step while the tip lags ~10 sub-steps behind (gamma = 0.1).
    let arm = Model::seed_arm();
    let rows = run_all(&arm, &SolveOptions::with_method(Method::Seed));
    for n in [1, 2, 3, 12] {
        let sol = &rows[n - 1].1;
        assert!(
            sol.position_error > 0.01 && sol.position_error < 0.08,
            "run {n}: {}",
            sol.position_error
        );
        assert_eq!(sol.iterations, 10_000);
    }
}

#[test]
fn from_home_every_reachable_target_converges() {
    // Home is a rank-1 singularity: a pure pseudo-inverse cannot move the tip
    // in x or along the arm. The solver must still get there.
    let arm = Model::seed_arm();
    let home = start_of(&arm, &JointVector::zeros());
    let mut rng = SplitMix64::new(7);
    let special = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(56.0, 0.0, 0.0),
        Vector3::new(0.0, 0.0, 20.0),
        Vector3::new(10.0, 0.0, 50.0),
        Vector3::new(0.0, 0.0, -40.0),
    ];
    let mut targets: Vec<Vector3<f64>> = special.to_vec();
    for _ in 0..300 {
        let q = arm.random_configuration(&mut rng);
        targets.push(arm.tip_position(&q));
    }
    for method in [Method::Lm, Method::Dls] {
        for t in &targets {
            // Damped least squares crawls at full stretch: boundary targets
            // are left to the default method.
            if method == Method::Dls && t.norm() > 55.0 {
                continue;
            }
            let sol = solve(
                &arm,
                &Goal::Position(*t),
                &home,
                &SolveOptions::with_method(method),
            );
            assert_eq!(
                sol.status,
                SolveStatus::Converged,
                "{method} target {t:?}: {sol:?}"
            );
        }
    }
}

#[test]
fn random_reachable_targets_converge_from_ready_position_and_pose() {
    let arm = Model::seed_arm();
    let ready = start_of(&arm, &arm.ready());
    let mut rng = SplitMix64::new(42);
    let n = 500;
    let (mut ok_pos, mut ok_pose) = (0, 0);
    for _ in 0..n {
        let q = arm.random_configuration(&mut rng);
        let tip = arm.tip(&q);
        let p = solve(
            &arm,
            &Goal::Position(tip.p),
            &ready,
            &SolveOptions::default(),
        );
        ok_pos += (p.position_error < 1e-5) as usize;
        let s = solve(&arm, &Goal::pose_of(&tip), &ready, &SolveOptions::default());
        ok_pose += (s.position_error < 1e-5 && s.orientation_error < 1e-5) as usize;
        if s.status == SolveStatus::Converged {
            let got = arm.tip(&s.q);
            assert!((got.p - tip.p).norm() < 1e-5 && (got.r - tip.r).norm() < 1e-5);
        }
    }
    assert!(ok_pos >= n * 999 / 1000, "position: {ok_pos}/{n}");
    assert!(ok_pose >= n * 995 / 1000, "pose: {ok_pose}/{n}");
}

#[test]
fn invalid_inputs_are_rejected_before_any_work() {
    let arm = Model::seed_arm();
    let home = start_of(&arm, &JointVector::zeros());
    let opts = SolveOptions::default();
    let cases: Vec<(Goal, Vec<f64>, InvalidInput)> = vec![
        (
            Goal::Position(Vector3::new(f64::NAN, 0.0, 0.0)),
            home.clone(),
            InvalidInput::NonFiniteTarget,
        ),
        (
            Goal::Position(Vector3::new(0.0, f64::INFINITY, 0.0)),
            home.clone(),
            InvalidInput::NonFiniteTarget,
        ),
        (
            Goal::Pose {
                position: Vector3::new(1.0, 2.0, 3.0),
                orientation: Quaternion::new(1.0, 1.0, 0.0, 0.0),
            },
            home.clone(),
            InvalidInput::NonUnitQuaternion,
        ),
        (
            Goal::Pose {
                position: Vector3::new(1.0, 2.0, 3.0),
                orientation: Quaternion::new(f64::NAN, 0.0, 0.0, 0.0),
            },
            home.clone(),
            InvalidInput::NonFiniteTarget,
        ),
        (
            Goal::Position(Vector3::new(1.0, 2.0, 3.0)),
            vec![0.0; 7],
            InvalidInput::WrongDimension {
                expected: 8,
                got: 7,
            },
        ),
        (
            Goal::Position(Vector3::new(1.0, 2.0, 3.0)),
            vec![0.0; 9],
            InvalidInput::WrongDimension {
                expected: 8,
                got: 9,
            },
        ),
        (
            Goal::Position(Vector3::new(1.0, 2.0, 3.0)),
            vec![0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            InvalidInput::NonFiniteStart,
        ),
        (
            Goal::Position(Vector3::new(1.0, 2.0, 3.0)),
            vec![0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            InvalidInput::StartOutsideLimits { joint: 1 },
        ),
    ];
    for (target, start, why) in cases {
        let sol = solve(&arm, &target, &start, &opts);
        assert_eq!(sol.status, SolveStatus::Invalid(why));
        assert_eq!(sol.iterations, 0);
    }
    let pose = Goal::Pose {
        position: Vector3::new(1.0, 2.0, 3.0),
        orientation: Quaternion::identity(),
    };
    // Position-only methods refuse a pose, saying which method solves one.
    for method in [Method::Seed, Method::Dls] {
        let sol = solve(&arm, &pose, &home, &SolveOptions::with_method(method));
        assert_eq!(
            sol.status,
            SolveStatus::Invalid(InvalidInput::PositionOnlyMethod { method })
        );
        assert_eq!(sol.iterations, 0);
        let SolveStatus::Invalid(why) = sol.status else {
            unreachable!()
        };
        assert_eq!(
            why.to_string(),
            format!("the {method} method solves position targets only; pose targets need lm")
        );
    }
    let sol = solve(&arm, &pose, &home, &SolveOptions::with_method(Method::Lm));
    assert!(!matches!(sol.status, SolveStatus::Invalid(_)), "{sol:?}");
    let bad = SolveOptions {
        tolerance: Tolerance {
            position: -1.0,
            orientation: 1e-9,
        },
        ..SolveOptions::default()
    };
    let sol = solve(
        &arm,
        &Goal::Position(Vector3::new(1.0, 2.0, 3.0)),
        &home,
        &bad,
    );
    assert_eq!(sol.status, SolveStatus::Invalid(InvalidInput::BadOption));
}

#[test]
fn an_exhausted_budget_is_reported_not_converged() {
    let arm = Model::seed_arm();
    let opts = SolveOptions {
        max_iterations: 2,
        ..SolveOptions::default()
    };
    let sol = solve(
        &arm,
        &Goal::Position(Vector3::new(20.0, 20.0, 20.0)),
        &start_of(&arm, &arm.ready()),
        &opts,
    );
    assert_eq!(sol.status, SolveStatus::NotConverged);
    assert_eq!(sol.iterations, 2);
}

#[test]
fn a_target_blocked_by_joint_limits_is_unreachable_not_a_wrong_answer() {
    // A one-joint arm limited to [-90, 90] deg cannot point backwards.
    let text = "name = \"one\"\nconvention = \"chain\"\ntool = [{ tx = 1 }]\n[[joints]]\naxis = \"z\"\nlimits = [-90, 90]\n";
    let m = Model::from_toml_str(text, std::path::Path::new("one.toml")).unwrap();
    let sol = solve(
        &m,
        &Goal::Position(Vector3::new(-1.0, 0.2, 0.0)),
        &[0.0],
        &SolveOptions::default(),
    );
    assert_eq!(sol.status, SolveStatus::Unreachable);
    assert!(m.within_limits(&sol.q));
}

#[test]
fn null_space_objective_never_disturbs_the_task() {
    let arm = Model::seed_arm();
    let mut rng = SplitMix64::new(3);
    for objective in [Objective::JointLimits, Objective::RestPosture(arm.ready())] {
        let with = StepOptions {
            null_space: Some(NullSpace {
                objective,
                gain: 0.5,
            }),
            ..StepOptions::default()
        };
        for _ in 0..200 {
            let q0 = arm.random_configuration(&mut rng);
            // Pull the joints away from the limits so none is masked.
            let q0 = q0 * 0.5;
            let tip = arm.tip_position(&q0);
            // Goal equal to the tip: the task step is zero, so whatever moves
            // is the null-space term, and it must not move the tip (first order).
            let target = Goal::Position(tip);
            let ev = evaluate(&arm, &target, &q0);
            let mut q = q0;
            let r = step(&arm, &target, &ev, &mut q, &with);
            assert!(r.dq.norm() > 1e-6, "the objective moves the joints");
            let jac = arm.forward(&q0).position_jacobian();
            assert!(
                (jac * r.dq).norm() < 1e-9 * r.dq.norm().max(1.0),
                "J dq = {:?}",
                jac * r.dq
            );
        }
    }
}

#[test]
fn joint_limit_objective_moves_joints_toward_mid_range_and_solves_the_same_task() {
    let arm = Model::seed_arm();
    let ready = start_of(&arm, &arm.ready());
    let target = Goal::Position(Vector3::new(20.0, 20.0, 20.0));
    let plain = solve(&arm, &target, &ready, &SolveOptions::default());
    let mut opts = SolveOptions::default();
    opts.step.null_space = Some(NullSpace {
        objective: Objective::JointLimits,
        gain: 0.2,
    });
    let sol = solve(&arm, &target, &ready, &opts);
    assert_eq!(sol.status, SolveStatus::Converged);
    assert_eq!(plain.status, SolveStatus::Converged);
    // H = sum ((q - mid) / range)^2; every joint's mid-range is 0 here.
    let h = |q: &JointVector| {
        (0..arm.dof())
            .map(|i| (q[i] / (arm.upper_limits()[i] - arm.lower_limits()[i])).powi(2))
            .sum::<f64>()
    };
    assert!(
        h(&sol.q) < h(&plain.q),
        "with {} vs without {}",
        h(&sol.q),
        h(&plain.q)
    );
}

#[test]
fn joint_step_bound_holds_on_every_step() {
    let arm = Model::seed_arm();
    let bound = JointVector::repeat(0.01);
    let opts = StepOptions {
        max_joint_step: Some(bound),
        ..StepOptions::default()
    };
    let target = Goal::Position(Vector3::new(-40.0, 10.0, 5.0));
    let mut q = arm.ready();
    for _ in 0..500 {
        let ev = evaluate(&arm, &target, &q);
        let before = q;
        step(&arm, &target, &ev, &mut q, &opts);
        for i in 0..arm.dof() {
            assert!((q[i] - before[i]).abs() <= 0.01 + 1e-15);
        }
    }
    // and it still gets there
    let ev = evaluate(&arm, &target, &q);
    assert!(ev.error < 1e-6, "{}", ev.error);
}

#[test]
fn only_lm_solves_poses() {
    assert_eq!(Method::ALL.map(Method::solves_pose), [false, false, true]);
    assert_eq!(Method::pose_methods().to_string(), "lm");
}

#[test]
fn method_names_round_trip_and_unknown_names_say_what_is_allowed() {
    for m in Method::ALL {
        assert_eq!(m.name().parse::<Method>().unwrap(), m);
    }
    let e = "newton".parse::<Method>().unwrap_err();
    assert!(e.to_string().contains("seed, dls, lm"), "{e}");
}

fn arb_target() -> impl Strategy<Value = Vector3<f64>> {
    // inside, on and far outside the 56-ball
    (
        prop::array::uniform3(-1.0f64..1.0),
        prop_oneof![0.0f64..56.0, Just(56.0), 56.0f64..500.0, Just(1e6)],
    )
        .prop_map(|(d, r)| {
            let v = Vector3::from(d);
            if v.norm() < 1e-9 {
                Vector3::new(0.0, 0.0, r)
            } else {
                v.normalize() * r
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn solutions_respect_limits_and_are_finite(
        t in arb_target(), start in prop::array::uniform8(-1.0f64..1.0), m in 0usize..3,
        pose in any::<bool>(), qa in prop::array::uniform4(-1.0f64..1.0)
    ) {
        let arm = Model::seed_arm();
        let method = Method::ALL[m];
        let mut q0 = JointVector::zeros();
        for i in 0..8 {
            q0[i] = start[i] * arm.upper_limits()[i];
        }
        let target = if pose && method.solves_pose() {
            Goal::Pose { position: t, orientation: Quaternion::new(qa[0], qa[1], qa[2], qa[3] + 1.5).normalize() }
        } else {
            Goal::Position(t)
        };
        let mut opts = SolveOptions::with_method(method);
        opts.seed_substeps = 200;
        let sol = solve(&arm, &target, &start_of(&arm, &q0), &opts);
        prop_assert!(!matches!(sol.status, SolveStatus::Invalid(_)));
        prop_assert!(sol.q.iter().all(|x| x.is_finite()) && sol.position_error.is_finite() && sol.orientation_error.is_finite());
        prop_assert!(arm.within_limits(&sol.q), "{:?}", sol.q);
        if t.norm() > 56.0 + 1e-9 {
            prop_assert!(sol.status != SolveStatus::Converged);
            if method == Method::Lm {
                prop_assert_eq!(sol.status, SolveStatus::Unreachable);
                // The stretched arm points anywhere within 120 deg of vertical
                // (the sphere joints' limit); there the nearest point is on the ball.
                if let Goal::Position(_) = target {
                    if t.z / t.norm() > -0.49 {
                        prop_assert!((sol.tip.p - t * (56.0 / t.norm())).norm() < 1e-3, "{:?}", sol.tip.p);
                    }
                }
            }
        }
    }

    #[test]
    fn identical_inputs_give_bit_identical_outputs(t in arb_target(), m in 1usize..3) {
        let arm = Model::seed_arm();
        let opts = SolveOptions::with_method(Method::ALL[m]);
        let home = start_of(&arm, &JointVector::zeros());
        let a = solve(&arm, &Goal::Position(t), &home, &opts);
        let b = solve(&arm, &Goal::Position(t), &home, &opts);
        prop_assert_eq!(a.status, b.status);
        prop_assert_eq!(a.iterations, b.iterations);
        prop_assert_eq!(a.position_error.to_bits(), b.position_error.to_bits());
        prop_assert_eq!(a.orientation_error.to_bits(), b.orientation_error.to_bits());
        for i in 0..8 {
            prop_assert_eq!(a.q[i].to_bits(), b.q[i].to_bits());
        }
    }
}

#[test]
fn random_configuration_is_uniform_within_the_limits_one_draw_per_joint() {
    let arm = Model::seed_arm();
    let (mut a, mut b) = (SplitMix64::new(9), SplitMix64::new(9));
    for _ in 0..100 {
        let q = arm.random_configuration(&mut a);
        assert!(arm.within_limits(&q));
        for i in 0..arm.dof() {
            let (lo, hi) = (arm.lower_limits()[i], arm.upper_limits()[i]);
            assert_eq!(q[i].to_bits(), (lo + (hi - lo) * b.next_f64()).to_bits());
        }
        assert!(q.as_slice()[arm.dof()..].iter().all(|&x| x == 0.0));
    }
}
