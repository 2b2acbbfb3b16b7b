//! Pure kinematics: robot models, forward kinematics, Jacobians and IK
//! solvers. No I/O, no clock, no heap allocation per call.

pub mod fk;
pub mod frame;
pub mod linalg;
pub mod model;
pub mod model_file;
pub mod solver;
pub mod trig;

pub use fk::{ChainState, PoseJacobian, PositionJacobian};
pub use frame::{Elementary, Frame};
pub use model::{
    Axis, DhRow, Joint, JointKind, JointSpec, JointVector, Model, ModelBuilder, ModelError,
    MAX_JOINTS,
};
pub use model_file::ModelFileError;
pub use solver::{
    evaluate, evaluate_into, smallest_singular_value, solve, step, validate, validate_target,
    Evaluation, InvalidInput, Method, NullSpace, Objective, Solution, SolveOptions, Status,
    StepOptions, StepReport, Target, Weights,
};
