//! rtik-kinematics: robot models, forward kinematics, Jacobians and IK
//! solvers, the seed paper's Table I, and a deterministic random generator.
//!
//! Pure: no I/O, no clock, no heap allocation per call, and no iceoryx2 or
//! clap in its dependency tree. The controller, the client, the tests and
//! the benches all take their kinematics from here.

// Kinematics reads best with explicit joint indices.
#![allow(clippy::needless_range_loop)]

pub mod collision;
pub mod fk;
pub mod frame;
pub mod geometry;
pub mod linalg;
pub mod model;
pub mod model_file;
pub mod name;
pub mod rng;
pub mod scene;
pub mod solver;
pub mod table1;
pub mod trig;
pub mod urdf;
pub mod wire;

pub use collision::{Closest, Collision, LinkShape, Obstacle, Other, WorldShapes, MAX_SHAPES};
pub use fk::{BodyFrames, ChainState, PoseJacobian, PositionJacobian};
pub use frame::{Elementary, Frame};
pub use model::{
    Axis, DhRow, Joint, JointKind, JointSpec, JointVector, Model, ModelBuilder, ModelError,
    LIMIT_RANGE_ACCELERATION, LIMIT_RANGE_JERK, LIMIT_RANGE_VELOCITY, MAX_JOINTS,
};
pub use model_file::ModelFileError;
pub use name::UnknownName;
pub use scene::{Scene, SceneError, MAX_OBSTACLES};
pub use solver::{
    evaluate, evaluate_into, smallest_singular_value, solve, step, validate, validate_target,
    Evaluation, Goal, InvalidInput, Method, NullSpace, Objective, Search, Solution, SolveOptions,
    SolveStatus, StepOptions, StepReport, Tolerance, Weights,
};
pub use urdf::UrdfChain;
