//! The analysis of the commands a stream brought back: the constant lag
//! that fits the tips best, and each joint's motion over time for the
//! plots (broken where no command came).

use super::Reference;

/// The constant lag, seconds, from 0 to `max_lag_s`, that best explains
/// the tips `(t, tip)`: the one for which the reference that much earlier
/// lies nearest them (least mean squared distance). A 1 ms grid, then a
/// 0.02 ms one around its best.
pub fn fit_lag(points: &[(f64, [f64; 3])], reference: &Reference, max_lag_s: f64) -> f64 {
    if points.is_empty() || max_lag_s.is_nan() || max_lag_s <= 0.0 {
        return 0.0;
    }
    let cost = |stride: usize, lag: f64| {
        points
            .iter()
            .step_by(stride)
            .map(|(t, p)| reference.error(t - lag, p).powi(2))
            .sum::<f64>()
    };
    // The coarse pass on at most about 5000 of the points.
    let stride = points.len().div_ceil(5000).max(1);
    let mut best = (0.0, cost(stride, 0.0));
    for k in 1..=(max_lag_s / 1e-3).floor() as usize {
        let lag = k as f64 * 1e-3;
        let c = cost(stride, lag);
        if c < best.1 {
            best = (lag, c);
        }
    }
    let centre = best.0;
    let mut fine = (centre, cost(1, centre));
    for k in -50i32..=50 {
        let lag = centre + k as f64 * 2e-5;
        if (0.0..=max_lag_s).contains(&lag) {
            let c = cost(1, lag);
            if c < fine.1 {
                fine = (lag, c);
            }
        }
    }
    fine.0
}

/// One command of the stream, as the analysis after the run needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seen {
    pub tick: u64,
    pub deadline_ns: u64,
    /// The time this setpoint is for, seconds after the stream's start on
    /// the client's clock: its `trajectory_time_ns` plus the deadlines the
    /// controller passed over (by which that clock is behind).
    pub t_s: f64,
    pub tip: [f64; 3],
    /// The tip's distance to the streamed sample the command serves (None
    /// while it serves none yet).
    pub to_sample: Option<f64>,
}

/// Each joint's position, velocity, acceleration and jerk over time, for
/// the plots: positions as commanded, the rest their backward differences
/// at the period over consecutive ticks (as [`rtik_client::limits::LimitCheck`]
/// checks them); a NaN where a tick is missing breaks the line. `qs`
/// holds `n` positions per command of `seen`. Indexed by quantity, then
/// joint.
pub fn joint_series(
    seen: &[Seen],
    qs: &[f64],
    n: usize,
    period_s: f64,
) -> [Vec<Vec<(f64, f64)>>; 4] {
    let mut out: [Vec<Vec<(f64, f64)>>; 4] =
        std::array::from_fn(|_| vec![Vec::with_capacity(seen.len()); n]);
    let mut run = 0usize;
    for (k, s) in seen.iter().enumerate() {
        run = if k > 0 && seen[k - 1].tick + 1 == s.tick {
            run + 1
        } else {
            1
        };
        let q = |back: usize, i: usize| qs[(k - back) * n + i];
        // The backward difference of each order at this tick, where the
        // ticks before it are consecutive.
        let difference = |order: usize, i: usize| match order {
            _ if run <= order => f64::NAN,
            0 => q(0, i),
            1 => (q(0, i) - q(1, i)) / period_s,
            2 => (q(0, i) - 2.0 * q(1, i) + q(2, i)) / period_s.powi(2),
            _ => (q(0, i) - 3.0 * q(1, i) + 3.0 * q(2, i) - q(3, i)) / period_s.powi(3),
        };
        for (order, joints) in out.iter_mut().enumerate() {
            for (i, series) in joints.iter_mut().enumerate() {
                series.push((s.t_s, difference(order, i)));
            }
        }
    }
    out
}

/// `points` with a NaN (a break in a plotted line) wherever the time
/// jumps by more than `gap`: across a stall, where no command came.
pub fn broken_at_gaps(points: impl IntoIterator<Item = (f64, f64)>, gap: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for p in points {
        if out.last().is_some_and(|l| p.0 - l.0 > gap) {
            out.push((p.0, f64::NAN));
        }
        out.push(p);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::Shape;
    use super::*;

    #[test]
    fn the_lag_fit_finds_a_constant_delay_and_removing_it_leaves_the_shape_error() {
        let r = Reference {
            shape: Shape::Figure8,
            speed: 20.0,
            scale: 1.0,
        };
        // The arm 80 ms behind the reference, and 0.1 units off it.
        let tips: Vec<(f64, [f64; 3])> = (0..3000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                let p = r.at(t - 0.080);
                (t, [p[0] + 0.1, p[1], p[2]])
            })
            .collect();
        let lag = fit_lag(&tips, &r, 0.25 * r.lap_s());
        assert!((lag - 0.080).abs() < 5e-5, "{lag}");
        let raw = tips.iter().map(|(t, p)| r.error(*t, p)).fold(0.0, f64::max);
        let left = tips
            .iter()
            .map(|(t, p)| r.error(t - lag, p))
            .fold(0.0, f64::max);
        assert!(raw > 1.0, "80 ms at 20 units/s: {raw}");
        assert!((left - 0.1).abs() < 0.01, "{left}");
        // No lag, none found; and none to find in nothing.
        let on: Vec<(f64, [f64; 3])> = (0..1000)
            .map(|k| (k as f64 * 1e-3, r.at(k as f64 * 1e-3)))
            .collect();
        assert_eq!(fit_lag(&on, &r, 0.5), 0.0);
        assert_eq!(fit_lag(&[], &r, 0.5), 0.0);
    }

    #[test]
    fn joint_series_are_the_differences_at_the_period_broken_at_a_missing_tick() {
        // q = j t^3 / 6, j = 60: velocity j t^2 / 2, acceleration j t,
        // jerk j; tick 6 never came.
        let dt = 1e-3;
        let ticks: Vec<u64> = (0..12).filter(|k| *k != 6).collect();
        let seen: Vec<Seen> = ticks
            .iter()
            .map(|&k| Seen {
                tick: k,
                deadline_ns: k * 1_000_000,
                t_s: k as f64 * dt,
                tip: [0.0; 3],
                to_sample: None,
            })
            .collect();
        let qs: Vec<f64> = ticks
            .iter()
            .flat_map(|&k| {
                let t = k as f64 * dt;
                [60.0 * t * t * t / 6.0, -1.0]
            })
            .collect();
        let [q, v, a, j] = joint_series(&seen, &qs, 2, dt);
        assert_eq!(q[0].len(), 11);
        assert_eq!(q[1][3], (0.003, -1.0));
        assert!(v[0][0].1.is_nan() && a[0][1].1.is_nan() && j[0][2].1.is_nan());
        for (p, fixed) in j[0][3..6].iter().zip(&j[1][3..6]) {
            assert!((p.1 - 60.0).abs() < 1e-6, "{p:?}");
            assert!(fixed.1.abs() < 1e-9);
        }
        // After the gap the differences start again: three NaN jerks.
        assert!((6..9).all(|k| j[0][k].1.is_nan()));
        assert!((j[0][9].1 - 60.0).abs() < 1e-6);
        let t = 0.005;
        assert!((v[0][5].1 - 60.0 * (t * t - t * dt + dt * dt / 3.0) / 2.0).abs() < 1e-9);
        assert!((a[0][5].1 - 60.0 * (t - dt)).abs() < 1e-9);
    }
}
