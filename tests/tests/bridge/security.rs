//! The bridge under attack, real processes as in `forwarding.rs`: a peer whose
//! certificate the CA did not sign or has expired, or that shows none, or
//! that speaks plain TCP cannot connect; a bridge listens only where asked; only the
//! identities the access list allows drive or watch, and only the serving
//! bridge feeds a mirror its commands, status and model.

use std::time::Duration;

use crate::bridging::*;
use rtik_shared_types::{monotonic_ns, Target, WireBytes};
use rtik_tests::{instance, Client, PATIENCE};
use zenoh::Wait;

#[test]
fn strangers_cannot_connect_and_a_bridge_listens_only_where_asked() {
    let _turn = rtik_tests::serial();
    let (name, far) = (instance("b-tls"), instance("b-tls-far"));
    let Bridged {
        controller: _c,
        serve: mut s,
        mirror: mut m,
        port,
    } = Bridged::start(&name, &far, &[]);
    // The banners list every endpoint, and the mirror listens on none.
    said(
        &mut s,
        &format!(
            "listens on: {}; connects to: none; scouting: off; links: mutual TLS",
            endpoint(port)
        ),
    );
    said(
        &mut m,
        &format!(
            "listens on: none; connects to: {}; scouting: off; links: mutual TLS",
            endpoint(port)
        ),
    );
    assert_eq!(
        listening_ports(m.pid() as u32),
        Vec::<u16>::new(),
        "the mirror listens"
    );
    assert_eq!(
        listening_ports(s.pid() as u32),
        vec![port],
        "the serving bridge listens"
    );

    // A peer the CA signed connects (the control), and its target is
    // served; strangers do not connect, and their targets go nowhere.
    let near = Client::new(&name);
    let friend = zenoh_peer(port, PeerAs::Tls(pki(), "operator"));
    assert!(connects(&friend, PATIENCE), "a peer the CA signed connects");
    let other_ca = Pki::new("stranger");
    let strangers = [
        (
            "a certificate another CA signed",
            zenoh_peer(port, PeerAs::Tls(&other_ca, "operator")),
        ),
        (
            "an expired certificate the CA signed",
            zenoh_peer(port, PeerAs::Expired(pki(), "operator")),
        ),
        ("no certificate", zenoh_peer(port, PeerAs::NoCertificate)),
        ("plain TCP", zenoh_peer(port, PeerAs::PlainTcp)),
    ];
    let prefix = format!("rtik/{name}");
    for (k, (why, z)) in strangers.iter().enumerate() {
        // As long as the friend took to connect, and longer.
        assert!(
            !connects(z, Duration::from_secs(2)),
            "a peer with {why} connected"
        );
        let mut t = Target::position(40_000 + k as u64, monotonic_ns(), [20.0, 3.0, 30.0]);
        t.client_id = 0xBAD0 + k as u64;
        for _ in 0..20 {
            z.put(format!("{prefix}/target"), t.as_bytes())
                .wait()
                .unwrap();
        }
    }
    let seen = served(&friend, &prefix, &near, 41_000, 0x600D);
    assert!(
        !seen.iter().any(|id| (0xBAD0..0xBAD4).contains(id)),
        "a stranger's target reached the controller: {seen:x?}"
    );
    drop((strangers, friend));
    let (code, err) = stop(s);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("target(s) in, 0 refused"), "{err}");
    // Between the two bridges the access list refuses nothing: a refusal
    // said is a peer doing what it may not.
    let (code, err) = stop(m);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(
        count_in(&err, "message(s) refused by the access list"),
        0,
        "{err}"
    );
    assert!(!err.contains("the access list refused"), "{err}");
}

