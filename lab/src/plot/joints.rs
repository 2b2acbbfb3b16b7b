//! Each joint's motion against its limits, a panel per joint.

use super::axis::{limit_label, nice_ticks, tick_label};
use super::lines::{polylines, time_range, value_range};
use super::{esc, header, COLORS, LIMIT};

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

#[cfg(test)]
mod tests {
    use super::*;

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
