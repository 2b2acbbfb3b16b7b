//! A model's collision geometry, and the pass that finds how close the arm
//! is to itself and to its cell.
//!
//! Each shape is a capsule riding on one body of the chain (body 0 the
//! base, body `i` the one joint `i` moves), given in that body's frame. Two
//! shapes are checked against each other unless they ride on the same body,
//! on neighbouring bodies (one joint between them: their shapes meet at the
//! joint), or their links are an allowed pair. Every shape off the base is
//! checked against every obstacle; the base's shapes cannot move, so their
//! distances to a static cell never change and are not computed.
//!
//! [`Collision::place`] puts the shapes in the world from the bodies' frames
//! ([`Model::forward_bodies_into`](crate::Model::forward_bodies_into)) and
//! [`Collision::closest`] gives the closest pair; both run on the stack.

use nalgebra::Vector3;

use crate::fk::{BodyFrames, ChainState};
use crate::frame::Frame;
use crate::geometry::{capsule_capsule, capsule_cuboid, capsule_plane, Capsule, Cuboid, Plane};
use crate::model::{JointKind, JointVector, Model, ModelError, MAX_JOINTS, MAX_REACH};

/// The most shapes an arm may have: the world shapes live in a stack array
/// of this size in the tick.
pub const MAX_SHAPES: usize = 32;

/// One capsule of an arm, in the frame of the body it rides on.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkShape {
    /// The link it belongs to (a URDF link, or a body of a model file).
    pub link: String,
    /// The body it rides on: 0 the base, `i` the body joint `i` moves.
    pub body: usize,
    /// The capsule in that body's frame, model length units.
    pub capsule: Capsule,
}

/// The shapes of an arm placed in the world.
pub type WorldShapes = [Capsule; MAX_SHAPES];

/// An obstacle of the cell, in the model's base coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Obstacle {
    /// A half-space (a floor, a wall, a safety plane).
    Plane(Plane),
    /// A box.
    Cuboid(Cuboid),
    /// A capsule; a sphere is one of zero length.
    Capsule(Capsule),
}

impl Obstacle {
    /// The signed distance from capsule `c` to this obstacle, the point of
    /// `c`'s axis where it is least, and the unit direction from that point
    /// toward the obstacle (moving `c` along it shrinks the distance).
    pub fn distance(&self, c: &Capsule) -> (f64, Vector3<f64>, Vector3<f64>) {
        match self {
            Obstacle::Plane(p) => {
                let (d, x) = capsule_plane(c, p);
                (d, x, -p.normal)
            }
            Obstacle::Cuboid(b) => {
                let (d, x) = capsule_cuboid(c, b);
                (d, x, toward_cuboid(&x, b))
            }
            Obstacle::Capsule(o) => {
                let (d, x, y) = capsule_capsule(c, o);
                (d, x, unit_or_z(y - x))
            }
        }
    }
}

fn unit_or_z(v: Vector3<f64>) -> Vector3<f64> {
    let n = v.norm();
    if n > 0.0 {
        v / n
    } else {
        Vector3::z()
    }
}

/// From `x` toward box `b`: to its nearest point when outside, deeper along
/// the nearest face's inward normal when inside.
fn toward_cuboid(x: &Vector3<f64>, b: &Cuboid) -> Vector3<f64> {
    let q = b.r.transpose() * (x - b.centre);
    let clamped = q.zip_map(&b.half, |v, h| v.clamp(-h, h));
    if clamped != q {
        return unit_or_z(b.r * (clamped - q));
    }
    let gap = b.half - q.abs();
    let i = gap.imin();
    let mut e = Vector3::zeros();
    e[i] = if q[i] >= 0.0 { -1.0 } else { 1.0 };
    b.r * e
}

/// What the closest pair is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Other {
    /// Another shape of the arm (its index).
    Shape(usize),
    /// An obstacle of the cell (its index).
    Obstacle(usize),
}

