//! A streamed twist from the ready posture: the tip's velocity against the
//! one asked, the stop when the stream ends, every command within the
//! limits.

use std::path::Path;

use nalgebra::{Matrix3, Rotation3, Vector3};
use rtik_kinematics::{JointVector, Model};
use rtik_shared_types::{Frame, JointCommand, Task};
use serde_json::json;

use super::streams::{self, StreamArgs, Watch};
use super::Common;
use crate::report::Report;
use crate::scenario::ScenarioError;
use crate::stall::Steal;
use rtik_client::Connection;

/// The scenario's name: its subcommand and report folder.
pub const NAME: &str = "twist";

/// Flags of `twist`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
    #[command(flatten)]
    pub stream: StreamArgs,
    /// The tip's linear velocity x,y,z, length units per second [default:
    /// 0.1 x the model's length scale (half its reach) per second along the
    /// base frame's x axis].
    #[arg(long, value_parser = streams::vector3, allow_hyphen_values = true)]
    pub linear: Option<[f64; 3]>,
    /// The tip's angular velocity x,y,z, rad/s (pose task only).
    #[arg(long, value_parser = streams::vector3, allow_hyphen_values = true, default_value = "0,0,0")]
    pub angular: [f64; 3],
    /// The frame the twist is given in: base, or tool (turning with the tip).
    #[arg(long, default_value = "base", value_parser = ["base", "tool"])]
    pub frame: String,
    /// position: the tip's position (its orientation free); pose: position
    /// and orientation.
    #[arg(long, default_value = "position", value_parser = ["position", "pose"])]
    pub task: String,
}

/// The tip's rotation at a command's posture.
fn rotation(model: &Model, c: &JointCommand) -> Matrix3<f64> {
    model.tip(&JointVector::from(c.q)).r
}

/// The relative error of the tip's motion from `prev` to `cur` (finite
/// differences over their trajectory times) against the twist asked, in
/// the base frame: `|v - v*| / |v*|` for the position task; for the pose
/// task both parts in one norm, the linear one in units of the model's
/// length scale (as the controller weighs them).
pub fn twist_error(
    model: &Model,
    task: Task,
    frame: Frame,
    twist: &[f64; 6],
    prev: &JointCommand,
    cur: &JointCommand,
) -> f64 {
    let dt = cur
        .trajectory_time_ns
        .saturating_sub(prev.trajectory_time_ns) as f64
        * 1e-9;
    let v = (Vector3::from(cur.tip) - Vector3::from(prev.tip)) / dt;
    let (mut v_asked, mut w_asked) = (
        Vector3::new(twist[0], twist[1], twist[2]),
        Vector3::new(twist[3], twist[4], twist[5]),
    );
    let needs_rotation = frame == Frame::Tool || task == Task::Pose;
    let (r_prev, r_cur) = if needs_rotation {
        (rotation(model, prev), rotation(model, cur))
    } else {
        (Matrix3::identity(), Matrix3::identity())
    };
    if frame == Frame::Tool {
        v_asked = r_cur * v_asked;
        w_asked = r_cur * w_asked;
    }
    match task {
        Task::Position => (v - v_asked).norm() / v_asked.norm(),
        Task::Pose => {
            let w = Rotation3::from_matrix_unchecked(r_cur * r_prev.transpose()).scaled_axis() / dt;
            let l = model.length_scale();
            let err = ((v - v_asked) / l).norm_squared() + (w - w_asked).norm_squared();
            let asked = (v_asked / l).norm_squared() + w_asked.norm_squared();
            (err / asked).sqrt()
        }
    }
}

