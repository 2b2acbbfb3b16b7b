//! Time series against time, with their bounds and shaded stretches.

use super::axis::{nice_ticks, tick_label};
use super::lines::{polylines, time_range, value_range};
use super::{esc, titled_frame, LIMIT};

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

/// The colours of a [`time_plot`]'s curves: none of them the limit's.
const CURVE_COLORS: [&str; 4] = ["#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd"];
