//! SVG plots, written by hand (a few hundred bytes of markup each; no plotting
//! dependency needed): the latency percentile distribution on HdrHistogram's
//! log axis, time series with their bound, each joint's motion against its
//! limits (a panel per joint), and the arm's pose in top and side views.
//!
//! This module holds the markup every plot shares (the header, the title
//! and frame, escaping, the colours); each plot lives in a file of its own
//! (`percentile`, `series`, `joints`, `poses`), beside the axes' ticks and
//! labels (`axis`) and the lines drawn from a series' points (`lines`).

mod axis;
mod joints;
mod lines;
mod percentile;
mod poses;
mod series;

pub use axis::{decade_ticks, latency_label, limit_label, nice_ticks};
pub use joints::{joint_panels, JointPanel};
pub use lines::envelope;
pub use percentile::percentile_plot;
pub use poses::{arm_poses, Pose};
pub use series::{time_plot, Curve, Level, Shaded};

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

/// The colour of limit and bound lines.
const LIMIT: &str = "#d62728";

#[cfg(test)]
mod tests {
    use hdrhistogram::Histogram;

    use super::*;
    use crate::measure::{latency_histogram, record};

    /// A histogram of `range` times `scale` ns.
    pub(super) fn uniform(range: std::ops::Range<u64>, scale: u64) -> Histogram<u64> {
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
}