/// The closest pair of the arm, or of the arm and its cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    /// Their signed distance: negative is the depth of a contact.
    pub distance: f64,
    /// The arm's shape (its index).
    pub shape: usize,
    /// What it is closest to.
    pub other: Other,
    /// The point of the shape's axis where they are closest, world.
    pub point: Vector3<f64>,
    /// The unit direction from `point` toward the other: motion of `point`
    /// along it shrinks the distance.
    pub toward: Vector3<f64>,
    /// The other's closest point: of its axis for a shape, of its surface
    /// for an obstacle.
    pub other_point: Vector3<f64>,
}

/// An arm's collision geometry: its shapes, the pairs of them that are
/// checked, and the link pairs allowed to touch.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Collision {
    shapes: Vec<LinkShape>,
    allowed: Vec<[String; 2]>,
    pairs: Vec<[u8; 2]>,
    moving: Vec<u8>,
    /// Links whose collision geometry was not read (meshes).
    pub(crate) unread: Vec<String>,
}

fn invalid(field: String, value: impl Into<String>, allowed: impl Into<String>) -> ModelError {
    ModelError {
        field,
        value: value.into(),
        allowed: allowed.into(),
    }
}

impl Collision {
    /// The geometry of a chain of `dof` joints: `shapes` on its bodies, and
    /// the pairs of links (by the shapes' link names) allowed to touch.
    pub fn new(
        dof: usize,
        shapes: Vec<LinkShape>,
        allowed: Vec<[String; 2]>,
    ) -> Result<Collision, ModelError> {
        if shapes.len() > MAX_SHAPES {
            return Err(invalid(
                "collision".into(),
                format!("{} shapes", shapes.len()),
                format!("at most {MAX_SHAPES} (merge small ones into a larger capsule)"),
            ));
        }
        for (i, s) in shapes.iter().enumerate() {
            let field = |f: &str| format!("collision[{i}] (link `{}`) {f}", s.link);
            if s.body > dof {
                return Err(invalid(
                    field("body"),
                    s.body.to_string(),
                    format!("0 (the base) to {dof} (the body the last joint moves)"),
                ));
            }
            let c = &s.capsule;
            let sane = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite()) && v.norm() <= MAX_REACH;
            if !(sane(&c.a) && sane(&c.b)) {
                return Err(invalid(
                    field("a, b"),
                    format!("{:?}, {:?}", c.a.as_slice(), c.b.as_slice()),
                    format!("finite points within {MAX_REACH:e} length units of the body's origin"),
                ));
            }
            if !(c.radius.is_finite() && c.radius > 0.0 && c.radius <= MAX_REACH) {
                return Err(invalid(
                    field("radius"),
                    c.radius.to_string(),
                    "a finite radius above 0",
                ));
            }
        }
        let mut allowed = allowed;
        for (k, pair) in allowed.iter_mut().enumerate() {
            for name in pair.iter() {
                if !shapes.iter().any(|s| &s.link == name) {
                    let mut links: Vec<&str> = shapes.iter().map(|s| s.link.as_str()).collect();
                    links.dedup();
                    return Err(invalid(
                        format!("allowed_collisions[{k}]"),
                        format!("`{name}`"),
                        format!(
                            "a link that has a collision shape: {}",
                            links
                                .iter()
                                .map(|l| format!("`{l}`"))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ));
                }
            }
            pair.sort();
        }
        allowed.sort();
        allowed.dedup();
        let is_allowed = |x: &str, y: &str| {
            let key = if x <= y { [x, y] } else { [y, x] };
            allowed.iter().any(|p| p[0] == key[0] && p[1] == key[1])
        };
        let mut pairs = Vec::new();
        for i in 0..shapes.len() {
            for j in i + 1..shapes.len() {
                let (a, b) = (&shapes[i], &shapes[j]);
                if a.body.abs_diff(b.body) <= 1 || is_allowed(&a.link, &b.link) {
                    continue;
                }
                pairs.push([i as u8, j as u8]);
            }
        }
        let moving = (0..shapes.len())
            .filter(|&i| shapes[i].body > 0)
            .map(|i| i as u8)
            .collect();
        Ok(Collision {
            shapes,
            allowed,
            pairs,
            moving,
            unread: Vec::new(),
        })
    }

    /// No shapes: the arm's geometry is unknown, and nothing is checked.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// Links that have collision geometry rtik does not read (meshes): the
    /// arm is not checked there.
    pub fn unread(&self) -> &[String] {
        &self.unread
    }

