//! The Zenoh bridge, real processes: a controller, `rtik-bridge serve`
//! beside it and `rtik-bridge mirror` making a second local instance of it,
//! the two bridges peers over TCP on this host (no multicast scouting).
//! Targets sent on the mirror reach the controller with their client id;
//! commands come back byte for byte; the latency report measures the
//! bridged path beside the shared-memory one; payloads of the wrong size or
//! layout put on Zenoh are refused, named and counted; a silent peer is
//! said, and the mirror serves again when it comes back; a held port or an
//! instance a controller serves exits 2 with what to do (flag errors:
//! `bridge/tests/cli.rs`).

use std::collections::HashMap;
use std::time::{Duration, Instant};

use rtik_shared_types::{monotonic_ns, node, ObserverPorts, Target, WireBytes, LAYOUT_VERSION};
use rtik_tests::scenario::{
    assert_limits_kept, assert_passed_or_stalled, client, out_dir, summary,
};
use rtik_tests::{instance, Client, Controller, Proc, PATIENCE};
use zenoh::Wait;

/// A TCP port free on this host now (bound, then released).
fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind a free port");
    l.local_addr().expect("its address").port()
}

fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// `rtik-bridge serve` for `instance`, listening on `port`.
fn serve(instance: &str, port: u16, extra: &[&str]) -> Proc {
    let ep = endpoint(port);
    let mut args = vec![
        "serve",
        "--instance",
        instance,
        "--listen",
        &ep,
        "--no-multicast-scouting",
    ];
    args.extend_from_slice(extra);
    Proc::start("rtik-bridge", &args)
}

/// `rtik-bridge mirror` of `rtik/<of>` as `instance`, connecting to `port`.
fn mirror(of: &str, instance: &str, port: u16, extra: &[&str]) -> Proc {
    let prefix = format!("rtik/{of}");
    let ep = endpoint(port);
    let mut args = vec![
        "mirror",
        "--prefix",
        &prefix,
        "--instance",
        instance,
        "--connect",
        &ep,
        "--no-multicast-scouting",
    ];
    args.extend_from_slice(extra);
    Proc::start("rtik-bridge", &args)
}

/// Waits until `p` has said `what` on stderr (panics if it exits first).
fn said(p: &mut Proc, what: &str) {
    let t0 = Instant::now();
    while !p.stderr().contains(what) {
        assert!(
            p.is_running(),
            "exited before saying `{what}`:\n{}\n{}",
            p.stdout(),
            p.stderr()
        );
        assert!(
            t0.elapsed() < PATIENCE,
            "did not say `{what}`:\n{}",
            p.stderr()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A Zenoh session of the test's own, a peer connected to `port`.
fn zenoh_peer(port: u16) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{}\"]", endpoint(port)))
        .unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    zenoh::open(c).wait().expect("a Zenoh session")
}

/// A controller on `name`, a serving bridge beside it and a mirror of it
/// as `far`, the mirror served.
struct Bridged {
    controller: Controller,
    serve: Proc,
    mirror: Proc,
    port: u16,
}

impl Bridged {
    fn start(name: &str, far: &str, bridge_flags: &[&str]) -> Bridged {
        let port = free_port();
        let controller = Controller::start(name, &["--cpu", "1", "--duration", "300"]);
        let mut serve = serve(name, port, bridge_flags);
        let mut mirror = mirror(name, far, port, bridge_flags);
        said(&mut serve, "publishes; forwarding");
        said(&mut mirror, "is served");
        Bridged {
            controller,
            serve,
            mirror,
            port,
        }
    }
}

/// SIGTERM, then the exit code and stderr.
fn stop(mut p: Proc) -> (Option<i32>, String) {
    p.signal(libc::SIGTERM);
    let code = p.wait_within(Duration::ZERO);
    (code, p.stderr())
}

