//! The Zenoh bridge, real processes: a controller, `rtik-bridge serve`
//! beside it and `rtik-bridge mirror` making a second local instance of it,
//! the two bridges peers over mutual TLS on this host (certificates made by
//! the test; no scouting). Targets sent on the mirror reach the controller
//! with their client id; commands come back byte for byte; the latency
//! report measures the bridged path beside the shared-memory one; payloads
//! of the wrong size or layout put on Zenoh, and a model of another hash,
//! are refused, named and counted; a silent peer is said, targets sent
//! meanwhile are told they were not sent, and the mirror serves again when
//! it comes back; a held port, an instance a controller serves and a
//! serve/mirror loop exit 2 with what to do (flag errors:
//! `bridge/tests/cli.rs`; attacks: `security.rs`).

use std::collections::HashMap;
use std::time::{Duration, Instant};

use crate::bridging::*;
use rtik_shared_types::{
    monotonic_ns, node, Kind, ObserverPorts, RejectReason, Target, WireBytes, LAYOUT_VERSION,
};
use rtik_tests::scenario::{
    assert_limits_kept, assert_passed_or_stalled, client, out_dir, summary,
};
use rtik_tests::{instance, Client, Controller, PATIENCE};
use zenoh::Wait;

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
        err.contains("0 refused, 0 model(s) of another hash refused; ")
            && err.contains("target(s) out, 0 refused, 0 not sent"),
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
    // The mirror listens too: a peer with the serving bridge's identity
    // (another rtik version, say) connects to it directly.
    let mirror_port = free_port();
    let Bridged {
        controller: _c,
        serve: mut s,
        mirror: mut m,
        port,
    } = Bridged::start_with(&name, &far, &[], &["--listen", &endpoint(mirror_port)]);
    let z = zenoh_peer(port, PeerAs::Tls(pki(), "operator"));
    let prefix = format!("rtik/{name}");
    // Give the test's session time to learn the bridges' subscriptions.
    let near = Client::new(&name);
    served(&z, &prefix, &near, 9_001, 0x600D);
    let mut ok = Target::position(9_001, monotonic_ns(), [20.0, 1.0, 30.0]);
    ok.client_id = 0x600D;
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
    // And a bad command from the serving bridge's identity: refused at the
    // mirror, while the good ones still come through.
    let serving = zenoh_peer(mirror_port, PeerAs::Tls(pki(), "serve"));
    assert!(
        connects(&serving, PATIENCE),
        "the serving identity connects to the mirror"
    );
    // It stamps what it puts as a bridge does: the mirror checks that the
    // stamp's peer shows the serving bridge's certificate on its link, and
    // then the payload.
    let stamp = format!("rtik-bridge/1 {}", serving.zid());
    let t0 = Instant::now();
    while !m.stderr().contains("refused a 7-byte payload") {
        serving
            .put(format!("{prefix}/command"), &[1u8, 2, 3, 4, 5, 6, 7][..])
            .attachment(stamp.as_str())
            .wait()
            .unwrap();
        std::thread::sleep(Duration::from_millis(50));
        assert!(
            t0.elapsed() < PATIENCE,
            "the mirror refused the bad command"
        );
    }
    said(
        &mut m,
        &format!("refused a 7-byte payload on `{prefix}/command`"),
    );
    // Without the stamp, even the serving identity's command is refused.
    let far_client = Client::new(&far);
    let unstamped = rtik_shared_types::JointCommand {
        tick: u64::MAX / 2,
        ..rtik_shared_types::JointCommand::default()
    };
    serving
        .put(format!("{prefix}/command"), unstamped.as_bytes())
        .wait()
        .unwrap();
    said(
        &mut m,
        &format!("refused a sample on `{prefix}/command` with no bridge's stamp"),
    );
    let ticks = ticks_for(&far_client, 10);
    assert!(
        !ticks.contains(&unstamped.tick),
        "an unstamped command reached the mirror's clients"
    );
    // A model of another hash, even from the serving identity, is refused:
    // the mirror's clients keep the model it took first.
    let first = model_of(&far_client);
    let mut other_model = first;
    other_model.joint_count = 1;
    other_model.hash ^= 0xE5;
    serving
        .put(format!("{prefix}/model"), other_model.as_bytes())
        .attachment(stamp.as_str())
        .wait()
        .unwrap();
    said(
        &mut m,
        &format!(
            "refused a model `{}` (1 joints, hash {:016x}) on `{prefix}/model`: this mirror serves model `{}` (hash {:016x}), the first it took",
            first.name(),
            other_model.hash,
            first.name(),
            first.hash
        ),
    );
    assert_eq!(model_of(&Client::new(&far)).hash, first.hash);
    // The controller never saw the bad targets: nothing was rejected.
    let st = near.status_until("any", |_| true);
    assert_eq!(
        st.targets_rejected, 0,
        "the bad payloads stopped at the bridge: {st:?}"
    );
    drop((z, serving));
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
    assert!(err.contains("0 not sent (no serving bridge)"), "{err}");
    // One bad command or more (the puts until the first was refused).
    let refused: u64 = err
        .split("model(s) in, ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{err}"));
    assert!(refused >= 1, "{err}");
    assert!(err.contains("1 model(s) of another hash refused"), "{err}");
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
    // A target and a halt sent through the mirror meanwhile are not sent,
    // and their sender is told so, not left to wait.
    let far_client = Client::new(&far);
    let mut t = Target::position(77_001, monotonic_ns(), [20.0, 2.0, 30.0]);
    t.client_id = 0x7A6E;
    let mut h = Target::of_kind(Kind::Halt, 77_002, monotonic_ns());
    h.client_id = t.client_id;
    for x in [t, h] {
        far_client.send(x);
        let st = far_client.status_until("telling the target was not sent", |st| {
            st.rejected_client_id == x.client_id && st.rejected_sequence == x.sequence
        });
        assert_eq!(
            st.last_reject_reason,
            RejectReason::Unreachable as u32,
            "{st:?}"
        );
    }
    said(&mut m, "no serving bridge reachable on");
    drop(far_client);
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
    // A port another process holds (plain TCP on loopback: it warns).
    let held = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let ep = format!("tcp/127.0.0.1:{}", held.local_addr().unwrap().port());
    let o = rtik_tests::run(
        "rtik-bridge",
        &["serve", "--instance", &name, "--listen", &ep, "--insecure"],
    );
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(
        o.stderr.contains("cannot open a Zenoh session"),
        "{}",
        o.stderr
    );
    assert!(
        o.stderr.contains("warning: --insecure: plain TCP"),
        "{}",
        o.stderr
    );
    // A serving bridge and a mirror on one instance would relay every
    // command round in a loop: the second to start is refused.
    let looped = instance("b-loop");
    let mut s = start_bridge(
        ["serve", "--instance", &looped, "--insecure"]
            .map(String::from)
            .into(),
    );
    said(&mut s, "waiting for its controller");
    let o = rtik_tests::run(
        "rtik-bridge",
        &[
            "mirror",
            "--prefix",
            &format!("rtik/{looped}"),
            "--instance",
            &looped,
            "--insecure",
        ],
    );
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(
        o.stderr.contains(&format!("serves instance `{looped}` onto Zenoh: a mirror onto it would send what it takes straight back out")),
        "{}",
        o.stderr
    );
    let _ = stop(s);
    let mirrored = instance("b-loop2");
    let mut mi = start_bridge(
        [
            "mirror",
            "--prefix",
            "rtik/elsewhere",
            "--instance",
            &mirrored,
            "--insecure",
        ]
        .map(String::from)
        .into(),
    );
    said(&mut mi, "asking for its model");
    let o = rtik_tests::run(
        "rtik-bridge",
        &[
            "serve",
            "--instance",
            &mirrored,
            "--prefix",
            "rtik/other",
            "--insecure",
        ],
    );
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(
        o.stderr
            .contains(&format!("instance `{mirrored}` is a mirror")),
        "{}",
        o.stderr
    );
    let _ = stop(mi);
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
            "--insecure",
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
