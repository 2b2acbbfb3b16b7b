//! What the bridge tests share: the test's own CA and certificates, a
//! controller with the two bridges beside it, Zenoh peers of the test's
//! own, and looks at what a bridge listens on and forwards.

// Each test file uses the part it needs.
#![allow(dead_code)]

use std::path::PathBuf;
use std::time::{Duration, Instant};

use rtik_shared_types::{monotonic_ns, Target, WireBytes};
use rtik_tests::scenario::out_dir;
use rtik_tests::{Client, Controller, Proc, PATIENCE};
use zenoh::Wait;

/// A TCP port free on this host now (bound, then released).
pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind a free port");
    l.local_addr().expect("its address").port()
}

pub fn endpoint(port: u16) -> String {
    format!("tls/127.0.0.1:{port}")
}

/// Certificates made by the test: a CA, and leaves it signs by common name
/// (each for `localhost` and `127.0.0.1`, for a server and a client).
pub struct Pki {
    dir: PathBuf,
    pub ca: PathBuf,
    issuer: rcgen::Issuer<'static, rcgen::KeyPair>,
}

impl Pki {
    pub fn new(name: &str) -> Pki {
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
    pub fn leaf(&self, cn: &str) -> (PathBuf, PathBuf) {
        self.leaf_of(cn, false)
    }

    /// As [`Pki::leaf`], but valid only in 2020.
    pub fn expired_leaf(&self, cn: &str) -> (PathBuf, PathBuf) {
        self.leaf_of(cn, true)
    }

    fn leaf_of(&self, cn: &str, expired: bool) -> (PathBuf, PathBuf) {
        use rcgen::{CertificateParams, DnType, ExtendedKeyUsagePurpose, KeyPair};
        let name = if expired {
            format!("{cn}-expired")
        } else {
            cn.to_string()
        };
        let (cert_path, key_path) = (
            self.dir.join(format!("{name}.pem")),
            self.dir.join(format!("{name}.key")),
        );
        if !cert_path.exists() {
            let mut p = CertificateParams::new(vec!["localhost".into(), "127.0.0.1".into()])
                .expect("leaf params");
            p.distinguished_name.push(DnType::CommonName, cn);
            p.extended_key_usages = vec![
                ExtendedKeyUsagePurpose::ServerAuth,
                ExtendedKeyUsagePurpose::ClientAuth,
            ];
            if expired {
                p.not_before = rcgen::date_time_ymd(2020, 1, 1);
                p.not_after = rcgen::date_time_ymd(2021, 1, 1);
            }
            let key = KeyPair::generate().expect("a leaf key");
            let cert = p.signed_by(&key, &self.issuer).expect("sign the leaf");
            std::fs::write(&key_path, key.serialize_pem()).expect("write the key");
            std::fs::write(&cert_path, cert.pem()).expect("write the certificate");
        }
        (cert_path, key_path)
    }

    /// `--ca`, `--cert`, `--key` for identity `cn`.
    pub fn flags(&self, cn: &str) -> Vec<String> {
        let (cert, key) = self.leaf(cn);
        [("--ca", &self.ca), ("--cert", &cert), ("--key", &key)]
            .into_iter()
            .flat_map(|(f, p)| [f.to_string(), p.display().to_string()])
            .collect()
    }
}

/// The test's CA (one per test process).
pub fn pki() -> &'static Pki {
    static PKI: std::sync::OnceLock<Pki> = std::sync::OnceLock::new();
    PKI.get_or_init(|| Pki::new("rtik"))
}

pub fn start_bridge(args: Vec<String>) -> Proc {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    Proc::start("rtik-bridge", &args)
}

