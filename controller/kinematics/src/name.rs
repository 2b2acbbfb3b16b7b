//! Names of the enums a CLI or a config file spells out (`method = "lm"`,
//! `type = "prismatic"`): parsing them, and the error that lists what is
//! allowed. The names are the same snake_case ones serde reads and writes,
//! so a CLI builds its parser from `ALL` and `name()` without this crate
//! knowing about clap.
//!
//! ```
//! use rtik_kinematics::Method;
//! assert_eq!("dls".parse::<Method>(), Ok(Method::Dls));
//! let e = "newton".parse::<Method>().unwrap_err();
//! assert_eq!(e.to_string(), "unknown method `newton`: expected one of seed, dls, lm");
//! ```

/// A name that is none of the allowed ones.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} `{got}`: expected one of {}", .allowed.join(", "))]
pub struct UnknownName {
    /// What was being named: `method`, `joint type`.
    pub what: &'static str,
    pub got: String,
    /// Every accepted name, in order.
    pub allowed: Vec<&'static str>,
}

/// The value of `all` whose `name` is `s`.
pub(crate) fn parse_name<T: Copy>(
    what: &'static str,
    all: &[T],
    name: fn(T) -> &'static str,
    s: &str,
) -> Result<T, UnknownName> {
    all.iter()
        .copied()
        .find(|&v| name(v) == s)
        .ok_or_else(|| UnknownName {
            what,
            got: s.to_string(),
            allowed: all.iter().map(|&v| name(v)).collect(),
        })
}

#[cfg(test)]
mod tests {
    use serde::de::value::{Error, StrDeserializer};
    use serde::de::IntoDeserializer;
    use serde::Deserialize;

    use crate::{JointKind, Method};

    fn from_serde<'a, T: Deserialize<'a>>(name: &'a str) -> Result<T, Error> {
        let de: StrDeserializer<'a, Error> = name.into_deserializer();
        T::deserialize(de)
    }

    #[test]
    fn serde_and_from_str_use_the_same_names_as_name() {
        for m in Method::ALL {
            assert_eq!(from_serde::<Method>(m.name()), Ok(m));
            assert_eq!(m.name().parse::<Method>(), Ok(m));
            assert_eq!(toml::Value::try_from(m), Ok(toml::Value::from(m.name())));
        }
        for k in JointKind::ALL {
            assert_eq!(from_serde::<JointKind>(k.name()), Ok(k));
            assert_eq!(k.name().parse::<JointKind>(), Ok(k));
            assert_eq!(toml::Value::try_from(k), Ok(toml::Value::from(k.name())));
        }
    }

    #[test]
    fn an_unknown_name_lists_every_allowed_one() {
        let e = "spherical".parse::<JointKind>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown joint type `spherical`: expected one of revolute, prismatic"
        );
        assert!(from_serde::<Method>("newton").is_err());
    }
}
