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
//!   refused; off the chain (a gripper finger) they are ignored;
//! - `<collision>` primitives of the chain's links, and of links fixed to
//!   them, become capsules on the body they ride on (see [`capsules_of`]):
//!   a capsule as it is, a cylinder as the capsule around it (with its two
//!   end spheres, as franka_description writes a capsule, it is that
//!   capsule), a sphere as a capsule of zero length, a box as the capsule
//!   around it along its longest side. Meshes are not read: their links are
//!   listed in [`Collision::unread`](crate::Collision::unread);
//! - pairs of links allowed to touch: neighbours (one joint between them),
//!   links that touch at the zero posture (MoveIt's "Default"), and the
//!   `<disable_collisions link1 link2>` of a MoveIt SRDF beside the file
//!   (`panda.srdf` for `panda.urdf`), where there is one.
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

use crate::collision::LinkShape;
use crate::frame::Frame;
use crate::geometry::Capsule;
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
        let srdf = path.with_extension("srdf");
        let allowed = match std::fs::read_to_string(&srdf) {
            Ok(text) => disabled_collisions(&text).map_err(|message| ModelFileError::Syntax {
                path: srdf.clone(),
                message,
            })?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(error) => return Err(ModelFileError::Io { path: srdf, error }),
        };
        Self::from_urdf_parts(&text, path, chain, &allowed)
    }

    /// Loads the chain `chain` of a URDF document; `path` names it in errors.
    pub fn from_urdf_str(
        text: &str,
        path: &Path,
        chain: &UrdfChain,
    ) -> Result<Model, ModelFileError> {
        Self::from_urdf_parts(text, path, chain, &[])
    }

    /// A URDF document and the link pairs an SRDF allows to touch.
    fn from_urdf_parts(
        text: &str,
        path: &Path,
        chain: &UrdfChain,
        allowed: &[[String; 2]],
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
        build(&robot, chain, allowed).map_err(|error| ModelFileError::Invalid {
            path: path.to_path_buf(),
            error,
        })
    }
}

