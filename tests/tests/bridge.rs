//! The Zenoh bridge, real processes: a controller, `rtik-bridge serve`
//! beside it and `rtik-bridge mirror` making a second local instance of it,
//! the two bridges peers over mutual TLS on this host (certificates made by
//! the test; no scouting).
//! Targets sent on the mirror reach the controller with their client id;
//! commands come back byte for byte; the latency report measures the
//! bridged path beside the shared-memory one; payloads of the wrong size or
//! layout put on Zenoh are refused, named and counted; a silent peer is
//! said, and the mirror serves again when it comes back; a held port or an
//! instance a controller serves exits 2 with what to do; a peer whose
//! certificate the CA did not sign, or that shows none, or that speaks
//! plain TCP cannot connect; a bridge listens only where asked; only the
//! identities the access list allows drive or watch, and only the serving
//! bridge feeds a mirror; a model of another hash is refused (flag errors:
//! `bridge/tests/cli.rs`).

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use rtik_shared_types::{
    monotonic_ns, node, Kind, ObserverPorts, RejectReason, Target, WireBytes, LAYOUT_VERSION,
};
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
    format!("tls/127.0.0.1:{port}")
}

/// Certificates made by the test: a CA, and leaves it signs by common name
/// (each for `localhost` and `127.0.0.1`, for a server and a client).
struct Pki {
    dir: PathBuf,
    ca: PathBuf,
    issuer: rcgen::Issuer<'static, rcgen::KeyPair>,
}

impl Pki {
    fn new(name: &str) -> Pki {
        use rcgen::{BasicConstraints, CertificateParams, DnType, IsCa, Issuer, KeyPair};
        let dir = out_dir(&format!("pki-{name}"));
        std::fs::create_dir_all(&dir).expect("the certificates' folder");
        let mut ca = CertificateParams::new(Vec::<String>::new()).expect("CA params");
        ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        ca.distinguished_name
            .push(DnType::CommonName, format!("rtik test CA {name}"));
        let key = KeyPair::generate().expect("a CA key");
        let cert = ca.self_signed(&key).expect("the CA certificate");
        let ca_path = dir.join("ca.pem");
        std::fs::write(&ca_path, cert.pem()).expect("write the CA");
        Pki {
            dir,
            ca: ca_path,
            issuer: Issuer::new(ca, key),
        }
    }

    /// The certificate and key files of identity `cn`, signed by this CA.
    fn leaf(&self, cn: &str) -> (PathBuf, PathBuf) {
        use rcgen::{CertificateParams, DnType, ExtendedKeyUsagePurpose, KeyPair};
        let (cert_path, key_path) = (
            self.dir.join(format!("{cn}.pem")),
            self.dir.join(format!("{cn}.key")),
        );
        if !cert_path.exists() {
            let mut p = CertificateParams::new(vec!["localhost".into(), "127.0.0.1".into()])
                .expect("leaf params");
            p.distinguished_name.push(DnType::CommonName, cn);
            p.extended_key_usages = vec![
                ExtendedKeyUsagePurpose::ServerAuth,
                ExtendedKeyUsagePurpose::ClientAuth,
            ];
            let key = KeyPair::generate().expect("a leaf key");
            let cert = p.signed_by(&key, &self.issuer).expect("sign the leaf");
            std::fs::write(&key_path, key.serialize_pem()).expect("write the key");
            std::fs::write(&cert_path, cert.pem()).expect("write the certificate");
        }
        (cert_path, key_path)
    }

    /// `--ca`, `--cert`, `--key` for identity `cn`.
    fn flags(&self, cn: &str) -> Vec<String> {
        let (cert, key) = self.leaf(cn);
        [("--ca", &self.ca), ("--cert", &cert), ("--key", &key)]
            .into_iter()
            .flat_map(|(f, p)| [f.to_string(), p.display().to_string()])
            .collect()
    }
}

/// The test's CA (one per test process).
fn pki() -> &'static Pki {
    static PKI: std::sync::OnceLock<Pki> = std::sync::OnceLock::new();
    PKI.get_or_init(|| Pki::new("rtik"))
}

fn start_bridge(args: Vec<String>) -> Proc {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    Proc::start("rtik-bridge", &args)
}

