//! The IK step methods, by the names a CLI flag or a config file uses.

use serde::{Deserialize, Serialize};

use crate::name::{parse_name, UnknownName};

/// The IK step method. Named `seed`, `dls`, `lm` everywhere: [`Method::name`],
/// `FromStr`, `Display` and serde agree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The seed paper's method as published (position goals only).
    Seed,
    /// Damped least squares with singular-value-dependent damping
    /// (position goals only: on poses one damping threshold serves rows in
    /// length units and in radians, and it reaches too few).
    Dls,
    /// Levenberg-Marquardt with error-dependent damping.
    #[default]
    Lm,
}

impl Method {
    /// Every method, in the order help texts list them.
    pub const ALL: [Method; 3] = [Method::Seed, Method::Dls, Method::Lm];

    pub fn name(self) -> &'static str {
        match self {
            Method::Seed => "seed",
            Method::Dls => "dls",
            Method::Lm => "lm",
        }
    }

    /// Whether the method takes pose goals (position and orientation). The
    /// one rule for every place that refuses a pose: `solve`, the
    /// controller's target check, the CLI.
    pub fn solves_pose(self) -> bool {
        match self {
            Method::Lm => true,
            Method::Seed | Method::Dls => false,
        }
    }

    /// The names of the methods that solve pose goals, for messages:
    /// `lm`, or `a, b` when there are more.
    pub fn pose_methods() -> impl std::fmt::Display {
        struct Names;
        impl std::fmt::Display for Names {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                let mut names = Method::ALL.iter().filter(|m| m.solves_pose());
                if let Some(first) = names.next() {
                    f.write_str(first.name())?;
                }
                names.try_for_each(|m| write!(f, ", {m}"))
            }
        }
        Names
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_name("method", &Method::ALL, Method::name, s)
    }
}
