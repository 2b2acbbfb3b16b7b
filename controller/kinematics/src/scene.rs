//! The cell an arm works in: static obstacles from a TOML scene file.
//!
//! ```toml
//! floor = 0                 # optional: the floor's height, a plane z = 0
//! angle_unit = "deg"        # or "rad"; for every `rpy`
//!
//! [[obstacles]]
//! name = "table"            # optional, "obstacle<N>" when left out
//! type = "box"              # "plane", "box", "sphere" or "capsule"
//! centre = [0.6, 0, 0.2]
//! size = [0.6, 1.0, 0.04]   # full lengths along its axes
//! rpy = [0, 0, 30]          # optional: roll, pitch, yaw about fixed x, y, z
//!
//! [[obstacles]]
//! type = "plane"            # a wall: the solid side is where normal . x < offset
//! normal = [-1, 0, 0]
//! offset = -0.8
//!
//! [[obstacles]]
//! type = "sphere"
//! centre = [0.3, 0.3, 0.5]
//! radius = 0.05
//!
//! [[obstacles]]
//! type = "capsule"
//! a = [0.4, -0.3, 0]
//! b = [0.4, -0.3, 0.6]
//! radius = 0.03
//! ```
//!
//! Lengths are the model's units (metres for the shipped URDF arms, the
//! seed arm's own units for it), in its base frame.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Deserialize;

use crate::collision::Obstacle;
use crate::geometry::{Capsule, Cuboid, Plane};
use crate::model::{ModelError, MAX_REACH};

/// The most obstacles a scene may hold (the distance pass checks each
/// against every moving shape in every tick).
pub const MAX_OBSTACLES: usize = 64;

/// A checked cell: its obstacles and their names, in the file's order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    names: Vec<String>,
    obstacles: Vec<Obstacle>,
}

/// Why a scene file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("scene file {}: cannot read: {error}", .path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// Not valid TOML, a wrong type, a missing or unknown field.
    #[error("scene file {}: {}", .path.display(), .message.trim_end())]
    Syntax { path: PathBuf, message: String },
    /// Well-formed, but a value is not allowed.
    #[error("scene file {}: {error}", .path.display())]
    Invalid { path: PathBuf, error: ModelError },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileScene {
    #[serde(default)]
    floor: Option<f64>,
    #[serde(default)]
    angle_unit: Option<String>,
    #[serde(default)]
    obstacles: Vec<FileObstacle>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileObstacle {
    #[serde(default)]
    name: Option<String>,
    #[serde(rename = "type")]
    kind: String,
    #[serde(default)]
    normal: Option<[f64; 3]>,
    #[serde(default)]
    offset: Option<f64>,
    #[serde(default)]
    centre: Option<[f64; 3]>,
    #[serde(default)]
    size: Option<[f64; 3]>,
    #[serde(default)]
    rpy: Option<[f64; 3]>,
    #[serde(default)]
    radius: Option<f64>,
    #[serde(default)]
    a: Option<[f64; 3]>,
    #[serde(default)]
    b: Option<[f64; 3]>,
}

fn invalid(field: String, value: impl Into<String>, allowed: impl Into<String>) -> ModelError {
    ModelError {
        field,
        value: value.into(),
        allowed: allowed.into(),
    }
}

/// The fields each type takes.
const FIELDS: [(&str, &[&str]); 4] = [
    ("plane", &["normal", "offset"]),
    ("box", &["centre", "size", "rpy"]),
    ("sphere", &["centre", "radius"]),
    ("capsule", &["a", "b", "radius"]),
];

impl FileObstacle {
    fn given(&self) -> Vec<&'static str> {
        [
            ("normal", self.normal.is_some()),
            ("offset", self.offset.is_some()),
            ("centre", self.centre.is_some()),
            ("size", self.size.is_some()),
            ("rpy", self.rpy.is_some()),
            ("radius", self.radius.is_some()),
            ("a", self.a.is_some()),
            ("b", self.b.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, yes)| yes.then_some(k))
        .collect()
    }
}

fn point(field: String, v: Option<[f64; 3]>) -> Result<Vector3<f64>, ModelError> {
    let v = v.ok_or_else(|| invalid(field.clone(), "missing", "required for this type"))?;
    let p = Vector3::from(v);
    if p.iter().all(|x| x.is_finite()) && p.norm() <= MAX_REACH {
        Ok(p)
    } else {
        Err(invalid(
            field,
            format!("{v:?}"),
            format!("finite, within {MAX_REACH:e} length units of the base"),
        ))
    }
}

fn positive(field: String, v: Option<f64>) -> Result<f64, ModelError> {
    let v = v.ok_or_else(|| invalid(field.clone(), "missing", "required for this type"))?;
    if v.is_finite() && v > 0.0 && v <= MAX_REACH {
        Ok(v)
    } else {
        Err(invalid(field, v.to_string(), "a finite length above 0"))
    }
}

