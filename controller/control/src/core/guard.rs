//! The collision guard: motion that slows near the arm itself and the cell,
//! and stops before contact.
//!
//! Two layers, every tick, in every mode:
//!
//! 1. **The reference slows** (as MoveIt Servo does, but per component):
//!    for each of the nearest pairs, the part of the reference's step that
//!    shrinks their distance is held to the speed from which braking at
//!    half the joints' deceleration stops at the stop distance,
//!    `sqrt(2 a (d - stop))`, so motion slows sooner the faster it goes and
//!    comes to rest on the stop distance; the rest of the step is kept. A
//!    step away, or along, is untouched.
//! 2. **The output can always stop** (a shield): the commanded state the
//!    output stage proposes is taken only if braking from it, each joint at
//!    its acceleration and jerk limits, keeps every near pair at or beyond
//!    the stop distance (to first order, over the whole braking envelope);
//!    otherwise the output brakes from the state before, which was checked
//!    the same way a tick ago. So the arm comes to rest short of the stop
//!    distance from any speed, within every joint limit.
//!
//! Allocation-free in the tick: the obstacles are set outside it.

use rtik_kinematics::{
    BodyFrames, ChainState, Closest, Frame, JointVector, Model, Obstacle, WorldShapes, MAX_JOINTS,
    MAX_OBSTACLES, MAX_SHAPES,
};

use crate::smoother::MotionLimits;

/// The pairs each layer looks at: the nearest this many.
const NEAR: usize = 8;

/// Ticks in a row a goal is held back by the guard, at rest, before it is
/// declared unreachable without contact.
pub(super) const HELD_TICKS: u64 = 50;

/// Whether the guard runs (in [`crate::CoreConfig::default`]: not yet; the
/// controller's `--collision` turns it on), and
/// where motion near a contact stops, in the model's length units (`None`:
/// from the arm's size, [`GuardDistances::of`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollisionConfig {
    pub enabled: bool,
    pub stop_distance: Option<f64>,
}

/// The distances in force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardDistances {
    /// No pair comes nearer than this.
    pub stop: f64,
}

impl GuardDistances {
    /// The configured one, or a fiftieth of half the arm's reach (the
    /// Panda: 1.4 cm; the seed arm: 0.56 of its units).
    pub fn of(model: &Model, cfg: &CollisionConfig) -> GuardDistances {
        let stop = cfg.stop_distance.unwrap_or(model.length_scale() / 50.0);
        GuardDistances { stop }
    }
}

/// The guard's state and scratch space.
pub(super) struct Guard {
    enabled: bool,
    pub(super) distances: GuardDistances,
    /// A bound on any shape point's distance from any joint axis: the
    /// chain's length and the farthest a shape reaches from its body.
    lever: f64,
    obstacles: Vec<Obstacle>,
    /// Per obstacle, the shapes allowed to touch it: those that do at home.
    allowed: Vec<u32>,
    state: ChainState,
    bodies: BodyFrames,
    world: WorldShapes,
    near: [Closest; NEAR],
    /// The closest pair at the commanded posture, after the last tick.
    pub(super) closest: Option<Closest>,
    /// Ticks the shield braked, and times it began to.
    pub(super) braking: bool,
    pub(super) stops: u64,
    /// The reference was slowed this tick.
    pub(super) slowed: bool,
    /// A goal stopped short of a contact (until the next motion).
    pub(super) blocked: bool,
    /// The cell's version: 0 with none, one more with each taken.
    pub(super) scene_version: u64,
    /// Ticks in a row a goal's motion was slowed or braked.
    pub(super) held: u64,
}

/// How far a joint moving at `v` with acceleration `a` travels before it is
/// at rest, braking at `amax` and `jmax` (an upper bound; signed, along its
/// motion).
pub(super) fn stop_travel(v: f64, a: f64, amax: f64, jmax: f64) -> f64 {
    let dir = if v != 0.0 { v.signum() } else { a.signum() };
    let (v, a) = (v.abs(), a * dir);
    // While an acceleration along the motion is taken out, the joint
    // speeds up a little more.
    let (x0, v1) = if a > 0.0 {
        let t = a / jmax;
        (v * t + 0.5 * a * t * t, v + 0.5 * a * t)
    } else {
        (0.0, v)
    };
    dir * (x0 + v1 * v1 / (2.0 * amax) + v1 * amax / (2.0 * jmax))
}