/// `rtik-bridge serve` for `instance`, listening on `port`, as identity
/// `serve`.
fn serve(instance: &str, port: u16, extra: &[&str]) -> Proc {
    let mut args: Vec<String> = ["serve", "--instance", instance, "--listen", &endpoint(port)]
        .map(String::from)
        .into();
    args.extend(pki().flags("serve"));
    // The mirror and the test's operator drive; its dashboard watches.
    args.extend(
        [
            "--allow-drive",
            "mirror",
            "--allow-drive",
            "operator",
            "--allow-watch",
            "dashboard",
        ]
        .map(String::from),
    );
    args.extend(extra.iter().map(|a| a.to_string()));
    start_bridge(args)
}

/// `rtik-bridge mirror` of `rtik/<of>` as `instance`, connecting to `port`,
/// as identity `mirror`.
fn mirror(of: &str, instance: &str, port: u16, extra: &[&str]) -> Proc {
    let prefix = format!("rtik/{of}");
    let mut args: Vec<String> = [
        "mirror",
        "--prefix",
        &prefix,
        "--instance",
        instance,
        "--connect",
        &endpoint(port),
    ]
    .map(String::from)
    .into();
    args.extend(pki().flags("mirror"));
    args.extend(["--serving-bridge", "serve"].map(String::from));
    args.extend(extra.iter().map(|a| a.to_string()));
    start_bridge(args)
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

/// How a Zenoh session of the test's own shows itself to a bridge.
enum PeerAs<'a> {
    /// Mutual TLS with identity `cn`, its certificate signed by this CA.
    Tls(&'a Pki, &'a str),
    /// TLS that trusts the bridges' CA but shows no certificate.
    NoCertificate,
    /// Plain TCP to the bridge's port.
    PlainTcp,
}

/// A Zenoh session of the test's own, a peer that connects to `port`.
fn zenoh_peer(port: u16, how: PeerAs) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, k: &str, v: String| {
        c.insert_json5(k, &v)
            .unwrap_or_else(|e| panic!("{k} = {v}: {e}"))
    };
    set(&mut c, "mode", "\"peer\"".into());
    set(&mut c, "listen/endpoints", "[]".into());
    set(&mut c, "scouting/multicast/enabled", "false".into());
    let q = |p: &std::path::Path| format!("{:?}", p.display().to_string());
    let ep = match how {
        PeerAs::Tls(signer, cn) => {
            // It trusts the bridges' CA, so only its own certificate decides.
            let (cert, key) = signer.leaf(cn);
            set(
                &mut c,
                "transport/link/tls/root_ca_certificate",
                q(&pki().ca),
            );
            set(&mut c, "transport/link/tls/connect_certificate", q(&cert));
            set(&mut c, "transport/link/tls/connect_private_key", q(&key));
            set(&mut c, "transport/link/tls/enable_mtls", "true".into());
            endpoint(port)
        }
        PeerAs::NoCertificate => {
            set(
                &mut c,
                "transport/link/tls/root_ca_certificate",
                q(&pki().ca),
            );
            endpoint(port)
        }
        PeerAs::PlainTcp => format!("tcp/127.0.0.1:{port}"),
    };
    set(&mut c, "connect/endpoints", format!("[{ep:?}]"));
    zenoh::open(c).wait().expect("a Zenoh session")
}

