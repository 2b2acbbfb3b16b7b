//! Robot models from TOML files.
//!
//! ```toml
//! name = "seed-arm"
//! convention = "modified_dh"      # or "standard_dh", "chain"
//! angle_unit = "deg"              # or "rad"; applies to every angle in the file
//! tool = [{ rx = -90 }, { rz = -90 }, { tz = 14 }]   # optional, also `base`
//! ready = [0, 30, 0, 30, 0, 30, 0, 30]                # optional start posture
//!
//! [[joints]]
//! name = "cone1"
//! type = "revolute"               # or "prismatic"
//! alpha = 0                       # DH conventions: alpha, a, d, theta
//! a = 0
//! d = 0
//! theta = 90
//! limits = [-180, 180]
//! max_velocity = 180              # optional, per second
//! max_acceleration = 600          # optional, per second squared
//! max_jerk = 30000                # optional, per second cubed
//! ```
//!
//! A `chain` joint takes `origin` (a list of elementary transforms applied
//! before the joint, as `tool`) and `axis` (`"x"`, `"y"`, `"z"` or `[x, y, z]`)
//! instead of the DH fields.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Deserialize;

use super::collision::LinkShape;
use super::frame::{compose, Elementary, Frame};
use super::geometry::Capsule;
use super::model::{DhJoint, DhRow, JointKind, JointSpec, Model, ModelBuilder, ModelError};
use super::name::UnknownName;

