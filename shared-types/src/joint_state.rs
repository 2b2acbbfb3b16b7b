//! The measured joint state a robot driver publishes on
//! `<instance>/joint_state` (the controller subscribes; issue 12 brings it
//! into the loop).

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::*;

use crate::{LAYOUT_VERSION, MAX_JOINTS};

/// [`JointState::valid`] bit: `position` holds measured positions.
pub const STATE_POSITION: u32 = 1;
/// [`JointState::valid`] bit: `velocity` holds measured velocities.
pub const STATE_VELOCITY: u32 = 2;
/// [`JointState::valid`] bit: `effort` holds measured efforts.
pub const STATE_EFFORT: u32 = 4;

/// One sample of the arm's measured joint state, from its driver.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("rtik::JointState")
)]
pub struct JointState {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// Joints used in `position`, `velocity` and `effort`.
    pub joint_count: u32,
    /// The driver's sample number, from 1, one more per sample.
    pub sequence: u64,
    /// When the driver measured the sample, `CLOCK_MONOTONIC` ns.
    pub stamp_ns: u64,
    /// Which fields hold measurements: [`STATE_POSITION`],
    /// [`STATE_VELOCITY`], [`STATE_EFFORT`] ORed.
    pub valid: u32,
    /// Zero; keeps `position` 8-byte aligned.
    pub reserved: u32,
    /// Joint positions, rad (length units for prismatic joints).
    pub position: [f64; MAX_JOINTS],
    /// Joint velocities per second.
    pub velocity: [f64; MAX_JOINTS],
    /// Joint efforts: N m (N for prismatic joints).
    pub effort: [f64; MAX_JOINTS],
}

impl Default for JointState {
    fn default() -> Self {
        JointState {
            layout_version: LAYOUT_VERSION,
            joint_count: 0,
            sequence: 0,
            stamp_ns: 0,
            valid: 0,
            reserved: 0,
            position: [0.0; MAX_JOINTS],
            velocity: [0.0; MAX_JOINTS],
            effort: [0.0; MAX_JOINTS],
        }
    }
}
