//! rtik's closed-form distances beside parry3d's `query::distance` on the
//! same shapes: the time per call (median of 7 runs of 200,000 calls) and
//! the largest difference in value (parry gives 0 for shapes that overlap,
//! rtik a negative depth: compared where both are apart).

use std::hint::black_box;
use std::time::Instant;

use nalgebra::Vector3;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::distance;
use parry3d_f64::shape::{Capsule as PCapsule, Cuboid as PCuboid, HalfSpace};
use rtik_kinematics::geometry::{capsule_capsule, capsule_cuboid, capsule_plane};

#[path = "../../benches/cell.rs"]
mod cell;

fn v(p: &Vector3<f64>) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

/// Nanoseconds per call of `f`, the median of 7 runs.
fn time(mut f: impl FnMut() -> f64) -> f64 {
    const CALLS: u32 = 200_000;
    let mut runs: Vec<f64> = (0..7)
        .map(|_| {
            let t = Instant::now();
            let mut sink = 0.0;
            for _ in 0..CALLS {
                sink += f();
            }
            black_box(sink);
            t.elapsed().as_nanos() as f64 / f64::from(CALLS)
        })
        .collect();
    runs.sort_by(f64::total_cmp);
    runs[3]
}

fn main() {
    let (caps, floor, table) = cell::cell();
    let r = table.r;
    let id = Pose::identity();
    let pcaps: Vec<PCapsule> = caps
        .iter()
        .map(|c| PCapsule::new(v(&c.a), v(&c.b), c.radius))
        .collect();
    // parry: the solid is {x | n . x <= 0}, n pointing out of it.
    let phalf = HalfSpace::new(Vector::new(0.0, 0.0, 1.0));
    let rot = parry3d_f64::math::Rotation::from_mat3(&parry3d_f64::math::Matrix::from_cols(
        v(&r.column(0).into()),
        v(&r.column(1).into()),
        v(&r.column(2).into()),
    ));
    let table_pose = Pose::from_parts(v(&table.centre), rot);
    let pbox = PCuboid::new(v(&table.half));

    // Values first: the same distances where the shapes are apart.
    let mut worst = [0.0f64; 3];
    for i in 0..caps.len() {
        for j in i + 1..caps.len() {
            let ours = capsule_capsule(&caps[i], &caps[j]).0;
            let theirs = distance(&id, &pcaps[i], &id, &pcaps[j]).unwrap();
            if ours > 0.0 {
                worst[0] = worst[0].max((ours - theirs).abs());
            }
        }
        let ours = capsule_plane(&caps[i], &floor).0;
        let theirs = distance(&id, &pcaps[i], &id, &phalf).unwrap();
        if ours > 0.0 {
            worst[1] = worst[1].max((ours - theirs).abs());
        }
        let ours = capsule_cuboid(&caps[i], &table).0;
        let theirs = distance(&id, &pcaps[i], &table_pose, &pbox).unwrap();
        if ours > 0.0 {
            worst[2] = worst[2].max((ours - theirs).abs());
        }
    }

    let (a, b) = (&caps[0], &caps[1]);
    let (pa, pb) = (&pcaps[0], &pcaps[1]);
    let rows = [
        (
            "capsule to capsule",
            time(|| capsule_capsule(black_box(a), black_box(b)).0),
            time(|| distance(&id, black_box(pa), &id, black_box(pb)).unwrap()),
            worst[0],
        ),
        (
            "capsule to plane",
            time(|| capsule_plane(black_box(a), black_box(&floor)).0),
            time(|| distance(&id, black_box(pa), &id, black_box(&phalf)).unwrap()),
            worst[1],
        ),
        (
            "capsule to box",
            time(|| capsule_cuboid(black_box(a), black_box(&table)).0),
            time(|| distance(&id, black_box(pa), &table_pose, black_box(&pbox)).unwrap()),
            worst[2],
        ),
    ];
    let arm_ours = time(|| cell::pass(black_box(&caps), &floor, &table));
    let arm_parry = time(|| {
        let mut min = f64::INFINITY;
        for i in 0..pcaps.len() {
            for j in i + 2..pcaps.len() {
                min = min.min(distance(&id, &pcaps[i], &id, &pcaps[j]).unwrap());
            }
            min = min.min(distance(&id, &pcaps[i], &id, &phalf).unwrap());
            min = min.min(distance(&id, &pcaps[i], &table_pose, &pbox).unwrap());
        }
        min
    });
    println!("| pair | rtik (ns) | parry3d-f64 0.26 (ns) | largest difference where apart (m) |");
    println!("|---|---|---|---|");
    for (name, ours, theirs, diff) in rows {
        println!("| {name} | {ours:.1} | {theirs:.1} | {diff:.1e} |");
    }
    println!(
        "| 10 capsules: 36 pairs, each to a floor and a box | {:.0} | {:.0} | |",
        arm_ours, arm_parry
    );
}
