//! The axes' ticks and labels: decades of a log latency axis, round steps
//! of a linear one, and numbers written as they read on an axis or a limit.

/// The ticks of a log latency axis that covers `lo..=hi` (microseconds):
/// the powers of ten from the one at or below `lo` to the one at or above
/// `hi`, at least two.
pub fn decade_ticks(lo: f64, hi: f64) -> Vec<f64> {
    // Below 1 ns nothing is measured; the slack keeps 1000.0 in its decade.
    let lo = lo.max(1e-3).log10();
    let hi = hi.max(1e-3).log10();
    let first = (lo + 1e-9).floor() as i32;
    let last = ((hi - 1e-9).ceil() as i32).max(first + 1);
    (first..=last).map(|e| 10f64.powi(e)).collect()
}

/// A latency in microseconds as an axis label: "100 ns", "1 us", "10 ms", "1 s".
pub fn latency_label(us: f64) -> String {
    let (v, unit) = if us < 1.0 {
        (us * 1e3, "ns")
    } else if us < 1e3 {
        (us, "us")
    } else if us < 1e6 {
        (us / 1e3, "ms")
    } else {
        (us / 1e6, "s")
    };
    format!("{} {unit}", (v * 1e6).round() / 1e6)
}

/// A number as an axis label, with the decimals a tick `step` needs.
pub(super) fn tick_label(v: f64, step: f64) -> String {
    let decimals = (-step.abs().max(1e-12).log10().floor()).clamp(0.0, 9.0) as usize;
    let s = format!("{v:.decimals$}");
    // "-0" and "-0.00" are 0.
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".to_string()
    } else {
        s
    }
}

/// A limit's value as a label: four significant digits.
pub fn limit_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    // Rounded to four digits first, so 0.99999 is 1.000, not 1.0000.
    let v: f64 = format!("{v:.3e}").parse().unwrap_or(v);
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 9) as usize;
    format!("{v:.digits$}")
}

/// Ticks at a round step (1, 2 or 5 times a power of ten) within
/// `lo..=hi`: the largest such step that gives at least `n` of them; and
/// the step.
pub fn nice_ticks(lo: f64, hi: f64, n: usize) -> (Vec<f64>, f64) {
    let span = (hi - lo).abs().max(1e-12);
    let ticks = |step: f64| {
        let first = (lo / step - 1e-9).ceil() as i64;
        let last = (hi / step + 1e-9).floor() as i64;
        (first..=last)
            .map(|k| k as f64 * step)
            .collect::<Vec<f64>>()
    };
    // From a power of ten at least the span down (10, 5, 2, 1, 0.5, ...
    // times it), until enough ticks fit.
    let mut decade = 10f64.powf(span.log10().ceil());
    for _ in 0..40 {
        for step in [decade, decade / 2.0, decade / 5.0] {
            let t = ticks(step);
            if t.len() >= n.max(1) {
                return (t, step);
            }
        }
        decade /= 10.0;
    }
    (vec![lo, hi], span)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_ticks_are_the_decades_the_data_spans() {
        let ticks: Vec<String> = decade_ticks(1.2, 78_000.0)
            .into_iter()
            .map(latency_label)
            .collect();
        assert_eq!(
            ticks,
            ["1 us", "10 us", "100 us", "1 ms", "10 ms", "100 ms"]
        );
    }

    #[test]
    fn data_on_a_decade_needs_no_decade_beyond_it() {
        assert_eq!(decade_ticks(1.0, 1000.0), [1.0, 10.0, 100.0, 1000.0]);
        assert_eq!(decade_ticks(3.0, 4.0), [1.0, 10.0]);
        assert_eq!(decade_ticks(0.0, 0.0), [1e-3, 1e-2]);
    }

    #[test]
    fn latency_labels_name_their_unit() {
        assert_eq!(latency_label(0.1), "100 ns");
        assert_eq!(latency_label(1e3), "1 ms");
        assert_eq!(latency_label(1e7), "10 s");
    }

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        let (t, step) = nice_ticks(-3.3, 3.3, 3);
        assert_eq!(step, 2.0);
        assert_eq!(t, [-2.0, 0.0, 2.0]);
        let (t, step) = nice_ticks(-550.0, 550.0, 3);
        assert_eq!((t, step), (vec![-500.0, 0.0, 500.0], 500.0));
        let (t, step) = nice_ticks(0.0, 4.99, 5);
        assert_eq!((t, step), (vec![0.0, 1.0, 2.0, 3.0, 4.0], 1.0));
        let (t, step) = nice_ticks(0.0, 0.37, 4);
        assert!((step - 0.1).abs() < 1e-12 && t.len() == 4, "{t:?}");
        assert_eq!(tick_label(-0.0, 0.1), "0");
        assert_eq!(tick_label(0.30000000000000004, 0.1), "0.3");
        assert_eq!(limit_label(std::f64::consts::PI), "3.142");
        assert_eq!(limit_label(-523.5987), "-523.6");
        assert_eq!(limit_label(0.99999), "1.000");
    }
}
