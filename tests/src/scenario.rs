//! Running `rtik-client` scenarios and reading what they wrote: the exit
//! code and the verdict in `summary.json` judged, and the limit checks every
//! scenario reports.

use std::path::PathBuf;

use crate::Finished;

/// Runs `rtik-client <args>` to its end (hang-guarded).
pub fn client(args: &[&str]) -> Finished {
    crate::run("rtik-client", args)
}

/// Exit 0, or fail showing what the client printed.
pub fn assert_passed(o: &Finished) {
    assert_eq!(o.code, Some(0), "{}\n{}", o.stdout, o.stderr);
}

/// Passed, or inconclusive for the machine's sake (exit 3, with its
/// reasons): never failed.
pub fn assert_passed_or_stalled(o: &Finished, s: &serde_json::Value) {
    match o.code {
        Some(0) => assert_eq!(s["verdict"], "pass", "{s}"),
        Some(3) => {
            assert_eq!(s["verdict"], "inconclusive", "{s}");
            assert!(
                !s["inconclusive"].as_array().unwrap().is_empty(),
                "an inconclusive verdict says why: {s}"
            );
            println!("inconclusive on this machine: {}", s["inconclusive"]);
        }
        _ => panic!("{}\n{}", o.stdout, o.stderr),
    }
}

/// Every command the scenario saw was checked against the four limits the
/// controller announced (it is jerk limited) and none broke one; returns
/// how many were checked.
pub fn assert_limits_kept(s: &serde_json::Value) -> u64 {
    let v = &s["values"];
    assert_eq!(v["limit_violations"], 0, "{s}");
    let checks = &v["limit_checks"];
    for kind in ["position", "velocity", "acceleration", "jerk"] {
        assert_eq!(checks[kind], 0, "{kind}: {s}");
    }
    assert_eq!(checks["acceleration_and_jerk_checked"], true, "{s}");
    let commands = checks["commands"].as_u64().unwrap();
    assert!(commands > 0, "{s}");
    commands
}

/// A fresh output folder of this test process for the scenario run `name`.
pub fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rtik-client-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The `summary.json` a scenario wrote into `dir`.
pub fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json"))
        .expect("JSON")
}