impl Guard {
    pub(super) fn new(model: &Model, cfg: &CollisionConfig) -> Guard {
        let blank = Closest {
            distance: f64::INFINITY,
            shape: 0,
            other: rtik_kinematics::Other::Shape(0),
            point: Default::default(),
            toward: Default::default(),
            other_point: Default::default(),
        };
        let extent = model
            .collision()
            .shapes()
            .iter()
            .map(|s| s.capsule.a.norm().max(s.capsule.b.norm()))
            .fold(0.0, f64::max);
        Guard {
            enabled: cfg.enabled,
            distances: GuardDistances::of(model, cfg),
            lever: model.reach() + extent,
            obstacles: Vec::with_capacity(MAX_OBSTACLES),
            allowed: Vec::with_capacity(MAX_OBSTACLES),
            state: ChainState::default(),
            bodies: [Frame::IDENTITY; MAX_JOINTS + 1],
            world: [rtik_kinematics::geometry::Capsule {
                a: Default::default(),
                b: Default::default(),
                radius: 0.0,
            }; MAX_SHAPES],
            near: [blank; NEAR],
            closest: None,
            braking: false,
            stops: 0,
            slowed: false,
            blocked: false,
            scene_version: 0,
            held: 0,
        }
    }

    /// The cell's obstacles (outside the tick: it copies them). A shape of
    /// the first moving body that touches one at the model's home posture
    /// (a floor or table under the base, which the first link's post
    /// reaches) may touch it; one further out refuses the cell (an
    /// obstacle through the arm), naming both.
    pub(super) fn set_obstacles(
        &mut self,
        model: &Model,
        obstacles: &[Obstacle],
        names: &[String],
    ) -> Result<(), String> {
        if obstacles.len() > MAX_OBSTACLES {
            return Err(format!(
                "{} obstacles: at most {MAX_OBSTACLES}",
                obstacles.len()
            ));
        }
        let touching = model.touching_obstacles_at(&model.home(), obstacles);
        let shapes = model.collision().shapes();
        for (k, mask) in touching.iter().enumerate() {
            if let Some(i) = (0..shapes.len()).find(|&i| mask & (1 << i) != 0 && shapes[i].body > 1)
            {
                return Err(format!(
                    "obstacle `{}` overlaps link `{}` at the home posture (all joints at 0): an obstacle may touch only the base and the first link; move or shrink it",
                    names.get(k).map_or("?", |n| n.as_str()),
                    shapes[i].link
                ));
            }
        }
        self.obstacles.clear();
        self.obstacles.extend_from_slice(obstacles);
        self.allowed = touching;
        self.scene_version += 1;
        Ok(())
    }

    /// Per obstacle, the shapes allowed to touch it (bit `i`: shape `i`).
    pub(super) fn allowed(&self) -> &[u32] {
        &self.allowed
    }

    pub(super) fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    fn active(&self, model: &Model) -> bool {
        self.enabled && !model.collision().is_empty()
    }

    /// Whether the guard checks this model (on, and it has shapes).
    pub(super) fn checks(&self, model: &Model) -> bool {
        self.active(model)
    }

    /// Each joint's travel braking from `(qd, qdd)`, and how far the arcs
    /// the points sweep over it leave the straight line: a point's second
    /// derivative along the joints is at most its lever, so over a travel
    /// `dq` it leaves the line by at most `lever * |dq|_1^2 / 2`.
    fn envelope(
        &self,
        model: &Model,
        limits: &MotionLimits,
        qd: &JointVector,
        qdd: &JointVector,
    ) -> (JointVector, f64) {
        let mut travel = JointVector::zeros();
        for j in 0..model.dof() {
            travel[j] = stop_travel(qd[j], qdd[j], limits.acceleration[j], limits.jerk[j]);
        }
        let spread: f64 = (0..model.dof()).map(|j| travel[j].abs()).sum();
        (travel, 0.5 * self.lever * spread * spread)
    }

    /// The nearest pairs at `q`, nearest first; how many.
    fn look(&mut self, model: &Model, q: &JointVector) -> usize {
        model.forward_bodies_into(q, &mut self.state, &mut self.bodies);
        model.collision().place(&self.bodies, &mut self.world);
        model.collision().near_into(
            &self.world,
            &self.obstacles,
            &self.allowed,
            f64::INFINITY,
            &mut self.near,
        )
    }

