//! A streamed trajectory: the tracking error against the continuous
//! reference path, with and without its constant lag; the error to the
//! newest sample; each joint's position, velocity, acceleration and jerk
//! against its limits; every command checked against them.
//!
//! This module holds the flags, the [`Params`] they make (what [`run`]
//! takes, and what `demo` and `robot` build for their circles), their
//! parser and the run itself (stream, collect, judge, write); the shapes
//! and the continuous reference path they are streamed from live in
//! `reference` ([`Shape`], [`Reference`]), the analysis of what came back
//! in `analysis` ([`fit_lag`], [`Seen`], [`joint_series`],
//! [`broken_at_gaps`]) and the joint plots in `plots`.

mod analysis;
mod plots;
mod reference;

pub use analysis::{broken_at_gaps, fit_lag, joint_series, Seen};
pub use reference::{Reference, Shape, RAMP_S};

use std::collections::VecDeque;
use std::path::Path;
use std::time::Duration;

use nalgebra::Vector3;
use rtik_shared_types::{monotonic_ns, ControllerState, JointCommand, Target, TickGaps};
use serde_json::json;

use super::streams::positive;
use super::{Common, Cores};
use crate::measure::{check_stream, latency_histogram, non_finite, record};
use crate::plot::{Curve, Level, Shaded};
use crate::report::Report;
use crate::scenario::ScenarioError;
use crate::stall::{disturbed, split, CatchUp, StallLog, Steal};
use rtik_client::Connection;

use plots::joint_plots;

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
    #[arg(long, default_value_t = 5.0, value_parser = super::seconds)]
    pub duration: f64,
    /// Fail when the tracking error's p99 (tip to the continuous
    /// reference) exceeds this, length units [default: 1 on the seed arm,
    /// scaled to the model's reach on others].
    #[arg(long)]
    pub max_error: Option<f64>,
}

impl Args {
    /// What [`run`] takes from these flags.
    pub fn params(&self) -> Params {
        Params {
            shape: self.shape,
            speed: self.speed,
            rate: self.rate,
            duration: self.duration,
            max_error: self.max_error,
            cores: self.common.cores(),
        }
    }
}

/// What a run of `track` takes.
#[derive(Clone, Copy, Debug)]
pub struct Params {
    pub shape: Shape,
    /// Length units per second along the shape; `None`: 20 on the seed
    /// arm, scaled to the model's reach on others.
    pub speed: Option<f64>,
    /// Targets per second.
    pub rate: f64,
    /// Seconds.
    pub duration: f64,
    /// The bound on the tracking error's p99, length units; `None`: 1 on
    /// the seed arm, scaled to the model's reach on others.
    pub max_error: Option<f64>,
    pub cores: Cores,
}

/// A streamed trajectory at `rate` Hz and `speed` units/s for `duration`:
/// the tracking error (each command's tip to the continuous reference at
/// the time its setpoint is for), the same with the constant lag that
/// fits best removed, the error to the sample each command serves, the
/// largest joint step between consecutive ticks, every command against the
/// announced limits, and plots of the errors and of each joint's motion.
pub fn run(conn: &mut Connection, params: &Params, out: &Path) -> Result<Report, ScenarioError> {
    let &Params {
        shape, rate, cores, ..
    } = params;
    // The seed arm's shapes, scaled to the controller's model.
    let scale = super::workspace_scale(conn.model());
    let speed = params.speed.unwrap_or(20.0 * scale);
    let max_error = params.max_error.unwrap_or(scale);
    let reference = Reference {
        shape,
        speed,
        scale,
    };
    let duration = Duration::from_secs_f64(params.duration);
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
    let steal = Steal::start(cores.controller, cores.client);
    let model = conn.model().clone();
    let n = model.dof();
    let mut seen: Vec<Seen> = Vec::with_capacity(series_capacity(params.duration));
    let mut qs: Vec<f64> = Vec::with_capacity(series_capacity(params.duration) * n);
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
    r.figure("tracking error", "units", &figure, bound);
    r.line(format!(
        "  lag: the reference {:.1} ms earlier fits the tips best ({:.3} units at {speed} units/s); the error with that lag removed (reported, not judged):",
        lag * 1e3,
        lag * speed
    ));
    let fc = split(&compensated, stalls.stalls(), catch_up);
    r.figure("lag compensated error", "units", &fc, None);
    r.line("  error to the newest sample (the one each command serves; the target steps make it a sawtooth; reported, not judged):");
    let fs = split(&to_sample, stalls.stalls(), catch_up);
    r.figure("error to newest sample", "units", &fs, None);
    let behind_at_start = behind_at_start.unwrap_or(0);
    let added = behind_now.saturating_sub(behind_at_start);
    r.line(format!(
        "  trajectory clock: {:.1} ms behind the wall clock at the stream's start (the deadlines the controller passed over since it started), {:.1} ms more during the stream; each setpoint's time is taken back onto the client's clock",
        behind_at_start as f64 * 1e-6,
        added as f64 * 1e-6
    ));
    r.machine(&stalls, &steal);
    r.limits(&limits);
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