fn obstacle(i: usize, o: &FileObstacle, to_rad: f64) -> Result<Obstacle, ModelError> {
    let f = |k: &str| format!("obstacles[{i}].{k}");
    let Some((_, takes)) = FIELDS.iter().find(|(k, _)| *k == o.kind) else {
        return Err(invalid(
            f("type"),
            format!("\"{}\"", o.kind),
            "\"plane\", \"box\", \"sphere\" or \"capsule\"",
        ));
    };
    if let Some(extra) = o.given().into_iter().find(|k| !takes.contains(k)) {
        return Err(invalid(
            f(extra),
            "given",
            format!("a {} takes {}", o.kind, takes.join(", ")),
        ));
    }
    Ok(match o.kind.as_str() {
        "plane" => {
            let n = point(f("normal"), o.normal)?;
            let len = n.norm();
            if len == 0.0 {
                return Err(invalid(f("normal"), "[0, 0, 0]", "a non-zero vector"));
            }
            let offset = o
                .offset
                .ok_or_else(|| invalid(f("offset"), "missing", "required for a plane"))?;
            if !(offset.is_finite() && offset.abs() <= MAX_REACH) {
                return Err(invalid(f("offset"), offset.to_string(), "a finite length"));
            }
            // `normal . x = offset` with the normal as given: scaled with it.
            Obstacle::Plane(Plane {
                normal: n / len,
                offset: offset / len,
            })
        }
        "box" => {
            let size = point(f("size"), o.size)?;
            if size.iter().any(|s| *s <= 0.0) {
                return Err(invalid(
                    f("size"),
                    format!("{:?}", size.as_slice()),
                    "three lengths above 0",
                ));
            }
            let [roll, pitch, yaw] = match o.rpy {
                None => [0.0; 3],
                Some(v) if v.iter().all(|x| x.is_finite()) => v.map(|x| x * to_rad),
                Some(v) => return Err(invalid(f("rpy"), format!("{v:?}"), "finite angles")),
            };
            let r = *nalgebra::Rotation3::from_euler_angles(roll, pitch, yaw).matrix();
            Obstacle::Cuboid(Cuboid {
                centre: point(f("centre"), o.centre)?,
                r,
                half: size * 0.5,
            })
        }
        "sphere" => {
            let c = point(f("centre"), o.centre)?;
            Obstacle::Capsule(Capsule {
                a: c,
                b: c,
                radius: positive(f("radius"), o.radius)?,
            })
        }
        _ => Obstacle::Capsule(Capsule {
            a: point(f("a"), o.a)?,
            b: point(f("b"), o.b)?,
            radius: positive(f("radius"), o.radius)?,
        }),
    })
}

fn build(file: FileScene) -> Result<Scene, ModelError> {
    let to_rad = match file.angle_unit.as_deref().unwrap_or("deg") {
        "deg" => 1f64.to_radians(),
        "rad" => 1.0,
        other => {
            return Err(invalid(
                "angle_unit".into(),
                format!("\"{other}\""),
                "\"deg\" or \"rad\"",
            ))
        }
    };
    let mut scene = Scene::default();
    if let Some(h) = file.floor {
        if !(h.is_finite() && h.abs() <= MAX_REACH) {
            return Err(invalid("floor".into(), h.to_string(), "a finite height"));
        }
        scene.names.push("floor".into());
        scene.obstacles.push(Obstacle::Plane(Plane {
            normal: Vector3::z(),
            offset: h,
        }));
    }
    let n = scene.obstacles.len() + file.obstacles.len();
    if n > MAX_OBSTACLES {
        return Err(invalid(
            "obstacles".into(),
            format!("{n} obstacles"),
            format!("at most {MAX_OBSTACLES}"),
        ));
    }
    for (i, o) in file.obstacles.iter().enumerate() {
        let name = o.name.clone().unwrap_or_else(|| format!("obstacle{i}"));
        if name.is_empty() || name.len() > 32 {
            return Err(invalid(
                format!("obstacles[{i}].name"),
                format!("\"{name}\""),
                "1 to 32 bytes",
            ));
        }
        if scene.names.contains(&name) {
            return Err(invalid(
                format!("obstacles[{i}].name"),
                format!("\"{name}\""),
                "a name no other obstacle has (the floor is \"floor\")",
            ));
        }
        scene.obstacles.push(obstacle(i, o, to_rad)?);
        scene.names.push(name);
    }
    Ok(scene)
}

