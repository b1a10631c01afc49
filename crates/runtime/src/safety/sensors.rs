//! The sensor checks of every reading: finite, fresh (not the same sample over and over), a
//! believable clock (never backwards, no leap), and the encoders against the acceleration
//! bound and the hall states (`encoder`), and the wrist's potentiometers away from their rails
//! (at one: dead, or its wiper disconnected; the self-test's rule).

use rcube_hal::JointReading;

use super::encoder::EncoderMonitor;
use super::faults::{FaultKind, Faults};

/// The largest believable leap of the sensor clock between two samples (s): longer than any
/// stall a running loop survives.
pub const MAX_CLOCK_JUMP: f64 = 1.0;
/// A potentiometer within this many converter steps of a rail is dead (the self-test's
/// default `rail_steps`).
pub const POT_RAIL_STEPS: f64 = 2.0;

#[derive(Clone, Debug)]
pub struct Sensors {
    last_time: Option<f64>,
    stale: u32,
    max_stale: u32,
    encoders: EncoderMonitor,
    /// Each potentiometer's readings at its rails, less `POT_RAIL_STEPS`: outside is dead.
    pots: [(f64, f64); 3],
    /// The device does not know its encoders' zero (not homed): no hall cross-check.
    pub unhomed: bool,
}

impl Sensors {
    pub fn new(encoders: EncoderMonitor, max_stale: u32, pots: [(f64, f64); 3]) -> Sensors {
        Sensors { last_time: None, stale: 0, max_stale, encoders, pots, unhomed: false }
    }

    /// The live band of each of a device's potentiometers: its rails less `POT_RAIL_STEPS`.
    pub fn pot_bands(dev: &rcube_model::Device) -> [(f64, f64); 3] {
        let margin = POT_RAIL_STEPS * rcube_model::sensors::pot_step(dev);
        std::array::from_fn(|j| {
            let (lo, hi) = rcube_model::sensors::pot_rails(dev, j);
            (lo + margin, hi - margin)
        })
    }

    /// Check a reading taken at `reading.time` (device clock) at `time` (session clock, the
    /// time faults carry).
    pub fn check(&mut self, faults: &mut Faults, time: f64, reading: &JointReading) {
        let JointReading { time: sampled, theta, pots, halls, .. } = reading;
        let sampled = *sampled;
        if !sampled.is_finite() || theta.iter().chain(pots.iter()).any(|x| !x.is_finite()) {
            faults.raise(FaultKind::NonFiniteReading, time, None, f64::NAN);
            return;
        }
        if let Some(last) = self.last_time {
            if sampled < last {
                // Fresh-looking samples from a clock that stepped back would freeze the velocity
                // estimate (the filter ignores dt ≤ 0) without ever looking stale.
                faults.raise(FaultKind::TimeReversed, time, None, last - sampled);
            }
            if sampled - last > MAX_CLOCK_JUMP {
                // Not a stall the loop lived through: a clock that cannot be believed.
                faults.raise(FaultKind::ClockJump, time, None, sampled - last);
            }
        }
        if self.last_time == Some(sampled) {
            self.stale += 1;
            if self.stale > self.max_stale {
                faults.raise(FaultKind::StaleReadings, time, None, self.stale as f64);
            }
        } else {
            self.stale = 0;
        }
        if let Some(j) = (0..3).find(|&j| !(self.pots[j].0 < pots[j] && pots[j] < self.pots[j].1)) {
            faults.raise(FaultKind::DeadPotentiometer, time, Some(j), pots[j]);
        }
        // Before homing the encoders' angle is not the shaft's: the halls cannot be compared.
        let halls = if self.unhomed { None } else { *halls };
        for (kind, motor, value) in self.encoders.check(sampled, theta, halls).into_iter().flatten() {
            faults.raise(kind, time, Some(motor), value);
        }
        self.last_time = Some(sampled);
    }
}
