//! The error of building a model.

/// Why a model could not be built. Names the joint, the field, the value, and
/// what is allowed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {allowed}")]
pub struct ModelError {
    /// Where the problem is, as a path: `joints[3].limits`.
    pub field: String,
    pub value: String,
    pub allowed: String,
}
