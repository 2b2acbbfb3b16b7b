//! The Zenoh side: the session's configuration from the command line (or a
//! Zenoh config file), the key prefix, and the bridge's errors.

use std::path::PathBuf;
use std::time::Duration;

use zenoh::Wait;

/// How the bridge joins a Zenoh network.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Net {
    /// A Zenoh configuration file (JSON5); the flags below override it, and
    /// its listeners, scouting and transport security are always theirs.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// `peer` (talks to peers directly) or `client` (through a router).
    #[arg(long, default_value = "peer")]
    pub mode: String,
    /// An endpoint to listen on, e.g. `tls/0.0.0.0:7447` (repeatable); none
    /// unless given.
    #[arg(long)]
    pub listen: Vec<String>,
    /// An endpoint to connect to, e.g. `tls/192.168.1.20:7447` (repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// The CA certificate (PEM) that signed the peers' certificates: a peer
    /// without one it signed cannot connect (mutual TLS).
    #[arg(long, value_name = "PEM")]
    pub ca: Option<PathBuf>,
    /// This bridge's certificate (PEM), signed by the CA; its common name
    /// is the identity the peers' access lists name.
    #[arg(long, value_name = "PEM")]
    pub cert: Option<PathBuf>,
    /// The private key of --cert (PEM).
    #[arg(long, value_name = "PEM")]
    pub key: Option<PathBuf>,
    /// Plain TCP: no authentication, no encryption. Loopback endpoints
    /// only, unless --insecure-network is given too.
    #[arg(long)]
    pub insecure: bool,
    /// With --insecure: allow plain TCP on endpoints other than loopback
    /// (anyone on that network can then drive the arm).
    #[arg(long, requires = "insecure")]
    pub insecure_network: bool,
    /// Find peers by UDP multicast and gossip (off: only --listen and
    /// --connect).
    #[arg(long)]
    pub scout: bool,
}

/// How a bridge's links are secured.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Security {
    /// Mutual TLS: every peer shows a certificate the CA signed.
    MutualTls {
        ca: PathBuf,
        cert: PathBuf,
        key: PathBuf,
    },
    /// Plain TCP (`--insecure`).
    Insecure,
}

impl Security {
    /// The endpoint scheme its links use.
    pub fn scheme(&self) -> &'static str {
        match self {
            Security::MutualTls { .. } => "tls",
            Security::Insecure => "tcp",
        }
    }
}

/// How a bridge runs: its Zenoh network, how often it polls shared
/// memory, when it says a stream went silent.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Link {
    #[command(flatten)]
    pub net: Net,
    /// The longest wait on Zenoh before the instance's shared-memory side
    /// is polled again, microseconds: the most a sample from shared memory
    /// waits in the bridge.
    #[arg(long, default_value_t = 100)]
    pub poll_us: u64,
    /// No command for this long is said to be a silence, ms.
    #[arg(long, default_value_t = 1000)]
    pub silence_ms: u64,
}

impl Link {
    /// The longest wait on Zenoh in one pass.
    pub fn poll(&self) -> Duration {
        Duration::from_micros(self.poll_us.max(1))
    }

    /// The command stream's silence watch.
    pub fn silence(&self) -> crate::watch::Silence {
        crate::watch::Silence::new(self.silence_ms.saturating_mul(1_000_000))
    }
}

/// Why a bridge could not start or had to stop.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// A flag or the Zenoh config file is wrong.
    #[error("{0}")]
    Config(String),
    /// The Zenoh session could not be opened or declared on.
    #[error("{0}")]
    Zenoh(String),
    /// The instance's iceoryx2 ports could not be made.
    #[error("{0}")]
    Ports(rtik_shared_types::PortsError),
    /// iceoryx2 or Zenoh failed while the bridge ran.
    #[error("{0}")]
    Transport(String),
}

impl From<rtik_shared_types::PortsError> for BridgeError {
    fn from(e: rtik_shared_types::PortsError) -> Self {
        BridgeError::Ports(e)
    }
}

