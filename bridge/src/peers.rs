//! Who a bridge's links are with, and what its access list refused them.
//!
//! Zenoh drops a message its access list denies before the bridge sees it,
//! but it counts the drop (its `stats`) per transport, with the peer's
//! Zenoh id and its certificate's common name. A bridge reads those counts
//! from its own admin space (`@/<zid>/<mode>/metrics`, which only the
//! bridge's own session may ask: its access list denies the rest) about
//! once a second, and the admin space's sessions (each link's addresses)
//! five times a second, in its loop, and says what changed: each peer as
//! it connects, and each time the access list refused it more.

use std::collections::BTreeMap;
use std::time::Duration;

use zenoh::handlers::{FifoChannel, FifoChannelHandler};
use zenoh::query::Reply;
use zenoh::{Session, Wait};

/// A peer on a link of this bridge.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Peer {
    /// Its Zenoh id.
    pub zid: String,
    /// Its certificate's common name (empty on a plain TCP link).
    pub cn: String,
    /// Its end of the link, as `tls/HOST:PORT`.
    pub address: String,
}

impl std::fmt::Display for Peer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let who = if self.cn.is_empty() {
            "no certificate".to_string()
        } else {
            format!("certificate `{}`", self.cn)
        };
        let at = if self.address.is_empty() {
            "address not known".to_string()
        } else {
            format!("at {}", self.address)
        };
        write!(f, "peer {} ({who}, {at})", self.zid)
    }
}

/// Messages the access list refused one peer, by direction and kind.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Refused {
    /// Coming from the peer, by Zenoh message kind (`put`, `declare`, ...).
    pub incoming: BTreeMap<String, u64>,
    /// Going to the peer, by kind.
    pub outgoing: BTreeMap<String, u64>,
}

impl Refused {
    /// All of them.
    pub fn total(&self) -> u64 {
        self.incoming.values().chain(self.outgoing.values()).sum()
    }
}

/// What one read of the metrics says.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Snapshot {
    /// The peers, by Zenoh id.
    pub peers: BTreeMap<String, Peer>,
    /// What the access list refused each of them (since it connected).
    pub refused: BTreeMap<String, Refused>,
}

/// The samples of Zenoh's metrics text (OpenMetrics) that say who the
/// peers are and what the access list refused them; other lines are
/// passed over.
pub fn parse(text: &str) -> Snapshot {
    let mut s = Snapshot::default();
    for line in text.lines() {
        let Some((name, labels, value)) = sample(line) else {
            continue;
        };
        let label = |k: &str| labels.get(k).cloned().unwrap_or_default();
        let zid = label("remote_zid");
        if zid.is_empty() {
            continue;
        }
        match name {
            "zenoh_rx_per_link_bytes_total" | "zenoh_tx_per_link_bytes_total" => {
                let p = s.peers.entry(zid.clone()).or_default();
                p.zid = zid;
                p.cn = label("remote_cn");
                p.address = label("dst_locator");
            }
            "zenoh_rx_network_message_dropped_payload_per_transport_bytes_count"
            | "zenoh_tx_network_message_dropped_payload_per_transport_bytes_count"
                if label("reason") == "access-control" =>
            {
                let p = s.peers.entry(zid.clone()).or_default();
                if p.zid.is_empty() {
                    p.zid = zid.clone();
                    p.cn = label("remote_cn");
                }
                let r = s.refused.entry(zid).or_default();
                let by_kind = if name.starts_with("zenoh_rx") {
                    &mut r.incoming
                } else {
                    &mut r.outgoing
                };
                // A count is a whole number, written as one.
                *by_kind.entry(label("message")).or_default() += value as u64;
            }
            _ => {}
        }
    }
    s
}

/// Each peer's address, by Zenoh id, from the admin space's own account of
/// its sessions (`@/<zid>/<mode>`: JSON, every link of every transport).
/// Nothing from text of another shape.
pub fn addresses(json: &str) -> BTreeMap<String, String> {
    let Ok(v) = serde_json::from_str::<serde_json::Value>(json) else {
        return BTreeMap::new();
    };
    let mut out = BTreeMap::new();
    for s in v["sessions"].as_array().into_iter().flatten() {
        let (Some(zid), Some(dst)) = (s["peer"].as_str(), s["links"][0]["dst"].as_str()) else {
            continue;
        };
        out.insert(zid.to_string(), dst.to_string());
    }
    out
}

