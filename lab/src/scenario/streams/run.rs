//! A stream as it went: [`record`] sends the samples at their rate, then
//! receives until the arm is at rest, and keeps every command in a
//! [`StreamRun`].

use rtik_shared_types::{monotonic_ns, JointCommand, Mode, Slowing};

use super::{at_rest, StreamParams, Watch, GIVE_UP_NS, REST_CONFIRM};
use crate::scenario::ScenarioError;
use rtik_client::{ClientError, Connection};

/// What a stream left: every command from the first sample's send to the
/// end of the rest check, and the samples' sequence numbers.
#[derive(Clone, Debug, Default)]
pub struct StreamRun {
    pub commands: Vec<JointCommand>,
    pub first_seq: u64,
    pub last_seq: u64,
    pub sent: u64,
}

impl StreamRun {
    /// Whether a command serves one of the stream's samples.
    pub fn serves(&self, c: &JointCommand) -> bool {
        c.target_sequence >= self.first_seq && c.target_sequence <= self.last_seq
    }

    /// The command's index where the last sample was first served.
    pub(super) fn last_taken(&self) -> Option<usize> {
        self.commands
            .iter()
            .position(|c| c.target_sequence == self.last_seq)
    }

    /// The index of the first command of the final stop: the one after the
    /// last command that moved on the stream (not ramping to rest on a
    /// timeout). A stop mid-way (the client's samples stalled past the
    /// timeout) is not the final one.
    pub(super) fn final_stop(&self) -> Option<usize> {
        self.commands
            .iter()
            .rposition(|c| self.serves(c) && streaming(c) && c.slowing != Slowing::Timeout as u32)
            .map(|i| i + 1)
    }
}

/// A command serving a twist or jog stream.
pub(super) fn streaming(c: &JointCommand) -> bool {
    c.mode == Mode::Twist as u32 || c.mode == Mode::Jog as u32
}

/// Streams samples (`send` sends one, returning its sequence) at
/// `stream.rate` for `stream.duration`, then stops and receives until the
/// arm is at rest on the last sample's stream and stays so for
/// [`REST_CONFIRM`] commands, or [`GIVE_UP_NS`] of trajectory time past
/// the timeout have gone by.
pub fn record(
    conn: &mut Connection,
    stream: &StreamParams,
    w: &mut Watch,
    mut send: impl FnMut(&mut Connection) -> Result<u64, ClientError>,
) -> Result<StreamRun, ScenarioError> {
    let interval = (1e9 / stream.rate) as u64;
    let mut rec = StreamRun {
        commands: Vec::with_capacity(((stream.duration + 2.0) * 1100.0) as usize),
        ..StreamRun::default()
    };
    let start = monotonic_ns();
    let end = start + (stream.duration * 1e9) as u64;
    let mut next_send = start;
    while monotonic_ns() < end {
        let now = monotonic_ns();
        if now >= next_send {
            w.stalls.late(next_send, now);
            let seq = send(conn)?;
            if rec.sent == 0 {
                rec.first_seq = seq;
            }
            rec.last_seq = seq;
            rec.sent += 1;
            next_send += interval;
        }
        if let Some(c) = conn.poll_command()? {
            w.see(&c.command);
            rec.commands.push(c.command);
        } else {
            std::hint::spin_loop();
        }
    }
    // Stopped sending: on to rest, on the trajectory clock.
    let give_up_after = stream.timeout_ns() + GIVE_UP_NS;
    let mut since = rec.commands.last().map(|c| c.trajectory_time_ns);
    let mut rest_seen = None::<usize>;
    loop {
        let c = conn.wait_command(|_| true)?.command;
        w.see(&c);
        rec.commands.push(c);
        let t0 = *since.get_or_insert(c.trajectory_time_ns);
        if rest_seen.is_none() && c.target_sequence == rec.last_seq && at_rest(&c) {
            rest_seen = Some(rec.commands.len() - 1);
        }
        if rest_seen.is_some_and(|i| rec.commands.len() > i + REST_CONFIRM) {
            break;
        }
        if c.trajectory_time_ns.saturating_sub(t0) > give_up_after {
            break;
        }
    }
    Ok(rec)
}