/// Whether `z` is connected to a peer within `within` (polled).
fn connects(z: &zenoh::Session, within: Duration) -> bool {
    let t0 = Instant::now();
    loop {
        if z.info().peers_zid().wait().next().is_some() {
            return true;
        }
        if t0.elapsed() > within {
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The TCP ports `pid` listens on (from `/proc/<pid>/net/tcp{,6}`, the
/// sockets among its open files).
fn listening_ports(pid: u32) -> Vec<u16> {
    let inodes: std::collections::HashSet<String> = std::fs::read_dir(format!("/proc/{pid}/fd"))
        .expect("its open files")
        .flatten()
        .filter_map(|e| std::fs::read_link(e.path()).ok())
        .filter_map(|l| {
            let l = l.to_string_lossy().into_owned();
            l.strip_prefix("socket:[")?
                .strip_suffix(']')
                .map(String::from)
        })
        .collect();
    let mut ports = Vec::new();
    for table in ["tcp", "tcp6"] {
        let text = std::fs::read_to_string(format!("/proc/{pid}/net/{table}")).unwrap_or_default();
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split_whitespace().collect();
            // local_address, st (0A: LISTEN), inode.
            if f.len() > 9 && f[3] == "0A" && inodes.contains(f[9]) {
                let port = f[1].rsplit(':').next().unwrap_or("0");
                ports.push(u16::from_str_radix(port, 16).unwrap_or(0));
            }
        }
    }
    ports.sort();
    ports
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
        Bridged::start_with(name, far, bridge_flags, bridge_flags)
    }

    /// With flags of the serving bridge's and of the mirror's own.
    fn start_with(name: &str, far: &str, serve_flags: &[&str], mirror_flags: &[&str]) -> Bridged {
        let port = free_port();
        let controller = Controller::start(name, &["--cpu", "1", "--duration", "300"]);
        let mut serve = serve(name, port, serve_flags);
        let mut mirror = mirror(name, far, port, mirror_flags);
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
    let t0 = Instant::now();
    while !m.stderr().contains("refused a 7-byte payload") {
        serving
            .put(format!("{prefix}/command"), &[1u8, 2, 3, 4, 5, 6, 7][..])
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
    let far_client = Client::new(&far);
    let before = far_client.latest_command().tick;
    far_client.command_until("after the refusal, on the mirror", |c| c.tick > before + 10);
    // A model of another hash, even from the serving identity, is refused:
    // the mirror's clients keep the model it took first.
    let first = model_of(&far_client);
    let mut other_model = first;
    other_model.joint_count = 1;
    other_model.hash ^= 0xE5;
    serving
        .put(format!("{prefix}/model"), other_model.as_bytes())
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
        !seen.iter().any(|id| (0xBAD0..0xBAD3).contains(id)),
        "a stranger's target reached the controller: {seen:x?}"
    );
    drop((strangers, friend));
    let (code, err) = stop(s);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("target(s) in, 0 refused"), "{err}");
    let _ = stop(m);
}

/// Puts a target from `z` until the controller's Status names it; every
/// target client id a Status named meanwhile.
fn served(
    z: &zenoh::Session,
    prefix: &str,
    near: &Client,
    sequence: u64,
    client_id: u64,
) -> Vec<u64> {
    let mut t = Target::position(sequence, monotonic_ns(), [20.0, 1.0, 30.0]);
    t.client_id = client_id;
    let t0 = Instant::now();
    let mut seen = Vec::new();
    loop {
        z.put(format!("{prefix}/target"), t.as_bytes())
            .wait()
            .unwrap();
        std::thread::sleep(Duration::from_millis(50));
        while let Ok(Some(st)) = near.status.receive() {
            seen.push(st.target_client_id);
        }
        if seen.contains(&client_id) {
            return seen;
        }
        assert!(
            t0.elapsed() < PATIENCE,
            "a target put on Zenoh by an allowed peer was served"
        );
    }
}

/// The model a client of an instance is told (its history).
fn model_of(c: &Client) -> rtik_shared_types::ModelInfo {
    let t0 = Instant::now();
    loop {
        if let Ok(Some(m)) = c.model.receive() {
            return *m.payload();
        }
        assert!(t0.elapsed() < PATIENCE, "no model");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The test's session subscribed to `key`: what came within `within`.
fn heard(z: &zenoh::Session, key: &str, within: Duration) -> usize {
    let sub = z.declare_subscriber(key).wait().expect("subscribe");
    let t0 = Instant::now();
    let mut n = 0;
    while t0.elapsed() < within {
        while let Ok(Some(_)) = sub.try_recv() {
            n += 1;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    n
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
        serve: s,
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
    let before = far_client.latest_command().tick;
    let mut ticks = Vec::new();
    far_client.command_until("true commands, after the forgeries", |c| {
        ticks.push(c.tick);
        c.tick > before + 200
    });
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
    drop((watcher, nobody, operator, forger));
    let (code, err) = stop(m);
    assert_eq!(code, Some(0), "{err}");
    // Refused by the access list, before the mirror's own checks.
    assert!(
        err.contains("1 model(s) in, 0 refused, 0 model(s) of another hash refused"),
        "{err}"
    );
    let _ = stop(s);
}
