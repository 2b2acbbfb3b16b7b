//! The Zenoh side: the session's configuration from the command line (or a
//! Zenoh config file), the key prefix, and the bridge's errors.

use std::path::PathBuf;
use std::time::Duration;

use zenoh::Wait;

/// How the bridge joins a Zenoh network.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Net {
    /// A Zenoh configuration file (JSON5); the flags below override it.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// `peer` (talks to peers directly) or `client` (through a router).
    #[arg(long, default_value = "peer")]
    pub mode: String,
    /// An endpoint to listen on, e.g. `tcp/0.0.0.0:7447` (repeatable).
    #[arg(long)]
    pub listen: Vec<String>,
    /// An endpoint to connect to, e.g. `tcp/192.168.1.20:7447` (repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// Find no peers by UDP multicast (use --listen and --connect).
    #[arg(long)]
    pub no_multicast_scouting: bool,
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
    /// The Zenoh configuration these flags ask for.
    pub fn config(&self) -> Result<zenoh::Config, BridgeError> {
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
        let set = |c: &mut zenoh::Config, key: &str, value: String, flag: &str| {
            c.insert_json5(key, &value).map_err(|e| {
                BridgeError::Config(format!(
                    "{flag} {value}: {e}: an endpoint is `tcp/HOST:PORT` (this build has TCP only)"
                ))
            })
        };
        set(&mut c, "mode", format!("\"{}\"", self.mode), "--mode")?;
        for (key, list, flag) in [
            ("listen/endpoints", &self.listen, "--listen"),
            ("connect/endpoints", &self.connect, "--connect"),
        ] {
            if !list.is_empty() {
                for e in list {
                    check_endpoint(flag, e)?;
                }
                let json = format!(
                    "[{}]",
                    list.iter()
                        .map(|e| format!("\"{e}\""))
                        .collect::<Vec<_>>()
                        .join(",")
                );
                set(&mut c, key, json, flag)?;
            }
        }
        if self.no_multicast_scouting {
            set(
                &mut c,
                "scouting/multicast/enabled",
                "false".into(),
                "--no-multicast-scouting",
            )?;
        }
        Ok(c)
    }

    /// Opens the session.
    pub fn open(&self) -> Result<zenoh::Session, BridgeError> {
        let c = self.config()?;
        zenoh::open(c).wait().map_err(|e| {
            BridgeError::Zenoh(format!(
                "cannot open a Zenoh session ({e}): check --listen (a port another process holds?) and --zenoh-config"
            ))
        })
    }
}

/// An endpoint this build can use: `tcp/HOST:PORT`.
fn check_endpoint(flag: &str, e: &str) -> Result<(), BridgeError> {
    let ok = e
        .strip_prefix("tcp/")
        .and_then(|a| a.rsplit_once(':'))
        .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok());
    if ok {
        Ok(())
    } else {
        Err(BridgeError::Config(format!(
            "{flag} `{e}`: an endpoint is `tcp/HOST:PORT`, e.g. `tcp/127.0.0.1:7447` (this build has TCP only)"
        )))
    }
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

    #[test]
    fn endpoints_must_be_tcp_host_port() {
        assert!(check_endpoint("--listen", "tcp/127.0.0.1:7447").is_ok());
        assert!(check_endpoint("--listen", "tcp/[::1]:7447").is_ok());
        for bad in [
            "127.0.0.1:7447",
            "udp/1.2.3.4:7447",
            "tcp/host",
            "tcp/:1",
            "tcp/h:99999",
        ] {
            let e = check_endpoint("--connect", bad).unwrap_err().to_string();
            assert!(e.contains(bad) && e.contains("tcp/HOST:PORT"), "{e}");
        }
    }

    #[test]
    fn a_prefix_is_plain_key_chunks() {
        assert!(check_prefix("rtik/arm1").is_ok());
        for bad in ["", "/a", "a/", "a//b", "rtik/*", "rtik/**", "a$*b"] {
            assert!(check_prefix(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn flags_make_a_config_and_bad_ones_say_why() {
        let n = Net {
            listen: vec!["tcp/127.0.0.1:17447".into()],
            connect: vec!["tcp/127.0.0.1:17448".into()],
            no_multicast_scouting: true,
            mode: "peer".into(),
            ..Net::default()
        };
        let c = n.config().unwrap();
        let s = format!("{c}");
        assert!(s.contains("17447") && s.contains("17448"), "{s}");
        let e = Net {
            mode: "router".into(),
            ..Net::default()
        }
        .config()
        .unwrap_err();
        assert!(e.to_string().contains("`peer` or `client`"));
        let e = Net {
            mode: "peer".into(),
            zenoh_config: Some("/nonexistent/z.json5".into()),
            ..Net::default()
        }
        .config()
        .unwrap_err();
        assert!(e.to_string().contains("/nonexistent/z.json5"));
    }
}