/// Why a model file could not be loaded.
///
/// Each message already includes the wrapped error's text, so no variant
/// reports it again as a `source()`.
#[derive(Debug, thiserror::Error)]
pub enum ModelFileError {
    /// The file could not be read.
    #[error("model file {}: cannot read: {error}", .path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// Not valid TOML, a wrong type, a missing or unknown field.
    #[error("model file {}: {}", .path.display(), .message.trim_end())]
    Syntax { path: PathBuf, message: String },
    /// Well-formed but inconsistent: a field has a value that is not allowed.
    #[error("model file {}: {error}", .path.display())]
    Invalid { path: PathBuf, error: ModelError },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileModel {
    name: String,
    convention: String,
    #[serde(default)]
    angle_unit: Option<String>,
    #[serde(default)]
    base: Option<Vec<BTreeMap<String, f64>>>,
    #[serde(default)]
    tool: Option<Vec<BTreeMap<String, f64>>>,
    /// The ready posture, one value per joint (angles in `angle_unit`).
    #[serde(default)]
    ready: Option<Vec<f64>>,
    /// Link pairs allowed to touch, by the shapes' `link` names.
    #[serde(default)]
    allowed_collisions: Vec<[String; 2]>,
    joints: Vec<FileJoint>,
    #[serde(default)]
    collision: Vec<FileShape>,
}

/// A capsule on a body: `link` is `"base"` or the name of the joint that
/// moves the body; `a`, `b` the ends of its axis in that body's frame.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileShape {
    link: String,
    a: [f64; 3],
    b: [f64; 3],
    radius: f64,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum FileAxis {
    Name(String),
    Vector([f64; 3]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileJoint {
    #[serde(default)]
    name: Option<String>,
    #[serde(default, rename = "type")]
    kind: Option<String>,
    limits: [f64; 2],
    #[serde(default)]
    max_velocity: Option<f64>,
    #[serde(default)]
    max_acceleration: Option<f64>,
    #[serde(default)]
    max_jerk: Option<f64>,
    // DH conventions
    #[serde(default)]
    alpha: Option<f64>,
    #[serde(default)]
    a: Option<f64>,
    #[serde(default)]
    d: Option<f64>,
    #[serde(default)]
    theta: Option<f64>,
    // chain convention
    #[serde(default)]
    origin: Option<Vec<BTreeMap<String, f64>>>,
    #[serde(default)]
    axis: Option<FileAxis>,
    /// Chain convention: added to the joint variable.
    #[serde(default)]
    offset: Option<f64>,
}

fn invalid(field: String, value: impl std::fmt::Display, allowed: &str) -> ModelError {
    ModelError {
        field,
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

fn finite(field: String, x: f64) -> Result<f64, ModelError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(invalid(field, x, "a finite number"))
    }
}

fn transforms(
    field: &str,
    seq: &[BTreeMap<String, f64>],
    to_rad: f64,
) -> Result<Frame, ModelError> {
    let mut out = Vec::with_capacity(seq.len());
    for (k, entry) in seq.iter().enumerate() {
        let here = format!("{field}[{k}]");
        if entry.len() != 1 {
            let keys: Vec<_> = entry.keys().cloned().collect();
            return Err(invalid(
                here,
                format!("{{{}}}", keys.join(", ")),
                "exactly one of tx, ty, tz, rx, ry, rz per entry, e.g. { tz = 14 }",
            ));
        }
        let (key, &v) = entry.iter().next().expect("one entry");
        let v = finite(format!("{here}.{key}"), v)?;
        out.push(match key.as_str() {
            "tx" => Elementary::Tx(v),
            "ty" => Elementary::Ty(v),
            "tz" => Elementary::Tz(v),
            "rx" => Elementary::Rx(v * to_rad),
            "ry" => Elementary::Ry(v * to_rad),
            "rz" => Elementary::Rz(v * to_rad),
            other => {
                return Err(invalid(
                    here,
                    other,
                    "one of tx, ty, tz (lengths), rx, ry, rz (angles)",
                ))
            }
        });
    }
    Ok(compose(&out))
}

fn build(file: FileModel) -> Result<Model, ModelError> {
    let to_rad = match file.angle_unit.as_deref().unwrap_or("deg") {
        "deg" => 1f64.to_radians(),
        "rad" => 1.0,
        other => return Err(invalid("angle_unit".into(), other, "\"deg\" or \"rad\"")),
    };
    let dh = match file.convention.as_str() {
        "modified_dh" | "standard_dh" => true,
        "chain" => false,
        other => {
            return Err(invalid(
                "convention".into(),
                other,
                "\"modified_dh\" (Craig), \"standard_dh\" or \"chain\"",
            ))
        }
    };
    let mut b = ModelBuilder::new(&file.name).errors_in_degrees(to_rad != 1.0);
    if let Some(base) = &file.base {
        b = b.base(transforms("base", base, to_rad)?);
    }
    if let Some(tool) = &file.tool {
        b = b.tool(transforms("tool", tool, to_rad)?);
    }
    let mut std_rows = Vec::new();
    for (i, j) in file.joints.iter().enumerate() {
        let f = |name: &str| format!("joints[{i}].{name}");
        let kind: JointKind = j
            .kind
            .as_deref()
            .unwrap_or(JointKind::Revolute.name())
            .parse()
            .map_err(|e: UnknownName| {
                let allowed: Vec<String> = e.allowed.iter().map(|n| format!("\"{n}\"")).collect();
                invalid(f("type"), &e.got, &allowed.join(" or "))
            })?;
        // Revolute limits and velocities are angles; prismatic ones lengths.
        let unit = if kind == JointKind::Revolute {
            to_rad
        } else {
            1.0
        };
        let lower = finite(f("limits"), j.limits[0])? * unit;
        let upper = finite(f("limits"), j.limits[1])? * unit;
        let max_velocity = j.max_velocity.map(|v| v * unit);
        let max_acceleration = j.max_acceleration.map(|v| v * unit);
        let max_jerk = j.max_jerk.map(|v| v * unit);
        let name = j.name.clone().unwrap_or_else(|| format!("joint{}", i + 1));
        if dh {
            for (present, key) in [
                (j.origin.is_some(), "origin"),
                (j.axis.is_some(), "axis"),
                (j.offset.is_some(), "offset"),
            ] {
                if present {
                    return Err(invalid(
                        f(key),
                        "given",
                        "DH joints take alpha, a, d, theta; origin/axis/offset belong to convention = \"chain\"",
                    ));
                }
            }
            let need = |x: Option<f64>, key: &str| {
                x.ok_or_else(|| {
                    invalid(
                        f(key),
                        "missing",
                        "required for a DH joint (alpha, a, d, theta)",
                    )
                })
                .and_then(|v| finite(f(key), v))
            };
            let row = DhRow {
                alpha: need(j.alpha, "alpha")? * to_rad,
                a: need(j.a, "a")?,
                d: need(j.d, "d")?,
                theta: need(j.theta, "theta")? * to_rad,
            };
            let joint = DhJoint {
                name,
                kind,
                row,
                lower,
                upper,
                max_velocity,
                max_acceleration,
                max_jerk,
            };
            if file.convention == "modified_dh" {
                b = b.modified_dh(joint);
            } else {
                std_rows.push(joint);
            }
        } else {
            for (present, key) in [
                (j.alpha.is_some(), "alpha"),
                (j.a.is_some(), "a"),
                (j.d.is_some(), "d"),
                (j.theta.is_some(), "theta"),
            ] {
                if present {
                    return Err(invalid(
                        f(key),
                        "given",
                        "chain joints take origin, axis, offset; alpha/a/d/theta belong to a DH convention",
                    ));
                }
            }
            let axis = match &j.axis {
                None => {
                    return Err(invalid(
                        f("axis"),
                        "missing",
                        "required for a chain joint: \"x\", \"y\", \"z\" or [x, y, z]",
                    ))
                }
                Some(FileAxis::Name(s)) => match s.as_str() {
                    "x" => Vector3::x(),
                    "y" => Vector3::y(),
                    "z" => Vector3::z(),
                    other => {
                        return Err(invalid(
                            f("axis"),
                            other,
                            "\"x\", \"y\", \"z\" or [x, y, z]",
                        ))
                    }
                },
                Some(FileAxis::Vector(v)) => Vector3::new(v[0], v[1], v[2]),
            };
            let origin = match &j.origin {
                Some(seq) => transforms(&f("origin"), seq, to_rad)?,
                None => Frame::IDENTITY,
            };
            let offset = finite(f("offset"), j.offset.unwrap_or(0.0))? * unit;
            b = b.joint(JointSpec {
                name,
                kind,
                origin,
                axis,
                offset,
                lower,
                upper,
                max_velocity,
                max_acceleration,
                max_jerk,
            });
        }
    }
    if !std_rows.is_empty() {
        b = b.standard_dh(&std_rows);
    }
    if let Some(ready) = &file.ready {
        let q: Vec<f64> = ready
            .iter()
            .zip(&file.joints)
            .map(|(x, j)| {
                if j.kind.as_deref() == Some(JointKind::Prismatic.name()) {
                    *x
                } else {
                    x * to_rad
                }
            })
            .chain(ready.iter().skip(file.joints.len()).copied())
            .collect();
        b = b.ready(&q);
    }
    let model = b.build()?;
    let names: Vec<String> = model.joints().iter().map(|j| j.name.clone()).collect();
    let mut shapes = Vec::with_capacity(file.collision.len());
    for (i, c) in file.collision.into_iter().enumerate() {
        let body = match names.iter().position(|n| *n == c.link) {
            Some(j) => j + 1,
            None if c.link == "base" => 0,
            None => {
                return Err(invalid(
                    format!("collision[{i}].link"),
                    format!("\"{}\"", c.link),
                    &format!(
                        "\"base\" or a joint's name (the body it moves): {}",
                        names
                            .iter()
                            .map(|n| format!("\"{n}\""))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ))
            }
        };
        shapes.push(LinkShape {
            link: c.link,
            body,
            capsule: Capsule {
                a: c.a.into(),
                b: c.b.into(),
                radius: c.radius,
            },
        });
    }
    if shapes.is_empty() && !file.allowed_collisions.is_empty() {
        return Err(invalid(
            "allowed_collisions".into(),
            "given",
            "pairs of links that have [[collision]] shapes; this file has none",
        ));
    }
    model.with_collision(shapes, file.allowed_collisions)
}

impl Model {
    /// Parses a model from TOML text; `path` only names the source in errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Model, ModelFileError> {
        let file: FileModel = toml::from_str(text).map_err(|e| ModelFileError::Syntax {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        build(file).map_err(|error| ModelFileError::Invalid {
            path: path.to_path_buf(),
            error,
        })
    }

    pub fn from_toml_file(path: &Path) -> Result<Model, ModelFileError> {
        let text = std::fs::read_to_string(path).map_err(|error| ModelFileError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Self::from_toml_str(&text, path)
    }
}