    pub fn shapes(&self) -> &[LinkShape] {
        &self.shapes
    }

    /// The link pairs allowed to touch, each sorted, in order.
    pub fn allowed(&self) -> &[[String; 2]] {
        &self.allowed
    }

    /// The shape pairs checked against each other.
    pub fn pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.pairs.iter().map(|p| (p[0] as usize, p[1] as usize))
    }

    /// The shapes in the world, from the frames of the bodies; entries past
    /// the shapes are left as they were.
    pub fn place(&self, bodies: &BodyFrames, out: &mut WorldShapes) {
        for (s, w) in self.shapes.iter().zip(out.iter_mut()) {
            let f = &bodies[s.body];
            *w = Capsule {
                a: f.p + f.r * s.capsule.a,
                b: f.p + f.r * s.capsule.b,
                radius: s.capsule.radius,
            };
        }
    }

    /// The closest pair among the checked shape pairs and every moving
    /// shape to every obstacle; `None` when nothing is checked.
    pub fn closest(&self, world: &WorldShapes, obstacles: &[Obstacle]) -> Option<Closest> {
        let mut best: Option<Closest> = None;
        self.each(world, obstacles, &[], |c| {
            if best.is_none_or(|b| c.distance < b.distance) {
                best = Some(c);
            }
        });
        best
    }

    /// The pairs closer than `within`, nearest first, as many as `out`
    /// holds (the nearest of them); how many were written. Shape `i` and
    /// obstacle `k` are not a pair where bit `i` of `allowed[k]` is set.
    pub fn near_into(
        &self,
        world: &WorldShapes,
        obstacles: &[Obstacle],
        allowed: &[u32],
        within: f64,
        out: &mut [Closest],
    ) -> usize {
        let mut n = 0;
        self.each(world, obstacles, allowed, |c| {
            if c.distance >= within || out.is_empty() {
                return;
            }
            // Insert in order; the farthest falls off a full list.
            let mut k = n.min(out.len() - 1);
            if n == out.len() && c.distance >= out[k].distance {
                return;
            }
            while k > 0 && out[k - 1].distance > c.distance {
                out[k] = out[k - 1];
                k -= 1;
            }
            out[k] = c;
            n = (n + 1).min(out.len());
        });
        n
    }

    /// Every checked pair, in no promised order.
    fn each(
        &self,
        world: &WorldShapes,
        obstacles: &[Obstacle],
        allowed: &[u32],
        mut f: impl FnMut(Closest),
    ) {
        for p in &self.pairs {
            let (i, j) = (p[0] as usize, p[1] as usize);
            let (d, x, y) = capsule_capsule(&world[i], &world[j]);
            f(Closest {
                distance: d,
                shape: i,
                other: Other::Shape(j),
                point: x,
                toward: unit_or_z(y - x),
                other_point: y,
            });
        }
        for &i in &self.moving {
            let i = i as usize;
            for (k, o) in obstacles.iter().enumerate() {
                if allowed.get(k).is_some_and(|m| m & (1 << i) != 0) {
                    continue;
                }
                let (d, x, toward) = o.distance(&world[i]);
                f(Closest {
                    distance: d,
                    shape: i,
                    other: Other::Obstacle(k),
                    point: x,
                    toward,
                    other_point: x + toward * (d + world[i].radius),
                });
            }
        }
    }

    /// How a pair's distance changes with each joint at the posture `state`
    /// was computed at (its closest points held on their bodies, which is
    /// exact to first order while the axes are apart; an axis inside a box
    /// has a depth with kinks): `d(q + dq) ~ d + gradient . dq`.
    pub fn gradient(&self, state: &ChainState, c: &Closest) -> JointVector {
        let mut g = JointVector::zeros();
        // The point's velocity per joint, for a point on `body`: the joints
        // before it move it.
        let mut add = |body: usize, p: &Vector3<f64>, sign: f64| {
            for j in 0..body.min(state.dof) {
                let v = match state.kinds[j] {
                    JointKind::Revolute => state.axes[j].cross(&(p - state.origins[j])),
                    JointKind::Prismatic => state.axes[j],
                };
                g[j] += sign * c.toward.dot(&v);
            }
        };
        add(self.shapes[c.shape].body, &c.point, -1.0);
        if let Other::Shape(o) = c.other {
            add(self.shapes[o].body, &c.other_point, 1.0);
        }
        g
    }
}

