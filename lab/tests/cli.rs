//! The client binary on its own: no controller means a clear error and exit 2.

use std::process::Command;

#[test]
fn without_a_controller_it_says_how_to_start_one() {
    let instance = format!("nobody-{}", std::process::id());
    let o = Command::new(env!("CARGO_BIN_EXE_rtik-client"))
        .args(["table1", "--instance", &instance, "--heartbeat-ms", "300"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("no controller is running on instance"), "{e}");
    assert!(
        e.contains(&format!("rtik-controller run --instance {instance}")),
        "{e}"
    );
}

#[test]
fn every_scenario_has_help() {
    // Every subcommand the binary lists, so a new one cannot be missed.
    let o = Command::new(env!("CARGO_BIN_EXE_rtik-client"))
        .arg("--help")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let scenarios: Vec<&str> = text
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|s| *s != "help")
        .collect();
    assert!(scenarios.len() >= 13, "{scenarios:?}");
    for s in scenarios {
        let o = Command::new(env!("CARGO_BIN_EXE_rtik-client"))
            .args([s, "--help"])
            .output()
            .unwrap();
        let help = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{s}");
        assert!(
            help.contains(&format!("Usage: rtik-client {s}")),
            "{s}: {help}"
        );
        assert!(help.contains("--instance"), "{s}: {help}");
    }
}

#[test]
fn durations_that_are_not_a_number_of_seconds_are_refused_not_a_panic() {
    // `Duration::from_secs_f64` panicked (exit 101) on these.
    for (scenario, flag, value) in [
        ("soak", "--duration", "-1"),
        ("latency", "--duration", "nan"),
        ("track", "--duration", "1e12"),
        ("soak", "--tolerate-restarts", "nan"),
        ("monitor", "--duration", "inf"),
        ("robot", "--duration", "0"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_rtik-client"))
            .args([scenario, &format!("{flag}={value}")])
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{scenario} {flag} {value}: {e}");
        assert!(
            e.contains("give a number of seconds above 0, at most 1e9"),
            "{scenario} {flag} {value}: {e}"
        );
    }
}
