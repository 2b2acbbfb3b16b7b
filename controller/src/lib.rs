//! rtik: a real-time inverse-kinematics controller.
//!
//! The library holds the pure parts the controller binary is built from:
//! [`kinematics`] (models, FK, Jacobians, IK solvers) and [`table1`] (the
//! seed paper's experiment).

// Kinematics reads best with explicit joint indices.
#![allow(clippy::needless_range_loop)]

pub mod control;
pub mod kinematics;
pub mod rng;
pub mod table1;
