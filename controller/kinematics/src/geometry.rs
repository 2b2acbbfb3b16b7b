//! Signed distances between the shapes a real-time collision check needs:
//! capsules (a segment swept by a sphere; a sphere is a capsule of zero
//! length), planes (half-spaces) and boxes, all in closed form.
//!
//! A distance is signed: positive apart, zero touching, negative the depth
//! by which the shapes overlap (exact for capsules and planes; for a box,
//! the depth of the segment's deepest point less the radius). Pure, and
//! no allocation: fit for the controller's tick.

use nalgebra::{Matrix3, Vector3};

/// A segment `a`-`b` swept by a sphere of `radius`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of its axis.
    pub a: Vector3<f64>,
    /// The other end (equal to `a`: a sphere).
    pub b: Vector3<f64>,
    /// Its radius, m.
    pub radius: f64,
}

/// The half-space `normal . x <= offset` (the solid side below the plane).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal, pointing out of the solid.
    pub normal: Vector3<f64>,
    /// `normal . x` on the plane.
    pub offset: f64,
}

/// A box: its centre, its axes (the columns of `r`, orthonormal) and its
/// half sizes along them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cuboid {
    /// Its centre.
    pub centre: Vector3<f64>,
    /// Its orientation (columns: its axes in the world).
    pub r: Matrix3<f64>,
    /// Half its size along each axis, m.
    pub half: Vector3<f64>,
}

/// The closest points of segments `p1`-`q1` and `p2`-`q2` (after Ericson,
/// Real-Time Collision Detection, 5.1.9; a degenerate segment is a point).
pub fn closest_points(
    p1: &Vector3<f64>,
    q1: &Vector3<f64>,
    p2: &Vector3<f64>,
    q2: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    const EPS: f64 = 1e-18;
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            // Parallel: any s; take 0 and let t decide.
            let mut s = if denom > EPS * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    (p1 + d1 * s, p2 + d2 * t)
}

/// The signed distance between two capsules, and the closest points of
/// their axes.
pub fn capsule_capsule(x: &Capsule, y: &Capsule) -> (f64, Vector3<f64>, Vector3<f64>) {
    let (cx, cy) = closest_points(&x.a, &x.b, &y.a, &y.b);
    ((cx - cy).norm() - x.radius - y.radius, cx, cy)
}

/// The signed distance from a capsule to a half-space, and the point of
/// its axis nearest the plane.
pub fn capsule_plane(x: &Capsule, p: &Plane) -> (f64, Vector3<f64>) {
    let (da, db) = (p.normal.dot(&x.a) - p.offset, p.normal.dot(&x.b) - p.offset);
    if da <= db {
        (da - x.radius, x.a)
    } else {
        (db - x.radius, x.b)
    }
}

/// The signed distance from point `q` (in the box's frame) to a box of half
/// sizes `h` centred at the origin.
fn point_box_local(q: &Vector3<f64>, h: &Vector3<f64>) -> f64 {
    let d = q.abs() - h;
    let outside = d.map(|v| v.max(0.0)).norm();
    let inside = d.x.max(d.y).max(d.z).min(0.0);
    outside + inside
}

/// The signed distance from a capsule to a box, and the point of its axis
/// nearest the box. Exact: in the box's frame, the squared distance of a
/// point outside is a sum over the axes of `max(|x_i| - h_i, 0)^2`, which
/// along the segment is a quadratic between the points where it crosses a
/// face's plane; a segment that reaches inside takes its depth,
/// `max_i(|x_i| - h_i)`, piecewise linear, at one of its kinks.
pub fn capsule_cuboid(x: &Capsule, c: &Cuboid) -> (f64, Vector3<f64>) {
    let rt = c.r.transpose();
    let (a, b) = (rt * (x.a - c.centre), rt * (x.b - c.centre));
    let (d, t) = segment_box(&a, &(b - a), &c.half);
    (d - x.radius, x.a + (x.b - x.a) * t)
}