/// The `<disable_collisions link1 link2>` pairs of a MoveIt SRDF.
pub fn disabled_collisions(text: &str) -> Result<Vec<[String; 2]>, String> {
    use quick_xml::events::Event;
    if let Err((depth, line)) = xml_depth_within(text, MAX_XML_DEPTH) {
        return Err(format!(
            "elements nested {depth} deep at line {line}: an SRDF nests a few levels; at most {MAX_XML_DEPTH} are read"
        ));
    }
    let mut reader = quick_xml::Reader::from_str(text);
    let mut pairs = Vec::new();
    loop {
        let at = reader.buffer_position();
        match reader.read_event() {
            Err(e) => return Err(format!("not a valid SRDF document (at byte {at}): {e}")),
            Ok(Event::Eof) => return Ok(pairs),
            Ok(Event::Start(e) | Event::Empty(e)) if e.name().as_ref() == b"disable_collisions" => {
                let mut link = [None, None];
                for a in e.attributes() {
                    let a = a.map_err(|e| format!("a <disable_collisions> at byte {at}: {e}"))?;
                    let k = match a.key.as_ref() {
                        b"link1" => 0,
                        b"link2" => 1,
                        _ => continue,
                    };
                    let v = a
                        .unescape_value()
                        .map_err(|e| format!("a <disable_collisions> at byte {at}: {e}"))?;
                    link[k] = Some(v.into_owned());
                }
                match link {
                    [Some(a), Some(b)] => pairs.push([a, b]),
                    _ => {
                        return Err(format!(
                            "the <disable_collisions> at byte {at} needs both link1 and link2"
                        ))
                    }
                }
            }
            Ok(_) => {}
        }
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

fn build(
    robot: &urdf_rs::Robot,
    chain: &UrdfChain,
    allowed: &[[String; 2]],
) -> Result<Model, ModelError> {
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
    for &j in &path {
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
    let model = builder.tool(pending).build()?;
    with_collision(model, robot, &path, base, allowed)
}

/// Which body each link rides on, and its frame in that body's: the chain's
/// links, and every link fixed to one of them (off the chain too).
fn bodies_of<'a>(
    robot: &'a urdf_rs::Robot,
    path: &[&'a urdf_rs::Joint],
    base: &'a str,
) -> Vec<(&'a str, usize, Frame)> {
    let mut placed: Vec<(&str, usize, Frame)> = vec![(base, 0, Frame::IDENTITY)];
    let mut body = 0;
    let mut offset = Frame::IDENTITY;
    for j in path {
        if j.joint_type == urdf_rs::JointType::Fixed {
            offset = offset.then(&pose(&j.origin));
        } else {
            body += 1;
            offset = Frame::IDENTITY;
        }
        placed.push((j.child.link.as_str(), body, offset));
    }
    // Links fixed to a placed one, off the chain (a hand below the flange).
    let mut k = 0;
    while k < placed.len() {
        let (link, body, at) = placed[k];
        for j in &robot.joints {
            if j.parent.link == link
                && j.joint_type == urdf_rs::JointType::Fixed
                && !placed.iter().any(|p| p.0 == j.child.link)
            {
                placed.push((j.child.link.as_str(), body, at.then(&pose(&j.origin))));
            }
        }
        k += 1;
    }
    placed
}

/// The capsules of one link's `<collision>` primitives, in its body's frame
/// (`at` the link's frame there); `false` when a mesh was left unread.
pub fn capsules_of(link: &urdf_rs::Link, at: &Frame) -> (Vec<Capsule>, bool) {
    let mut capsules = Vec::new();
    let mut spheres = Vec::new();
    let mut all_read = true;
    for c in &link.collision {
        let f = at.then(&pose(&c.origin));
        let along = |half: f64, axis: Vector3<f64>, radius: f64| Capsule {
            a: f.p - f.r * axis * half,
            b: f.p + f.r * axis * half,
            radius,
        };
        match &c.geometry {
            urdf_rs::Geometry::Capsule { radius, length }
            | urdf_rs::Geometry::Cylinder { radius, length } => {
                capsules.push(along(0.5 * length, Vector3::z(), *radius))
            }
            urdf_rs::Geometry::Sphere { radius } => spheres.push(along(0.0, Vector3::z(), *radius)),
            urdf_rs::Geometry::Box { size } => {
                let s = Vector3::from(size.0);
                let long = s.imax();
                let mut axis = Vector3::zeros();
                axis[long] = 1.0;
                let mut rest = s;
                rest[long] = 0.0;
                capsules.push(along(0.5 * s[long], axis, 0.5 * rest.norm()));
            }
            urdf_rs::Geometry::Mesh { .. } => all_read = false,
        }
    }
    // A sphere at an end of a capsule of its radius is that capsule's cap.
    let near = |x: &Vector3<f64>, y: &Vector3<f64>, r: f64| (x - y).norm() <= 1e-9 * r.max(1.0);
    spheres.retain(|s| {
        !capsules.iter().any(|c| {
            (s.radius - c.radius).abs() <= 1e-9 * c.radius.max(1.0)
                && (near(&s.a, &c.a, c.radius) || near(&s.a, &c.b, c.radius))
        })
    });
    capsules.extend(spheres);
    (capsules, all_read)
}

/// The model with the collision shapes of its links; neighbours, links that
/// touch at the zero posture, and the SRDF's pairs are allowed to touch.
fn with_collision(
    model: Model,
    robot: &urdf_rs::Robot,
    path: &[&urdf_rs::Joint],
    base: &str,
    srdf: &[[String; 2]],
) -> Result<Model, ModelError> {
    let mut shapes = Vec::new();
    let mut unread = Vec::new();
    for (name, body, at) in bodies_of(robot, path, base) {
        let Some(link) = robot.links.iter().find(|l| l.name == name) else {
            continue;
        };
        let (capsules, all_read) = capsules_of(link, &at);
        if !all_read {
            unread.push(name.to_string());
        }
        shapes.extend(capsules.into_iter().map(|capsule| LinkShape {
            link: name.to_string(),
            body,
            capsule,
        }));
    }
    // The SRDF's pairs of links this chain has shapes on; a name that is no
    // link of the file is a mistake.
    let mut allowed = Vec::new();
    for (k, pair) in srdf.iter().enumerate() {
        for name in pair {
            if !robot.links.iter().any(|l| &l.name == name) {
                return Err(invalid(
                    format!("SRDF disable_collisions[{k}]"),
                    format!("`{name}`"),
                    "a link of the URDF beside it",
                ));
            }
        }
        if pair
            .iter()
            .all(|n| shapes.iter().any(|s: &LinkShape| &s.link == n))
        {
            allowed.push(pair.clone());
        }
    }
    let model = model.with_collision(shapes.clone(), allowed.clone())?;
    allowed.extend(model.touching_at(&model.home()));
    let mut model = model.with_collision(shapes, allowed)?;
    model.collision.unread = unread;
    Ok(model)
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
