//! The controller binary's command line: `solve`, `ik-bench`, `table1` and `run`'s
//! configuration errors, run as a real process.

use std::process::{Command, Output};

fn rtik(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rtik-controller"))
        .args(args)
        .output()
        .expect("run rtik-controller")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json_lines(o: &Output) -> Vec<serde_json::Value> {
    stdout(o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON: {l}: {e}")))
        .collect()
}

#[test]
fn solve_json_prints_the_documented_object() {
    let o = rtik(&["solve", "--json", "20", "20", "20"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = &json_lines(&o)[0];
    assert_eq!(v["status"], "converged");
    assert_eq!(v["target"], serde_json::json!([20.0, 20.0, 20.0]));
    assert_eq!(v["q"].as_array().unwrap().len(), 8);
    let tip: Vec<f64> = v["tip"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!((tip[0] - 20.0).abs() < 1e-6 && (tip[2] - 20.0).abs() < 1e-6);
    assert!(v["position_error"].as_f64().unwrap() < 1e-6);
    assert_eq!(v["orientation_error"].as_f64(), Some(0.0));
    assert!(v["iterations"].as_u64().unwrap() > 0);
}

#[test]
fn solve_accepts_negative_coordinates_methods_and_starts() {
    for method in ["lm", "dls", "seed"] {
        let o = rtik(&[
            "solve", "--json", "--method", method, "--from", "ready", "-30", "22", "10",
        ]);
        let v = &json_lines(&o)[0];
        // Exit 0 exactly when converged; the error is the tip's distance.
        let converged = v["status"] == "converged";
        assert_eq!(
            o.status.code(),
            Some(if converged { 0 } else { 1 }),
            "{method}: {v}"
        );
        assert!(converged || v["status"] == "not_converged", "{method}: {v}");
        let tip = floats(&v["tip"]);
        let d =
            ((tip[0] + 30.0).powi(2) + (tip[1] - 22.0).powi(2) + (tip[2] - 10.0).powi(2)).sqrt();
        assert!(
            (d - v["position_error"].as_f64().unwrap()).abs() < 1e-9,
            "{method}: {v}"
        );
        assert_eq!(converged, d < 1e-6, "{method}: {v}");
    }
    let o = rtik(&[
        "solve",
        "--json",
        "--from",
        "0,28.6,0,28.6,0,28.6,0,-28.6",
        "-10",
        "-10",
        "30",
    ]);
    assert_eq!(json_lines(&o)[0]["status"], "converged", "{}", stderr(&o));
}

#[test]
fn solve_targets_file_keeps_input_order_and_skips_comments() {
    let dir = std::env::temp_dir().join(format!("rtik-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("targets.txt");
    std::fs::write(
        &file,
        "# runs\n20 20 20\n\n0 0 0   # the base\n56 56 56\nnan 0 0\n",
    )
    .unwrap();
    let o = rtik(&["solve", "--json", "--targets", file.to_str().unwrap()]);
    let rows = json_lines(&o);
    let status: Vec<&str> = rows.iter().map(|r| r["status"].as_str().unwrap()).collect();
    assert_eq!(status, ["converged", "converged", "unreachable", "invalid"]);
    assert_eq!(rows[2]["target"], serde_json::json!([56.0, 56.0, 56.0]));
    assert!(rows[3]["reason"].as_str().unwrap().contains("NaN"));
    assert_eq!(o.status.code(), Some(1), "not every target converged");
}

#[test]
fn malformed_targets_file_names_file_and_line() {
    let dir = std::env::temp_dir().join(format!("rtik-cli-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.txt");
    std::fs::write(&file, "1 2 3\n4 five 6\n").unwrap();
    let o = rtik(&["solve", "--targets", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("bad.txt") && e.contains("line 2") && e.contains("x y z"),
        "{e}"
    );
}

#[test]
fn bad_model_file_error_reaches_the_operator() {
    let dir = std::env::temp_dir().join(format!("rtik-cli-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("arm.toml");
    std::fs::write(
        &file,
        "name = \"a\"\nconvention = \"chain\"\n[[joints]]\naxis = \"z\"\nlimits = [1, -1]\n",
    )
    .unwrap();
    let o = rtik(&["solve", "--model", file.to_str().unwrap(), "1", "0", "0"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("arm.toml") && e.contains("joints[0].limits") && e.contains("lower < upper"),
        "{e}"
    );
}

#[test]
fn wrong_start_dimension_is_a_clear_error() {
    let o = rtik(&["solve", "--from", "0,0,0", "1", "2", "3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("3 values given, the model `seed-arm` has 8 joints"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn shipped_model_file_gives_the_same_answer_as_the_builtin_arm() {
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/seed-arm.toml");
    let a = json_lines(&rtik(&[
        "solve", "--json", "--from", "ready", "10", "-20", "30",
    ]));
    let b = json_lines(&rtik(&[
        "solve", "--json", "--from", "ready", "--model", model, "10", "-20", "30",
    ]));
    assert_eq!(a[0]["status"], "converged");
    assert_eq!(b[0]["status"], "converged");
    // The same joint solution, to rounding: the two descriptions of the arm
    // differ only in floating-point order of operations.
    let (qa, qb) = (floats(&a[0]["q"]), floats(&b[0]["q"]));
    assert_eq!(qa.len(), 8);
    for (x, y) in qa.iter().zip(&qb) {
        assert!((x - y).abs() < 1e-6, "{qa:?} vs {qb:?}");
    }
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn ik_bench_json_has_the_documented_keys() {
    let o = rtik(&["ik-bench", "--n", "200", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = &json_lines(&o)[0];
    for key in [
        "success_rate",
        "mean_us",
        "p50_us",
        "p99_us",
        "max_us",
        "mean_iterations",
        "n",
        "method",
        "task",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    assert_eq!(v["n"], 200);
    assert_eq!(v["method"], "lm");
    assert_eq!(v["task"], "position");
    let p50 = v["p50_us"].as_f64().unwrap();
    let p99 = v["p99_us"].as_f64().unwrap();
    assert!(p50 > 0.0 && p50 <= p99 && p99 <= v["max_us"].as_f64().unwrap());
    let o = rtik(&["ik-bench", "--n", "50", "--json", "--task", "pose"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(json_lines(&o)[0]["task"], "pose");
}

#[test]
fn position_only_methods_refuse_pose_targets_and_say_what_to_use() {
    for method in ["dls", "seed"] {
        let o = rtik(&[
            "ik-bench", "--n", "50", "--task", "pose", "--method", method,
        ]);
        assert_eq!(o.status.code(), Some(2), "{method}");
        assert!(stdout(&o).is_empty(), "{method}: {}", stdout(&o));
        let want = format!(
            "the {method} method solves position targets only; use --method lm for pose targets, or --task position"
        );
        assert!(stderr(&o).contains(&want), "{method}: {}", stderr(&o));
        let o = rtik(&[
            "solve",
            "--method",
            method,
            "--orientation",
            "1,0,0,0",
            "20",
            "20",
            "20",
        ]);
        assert_eq!(o.status.code(), Some(2), "{method}");
        let want = format!(
            "the {method} method solves position targets only; use --method lm for pose targets, or leave out --orientation"
        );
        assert!(stderr(&o).contains(&want), "{method}: {}", stderr(&o));
    }
    // The same pose under lm is solved.
    let o = rtik(&[
        "solve",
        "--json",
        "--from",
        "ready",
        "--orientation",
        "1,0,0,0",
        "20",
        "20",
        "20",
    ]);
    let v = &json_lines(&o)[0];
    assert!(v["status"] != "invalid", "{v}");
}

#[test]
fn ik_bench_starts_from_ready_or_the_middle_of_the_limits() {
    let run = |start: &str| {
        let o = rtik(&["ik-bench", "--n", "300", "--json", "--start", start]);
        assert!(o.status.success(), "{}", stderr(&o));
        json_lines(&o).remove(0)
    };
    let (ready, mid) = (run("ready"), run("mid"));
    assert_eq!(
        (ready["start"].as_str(), mid["start"].as_str()),
        (Some("ready"), Some("mid"))
    );
    // The seed arm's mid-limits posture is home, a singular start: the same
    // targets take other iteration counts from there.
    assert_ne!(ready["mean_iterations"], mid["mean_iterations"]);
    let o = rtik(&["ik-bench", "--start", "halfway"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("[possible values: ready, mid]"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn table1_json_has_13_rows_with_both_methods() {
    let o = rtik(&["table1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = json_lines(&o);
    assert_eq!(rows.len(), 13);
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r["run"], i + 1);
        assert!(
            r["paper"].is_array()
                && r["ours"]["status"].is_string()
                && r["seed"]["status"].is_string()
        );
    }
    assert_eq!(rows[7]["ours"]["status"], "unreachable");
    assert_eq!(rows[11]["ours"], rows[12]["ours"]);
    assert_eq!(rows[11]["seed"], rows[12]["seed"]);
}

#[test]
fn table1_human_output_reports_determinism() {
    let o = rtik(&["table1"]);
    assert!(stdout(&o).contains("runs 12 and 13 (same input): bit-identical"));
}

#[test]
fn run_config_errors_name_the_flag_or_the_file_line() {
    let o = rtik(&["run", "--rate", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("rate_hz = 0 (from --rate-hz): must be 1 to 100000 Hz"),
        "{}",
        stderr(&o)
    );
    let dir = std::env::temp_dir().join(format!("rtik-cli-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("rtik.toml");
    std::fs::write(&file, "# loop\nrate_hz = 100\npriority = 120\n").unwrap();
    let o = rtik(&["run", "--config", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let want = format!(
        "priority = 120 (from {}, line 3): must be 0",
        file.display()
    );
    assert!(stderr(&o).contains(&want), "{}", stderr(&o));
}

#[test]
fn limits_scaled_out_of_their_range_are_refused_before_starting() {
    // Each value is in range; velocity_scale takes the velocity limit of
    // the default (180 deg/s) to 3e-4 rad/s, below what the output keeps.
    let instance = format!("cli-scale-{}", std::process::id());
    let o = rtik(&[
        "run",
        "--instance",
        &instance,
        "--velocity-scale",
        "0.0001",
        "--duration",
        "1",
    ]);
    assert_ne!(o.status.code(), Some(0));
    let e = stderr(&o);
    assert!(
        e.contains("joint 0's velocity limit") && e.contains("outside 1e-3 to 1e3"),
        "{e}"
    );
    assert!(e.contains("velocity_scale"), "{e}");
}

#[test]
fn urdf_models_work_in_solve_and_ik_bench_with_their_chain_named() {
    let panda = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/panda.urdf");
    // The flange of the ready posture, reached from the ready start.
    let o = rtik(&[
        "solve",
        "--json",
        "--model",
        panda,
        "--tip-link",
        "panda_link8",
        "0.3",
        "0.1",
        "0.5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = &json_lines(&o)[0];
    assert_eq!(v["status"], "converged");
    assert_eq!(v["q"].as_array().unwrap().len(), 7);
    let o = rtik(&[
        "ik-bench",
        "--json",
        "--n",
        "200",
        "--model",
        panda,
        "--tip-link",
        "panda_link8",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Without a tip the Panda's tree (hand, two fingers) is ambiguous.
    let o = rtik(&["solve", "--model", panda, "0.3", "0.1", "0.5"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("panda.urdf") && e.contains("--tip-link"), "{e}");
    assert!(e.contains("`panda_leftfinger`"), "{e}");
    // A chain flag without a URDF model is refused.
    let o = rtik(&["solve", "--tip-link", "tip", "20", "20", "20"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--model FILE.urdf"), "{}", stderr(&o));
}

#[test]
fn the_controller_runs_a_urdf_model() {
    let ur = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/ur5e.urdf");
    let instance = format!("cli-urdf-{}", std::process::id());
    let o = rtik(&[
        "run",
        "--instance",
        &instance,
        "--model",
        ur,
        "--tip-link",
        "tool0",
        "--duration-s",
        "0.3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("ur5e") && out.contains("6 joints"), "{out}");
}

#[test]
fn solve_bounds_position_and_orientation_errors_separately() {
    // A pose in front of the Panda with its flange facing down (w, x, y, z
    // = 0, 1, 0, 0: half a turn about x).
    let o = rtik(&[
        "solve",
        "--json",
        "--model",
        "../models/panda.urdf",
        "--tip-link",
        "panda_link8",
        "--orientation",
        "0,1,0,0",
        "--position-tolerance",
        "1e-4",
        "--orientation-tolerance",
        "1e-3",
        "0.4",
        "0.1",
        "0.5",
    ]);
    let v = &json_lines(&o)[0];
    assert_eq!(v["status"], "converged", "{v}");
    let (p, r) = (
        v["position_error"].as_f64().unwrap(),
        v["orientation_error"].as_f64().unwrap(),
    );
    assert!(p <= 1e-4 && r <= 1e-3, "{v}");
    for flag in ["--position-tolerance", "--orientation-tolerance"] {
        let o = rtik(&["solve", flag, "0", "20", "20", "20"]);
        assert_eq!(o.status.code(), Some(2));
        let e = stderr(&o);
        assert!(e.contains(flag) && e.contains("above 0"), "{e}");
    }
}

#[test]
fn cpu_is_checked_against_the_cores_this_process_may_run_on() {
    // Under `taskset -c 0` core 1 exists but is not ours: refused as such.
    let exe = env!("CARGO_BIN_EXE_rtik-controller");
    let o = Command::new("taskset")
        .args(["-c", "0", exe, "run", "--cpu", "1", "--duration", "1"])
        .output()
        .expect("taskset");
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("cpu = 1 (from --cpu): must be one of the cores this process may run on: 0 (its affinity mask"),
        "{e}"
    );
}

#[test]
fn a_start_posture_outside_the_limits_names_the_joint_its_value_and_its_limits() {
    let o = rtik(&[
        "run",
        "--instance",
        &format!("cli-start-{}", std::process::id()),
        "--start",
        "0,170,0,30,0,30,0,30",
        "--duration",
        "1",
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("joint 2 (`sphere1`) = 170 deg is outside [-120.00, 120.00] deg"),
        "{e}"
    );
}

#[test]
fn loop_timing_checks_its_flags_before_measuring() {
    for (args, says) in [
        (
            &["--cpu", "4095"][..],
            "--cpu 4095: not a core this process may run on",
        ),
        (
            &["--rates", "0"][..],
            "--rates 0: each rate must be 1 to 100000 Hz",
        ),
        (
            &["--duration=-1"][..],
            "--duration -1: must be above 0 and at most 3600 s",
        ),
    ] {
        let mut all = vec!["loop-timing"];
        all.extend_from_slice(args);
        let o = rtik(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn a_scene_that_is_malformed_or_runs_through_the_arm_is_refused_before_starting() {
    let dir = std::env::temp_dir().join(format!("rtik-cli-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let instance = format!("cli-scene-{}-{name}", std::process::id());
        rtik(&[
            "run",
            "--instance",
            &instance,
            "--scene",
            path.to_str().unwrap(),
            "--duration",
            "1",
        ])
    };
    let o = run("cone.toml", "[[obstacles]]\ntype = \"cone\"\n");
    assert_ne!(o.status.code(), Some(0));
    let e = stderr(&o);
    assert!(
        e.contains("cone.toml") && e.contains("obstacles[0].type"),
        "{e}"
    );
    // A floor at 10 (seed units) runs through the first rod at home.
    let o = run("high.toml", "floor = 10\n");
    assert_ne!(o.status.code(), Some(0));
    let e = stderr(&o);
    assert!(
        e.contains("obstacle `floor` overlaps link `sphere1` at the home posture"),
        "{e}"
    );
    let o = run("fine.toml", "floor = -3\n");
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}
