//! SVG plots, written by hand (a few hundred bytes of markup each; no plotting
//! dependency needed): the latency percentile distribution on HdrHistogram's
//! log axis, time series with their bound, each joint's motion against its
//! limits (a panel per joint), and the arm's pose in top and side views.

use hdrhistogram::Histogram;

const COLORS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
];

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn header(w: f64, h: f64) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    )
}

/// The SVG header, a centred title and the plot area's frame
/// (`left, top, width, height`).
fn titled_frame(w: f64, h: f64, title: &str, (l, t, pw, ph): (f64, f64, f64, f64)) -> String {
    let mut s = header(w, h);
    s += &format!(
        "<text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        w / 2.0,
        esc(title)
    );
    s += &format!("<rect x=\"{l}\" y=\"{t}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"#444\"/>\n");
    s
}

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

/// Latency by percentile, as HdrHistogram's plotter draws it: x is
/// `1/(1-percentile)` on a log axis (50%, 90%, 99%, ... at equal steps), y the
/// latency on a log axis too (1 us, 10 us, ... 1 ms), so the median and the
/// tail both read. Histograms hold nanoseconds.
pub fn percentile_plot(title: &str, series: &[(&str, &Histogram<u64>)]) -> String {
    // The right margin holds half of "99.999%"; the legend goes below the
    // axis title, one row per series, so no curve runs through it.
    let (w, l, r, t, ph) = (760.0, 90.0, 45.0, 40.0, 340.0);
    let pw = w - l - r;
    let legend_top = t + ph + 64.0;
    let h = legend_top + 18.0 * series.len() as f64;
    let max_nines = 5.0; // up to 99.999%
    let (mut ymin, mut ymax) = (f64::INFINITY, 0.0f64);
    let mut lines = Vec::new();
    for (_, hist) in series {
        let mut pts = Vec::new();
        if !hist.is_empty() {
            for v in hist.iter_quantiles(5) {
                let q = v.quantile_iterated_to();
                if q >= 1.0 {
                    continue;
                }
                let x = (1.0 / (1.0 - q)).log10().min(max_nines);
                let y = v.value_iterated_to() as f64 / 1000.0;
                (ymin, ymax) = (ymin.min(y), ymax.max(y));
                pts.push((x, y));
            }
        }
        lines.push(pts);
    }
    let ticks = if ymax > 0.0 {
        decade_ticks(ymin, ymax)
    } else {
        decade_ticks(1.0, 10.0)
    };
    let (lo, hi) = (ticks[0].log10(), ticks[ticks.len() - 1].log10());
    let sx = |x: f64| l + x / max_nines * pw;
    let sy = |y: f64| t + ph - (y.max(ticks[0]).log10() - lo) / (hi - lo) * ph;
    let mut s = titled_frame(w, h, title, (l, t, pw, ph));
    for (i, label) in ["0%", "90%", "99%", "99.9%", "99.99%", "99.999%"]
        .iter()
        .enumerate()
    {
        let x = sx(i as f64);
        s += &format!(
            "<line x1=\"{x}\" y1=\"{t}\" x2=\"{x}\" y2=\"{}\" stroke=\"#ddd\"/>\n",
            t + ph
        );
        s += &format!(
            "<text x=\"{x}\" y=\"{}\" text-anchor=\"middle\">{label}</text>\n",
            t + ph + 18.0
        );
    }
    for (k, &v) in ticks.iter().enumerate() {
        let y = sy(v);
        s += &format!(
            "<line x1=\"{l}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"#ccc\"/>\n",
            l + pw
        );
        s += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>\n",
            l - 6.0,
            y + 4.0,
            latency_label(v)
        );
        // 2x .. 9x of each decade; 2x and 5x labelled on a short axis
        if k + 1 < ticks.len() {
            for m in 2..10 {
                let y = sy(v * m as f64);
                s += &format!(
                    "<line x1=\"{l}\" y1=\"{y:.2}\" x2=\"{}\" y2=\"{y:.2}\" stroke=\"#f0f0f0\"/>\n",
                    l + pw
                );
                if ticks.len() <= 3 && (m == 2 || m == 5) {
                    s += &format!(
                        "<text x=\"{}\" y=\"{:.2}\" text-anchor=\"end\" font-size=\"10\" fill=\"#666\">{}</text>\n",
                        l - 6.0,
                        y + 4.0,
                        latency_label(v * m as f64)
                    );
                }
            }
        }
    }
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">percentile</text>\n",
        l + pw / 2.0,
        t + ph + 40.0
    );
    s += &format!("<text x=\"14\" y=\"{}\" transform=\"rotate(-90 14 {})\" text-anchor=\"middle\">latency (log scale)</text>\n", t + ph / 2.0, t + ph / 2.0);
    for (i, ((name, _), pts)) in series.iter().zip(&lines).enumerate() {
        let c = COLORS[i % COLORS.len()];
        let path: Vec<String> = pts
            .iter()
            .map(|(x, y)| format!("{:.2},{:.2}", sx(*x), sy(*y)))
            .collect();
        if !path.is_empty() {
            s += &format!(
                "<polyline fill=\"none\" stroke=\"{c}\" stroke-width=\"2\" points=\"{}\"/>\n",
                path.join(" ")
            );
        }
        let ly = legend_top + 18.0 * i as f64;
        s += &format!(
            "<rect x=\"{}\" y=\"{}\" width=\"12\" height=\"4\" fill=\"{c}\"/>\n",
            l + 10.0,
            ly - 4.0
        );
        s += &format!("<text x=\"{}\" y=\"{ly}\">{}</text>\n", l + 28.0, esc(name));
    }
    s + "</svg>\n"
}

