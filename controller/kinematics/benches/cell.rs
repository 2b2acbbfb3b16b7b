//! The shapes the distance benches time (`kinematics.rs` and, beside
//! parry3d, `compare-parry`): 10 capsules about an arm's size, a floor and
//! a tilted table.

use nalgebra::Vector3;
use rtik_kinematics::geometry::{
    capsule_capsule, capsule_cuboid, capsule_plane, Capsule, Cuboid, Plane,
};
use rtik_kinematics::rng::SplitMix64;

/// The capsules, the floor and the table.
pub fn cell() -> (Vec<Capsule>, Plane, Cuboid) {
    let mut rng = SplitMix64::new(3);
    let mut point = || {
        Vector3::new(
            rng.next_f64() - 0.5,
            rng.next_f64() - 0.5,
            rng.next_f64() * 1.2,
        )
    };
    let capsules = (0..10)
        .map(|_| Capsule {
            a: point(),
            b: point(),
            radius: 0.06,
        })
        .collect();
    let floor = Plane {
        normal: Vector3::z(),
        offset: 0.0,
    };
    let r = rtik_kinematics::frame::rotation_matrix(&Vector3::new(0.3, 0.2, 1.0).normalize(), 0.4);
    let table = Cuboid {
        centre: Vector3::new(0.6, 0.0, 0.2),
        r,
        half: Vector3::new(0.3, 0.5, 0.02),
    };
    (capsules, floor, table)
}

/// The least distance of the cell: every pair of capsules but neighbours
/// (36 of 10), and each to the floor and the table, about what a 7-joint
/// arm in a cell asks.
pub fn pass(caps: &[Capsule], floor: &Plane, table: &Cuboid) -> f64 {
    let mut min = f64::INFINITY;
    for i in 0..caps.len() {
        for j in i + 2..caps.len() {
            min = min.min(capsule_capsule(&caps[i], &caps[j]).0);
        }
        min = min.min(capsule_plane(&caps[i], floor).0);
        min = min.min(capsule_cuboid(&caps[i], table).0);
    }
    min
}
