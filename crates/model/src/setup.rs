//! Building a device: the parameters validated, and every constant derived from them computed
//! once (as MuJoCo's `mj_setConst`): each leg's joint limit, workspace half side, masses and
//! inertias about the shaft, the leg's reciprocals, C(W,R), gravity in R, the encoder quantum.

use nalgebra::Vector3;

use crate::device::{Device, DeviceParams, LegConstants};
use crate::error::DeviceError;
use crate::frames;
use crate::validate;

impl Device {
    /// Validate parameters and derive the constants (MODEL.md §3: reach and leg band checks).
    pub fn new(params: DeviceParams) -> Result<Device, DeviceError> {
        validate::check(&params)?;
        let c_wr = frames::c_wr(&params.base);
        let gravity_r = c_wr.transpose() * Vector3::new(0.0, 0.0, -params.base.gravity);
        let legs = std::array::from_fn(|i| {
            let l = &params.legs[i];
            let theta_max = (l.workspace / (2.0 * l.l1)).asin();
            LegConstants {
                theta_max,
                half_side: l.l1 * theta_max.sin(),
                normal_mass: params.platform_mass + l.m4 + l.m5,
                shaft_inertia: l.rotor + l.i1 + l.m1 * l.lm1 * l.lm1 + l.m2 * l.l1 * l.l1 + l.i3 + l.m3 * l.lm3 * l.lm3,
                parallelogram_moment: l.m1 * l.lm1 + l.m2 * l.l1 + l.m3 * l.lm3,
                inv_2l4l5: 1.0 / (2.0 * l.l4 * l.l5),
                inv_l4: 1.0 / l.l4,
                inv_l5: 1.0 / l.l5,
            }
        });
        let encoder_quantum =
            std::f64::consts::TAU / params.encoders.as_ref().map_or((1u32 << 20) as f64, |e| e.counts_per_turn as f64);
        let dev = Device { params, legs, c_wr, gravity_r, encoder_quantum };
        validate::check_leg_band(&dev)?;
        Ok(dev)
    }
}
