//! The arm's poses in top and side views.

use super::{esc, header, COLORS};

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
