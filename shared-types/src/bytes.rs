//! The payloads as the bytes on the wire, for recordings (MCAP) and tools:
//! each payload is `#[repr(C)]`, `Copy`, holds no pointer and has no
//! padding (`tests/protocol_doc.rs` checks that every field starts where the
//! one before ends), so its bytes are exactly its fields.

use crate::{JointCommand, JointState, ModelInfo, Status, Target};

/// A payload of the wire contract, viewed as its bytes.
pub trait WireBytes: Copy + Sized + private::Sealed {
    /// The iceoryx2 type name (`rtik::Target`, ...).
    const TYPE_NAME: &'static str;

    /// The payload's bytes (its size, in the host's byte order).
    fn as_bytes(&self) -> &[u8] {
        // SAFETY: Self is one of the sealed repr(C) payloads, all of whose
        // bytes are initialised fields (no padding: see the module docs);
        // the slice borrows self for its lifetime.
        unsafe { std::slice::from_raw_parts(self as *const Self as *const u8, size_of::<Self>()) }
    }

    /// The payload in `bytes`, or `None` when the length is not its size.
    /// Any bit pattern is a valid value of these payloads (integers and
    /// floats only); the receiver still checks `layout_version` and the
    /// values, as for a sample off the wire.
    fn from_bytes(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != size_of::<Self>() {
            return None;
        }
        // SAFETY: the length is the payload's size; read_unaligned copes
        // with any alignment of the buffer; every bit pattern is valid (the
        // fields are integers, floats and arrays of them).
        Some(unsafe { std::ptr::read_unaligned(bytes.as_ptr() as *const Self) })
    }
}

mod private {
    pub trait Sealed {}
    impl Sealed for crate::Target {}
    impl Sealed for crate::JointCommand {}
    impl Sealed for crate::Status {}
    impl Sealed for crate::ModelInfo {}
    impl Sealed for crate::JointState {}
}

impl WireBytes for Target {
    const TYPE_NAME: &'static str = "rtik::Target";
}
impl WireBytes for JointCommand {
    const TYPE_NAME: &'static str = "rtik::JointCommand";
}
impl WireBytes for Status {
    const TYPE_NAME: &'static str = "rtik::Status";
}
impl WireBytes for ModelInfo {
    const TYPE_NAME: &'static str = "rtik::ModelInfo";
}
impl WireBytes for JointState {
    const TYPE_NAME: &'static str = "rtik::JointState";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_payload_goes_to_bytes_and_back_unchanged() {
        let mut t = Target::position(7, 123, [1.0, -2.0, 3.5]);
        t.client_id = 42;
        let b = t.as_bytes().to_vec();
        assert_eq!(b.len(), size_of::<Target>());
        assert_eq!(Target::from_bytes(&b), Some(t));
        assert_eq!(
            Target::from_bytes(&b[1..]),
            None,
            "a wrong length is refused"
        );
        let mut c = JointCommand::default();
        c.q[3] = f64::from_bits(0x7ff8_0000_0000_0001); // a NaN payload, kept bit for bit
        let back = JointCommand::from_bytes(c.as_bytes()).unwrap();
        assert_eq!(back.q[3].to_bits(), c.q[3].to_bits());
    }
}
