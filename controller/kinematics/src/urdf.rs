//! Robot models from URDF files: the serial chain from a base link to a tip
//! link, read with [`urdf_rs`].
//!
//! - `revolute`, `continuous` and `prismatic` joints become the model's
//!   joints; `fixed` joints are folded into the next joint's origin (or the
//!   tool transform after the last one);
//! - each joint's `<origin xyz rpy>` (roll, pitch, yaw about fixed x, y, z:
//!   `R = Rz(yaw) Ry(pitch) Rx(roll)`) and `<axis xyz>` (normalised);
//! - `<limit lower upper velocity>`: position limits (a `continuous` joint
//!   gets [-2 pi, 2 pi]), velocity where above 0;
//! - `mimic`, `floating`, `planar` and `spherical` joints on the chain are
//!   refused; off the chain (a gripper finger) they are ignored.
//!
//! The chain runs from `base_link` to `tip_link`. Either may be left out:
//! the base is then the tree's one root, and the tip the one leaf below the
//! base (an error lists the choices where there are several).
//!
//! ```
//! use rtik_kinematics::{Model, UrdfChain};
//! let urdf = r#"<robot name="two">
//!   <link name="base"/><link name="l1"/><link name="tip"/>
//!   <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
//!     <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="2"/></joint>
//!   <joint name="j2" type="fixed"><parent link="l1"/><child link="tip"/>
//!     <origin xyz="1 0 0"/></joint>
//! </robot>"#;
//! let arm = Model::from_urdf_str(urdf, "two.urdf".as_ref(), &UrdfChain::default()).unwrap();
//! assert_eq!(arm.dof(), 1);
//! assert!((arm.tip_position(&arm.home()).x - 1.0).abs() < 1e-12);
//! ```

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use nalgebra::Vector3;

use crate::frame::Frame;
use crate::model::{JointKind, JointSpec, Model, ModelBuilder, ModelError};
use crate::model_file::ModelFileError;

/// Which chain of a URDF tree to take.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct UrdfChain {
    /// The chain's first link; the tree's root when `None`.
    pub base_link: Option<String>,
    /// The chain's last link; the one leaf below the base when `None`.
    pub tip_link: Option<String>,
}

/// Position limits given to a `continuous` joint, radians.
pub const CONTINUOUS_LIMIT: f64 = std::f64::consts::TAU;

impl Model {
    /// A model file by its extension: `.urdf` (the chain `chain` of it) or
    /// `.toml` (which names its own joints: `chain` must be the default).
    pub fn from_file(path: &Path, chain: &UrdfChain) -> Result<Model, ModelFileError> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("urdf") => Self::from_urdf_file(path, chain),
            Some("toml") if *chain == UrdfChain::default() => Self::from_toml_file(path),
            Some("toml") => Err(ModelFileError::Invalid {
                path: path.to_path_buf(),
                error: invalid(
                    "base link, tip link".into(),
                    [
                        chain.base_link.as_ref().map(|b| format!("--base-link {b}")),
                        chain.tip_link.as_ref().map(|t| format!("--tip-link {t}")),
                    ]
                    .into_iter()
                    .flatten()
                    .collect::<Vec<_>>()
                    .join(", "),
                    "none for a TOML model, which lists its own joints: leave them out (they choose the chain of a .urdf model)",
                ),
            }),
            _ => Err(ModelFileError::Invalid {
                path: path.to_path_buf(),
                error: invalid(
                    "file name".into(),
                    format!("{}", path.display()),
                    "a .toml model file or a .urdf robot description",
                ),
            }),
        }
    }

    /// Loads the chain `chain` of the URDF file at `path`.
    pub fn from_urdf_file(path: &Path, chain: &UrdfChain) -> Result<Model, ModelFileError> {
        let text = std::fs::read_to_string(path).map_err(|error| ModelFileError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Self::from_urdf_str(&text, path, chain)
    }

    /// Loads the chain `chain` of a URDF document; `path` names it in errors.
    pub fn from_urdf_str(
        text: &str,
        path: &Path,
        chain: &UrdfChain,
    ) -> Result<Model, ModelFileError> {
        if let Err((depth, line)) = xml_depth_within(text, MAX_XML_DEPTH) {
            return Err(ModelFileError::Syntax {
                path: path.to_path_buf(),
                message: format!(
                    "elements nested {depth} deep at line {line}: a URDF robot description nests at most a few levels (robot, link, visual, geometry, mesh); at most {MAX_XML_DEPTH} are read. Is this the robot's URDF?"
                ),
            });
        }
        let robot = urdf_rs::read_from_string(text).map_err(|e| ModelFileError::Syntax {
            path: path.to_path_buf(),
            message: format!("not a valid URDF document: {e}"),
        })?;
        build(&robot, chain).map_err(|error| ModelFileError::Invalid {
            path: path.to_path_buf(),
            error,
        })
    }
}

