//! The targets of a tick, in each sender's order, with nothing lost unsaid.
//!
//! `I/target` overwrites a sender's oldest sample when its buffer is full
//! (iceoryx2's safe overflow), so a halt followed at once by a flood of
//! goals from the same sender could vanish. Senders therefore send every
//! halt and resume a second time on `I/halt`, after the first. The intake
//! remembers, per sender (`client_id`), the newest sequence number it took;
//! a copy from `I/halt` newer than that, whose original never came before a
//! later target of the same sender (or by the end of the tick), was lost
//! and is taken in its place, in its sender's order. Sequence gaps that no
//! copy fills are counted as targets lost.
//!
//! Pure and allocation-free: the shell drains `I/halt` into
//! [`Intake::hold`], then hands each `I/target` sample to
//! [`Intake::target`] and ends the tick with [`Intake::end_tick`]; each
//! calls `take` for every target, in order.

use crate::{Kind, Target};

/// Senders remembered at once; the one heard of longest ago makes room.
pub const INTAKE_CLIENTS: usize = 16;

/// Copies from `I/halt` held in one tick; more are counted and dropped.
pub const INTAKE_HALTS: usize = 64;

#[derive(Clone, Copy, Debug, Default)]
struct Sender {
    client_id: u64,
    /// The newest sequence number taken from it (0: none yet).
    last: u64,
    /// When it was last heard of (the intake's own tick count).
    heard: u64,
    used: bool,
}

/// Per-sender sequence bookkeeping and the tick's `I/halt` copies.
#[derive(Clone, Debug)]
pub struct Intake {
    senders: [Sender; INTAKE_CLIENTS],
    halts: [Target; INTAKE_HALTS],
    held: usize,
    tick: u64,
    /// Targets missing by their senders' sequence numbers.
    pub lost: u64,
    /// Halts and resumes taken from `I/halt` because their original was
    /// lost.
    pub recovered: u64,
    /// `I/halt` samples not taken: another kind than halt or resume, or
    /// more than [`INTAKE_HALTS`] in a tick.
    pub refused: u64,
}

impl Default for Intake {
    fn default() -> Self {
        Intake {
            senders: [Sender::default(); INTAKE_CLIENTS],
            halts: [Target::of_kind(Kind::Halt, 0, 0); INTAKE_HALTS],
            held: 0,
            tick: 0,
            lost: 0,
            recovered: 0,
            refused: 0,
        }
    }
}

impl Intake {
    /// A copy of a halt or resume from `I/halt`, held for this tick.
    pub fn hold(&mut self, t: &Target) {
        let copy = matches!(t.check(), Ok(Kind::Halt | Kind::Resume));
        if !copy || self.held == INTAKE_HALTS {
            self.refused = self.refused.saturating_add(1);
            return;
        }
        self.halts[self.held] = *t;
        self.held += 1;
    }

    /// A target from `I/target`: first any held copy of the same sender
    /// it comes after whose original was lost, then the target.
    pub fn target(&mut self, t: &Target, mut take: impl FnMut(&Target)) {
        self.take_lost_before(t.client_id, Some(t.sequence), &mut take);
        let s = self.sender(t.client_id);
        let last = self.senders[s].last;
        if t.sequence > last {
            if last > 0 && t.client_id != 0 {
                self.lost = self.lost.saturating_add(t.sequence - last - 1);
            }
            self.senders[s].last = t.sequence;
        } else if t.sequence > 0 {
            // A lower number: the sender started over (or wrapped).
            self.senders[s].last = t.sequence;
        }
        take(t);
    }

    /// The tick's drain is done: held copies whose originals never came
    /// were lost; they are taken now, each sender's in order.
    pub fn end_tick(&mut self, mut take: impl FnMut(&Target)) {
        for i in 0..self.held {
            let id = self.halts[i].client_id;
            self.take_lost_before(id, None, &mut take);
        }
        self.held = 0;
        self.tick += 1;
    }

    /// Takes, in sequence order, the held copies of `client_id` newer than
    /// its last taken target and older than `before` (all, for `None`).
    fn take_lost_before(
        &mut self,
        client_id: u64,
        before: Option<u64>,
        take: &mut impl FnMut(&Target),
    ) {
        loop {
            let s = self.sender(client_id);
            let last = self.senders[s].last;
            let mut next: Option<usize> = None;
            for i in 0..self.held {
                let h = &self.halts[i];
                let newer = h.client_id == client_id && h.sequence > last;
                let earlier = before.is_none_or(|b| h.sequence < b);
                if newer && earlier && next.is_none_or(|n| h.sequence < self.halts[n].sequence) {
                    next = Some(i);
                }
            }
            let Some(i) = next else {
                return;
            };
            let h = self.halts[i];
            if last > 0 && client_id != 0 {
                self.lost = self.lost.saturating_add(h.sequence - last - 1);
            }
            self.senders[s].last = h.sequence;
            self.recovered = self.recovered.saturating_add(1);
            take(&h);
        }
    }