#[test]
fn only_allowed_identities_drive_or_watch_and_only_the_serving_bridge_feeds_a_mirror() {
    let _turn = rtik_tests::serial();
    let (name, far) = (instance("b-acl"), instance("b-acl-far"));
    let mirror_port = free_port();
    let mirror_ep = endpoint(mirror_port);
    // The mirror also listens, so that a peer can try to feed it directly.
    let Bridged {
        controller: _c,
        serve: mut s,
        mirror: mut m,
        port,
    } = Bridged::start_with(&name, &far, &[], &["--listen", &mirror_ep]);
    said(&mut m, "published on");
    let prefix = format!("rtik/{name}");
    let near = Client::new(&name);

    // A watcher hears the arm, and its targets go nowhere; so do those of
    // an identity the CA signed that the bridge does not name.
    let watcher = zenoh_peer(port, PeerAs::Tls(pki(), "dashboard"));
    let nobody = zenoh_peer(port, PeerAs::Tls(pki(), "nobody"));
    assert!(connects(&watcher, PATIENCE) && connects(&nobody, PATIENCE));
    assert!(
        heard(
            &watcher,
            &format!("{prefix}/command"),
            Duration::from_secs(1)
        ) > 100,
        "the watcher hears the commands"
    );
    // The serving bridge logs (Zenoh's log, on its stdout) the peer its
    // access list names no one for, by its Zenoh id.
    let logged = format!("{} did not match any configured ACL subject", nobody.zid());
    let t0 = std::time::Instant::now();
    while !s.stdout().contains(&logged) {
        assert!(
            t0.elapsed() < PATIENCE,
            "not logged: {logged}\n{}",
            s.stdout()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(
        heard(
            &nobody,
            &format!("{prefix}/command"),
            Duration::from_secs(1)
        ),
        0,
        "an identity not named hears the commands"
    );
    for (k, z) in [&watcher, &nobody].into_iter().enumerate() {
        let mut t = Target::position(50_000 + k as u64, monotonic_ns(), [20.0, 3.0, 30.0]);
        t.client_id = 0xBAD0 + k as u64;
        for _ in 0..20 {
            z.put(format!("{prefix}/target"), t.as_bytes())
                .wait()
                .unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    // A driver's target is served: the control, and the end of the wait
    // for the others'.
    let operator = zenoh_peer(port, PeerAs::Tls(pki(), "operator"));
    let seen = served(&operator, &prefix, &near, 51_000, 0x600D);
    assert!(
        !seen.iter().any(|id| (0xBAD0..0xBAD2).contains(id)),
        "a watcher's or a stranger's target reached the controller: {seen:x?}"
    );

    // The operator, allowed to drive, forges the arm at the mirror: a
    // command of its own, a fault, a model of one joint. None reaches the
    // mirror's clients.
    let forger = zenoh_peer(mirror_port, PeerAs::Tls(pki(), "operator"));
    assert!(
        connects(&forger, PATIENCE),
        "the operator connects to the mirror"
    );
    let far_client = Client::new(&far);
    let model_before = model_of(&far_client);
    let forged = rtik_shared_types::JointCommand {
        tick: u64::MAX / 2,
        ..rtik_shared_types::JointCommand::default()
    };
    let status = rtik_shared_types::Status {
        state: rtik_shared_types::ControllerState::Fault as u32,
        ..rtik_shared_types::Status::default()
    };
    let mut evil = model_before;
    evil.joint_count = 1;
    evil.hash ^= 0xE5;
    for _ in 0..50 {
        forger
            .put(format!("{prefix}/command"), forged.as_bytes())
            .wait()
            .unwrap();
        forger
            .put(format!("{prefix}/status"), status.as_bytes())
            .wait()
            .unwrap();
        forger
            .put(format!("{prefix}/model"), evil.as_bytes())
            .wait()
            .unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    let ticks = ticks_for(&far_client, 200);
    assert!(
        !ticks.contains(&forged.tick),
        "a forged command reached the mirror's clients"
    );
    let mut states = Vec::new();
    while let Ok(Some(st)) = far_client.status.receive() {
        states.push(st.state);
    }
    assert!(!states.is_empty(), "the true status came through");
    assert!(
        !states.contains(&(rtik_shared_types::ControllerState::Fault as u32)),
        "a forged fault reached the mirror's clients: {states:?}"
    );
    assert_eq!(
        model_of(&Client::new(&far)).hash,
        model_before.hash,
        "a forged model replaced the arm's"
    );
    // Nobody reads a bridge's admin space (where it reads what its access
    // list refused), not even a driver.
    for (who, z) in [
        ("nobody", &nobody),
        ("the operator", &operator),
        ("the forger", &forger),
    ] {
        let replies = z
            .get("@/**")
            .timeout(Duration::from_secs(1))
            .wait()
            .unwrap();
        let mut n = 0;
        // A session's own admin space answers it: not those.
        let own = format!("@/{}/", z.zid());
        while let Ok(r) = replies.recv() {
            n += usize::from(r.result().is_ok_and(|s| !s.key_expr().starts_with(&own)));
        }
        assert_eq!(n, 0, "{who} read a bridge's admin space");
    }
    let (nobody_zid, forger_zid) = (nobody.zid().to_string(), forger.zid().to_string());
    // Each bridge places a peer while it is connected: by Zenoh id,
    // certificate and address.
    said(
        &mut m,
        &format!(
            "the access list refused peer {forger_zid} (certificate `operator`, at tls/127.0.0.1:"
        ),
    );
    said(
        &mut s,
        &format!(
            "the access list refused peer {nobody_zid} (certificate `nobody`, at tls/127.0.0.1:"
        ),
    );
    drop((watcher, nobody, operator, forger));
    let (code, err) = stop(m);
    assert_eq!(code, Some(0), "{err}");
    // Refused by the access list, before the mirror's own checks, and
    // counted.
    assert!(
        err.contains("1 model(s) in, 0 refused, 0 model(s) of another hash refused"),
        "{err}"
    );
    assert!(
        count_in(&err, "message(s) refused by the access list") > 0,
        "{err}"
    );
    let (code, err) = stop(s);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        count_in(&err, "message(s) refused by the access list") > 0,
        "{err}"
    );
}

#[test]
fn a_mirror_takes_only_what_a_bridge_stamped_and_each_bridge_drops_its_own_echo() {
    // Plain TCP on loopback: no identities, so nothing but the stamps
    // stands between a forger and the mirror.
    let _turn = rtik_tests::serial();
    let (name, far) = (instance("b-stamp"), instance("b-stamp-far"));
    let (port, mirror_port) = (free_port(), free_port());
    let tcp = |p: u16| format!("tcp/127.0.0.1:{p}");
    let _c = rtik_tests::Controller::start(&name, &["--cpu", "1", "--duration", "300"]);
    let mut s = start_bridge(
        [
            "serve",
            "--instance",
            &name,
            "--listen",
            &tcp(port),
            "--insecure",
        ]
        .map(String::from)
        .into(),
    );
    let prefix = format!("rtik/{name}");
    let mut m = start_bridge(
        [
            "mirror",
            "--prefix",
            &prefix,
            "--instance",
            &far,
            "--connect",
            &tcp(port),
            "--listen",
            &tcp(mirror_port),
            "--insecure",
        ]
        .map(String::from)
        .into(),
    );
    said(&mut m, "is served");
    let (serve_zid, mirror_zid) = (zid_of(&mut s), zid_of(&mut m));
    let far_client = Client::new(&far);
    let near = Client::new(&name);

    // At the mirror: commands with no stamp, and commands stamped as the
    // mirror's own (as if they came back round).
    let forger = zenoh_peer(mirror_port, PeerAs::PlainTcp);
    assert!(connects(&forger, PATIENCE));
    let unstamped = rtik_shared_types::JointCommand {
        tick: u64::MAX / 2,
        ..rtik_shared_types::JointCommand::default()
    };
    let echoed = rtik_shared_types::JointCommand {
        tick: u64::MAX / 2 + 1,
        ..rtik_shared_types::JointCommand::default()
    };
    let own = format!("rtik-bridge/1 {mirror_zid}");
    let commands = matched(&forger, format!("{prefix}/command"));
    for _ in 0..50 {
        commands.put(unstamped.as_bytes()).wait().unwrap();
        commands
            .put(echoed.as_bytes())
            .attachment(own.as_str())
            .wait()
            .unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    let ticks = ticks_for(&far_client, 200);
    assert!(
        !ticks.contains(&unstamped.tick) && !ticks.contains(&echoed.tick),
        "a command no bridge stamped, or the mirror's own echo, reached its clients"
    );

    // At the serving bridge: a target stamped as its own is an echo; a
    // driver's unstamped one is served (the control, and the end of the
    // wait).
    let driver = zenoh_peer(port, PeerAs::PlainTcp);
    assert!(connects(&driver, PATIENCE));
    let mut t = Target::position(60_000, monotonic_ns(), [20.0, 3.0, 30.0]);
    t.client_id = 0xEC0;
    let stamp = format!("rtik-bridge/1 {serve_zid}");
    let targets = matched(&driver, format!("{prefix}/target"));
    for _ in 0..20 {
        targets
            .put(t.as_bytes())
            .attachment(stamp.as_str())
            .wait()
            .unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    let seen = served(&driver, &prefix, &near, 61_000, 0x600D);
    assert!(
        !seen.contains(&0xEC0),
        "the serving bridge's own echo reached the controller"
    );
    drop((commands, targets, forger, driver));
    let (code, err) = stop(m);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("with no bridge's stamp"), "{err}");
    assert!(err.contains("that this bridge put itself"), "{err}");
    assert_eq!(
        count_in(&err, "refused, 0 model(s) of another hash"),
        100,
        "{err}"
    );
    let (code, err) = stop(s);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("that this bridge put itself"), "{err}");
    assert_eq!(count_in(&err, "refused; "), 20, "{err}");
}