impl Model {
    /// The shapes of the arm in the world at `q` (entries past its shapes
    /// are zero).
    pub fn world_shapes(&self, q: &JointVector) -> WorldShapes {
        let mut bodies = [Frame::IDENTITY; MAX_JOINTS + 1];
        self.forward_bodies_into(q, &mut ChainState::default(), &mut bodies);
        let mut world = [Capsule {
            a: Vector3::zeros(),
            b: Vector3::zeros(),
            radius: 0.0,
        }; MAX_SHAPES];
        self.collision.place(&bodies, &mut world);
        world
    }

    /// For each obstacle, the shapes that touch it at `q` (bit `i` for shape
    /// `i`): at home, the pairs a cell allows (a floor under the base).
    pub fn touching_obstacles_at(&self, q: &JointVector, obstacles: &[Obstacle]) -> Vec<u32> {
        let world = self.world_shapes(q);
        obstacles
            .iter()
            .map(|o| {
                self.collision
                    .moving
                    .iter()
                    .filter(|&&i| o.distance(&world[i as usize]).0 <= 0.0)
                    .fold(0u32, |m, &i| m | (1 << i))
            })
            .collect()
    }

    /// The link pairs that are checked and touch (distance 0 or less) at
    /// `q`, each sorted.
    pub fn touching_at(&self, q: &JointVector) -> Vec<[String; 2]> {
        let world = self.world_shapes(q);
        let shapes = self.collision.shapes();
        let mut out: Vec<[String; 2]> = self
            .collision
            .pairs()
            .filter(|&(i, j)| capsule_capsule(&world[i], &world[j]).0 <= 0.0)
            .map(|(i, j)| {
                let mut p = [shapes[i].link.clone(), shapes[j].link.clone()];
                p.sort();
                p
            })
            .collect();
        out.sort();
        out.dedup();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(link: &str, body: usize, a: [f64; 3], b: [f64; 3], radius: f64) -> LinkShape {
        LinkShape {
            link: link.into(),
            body,
            capsule: Capsule {
                a: a.into(),
                b: b.into(),
                radius,
            },
        }
    }

    #[test]
    fn neighbours_same_body_and_allowed_pairs_are_not_checked() {
        let shapes = vec![
            shape("l0", 0, [0.0; 3], [0.0, 0.0, 1.0], 0.1),
            shape("l1", 1, [0.0; 3], [0.0, 0.0, 1.0], 0.1),
            shape("l1b", 1, [0.0; 3], [1.0, 0.0, 0.0], 0.1),
            shape("l2", 2, [0.0; 3], [0.0, 0.0, 1.0], 0.1),
            shape("l3", 3, [0.0; 3], [0.0, 0.0, 1.0], 0.1),
        ];
        let c = Collision::new(3, shapes, vec![["l3".into(), "l1b".into()]]).unwrap();
        let pairs: Vec<_> = c.pairs().collect();
        // l0-l2, l0-l3, l1-l3 (l1b-l3 allowed); l1/l1b share a body; the rest neighbour.
        assert_eq!(pairs, vec![(0, 3), (0, 4), (1, 4)]);
        assert_eq!(c.allowed(), &[["l1b".to_string(), "l3".to_string()]]);
    }

    #[test]
    fn malformed_geometry_is_refused_with_what_is_allowed() {
        let bad_body = Collision::new(2, vec![shape("x", 3, [0.0; 3], [0.0; 3], 0.1)], vec![]);
        let e = bad_body.unwrap_err();
        assert_eq!(e.field, "collision[0] (link `x`) body");
        assert!(e.allowed.contains("0 (the base) to 2"), "{e}");
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e =
                Collision::new(1, vec![shape("x", 1, [0.0; 3], [0.0; 3], r)], vec![]).unwrap_err();
            assert!(e.field.ends_with("radius"), "{e}");
        }
        let e = Collision::new(
            1,
            vec![shape("x", 1, [f64::NAN, 0.0, 0.0], [0.0; 3], 1.0)],
            vec![],
        )
        .unwrap_err();
        assert!(e.field.ends_with("a, b"), "{e}");
        let e = Collision::new(
            1,
            vec![shape("x", 1, [0.0; 3], [0.0; 3], 1.0)],
            vec![["x".into(), "nowhere".into()]],
        )
        .unwrap_err();
        assert_eq!(e.value, "`nowhere`");
        assert!(e.allowed.contains("`x`"), "{e}");
        let many = (0..=MAX_SHAPES)
            .map(|i| shape(&format!("s{i}"), 0, [0.0; 3], [0.0; 3], 1.0))
            .collect();
        assert!(Collision::new(0, many, vec![]).is_err());
    }

