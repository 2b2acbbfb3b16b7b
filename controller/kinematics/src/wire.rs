//! A model on the wire: [`Model::to_wire`] writes the whole chain into the
//! controller's `ModelInfo` payload, [`Model::from_wire`] rebuilds it in a
//! client, so every process computes FK, limits and reach from the model
//! the controller runs.
//!
//! ```
//! use rtik_kinematics::Model;
//! let arm = Model::seed_arm();
//! let info = arm.to_wire();
//! assert_eq!(info.hash, info.compute_hash());
//! let back = Model::from_wire(&info).unwrap();
//! let q = arm.ready();
//! assert!((arm.tip_position(&q) - back.tip_position(&q)).norm() < 1e-12);
//! ```

use nalgebra::{Matrix3, Vector3};
use rtik_shared_types::{
    set_text, JointKindWire, ModelInfo, UnknownValue, LAYOUT_VERSION, MAX_JOINTS as WIRE_JOINTS,
};

use crate::frame::Frame;
use crate::model::{JointKind, JointSpec, Model, ModelBuilder, ModelError, MAX_JOINTS};

const _: () = assert!(
    MAX_JOINTS == WIRE_JOINTS,
    "wire and model joint capacity agree"
);

fn frame_to_wire(f: &Frame) -> [f64; 12] {
    let mut out = [0.0; 12];
    for r in 0..3 {
        for c in 0..3 {
            out[3 * r + c] = f.r[(r, c)];
        }
        out[9 + r] = f.p[r];
    }
    out
}

fn frame_from_wire(v: &[f64; 12]) -> Frame {
    Frame {
        r: Matrix3::new(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]),
        p: Vector3::new(v[9], v[10], v[11]),
    }
}

impl Model {
    /// The model as the controller announces it, hash included.
    pub fn to_wire(&self) -> ModelInfo {
        let mut w = ModelInfo {
            layout_version: LAYOUT_VERSION,
            joint_count: self.dof() as u32,
            reach: self.reach(),
            base: frame_to_wire(&self.base()),
            tool: frame_to_wire(&self.tool()),
            ..ModelInfo::default()
        };
        set_text(&mut w.name, &self.name);
        for (i, j) in self.joints().iter().enumerate() {
            set_text(&mut w.joint_names[i], &j.name);
            w.kinds[i] = match j.kind {
                JointKind::Revolute => JointKindWire::Revolute as u32,
                JointKind::Prismatic => JointKindWire::Prismatic as u32,
            };
            w.origins[i] = frame_to_wire(&j.origin());
            w.axes[i] = j.axis.vector().into();
            w.offsets[i] = j.offset;
            w.lower[i] = j.lower;
            w.upper[i] = j.upper;
            w.max_velocity[i] = j.max_velocity;
            w.max_acceleration[i] = j.max_acceleration;
            w.max_jerk[i] = j.max_jerk;
            w.ready[i] = self.ready()[i];
        }
        w.hash = w.compute_hash();
        w
    }

    /// Rebuilds a model from its announcement, with every check a model
    /// file gets (a bad payload is an error, never a wrong arm).
    pub fn from_wire(w: &ModelInfo) -> Result<Model, ModelError> {
        let n = w.joint_count as usize;
        if n == 0 || n > MAX_JOINTS {
            return Err(ModelError {
                field: "joint_count".into(),
                value: n.to_string(),
                allowed: format!("1 to {MAX_JOINTS}"),
            });
        }
        if w.hash != w.compute_hash() {
            return Err(ModelError {
                field: "hash".into(),
                value: format!("{:#x}", w.hash),
                allowed: format!("the hash of the payload, {:#x}", w.compute_hash()),
            });
        }
        let mut b = ModelBuilder::new(w.name())
            .base(frame_from_wire(&w.base))
            .tool(frame_from_wire(&w.tool))
            .ready(&w.ready[..n]);
        for i in 0..n {
            let kind = match JointKindWire::try_from(w.kinds[i]) {
                Ok(JointKindWire::Revolute) => JointKind::Revolute,
                Ok(JointKindWire::Prismatic) => JointKind::Prismatic,
                Err(UnknownValue { value, .. }) => {
                    return Err(ModelError {
                        field: format!("kinds[{i}]"),
                        value: value.to_string(),
                        allowed: "0 (revolute) or 1 (prismatic)".into(),
                    })
                }
            };
            let v = w.max_velocity[i];
            b = b.joint(JointSpec {
                name: w.joint_name(i).to_string(),
                kind,
                origin: frame_from_wire(&w.origins[i]),
                axis: Vector3::from(w.axes[i]),
                offset: w.offsets[i],
                lower: w.lower[i],
                upper: w.upper[i],
                max_velocity: v.is_finite().then_some(v),
                max_acceleration: w.max_acceleration[i]
                    .is_finite()
                    .then_some(w.max_acceleration[i]),
                max_jerk: w.max_jerk[i].is_finite().then_some(w.max_jerk[i]),
            });
        }
        b.build()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_round_trips_through_its_announcement_with_its_rate_limits() {
        let text = include_str!("../../../models/seed-arm.toml").replacen(
            "limits = ",
            "max_acceleration = 600\nmax_jerk = 30000\nlimits = ",
            1,
        );
        let model = Model::from_toml_str(&text, std::path::Path::new("seed-arm.toml")).unwrap();
        let back = Model::from_wire(&model.to_wire()).unwrap();
        assert_eq!(back.to_wire().hash, model.to_wire().hash);
        assert_eq!(back.acceleration_limits(), model.acceleration_limits());
        assert_eq!(back.jerk_limits(), model.jerk_limits());
        assert!(
            model.acceleration_limits()[0].is_finite()
                && model.acceleration_limits()[1].is_infinite()
        );
        // A changed limit changes the hash: a receiver refuses a tampered one.
        let mut w = model.to_wire();
        w.max_jerk[0] *= 2.0;
        assert!(Model::from_wire(&w).is_err());
    }
}
