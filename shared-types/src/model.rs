//! The model announcement: [`ModelInfo`] on `<instance>/model`, and the
//! joint kinds it names.

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::*;

use crate::{text, UnknownValue, JOINT_NAME_LEN, LAYOUT_VERSION, MAX_JOINTS, MODEL_NAME_LEN};

/// A joint's kind in [`ModelInfo::kinds`].
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKindWire {
    /// Rotation about the axis, radians.
    Revolute = 0,
    /// Translation along the axis, length units.
    Prismatic = 1,
}

impl TryFrom<u32> for JointKindWire {
    type Error = UnknownValue;
    fn try_from(v: u32) -> Result<JointKindWire, UnknownValue> {
        match v {
            0 => Ok(JointKindWire::Revolute),
            1 => Ok(JointKindWire::Prismatic),
            _ => Err(UnknownValue {
                field: "kinds",
                value: v,
            }),
        }
    }
}

/// The controller's model, published once at start on `<instance>/model`
/// (history 1: a client that connects later receives it at once). It holds
/// the whole chain in the controller's canonical form, so a client can
/// rebuild the model (FK, limits, reach) and check it by its hash.
///
/// Frames are 12 numbers: the rotation matrix row by row, then the
/// translation. A joint's transform is `origin`, then its motion (about or
/// along `axes`, by `q + offsets`); the tip is `base`, the joints in order,
/// then `tool`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("rtik::ModelInfo")
)]
pub struct ModelInfo {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// Joints used in every per-joint array.
    pub joint_count: u32,
    /// The model's name, UTF-8, NUL-padded.
    pub name: [u8; MODEL_NAME_LEN],
    /// FNV-1a (64 bit) over every other field after `hash`, as little-endian
    /// bytes: equal models have equal hashes.
    pub hash: u64,
    /// Upper bound on the distance from the base origin to the tip.
    pub reach: f64,
    /// The base frame.
    pub base: [f64; 12],
    /// The tool frame after the last joint.
    pub tool: [f64; 12],
    /// Joint names, UTF-8, NUL-padded.
    pub joint_names: [[u8; JOINT_NAME_LEN]; MAX_JOINTS],
    /// [`JointKindWire`] values.
    pub kinds: [u32; MAX_JOINTS],
    /// Each joint's fixed transform before its motion.
    pub origins: [[f64; 12]; MAX_JOINTS],
    /// Each joint's unit axis in its own frame.
    pub axes: [[f64; 3]; MAX_JOINTS],
    /// Added to the joint variable before the motion.
    pub offsets: [f64; MAX_JOINTS],
    /// Lower position limits, radians or length units.
    pub lower: [f64; MAX_JOINTS],
    /// Upper position limits.
    pub upper: [f64; MAX_JOINTS],
    /// Velocity limits per second; infinity where the model gives none.
    pub max_velocity: [f64; MAX_JOINTS],
    /// The "ready" start posture.
    pub ready: [f64; MAX_JOINTS],
    /// Acceleration limits per second squared; infinity where the model
    /// gives none.
    pub max_acceleration: [f64; MAX_JOINTS],
    /// Jerk limits per second cubed; infinity where the model gives none.
    pub max_jerk: [f64; MAX_JOINTS],
    /// The limits every command keeps (the model's, the controller's
    /// defaults where it has none, times its `velocity_scale`): velocity...
    pub command_max_velocity: [f64; MAX_JOINTS],
    /// ...acceleration (kept only when `jerk_limited` is 1)...
    pub command_max_acceleration: [f64; MAX_JOINTS],
    /// ...and jerk (likewise).
    pub command_max_jerk: [f64; MAX_JOINTS],
    /// 1: every command keeps the acceleration and jerk limits too; 0: the
    /// velocity limits only.
    pub jerk_limited: u32,
    /// Zero.
    pub reserved: u32,
}

impl Default for ModelInfo {
    fn default() -> Self {
        ModelInfo {
            layout_version: LAYOUT_VERSION,
            joint_count: 0,
            name: [0; MODEL_NAME_LEN],
            hash: 0,
            reach: 0.0,
            base: [0.0; 12],
            tool: [0.0; 12],
            joint_names: [[0; JOINT_NAME_LEN]; MAX_JOINTS],
            kinds: [0; MAX_JOINTS],
            origins: [[0.0; 12]; MAX_JOINTS],
            axes: [[0.0; 3]; MAX_JOINTS],
            offsets: [0.0; MAX_JOINTS],
            lower: [0.0; MAX_JOINTS],
            upper: [0.0; MAX_JOINTS],
            max_velocity: [0.0; MAX_JOINTS],
            ready: [0.0; MAX_JOINTS],
            max_acceleration: [0.0; MAX_JOINTS],
            max_jerk: [0.0; MAX_JOINTS],
            command_max_velocity: [0.0; MAX_JOINTS],
            command_max_acceleration: [0.0; MAX_JOINTS],
            command_max_jerk: [0.0; MAX_JOINTS],
            jerk_limited: 0,
            reserved: 0,
        }
    }
}

impl ModelInfo {
    /// The model's name as text.
    pub fn name(&self) -> &str {
        text(&self.name)
    }

    /// Joint `i`'s name as text.
    pub fn joint_name(&self, i: usize) -> &str {
        self.joint_names.get(i).map(|n| text(n)).unwrap_or("")
    }

    /// Sets the limits every command keeps (one value per joint) and
    /// recomputes the hash.
    pub fn set_command_limits(
        &mut self,
        velocity: &[f64],
        acceleration: &[f64],
        jerk: &[f64],
        jerk_limited: bool,
    ) {
        for (i, ((v, a), j)) in velocity
            .iter()
            .zip(acceleration)
            .zip(jerk)
            .enumerate()
            .take(MAX_JOINTS)
        {
            self.command_max_velocity[i] = *v;
            self.command_max_acceleration[i] = *a;
            self.command_max_jerk[i] = *j;
        }
        self.jerk_limited = u32::from(jerk_limited);
        self.hash = self.compute_hash();
    }

    /// The hash of the fields after `hash` (see [`ModelInfo::hash`]).
    pub fn compute_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for b in bytes {
                h ^= *b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        eat(&self.joint_count.to_le_bytes());
        eat(&self.name);
        let floats = |v: &[f64], eat: &mut dyn FnMut(&[u8])| {
            for x in v {
                eat(&x.to_le_bytes());
            }
        };
        floats(&[self.reach], &mut eat);
        floats(&self.base, &mut eat);
        floats(&self.tool, &mut eat);
        for n in &self.joint_names {
            eat(n);
        }
        for k in &self.kinds {
            eat(&k.to_le_bytes());
        }
        for o in &self.origins {
            floats(o, &mut eat);
        }
        for a in &self.axes {
            floats(a, &mut eat);
        }
        for v in [
            &self.offsets,
            &self.lower,
            &self.upper,
            &self.max_velocity,
            &self.ready,
            &self.max_acceleration,
            &self.max_jerk,
            &self.command_max_velocity,
            &self.command_max_acceleration,
            &self.command_max_jerk,
        ] {
            floats(v, &mut eat);
        }
        eat(&self.jerk_limited.to_le_bytes());
        eat(&self.reserved.to_le_bytes());
        h
    }
}
