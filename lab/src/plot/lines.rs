//! The lines a plot draws from a series' points: split at NaN values,
//! thinned to an envelope that keeps the spikes, over the range the data
//! span.

/// `points` split at NaN values into segments, each thinned to at most
/// about `2 * buckets` points by keeping the lowest and highest value of
/// every bucket (in time order), so a one-tick spike still shows.
pub fn envelope(points: &[(f64, f64)], buckets: usize) -> Vec<Vec<(f64, f64)>> {
    let mut segments: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current = Vec::new();
    for &p in points {
        if p.1.is_finite() && p.0.is_finite() {
            current.push(p);
        } else if !current.is_empty() {
            segments.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        segments.push(current);
    }
    let total: usize = segments.iter().map(Vec::len).sum();
    let size = total.div_ceil(buckets.max(1)).max(1);
    if size == 1 {
        return segments;
    }
    segments
        .into_iter()
        .map(|seg| {
            let mut out = Vec::with_capacity(2 * seg.len() / size + 2);
            for chunk in seg.chunks(size) {
                let lo = chunk.iter().min_by(|a, b| a.1.total_cmp(&b.1));
                let hi = chunk.iter().max_by(|a, b| a.1.total_cmp(&b.1));
                if let (Some(&lo), Some(&hi)) = (lo, hi) {
                    if lo.0 <= hi.0 {
                        out.extend([lo, hi]);
                    } else {
                        out.extend([hi, lo]);
                    }
                }
            }
            out.dedup();
            out
        })
        .collect()
}

/// The range of the finite values of `points` and `extra` (lowest,
/// highest), widened by 5% (and to a unit span around a single value).
pub(super) fn value_range(points: &[&[(f64, f64)]], extra: &[f64]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in points
        .iter()
        .flat_map(|p| p.iter().map(|x| x.1))
        .chain(extra.iter().copied())
        .filter(|v| v.is_finite())
    {
        (lo, hi) = (lo.min(v), hi.max(v));
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * hi.abs().max(1.0) {
        let pad = (0.5 * hi.abs()).max(0.5);
        return (lo - pad, hi + pad);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// The time span of `points` (first and last finite time).
pub(super) fn time_range(points: &[&[(f64, f64)]]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for t in points
        .iter()
        .flat_map(|p| p.iter().map(|x| x.0))
        .filter(|t| t.is_finite())
    {
        (lo, hi) = (lo.min(t), hi.max(t));
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    (lo, if hi > lo { hi } else { lo + 1e-9 })
}

/// The polylines of a curve's segments, mapped by `sx`, `sy`.
pub(super) fn polylines(
    points: &[(f64, f64)],
    buckets: usize,
    color: &str,
    width: f64,
    sx: impl Fn(f64) -> f64,
    sy: impl Fn(f64) -> f64,
) -> String {
    let mut s = String::new();
    for seg in envelope(points, buckets) {
        let path: Vec<String> = seg
            .iter()
            .map(|(x, y)| format!("{:.2},{:.2}", sx(*x), sy(*y)))
            .collect();
        if path.len() == 1 {
            let (x, y) = (sx(seg[0].0), sy(seg[0].1));
            s += &format!("<circle cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"1.5\" fill=\"{color}\"/>\n");
        } else if !path.is_empty() {
            s += &format!(
                "<polyline fill=\"none\" stroke=\"{color}\" stroke-width=\"{width}\" stroke-linejoin=\"round\" points=\"{}\"/>\n",
                path.join(" ")
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_envelope_thins_a_long_series_but_keeps_its_spikes_and_breaks() {
        let mut pts: Vec<(f64, f64)> = (0..10_000).map(|k| (k as f64, 0.0)).collect();
        pts[4321].1 = 7.0;
        pts[5000].1 = f64::NAN;
        let segs = envelope(&pts, 100);
        assert_eq!(segs.len(), 2, "the NaN breaks the line");
        let n: usize = segs.iter().map(Vec::len).sum();
        assert!(n <= 2 * 100 + 4, "{n}");
        assert!(segs.iter().flatten().any(|p| *p == (4321.0, 7.0)));
        // Short series stay as they are.
        assert_eq!(envelope(&pts[..50], 100), vec![pts[..50].to_vec()]);
    }
}
