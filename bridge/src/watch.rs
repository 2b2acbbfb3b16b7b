//! What a bridge keeps an eye on: refused payloads (counted; the first and
//! then each tenfold count logged), a peer gone silent (logged once when it
//! stops and once when it comes back) and commands missing in the stream.

use crate::payload::Refused;

/// Counts refusals and says when one should be logged.
#[derive(Debug, Default)]
pub struct Refusals {
    /// How many so far.
    pub count: u64,
    next_log: u64,
    /// The kinds (where from, which check) logged already.
    kinds: Vec<(String, u8)>,
}

impl Refusals {
    /// Counts `r`; the line to log: for the first refusal of each kind
    /// (where from, which check), and for the 10th, 100th, ... in all.
    pub fn refuse(&mut self, r: &Refused) -> Option<String> {
        self.count += 1;
        let (from, check) = r.kind();
        let kind = (from.to_string(), check);
        let new_kind = !self.kinds.contains(&kind);
        if new_kind && self.kinds.len() < 64 {
            self.kinds.push(kind);
        }
        if !new_kind && self.count < self.next_log {
            return None;
        }
        if self.count >= self.next_log {
            self.next_log = self.count.saturating_mul(10).max(10);
        }
        Some(format!("{r} ({} refused so far)", self.count))
    }
}

/// A stream that should keep coming (commands at the controller's rate).
#[derive(Debug)]
pub struct Silence {
    limit_ns: u64,
    last_ns: Option<u64>,
    silent: bool,
}

/// What [`Silence`] saw change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Change {
    /// The first sample.
    First,
    /// Nothing for the limit, after samples came.
    Stopped,
    /// Samples again after a silence.
    Resumed,
}

impl Silence {
    /// Silent after `limit_ns` without a sample.
    pub fn new(limit_ns: u64) -> Self {
        Silence {
            limit_ns,
            last_ns: None,
            silent: false,
        }
    }

    /// A sample at `now_ns`.
    pub fn seen(&mut self, now_ns: u64) -> Option<Change> {
        let change = match (self.last_ns, self.silent) {
            (None, _) => Some(Change::First),
            (Some(_), true) => Some(Change::Resumed),
            _ => None,
        };
        self.last_ns = Some(now_ns);
        self.silent = false;
        change
    }

    /// [`Change::Stopped`] once, when the limit passes without a sample.
    pub fn check(&mut self, now_ns: u64) -> Option<Change> {
        let last = self.last_ns?;
        if !self.silent && now_ns.saturating_sub(last) > self.limit_ns {
            self.silent = true;
            return Some(Change::Stopped);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::payload::Refused;

    #[test]
    fn refusals_are_all_counted_and_logged_at_each_tenfold() {
        let r = Refused::Layout {
            from: "k".into(),
            type_name: "rtik::Target",
            theirs: 1,
        };
        let mut f = Refusals::default();
        let logged: Vec<u64> = (1..=1000).filter_map(|i| f.refuse(&r).map(|_| i)).collect();
        assert_eq!(logged, vec![1, 10, 100, 1000]);
        assert_eq!(f.count, 1000);
        // Another kind is said at once, then counted with the rest.
        let short = Refused::Length {
            from: "k".into(),
            type_name: "rtik::Target",
            want: 304,
            got: 3,
        };
        assert!(f.refuse(&short).unwrap().contains("1001 refused so far"));
        assert_eq!(f.refuse(&short), None);
        let elsewhere = Refused::Length {
            from: "j".into(),
            type_name: "rtik::Target",
            want: 304,
            got: 3,
        };
        assert!(
            f.refuse(&elsewhere).is_some(),
            "another source is another kind"
        );
    }

    #[test]
    fn silence_is_said_once_and_its_end_once() {
        let mut s = Silence::new(100);
        assert_eq!(s.check(1_000), None, "nothing before the first sample");
        assert_eq!(s.seen(1_000), Some(Change::First));
        assert_eq!(s.seen(1_050), None);
        assert_eq!(s.check(1_150), None, "exactly the limit is not silence");
        assert_eq!(s.check(1_151), Some(Change::Stopped));
        assert_eq!(s.check(5_000), None, "said once");
        assert_eq!(s.seen(5_001), Some(Change::Resumed));
        assert_eq!(s.check(5_050), None);
    }
}
