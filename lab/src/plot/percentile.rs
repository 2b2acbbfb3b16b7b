//! Latency by percentile, on HdrHistogram's log axes.

use hdrhistogram::Histogram;

use super::axis::{decade_ticks, latency_label};
use super::{esc, titled_frame, COLORS};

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

#[cfg(test)]
mod tests {
    use super::super::tests::uniform;
    use super::*;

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
}
