//! A streamed trajectory: the tracking error against the continuous
//! reference path, with and without its constant lag; the error to the
//! newest sample; each joint's position, velocity, acceleration and jerk
//! against its limits; every command checked against them.

use std::collections::VecDeque;
use std::path::Path;
use std::time::Duration;

use nalgebra::Vector3;
use rtik_shared_types::{monotonic_ns, ControllerState, JointCommand, Target};
use serde_json::json;

use super::Common;
use crate::connection::{ClientError, Connection};
use crate::limits::CommandLimits;
use crate::measure::{check_stream, latency_histogram, non_finite, record, TickGaps};
use crate::plot::{Curve, JointPanel, Level, Shaded};
use crate::report::Report;
use crate::stall::{disturbed, report_figure, report_machine, split, CatchUp, StallLog, Steal};

/// The scenario's name: its subcommand and report folder.
pub const NAME: &str = "track";

/// Flags of `track`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
    /// circle, line or figure8.
    #[arg(long, default_value = "circle", value_parser = Shape::parse_arg)]
    pub shape: Shape,
    /// Length units per second along the shape [default: 20 on the seed
    /// arm, scaled to the model's reach on others].
    #[arg(long, value_parser = positive)]
    pub speed: Option<f64>,
    /// Targets per second.
    #[arg(long, default_value_t = 100.0, value_parser = positive)]
    pub rate: f64,
    /// Seconds.
    #[arg(long, default_value_t = 5.0, value_parser = positive)]
    pub duration: f64,
    /// Fail when the tracking error's p99 (tip to the continuous
    /// reference) exceeds this, length units [default: 1 on the seed arm,
    /// scaled to the model's reach on others].
    #[arg(long)]
    pub max_error: Option<f64>,
}

/// A number above zero (`--speed`, `--rate`, `--duration`).
fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 => Ok(v),
        Ok(_) => Err("must be positive".into()),
        Err(e) => Err(format!("{e}")),
    }
}

/// The shape of a streamed trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    Circle,
    Line,
    Figure8,
}

impl Shape {
    pub fn parse(s: &str) -> Option<Shape> {
        match s {
            "circle" => Some(Shape::Circle),
            "line" => Some(Shape::Line),
            "figure8" => Some(Shape::Figure8),
            _ => None,
        }
    }

    /// [`Shape::parse`] with the error `--shape` reports.
    fn parse_arg(s: &str) -> Result<Shape, String> {
        Shape::parse(s).ok_or_else(|| "expected circle, line or figure8".to_string())
    }

    /// The point at arclength-ish parameter `d` (length units travelled), on
    /// the seed arm's shape scaled by `scale` (the model's reach over 56).
    fn at_scaled(self, d: f64, scale: f64) -> [f64; 3] {
        let p = self.at(d / scale);
        [p[0] * scale, p[1] * scale, p[2] * scale]
    }

    /// The length of one lap of the seed arm's shape (after it, the shape
    /// repeats).
    fn lap(self) -> f64 {
        match self {
            Shape::Circle => std::f64::consts::TAU * 10.0,
            Shape::Line => 30.0 * std::f64::consts::PI,
            Shape::Figure8 => 61.0,
        }
    }

    /// The point at arclength-ish parameter `d` on the seed arm's shape.
    fn at(self, d: f64) -> [f64; 3] {
        let (cx, cy, cz, r) = (20.0, 0.0, 30.0, 10.0);
        match self {
            Shape::Circle => {
                let a = d / r;
                [cx + r * a.cos(), cy + r * a.sin(), cz]
            }
            Shape::Line => {
                // back and forth over 30 units, turning smoothly at the
                // ends (a reversal at full speed asks an infinite
                // acceleration); at most `speed` fast, in the middle
                [cx - 10.0, -15.0 * (d / 15.0).cos(), cz]
            }
            Shape::Figure8 => {
                // a lemniscate of Gerono in the y-z plane; its length is ~6.1 r
                let a = d / r * (std::f64::consts::TAU / 6.1);
                [cx - 5.0, r * a.sin(), cz + r * a.sin() * a.cos()]
            }
        }
    }
}

/// The continuous path the streamed samples are drawn from: the shape at
/// the distance travelled `t` seconds after the stream's start, on the seed
/// arm's geometry scaled by `scale`; before the start, its first point
/// (where the arm waits). The speed rises from 0 to `speed` over the first
/// [`RAMP_S`] (a half cosine, so acceleration too starts and ends at 0):
/// a trajectory that starts at full speed asks an infinite acceleration,
/// and any arm within its limits starts behind it (1.4 units on the seed
/// arm at 20 units/s, measured).
/// The time the streamed trajectory takes to reach its speed, s.
pub const RAMP_S: f64 = 0.5;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    pub shape: Shape,
    pub speed: f64,
    pub scale: f64,
}

