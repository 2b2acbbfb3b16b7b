//! The figures of `robot` from a [`Capture`](rtik_client::Capture):
//! the measured joints against the commanded ones at the same instant, the
//! measured tip (FK of the measured joints) against a reference path, the
//! gaps in the joint-state stream and the stalls they show. Pure functions
//! of the recorded samples; the scenario itself is in [`super::robot`].

use rtik_shared_types::{JointCommand, JointState};

use super::track::Reference;
use crate::stall::StallLog;

/// The commanded positions for the time `t_ns`: each command's `q` is the
/// setpoint for its deadline plus one period (the time its setpoint is for
/// on the wall clock, as `track` takes it), linearly interpolated between
/// consecutive commands. `None` outside the commands' span.
#[derive(Clone, Debug)]
pub struct Setpoints {
    n: usize,
    t_ns: Vec<u64>,
    q: Vec<f64>,
}

impl Setpoints {
    /// From the commands in the order received (`n` joints each).
    pub fn new(commands: &[JointCommand], n: usize, period_ns: u64) -> Setpoints {
        let mut t_ns = Vec::with_capacity(commands.len());
        let mut q = Vec::with_capacity(commands.len() * n);
        for c in commands {
            let t = c.deadline_ns + period_ns;
            // A controller's deadlines only go forward; anything else (a
            // restarted controller) starts a new series: keep the newest.
            if t_ns.last().is_some_and(|&l| t <= l) {
                t_ns.clear();
                q.clear();
            }
            t_ns.push(t);
            q.extend_from_slice(&c.q[..n]);
        }
        Setpoints { n, t_ns, q }
    }

    /// The setpoint at `t_ns` into `out` (`n` values); false outside the span.
    pub fn at(&self, t_ns: u64, out: &mut [f64]) -> bool {
        let k = self.t_ns.partition_point(|&t| t <= t_ns);
        if k == 0 || (k == self.t_ns.len() && self.t_ns[k - 1] != t_ns) {
            return false;
        }
        let a = k - 1;
        if self.t_ns[a] == t_ns || k == self.t_ns.len() {
            out.copy_from_slice(&self.q[a * self.n..(a + 1) * self.n]);
            return true;
        }
        let (ta, tb) = (self.t_ns[a], self.t_ns[k]);
        let w = (t_ns - ta) as f64 / (tb - ta) as f64;
        for (i, o) in out.iter_mut().enumerate() {
            let (qa, qb) = (self.q[a * self.n + i], self.q[k * self.n + i]);
            *o = qa + w * (qb - qa);
        }
        true
    }
}

/// For each joint state inside the commands' span: its stamp and the
/// largest difference over the joints between the measured position and
/// the setpoint for that instant ([`Setpoints`]), and which joint it was.
pub fn joint_errors(setpoints: &Setpoints, states: &[JointState]) -> Vec<(u64, f64, usize)> {
    let n = setpoints.n;
    let mut q = vec![0.0; n];
    let mut out = Vec::with_capacity(states.len());
    for s in states {
        if s.joint_count as usize != n || !setpoints.at(s.stamp_ns, &mut q) {
            continue;
        }
        let (i, e) = (0..n)
            .map(|i| (i, (s.position[i] - q[i]).abs()))
            .fold((0, 0.0f64), |b, x| if x.1 > b.1 { x } else { b });
        out.push((s.stamp_ns, e, i));
    }
    out
}

/// For each joint state stamped from `start_ns` to `end_ns`: its stamp, its
/// time after `start_ns` (s), and the distance from the measured tip (FK of
/// the measured joints in `model`) to `reference` at that time.
pub fn tip_errors(
    model: &rtik_kinematics::Model,
    reference: &Reference,
    states: &[JointState],
    start_ns: u64,
    end_ns: u64,
) -> Vec<(u64, f64, [f64; 3], f64)> {
    let n = model.dof();
    states
        .iter()
        .filter(|s| s.joint_count as usize == n && (start_ns..=end_ns).contains(&s.stamp_ns))
        .filter_map(|s| {
            let q = model.joint_vector(&s.position[..n])?;
            let p = model.tip_position(&q);
            let tip = [p.x, p.y, p.z];
            let t = (s.stamp_ns - start_ns) as f64 * 1e-9;
            Some((s.stamp_ns, t, tip, reference.error(t, &tip)))
        })
        .collect()
}

/// The joint-state samples this observer never received: the gaps in
/// their `sequence` (a driver that restarts its count starts anew).
pub fn sequence_gaps(states: &[JointState]) -> u64 {
    states
        .windows(2)
        .map(|w| {
            w[1].sequence
                .saturating_sub(w[0].sequence)
                .saturating_sub(1)
        })
        .sum()
}