impl Net {
    /// How the links are secured: mutual TLS from --ca, --cert and --key,
    /// or plain TCP with --insecure; anything else says what to give.
    pub fn security(&self) -> Result<Security, BridgeError> {
        let files = [
            ("--ca", &self.ca),
            ("--cert", &self.cert),
            ("--key", &self.key),
        ];
        if self.insecure {
            if let Some((flag, _)) = files.iter().find(|(_, f)| f.is_some()) {
                return Err(BridgeError::Config(format!(
                    "--insecure with {flag}: plain TCP takes no certificate; give either --insecure or --ca, --cert and --key"
                )));
            }
            return Ok(Security::Insecure);
        }
        let missing: Vec<&str> = files
            .iter()
            .filter(|(_, f)| f.is_none())
            .map(|(flag, _)| *flag)
            .collect();
        if !missing.is_empty() {
            return Err(BridgeError::Config(format!(
                "no {}: a bridge authenticates its peers by mutual TLS: give --ca CA.pem --cert CERT.pem --key KEY.pem (docs/bridge.md, \"Certificates\"), or --insecure for plain TCP on loopback",
                missing.join(", ")
            )));
        }
        for (flag, f) in files {
            let path = f.as_ref().expect("checked above");
            check_pem(flag, path)?;
        }
        Ok(Security::MutualTls {
            ca: self.ca.clone().expect("checked above"),
            cert: self.cert.clone().expect("checked above"),
            key: self.key.clone().expect("checked above"),
        })
    }

    /// The Zenoh configuration these flags ask for, with `access` (Zenoh's
    /// `access_control` section) where the links are mutual TLS.
    pub fn config(&self, access: Option<&serde_json::Value>) -> Result<zenoh::Config, BridgeError> {
        let security = self.security()?;
        let mut c = match &self.zenoh_config {
            Some(p) => zenoh::Config::from_file(p).map_err(|e| {
                BridgeError::Config(format!(
                    "cannot read the Zenoh config `{}`: {e}",
                    p.display()
                ))
            })?,
            None => zenoh::Config::default(),
        };
        if self.mode != "peer" && self.mode != "client" {
            return Err(BridgeError::Config(format!(
                "--mode `{}`: use `peer` or `client`",
                self.mode
            )));
        }
        let scheme = security.scheme();
        let set = |c: &mut zenoh::Config, key: &str, value: String, flag: &str| {
            c.insert_json5(key, &value).map_err(|e| {
                BridgeError::Config(format!(
                    "{flag} {value}: {e}: an endpoint is `{scheme}/HOST:PORT`"
                ))
            })
        };
        set(&mut c, "mode", format!("\"{}\"", self.mode), "--mode")?;
        for (key, list, flag) in [
            ("listen/endpoints", &self.listen, "--listen"),
            ("connect/endpoints", &self.connect, "--connect"),
        ] {
            for e in list {
                check_endpoint(flag, e, &security, self.insecure_network)?;
            }
            // No listener unless asked: Zenoh's own default listens on
            // every interface.
            if !list.is_empty() || key == "listen/endpoints" {
                set(&mut c, key, json_strings(list), flag)?;
            }
        }
        let scout = if self.scout { "true" } else { "false" };
        set(
            &mut c,
            "scouting/multicast/enabled",
            scout.into(),
            "--scout",
        )?;
        set(&mut c, "scouting/gossip/enabled", scout.into(), "--scout")?;
        // Only this scheme's links, in and out.
        set(
            &mut c,
            "transport/link/protocols",
            json_strings(&[scheme.to_string()]),
            "--insecure",
        )?;
        if let Security::MutualTls { ca, cert, key } = &security {
            let path = |p: &PathBuf| format!("{:?}", p.display().to_string());
            let tls = "transport/link/tls";
            for (k, v) in [
                ("root_ca_certificate", path(ca)),
                ("listen_certificate", path(cert)),
                ("listen_private_key", path(key)),
                ("connect_certificate", path(cert)),
                ("connect_private_key", path(key)),
            ] {
                set(&mut c, &format!("{tls}/{k}"), v, "--ca/--cert/--key")?;
            }
            set(&mut c, &format!("{tls}/enable_mtls"), "true".into(), "--ca")?;
            set(
                &mut c,
                &format!("{tls}/verify_name_on_connect"),
                "true".into(),
                "--connect",
            )?;
            if let Some(a) = access {
                set(&mut c, "access_control", a.to_string(), "the access list")?;
                // The admin space, read by this bridge's own session for what
                // its access list refused (crate::peers): no rule lets a peer
                // ask it, so the default deny keeps it to this process.
                set(
                    &mut c,
                    "adminspace",
                    r#"{"enabled": true, "permissions": {"read": true, "write": false}}"#.into(),
                    "the admin space",
                )?;
            }
        }
        Ok(c)
    }