/// The deepest element nesting a URDF may have. Real ones nest 5 or 6 (a
/// mesh's scale inside a geometry inside a visual inside a link inside the
/// robot); the XML parser under `urdf_rs` recurses per level, so 20,000
/// levels overflowed its stack, and 200,000 spun for 45 s first.
pub const MAX_XML_DEPTH: usize = 64;

/// Scans `text` for element nesting deeper than `max` without parsing it
/// (comments, CDATA, processing instructions and declarations skipped):
/// the depth reached and its line when it is.
fn xml_depth_within(text: &str, max: usize) -> Result<(), (usize, usize)> {
    let b = text.as_bytes();
    let (mut i, mut depth, mut line) = (0, 0usize, 1usize);
    let skip_to = |from: usize, end: &[u8]| -> usize {
        b[from..]
            .windows(end.len())
            .position(|w| w == end)
            .map_or(b.len(), |p| from + p + end.len())
    };
    while i < b.len() {
        match b[i] {
            b'\n' => {
                line += 1;
                i += 1;
            }
            b'<' if b[i..].starts_with(b"<!--") => i = skip_to(i, b"-->"),
            b'<' if b[i..].starts_with(b"<![CDATA[") => i = skip_to(i, b"]]>"),
            b'<' if b[i..].starts_with(b"<?") => i = skip_to(i, b"?>"),
            b'<' if b[i..].starts_with(b"<!") => i = skip_to(i, b">"),
            b'<' if b[i..].starts_with(b"</") => {
                depth = depth.saturating_sub(1);
                i = skip_to(i, b">");
            }
            b'<' => {
                let end = skip_to(i, b">");
                let self_closing = end >= 2 && b[end - 2] == b'/';
                if !self_closing {
                    depth += 1;
                    if depth > max {
                        return Err((depth, line));
                    }
                }
                line += b[i..end].iter().filter(|&&c| c == b'\n').count();
                i = end;
            }
            _ => i += 1,
        }
    }
    Ok(())
}

fn invalid(field: String, value: impl Into<String>, allowed: impl Into<String>) -> ModelError {
    ModelError {
        field,
        value: value.into(),
        allowed: allowed.into(),
    }
}

/// The URDF `<origin>` as a frame.
fn pose(p: &urdf_rs::Pose) -> Frame {
    let [roll, pitch, yaw] = p.rpy.0;
    let r = Frame::rotation(&Vector3::z(), yaw).r
        * Frame::rotation(&Vector3::y(), pitch).r
        * Frame::rotation(&Vector3::x(), roll).r;
    Frame {
        r,
        p: Vector3::from(p.xyz.0),
    }
}

/// The links of a loop of joints, from one of them round to itself (each
/// link's parent in turn), when every link has a parent.
fn loop_of<'a>(parent_of: &BTreeMap<&'a str, &'a urdf_rs::Joint>) -> Vec<String> {
    let Some(&start) = parent_of.keys().next() else {
        return Vec::new();
    };
    // Walk up until a link repeats; the loop is from its first visit on.
    let mut seen: Vec<&str> = Vec::new();
    let mut at = start;
    while !seen.contains(&at) {
        seen.push(at);
        match parent_of.get(at) {
            Some(j) => at = j.parent.link.as_str(),
            None => break,
        }
    }
    let from = seen.iter().position(|l| *l == at).unwrap_or(0);
    let mut names: Vec<String> = seen[from..].iter().map(|l| format!("`{l}`")).collect();
    names.push(format!("`{at}`"));
    names.reverse();
    names
}

