//! The robot model: a serial chain of revolute and prismatic joints with
//! limits and a tool transform.
//!
//! Every way of writing a chain (Craig's modified DH, standard DH, or an
//! elementary-transform chain) is turned into one canonical form at build
//! time: for each joint a fixed `origin` transform followed by the joint's
//! motion about (or along) a local `axis`, then a fixed `tool` transform.
//!
//! ```
//! use rtik_kinematics::{Model, JointVector};
//! use rtik_kinematics::rng::SplitMix64;
//! let arm = Model::seed_arm();
//! let tip = arm.tip_position(&JointVector::zeros());
//! assert!((tip.z - 56.0).abs() < 1e-12);
//! let q = arm.random_configuration(&mut SplitMix64::new(1));
//! assert!(arm.within_limits(&q));
//! ```
//!
//! Where things are: `joint.rs` (kinds, axes, one joint), `dh.rs` (DH
//! tables), `builder.rs` (assembly and its checks), `seed_arm.rs` (the
//! built-in arm), `error.rs`; FK and Jacobians are in [`crate::fk`], model
//! files in [`crate::model_file`].

mod builder;
mod dh;
mod error;
mod joint;
mod seed_arm;

use nalgebra::{SVector, Vector3};

use crate::collision::{Collision, LinkShape};
use crate::frame::Frame;
use crate::rng::SplitMix64;

pub use builder::{ModelBuilder, MAX_REACH};
pub use dh::{DhJoint, DhRow};
pub use error::ModelError;
pub(crate) use joint::Origin;
pub use joint::{Axis, Joint, JointKind, JointSpec};

/// The largest number of joints a model may have (the wire contract's):
/// every per-joint array is this long, so kinematics never touches the heap.
pub use rtik_shared_types::MAX_JOINTS;

/// The joint limits a model may give, and the controller keeps, per second
/// (velocity), second squared and cubed, in radians or length units:
/// `(least, most)`. Outside them the trajectory generator's rounding is no
/// longer small beside the limit (a jerk of 1e-12 was exceeded 2e13 times),
/// so a model or configuration asking for more is refused.
pub const LIMIT_RANGE_VELOCITY: (f64, f64) = (1e-3, 1e3);
pub const LIMIT_RANGE_ACCELERATION: (f64, f64) = (1e-2, 1e5);
pub const LIMIT_RANGE_JERK: (f64, f64) = (1.0, 3e4);

/// Joint positions (radians or length units), first `n` entries used, the
/// rest zero.
pub type JointVector = SVector<f64, MAX_JOINTS>;

/// A serial chain. Build one with [`Model::seed_arm`], [`ModelBuilder`], or
/// [`Model::from_toml_file`](crate::Model::from_toml_file).
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    pub(crate) joints: Vec<Joint>,
    pub(crate) base: Origin,
    pub(crate) tool: Frame,
    /// Upper bound on the distance from the base origin to the tip.
    pub(crate) reach: f64,
    pub(crate) lower: JointVector,
    pub(crate) upper: JointVector,
    pub(crate) max_velocity: JointVector,
    pub(crate) max_acceleration: JointVector,
    pub(crate) max_jerk: JointVector,
    pub(crate) ready: JointVector,
    /// Its collision shapes (empty: not known, nothing checked).
    pub(crate) collision: Collision,
}

impl Model {
    /// All joints at zero, clamped into the limits.
    pub fn home(&self) -> JointVector {
        let mut q = JointVector::zeros();
        self.clamp(&mut q);
        q
    }

    /// The model's ready posture (home unless the model names one).
    pub fn ready(&self) -> JointVector {
        self.ready
    }

    /// Its collision geometry; empty when the model has none.
    pub fn collision(&self) -> &Collision {
        &self.collision
    }

    /// Gives the model its collision geometry, checked against its chain.
    pub fn with_collision(
        mut self,
        shapes: Vec<LinkShape>,
        allowed: Vec<[String; 2]>,
    ) -> Result<Model, ModelError> {
        self.collision = Collision::new(self.dof(), shapes, allowed)?;
        Ok(self)
    }

    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    pub fn tool(&self) -> Frame {
        self.tool
    }

    pub fn base(&self) -> Frame {
        self.base.frame()
    }

    pub fn lower_limits(&self) -> &JointVector {
        &self.lower
    }

    pub fn upper_limits(&self) -> &JointVector {
        &self.upper
    }

    /// Per-joint velocity limits; infinite where the model gives none.
    pub fn velocity_limits(&self) -> &JointVector {
        &self.max_velocity
    }

    /// Per-joint acceleration limits, per second squared; infinite where the
    /// model gives none.
    pub fn acceleration_limits(&self) -> &JointVector {
        &self.max_acceleration
    }

    /// Per-joint jerk limits, per second cubed; infinite where the model
    /// gives none.
    pub fn jerk_limits(&self) -> &JointVector {
        &self.max_jerk
    }

    /// An upper bound on how far the tip can be from the base origin.
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// The length one radian of tip rotation counts as when a pose error
    /// mixes the two: half the reach bound (at least 1e-9), so the solver
    /// behaves alike on an arm described in metres and one in the paper's
    /// units.
    pub fn length_scale(&self) -> f64 {
        (0.5 * self.reach).max(1e-9)
    }

    /// `p` if it lies within the reach bound of the base origin, else its
    /// projection on the reach sphere; and whether it was projected (then
    /// `p` is certainly out of reach).
    pub fn reach_projection(&self, p: &Vector3<f64>) -> (Vector3<f64>, bool) {
        let base = self.base().p;
        let d = p - base;
        let n = d.norm();
        if n > self.reach {
            (base + d * (self.reach / n), true)
        } else {
            (*p, false)
        }
    }

    /// Clamps `q` into the joint limits (and zeroes entries past `dof`).
    pub fn clamp(&self, q: &mut JointVector) {
        for i in 0..MAX_JOINTS {
            q[i] = if i < self.dof() {
                q[i].clamp(self.lower[i], self.upper[i])
            } else {
                0.0
            };
        }
    }

    pub fn within_limits(&self, q: &JointVector) -> bool {
        (0..self.dof()).all(|i| q[i] >= self.lower[i] && q[i] <= self.upper[i])
    }

    /// Joint vector from a slice of exactly `dof` values.
    pub fn joint_vector(&self, values: &[f64]) -> Option<JointVector> {
        if values.len() != self.dof() {
            return None;
        }
        let mut q = JointVector::zeros();
        q.as_mut_slice()[..values.len()].copy_from_slice(values);
        Some(q)
    }

    /// A configuration uniform within each joint's limits (entries past
    /// `dof` zero): the benchmark's targets and the solver's restarts. One
    /// draw per joint, in joint order, so a seed gives the same postures
    /// everywhere.
    pub fn random_configuration(&self, rng: &mut SplitMix64) -> JointVector {
        let mut q = JointVector::zeros();
        for i in 0..self.dof() {
            let (lo, hi) = (self.lower[i], self.upper[i]);
            q[i] = lo + (hi - lo) * rng.next_f64();
        }
        q
    }
}
