//! rtik: a real-time inverse-kinematics controller.
//!
//! The library holds what the controller binary is built from: the pure
//! parts, [`kinematics`] (models, FK, Jacobians, IK solvers), [`control`]
//! (the per-tick control law) and [`table1`] (the seed paper's experiment);
//! and the thin shell, [`runtime`] (the pinned loop thread over iceoryx2),
//! [`config`], [`alloc_count`] and [`iox_log`].

// Kinematics reads best with explicit joint indices.
#![allow(clippy::needless_range_loop)]

pub mod alloc_count;
pub mod config;
pub mod control;
pub mod iox_log;
pub mod kinematics;
pub mod rng;
pub mod runtime;
pub mod table1;