#[test]
fn targets_cross_two_bridges_commands_come_back_byte_for_byte_and_latency_is_reported_beside_shared_memory(
) {
    let _turn = rtik_tests::serial();
    let (name, far) = (instance("b-pass"), instance("b-pass-far"));
    let Bridged {
        controller: _c,
        serve: s,
        mirror: mut m,
        ..
    } = Bridged::start(&name, &far, &[]);
    said(&mut m, "published on");

    // The same ticks seen on both instances are the same bytes.
    let n = node(None).expect("node");
    let (near_obs, far_obs) = (
        ObserverPorts::open(&n, &name).expect("observer of the controller's instance"),
        ObserverPorts::open(&n, &far).expect("observer of the mirror"),
    );
    let (mut near, mut far_seen) = (HashMap::new(), HashMap::new());
    let t0 = Instant::now();
    while far_seen.len() < 500 {
        while let Ok(Some(c)) = near_obs.commands.receive() {
            near.insert(c.tick, c.as_bytes().to_vec());
        }
        while let Ok(Some(c)) = far_obs.commands.receive() {
            far_seen.insert(c.tick, c.as_bytes().to_vec());
        }
        assert!(t0.elapsed() < PATIENCE, "500 commands on the mirror");
        std::thread::sleep(Duration::from_millis(1));
    }
    let both: Vec<_> = far_seen.keys().filter(|t| near.contains_key(t)).collect();
    assert!(both.len() > 400, "{} ticks seen on both", both.len());
    for t in &both {
        assert_eq!(near[t], far_seen[t], "tick {t} differs across the bridge");
    }
    drop((near_obs, far_obs));

    // A target sent on the mirror reaches the controller, with its client
    // id: the controller's own Status names it, and the mirror's commands
    // serve it.
    let via = Client::new(&far);
    let near_client = Client::new(&name);
    let mut t = Target::position(7_001, monotonic_ns(), [20.0, 2.0, 30.0]);
    t.client_id = 0xB41D_6E00;
    via.send(t);
    near_client.status_until("naming the bridged target's client", |st| {
        st.target_client_id == t.client_id && st.target_sequence == t.sequence
    });
    via.command_until("serving the bridged target, on the mirror", |c| {
        c.target_sequence == t.sequence
    });
    drop((via, near_client));

    // The latency report: the bridged path beside the shared-memory one.
    let out = out_dir("bridge-latency");
    let o = client(&[
        "latency",
        "--instance",
        &name,
        "--via",
        &far,
        "--duration",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    let sum = summary(&out);
    assert_passed_or_stalled(&o, &sum);
    assert!(
        o.stdout
            .contains(&format!("bridged through instance `{far}`"))
            && o.stdout.contains("bridged / shared memory, p50"),
        "{}",
        o.stdout
    );
    assert_limits_kept(&sum);
    let b = &sum["values"]["bridged"];
    assert_eq!(b["via"], far.as_str(), "{sum}");
    assert_eq!(b["missed_ticks"], 0, "{sum}");
    assert!(b["commands"].as_u64().unwrap() > 1000, "{sum}");
    assert!(b["reaction_ns"]["n"].as_u64().unwrap() >= 5, "{sum}");
    assert!(b["ipc_ns"]["p50"].as_u64().unwrap() > 0, "{sum}");
    for h in [
        "ipc_latency",
        "bridged_ipc_latency",
        "bridged_reaction_latency",
    ] {
        assert!(out.join(format!("{h}.hgrm")).exists(), "{h}.hgrm written");
    }

    // Stopped, each bridge says what it forwarded.
    let (code, err) = stop(m);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("0 refused; ") && err.contains("target(s) out"),
        "{err}"
    );
    let (code, err) = stop(s);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("target(s) in, 0 refused"), "{err}");
}

