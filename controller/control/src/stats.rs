//! Wake-up lateness and compute-time histograms of the loop (HdrHistogram),
//! since start and over the last status interval. Created with fixed bounds
//! so recording never allocates.

use hdrhistogram::Histogram;
use rtik_shared_types::Percentiles;

use crate::Nanos;

/// Largest value recorded (longer values are clamped to it).
pub const MAX_RECORDED: Nanos = Nanos::from_secs(10);

/// One quantity, since start and since the last interval reset.
pub struct TimeHistograms {
    total: Histogram<u64>,
    interval: Histogram<u64>,
}

impl TimeHistograms {
    pub fn new() -> TimeHistograms {
        let make = || {
            // Two significant digits (1% resolution) keep the counts array
            // small, so the percentiles of a status message cost a few us
            // on the loop thread.
            let mut h = Histogram::<u64>::new_with_bounds(1, MAX_RECORDED.as_nanos(), 2)
                .expect("valid histogram bounds");
            h.auto(false);
            h
        };
        TimeHistograms {
            total: make(),
            interval: make(),
        }
    }

    #[inline]
    pub fn record(&mut self, t: Nanos) {
        let v = t.as_nanos().clamp(1, MAX_RECORDED.as_nanos());
        // In bounds by construction: these cannot fail.
        let _ = self.total.record(v);
        let _ = self.interval.record(v);
    }

    pub fn total(&self) -> Percentiles {
        percentiles(&self.total)
    }

    /// The interval's percentiles; starts a new interval.
    pub fn take_interval(&mut self) -> Percentiles {
        let p = percentiles(&self.interval);
        self.interval.reset();
        p
    }

    /// Everything recorded since start, in nanoseconds.
    pub fn histogram(&self) -> &Histogram<u64> {
        &self.total
    }
}

impl Default for TimeHistograms {
    fn default() -> Self {
        Self::new()
    }
}

fn percentiles(h: &Histogram<u64>) -> Percentiles {
    if h.is_empty() {
        return Percentiles::default();
    }
    let mut q = h.value_at_quantiles([0.5, 0.99, 0.999]);
    Percentiles {
        p50_ns: q.next().unwrap_or(0),
        p99_ns: q.next().unwrap_or(0),
        p999_ns: q.next().unwrap_or(0),
        max_ns: h.max(),
    }
}

/// The loop's two latency quantities.
#[derive(Default)]
pub struct LatencyStats {
    /// Wake time minus deadline.
    pub lateness: TimeHistograms,
    /// Wake to publish.
    pub compute: TimeHistograms,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_and_intervals() {
        let mut r = TimeHistograms::new();
        for v in 1..=1000u64 {
            r.record(Nanos::from_micros(v));
        }
        let p = r.take_interval();
        assert!((p.p50_ns as f64 - 500_000.0).abs() < 5_000.0, "{p:?}");
        assert!(p.max_ns >= 999_000);
        assert_eq!(
            r.take_interval(),
            Percentiles::default(),
            "interval restarts"
        );
        assert_eq!(r.total().max_ns, p.max_ns, "total keeps everything");
        r.record(Nanos::MAX);
        assert!(
            r.total().max_ns >= MAX_RECORDED.as_nanos(),
            "clamped, not lost"
        );
    }
}