/// From the ready posture, a twist streamed at `--rate` for `--duration`:
/// the tip's velocity (once the ramp-up is over, on the commands not
/// slowed) against the one asked, the stop after the stream, and every
/// command within the announced limits.
pub fn run(conn: &mut Connection, args: &Args, out: &Path) -> Result<Report, ScenarioError> {
    let stream = args.stream.params();
    let model = conn.model().clone();
    let limits = conn.limits().clone();
    let task = if args.task == "pose" {
        Task::Pose
    } else {
        Task::Position
    };
    let frame = if args.frame == "tool" {
        Frame::Tool
    } else {
        Frame::Base
    };
    let linear = args
        .linear
        .unwrap_or([0.1 * model.length_scale(), 0.0, 0.0]);
    let angular = if task == Task::Pose {
        args.angular
    } else {
        [0.0; 3]
    };
    let twist = [
        linear[0], linear[1], linear[2], angular[0], angular[1], angular[2],
    ];
    let asked = match task {
        Task::Position => Vector3::from(linear).norm(),
        Task::Pose => ((Vector3::from(linear) / model.length_scale()).norm_squared()
            + Vector3::from(angular).norm_squared())
        .sqrt(),
    };
    if asked == 0.0 {
        return Err(ScenarioError::Unsupported(
            "a twist of zero: nothing to measure (give --linear, or --angular with --task pose)"
                .into(),
        ));
    }
    let mut r = Report::new(out, NAME, &conn.instance);
    let period_ns = super::period_ns(conn);
    let mut w = Watch::new(conn);
    let steal = Steal::start(args.common.controller_cpu, args.common.cpu);
    let timeouts0 = conn.poll_status().map(|s| s.stream_timeouts);
    r.line(format!(
        "twist on instance `{}` ({}): {} task, {} frame, linear {:?} units/s, angular {:?} rad/s, at {} Hz for {} s, timeout {} ms, from the ready posture",
        conn.instance, model.name, args.task, args.frame, linear, angular,
        stream.rate, stream.duration, stream.timeout_ns() / 1_000_000
    ));
    if !streams::go_ready(conn, &mut w)? {
        r.fail("the joints goal to the ready posture did not converge");
        w.report(&mut r, &limits);
        return Ok(r);
    }
    let timeout = stream.timeout_field_ns();
    let rec = streams::record(conn, &stream, &mut w, |c| {
        c.send_twist(task, frame, twist, timeout)
    })?;
    r.value("task", json!(args.task));
    r.value("frame", json!(args.frame));
    r.value("twist", json!(twist));
    streams::judge(
        conn,
        &mut r,
        &w,
        &steal,
        &stream,
        &rec,
        period_ns,
        timeouts0,
        "tip velocity",
        |p, c| twist_error(&model, task, frame, &twist, p, c),
    );
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(model: &Model, tick: u64, q: &JointVector) -> JointCommand {
        let p = model.tip_position(q);
        let mut c = JointCommand {
            tick,
            joint_count: model.dof() as u32,
            trajectory_time_ns: (tick + 1) * 1_000_000,
            tip: [p.x, p.y, p.z],
            ..JointCommand::default()
        };
        c.q[..model.dof()].copy_from_slice(&q.as_slice()[..model.dof()]);
        c
    }

    #[test]
    fn the_error_is_zero_for_the_motion_asked_and_grows_with_a_wrong_one() {
        let m = Model::seed_arm();
        let q0 = m.ready();
        let mut q1 = q0;
        q1[0] += 1e-3; // a turn of the base joint: the tip moves about z
        let (a, b) = (at(&m, 0, &q0), at(&m, 1, &q1));
        let v = (Vector3::from(b.tip) - Vector3::from(a.tip)) / 1e-3;
        let asked = [v.x, v.y, v.z, 0.0, 0.0, 0.0];
        let e = twist_error(&m, Task::Position, Frame::Base, &asked, &a, &b);
        assert!(e < 1e-12, "{e}");
        // Asked 10% faster: 1/1.1 of it moved.
        let faster = asked.map(|x| 1.1 * x);
        let e = twist_error(&m, Task::Position, Frame::Base, &faster, &a, &b);
        assert!((e - (1.0 - 1.0 / 1.1)).abs() < 1e-9, "{e}");
        // The same motion in the tool frame: its rotation taken out.
        let r = rotation(&m, &b);
        let tool = r.transpose() * v;
        let e = twist_error(
            &m,
            Task::Position,
            Frame::Tool,
            &[tool.x, tool.y, tool.z, 0.0, 0.0, 0.0],
            &a,
            &b,
        );
        assert!(e < 1e-12, "{e}");
        // As a pose task the base turn also turns the tip about z: asking
        // for no rotation is an error, asking for the turn is none.
        let e = twist_error(&m, Task::Pose, Frame::Base, &asked, &a, &b);
        assert!(e > 0.1, "{e}");
        let turn = [v.x, v.y, v.z, 0.0, 0.0, 1.0];
        let e = twist_error(&m, Task::Pose, Frame::Base, &turn, &a, &b);
        assert!(e < 1e-3, "{e}");
    }
}
