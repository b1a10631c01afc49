//! The device interface the servo loop drives: read the sensors, command three torques,
//! enable and disable, report faults, know the encoders' zero. Nothing here assumes a
//! simulation: a reading is what the sensors say at the time it carries. What only a
//! simulated device can do is the separate [`Simulated`] trait, reached through
//! [`HapticDevice::simulation`]. docs/RUNTIME.md says what a hardware backend must add (its
//! own watchdog, the amplifier enable, encoder and hall inputs).

use crate::fault::DeviceFault;
use crate::reading::JointReading;
use crate::simulated::Simulated;

/// A haptic device as the servo loop sees it. `read` and `write` are the only calls in a
/// tick; they must not allocate.
pub trait HapticDevice: Send {
    /// Power the amplifiers. The device starts disabled, with zero torque.
    fn enable(&mut self) -> Result<(), DeviceFault>;
    /// Zero the torques and power the amplifiers down.
    fn disable(&mut self);
    /// The latest sensor sample.
    fn read(&mut self) -> Result<JointReading, DeviceFault>;
    /// Command the actuator torques (N·m, about +U_a of each crank, MODEL.md §5).
    fn write(&mut self, torque: &[f64; 3]) -> Result<(), DeviceFault>;
    /// A short name for logs and summaries.
    fn name(&self) -> &'static str;
    /// The drive's own watchdog (s): a torque command not renewed for this long and the drive
    /// cuts the current, whatever the host does. None: the backend has none, and a stalled
    /// host leaves the last torque on (the session warns of it). A backend with motors must
    /// have one.
    fn watchdog(&self) -> Option<f64> {
        None
    }
    /// Whether the backend drives motors at all (a playback does not: nothing to cut).
    fn drives_motors(&self) -> bool {
        true
    }
    /// Whether the encoders' zero is known: incremental encoders do not know where the cranks
    /// are at power-up, until homing sets it (`set_zero`). A twin whose offset is known, and a
    /// playback, are homed.
    fn homed(&self) -> bool {
        true
    }
    /// The raw encoder counts at θ = 0, as homing found them: `read` gives θ from them from now
    /// on, and the device is homed.
    fn set_zero(&mut self, _counts: [i64; 3]) {}
    /// Whether homing and the self-test have passed on this device since it powered up. Until
    /// they have, a session does not enable a device that drives motors (docs/SAFETY.md): a
    /// wiring fault would otherwise be found by the hand. A backend that cannot know says
    /// false (the default).
    fn checked(&self) -> bool {
        false
    }
    /// The self-test passed (homing with it): the device says `checked` until it powers down.
    fn set_checked(&mut self) {}
    /// What only a simulated device can do; None (the default) for hardware.
    fn simulation(&mut self) -> Option<&mut dyn Simulated> {
        None
    }
    /// The same, read only.
    fn simulation_ref(&self) -> Option<&dyn Simulated> {
        None
    }
}

impl<D: HapticDevice + ?Sized> HapticDevice for Box<D> {
    fn enable(&mut self) -> Result<(), DeviceFault> {
        (**self).enable()
    }
    fn disable(&mut self) {
        (**self).disable()
    }
    fn read(&mut self) -> Result<JointReading, DeviceFault> {
        (**self).read()
    }
    fn write(&mut self, torque: &[f64; 3]) -> Result<(), DeviceFault> {
        (**self).write(torque)
    }
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn watchdog(&self) -> Option<f64> {
        (**self).watchdog()
    }
    fn drives_motors(&self) -> bool {
        (**self).drives_motors()
    }
    fn homed(&self) -> bool {
        (**self).homed()
    }
    fn set_zero(&mut self, counts: [i64; 3]) {
        (**self).set_zero(counts)
    }
    fn checked(&self) -> bool {
        (**self).checked()
    }
    fn set_checked(&mut self) {
        (**self).set_checked()
    }
    fn simulation(&mut self) -> Option<&mut dyn Simulated> {
        (**self).simulation()
    }
    fn simulation_ref(&self) -> Option<&dyn Simulated> {
        (**self).simulation_ref()
    }
}

/// Zero torque and the amplifiers off: what every way out of a run ends with (the servo's
/// `Drop`, a caught panic).
pub fn zero_and_disable<D: HapticDevice + ?Sized>(d: &mut D) {
    let _ = d.write(&[0.0; 3]);
    d.disable();
}
