//! The sensors' derived quantities that the twin simulates and the runtime checks against:
//! the hall state a shaft angle lies in, and how far an angle lies outside a hall state. The
//! encoder's quantum is a constant of the device (`Device::encoder_quantum`), the hall
//! sector width one of its `[halls]` (`HallParams::sector`). The potentiometers' rails: a
//! reading at one is a dead pot or a disconnected wiper.

use crate::Device;

/// The potentiometers' electrical travel (°): a reading runs over it between the rails,
/// centred on the calibration's offset (the prototype file's assumption, 0..5 V over 340°).
pub const POT_TRAVEL_DEG: f64 = 340.0;

/// The readings of potentiometer `j` (0-based) at its rails, low and high: its offset ± half
/// the electrical travel through its gain.
pub fn pot_rails(dev: &Device, j: usize) -> (f64, f64) {
    let w = &dev.params.wrist;
    let half = (POT_TRAVEL_DEG / 2.0).to_radians() / w.gain[j].abs();
    (w.offset[j] - half, w.offset[j] + half)
}

/// One step of the potentiometers' converter (its `resolution`; 1e-3 where the file gives none).
pub fn pot_step(dev: &Device) -> f64 {
    dev.params.wrist.resolution.unwrap_or(1e-3)
}

/// The hall state (0..5) of a shaft at θ, for states `sector` rad wide, state 0 from θ = 0.
pub fn hall_state(sector: f64, theta: f64) -> u8 {
    (theta / sector).floor().rem_euclid(6.0) as u8
}

/// How far, in hall states, the angle θ lies outside the state `hall` (0 inside it).
pub fn hall_offset(sector: f64, theta: f64, hall: u8) -> f64 {
    let r = (theta / sector - hall as f64).rem_euclid(6.0);
    if r <= 1.0 {
        0.0
    } else {
        (r - 1.0).min(6.0 - r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hall_states_wrap_every_six() {
        let w = 0.1;
        assert_eq!(hall_state(w, 0.05), 0);
        assert_eq!(hall_state(w, 0.65), 0);
        assert_eq!(hall_state(w, -0.05), 5);
        assert_eq!(hall_offset(w, 0.05, 0), 0.0);
        assert!((hall_offset(w, 0.15, 0) - 0.5).abs() < 1e-12);
        assert!((hall_offset(w, -0.05, 0) - 0.5).abs() < 1e-12);
        assert!((hall_offset(w, 0.25, 0) - 1.5).abs() < 1e-12);
    }
}