/// The signed distance of the segment `a + t d`, `t` in [0, 1], to the box
/// of half sizes `h` at the origin, and the `t` where it is least.
fn segment_box(a: &Vector3<f64>, d: &Vector3<f64>, h: &Vector3<f64>) -> (f64, f64) {
    // Where the segment crosses a face's plane: the squared distance is one
    // quadratic between two of these.
    let mut cuts = [0.0f64; 8];
    let mut n = 1;
    for i in 0..3 {
        if d[i] != 0.0 {
            for s in [-h[i], h[i]] {
                let t = (s - a[i]) / d[i];
                if t > 0.0 && t < 1.0 {
                    cuts[n] = t;
                    n += 1;
                }
            }
        }
    }
    cuts[n] = 1.0;
    n += 1;
    cuts[..n].sort_unstable_by(f64::total_cmp);
    let (mut best, mut best_t) = (f64::INFINITY, 0.0);
    for k in 0..n - 1 {
        let (t0, t1) = (cuts[k], cuts[k + 1]);
        let mid = 0.5 * (t0 + t1);
        // Each axis beyond a face all along this piece adds its square.
        let (mut qa, mut qb, mut qc) = (0.0, 0.0, 0.0);
        for i in 0..3 {
            let xm = a[i] + d[i] * mid;
            let s = if xm > h[i] {
                h[i]
            } else if xm < -h[i] {
                -h[i]
            } else {
                continue;
            };
            let e = a[i] - s;
            qa += d[i] * d[i];
            qb += 2.0 * d[i] * e;
            qc += e * e;
        }
        let t = if qa > 0.0 {
            (-qb / (2.0 * qa)).clamp(t0, t1)
        } else {
            t0
        };
        let v = ((qa * t + qb) * t + qc).max(0.0);
        if v < best {
            (best, best_t) = (v, t);
        }
    }
    if best > 0.0 {
        return (best.sqrt(), best_t);
    }
    // The segment reaches the box: its deepest point is at a kink of the
    // depth, where an axis's |x_i| turns (x_i = 0) or two axes' depths
    // cross, or at an end.
    let mut deepest = (point_box_local(a, h), 0.0);
    let mut try_t = |t: f64| {
        if (0.0..=1.0).contains(&t) {
            let v = point_box_local(&(a + d * t), h);
            if v < deepest.0 {
                deepest = (v, t);
            }
        }
    };
    try_t(1.0);
    for i in 0..3 {
        if d[i] != 0.0 {
            try_t(-a[i] / d[i]);
        }
        for j in i + 1..3 {
            // s_i x_i - h_i = s_j x_j - h_j, for each pair of signs.
            for (si, sj) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                let den = si * d[i] - sj * d[j];
                if den != 0.0 {
                    try_t((h[i] - h[j] - si * a[i] + sj * a[j]) / den);
                }
            }
        }
    }
    deepest
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * rng.next_f64()
    }

    fn random_point(rng: &mut SplitMix64) -> Vector3<f64> {
        v(
            uniform(rng, -1.0, 1.0),
            uniform(rng, -1.0, 1.0),
            uniform(rng, -1.0, 1.0),
        )
    }

    /// The distance of two segments by brute force: the finer of a grid of
    /// both and of each point of one against the other's exact line
    /// distance (an independent check, slow and simple).
    fn brute_segments(
        p1: &Vector3<f64>,
        q1: &Vector3<f64>,
        p2: &Vector3<f64>,
        q2: &Vector3<f64>,
    ) -> f64 {
        let n = 400;
        let point_segment = |x: &Vector3<f64>, p: &Vector3<f64>, q: &Vector3<f64>| {
            let d = q - p;
            let l = d.dot(&d);
            let t = if l > 0.0 {
                ((x - p).dot(&d) / l).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (x - (p + d * t)).norm()
        };
        let mut best = f64::INFINITY;
        for i in 0..=n {
            let s = i as f64 / n as f64;
            best = best.min(point_segment(&(p1 + (q1 - p1) * s), p2, q2));
            best = best.min(point_segment(&(p2 + (q2 - p2) * s), p1, q1));
        }
        best
    }

    #[test]
    fn segment_distances_agree_with_brute_force_and_known_cases() {
        // Crossing at right angles, 1 apart.
        let (a, b) = closest_points(
            &v(-1., 0., 0.),
            &v(1., 0., 0.),
            &v(0., -1., 1.),
            &v(0., 1., 1.),
        );
        assert!(((a - b).norm() - 1.0).abs() < 1e-15);
        // Parallel, overlapping: 2 apart.
        let (a, b) = closest_points(
            &v(0., 0., 0.),
            &v(1., 0., 0.),
            &v(0.5, 2., 0.),
            &v(3., 2., 0.),
        );
        assert!(((a - b).norm() - 2.0).abs() < 1e-15);
        // Points.
        let (a, b) = closest_points(
            &v(0., 0., 0.),
            &v(0., 0., 0.),
            &v(3., 4., 0.),
            &v(3., 4., 0.),
        );
        assert_eq!((a - b).norm(), 5.0);
        let mut rng = SplitMix64::new(7);
        for k in 0..300 {
            let (p1, q1, p2, mut q2) = (
                random_point(&mut rng),
                random_point(&mut rng),
                random_point(&mut rng),
                random_point(&mut rng),
            );
            // Some nearly parallel and some degenerate pairs too.
            if k % 5 == 0 {
                q2 = p2 + (q1 - p1) * 0.7 + v(1e-9, 0., 0.);
            }
            if k % 7 == 0 {
                q2 = p2;
            }
            let (a, b) = closest_points(&p1, &q1, &p2, &q2);
            let exact = (a - b).norm();
            let brute = brute_segments(&p1, &q1, &p2, &q2);
            // The grid can only be farther (but for rounding: nearly
            // parallel segments lose digits, to well under a nanometre);
            // at 1/400 of a segment of up to 3.5 m, no more than 1e-2.
            assert!(exact <= brute + 1e-9, "{k}: {exact} > {brute}");
            assert!(brute - exact < 1e-2, "{k}: {exact} vs {brute}");
        }
    }

    #[test]
    fn capsules_and_planes_give_signed_distances() {
        let x = Capsule {
            a: v(0., 0., 1.),
            b: v(0., 0., 3.),
            radius: 0.1,
        };
        let y = Capsule {
            a: v(1., -1., 2.),
            b: v(1., 1., 2.),
            radius: 0.2,
        };
        let (d, cx, cy) = capsule_capsule(&x, &y);
        assert!((d - 0.7).abs() < 1e-15, "{d}");
        assert_eq!((cx, cy), (v(0., 0., 2.), v(1., 0., 2.)));
        let deep = Capsule { radius: 0.9, ..y };
        assert!(
            (capsule_capsule(&x, &deep).0 + 0.0).abs() < 1e-15,
            "touching"
        );
        let floor = Plane {
            normal: v(0., 0., 1.),
            offset: 0.0,
        };
        let (d, at) = capsule_plane(&x, &floor);
        assert!((d - 0.9).abs() < 1e-15);
        assert_eq!(at, x.a);
        let sunk = Capsule {
            a: v(0., 0., -0.05),
            ..x
        };
        assert!((capsule_plane(&sunk, &floor).0 + 0.15).abs() < 1e-15);
    }

    #[test]
    fn capsule_to_box_agrees_with_brute_force_inside_and_out() {
        let mut rng = SplitMix64::new(11);
        for k in 0..200 {
            let axis = random_point(&mut rng).normalize();
            let r = crate::frame::rotation_matrix(&axis, uniform(&mut rng, -3.0, 3.0));
            let c = Cuboid {
                centre: random_point(&mut rng) * 0.5,
                r,
                half: v(
                    uniform(&mut rng, 0.05, 0.5),
                    uniform(&mut rng, 0.05, 0.5),
                    uniform(&mut rng, 0.05, 0.5),
                ),
            };
            let x = Capsule {
                a: random_point(&mut rng),
                b: random_point(&mut rng),
                radius: uniform(&mut rng, 0.0, 0.1),
            };
            let (d, at) = capsule_cuboid(&x, &c);
            let rt = c.r.transpose();
            let n = 20_000;
            let brute = (0..=n)
                .map(|i| {
                    let p = x.a + (x.b - x.a) * (i as f64 / n as f64);
                    point_box_local(&(rt * (p - c.centre)), &c.half)
                })
                .fold(f64::INFINITY, f64::min)
                - x.radius;
            assert!(d <= brute + 1e-12, "{k}: {d} > {brute}");
            assert!(brute - d < 2e-4, "{k}: {d} vs {brute}");
            // The point it names is that far (less the radius).
            let at_d = point_box_local(&(rt * (at - c.centre)), &c.half) - x.radius;
            assert!((at_d - d).abs() < 1e-12);
        }
        // A point of the box's face, from outside, along its axis.
        let unit = Cuboid {
            centre: v(0., 0., 0.),
            r: Matrix3::identity(),
            half: v(1., 1., 1.),
        };
        let x = Capsule {
            a: v(3., 0., 0.),
            b: v(2., 0., 0.),
            radius: 0.5,
        };
        let (d, at) = capsule_cuboid(&x, &unit);
        assert!((d - 0.5).abs() < 1e-12, "{d}");
        assert_eq!(at, v(2., 0., 0.));
        // A corner: sqrt(3) from (2, 2, 2).
        let x = Capsule {
            a: v(2., 2., 2.),
            b: v(2., 2., 2.),
            radius: 0.0,
        };
        assert!((capsule_cuboid(&x, &unit).0 - 3f64.sqrt()).abs() < 1e-12);
        // Through it: the depth at its centre.
        let x = Capsule {
            a: v(-2., 0.2, 0.),
            b: v(2., 0.2, 0.),
            radius: 0.1,
        };
        let (d, at) = capsule_cuboid(&x, &unit);
        assert!((d + 0.9).abs() < 1e-12, "{d}");
        assert!(at.x.abs() <= 0.8 + 1e-12, "{at:?}");
        // Inside: the depth to the nearest face.
        let x = Capsule {
            a: v(0.9, 0., 0.),
            b: v(0.9, 0., 0.),
            radius: 0.0,
        };
        assert!((capsule_cuboid(&x, &unit).0 + 0.1).abs() < 1e-12);
    }
}
