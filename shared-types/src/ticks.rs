//! Command ticks that never arrived, counted from the gaps in the tick
//! numbers a reader of `<instance>/command` sees.

/// The gaps in the tick numbers seen. A tick at or before the last one is
/// a restarted controller's (its ticks start again): not a gap.
#[derive(Clone, Copy, Debug, Default)]
pub struct TickGaps {
    last: Option<u64>,
    /// Ticks missed so far.
    pub missed: u64,
}

impl TickGaps {
    /// Notes the tick of the next command received.
    pub fn see(&mut self, tick: u64) {
        if let Some(t) = self.last {
            self.missed = self
                .missed
                .saturating_add(tick.saturating_sub(t.saturating_add(1)));
        }
        self.last = Some(tick);
    }

    /// A new controller process: its ticks start again.
    pub fn restart(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_in_the_ticks_count_as_missed_and_a_restart_is_not_one() {
        let mut g = TickGaps::default();
        for t in [1, 2, 3, 7, 8, 1, 2] {
            g.see(t);
        }
        assert_eq!(g.missed, 3, "4, 5 and 6; the restart at 1 is not a gap");
        g.restart();
        g.see(u64::MAX);
        g.see(1);
        assert_eq!(g.missed, 3);
    }
}