/// Marks in `log` every stretch in which the driver measured nothing for
/// more than two periods (a stalled simulator or driver): between two
/// consecutive samples (by `sequence`; across samples this observer missed
/// the gap says nothing of the driver).
pub fn state_stalls(states: &[JointState], log: &mut StallLog, period_ns: u64) {
    for w in states.windows(2) {
        if w[1].sequence == w[0].sequence + 1 && w[1].stamp_ns > w[0].stamp_ns {
            log.late(w[0].stamp_ns + period_ns, w[1].stamp_ns);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::track::Shape;

    fn command(tick: u64, deadline_ns: u64, q: [f64; 2]) -> JointCommand {
        let mut c = JointCommand {
            tick,
            deadline_ns,
            joint_count: 2,
            ..JointCommand::default()
        };
        c.q[..2].copy_from_slice(&q);
        c
    }

    fn state(sequence: u64, stamp_ns: u64, q: &[f64]) -> JointState {
        let mut s = JointState {
            sequence,
            stamp_ns,
            joint_count: q.len() as u32,
            valid: 7,
            ..JointState::default()
        };
        s.position[..q.len()].copy_from_slice(q);
        s
    }

    #[test]
    fn setpoints_are_for_the_deadline_plus_a_period_and_interpolate_between() {
        let ms = 1_000_000;
        let cmds = [
            command(0, 10 * ms, [0.0, 1.0]),
            command(1, 11 * ms, [0.1, 1.0]),
            command(2, 12 * ms, [0.3, 0.0]),
        ];
        let sp = Setpoints::new(&cmds, 2, ms);
        let mut q = [0.0; 2];
        assert!(
            !sp.at(11 * ms - 1, &mut q),
            "before the first setpoint's time"
        );
        assert!(sp.at(11 * ms, &mut q) && q == [0.0, 1.0]);
        assert!(sp.at(12 * ms + ms / 2, &mut q));
        assert!((q[0] - 0.2).abs() < 1e-12 && (q[1] - 0.5).abs() < 1e-12);
        assert!(sp.at(13 * ms, &mut q) && q == [0.3, 0.0]);
        assert!(!sp.at(13 * ms + 1, &mut q), "after the last");
        // The arm measured 0.05 behind on joint 0 half-way, 0.1 off on 1.
        let states = [
            state(1, 12 * ms + ms / 2, &[0.15, 0.6]),
            state(2, 20 * ms, &[0.0, 0.0]),
        ];
        let e = joint_errors(&sp, &states);
        assert_eq!(e.len(), 1, "the state outside the span is left out");
        assert_eq!(e[0].0, 12 * ms + ms / 2);
        assert!((e[0].1 - 0.1).abs() < 1e-12 && e[0].2 == 1, "{e:?}");
        // A restarted controller's deadlines start a new series.
        let again = [cmds[2], command(0, 5 * ms, [1.0, 1.0])];
        let sp = Setpoints::new(&again, 2, ms);
        assert!(sp.at(6 * ms, &mut q) && q == [1.0, 1.0]);
    }

    #[test]
    fn gaps_in_the_state_sequence_and_in_the_stamps_are_seen() {
        let ms = 1_000_000;
        let states: Vec<JointState> = [(1, 1), (2, 2), (3, 5), (6, 8), (7, 30), (1, 31)]
            .iter()
            .map(|&(seq, t)| state(seq, t * ms, &[0.0]))
            .collect();
        // 4 and 5 never came; the driver restarted at 1 (not a gap).
        assert_eq!(sequence_gaps(&states), 2);
        let mut log = StallLog::new(ms);
        state_stalls(&states, &mut log, ms);
        // 2 -> 5 ms (3 ms without a measurement) and 8 -> 30 ms are stalls;
        // 1 ms steps are not, nor 5 -> 8 ms across the samples missed.
        assert_eq!(log.stalls().len(), 2, "{:?}", log.stalls());
        assert_eq!(log.stalls()[0].start_ns, 3 * ms);
        assert_eq!(log.stalls()[1].start_ns, 9 * ms);
        assert_eq!(log.stalls()[1].end_ns, 30 * ms);
    }

    #[test]
    fn the_measured_tip_on_the_reference_has_no_error_and_an_offset_one_has_it() {
        let model = rtik_kinematics::Model::seed_arm();
        let reference = Reference {
            shape: Shape::Circle,
            speed: 20.0,
            scale: 1.0,
        };
        let q = vec![0.1, 0.4, -0.2, 0.3, 0.0, 0.5, 0.2, -0.1];
        let s = state(1, 2_000_000_000, &q);
        let tip = model.tip_position(&model.joint_vector(&q).unwrap());
        let e = tip_errors(&model, &reference, &[s], 1_000_000_000, 3_000_000_000);
        assert_eq!(e.len(), 1);
        let want = reference.error(1.0, &[tip.x, tip.y, tip.z]);
        assert!((e[0].1 - 1.0).abs() < 1e-12 && (e[0].3 - want).abs() < 1e-12);
        assert!(e[0].3 > 1.0, "this posture is not on the circle");
        // Outside the window, left out.
        assert!(tip_errors(&model, &reference, &[s], 0, 1_000_000_000).is_empty());
    }
}