    /// What the start banner says of the links: every endpoint listened on
    /// and connected to, scouting, and how the links are secured.
    pub fn describe(&self) -> String {
        let list = |l: &[String]| {
            if l.is_empty() {
                "none".to_string()
            } else {
                l.join(", ")
            }
        };
        let security = match self.security() {
            Ok(Security::MutualTls { ca, cert, .. }) => format!(
                "mutual TLS (certificate `{}`, peers signed by `{}`)",
                cert.display(),
                ca.display()
            ),
            Ok(Security::Insecure) => {
                "INSECURE plain TCP (no authentication, no encryption)".to_string()
            }
            Err(_) => "not valid".to_string(),
        };
        format!(
            "listens on: {}; connects to: {}; scouting: {}; links: {security}",
            list(&self.listen),
            list(&self.connect),
            if self.scout {
                "multicast and gossip"
            } else {
                "off"
            }
        )
    }

    /// The warning an `--insecure` bridge prints as it starts.
    pub fn warning(&self) -> Option<String> {
        self.insecure.then(|| {
            format!(
                "warning: --insecure: plain TCP with no authentication and no encryption: anyone who can reach {} can send targets to the arm and forge what its clients see; use --ca, --cert and --key",
                if self.insecure_network {
                    "these endpoints"
                } else {
                    "this host's loopback"
                }
            )
        })
    }

    /// Opens the session.
    pub fn open(&self, access: Option<&serde_json::Value>) -> Result<zenoh::Session, BridgeError> {
        let c = self.config(access)?;
        zenoh::open(c).wait().map_err(|e| {
            BridgeError::Zenoh(format!(
                "cannot open a Zenoh session ({e}): check --listen (a port another process holds?), the certificates and --zenoh-config"
            ))
        })
    }
}

/// A JSON list of strings.
fn json_strings(l: &[String]) -> String {
    format!(
        "[{}]",
        l.iter()
            .map(|e| format!("{e:?}"))
            .collect::<Vec<_>>()
            .join(",")
    )
}

/// A PEM file that can be read.
fn check_pem(flag: &str, path: &std::path::Path) -> Result<(), BridgeError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        BridgeError::Config(format!("{flag} `{}`: cannot read it: {e}", path.display()))
    })?;
    if !text.contains("-----BEGIN ") {
        return Err(BridgeError::Config(format!(
            "{flag} `{}`: not a PEM file (no `-----BEGIN` line): give the PEM text of the {}",
            path.display(),
            if flag == "--key" {
                "private key"
            } else {
                "certificate"
            }
        )));
    }
    Ok(())
}

