//! rcube-model: the R-CUBE hybrid haptic device's closed-chain model, closed form.
//!
//! A [`Device`] is the constant description (loaded from a TOML device file, SI inside); a
//! [`Configuration`] is the per-θ working data. Algorithms are plain functions over them:
//! [`kinematics`] (eqs. 1-4), [`statics`] (eqs. 5-18), [`dynamics`] (eqs. 19-26), [`poses`]
//! and [`wrist`]. Conventions: `docs/MODEL.md`. No I/O in the maths and no heap allocation in
//! single-state calls.

pub mod configuration;
pub mod device;
pub mod device_file;
pub mod dynamics;
pub mod error;
pub mod frames;
pub mod kinematics;
pub mod leg;
pub mod poses;
pub mod real;
pub mod sensors;
mod setup;
pub mod statics;
pub mod thermal;
pub mod units;
mod validate;
pub mod wrist;

pub use configuration::Configuration;
pub use device::{
    Axis, BaseParams, Device, DeviceParams, EncoderParams, FrictionParams, HallParams, HandleParams, InputParams, LegConstants,
    LegParams, MotorParams, ThermalParams, VelocityParams, WristParams, VELOCITY_METHODS,
};
pub use device_file::PROTOTYPE_TOML;
pub use error::{printable, shown, DeviceError, ModelError, SettingError};
pub use thermal::{ThermalModel, Windings};
pub use validate::{leg_reach, LegReach};

pub use nalgebra::{Matrix3, Vector3};
