//! What goes wrong, across real processes: clients killed mid-stream, a
//! controller killed and restarted, a second controller, clean shutdown,
//! foreign payload types, another Unix user, stale targets, and a short soak.
//! Every test has its own instance; no test depends on wall-clock speed (the
//! waits are hang guards); every process is killed if the test fails.

use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use rtik_shared_types::{monotonic_ns, ControllerState, Target};
use rtik_tests::{instance, Client, Controller, Proc, PATIENCE};

fn state(s: u32) -> ControllerState {
    ControllerState::try_from(s).expect("a known state")
}

/// Dead nodes on this machine (listing creates no node, so cleans nothing).
/// Dead nodes on this machine that are whole (their details readable). A
/// dead node without details is one iceoryx2 0.10 left half-removed: a
/// tag of a service already gone keeps every later cleanup failing (the
/// iceoryx2 cleanup races of upstream issues #1578 and #1967). That
/// happened once in 20 kills on a loaded machine here, and no rtik process
/// can finish it through iceoryx2's API. It is printed, not counted
/// (docs/reliability.md says how to remove it by hand).
fn dead_nodes() -> usize {
    let mut dead = 0;
    Node::<ipc::Service>::list(Config::global_config(), |s| {
        if let NodeState::Dead(view) = &s {
            if view.details().is_some() {
                dead += 1;
            } else {
                println!(
                    "a half-removed dead node (iceoryx2 left it): {:?}",
                    view.id()
                );
            }
        }
        CallbackProgression::Continue
    })
    .expect("list iceoryx2 nodes");
    dead
}

/// Whether a dead node of that name is on this machine.
fn dead_node_named(name: &str) -> bool {
    let mut found = false;
    Node::<ipc::Service>::list(Config::global_config(), |s| {
        if let NodeState::Dead(view) = &s {
            if view
                .details()
                .as_ref()
                .is_some_and(|d| d.name().as_str() == name)
            {
                found = true;
            }
        }
        CallbackProgression::Continue
    })
    .expect("list iceoryx2 nodes");
    found
}