/// An endpoint this build can use: `tls/HOST:PORT` (or `tcp/` with
/// `--insecure`, on loopback unless `--insecure-network`).
fn check_endpoint(
    flag: &str,
    e: &str,
    security: &Security,
    insecure_network: bool,
) -> Result<(), BridgeError> {
    let scheme = security.scheme();
    let host = e
        .strip_prefix(scheme)
        .and_then(|r| r.strip_prefix('/'))
        .and_then(|a| a.rsplit_once(':'))
        .filter(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok())
        .map(|(host, _)| host);
    let Some(host) = host else {
        let hint = match security {
            Security::MutualTls { .. } if e.starts_with("tcp/") => ": plain TCP needs --insecure",
            Security::Insecure if e.starts_with("tls/") => {
                ": TLS needs --ca, --cert and --key, not --insecure"
            }
            _ => "",
        };
        return Err(BridgeError::Config(format!(
            "{flag} `{e}`: an endpoint is `{scheme}/HOST:PORT`, e.g. `{scheme}/127.0.0.1:7447`{hint}"
        )));
    };
    if *security == Security::Insecure && !insecure_network && !is_loopback(host) {
        return Err(BridgeError::Config(format!(
            "{flag} `{e}`: plain TCP (--insecure) beyond loopback lets anyone on that network drive the arm: use mutual TLS (--ca, --cert, --key), or add --insecure-network if you mean it"
        )));
    }
    Ok(())
}

