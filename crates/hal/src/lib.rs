//! rcube-hal: the R-CUBE device interface, below everything that drives a device.
//!
//! [`HapticDevice`] is what the servo loop calls on any backend (the digital twin, a
//! recording played back, real drives): enable, disable, read, write, the drive's watchdog,
//! the encoders' zero. A [`JointReading`] is one sample of the sensors; a [`DeviceFault`] is
//! what a device reports as wrong with itself; [`Clock`] is the time the loop and a simulated
//! device share. [`Simulated`] carries what only a simulated device can do.

pub mod backend;
pub mod clock;
pub mod device;
pub mod fault;
pub mod reading;
pub mod settings;
pub mod simulated;

pub use backend::{Backend, Context, Ended, Finish, Finished, OpenError, Opened};
pub use clock::{monotonic_ns, Clock};
pub use device::{zero_and_disable, HapticDevice};
pub use fault::DeviceFault;
pub use reading::{button_mask, JointReading};
pub use simulated::{DeviceOutput, OutputValue, Simulated};