    /// The slot of `client_id`, made (in place of the one heard of longest
    /// ago) if it has none.
    fn sender(&mut self, client_id: u64) -> usize {
        let tick = self.tick;
        if let Some(i) = self
            .senders
            .iter()
            .position(|s| s.used && s.client_id == client_id)
        {
            self.senders[i].heard = tick;
            return i;
        }
        let i = (0..INTAKE_CLIENTS)
            .min_by_key(|&i| {
                let s = &self.senders[i];
                if s.used {
                    s.heard + 1
                } else {
                    0
                }
            })
            .unwrap_or(0);
        self.senders[i] = Sender {
            client_id,
            last: 0,
            heard: tick,
            used: true,
        };
        i
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target(kind: Kind, client_id: u64, sequence: u64) -> Target {
        let mut t = match kind {
            Kind::Goal => Target::position(sequence, 0, [1.0, 2.0, 3.0]),
            k => Target::of_kind(k, sequence, 0),
        };
        t.client_id = client_id;
        t
    }

    /// Runs one tick: `halts` on `I/halt`, then `targets` on `I/target`;
    /// returns (client, sequence, kind) of each target taken, in order.
    fn tick(intake: &mut Intake, halts: &[Target], targets: &[Target]) -> Vec<(u64, u64, u32)> {
        let mut taken = Vec::new();
        for h in halts {
            intake.hold(h);
        }
        for t in targets {
            intake.target(t, |x| taken.push((x.client_id, x.sequence, x.kind)));
        }
        intake.end_tick(|x| taken.push((x.client_id, x.sequence, x.kind)));
        taken
    }

    const HALT: u32 = Kind::Halt as u32;
    const RESUME: u32 = Kind::Resume as u32;
    const GOAL: u32 = Kind::Goal as u32;

    #[test]
    fn a_halt_whose_original_came_is_taken_once() {
        let mut i = Intake::default();
        let taken = tick(
            &mut i,
            &[target(Kind::Halt, 7, 2)],
            &[
                target(Kind::Goal, 7, 1),
                target(Kind::Halt, 7, 2),
                target(Kind::Goal, 7, 3),
            ],
        );
        assert_eq!(taken, vec![(7, 1, GOAL), (7, 2, HALT), (7, 3, GOAL)]);
        assert_eq!((i.lost, i.recovered), (0, 0));
    }

    #[test]
    fn a_halt_lost_behind_a_flood_is_taken_in_its_place() {
        let mut i = Intake::default();
        tick(&mut i, &[], &[target(Kind::Goal, 7, 1)]);
        // The halt (2) and the goals 3..=236 were overwritten; 237..=300
        // remain in the buffer.
        let flood: Vec<Target> = (237..=300).map(|s| target(Kind::Goal, 7, s)).collect();
        let taken = tick(&mut i, &[target(Kind::Halt, 7, 2)], &flood);
        assert_eq!(taken[0], (7, 2, HALT), "the halt before the goals after it");
        assert_eq!(taken.len(), 65);
        assert_eq!(i.recovered, 1);
        assert_eq!(i.lost, 234, "3..=236 lost, the halt recovered");
    }

    #[test]
    fn a_halt_copy_of_the_next_tick_is_not_taken_again() {
        let mut i = Intake::default();
        // The original in this tick, its copy sent after this tick's
        // `I/halt` drain, and a resume after it.
        tick(
            &mut i,
            &[],
            &[target(Kind::Halt, 7, 1), target(Kind::Resume, 7, 2)],
        );
        let taken = tick(
            &mut i,
            &[target(Kind::Halt, 7, 1), target(Kind::Resume, 7, 2)],
            &[],
        );
        assert!(taken.is_empty(), "{taken:?}");
    }

    #[test]
    fn a_lost_resume_is_taken_and_the_halt_before_it_is_not_undone() {
        let mut i = Intake::default();
        tick(&mut i, &[], &[target(Kind::Goal, 3, 1)]);
        let taken = tick(
            &mut i,
            &[target(Kind::Halt, 3, 2), target(Kind::Resume, 3, 4)],
            &[target(Kind::Halt, 3, 2), target(Kind::Goal, 3, 5)],
        );
        assert_eq!(taken, vec![(3, 2, HALT), (3, 4, RESUME), (3, 5, GOAL)]);
        assert_eq!(i.lost, 1, "the goal 3");
    }

    #[test]
    fn senders_are_kept_apart_and_a_restart_counts_no_gap() {
        let mut i = Intake::default();
        tick(
            &mut i,
            &[],
            &[target(Kind::Goal, 1, 10), target(Kind::Goal, 2, 1)],
        );
        tick(
            &mut i,
            &[],
            &[target(Kind::Goal, 2, 2), target(Kind::Goal, 1, 1)],
        );
        assert_eq!(i.lost, 0);
        tick(&mut i, &[], &[target(Kind::Goal, 2, 5)]);
        assert_eq!(i.lost, 2);
    }

    #[test]
    fn other_kinds_and_too_many_copies_are_refused_and_counted() {
        let mut i = Intake::default();
        let mut halts = vec![target(Kind::Goal, 1, 1)];
        halts.extend((0..INTAKE_HALTS as u64 + 3).map(|s| target(Kind::Halt, 1, s + 2)));
        tick(&mut i, &halts, &[]);
        assert_eq!(i.refused, 4);
        assert_eq!(i.recovered, INTAKE_HALTS as u64);
    }

    #[test]
    fn more_senders_than_slots_evict_the_longest_silent() {
        let mut i = Intake::default();
        for c in 1..=INTAKE_CLIENTS as u64 + 1 {
            tick(&mut i, &[], &[target(Kind::Goal, c, 1)]);
        }
        // Sender 1 was evicted: its next target starts afresh, no gap.
        tick(&mut i, &[], &[target(Kind::Goal, 1, 9)]);
        assert_eq!(i.lost, 0);
        // The last one is still known.
        tick(
            &mut i,
            &[],
            &[target(Kind::Goal, INTAKE_CLIENTS as u64 + 1, 3)],
        );
        assert_eq!(i.lost, 1);
    }
}