/// A curve of a [`time_plot`]: its legend label and its (seconds, value)
/// points, in time order; a NaN value breaks the line there.
pub struct Curve<'a> {
    pub label: &'a str,
    pub points: &'a [(f64, f64)],
}

/// A labelled horizontal line across a plot: a bound or a limit.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    pub label: String,
    pub value: f64,
}

/// A number as an axis label, with the decimals a tick `step` needs.
fn tick_label(v: f64, step: f64) -> String {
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
fn value_range(points: &[&[(f64, f64)]], extra: &[f64]) -> (f64, f64) {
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
fn time_range(points: &[&[(f64, f64)]]) -> (f64, f64) {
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
fn polylines(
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

/// Stretches of time shaded grey in a [`time_plot`], named in its legend.
pub struct Shaded<'a> {
    pub label: &'a str,
    /// (from, to) seconds.
    pub spans: &'a [(f64, f64)],
}

/// Time series against time (seconds): one curve per series, each in its
/// colour and named in a legend below the axis, `levels` (a bound) as
/// dashed lines labelled at the right, and `shaded` stretches of time (if
/// any) in grey behind them.
pub fn time_plot(
    title: &str,
    y_label: &str,
    curves: &[Curve],
    levels: &[Level],
    shaded: Option<&Shaded>,
) -> String {
    let (w, l, r, t, ph) = (860.0, 90.0, 110.0, 40.0, 300.0);
    let pw = w - l - r;
    let legend_top = t + ph + 62.0;
    let rows = curves.len() + usize::from(shaded.is_some());
    let h = legend_top + 18.0 * rows as f64;
    let all: Vec<&[(f64, f64)]> = curves.iter().map(|c| c.points).collect();
    let (x0, x1) = time_range(&all);
    let level_values: Vec<f64> = levels.iter().map(|v| v.value).collect();
    let (mut y0, y1) = value_range(&all, &level_values);
    // An error or a magnitude: the axis starts at 0 when nothing is below.
    if all
        .iter()
        .flat_map(|p| p.iter())
        .all(|p| p.1.is_nan() || p.1 >= 0.0)
        && y0 < 0.0
    {
        y0 = 0.0;
    }
    let sx = |x: f64| l + (x - x0) / (x1 - x0) * pw;
    let sy = |y: f64| t + ph - (y - y0) / (y1 - y0) * ph;
    let mut s = titled_frame(w, h, title, (l, t, pw, ph));
    if let Some(sh) = shaded {
        for &(a, b) in sh.spans {
            let (a, b) = (sx(a.clamp(x0, x1)), sx(b.clamp(x0, x1)));
            if b > a {
                s += &format!(
                    "<rect x=\"{a:.2}\" y=\"{t}\" width=\"{:.2}\" height=\"{ph}\" fill=\"#e8e8e8\"/>\n",
                    (b - a).max(0.5)
                );
            }
        }
        let ly = legend_top + 18.0 * curves.len() as f64;
        s += &format!(
            "<rect x=\"{}\" y=\"{}\" width=\"14\" height=\"10\" fill=\"#e8e8e8\" stroke=\"#ccc\"/>\n",
            l + 10.0,
            ly - 9.0
        );
        s += &format!(
            "<text x=\"{}\" y=\"{ly}\">{}</text>\n",
            l + 30.0,
            esc(sh.label)
        );
    }
    let (xt, xstep) = nice_ticks(x0, x1, 5);
    for x in xt {
        let px = sx(x);
        s += &format!(
            "<line x1=\"{px:.2}\" y1=\"{t}\" x2=\"{px:.2}\" y2=\"{}\" stroke=\"#eee\"/>\n",
            t + ph
        );
        s += &format!(
            "<text x=\"{px:.2}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n",
            t + ph + 18.0,
            tick_label(x, xstep)
        );
    }
    let (yt, ystep) = nice_ticks(y0, y1, 4);
    for y in yt {
        let py = sy(y);
        s += &format!(
            "<line x1=\"{l}\" y1=\"{py:.2}\" x2=\"{}\" y2=\"{py:.2}\" stroke=\"#e4e4e4\"/>\n",
            l + pw
        );
        s += &format!(
            "<text x=\"{}\" y=\"{:.2}\" text-anchor=\"end\">{}</text>\n",
            l - 6.0,
            py + 4.0,
            tick_label(y, ystep)
        );
    }
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">time (s)</text>\n",
        l + pw / 2.0,
        t + ph + 40.0
    );
    s += &format!("<text x=\"14\" y=\"{}\" transform=\"rotate(-90 14 {})\" text-anchor=\"middle\">{}</text>\n", t + ph / 2.0, t + ph / 2.0, esc(y_label));
    for (i, c) in curves.iter().enumerate().rev() {
        let color = CURVE_COLORS[i % CURVE_COLORS.len()];
        s += &polylines(c.points, 1000, color, 1.3, sx, sy);
    }
    for (i, c) in curves.iter().enumerate() {
        let color = CURVE_COLORS[i % CURVE_COLORS.len()];
        let ly = legend_top + 18.0 * i as f64;
        s += &format!(
            "<rect x=\"{}\" y=\"{}\" width=\"14\" height=\"4\" fill=\"{color}\"/>\n",
            l + 10.0,
            ly - 4.0
        );
        s += &format!(
            "<text x=\"{}\" y=\"{ly}\">{}</text>\n",
            l + 30.0,
            esc(c.label)
        );
    }
    for v in levels.iter().filter(|v| v.value.is_finite()) {
        let py = sy(v.value);
        s += &format!("<line x1=\"{l}\" y1=\"{py:.2}\" x2=\"{}\" y2=\"{py:.2}\" stroke=\"{LIMIT}\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\"/>\n", l + pw);
        s += &format!(
            "<text x=\"{}\" y=\"{:.2}\" fill=\"{LIMIT}\">{}</text>\n",
            l + pw + 6.0,
            py + 4.0,
            esc(&v.label)
        );
    }
    s + "</svg>\n"
}

/// The colour of limit and bound lines.
const LIMIT: &str = "#d62728";

/// The colours of a [`time_plot`]'s curves: none of them the limit's.
const CURVE_COLORS: [&str; 4] = ["#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd"];

/// One joint's panel of a [`joint_panels`] plot: its (seconds, value)
/// points (a NaN breaks the line) and its limits (infinite: none).
pub struct JointPanel<'a> {
    pub name: &'a str,
    pub points: &'a [(f64, f64)],
    pub lower: f64,
    pub upper: f64,
}

/// What a panel's data span, in words: the peak magnitude and its share
/// of a symmetric limit, or the range against the limits.
fn extent(p: &JointPanel) -> String {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in p.points.iter().map(|x| x.1).filter(|v| v.is_finite()) {
        (lo, hi) = (lo.min(v), hi.max(v));
    }
    if !lo.is_finite() {
        return "no data".into();
    }
    let peak = lo.abs().max(hi.abs());
    if p.upper.is_finite() && p.lower == -p.upper && p.upper > 0.0 {
        format!(
            "peak {}, {:.0}% of the limit",
            limit_label(peak),
            100.0 * peak / p.upper
        )
    } else {
        format!("from {} to {}", limit_label(lo), limit_label(hi))
    }
}

/// One quantity of every joint over time, a panel per joint stacked on a
/// shared time axis, each with its lower and upper limit as dashed lines
/// labelled at the right; the value axis of a panel always takes in both
/// limits, so the margin to them reads at a glance.
pub fn joint_panels(title: &str, y_label: &str, panels: &[JointPanel]) -> String {
    let (w, l, r, t, ph, gap) = (860.0, 90.0, 110.0, 44.0, 84.0, 26.0);
    let pw = w - l - r;
    let n = panels.len().max(1) as f64;
    let h = t + n * (ph + gap) + 40.0;
    let all: Vec<&[(f64, f64)]> = panels.iter().map(|p| p.points).collect();
    let (x0, x1) = time_range(&all);
    let sx = |x: f64| l + (x - x0) / (x1 - x0) * pw;
    let mut s = header(w, h);
    s += &format!(
        "<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        w / 2.0,
        esc(title)
    );
    s += &format!("<text x=\"14\" y=\"{}\" transform=\"rotate(-90 14 {})\" text-anchor=\"middle\">{}</text>\n", t + n * (ph + gap) / 2.0, t + n * (ph + gap) / 2.0, esc(y_label));
    let (xt, xstep) = nice_ticks(x0, x1, 5);
    for (k, p) in panels.iter().enumerate() {
        let top = t + gap + k as f64 * (ph + gap);
        let (y0, y1) = value_range(&[p.points], &[p.lower, p.upper]);
        let sy = |y: f64| top + ph - (y - y0) / (y1 - y0) * ph;
        s += &format!(
            "<text x=\"{l}\" y=\"{}\" font-weight=\"bold\">{}</text>\n",
            top - 6.0,
            esc(p.name)
        );
        s += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\" fill=\"#555\" font-size=\"11\">{}</text>\n",
            l + pw,
            top - 6.0,
            esc(&extent(p))
        );
        s += &format!("<rect x=\"{l}\" y=\"{top}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"#444\"/>\n");
        for &x in &xt {
            let px = sx(x);
            s += &format!(
                "<line x1=\"{px:.2}\" y1=\"{top}\" x2=\"{px:.2}\" y2=\"{}\" stroke=\"#eee\"/>\n",
                top + ph
            );
        }
        let (yt, ystep) = nice_ticks(y0, y1, 3);
        for y in yt {
            let py = sy(y);
            let stroke = if y == 0.0 { "#bbb" } else { "#e4e4e4" };
            s += &format!(
                "<line x1=\"{l}\" y1=\"{py:.2}\" x2=\"{}\" y2=\"{py:.2}\" stroke=\"{stroke}\"/>\n",
                l + pw
            );
            s += &format!(
                "<text x=\"{}\" y=\"{:.2}\" text-anchor=\"end\" font-size=\"11\">{}</text>\n",
                l - 6.0,
                py + 4.0,
                tick_label(y, ystep)
            );
        }
        s += &polylines(p.points, 1000, COLORS[0], 1.2, sx, sy);
        for v in [p.lower, p.upper].into_iter().filter(|v| v.is_finite()) {
            let py = sy(v);
            s += &format!("<line x1=\"{l}\" y1=\"{py:.2}\" x2=\"{}\" y2=\"{py:.2}\" stroke=\"{LIMIT}\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\"/>\n", l + pw);
            s += &format!(
                "<text x=\"{}\" y=\"{:.2}\" fill=\"{LIMIT}\" font-size=\"11\">limit {}</text>\n",
                l + pw + 6.0,
                py + 4.0,
                limit_label(v)
            );
        }
    }
    let bottom = t + n * (ph + gap);
    for x in xt {
        s += &format!(
            "<text x=\"{:.2}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n",
            sx(x),
            bottom + 16.0,
            tick_label(x, xstep)
        );
    }
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">time (s)</text>\n",
        l + pw / 2.0,
        bottom + 34.0
    );
    s + "</svg>\n"
}

