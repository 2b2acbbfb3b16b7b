//! Each sample a bridge puts carries its stamp, `rtik-bridge/1 <zid>` (its
//! Zenoh session's id) as the sample's attachment. A bridge drops a sample
//! stamped with its own id (an echo: it came back round), and a mirror
//! takes commands, status and the model only stamped by its serving bridge
//! ([`Trust`]).
//!
//! The stamp is the sender's word, not a proof: who may put at all is the
//! access list's business (mutual TLS identities). The stamp says which of
//! the peers put it, so that the mirror can check that peer's identity on
//! its own link, and it catches a loop that a relay outside rtik closes.

use std::time::{Duration, Instant};

use zenoh::Session;

use crate::payload::Refused;
use crate::peers::{Peer, Watcher};

/// What a stamp begins with.
pub const PREFIX: &str = "rtik-bridge/1 ";

/// The stamp of the bridge whose session id is `zid`.
pub fn of(zid: &str) -> String {
    format!("{PREFIX}{zid}")
}

/// Who a sample says put it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// A bridge, by its Zenoh id.
    Bridge(String),
    /// This bridge itself.
    Itself,
    /// No stamp (or not one of a bridge).
    Unstamped,
}

/// The origin an attachment says, seen from the bridge `own`.
pub fn origin(attachment: Option<&[u8]>, own: &str) -> Origin {
    let Some(zid) = attachment
        .and_then(|a| std::str::from_utf8(a).ok())
        .and_then(|a| a.strip_prefix(PREFIX))
        .filter(|z| !z.is_empty() && z.len() <= 32 && z.bytes().all(|b| b.is_ascii_hexdigit()))
    else {
        return Origin::Unstamped;
    };
    if zid == own {
        Origin::Itself
    } else {
        Origin::Bridge(zid.to_string())
    }
}

/// How long a mirror waits to learn who a new stamp's peer is.
const IDENTIFY: Duration = Duration::from_millis(200);

/// What a mirror takes the arm from: samples stamped by a peer on one of
/// its links whose certificate is the serving bridge's (with mutual TLS),
/// or by any bridge (with `--insecure`: there are no identities).
#[derive(Debug)]
pub struct Trust {
    own: String,
    serving: Option<String>,
    /// The serving bridge's Zenoh id, once a sample of it was taken.
    trusted: Option<String>,
    /// The last id looked up that was not known, and when.
    asked: Option<(String, Instant)>,
}

impl Trust {
    /// The trust of the bridge `own` in the serving bridge `serving` (its
    /// certificate's common name), or in any bridge.
    pub fn new(own: &str, serving: Option<&str>) -> Self {
        Trust {
            own: own.to_string(),
            serving: serving.map(str::to_string),
            trusted: None,
            asked: None,
        }
    }

    /// Whether a sample on `from` with `attachment` is taken; `log` gets
    /// what the peers' metrics said on the way.
    pub fn check(
        &mut self,
        from: &str,
        attachment: Option<&[u8]>,
        watcher: &mut Watcher,
        session: &Session,
        log: &mut dyn FnMut(&str),
    ) -> Result<(), Refused> {
        let zid = match origin(attachment, &self.own) {
            Origin::Unstamped => return Err(Refused::Unstamped { from: from.into() }),
            Origin::Itself => return Err(Refused::Echo { from: from.into() }),
            Origin::Bridge(zid) => zid,
        };
        let Some(serving) = &self.serving else {
            return Ok(());
        };
        if self.trusted.as_deref() == Some(zid.as_str()) {
            return Ok(());
        }
        // A peer not seen yet (it connected since the last read): read the
        // metrics now, once a second at most for the same one.
        let fresh = self
            .asked
            .as_ref()
            .is_none_or(|(z, at)| z != &zid || at.elapsed() >= Duration::from_secs(1));
        if watcher.watch.peer(&zid).is_none() && fresh {
            self.asked = Some((zid.clone(), Instant::now()));
            for line in watcher.refresh(session, IDENTIFY) {
                log(&line);
            }
        }
        judge(from, &zid, serving, watcher.watch.peer(&zid))?;
        self.trusted = Some(zid);
        Ok(())
    }
}

/// Whether the peer `peer` (as the metrics know it) that stamped `zid` is
/// the serving bridge `serving`.
fn judge(from: &str, zid: &str, serving: &str, peer: Option<&Peer>) -> Result<(), Refused> {
    match peer {
        Some(p) if p.cn == serving => Ok(()),
        Some(p) => Err(Refused::Stranger {
            from: from.into(),
            peer: p.to_string(),
            trusted: serving.into(),
        }),
        None => Err(Refused::Stranger {
            from: from.into(),
            peer: format!("peer {zid} (not on a link of this mirror)"),
            trusted: serving.into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stamp_names_its_bridge_and_anything_else_is_no_stamp() {
        let own = "84e5a041071f218455d6a5ce99475267";
        assert_eq!(
            origin(Some(of("e4f5fb10").as_bytes()), own),
            Origin::Bridge("e4f5fb10".into())
        );
        assert_eq!(origin(Some(of(own).as_bytes()), own), Origin::Itself);
        for other in [
            None,
            Some(&b""[..]),
            Some(b"rtik-bridge/1 "),
            Some(b"rtik-bridge/1 not-hex"),
            Some(b"rtik-bridge/2 e4f5"),
            Some(b"e4f5"),
            Some(&[0xff, 0xfe][..]),
            Some(b"rtik-bridge/1 0123456789abcdef0123456789abcdef0"),
        ] {
            assert_eq!(origin(other, own), Origin::Unstamped, "{other:?}");
        }
    }

    #[test]
    fn only_a_peer_with_the_serving_bridges_certificate_is_trusted() {
        let peer = |cn: &str| Peer {
            zid: "e4f5".into(),
            cn: cn.into(),
            address: "tls/10.0.0.20:7447".into(),
        };
        assert_eq!(
            judge("p/command", "e4f5", "serve-a", Some(&peer("serve-a"))),
            Ok(())
        );
        let e = judge("p/command", "e4f5", "serve-a", Some(&peer("operator"))).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("peer e4f5 (certificate `operator`, at tls/10.0.0.20:7447)")
                && m.contains("only from serving bridge `serve-a`"),
            "{m}"
        );
        let e = judge("p/status", "e4f5", "serve-a", None).unwrap_err();
        assert!(
            e.to_string().contains("not on a link of this mirror"),
            "{e}"
        );
        // The common name is compared whole.
        assert!(judge("p/model", "e4f5", "serve-a", Some(&peer("serve-a2"))).is_err());
        assert!(judge("p/model", "e4f5", "serve-a", Some(&peer(""))).is_err());
    }
}
