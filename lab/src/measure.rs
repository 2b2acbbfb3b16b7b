//! What every scenario measures with: latency histograms, microseconds, the
//! percentile row of a summary, the gaps in a command stream, and the
//! verdict checks several scenarios share.

use hdrhistogram::Histogram;
use rtik_shared_types::JointCommand;

use crate::report::Report;

/// A latency histogram in nanoseconds, bounded (1 ns .. 60 s, 3 digits) so
/// recording never allocates.
pub fn latency_histogram() -> Histogram<u64> {
    let mut h = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).expect("valid bounds");
    h.auto(false);
    h
}

/// Records `ns` clamped into the histogram's range (never allocates).
pub fn record(h: &mut Histogram<u64>, ns: u64) {
    let _ = h.record(ns.clamp(h.low(), h.high()));
}

/// Nanoseconds as microseconds.
pub fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

/// Nanoseconds as milliseconds.
pub fn ms(ns: u64) -> f64 {
    ns as f64 * 1e-6
}

/// One summary line of a latency histogram: p50, p99, p99.9 and max in us.
pub fn percentile_row(name: &str, h: &Histogram<u64>) -> String {
    format!(
        "  {name:<34} p50 {:9.2}  p99 {:9.2}  p99.9 {:9.2}  max {:9.2} us  (n = {})",
        us(h.value_at_quantile(0.5)),
        us(h.value_at_quantile(0.99)),
        us(h.value_at_quantile(0.999)),
        us(h.max()),
        h.len()
    )
}

/// Whether a command's joint positions or velocities hold NaN or infinity.
pub fn non_finite(c: &JointCommand) -> bool {
    let n = c.joint_count as usize;
    !c.q[..n]
        .iter()
        .chain(c.qdot[..n].iter())
        .all(|x| x.is_finite())
}

/// The verdict checks of a command stream: no missed tick, no NaN.
pub fn check_stream(r: &mut Report, missed: u64, non_finite: u64) {
    if missed > 0 {
        r.fail(format!("{missed} command tick(s) missed"));
    }
    if non_finite > 0 {
        r.fail(format!("{non_finite} command(s) with NaN or infinity"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_outside_the_range_are_clamped_not_lost() {
        let mut h = latency_histogram();
        record(&mut h, 0);
        record(&mut h, u64::MAX);
        assert_eq!(h.len(), 2);
    }
}