    #[test]
    fn closest_is_the_least_of_a_brute_force_over_pairs_and_obstacles() {
        // Two bodies apart by two joints, one obstacle each kind.
        let shapes = vec![
            shape("base", 0, [0.0; 3], [0.0, 0.0, 0.3], 0.05),
            shape("mid", 1, [0.0; 3], [0.3, 0.0, 0.0], 0.05),
            shape("far", 2, [0.0, 0.2, 0.0], [0.0, 0.2, 0.4], 0.04),
        ];
        let c = Collision::new(2, shapes, vec![]).unwrap();
        let mut bodies = [Frame::IDENTITY; MAX_JOINTS + 1];
        bodies[1].p = Vector3::new(0.0, 0.0, 0.5);
        bodies[2] = Frame::rotation(&Vector3::x(), 0.4);
        bodies[2].p = Vector3::new(0.1, 0.0, 0.2);
        let mut world = [Capsule {
            a: Vector3::zeros(),
            b: Vector3::zeros(),
            radius: 0.0,
        }; MAX_SHAPES];
        c.place(&bodies, &mut world);
        let floor = Obstacle::Plane(Plane {
            normal: Vector3::z(),
            offset: -0.1,
        });
        let ball = Obstacle::Capsule(Capsule {
            a: Vector3::new(0.5, 0.0, 0.5),
            b: Vector3::new(0.5, 0.0, 0.5),
            radius: 0.1,
        });
        let obstacles = [floor, ball];
        let got = c.closest(&world, &obstacles).unwrap();
        // Brute force: the base (0) against the far shape (2), and shapes 1
        // and 2 against each obstacle.
        let mut want = vec![(capsule_capsule(&world[0], &world[2]).0, 0, Other::Shape(2))];
        for i in [1, 2] {
            for (k, o) in obstacles.iter().enumerate() {
                want.push((o.distance(&world[i]).0, i, Other::Obstacle(k)));
            }
        }
        let least = want
            .iter()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .copied()
            .unwrap();
        assert_eq!((got.distance, got.shape, got.other), least);
        // Moving the point along `toward` shrinks the distance.
        let moved = {
            let mut w = world[got.shape];
            w.a += got.toward * 1e-4;
            w.b += got.toward * 1e-4;
            w
        };
        let after = match got.other {
            Other::Shape(j) => capsule_capsule(&moved, &world[j]).0,
            Other::Obstacle(k) => obstacles[k].distance(&moved).0,
        };
        assert!(after < got.distance, "{after} !< {}", got.distance);
    }

    #[test]
    fn toward_a_box_points_in_from_outside_and_deeper_from_inside() {
        let b = Cuboid {
            centre: Vector3::zeros(),
            r: nalgebra::Matrix3::identity(),
            half: Vector3::new(1.0, 2.0, 3.0),
        };
        assert_eq!(
            toward_cuboid(&Vector3::new(3.0, 0.0, 0.0), &b),
            -Vector3::x()
        );
        // Inside, nearest the +x face: deeper is -x.
        assert_eq!(
            toward_cuboid(&Vector3::new(0.9, 0.0, 0.0), &b),
            -Vector3::x()
        );
        assert_eq!(
            toward_cuboid(&Vector3::new(0.0, -1.9, 0.0), &b),
            Vector3::y()
        );
    }
}