/// `rtik-bridge serve` for `instance`, listening on `port`, as identity
/// `serve`.
pub fn serve(instance: &str, port: u16, extra: &[&str]) -> Proc {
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
pub fn mirror(of: &str, instance: &str, port: u16, extra: &[&str]) -> Proc {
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
pub fn said(p: &mut Proc, what: &str) {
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

/// A publisher of `z` on `key`, once a subscriber is there to take what
/// it puts.
pub fn matched(z: &zenoh::Session, key: String) -> zenoh::pubsub::Publisher<'static> {
    let p = z.declare_publisher(key).wait().expect("a publisher");
    let t0 = Instant::now();
    while !p.matching_status().wait().is_ok_and(|m| m.matching()) {
        assert!(t0.elapsed() < PATIENCE, "no subscriber matches");
        std::thread::sleep(Duration::from_millis(10));
    }
    p
}

/// The ticks of every command buffered for `c` (up to a second of them at
/// 1 kHz) and of the next `more`: what a client of the instance saw since
/// it connected.
pub fn ticks_for(c: &Client, more: usize) -> Vec<u64> {
    let mut ticks = Vec::new();
    while let Ok(Some(s)) = c.commands.receive() {
        ticks.push(s.payload().tick);
    }
    let mut n = 0;
    c.command_until("the next commands", |cmd| {
        ticks.push(cmd.tick);
        n += 1;
        n > more
    });
    ticks
}

/// The Zenoh id a bridge's banner gives, `(zid X)`.
pub fn zid_of(p: &mut Proc) -> String {
    said(p, "(zid ");
    let err = p.stderr();
    let at = err.find("(zid ").unwrap() + 5;
    err[at..].split(')').next().unwrap().to_string()
}

/// The number `N` in `N what` of a bridge's last words (`what` as in its
/// counts, e.g. `message(s) refused by the access list`).
pub fn count_in(last_words: &str, what: &str) -> u64 {
    let at = last_words
        .rfind(&format!(" {what}"))
        .unwrap_or_else(|| panic!("no `{what}` in:\n{last_words}"));
    let n = last_words[..at].rsplit([' ', '(']).next().unwrap();
    n.parse()
        .unwrap_or_else(|e| panic!("`{n}` before `{what}`: {e}"))
}

/// How a Zenoh session of the test's own shows itself to a bridge.
pub enum PeerAs<'a> {
    /// Mutual TLS with identity `cn`, its certificate signed by this CA.
    Tls(&'a Pki, &'a str),
    /// As `Tls`, with a certificate that expired.
    Expired(&'a Pki, &'a str),
    /// TLS that trusts the bridges' CA but shows no certificate.
    NoCertificate,
    /// Plain TCP to the bridge's port.
    PlainTcp,
}

/// A Zenoh session of the test's own, a peer that connects to `port`.
pub fn zenoh_peer(port: u16, how: PeerAs) -> zenoh::Session {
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
        PeerAs::Tls(signer, cn) | PeerAs::Expired(signer, cn) => {
            // It trusts the bridges' CA, so only its own certificate decides.
            let (cert, key) = match how {
                PeerAs::Expired(..) => signer.expired_leaf(cn),
                _ => signer.leaf(cn),
            };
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
pub fn connects(z: &zenoh::Session, within: Duration) -> bool {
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
pub fn listening_ports(pid: u32) -> Vec<u16> {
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
pub struct Bridged {
    pub controller: Controller,
    pub serve: Proc,
    pub mirror: Proc,
    pub port: u16,
}

impl Bridged {
    pub fn start(name: &str, far: &str, bridge_flags: &[&str]) -> Bridged {
        Bridged::start_with(name, far, bridge_flags, bridge_flags)
    }

    /// With flags of the serving bridge's and of the mirror's own.
    pub fn start_with(
        name: &str,
        far: &str,
        serve_flags: &[&str],
        mirror_flags: &[&str],
    ) -> Bridged {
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
pub fn stop(mut p: Proc) -> (Option<i32>, String) {
    p.signal(libc::SIGTERM);
    let code = p.wait_within(Duration::ZERO);
    (code, p.stderr())
}

/// Puts a target from `z` until the controller's Status names it; every
/// target client id a Status named meanwhile.
pub fn served(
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
pub fn model_of(c: &Client) -> rtik_shared_types::ModelInfo {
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
pub fn heard(z: &zenoh::Session, key: &str, within: Duration) -> usize {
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