#[test]
fn clients_killed_mid_stream_twenty_times_leave_the_controller_serving() {
    let _turn = rtik_tests::serial();
    let name = instance("r-client-kill");
    let c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "600"],
    );
    let observer = Client::new(&name);
    observer.command_until("at all", |_| true);
    for round in 0..20 {
        let streaming = Proc::start(
            "rtik-client",
            &[
                "track",
                "--instance",
                &name,
                "--duration",
                "60",
                "--out",
                "/tmp/rtik-r-kill",
            ],
        );
        // Wait until this client's targets are being served, then kill it.
        let before = observer.status_until("a status", |_| true).targets_received;
        observer.status_until("the client streaming", |s| s.targets_received > before + 5);
        drop(streaming); // SIGKILL
        let tick = observer.latest_command().tick;
        let c = observer.command_until("still ticking", |c| c.tick > tick + 50);
        assert!(
            c.target_sequence > 0,
            "round {round}: holds the last valid target"
        );
        assert!(matches!(
            state(c.state),
            ControllerState::Tracking | ControllerState::Converged
        ));
    }
    // It keeps holding the last target, and says so once it goes stale.
    let s = observer.status_until("stale", |s| s.stale == 1);
    assert!(s.target_sequence > 0);
    // No process made a node since the last kill (iceoryx2 cleans dead nodes
    // when one is made): the controller itself removes what the killed
    // client left, within about a second.
    let t0 = std::time::Instant::now();
    while dead_nodes() > 0 {
        assert!(
            t0.elapsed() < PATIENCE,
            "stale resources of dead clients remain"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(
        c.stdout().contains("removed the resources of"),
        "{}",
        c.stdout()
    );
    // A new client is served.
    let dir = std::env::temp_dir().join(format!("rtik-r-kill-{}", std::process::id()));
    let o = rtik_tests::run(
        "rtik-client",
        &[
            "random",
            "--instance",
            &name,
            "--n",
            "3",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    assert_eq!(o.code, Some(0), "{}\n{}", o.stdout, o.stderr);
}

#[test]
fn a_killed_controller_is_noticed_and_the_client_resumes_when_it_is_back() {
    let _turn = rtik_tests::serial();
    let name = instance("r-ctl-kill");
    let a = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "600"],
    );
    let dir = std::env::temp_dir().join(format!("rtik-r-restart-{}", std::process::id()));
    let client = Proc::start(
        "rtik-client",
        &[
            "soak",
            "--instance",
            &name,
            "--duration",
            "10",
            "--heartbeat-ms",
            "300",
            "--tolerate-restarts",
            "30",
            "--max-overrun-fraction",
            "1",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let observer = Client::new(&name);
    observer.status_until("targets flowing", |s| s.targets_received > 10);
    a.signal(libc::SIGKILL);
    std::thread::sleep(Duration::from_millis(800));
    let mut b = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "600"],
    );
    let o = client.finish();
    assert_eq!(o.code, Some(0), "{}\n{}", o.stdout, o.stderr);
    let all = format!("{}{}", o.stdout, o.stderr);
    assert!(
        all.contains("went silent") && all.contains("controller back"),
        "{all}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["values"]["outages"].as_array().unwrap().len(), 1);
    assert_eq!(summary["values"]["missed_ticks"], 0);
    b.signal(libc::SIGTERM);
    assert_eq!(b.wait(), Some(0));
    // The dead controller's node is gone: the restarted controller cleans
    // dead nodes at start (and reports how many), but any rtik process that
    // starts on this machine meanwhile may have cleaned it first.
    let log = b.stdout();
    assert!(
        log.contains("(cleaned "),
        "the restarted controller reports its cleanup: {log}"
    );
    let own = rtik_shared_types::controller_node_name(&name);
    assert!(
        !dead_node_named(&own),
        "the dead controller's node `{own}` is still there: {log}"
    );
}

#[test]
fn sigterm_leaves_nothing_of_the_instance_behind() {
    let _turn = rtik_tests::serial();
    let name = instance("r-clean");
    let mut c = Controller::start(&name, &["--cpu", "1", "--duration", "600"]);
    {
        let client = Client::new(&name);
        client.command_until("at all", |_| true);
        c.signal(libc::SIGTERM);
        client.status_until("stopped", |s| state(s.state) == ControllerState::Stopped);
    }
    assert_eq!(c.wait(), Some(0));
    for leaf in ["target", "command", "status"] {
        let service: ServiceName = format!("{name}/{leaf}").as_str().try_into().unwrap();
        let exists = ipc::Service::does_exist(
            &service,
            Config::global_config(),
            MessagingPattern::PublishSubscribe,
        )
        .unwrap();
        assert!(
            !exists,
            "{name}/{leaf} still exists in /dev/shm or /tmp/iceoryx2"
        );
    }
}

#[test]
fn a_publisher_of_another_payload_type_is_refused_and_the_controller_runs_on() {
    let _turn = rtik_tests::serial();
    let name = instance("r-foreign");
    let _c = Controller::start(&name, &["--cpu", "1", "--duration", "600"]);
    let client = Client::new(&name);
    let tick = client.command_until("at all", |_| true).tick;
    let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
    let service: ServiceName = format!("{name}/target").as_str().try_into().unwrap();
    let foreign = node
        .service_builder(&service)
        .publish_subscribe::<[u64; 11]>()
        .open_or_create();
    let err = format!("{:?}", foreign.expect_err("refused"));
    assert!(err.contains("IncompatibleTypes"), "{err}");
    // Same size, another type name: refused too.
    #[repr(C)]
    #[derive(Debug, Clone, Copy, ZeroCopySend)]
    #[type_name("rtik::TargetV0")]
    struct Other([u8; 88]);
    let other = node
        .service_builder(&service)
        .publish_subscribe::<Other>()
        .open_or_create();
    assert!(format!("{:?}", other.expect_err("refused")).contains("IncompatibleTypes"));
    let later = client.command_until("still ticking", |c| c.tick > tick + 100);
    assert_eq!(state(later.state), ControllerState::Holding);
}

#[test]
fn without_targets_the_controller_holds_and_says_stale() {
    let _turn = rtik_tests::serial();
    let name = instance("r-stale");
    let _c = Controller::start(
        &name,
        &[
            "--cpu",
            "1",
            "--start",
            "ready",
            "--stale-after",
            "0.3",
            "--duration",
            "600",
        ],
    );
    let client = Client::new(&name);
    client.command_until("at all", |_| true);
    client.send(Target::position(1, monotonic_ns(), [20.0, 20.0, 20.0]));
    let done = client.command_until("converged", |c| {
        state(c.state) == ControllerState::Converged
    });
    let s = client.status_until("stale", |s| s.stale == 1);
    assert_eq!(s.target_sequence, 1);
    assert!(s.target_age_ns > 300_000_000);
    let later = client.command_until("later", |c| c.tick > done.tick + 500);
    assert_eq!(later.q, done.q, "it never moves on its own");
    assert_eq!(state(later.state), ControllerState::Converged);
}

#[test]
fn a_one_minute_soak_at_1khz_has_no_missed_command_no_nan_no_limit_violation_no_allocation() {
    let _turn = rtik_tests::serial();
    let name = instance("r-soak");
    let _c = Controller::start(
        &name,
        &[
            "--cpu",
            "1",
            "--start",
            "ready",
            "--rate",
            "1000",
            "--duration",
            "600",
        ],
    );
    let dir = std::env::temp_dir().join(format!("rtik-r-soak-{}", std::process::id()));
    // Overruns are reported, not bounded here: they depend on this shared machine.
    let o = Proc::start(
        "rtik-client",
        &[
            "soak",
            "--instance",
            &name,
            "--duration",
            "60",
            "--max-overrun-fraction",
            "1",
            "--out",
            dir.to_str().unwrap(),
        ],
    )
    .finish_within(Duration::from_secs(60));
    assert_eq!(o.code, Some(0), "{}\n{}", o.stdout, o.stderr);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let v = &s["values"];
    assert_eq!(v["missed_ticks"], 0);
    assert_eq!(v["non_finite"], 0);
    assert_eq!(v["limit_violations"], 0);
    assert_eq!(v["limits_checked"], true);
    assert_eq!(v["loop_allocations"], 0);
    assert_eq!(v["system_allocations"], 0);
    assert!(v["pool_high_water_bytes"].as_u64().unwrap() > 0);
    assert!(v["ticks"].as_u64().unwrap() > 0);
    // RSS was sampled (about once a second), so its growth is measured.
    assert!(
        v["rss_kib"].as_array().unwrap().len() >= 30,
        "{}",
        v["rss_kib"]
    );
    // Deadlines passed over only follow overruns.
    let skipped = v["skipped_deadlines"].as_u64().unwrap();
    assert!(skipped == 0 || v["overruns"].as_u64().unwrap() > 0, "{v}");
    println!(
        "soak: {} overruns in {} ticks, {skipped} deadlines skipped, RSS growth {} KiB",
        v["overruns"], v["ticks"], v["rss_growth_kib"]
    );
}
