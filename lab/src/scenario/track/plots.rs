//! The joint plots of a stream: each joint's position, velocity,
//! acceleration and jerk against its limits.

use crate::plot::JointPanel;
use rtik_client::limits::CommandLimits;

/// The four joint plots (file name, SVG): position, velocity, acceleration
/// and jerk against the limits every command keeps.
pub(super) fn joint_plots(
    series: &[Vec<Vec<(f64, f64)>>; 4],
    model: &rtik_kinematics::Model,
    limits: &CommandLimits,
) -> Vec<(&'static str, String)> {
    let kept = if limits.jerk_limited {
        ""
    } else {
        " (this controller keeps none: no limit drawn)"
    };
    let quantities: [(&str, &str, &str, &[f64]); 4] = [
        ("joint_position", "joint position", "", &[]),
        ("joint_velocity", "joint velocity", "/s", &limits.velocity),
        (
            "joint_acceleration",
            "joint acceleration",
            "/s^2",
            &limits.acceleration,
        ),
        ("joint_jerk", "joint jerk", "/s^3", &limits.jerk),
    ];
    let revolute = model
        .joints()
        .iter()
        .all(|j| j.kind == rtik_kinematics::JointKind::Revolute);
    let base_unit = if revolute {
        "rad"
    } else {
        "rad; length units for prismatic joints"
    };
    quantities
        .iter()
        .enumerate()
        .map(|(k, (file, what, per, lim))| {
            let names: Vec<String> = model
                .joints()
                .iter()
                .map(|j| {
                    let unit = match j.kind {
                        rtik_kinematics::JointKind::Prismatic => "units",
                        _ => "rad",
                    };
                    format!("{} ({unit}{per})", j.name)
                })
                .collect();
            let panels: Vec<JointPanel> = series[k]
                .iter()
                .enumerate()
                .map(|(i, points)| {
                    let (lower, upper) = match k {
                        0 => (limits.lower[i], limits.upper[i]),
                        1 => (-lim[i], lim[i]),
                        _ if limits.jerk_limited => (-lim[i], lim[i]),
                        _ => (f64::NEG_INFINITY, f64::INFINITY),
                    };
                    JointPanel {
                        name: names.get(i).map_or("", String::as_str),
                        points,
                        lower,
                        upper,
                    }
                })
                .collect();
            let title = match k {
                0 => format!("{what} against its limits (as commanded)"),
                _ => format!(
                    "{what} against its limits (differences at the period){}",
                    if k >= 2 { kept } else { "" }
                ),
            };
            (
                *file,
                crate::plot::joint_panels(&title, &format!("{what} ({base_unit}{per})"), &panels),
            )
        })
        .collect()
}