fn list(names: &BTreeSet<&str>) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn build(robot: &urdf_rs::Robot, chain: &UrdfChain) -> Result<Model, ModelError> {
    let links: BTreeSet<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    if links.len() != robot.links.len() {
        return Err(invalid(
            "<link name>".into(),
            "a name used twice",
            "one <link> per name",
        ));
    }
    // Each link's parent joint; each link's children.
    let mut parent_of: BTreeMap<&str, &urdf_rs::Joint> = BTreeMap::new();
    let mut children: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    let mut joint_names = BTreeSet::new();
    for j in &robot.joints {
        let field = |f: &str| format!("joint `{}` {f}", j.name);
        if !joint_names.insert(j.name.as_str()) {
            return Err(invalid(field("name"), "used twice", "one <joint> per name"));
        }
        for (what, link) in [
            ("<parent link>", &j.parent.link),
            ("<child link>", &j.child.link),
        ] {
            if !links.contains(link.as_str()) {
                return Err(invalid(
                    field(what),
                    format!("`{link}`"),
                    format!("one of the file's links: {}", list(&links)),
                ));
            }
        }
        if parent_of.insert(j.child.link.as_str(), j).is_some() {
            return Err(invalid(
                field("<child link>"),
                format!("`{}`", j.child.link),
                "a link that no other joint has as its child (a URDF is a tree)",
            ));
        }
        children
            .entry(j.parent.link.as_str())
            .or_default()
            .push(j.child.link.as_str());
    }
    let roots: BTreeSet<&str> = links
        .iter()
        .copied()
        .filter(|l| !parent_of.contains_key(l))
        .collect();
    let base = match &chain.base_link {
        Some(b) if links.contains(b.as_str()) => b.as_str(),
        Some(b) => {
            return Err(invalid(
                "base link".into(),
                format!("`{b}`"),
                format!("one of the file's links: {}", list(&links)),
            ))
        }
        None if roots.len() == 1 => roots.first().copied().unwrap_or_default(),
        None if roots.is_empty() => {
            // Every link is some joint's child: the joints close a loop.
            let looped = loop_of(&parent_of);
            return Err(invalid(
                "the link tree".into(),
                format!("a cycle: {}", looped.join(" -> ")),
                "a tree (each link the child of at most one joint, and one link, the base, the child of none): fix the joints' <parent> and <child>",
            ));
        }
        None => {
            return Err(invalid(
                "base link".into(),
                format!("not given, and the tree has {} roots", roots.len()),
                format!("name one with --base-link (or base_link): {}", list(&roots)),
            ))
        }
    };
    // The leaves below the base, for a default tip.
    let mut below = BTreeSet::new();
    let mut stack = vec![base];
    while let Some(l) = stack.pop() {
        if !below.insert(l) {
            return Err(invalid(
                format!("link `{l}`"),
                "reached twice",
                "a tree without cycles",
            ));
        }
        stack.extend(children.get(l).into_iter().flatten().copied());
    }
    let leaves: BTreeSet<&str> = below
        .iter()
        .copied()
        .filter(|l| !children.contains_key(l))
        .collect();
    let tip = match &chain.tip_link {
        Some(t) if t == base => {
            return Err(invalid(
                "tip link".into(),
                format!("`{t}`, the base itself"),
                format!(
                    "a link below the base `{base}`, so that the chain between them has joints: {}",
                    list(&(&below - &BTreeSet::from([base])))
                ),
            ))
        }
        Some(t) if below.contains(t.as_str()) => t.as_str(),
        Some(t) if links.contains(t.as_str()) => {
            let under: BTreeSet<&str> = &below - &BTreeSet::from([base]);
            return Err(invalid(
                "tip link".into(),
                format!("`{t}`, which is not below the base `{base}`"),
                if under.is_empty() {
                    format!("a link below the base; `{base}` has none (is the base link the right one? --base-link names it)")
                } else {
                    format!("a link below the base `{base}`: {}", list(&under))
                },
            ));
        }
        Some(t) => {
            return Err(invalid(
                "tip link".into(),
                format!("`{t}`"),
                format!("one of the file's links: {}", list(&links)),
            ))
        }
        None if leaves.len() == 1 => leaves.first().copied().unwrap_or_default(),
        None => {
            return Err(invalid(
                "tip link".into(),
                format!(
                    "not given, and {} links end a chain below `{base}`",
                    leaves.len()
                ),
                format!("name one with --tip-link (or tip_link): {}", list(&leaves)),
            ))
        }
    };
    // The joints from the tip up to the base, then in base-to-tip order.
    let mut path = Vec::new();
    let mut at = tip;
    while at != base {
        let Some(j) = parent_of.get(at) else {
            return Err(invalid(
                "tip link".into(),
                format!("`{tip}`"),
                format!("a link below the base `{base}`"),
            ));
        };
        path.push(*j);
        at = j.parent.link.as_str();
    }
    path.reverse();
    let mut builder = ModelBuilder::new(if robot.name.is_empty() {
        "urdf"
    } else {
        &robot.name
    });
    let mut pending = Frame::IDENTITY;
    for j in path {
        let field = |f: &str| format!("joint `{}` {f}", j.name);
        let kind = match j.joint_type {
            urdf_rs::JointType::Fixed => {
                pending = pending.then(&pose(&j.origin));
                continue;
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            ref other => {
                return Err(invalid(
                    field("type"),
                    format!("{other:?}").to_lowercase(),
                    "revolute, continuous, prismatic or fixed on the chain",
                ))
            }
        };
        if let Some(m) = &j.mimic {
            return Err(invalid(
                field("<mimic>"),
                format!("mimics `{}`", m.joint),
                "independent joints on the chain (a mimic joint is not supported)",
            ));
        }
        let axis = Vector3::from(j.axis.xyz.0);
        let norm = axis.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(invalid(
                field("<axis xyz>"),
                format!("{:?}", j.axis.xyz.0),
                "a finite, non-zero vector",
            ));
        }
        let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
            (-CONTINUOUS_LIMIT, CONTINUOUS_LIMIT)
        } else {
            (j.limit.lower, j.limit.upper)
        };
        if !(lower.is_finite() && upper.is_finite()) || lower >= upper {
            return Err(invalid(
                field("<limit lower upper>"),
                format!("[{lower}, {upper}]"),
                "finite limits with lower < upper (a revolute or prismatic joint needs a <limit>)",
            ));
        }
        let velocity = j.limit.velocity;
        builder = builder.joint(JointSpec {
            name: j.name.clone(),
            kind,
            origin: pending.then(&pose(&j.origin)),
            axis: axis / norm,
            offset: 0.0,
            lower,
            upper,
            max_velocity: (velocity.is_finite() && velocity > 0.0).then_some(velocity),
            // URDF has no acceleration or jerk limits: the model file or the
            // controller's configuration gives them.
            max_acceleration: None,
            max_jerk: None,
        });
        pending = Frame::IDENTITY;
    }
    builder.tool(pending).build()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deep_nesting_is_measured_without_parsing() {
        let deep = |n: usize| format!("{}{}", "<a>".repeat(n), "</a>".repeat(n));
        assert_eq!(xml_depth_within(&deep(64), 64), Ok(()));
        assert_eq!(xml_depth_within(&deep(65), 64), Err((65, 1)));
        // Self-closing elements, comments, CDATA and declarations add nothing.
        let flat = format!(
            "<?xml version=\"1.0\"?>\n<!DOCTYPE r>\n<r>{}<!-- <a><a><a> -->{}</r>",
            "<b/>".repeat(1000),
            "<![CDATA[<a><a>]]>"
        );
        assert_eq!(xml_depth_within(&flat, 2), Ok(()));
        assert_eq!(xml_depth_within("<r>\n<a>\n<b>", 2), Err((3, 3)));
    }

    #[test]
    fn rpy_is_roll_then_pitch_then_yaw_about_fixed_axes() {
        let p = urdf_rs::Pose {
            xyz: urdf_rs::Vec3([1.0, 2.0, 3.0]),
            rpy: urdf_rs::Vec3([0.3, -0.2, 1.1]),
        };
        let f = pose(&p);
        let want = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 1.1);
        assert!((f.r - want.matrix()).norm() < 1e-12);
        assert!((f.r.determinant() - 1.0).abs() < 1e-12);
        assert_eq!(f.p, Vector3::new(1.0, 2.0, 3.0));
    }
}