/// One arm pose: the joint origins and tip, base frame, with its target.
pub struct Pose {
    pub label: String,
    pub points: Vec<[f64; 3]>,
    pub target: [f64; 3],
}

/// Each pose in two views, top (x-y) and side (x-z), one row per pose;
/// `reach` sets the scale (the 56-ball is drawn as a circle).
pub fn arm_poses(title: &str, poses: &[Pose], reach: f64) -> String {
    let cell = 220.0;
    let (w, h) = (2.0 * cell + 260.0, 40.0 + cell * poses.len() as f64);
    let mut s = header(w, h);
    s += &format!(
        "<text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        w / 2.0,
        esc(title)
    );
    let scale = (cell / 2.0 - 12.0) / (reach * 1.1);
    for (row, pose) in poses.iter().enumerate() {
        let top = 40.0 + cell * row as f64;
        s += &format!(
            "<text x=\"{}\" y=\"{}\">{}</text>\n",
            2.0 * cell + 10.0,
            top + cell / 2.0,
            esc(&pose.label)
        );
        for (view, (a, b, name)) in [(0usize, 1usize, "top (x, y)"), (0, 2, "side (x, z)")]
            .iter()
            .enumerate()
        {
            let cx = cell * view as f64 + cell / 2.0;
            let cy = top + cell / 2.0;
            let px = |p: &[f64; 3]| (cx + p[*a] * scale, cy - p[*b] * scale);
            s += &format!("<rect x=\"{}\" y=\"{top}\" width=\"{cell}\" height=\"{cell}\" fill=\"none\" stroke=\"#ccc\"/>\n", cell * view as f64);
            s += &format!("<circle cx=\"{cx}\" cy=\"{cy}\" r=\"{}\" fill=\"none\" stroke=\"#bbb\" stroke-dasharray=\"4 3\"/>\n", reach * scale);
            s += &format!(
                "<text x=\"{}\" y=\"{}\" font-size=\"10\">{name}</text>\n",
                cell * view as f64 + 6.0,
                top + 14.0
            );
            let pts: Vec<String> = pose
                .points
                .iter()
                .map(|p| {
                    let (x, y) = px(p);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            s += &format!("<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"3\" stroke-linejoin=\"round\" points=\"{}\"/>\n", COLORS[0], pts.join(" "));
            for p in &pose.points {
                let (x, y) = px(p);
                s += &format!("<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"2.5\" fill=\"#333\"/>\n");
            }
            let (tx, ty) = px(&pose.target);
            s += &format!(
                "<path d=\"M{} {}L{} {}M{} {}L{} {}\" stroke=\"{}\" stroke-width=\"2\"/>\n",
                tx - 5.0,
                ty - 5.0,
                tx + 5.0,
                ty + 5.0,
                tx - 5.0,
                ty + 5.0,
                tx + 5.0,
                ty - 5.0,
                COLORS[1]
            );
        }
    }
    s + "</svg>\n"
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::{latency_histogram, record};

    /// A histogram of `range` times `scale` ns.
    fn uniform(range: std::ops::Range<u64>, scale: u64) -> Histogram<u64> {
        let mut h = latency_histogram();
        for v in range {
            record(&mut h, v * scale);
        }
        h
    }

    fn well_formed(svg: &str) {
        assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("<svg").count(), 1);
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }

    #[test]
    fn plots_are_well_formed_svg() {
        let h = uniform(1..1000, 1000);
        let empty = latency_histogram();
        let p = percentile_plot("latency <a&b>", &[("ipc", &h), ("none", &empty)]);
        well_formed(&p);
        assert!(p.contains("&lt;a&amp;b&gt;") && p.contains("99.99%") && p.contains("<polyline"));
        let pts = [(0.0, 1.0), (1.0, 0.5)];
        let bound = Level {
            label: "bound 1".into(),
            value: 1.0,
        };
        let curve = Curve {
            label: "error",
            points: &pts,
        };
        let shaded = Shaded {
            label: "stalled",
            spans: &[(0.2, 0.4)],
        };
        let p = time_plot("err", "units", &[curve], &[bound], Some(&shaded));
        well_formed(&p);
        assert!(
            p.contains(">bound 1<") && p.contains(">stalled<") && p.contains("fill=\"#e8e8e8\"")
        );
        well_formed(&time_plot("empty", "units", &[], &[], None));
        let panel = JointPanel {
            name: "j1",
            points: &pts,
            lower: -2.0,
            upper: f64::INFINITY,
        };
        well_formed(&joint_panels("q", "rad", &[panel]));
        well_formed(&joint_panels("none", "rad", &[]));
        let pose = Pose {
            label: "run 1".into(),
            points: vec![[0.0; 3], [0.0, 0.0, 14.0]],
            target: [1.0, 2.0, 3.0],
        };
        well_formed(&arm_poses("poses", &[pose], 56.0));
    }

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
    fn the_latency_axis_is_labelled_in_decades() {
        let h = uniform(1..1000, 1000); // 1 us .. 1 ms
        let p = percentile_plot("t", &[("ipc", &h)]);
        for label in [">1 us<", ">10 us<", ">100 us<", ">1 ms<"] {
            assert!(p.contains(label), "{label}");
        }
        assert!(!p.contains(">10 ms<"));
    }

    #[test]
    fn a_short_latency_axis_labels_its_twos_and_fives() {
        let h = uniform(160..1200, 1_000_000); // 160 ms .. 1.2 s
        let p = percentile_plot("t", &[("settle", &h)]);
        for label in [
            ">100 ms<", ">200 ms<", ">500 ms<", ">1 s<", ">2 s<", ">5 s<", ">10 s<",
        ] {
            assert!(p.contains(label), "{label}");
        }
    }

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

    #[test]
    fn joint_panels_draw_every_joint_and_both_limits() {
        let pts: Vec<(f64, f64)> = (0..100)
            .map(|k| (k as f64 * 0.01, (k as f64).sin()))
            .collect();
        let panels: Vec<JointPanel> = ["j1", "j2", "j3"]
            .iter()
            .map(|name| JointPanel {
                name,
                points: &pts,
                lower: -3.0,
                upper: 3.0,
            })
            .collect();
        let svg = joint_panels("velocity", "rad/s", &panels);
        assert_eq!(svg.matches("<polyline").count(), 3);
        assert_eq!(svg.matches("stroke-dasharray").count(), 6);
        assert_eq!(svg.matches(">limit 3.000<").count(), 3);
        assert_eq!(svg.matches(">limit -3.000<").count(), 3);
        for name in [">j1<", ">j2<", ">j3<"] {
            assert!(svg.contains(name), "{name}");
        }
        // sin reaches 0.9999 of its peak 1 within the 100 points: 33%.
        assert_eq!(
            svg.matches("peak 1.000, 33% of the limit").count(),
            3,
            "{svg}"
        );
        // The panel's axis takes in the limits though the data stay
        // within +-1: the limit lines sit inside the panel.
        let top = 44.0 + 26.0;
        for line in svg
            .lines()
            .filter(|l| l.contains("stroke-dasharray"))
            .take(2)
        {
            let y: f64 = line
                .split("y1=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap()
                .parse()
                .unwrap();
            assert!(y >= top && y <= top + 84.0, "{line}");
        }
    }
}
