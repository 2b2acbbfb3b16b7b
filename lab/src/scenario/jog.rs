//! A streamed jog from the ready posture: the commanded joint velocities
//! against the jog, the stop when the stream ends, every command within
//! the limits.

use std::path::Path;

use rtik_shared_types::JointCommand;
use serde_json::json;

use super::streams::{self, StreamArgs, Watch};
use super::Common;
use crate::report::Report;
use crate::scenario::ScenarioError;
use crate::stall::Steal;
use rtik_client::Connection;

/// The scenario's name: its subcommand and report folder.
pub const NAME: &str = "jog";

/// Flags of `jog`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
    #[command(flatten)]
    pub stream: StreamArgs,
    /// The joint to jog (from 0), when --velocities is not given.
    #[arg(long, default_value_t = 0)]
    pub joint: usize,
    /// Its velocity as a fraction of its announced velocity limit, toward
    /// the farther of its position limits.
    #[arg(long, default_value_t = 0.2, value_parser = streams::positive)]
    pub fraction: f64,
    /// Every joint's velocity, per second (one per joint of the model),
    /// instead of --joint and --fraction.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub velocities: Option<Vec<f64>>,
}

/// The relative error of a command's joint velocities against the jog:
/// `|qdot - jog| / |jog|` over the model's joints.
pub fn jog_error(jog: &[f64], c: &JointCommand) -> f64 {
    let (mut d, mut j) = (0.0, 0.0);
    for (i, v) in jog.iter().enumerate() {
        d += (c.qdot[i] - v).powi(2);
        j += v * v;
    }
    (d / j).sqrt()
}

/// From the ready posture, a jog streamed at `--rate` for `--duration`:
/// the commanded joint velocities (once the ramp-up is over, on the
/// commands not slowed) against the jog, the stop after the stream, and
/// every command within the announced limits.
pub fn run(conn: &mut Connection, args: &Args, out: &Path) -> Result<Report, ScenarioError> {
    let stream = args.stream.params();
    let model = conn.model().clone();
    let limits = conn.limits().clone();
    let n = model.dof();
    let ready = model.ready();
    let jog = match &args.velocities {
        Some(v) if v.len() != n => {
            return Err(ScenarioError::Unsupported(format!(
                "--velocities gives {} values; the model `{}` has {n} joints",
                v.len(),
                model.name
            )))
        }
        Some(v) if !v.iter().all(|x| x.is_finite()) => {
            return Err(ScenarioError::Unsupported(format!(
                "--velocities {v:?}: every value must be finite"
            )))
        }
        Some(v) => v.clone(),
        None => {
            let i = args.joint;
            if i >= n {
                return Err(ScenarioError::Unsupported(format!(
                    "--joint {i}: the model `{}` has joints 0 to {}",
                    model.name,
                    n - 1
                )));
            }
            let up = limits.upper[i] - ready[i] >= ready[i] - limits.lower[i];
            let mut v = vec![0.0; n];
            v[i] = args.fraction * limits.velocity[i] * if up { 1.0 } else { -1.0 };
            v
        }
    };
    if jog.iter().all(|v| *v == 0.0) {
        return Err(ScenarioError::Unsupported(
            "a jog of zero: nothing to measure".into(),
        ));
    }
    let mut r = Report::new(out, NAME, &conn.instance);
    let period_ns = super::period_ns(conn);
    let mut w = Watch::new(conn);
    let steal = Steal::start(args.common.controller_cpu, args.common.cpu);
    let timeouts0 = conn.poll_status().map(|s| s.stream_timeouts);
    r.line(format!(
        "jog on instance `{}` ({}): joint velocities {:?} /s, at {} Hz for {} s, timeout {} ms, from the ready posture",
        conn.instance, model.name, jog, stream.rate, stream.duration,
        stream.timeout_ns() / 1_000_000
    ));
    // A jog that would carry a joint to its limit within the run is slowed
    // there (and those commands are not judged): say so beforehand.
    for (i, v) in jog.iter().enumerate() {
        let travel = v * stream.duration;
        let end = ready[i] + travel;
        if end > limits.upper[i] || end < limits.lower[i] {
            r.line(format!(
                "  note: joint {i} would travel {travel:.3} from {:.3}, past its limits [{:.3}, {:.3}]: it stops there (slowing limit)",
                ready[i], limits.lower[i], limits.upper[i]
            ));
        }
    }
    if !streams::go_ready(conn, &mut w)? {
        r.fail("the joints goal to the ready posture did not converge");
        w.report(&mut r, &limits);
        return Ok(r);
    }
    let timeout = stream.timeout_field_ns();
    let rec = streams::record(conn, &stream, &mut w, |c| c.send_jog(&jog, timeout))?;
    r.value("jog", json!(jog));
    streams::judge(
        conn,
        &mut r,
        &w,
        &steal,
        &stream,
        &rec,
        period_ns,
        timeouts0,
        "joint velocity",
        |_, c| jog_error(&jog, c),
    );
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_jog_error_is_relative_to_the_jog() {
        let mut c = JointCommand {
            joint_count: 2,
            ..JointCommand::default()
        };
        c.qdot[0] = 0.5;
        assert_eq!(jog_error(&[0.5, 0.0], &c), 0.0);
        c.qdot[1] = 0.05;
        assert!((jog_error(&[0.5, 0.0], &c) - 0.1).abs() < 1e-12);
        c.qdot[1] = 0.0;
        c.qdot[0] = 0.45;
        assert!((jog_error(&[0.5, 0.0], &c) - 0.1).abs() < 1e-12);
    }
}