#[test]
fn payloads_of_the_wrong_size_or_layout_on_zenoh_are_refused_named_and_counted() {
    let _turn = rtik_tests::serial();
    let (name, far) = (instance("b-bad"), instance("b-bad-far"));
    let Bridged {
        controller: _c,
        serve: mut s,
        mirror: mut m,
        port,
    } = Bridged::start(&name, &far, &[]);
    let z = zenoh_peer(port);
    let prefix = format!("rtik/{name}");
    // Give the test's session time to learn the bridges' subscriptions.
    let near = Client::new(&name);
    let mut ok = Target::position(9_001, monotonic_ns(), [20.0, 1.0, 30.0]);
    ok.client_id = 0x600D;
    let t0 = Instant::now();
    loop {
        z.put(format!("{prefix}/target"), ok.as_bytes())
            .wait()
            .unwrap();
        std::thread::sleep(Duration::from_millis(50));
        let mut got = false;
        while let Ok(Some(st)) = near.status.receive() {
            got |= st.target_client_id == ok.client_id;
        }
        if got {
            break;
        }
        assert!(
            t0.elapsed() < PATIENCE,
            "a good target put on Zenoh was served"
        );
    }
    // A short payload, then a Target of another layout version.
    z.put(format!("{prefix}/target"), &ok.as_bytes()[..100])
        .wait()
        .unwrap();
    let mut other = ok;
    other.layout_version = LAYOUT_VERSION + 1;
    other.sequence = 9_002;
    z.put(format!("{prefix}/target"), other.as_bytes())
        .wait()
        .unwrap();
    said(
        &mut s,
        &format!(
            "refused a 100-byte payload on `{prefix}/target`: an rtik::Target of layout {LAYOUT_VERSION} is {} bytes",
            size_of::<Target>()
        ),
    );
    said(
        &mut s,
        &format!(
            "refused an rtik::Target of layout {} on `{prefix}/target`",
            LAYOUT_VERSION + 1
        ),
    );
    // And a bad command toward the mirror: refused there, while the good
    // ones still come through.
    z.put(format!("{prefix}/command"), &[1u8, 2, 3, 4, 5, 6, 7][..])
        .wait()
        .unwrap();
    said(
        &mut m,
        &format!("refused a 7-byte payload on `{prefix}/command`"),
    );
    let far_client = Client::new(&far);
    let before = far_client.latest_command().tick;
    far_client.command_until("after the refusal, on the mirror", |c| c.tick > before + 10);
    // The controller never saw the bad targets: nothing was rejected.
    let st = near.status_until("any", |_| true);
    assert_eq!(
        st.targets_rejected, 0,
        "the bad payloads stopped at the bridge: {st:?}"
    );
    drop(z);
    let (code, err) = stop(s);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains(" refused; "), "{err}");
    let counted = err
        .lines()
        .find(|l| l.contains("stopped after"))
        .unwrap_or_default()
        .to_string();
    assert!(counted.contains("2 refused"), "{counted}");
    let (code, err) = stop(m);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("1 refused; "), "{err}");
}

#[test]
fn a_silent_peer_is_said_and_the_mirror_serves_again_when_it_comes_back() {
    let _turn = rtik_tests::serial();
    let (name, far) = (instance("b-quiet"), instance("b-quiet-far"));
    let Bridged {
        controller: mut c,
        serve: mut s,
        mirror: mut m,
        port,
    } = Bridged::start(&name, &far, &["--silence-ms", "300"]);
    // The serving bridge dies: the mirror says so.
    s.signal(libc::SIGKILL);
    let _ = s.wait_within(Duration::ZERO);
    said(
        &mut m,
        &format!("no command from `rtik/{name}` for 300 ms: its controller, its bridge or the network is down"),
    );
    // A new one on the same port: the mirror's peer link comes back.
    let mut s2 = serve(&name, port, &["--silence-ms", "300"]);
    said(&mut s2, "publishes; forwarding");
    said(&mut m, &format!("commands come from `rtik/{name}` again"));
    let far_client = Client::new(&far);
    let before = far_client.latest_command().tick;
    far_client.command_until("from the new bridge", |c| c.tick > before + 10);
    // The controller stops: the serving bridge says so.
    c.signal(libc::SIGTERM);
    let _ = c.wait();
    said(
        &mut s2,
        &format!("no command from the controller on `{name}` for 300 ms"),
    );
}

#[test]
fn a_held_port_or_a_served_instance_exits_2_and_says_what_to_do() {
    let _turn = rtik_tests::serial();
    let name = instance("b-setup");
    // A port another process holds.
    let held = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let ep = endpoint(held.local_addr().unwrap().port());
    let o = rtik_tests::run(
        "rtik-bridge",
        &[
            "serve",
            "--instance",
            &name,
            "--listen",
            &ep,
            "--no-multicast-scouting",
        ],
    );
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(
        o.stderr.contains("cannot open a Zenoh session"),
        "{}",
        o.stderr
    );
    // A mirror onto an instance a controller serves.
    let _c = Controller::start(&name, &["--cpu", "1", "--duration", "300"]);
    Client::new(&name).command_until("from the controller", |_| true);
    let o = rtik_tests::run(
        "rtik-bridge",
        &[
            "mirror",
            "--prefix",
            "rtik/x",
            "--instance",
            &name,
            "--no-multicast-scouting",
        ],
    );
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(
        o.stderr.contains(&format!(
            "another controller already serves instance `{name}`"
        )),
        "{}",
        o.stderr
    );
}