/// `name{k="v",...} value` as its parts; `None` for a comment or a line
/// of another shape.
fn sample(line: &str) -> Option<(&str, BTreeMap<String, String>, f64)> {
    let open = line.find('{')?;
    let name = &line[..open];
    let mut labels = BTreeMap::new();
    let mut rest = &line[open + 1..];
    loop {
        rest = rest.trim_start_matches(',');
        if let Some(after) = rest.strip_prefix('}') {
            let value = after.trim().parse().ok()?;
            return Some((name, labels, value));
        }
        let eq = rest.find("=\"")?;
        let key = rest[..eq].to_string();
        let mut value = String::new();
        let mut chars = rest[eq + 2..].char_indices();
        let end = loop {
            match chars.next()? {
                (_, '\\') => match chars.next()?.1 {
                    'n' => value.push('\n'),
                    c => value.push(c),
                },
                (i, '"') => break eq + 2 + i + 1,
                (_, c) => value.push(c),
            }
        };
        labels.insert(key, value);
        rest = &rest[end..];
    }
}

/// What the bridge knows of its peers, and the lines that say what
/// changed.
#[derive(Debug, Default)]
pub struct PeerWatch {
    peers: BTreeMap<String, Peer>,
    /// Peers whose connection was said.
    said: std::collections::BTreeSet<String>,
    refused: BTreeMap<String, u64>,
    /// Peers whose refusals waited a read for their address.
    held: std::collections::BTreeSet<String>,
    /// Messages the access list refused, all peers, since the start.
    pub refused_total: u64,
}

impl PeerWatch {
    /// Takes a snapshot; a line for each peer that connected since the
    /// last one and for each the access list refused more. With `hold`, a
    /// refusal of a peer whose address is not known yet (Zenoh counts a
    /// link's bytes a moment after its first drops) waits one read.
    pub fn update(&mut self, s: Snapshot, hold: bool) -> Vec<String> {
        let mut lines = Vec::new();
        for (zid, p) in &s.peers {
            // What is known stays known (an address after its link is gone).
            let k = self.peers.entry(zid.clone()).or_default();
            k.zid = zid.clone();
            if !p.cn.is_empty() {
                k.cn = p.cn.clone();
            }
            if !p.address.is_empty() {
                k.address = p.address.clone();
            }
            if self.said.insert(zid.clone()) {
                lines.push(format!("{k} connected"));
            }
        }
        for (zid, r) in &s.refused {
            let now = r.total();
            let before = self.refused.get(zid).copied().unwrap_or(0);
            // A count that went down is a new link of the same peer.
            let more = if now >= before { now - before } else { now };
            if more == 0 {
                continue;
            }
            let placed = self.peers.get(zid).is_some_and(|p| !p.address.is_empty());
            if hold && !placed && self.held.insert(zid.clone()) {
                continue;
            }
            self.refused.insert(zid.clone(), now);
            self.refused_total += more;
            let kinds = |m: &BTreeMap<String, u64>| {
                let l: Vec<String> = m.iter().map(|(k, n)| format!("{k} {n}")).collect();
                if l.is_empty() {
                    "none".to_string()
                } else {
                    l.join(", ")
                }
            };
            let peer = self.peers.get(zid).cloned().unwrap_or_else(|| Peer {
                zid: zid.clone(),
                ..Peer::default()
            });
            lines.push(format!(
                "the access list refused {peer} {more} more message(s) (from it: {}; to it: {}; {} in all from every peer): its identity may not do this; if it should, name it with --allow-drive or --allow-watch (serve) or --serving-bridge (mirror)",
                kinds(&r.incoming),
                kinds(&r.outgoing),
                self.refused_total
            ));
        }
        lines
    }

    /// Takes the peers' addresses ([`addresses`]).
    pub fn place(&mut self, addresses: BTreeMap<String, String>) {
        for (zid, address) in addresses {
            let k = self.peers.entry(zid.clone()).or_default();
            k.zid = zid;
            k.address = address;
        }
    }

    /// The peer with Zenoh id `zid`, if one has been seen.
    pub fn peer(&self, zid: &str) -> Option<&Peer> {
        self.peers.get(zid)
    }
}

/// How often the metrics are read.
const EVERY: Duration = Duration::from_secs(1);

/// How often the sessions are read: a peer that stays this long is placed
/// (its address known), even if it is gone by the next read of the metrics.
const SESSIONS_EVERY: Duration = Duration::from_millis(200);

/// Reads the metrics of `session` about once a second, and its sessions
/// five times as often, without waiting on them (a query sent, its reply
/// taken in a later turn of the loop).
pub struct Watcher {
    /// The metrics, and the sessions (for the peers' addresses).
    selectors: [String; 2],
    every: [Duration; 2],
    pending: [Option<FifoChannelHandler<Reply>>; 2],
    last: [Option<std::time::Instant>; 2],
    /// What is known so far.
    pub watch: PeerWatch,
}

