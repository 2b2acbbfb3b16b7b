//! What the tests of the stream analysis stand on: the seed-like limits and
//! a recorded jog stream.

use rtik_shared_types::{ControllerState, JointCommand, Mode, Slowing};

use super::StreamRun;
use rtik_client::limits::CommandLimits;

pub fn limits(n: usize) -> CommandLimits {
    CommandLimits {
        lower: vec![-3.0; n],
        upper: vec![3.0; n],
        velocity: vec![2.0; n],
        acceleration: vec![10.0; n],
        jerk: vec![100.0; n],
        jerk_limited: true,
    }
}

fn command(tick: u64, seq: u64, qdot: f64, state: ControllerState, mode: Mode) -> JointCommand {
    let mut c = JointCommand {
        tick,
        joint_count: 1,
        target_sequence: seq,
        trajectory_time_ns: (tick + 1) * 1_000_000,
        state: state as u32,
        mode: mode as u32,
        ..JointCommand::default()
    };
    c.qdot[0] = qdot;
    c.q[0] = 0.001 * tick as f64;
    c
}

/// A jog stream of samples 1..=3 at 1 rad/s from tick 10; the last
/// sample taken at tick 30; the timeout at tick 130; `rest` ticks later
/// at rest.
pub fn stream(rest: u64, error_at: Option<u64>) -> StreamRun {
    let mut commands = Vec::new();
    for k in 0..10 {
        commands.push(command(k, 0, 0.0, ControllerState::Converged, Mode::Joint));
    }
    for k in 10..130 {
        let seq = if k < 20 {
            1
        } else if k < 30 {
            2
        } else {
            3
        };
        let mut c = command(k, seq, 1.0, ControllerState::Tracking, Mode::Jog);
        if Some(k) == error_at {
            c.qdot[0] = 2.0;
        }
        commands.push(c);
    }
    for k in 130..130 + rest {
        let mut c = command(k, 3, 0.5, ControllerState::Tracking, Mode::Jog);
        c.slowing = Slowing::Timeout as u32;
        commands.push(c);
    }
    let q = commands.last().unwrap().q[0];
    for k in 130 + rest..130 + rest + 25 {
        let mut c = command(k, 3, 0.0, ControllerState::Holding, Mode::Idle);
        c.q[0] = q;
        commands.push(c);
    }
    StreamRun {
        commands,
        first_seq: 1,
        last_seq: 3,
        sent: 3,
    }
}
