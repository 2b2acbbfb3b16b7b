//! The Rust examples against a real controller: `minimal_client` (the raw
//! wire contract) and `goal` (the client library) each converge a goal,
//! `goal` says so when one is out of reach, and a malformed command line
//! exits 2.

use rtik_tests::{instance, serial, Client, Controller};

/// A controller serving `name` (its first command seen).
fn serving(name: &str) -> Controller {
    let c = Controller::start(name, &["--cpu", "1", "--start", "home"]);
    Client::new(name).command_until("from the controller", |_| true);
    c
}

#[test]
fn minimal_client_converges_a_goal() {
    let _turn = serial();
    let name = instance("ex-minimal");
    let _c = serving(&name);
    let f = rtik_tests::run("examples/minimal_client", &[&name, "20", "20", "20"]);
    assert_eq!(f.code, Some(0), "{f:?}");
    assert!(f.stdout.contains("converged at"), "{f:?}");
}

#[test]
fn goal_converges_through_the_client_library_and_says_when_out_of_reach() {
    let _turn = serial();
    let name = instance("ex-goal");
    let _c = serving(&name);
    let f = rtik_tests::run("examples/goal", &[&name]);
    assert_eq!(f.code, Some(0), "{f:?}");
    assert!(f.stdout.contains("converged at"), "{f:?}");
    // The seed arm reaches 56 units: 100 is beyond it.
    let far = rtik_tests::run("examples/goal", &[&name, "100", "0", "0"]);
    assert_eq!(far.code, Some(1), "{far:?}");
    assert!(far.stdout.contains("unreachable: holding at"), "{far:?}");
    let bad = rtik_tests::run("examples/goal", &[&name, "1", "x", "2"]);
    assert_eq!(bad.code, Some(2), "{bad:?}");
    assert!(bad.stderr.contains("usage: goal"), "{bad:?}");
}

#[test]
fn goal_without_a_controller_says_what_to_do() {
    let name = instance("ex-none");
    let f = rtik_tests::run("examples/goal", &[&name]);
    assert_eq!(f.code, Some(1), "{f:?}");
    assert!(f.stderr.contains("goal: "), "{f:?}");
    assert!(f.stderr.contains(&name), "names the instance: {f:?}");
}