/// `localhost`, `127.x.x.x` or `[::1]`.
fn is_loopback(host: &str) -> bool {
    let bare = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost"
        || bare
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// Checks a key prefix: Zenoh key chunks, no wildcards, no trailing `/`.
pub fn check_prefix(prefix: &str) -> Result<(), BridgeError> {
    let bad = |why: &str| {
        Err(BridgeError::Config(format!(
            "--prefix `{prefix}`: {why}: use chunks of letters, digits, `-` and `_` separated by `/`, e.g. `rtik/arm1`"
        )))
    };
    if prefix.contains(['*', '$', '?', '#']) {
        return bad("no wildcards");
    }
    if prefix.is_empty()
        || prefix.starts_with('/')
        || prefix.ends_with('/')
        || prefix.contains("//")
    {
        return bad("no empty chunk");
    }
    zenoh::key_expr::KeyExpr::try_from(format!("{prefix}/target"))
        .map(|_| ())
        .or_else(|e| bad(&e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A folder of its own per test.
    struct Dir(PathBuf);

    impl Dir {
        fn path(&self) -> &std::path::Path {
            &self.0
        }
    }

    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn pem_files() -> (Dir, Net) {
        use std::sync::atomic::{AtomicU32, Ordering};
        static N: AtomicU32 = AtomicU32::new(0);
        let dir = Dir(std::env::temp_dir().join(format!(
            "rtik-bridge-net-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        )));
        std::fs::create_dir_all(dir.path()).unwrap();
        let mut n = Net {
            mode: "peer".into(),
            ..Net::default()
        };
        for (name, slot) in [
            ("ca", &mut n.ca),
            ("cert", &mut n.cert),
            ("key", &mut n.key),
        ] {
            let p = dir.path().join(format!("{name}.pem"));
            std::fs::write(&p, "-----BEGIN X-----\nAA==\n-----END X-----\n").unwrap();
            *slot = Some(p);
        }
        (dir, n)
    }

    #[test]
    fn endpoints_are_tls_or_with_insecure_tcp_on_loopback() {
        let tls = Security::MutualTls {
            ca: "c".into(),
            cert: "c".into(),
            key: "k".into(),
        };
        assert!(check_endpoint("--listen", "tls/127.0.0.1:7447", &tls, false).is_ok());
        assert!(check_endpoint("--listen", "tls/0.0.0.0:7447", &tls, false).is_ok());
        assert!(check_endpoint("--listen", "tls/[::1]:7447", &tls, false).is_ok());
        let e = check_endpoint("--connect", "tcp/127.0.0.1:7447", &tls, false).unwrap_err();
        assert!(e.to_string().contains("plain TCP needs --insecure"), "{e}");
        for bad in [
            "127.0.0.1:7447",
            "udp/1.2.3.4:7447",
            "tls/host",
            "tls/:1",
            "tls/h:99999",
        ] {
            let e = check_endpoint("--connect", bad, &tls, false)
                .unwrap_err()
                .to_string();
            assert!(e.contains(bad) && e.contains("tls/HOST:PORT"), "{e}");
        }
        let plain = Security::Insecure;
        for ok in ["tcp/127.0.0.1:1", "tcp/[::1]:1", "tcp/localhost:1"] {
            assert!(
                check_endpoint("--listen", ok, &plain, false).is_ok(),
                "{ok}"
            );
        }
        for far in [
            "tcp/0.0.0.0:7447",
            "tcp/192.168.1.2:7447",
            "tcp/robot.lan:1",
        ] {
            let e = check_endpoint("--listen", far, &plain, false)
                .unwrap_err()
                .to_string();
            assert!(e.contains("--insecure-network") && e.contains(far), "{e}");
            assert!(check_endpoint("--listen", far, &plain, true).is_ok());
        }
    }

    #[test]
    fn without_certificates_or_insecure_a_bridge_does_not_start() {
        let e = Net::default().security().unwrap_err().to_string();
        assert!(
            e.contains("no --ca, --cert, --key") && e.contains("--insecure"),
            "{e}"
        );
        let (_dir, mut n) = pem_files();
        assert!(matches!(n.security(), Ok(Security::MutualTls { .. })));
        n.insecure = true;
        let e = n.security().unwrap_err().to_string();
        assert!(e.contains("--insecure with --ca"), "{e}");
        let (dir, mut n) = pem_files();
        let not_pem = dir.path().join("key.txt");
        std::fs::write(&not_pem, "hello").unwrap();
        n.key = Some(not_pem);
        let e = n.security().unwrap_err().to_string();
        assert!(
            e.contains("not a PEM file") && e.contains("private key"),
            "{e}"
        );
        n.key = Some(dir.path().join("absent.pem"));
        assert!(n
            .security()
            .unwrap_err()
            .to_string()
            .contains("cannot read it"));
    }

    #[test]
    fn a_prefix_is_plain_key_chunks() {
        assert!(check_prefix("rtik/arm1").is_ok());
        for bad in ["", "/a", "a/", "a//b", "rtik/*", "rtik/**", "a$*b"] {
            assert!(check_prefix(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn flags_make_a_config_that_listens_only_where_asked_and_bad_ones_say_why() {
        let (_dir, mut n) = pem_files();
        n.connect = vec!["tls/127.0.0.1:17448".into()];
        let c = n.config(None).unwrap();
        let json = |k: &str| c.get_json(k).unwrap();
        assert!(
            !json("listen/endpoints").contains("tcp/")
                && !json("listen/endpoints").contains("tls/"),
            "{}",
            json("listen/endpoints")
        );
        assert!(json("connect/endpoints").contains("17448"));
        assert_eq!(json("scouting/multicast/enabled"), "false");
        assert_eq!(json("scouting/gossip/enabled"), "false");
        assert_eq!(json("transport/link/protocols"), "[\"tls\"]");
        assert_eq!(json("transport/link/tls/enable_mtls"), "true");
        assert!(json("transport/link/tls/root_ca_certificate").contains("ca.pem"));
        n.listen = vec!["tls/127.0.0.1:17447".into()];
        n.scout = true;
        let c = n.config(None).unwrap();
        assert!(c.get_json("listen/endpoints").unwrap().contains("17447"));
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "true");
        let d = n.describe();
        assert!(
            d.contains("listens on: tls/127.0.0.1:17447") && d.contains("mutual TLS"),
            "{d}"
        );
        let e = Net {
            mode: "router".into(),
            insecure: true,
            ..Net::default()
        }
        .config(None)
        .unwrap_err();
        assert!(e.to_string().contains("`peer` or `client`"));
        let e = Net {
            mode: "peer".into(),
            insecure: true,
            zenoh_config: Some("/nonexistent/z.json5".into()),
            ..Net::default()
        }
        .config(None)
        .unwrap_err();
        assert!(e.to_string().contains("/nonexistent/z.json5"));
        let plain = Net {
            mode: "peer".into(),
            insecure: true,
            ..Net::default()
        };
        assert_eq!(
            plain
                .config(None)
                .unwrap()
                .get_json("transport/link/protocols")
                .unwrap(),
            "[\"tcp\"]"
        );
        assert!(plain.warning().unwrap().contains("anyone who can reach"));
        assert!(plain.describe().contains("INSECURE"));
    }
}