impl Watcher {
    /// The watcher of `session`, a Zenoh `mode` (`peer` or `client`).
    pub fn new(session: &Session, mode: &str) -> Self {
        let root = format!("@/{}/{mode}", session.zid());
        Watcher {
            selectors: [
                format!(
                    "{root}/metrics?compression=false;descriptors=false;per_key=false;disconnected=true"
                ),
                root,
            ],
            every: [EVERY, SESSIONS_EVERY],
            pending: [None, None],
            last: [None, None],
            watch: PeerWatch::default(),
        }
    }

    /// One turn: asks what is due, takes the replies that came; the lines
    /// to log.
    pub fn poll(&mut self, session: &Session) -> Vec<String> {
        let mut lines = Vec::new();
        for i in 0..2 {
            if let Some(q) = &self.pending[i] {
                match q.try_recv() {
                    Ok(Some(reply)) => {
                        if let Ok(sample) = reply.result() {
                            lines.extend(take(&mut self.watch, sample, true));
                        }
                    }
                    Ok(None) => {}
                    Err(_) => self.pending[i] = None,
                }
            }
            if self.pending[i].is_none()
                && self.last[i].is_none_or(|t| t.elapsed() >= self.every[i])
            {
                self.last[i] = Some(std::time::Instant::now());
                self.pending[i] = session
                    .get(self.selectors[i].as_str())
                    .timeout(self.every[i])
                    .with(FifoChannel::new(4))
                    .wait()
                    .ok();
            }
        }
        lines
    }

    /// Reads the metrics now, waiting up to `patience` for them; the lines
    /// to log.
    pub fn refresh(&mut self, session: &Session, patience: Duration) -> Vec<String> {
        self.read_now(session, patience, true)
    }

    /// The last read, as the bridge stops: nothing held back.
    pub fn last_word(&mut self, session: &Session) -> Vec<String> {
        self.read_now(session, Duration::from_millis(500), false)
    }

    fn read_now(&mut self, session: &Session, patience: Duration, hold: bool) -> Vec<String> {
        let mut lines = Vec::new();
        for sel in self.selectors.clone().iter().rev() {
            let Ok(q) = session
                .get(sel.as_str())
                .timeout(patience)
                .with(FifoChannel::new(4))
                .wait()
            else {
                continue;
            };
            if let Ok(Ok(sample)) = q.recv().map(|r| r.into_result()) {
                lines.extend(take(&mut self.watch, &sample, hold));
            }
        }
        lines
    }
}