    /// Layer 1: holds the parts of the reference's step from `from` to `q`
    /// that shrink the distance of a near pair to the braking speed:
    /// `per_joint`, each joint's motion that does (a jog, a joint
    /// move: no joint moves that was not asked to); otherwise the step's
    /// component along the distance's gradient (a twist, a Cartesian path:
    /// the motion along the obstacle goes on). Whether it changed the step.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn slow_step(
        &mut self,
        model: &Model,
        limits: &MotionLimits,
        period_s: f64,
        output: (&JointVector, &JointVector),
        from: &JointVector,
        q: &mut JointVector,
        per_joint: bool,
    ) -> bool {
        if !self.active(model) {
            return false;
        }
        let (_, bend) = self.envelope(model, limits, output.0, output.1);
        let n = self.look(model, from);
        let stop = self.distances.stop;
        let mut dq = *q - *from;
        let mut changed = false;
        // Two sweeps: a later pair's correction can undo an earlier one's.
        for _ in 0..2 {
            for k in 0..n {
                let c = self.near[k];
                let g = model.collision().gradient(&self.state, &c);
                let gg = g.dot(&g);
                let rate = g.dot(&dq);
                if gg <= 1e-18 || rate >= 0.0 {
                    continue;
                }
                // No faster toward it than braking along the step can stop
                // short of the stop distance (at half the deceleration the
                // joints' limits give it, and the output's arcs allowed
                // for), and near it, slower still.
                let arcs = match c.other {
                    rtik_kinematics::Other::Shape(_) => 2.0 * bend,
                    rtik_kinematics::Other::Obstacle(_) => bend,
                };
                let room = (c.distance - stop - arcs).max(0.0);
                let scale = (0..model.dof())
                    .filter(|&j| dq[j] != 0.0)
                    .map(|j| limits.acceleration[j] * period_s / dq[j].abs())
                    .fold(f64::INFINITY, f64::min);
                let decel = 0.5 * (-rate / period_s) * scale;
                let allowed = (2.0 * decel * room).sqrt() * period_s;
                if -rate <= allowed {
                    continue;
                }
                if per_joint {
                    // Only the joints that close the distance, by one
                    // factor, so that the rest of the step stays as asked.
                    let (mut closing, mut opening) = (0.0, 0.0);
                    for j in 0..model.dof() {
                        let r = g[j] * dq[j];
                        if r < 0.0 {
                            closing += r;
                        } else {
                            opening += r;
                        }
                    }
                    let f = ((-allowed - opening) / closing).clamp(0.0, 1.0);
                    for j in 0..model.dof() {
                        if g[j] * dq[j] < 0.0 {
                            dq[j] *= f;
                        }
                    }
                } else {
                    dq -= g * ((rate + allowed) / gg);
                }
                changed = true;
            }
        }
        if changed {
            *q = *from + dq;
            model.clamp(q);
        }
        changed
    }

    /// Layer 2: whether braking from the commanded state `(q, qd, qdd)`
    /// keeps every near pair at or beyond the stop distance, or, for a pair
    /// nearer already (being left), brings it no nearer. Records the
    /// closest pair at `q`.
    pub(super) fn can_stop(
        &mut self,
        model: &Model,
        limits: &MotionLimits,
        q: &JointVector,
        qd: &JointVector,
        qdd: &JointVector,
    ) -> bool {
        if !self.active(model) {
            self.closest = None;
            return true;
        }
        let n = self.look(model, q);
        self.closest = (n > 0).then(|| self.near[0]);
        let (travel, bend) = self.envelope(model, limits, qd, qdd);
        let stop = self.distances.stop;
        (0..n).all(|k| {
            let c = self.near[k];
            let g = model.collision().gradient(&self.state, &c);
            // The braking envelope: each joint anywhere between here and
            // its stop; to first order the distance is least at a corner.
            let worst: f64 = (0..model.dof()).map(|j| (g[j] * travel[j]).min(0.0)).sum();
            // A pair of the arm's own shapes has two points on arcs.
            let arcs = match c.other {
                rtik_kinematics::Other::Shape(_) => 2.0 * bend,
                rtik_kinematics::Other::Obstacle(_) => bend,
            };
            // (A pair whose distance the joints cannot change has a
            // gradient of rounding size: not closing.)
            c.distance + worst - arcs >= stop || worst >= -1e-12 * self.lever
        })
    }

    /// The closest pair at `q`, for the record (after a brake).
    pub(super) fn measure(&mut self, model: &Model, q: &JointVector) {
        if self.active(model) {
            let n = self.look(model, q);
            self.closest = (n > 0).then(|| self.near[0]);
        } else {
            self.closest = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stop_travel_bounds_a_simulated_brake() {
        // Brake a joint with a jerk-limited profile by small steps and
        // compare the distance with the bound.
        let (amax, jmax) = (10.0, 500.0);
        for (v, a) in [
            (1.0, 0.0),
            (1.0, 8.0),
            (1.0, -8.0),
            (-2.0, 5.0),
            (0.0, 3.0),
            (0.3, 10.0),
        ] {
            let (mut x, mut vv, mut aa) = (0.0f64, v, a);
            let dt = 1e-6;
            let dir = if v != 0.0 {
                f64::signum(v)
            } else {
                f64::signum(a)
            };
            for _ in 0..10_000_000 {
                // Jerk toward -amax along the motion, then hold it.
                let target = -amax * dir;
                let j = ((target - aa) / dt).clamp(-jmax, jmax);
                aa += j * dt;
                let before = vv;
                vv += aa * dt;
                x += vv * dt;
                if before * vv <= 0.0 && before != 0.0 || (vv == 0.0 && aa * dir <= 0.0) {
                    break;
                }
            }
            let bound = stop_travel(v, a, amax, jmax);
            assert!(
                bound * dir >= x * dir - 1e-6,
                "v {v} a {a}: bound {bound} < travel {x}"
            );
            // Not wildly loose either: within 25% + a hair.
            assert!(
                bound * dir <= x.abs() * 1.25 + 1e-4,
                "v {v} a {a}: bound {bound} vs {x}"
            );
        }
    }
}
