//! What may cross the bridge: a payload of its type's size and of this
//! build's layout version. Anything else is refused, counted and named in
//! a message; the bridge goes on.

use rtik_shared_types::{
    JointCommand, JointState, ModelInfo, Status, Target, WireBytes, LAYOUT_VERSION,
};

/// A payload that says its layout version.
pub trait Versioned: WireBytes {
    /// Its `layout_version` field.
    fn layout_version(&self) -> u32;
}

macro_rules! versioned {
    ($($t:ty),+) => {$(
        impl Versioned for $t {
            fn layout_version(&self) -> u32 {
                self.layout_version
            }
        }
    )+};
}
versioned!(Target, JointCommand, Status, ModelInfo, JointState);

/// Why a payload was not forwarded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refused {
    /// Not the size of the type the key carries.
    #[error("refused a {got}-byte payload on `{from}`: an {type_name} of layout {LAYOUT_VERSION} is {want} bytes; the sender is not rtik or another version of it: use the same rtik version on both sides")]
    Length {
        /// Where it came from (a Zenoh key or an iceoryx2 service).
        from: String,
        /// The type expected there.
        type_name: &'static str,
        /// Its size.
        want: usize,
        /// The payload's size.
        got: usize,
    },
    /// The right size, another layout version.
    #[error("refused an {type_name} of layout {theirs} on `{from}`: this bridge speaks layout {LAYOUT_VERSION}: use the same rtik version on both sides")]
    Layout {
        /// Where it came from.
        from: String,
        /// The type.
        type_name: &'static str,
        /// The payload's `layout_version`.
        theirs: u32,
    },
    /// A sample with no bridge's stamp where only a bridge may put.
    #[error("refused a sample on `{from}` with no bridge's stamp: it was not put by an rtik bridge (a Zenoh program of its own, or another rtik version); only the serving bridge feeds a mirror")]
    Unstamped {
        /// Where it came from.
        from: String,
    },
    /// A sample this bridge put itself, come back.
    #[error("dropped a sample on `{from}` that this bridge put itself: it came back round (a relay or a loop in the Zenoh network); find what forwards `{from}` and stop it")]
    Echo {
        /// Where it came from.
        from: String,
    },
    /// A sample stamped by a peer that is not the one trusted.
    #[error("refused a sample on `{from}` from {peer}: this mirror takes the arm only from serving bridge `{trusted}`, on a link of its own; connect the mirror to it directly")]
    Stranger {
        /// Where it came from.
        from: String,
        /// Who stamped it, as far as this bridge knows.
        peer: String,
        /// The identity trusted.
        trusted: String,
    },
}

impl Refused {
    /// Where it came from, and which check refused it.
    pub fn kind(&self) -> (&str, u8) {
        match self {
            Refused::Length { from, .. } => (from, 0),
            Refused::Layout { from, .. } => (from, 1),
            Refused::Unstamped { from } => (from, 2),
            Refused::Echo { from } => (from, 3),
            Refused::Stranger { from, .. } => (from, 4),
        }
    }
}

/// The payload in `bytes`, if it is a `T` of this layout version.
pub fn decode<T: Versioned>(from: &str, bytes: &[u8]) -> Result<T, Refused> {
    let Some(p) = T::from_bytes(bytes) else {
        return Err(Refused::Length {
            from: from.to_string(),
            type_name: T::TYPE_NAME,
            want: size_of::<T>(),
            got: bytes.len(),
        });
    };
    if p.layout_version() != LAYOUT_VERSION {
        return Err(Refused::Layout {
            from: from.to_string(),
            type_name: T::TYPE_NAME,
            theirs: p.layout_version(),
        });
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_payload_of_this_layout_passes_unchanged() {
        let mut t = Target::position(9, 1234, [1.0, 2.0, 3.0]);
        t.client_id = 77;
        assert_eq!(decode::<Target>("k", t.as_bytes()), Ok(t));
        let c = JointCommand {
            tick: 5,
            ..JointCommand::default()
        };
        assert_eq!(decode::<JointCommand>("k", c.as_bytes()), Ok(c));
    }

    #[test]
    fn a_wrong_size_is_refused_with_both_sizes() {
        let t = Target::position(1, 0, [0.0; 3]);
        let e = decode::<Target>("rtik/a/target", &t.as_bytes()[..100]).unwrap_err();
        assert_eq!(
            e,
            Refused::Length {
                from: "rtik/a/target".into(),
                type_name: "rtik::Target",
                want: size_of::<Target>(),
                got: 100,
            }
        );
        let m = e.to_string();
        assert!(m.contains("100-byte") && m.contains(&size_of::<Target>().to_string()));
        assert!(m.contains("same rtik version"), "{m}");
        assert!(decode::<Status>("k", &[]).is_err());
    }

    #[test]
    fn another_layout_version_is_refused() {
        let mut t = Target::position(1, 0, [0.0; 3]);
        t.layout_version = LAYOUT_VERSION + 1;
        let e = decode::<Target>("rtik/a/target", t.as_bytes()).unwrap_err();
        assert!(matches!(e, Refused::Layout { theirs, .. } if theirs == LAYOUT_VERSION + 1));
        assert!(e
            .to_string()
            .contains(&format!("layout {}", LAYOUT_VERSION + 1)));
    }
}