/// A reply of the admin space, the metrics or the sessions, into `watch`.
fn take(watch: &mut PeerWatch, sample: &zenoh::sample::Sample, hold: bool) -> Vec<String> {
    let text = sample.payload().to_bytes();
    let text = String::from_utf8_lossy(&text);
    if sample.key_expr().as_str().ends_with("/metrics") {
        watch.update(parse(&text), hold)
    } else {
        watch.place(addresses(&text));
        Vec::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lines as Zenoh 1.10's metrics writes them (taken from a run, ids
    /// shortened).
    const METRICS: &str = r#"zenoh_build_info{local_id="84e5",local_whatami="peer",version="v1.10.2"} 1
zenoh_rx_per_link_bytes_total{local_id="84e5",local_whatami="peer",protocol="tls",remote_zid="e4f5",remote_whatami="peer",remote_group="",remote_cn="intruder",src_locator="tls/127.0.0.1:17447",dst_locator="tls/127.0.0.1:60008"} 117
zenoh_tx_network_message_dropped_payload_per_transport_bytes_count{local_id="84e5",local_whatami="peer",priority="control",message="declare",protocol="",reason="access-control",remote_zid="e4f5",remote_whatami="peer",remote_group="",remote_cn="intruder",disconnected="false"} 3
zenoh_rx_network_message_dropped_payload_per_transport_bytes_count{local_id="84e5",local_whatami="peer",priority="control",message="declare",protocol="",reason="access-control",remote_zid="e4f5",remote_whatami="peer",remote_group="",remote_cn="intruder",disconnected="false"} 2
zenoh_rx_network_message_dropped_payload_per_transport_bytes_count{local_id="84e5",local_whatami="peer",priority="data",message="put",protocol="",reason="congestion",remote_zid="e4f5",remote_whatami="peer",remote_group="",remote_cn="intruder",disconnected="false"} 9
zenoh_rx_network_message_dropped_payload_bytes_count{local_id="84e5",local_whatami="peer",priority="control",message="declare",protocol="",reason="access-control"} 2
# EOF
"#;

    /// The metrics without their per-link lines (no address in them).
    fn unplaced() -> String {
        METRICS
            .lines()
            .filter(|l| !l.contains("per_link"))
            .map(|l| format!("{l}\n"))
            .collect()
    }

    #[test]
    fn the_metrics_name_the_peer_and_what_the_access_list_refused_it() {
        let s = parse(METRICS);
        let p = &s.peers["e4f5"];
        assert_eq!(
            (p.cn.as_str(), p.address.as_str()),
            ("intruder", "tls/127.0.0.1:60008")
        );
        let r = &s.refused["e4f5"];
        assert_eq!(r.incoming.get("declare"), Some(&2));
        assert_eq!(r.outgoing.get("declare"), Some(&3));
        // Drops for other reasons (congestion) are not the access list's.
        assert_eq!(r.total(), 5);
        assert_eq!(s.peers.len(), 1, "lines without a peer are not peers");
    }

    #[test]
    fn the_sessions_place_each_peer_and_a_refusal_then_says_where() {
        // As Zenoh 1.10 writes `@/<zid>/peer` (trimmed).
        let json = r#"{"locators":["tls/127.0.0.1:17447"],"sessions":[{"links":[{"dst":"tls/127.0.0.1:48710","src":"tls/127.0.0.1:17447"}],"peer":"e4f5","whatami":"peer"}],"zid":"84e5"}"#;
        assert_eq!(
            addresses(json),
            BTreeMap::from([("e4f5".to_string(), "tls/127.0.0.1:48710".to_string())])
        );
        assert!(addresses("not json").is_empty() && addresses("{}").is_empty());
        let unplaced = unplaced();
        let mut w = PeerWatch::default();
        w.place(addresses(json));
        let lines = w.update(parse(&unplaced), true);
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert!(lines[0].contains("(certificate `intruder`, at tls/127.0.0.1:48710) connected"));
        assert!(
            lines[1].contains("at tls/127.0.0.1:48710) 5 more"),
            "{}",
            lines[1]
        );
    }

    #[test]
    fn label_values_with_escapes_and_odd_lines_parse_or_are_passed_over() {
        let (name, labels, v) = sample(r#"m{remote_cn="a \"b\"\\c",remote_zid="z"} 4"#).unwrap();
        assert_eq!((name, v), ("m", 4.0));
        assert_eq!(labels["remote_cn"], r#"a "b"\c"#);
        for odd in ["# EOF", "", "m{a=\"x\" 4", "m{a=\"x\"} four", "m{a} 1"] {
            assert!(sample(odd).is_none(), "{odd:?}");
        }
        assert_eq!(parse("garbage\n{}{}\n"), Snapshot::default());
    }

    #[test]
    fn each_peer_is_said_once_and_each_new_refusal_with_who_and_where() {
        let mut w = PeerWatch::default();
        let lines = w.update(parse(METRICS), true);
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert!(lines[0]
            .contains("peer e4f5 (certificate `intruder`, at tls/127.0.0.1:60008) connected"));
        assert!(
            lines[1].contains("refused peer e4f5 (certificate `intruder`, at tls/127.0.0.1:60008) 5 more message(s) (from it: declare 2; to it: declare 3; 5 in all"),
            "{}",
            lines[1]
        );
        assert_eq!(
            w.update(parse(METRICS), true),
            Vec::<String>::new(),
            "nothing new"
        );
        let more = METRICS.replace("} 3\n", "} 7\n");
        let lines = w.update(parse(&more), true);
        assert_eq!(lines.len(), 1);
        assert!(lines[0].contains("4 more message(s)") && lines[0].contains("9 in all"));
        assert_eq!(w.refused_total, 9);
        assert_eq!(w.peer("e4f5").unwrap().cn, "intruder");
    }

    #[test]
    fn a_refusal_waits_one_read_for_its_peers_address_and_no_more() {
        let unplaced = unplaced();
        let mut w = PeerWatch::default();
        let lines = w.update(parse(&unplaced), true);
        assert_eq!(lines.len(), 1, "only the peer: {lines:?}");
        assert!(lines[0].contains("address not known) connected"));
        assert_eq!(w.refused_total, 0);
        // The next read has the address: the refusal says it.
        let lines = w.update(parse(METRICS), true);
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert!(
            lines[0].contains("at tls/127.0.0.1:60008) 5 more"),
            "{}",
            lines[0]
        );
        // A peer whose address never comes is told without it, a read
        // later; and the last word holds nothing back.
        let mut w = PeerWatch::default();
        assert_eq!(w.update(parse(&unplaced), true).len(), 1);
        let lines = w.update(parse(&unplaced), true);
        assert!(lines[0].contains("address not known) 5 more"), "{lines:?}");
        let mut w = PeerWatch::default();
        let lines = w.update(parse(&unplaced), false);
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert_eq!(w.refused_total, 5);
    }
}