impl Reference {
    pub fn at(&self, t_s: f64) -> [f64; 3] {
        self.shape.at_scaled(self.distance(t_s), self.scale)
    }

    /// The distance travelled `t_s` seconds after the start.
    pub fn distance(&self, t_s: f64) -> f64 {
        let (t, r) = (t_s.max(0.0), RAMP_S);
        if t < r {
            self.speed
                * (t / 2.0
                    - r / (2.0 * std::f64::consts::PI) * (std::f64::consts::PI * t / r).sin())
        } else {
            self.speed * (t - r / 2.0)
        }
    }

    /// The time one lap takes, seconds.
    pub fn lap_s(&self) -> f64 {
        self.shape.lap() * self.scale / self.speed
    }

    /// The distance from `p` to the reference at `t_s`.
    pub fn error(&self, t_s: f64, p: &[f64; 3]) -> f64 {
        (Vector3::from(*p) - Vector3::from(self.at(t_s))).norm()
    }
}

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
/// at the period over consecutive ticks (as [`crate::limits::LimitCheck`]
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

/// The four joint plots (file name, SVG): position, velocity, acceleration
/// and jerk against the limits every command keeps.
fn joint_plots(
    series: &[Vec<Vec<(f64, f64)>>; 4],
    model: &rtik_kinematics::Model,
    limits: &CommandLimits,
) -> Vec<(&'static str, String)> {
    let kept = if limits.jerk_limited {
        ""
    } else {
        " (this controller keeps none: no limit drawn)"
    };
    let quantities: [(&str, &str, &str, &[f64]); 4] = [
        ("joint_position", "joint position", "", &[]),
        ("joint_velocity", "joint velocity", "/s", &limits.velocity),
        (
            "joint_acceleration",
            "joint acceleration",
            "/s^2",
            &limits.acceleration,
        ),
        ("joint_jerk", "joint jerk", "/s^3", &limits.jerk),
    ];
    let revolute = model
        .joints()
        .iter()
        .all(|j| j.kind == rtik_kinematics::JointKind::Revolute);
    let base_unit = if revolute {
        "rad"
    } else {
        "rad; length units for prismatic joints"
    };
    quantities
        .iter()
        .enumerate()
        .map(|(k, (file, what, per, lim))| {
            let names: Vec<String> = model
                .joints()
                .iter()
                .map(|j| {
                    let unit = match j.kind {
                        rtik_kinematics::JointKind::Prismatic => "units",
                        _ => "rad",
                    };
                    format!("{} ({unit}{per})", j.name)
                })
                .collect();
            let panels: Vec<JointPanel> = series[k]
                .iter()
                .enumerate()
                .map(|(i, points)| {
                    let (lower, upper) = match k {
                        0 => (limits.lower[i], limits.upper[i]),
                        1 => (-lim[i], lim[i]),
                        _ if limits.jerk_limited => (-lim[i], lim[i]),
                        _ => (f64::NEG_INFINITY, f64::INFINITY),
                    };
                    JointPanel {
                        name: names.get(i).map_or("", String::as_str),
                        points,
                        lower,
                        upper,
                    }
                })
                .collect();
            let title = match k {
                0 => format!("{what} against its limits (as commanded)"),
                _ => format!(
                    "{what} against its limits (differences at the period){}",
                    if k >= 2 { kept } else { "" }
                ),
            };
            (
                *file,
                crate::plot::joint_panels(&title, &format!("{what} ({base_unit}{per})"), &panels),
            )
        })
        .collect()
}