impl Scene {
    /// Parses a scene from TOML text; `path` only names the source in errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Scene, SceneError> {
        let file: FileScene = toml::from_str(text).map_err(|e| SceneError::Syntax {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        build(file).map_err(|error| SceneError::Invalid {
            path: path.to_path_buf(),
            error,
        })
    }

    pub fn from_toml_file(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|error| SceneError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// A scene of these obstacles, named `obstacle<N>` (not checked: for
    /// obstacles built in code).
    pub fn from_obstacles(obstacles: &[Obstacle]) -> Scene {
        Scene {
            names: (0..obstacles.len())
                .map(|i| format!("obstacle{i}"))
                .collect(),
            obstacles: obstacles.to_vec(),
        }
    }

    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The obstacles' names, in the same order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Scene {
        Scene::from_toml_str(text, Path::new("cell.toml")).unwrap()
    }

    fn err(text: &str) -> String {
        let e = Scene::from_toml_str(text, Path::new("cell.toml"))
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("scene file cell.toml: "), "{e}");
        e
    }

    #[test]
    fn the_floor_is_one_line_and_every_type_reads() {
        let s = parse(
            r#"
floor = -0.01
[[obstacles]]
name = "table"
type = "box"
centre = [0.6, 0, 0.2]
size = [0.6, 1.0, 0.04]
rpy = [0, 0, 90]
[[obstacles]]
type = "plane"
normal = [-2, 0, 0]
offset = -1.6
[[obstacles]]
type = "sphere"
centre = [0.3, 0.3, 0.5]
radius = 0.05
[[obstacles]]
type = "capsule"
a = [0.4, -0.3, 0]
b = [0.4, -0.3, 0.6]
radius = 0.03
"#,
        );
        assert_eq!(
            s.names(),
            ["floor", "table", "obstacle1", "obstacle2", "obstacle3"]
        );
        let probe = Capsule {
            a: Vector3::new(0.6, 0.0, 0.5),
            b: Vector3::new(0.6, 0.0, 0.5),
            radius: 0.0,
        };
        // 0.51 above the floor; 0.28 above the table's top.
        assert!((s.obstacles()[0].distance(&probe).0 - 0.51).abs() < 1e-12);
        assert!((s.obstacles()[1].distance(&probe).0 - 0.28).abs() < 1e-12);
        // The table turned 90 deg lies 1.0 long along x: to x = 1.1, 0.05
        // short of 1.15 (unturned it would end at 0.9).
        let beside = Capsule {
            a: Vector3::new(1.15, 0.0, 0.2),
            ..probe
        };
        let beside = Capsule {
            b: beside.a,
            ..beside
        };
        assert!((s.obstacles()[1].distance(&beside).0 - 0.05).abs() < 1e-12);
        // The wall x = 0.8 (normal scaled with its offset), solid beyond it.
        assert!((s.obstacles()[2].distance(&probe).0 - 0.2).abs() < 1e-12);
    }

    #[test]
    fn malformed_scenes_are_refused_with_what_is_allowed() {
        let e = err("[[obstacles]]\ntype = \"cone\"\n");
        assert!(
            e.contains("obstacles[0].type") && e.contains("\"plane\", \"box\""),
            "{e}"
        );
        let e = err(
            "[[obstacles]]\ntype = \"sphere\"\ncentre = [0, 0, 0]\nsize = [1, 1, 1]\nradius = 1\n",
        );
        assert!(
            e.contains("obstacles[0].size") && e.contains("a sphere takes centre, radius"),
            "{e}"
        );
        let e = err("[[obstacles]]\ntype = \"sphere\"\ncentre = [0, 0, 0]\n");
        assert!(e.contains("obstacles[0].radius = missing"), "{e}");
        let e = err("[[obstacles]]\ntype = \"sphere\"\ncentre = [0, 0, 0]\nradius = -1\n");
        assert!(e.contains("above 0"), "{e}");
        let e = err("[[obstacles]]\ntype = \"plane\"\nnormal = [0, 0, 0]\noffset = 0\n");
        assert!(e.contains("non-zero"), "{e}");
        let e = err("[[obstacles]]\ntype = \"box\"\ncentre = [0, 0, 0]\nsize = [1, 0, 1]\n");
        assert!(e.contains("above 0"), "{e}");
        let e =
            err("[[obstacles]]\ntype = \"capsule\"\na = [0, 0, nan]\nb = [0, 0, 0]\nradius = 1\n");
        assert!(e.contains("obstacles[0].a") && e.contains("finite"), "{e}");
        let e = err("floor = 0\n[[obstacles]]\nname = \"floor\"\ntype = \"sphere\"\ncentre = [0, 0, 0]\nradius = 1\n");
        assert!(e.contains("a name no other obstacle has"), "{e}");
        let e = err("flor = 0\n");
        assert!(e.contains("flor"), "{e}");
        let e = err("angle_unit = \"grad\"\n");
        assert!(e.contains("\"deg\" or \"rad\""), "{e}");
        let many = "[[obstacles]]\ntype = \"sphere\"\ncentre = [0, 0, 0]\nradius = 1\n".repeat(65);
        assert!(err(&many).contains("at most 64"));
        let e = Scene::from_toml_file(Path::new("/nonexistent/cell.toml")).unwrap_err();
        assert!(e.to_string().contains("cannot read"), "{e}");
    }
}