/// A streamed trajectory at `rate` Hz and `speed` units/s for `duration`:
/// the tracking error (each command's tip to the continuous reference at
/// the time its setpoint is for), the same with the constant lag that
/// fits best removed, the error to the sample each command serves, the
/// largest joint step between consecutive ticks, every command against the
/// announced limits, and plots of the errors and of each joint's motion.
pub fn run(conn: &mut Connection, args: &Args, out: &Path) -> Result<Report, ClientError> {
    let &Args { shape, rate, .. } = args;
    // The seed arm's shapes, scaled to the controller's model.
    let scale = super::workspace_scale(conn.model());
    let speed = args.speed.unwrap_or(20.0 * scale);
    let max_error = args.max_error.unwrap_or(scale);
    let reference = Reference {
        shape,
        speed,
        scale,
    };
    let duration = Duration::from_secs_f64(args.duration);
    let mut r = Report::new(out, NAME, &conn.instance);
    let mut error_h = latency_histogram();
    let mut sample_h = latency_histogram();
    let interval = (1e9 / rate) as u64;
    let period_ns = super::period_ns(conn);
    let period_s = period_ns as f64 * 1e-9;
    // Every command, the approach to the start included.
    let mut limits = super::limit_check(conn);
    // Start on the path and let the arm get there first.
    let first = conn.next_sequence();
    conn.send(Target::position(first, monotonic_ns(), reference.at(0.0)))?;
    conn.wait_command(|c| {
        limits.push(&c.command);
        c.command.target_sequence == first && c.state == ControllerState::Converged
    })?;
    let mut stalls = StallLog::new(period_ns);
    let steal = Steal::start(args.common.controller_cpu, args.common.cpu);
    let model = conn.model().clone();
    let n = model.dof();
    let mut seen: Vec<Seen> = Vec::with_capacity(series_capacity(args.duration));
    let mut qs: Vec<f64> = Vec::with_capacity(series_capacity(args.duration) * n);
    let start = monotonic_ns();
    let end = start + duration.as_nanos() as u64;
    let mut next_send = start;
    let mut targets: VecDeque<(u64, [f64; 3])> = VecDeque::with_capacity(1024);
    let mut ticks = TickGaps::default();
    let (mut last, mut max_step, mut bad) = (None::<JointCommand>, 0.0f64, 0u64);
    // How far the trajectory clock is behind the wall clock (the deadlines
    // the controller passed over since it started): at the stream's first
    // command, and now.
    let (mut behind_at_start, mut behind_now) = (None::<u64>, 0u64);
    while monotonic_ns() < end {
        let now = monotonic_ns();
        if now >= next_send {
            // The client itself off its core: the stream falls behind.
            stalls.late(next_send, now);
            // The sample of the continuous reference at its send time.
            let p = reference.at((next_send - start) as f64 * 1e-9);
            let seq = conn.next_sequence();
            conn.send(Target::position(seq, next_send, p))?;
            targets.push_back((seq, p));
            if targets.len() > 1000 {
                targets.pop_front();
            }
            next_send += interval;
        }
        let Some(rcv) = conn.poll_command()? else {
            std::hint::spin_loop();
            continue;
        };
        let c = rcv.command;
        if non_finite(&c) {
            bad += 1;
        }
        ticks.see(c.tick);
        stalls.command(c.deadline_ns, c.publish_ns);
        limits.push(&c);
        if let Some(prev) = last.filter(|p| c.tick == p.tick + 1) {
            for i in 0..c.joint_count as usize {
                max_step = max_step.max((c.q[i] - prev.q[i]).abs());
            }
        }
        last = Some(c);
        // The setpoint is for its trajectory time. That clock runs one
        // period per command, so it falls behind the wall clock (the
        // client's, which the samples were drawn on) by every deadline the
        // controller passes over; mapped back onto the client's clock
        // command by command, or after an overrun the reference would
        // stay behind the samples sent.
        behind_now = (c.deadline_ns + period_ns).saturating_sub(c.trajectory_time_ns);
        behind_at_start.get_or_insert(behind_now);
        let t_s = (c.trajectory_time_ns as f64 + behind_now as f64 - start as f64) * 1e-9;
        let to_sample = targets
            .iter()
            .find(|(s, _)| *s == c.target_sequence)
            .map(|(_, p)| (Vector3::from(c.tip) - Vector3::from(*p)).norm());
        seen.push(Seen {
            tick: c.tick,
            deadline_ns: c.deadline_ns,
            t_s,
            tip: c.tip,
            to_sample,
        });
        qs.extend_from_slice(&c.q[..n]);
    }
    let missed = ticks.missed;
    let status = conn.poll_status().unwrap_or_default();
    r.line(format!(
        "track on instance `{}`: {shape:?} at {speed} units/s, targets at {rate} Hz for {duration:?}",
        conn.instance
    ));
    r.line(format!(
        "  largest joint step between ticks {:.5} rad ({:.1} deg/s at the controller's {} Hz); missed ticks {missed}; non-finite commands {bad}",
        max_step,
        (max_step * status.rate_hz).to_degrees(),
        status.rate_hz
    ));
    check_stream(&mut r, missed, bad);
    let catch_up = CatchUp::default();
    let errors: Vec<(u64, f64)> = seen
        .iter()
        .map(|s| (s.deadline_ns, reference.error(s.t_s, &s.tip)))
        .collect();
    for &(_, e) in &errors {
        record(&mut error_h, (e * 1e9) as u64);
    }
    let figure = split(&errors, stalls.stalls(), catch_up);
    // The lag that fits the undisturbed commands best (all of them when
    // too few are undisturbed), at most a quarter lap (beyond, the shape
    // would begin to repeat) and 1 s.
    let undisturbed: Vec<(f64, [f64; 3])> = seen
        .iter()
        .filter(|s| !disturbed(s.deadline_ns, stalls.stalls(), catch_up))
        .map(|s| (s.t_s, s.tip))
        .collect();
    let fit_on: Vec<(f64, [f64; 3])> = if undisturbed.len() >= 100 {
        undisturbed
    } else {
        seen.iter().map(|s| (s.t_s, s.tip)).collect()
    };
    let lag = fit_lag(&fit_on, &reference, (0.25 * reference.lap_s()).min(1.0));
    let compensated: Vec<(u64, f64)> = seen
        .iter()
        .map(|s| (s.deadline_ns, reference.error(s.t_s - lag, &s.tip)))
        .collect();
    let to_sample: Vec<(u64, f64)> = seen
        .iter()
        .filter_map(|s| s.to_sample.map(|e| (s.deadline_ns, e)))
        .collect();
    for &(_, e) in &to_sample {
        record(&mut sample_h, (e * 1e9) as u64);
    }
    // Judged over the commands no stall of the machine explains; at least
    // 100 of them (and half of all) are needed to judge.
    r.line("  tracking error: each command's tip to the continuous reference at the time its setpoint is for (judged)");
    let bound = (!seen.is_empty()).then_some((max_error, 100));
    report_figure(&mut r, "tracking error", "units", &figure, bound);
    r.line(format!(
        "  lag: the reference {:.1} ms earlier fits the tips best ({:.3} units at {speed} units/s); the error with that lag removed (reported, not judged):",
        lag * 1e3,
        lag * speed
    ));
    let fc = split(&compensated, stalls.stalls(), catch_up);
    report_figure(&mut r, "lag compensated error", "units", &fc, None);
    r.line("  error to the newest sample (the one each command serves; the target steps make it a sawtooth; reported, not judged):");
    let fs = split(&to_sample, stalls.stalls(), catch_up);
    report_figure(&mut r, "error to newest sample", "units", &fs, None);
    let behind_at_start = behind_at_start.unwrap_or(0);
    let added = behind_now.saturating_sub(behind_at_start);
    r.line(format!(
        "  trajectory clock: {:.1} ms behind the wall clock at the stream's start (the deadlines the controller passed over since it started), {:.1} ms more during the stream; each setpoint's time is taken back onto the client's clock",
        behind_at_start as f64 * 1e-6,
        added as f64 * 1e-6
    ));
    report_machine(&mut r, &stalls, &steal);
    limits.report(&mut r);
    if seen.is_empty() {
        r.fail("no command came during the stream");
    }
    if to_sample.is_empty() {
        r.fail("no command served the streamed targets");
    }
    r.value("shape", json!(format!("{shape:?}").to_lowercase()));
    r.value("speed", json!(speed));
    r.value("rate_hz", json!(rate));
    r.value("max_error", json!(max_error));
    r.value("lag_ms", json!(lag * 1e3));
    r.value(
        "trajectory_clock_behind_ms",
        json!({"at_start": behind_at_start as f64 * 1e-6, "added_during_stream": added as f64 * 1e-6}),
    );
    r.value("max_joint_step_rad", json!(max_step));
    // The reference's time base (its t = 0, CLOCK_MONOTONIC ns), for a
    // scenario that compares other samples with it (robot).
    r.value("stream_start_ns", json!(start));
    r.value("missed_ticks", json!(missed));
    // The three errors against the time each setpoint is for; a line
    // breaks where no command came for longer than a period and a half.
    let gap = 1.5 * period_s;
    let raw_pts = broken_at_gaps(seen.iter().zip(&errors).map(|(s, e)| (s.t_s, e.1)), gap);
    let comp_pts = broken_at_gaps(
        seen.iter().zip(&compensated).map(|(s, e)| (s.t_s, e.1)),
        gap,
    );
    let sample_pts = broken_at_gaps(
        seen.iter().filter_map(|s| s.to_sample.map(|e| (s.t_s, e))),
        gap,
    );
    // The stalls and their catch-up windows, in the plot's time.
    let since = |ns: u64| (ns as f64 - start as f64) * 1e-9;
    let spans: Vec<(f64, f64)> = stalls
        .stalls()
        .iter()
        .map(|st| (since(st.start_ns), since(catch_up.until(st))))
        .collect();
    let lag_label = format!("with the {:.1} ms lag removed", lag * 1e3);
    r.svg(
        "tracking_error",
        crate::plot::time_plot(
            &format!(
                "{} at {speed} units/s: tracking error over time",
                format!("{shape:?}").to_lowercase()
            ),
            "error (length units)",
            &[
                Curve {
                    label: "to the continuous reference (judged)",
                    points: &raw_pts,
                },
                Curve {
                    label: &lag_label,
                    points: &comp_pts,
                },
                Curve {
                    label: "to the newest sample (the one served)",
                    points: &sample_pts,
                },
            ],
            &[Level {
                label: format!("bound {}", crate::plot::limit_label(max_error)),
                value: max_error,
            }],
            Some(&Shaded {
                label: "a stall of the machine and its catch-up window (not judged)",
                spans: &spans,
            }),
        ),
    );
    let series = joint_series(&seen, &qs, n, period_s)
        .map(|joints| joints.into_iter().map(|p| broken_at_gaps(p, gap)).collect());
    for (name, svg) in joint_plots(&series, &model, conn.limits()) {
        r.svg(name, svg);
    }
    r.histogram_in("tracking_error", error_h, "1e-9 length units");
    r.histogram_in("error_to_newest_sample", sample_h, "1e-9 length units");
    Ok(r)
}

/// Room for one sample per command at up to 1.1 kHz.
fn series_capacity(duration_s: f64) -> usize {
    (duration_s * 1100.0) as usize + 16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_parse_by_name_and_refuse_others() {
        assert_eq!(Shape::parse_arg("figure8"), Ok(Shape::Figure8));
        assert!(Shape::parse_arg("spiral")
            .unwrap_err()
            .contains("circle, line or figure8"));
    }

    #[test]
    fn speeds_rates_and_durations_must_be_positive() {
        assert_eq!(positive("2.5"), Ok(2.5));
        assert!(positive("0").is_err() && positive("-1").is_err() && positive("x").is_err());
    }

    fn circle() -> Reference {
        Reference {
            shape: Shape::Circle,
            speed: 20.0,
            scale: 1.0,
        }
    }

    #[test]
    fn the_reference_waits_at_its_start_then_ramps_up_to_its_speed() {
        let r = circle();
        assert_eq!(r.at(-1.0), r.at(0.0));
        assert_eq!(r.at(0.0), [30.0, 0.0, 30.0]);
        // The ramp: half the distance of full speed over it, speed and
        // acceleration continuous at its end.
        assert!((r.distance(RAMP_S) - 20.0 * RAMP_S / 2.0).abs() < 1e-12);
        let v = |t: f64| (r.distance(t + 1e-6) - r.distance(t - 1e-6)) / 2e-6;
        assert!(v(1e-6) < 1e-3 && (v(RAMP_S / 2.0) - 10.0).abs() < 1e-6);
        assert!((v(RAMP_S) - 20.0).abs() < 1e-6 && (v(RAMP_S + 1.0) - 20.0).abs() < 1e-6);
        // 0.1 s at 20 units/s after the ramp: an arc of 2 units on the
        // radius-10 circle.
        let t = RAMP_S + 1.0;
        let chord = r.error(t + 0.1, &r.at(t));
        assert!((chord - 20.0 * (0.1f64).sin()).abs() < 1e-9, "{chord}");
        assert!((r.lap_s() - std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn an_arm_on_the_reference_has_no_tracking_error_but_a_sawtooth_to_the_newest_sample() {
        // At 100 Hz the newest sample is up to 9.5 ms old here: 0.19 units
        // behind an arm exactly on the path, never the error of the arm.
        let r = circle();
        let (mut newest, mut continuous) = (0.0f64, 0.0f64);
        for k in 0..2000 {
            let t = k as f64 * 1e-3 + 0.5e-3;
            let sample = r.at((t / 0.01).floor() * 0.01);
            newest = newest.max(r.error(t, &sample));
            continuous = continuous.max(r.error(t, &r.at(t)));
        }
        assert_eq!(continuous, 0.0);
        assert!(newest > 0.18 && newest < 0.2, "{newest}");
    }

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
