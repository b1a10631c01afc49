//! Thermal protection of the motors: each winding's temperature estimated from the torque
//! written (an I²t model, the device file's `[thermal]`), and the torque limit it allows. The
//! peak torque is allowed while the winding is below `max_winding − derate_band`; over the band
//! the limit falls smoothly (a smoothstep in temperature, so continuous in time) to the
//! continuous rating at `max_winding`. Held there, the continuous rating heats the winding to
//! no more than its limit (checked on load), so the estimate never passes it.
//!
//! One thermal node per motor: C dT/dt = R i² − (T − T_amb)/R_th, i = τ/k_t, τ_th = R_th C.
//! A torque held over a step h (the drive holds the command until the next) gives exactly
//! T(t + h) = T_ss + (T(t) − T_ss) e^(−h/τ_th), T_ss = T_amb + R_th R (τ/k_t)².

use crate::device::{Device, ThermalParams};

/// The constant description: the winding's thermal model and the motor's ratings.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermalModel {
    pub params: ThermalParams,
    /// N·m per A, and the continuous and peak torques (N·m).
    pub torque_constant: f64,
    pub continuous: f64,
    pub peak: f64,
}

impl ThermalModel {
    /// The device's model, if its file has `[thermal]` (validation requires `[motors]` then).
    pub fn of(dev: &Device) -> Option<ThermalModel> {
        let (th, m) = (dev.params.thermal.as_ref()?, dev.params.motors.as_ref()?);
        Some(ThermalModel {
            params: th.clone(),
            torque_constant: m.torque_constant,
            continuous: m.continuous_torque,
            peak: m.peak_torque,
        })
    }

    /// The temperature a torque held indefinitely brings the winding to (°C).
    pub fn steady(&self, torque: f64) -> f64 {
        self.params.steady_temperature(torque, self.torque_constant)
    }

    /// The winding's temperature after `torque` held for `h` seconds from `temp` (°C): exact
    /// for a held torque. A non-finite torque (which the safety layer zeroes) heats as the peak.
    pub fn step(&self, temp: f64, torque: f64, h: f64) -> f64 {
        let torque = if torque.is_finite() { torque } else { self.peak };
        let ss = self.steady(torque);
        ss + (temp - ss) * (-h.max(0.0) / self.params.time_constant).exp()
    }

    /// The torque limit at winding temperature `temp` (N·m): the peak up to the band, the
    /// continuous rating at the limit and above, a smoothstep between (C¹ in temperature).
    pub fn limit(&self, temp: f64) -> f64 {
        let p = &self.params;
        if temp.is_nan() {
            return self.continuous;
        }
        let u = ((p.max_winding - temp) / p.derate_band).clamp(0.0, 1.0);
        self.continuous + (self.peak - self.continuous) * u * u * (3.0 - 2.0 * u)
    }

    /// How long `torque` can be held from `temp` before the winding reaches `to` (s): None if
    /// it never does (its steady temperature is at or below `to`), 0 if it is there already.
    pub fn time_to(&self, temp: f64, torque: f64, to: f64) -> Option<f64> {
        let ss = self.steady(torque);
        if temp >= to {
            return Some(0.0);
        }
        (ss > to).then(|| self.params.time_constant * ((ss - temp) / (ss - to)).ln())
    }

    /// Where the derating begins (°C).
    pub fn derate_from(&self) -> f64 {
        self.params.max_winding - self.params.derate_band
    }
}

/// The per-tick data: each winding's estimated temperature, the torque written last and when.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Windings {
    pub temp: [f64; 3],
    torque: [f64; 3],
    since: Option<f64>,
}

impl Windings {
    /// Windings at `temp` (°C): a session starts them at the ambient, as a drive does at
    /// power-up (a winding still hot from an earlier session is warmer than its estimate).
    pub fn at(temp: f64) -> Windings {
        Windings { temp: [temp; 3], torque: [0.0; 3], since: None }
    }

    /// Bring the estimate to `time` (s): the last torque written was held since it was written.
    pub fn advance(&mut self, model: &ThermalModel, time: f64) {
        if let Some(t0) = self.since {
            let h = time - t0;
            if h > 0.0 {
                for i in 0..3 {
                    self.temp[i] = model.step(self.temp[i], self.torque[i], h);
                }
            }
        }
        if self.since.is_none_or(|t0| time > t0) {
            self.since = Some(time);
        }
    }

    /// The torque written now (held until the next `advance`).
    pub fn written(&mut self, torque: [f64; 3]) {
        self.torque = torque;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> ThermalModel {
        ThermalModel::of(&Device::prototype()).expect("the prototype has [thermal]")
    }

    #[test]
    fn the_limit_is_the_peak_when_cool_the_continuous_at_the_limit_and_continuous_between() {
        let m = model();
        assert_eq!(m.limit(25.0), m.peak);
        assert_eq!(m.limit(m.derate_from()), m.peak);
        assert_eq!(m.limit(m.params.max_winding), m.continuous);
        assert_eq!(m.limit(500.0), m.continuous);
        assert_eq!(m.limit(f64::NAN), m.continuous);
        // No step anywhere: over 0.001 K the limit moves by at most its steepest slope's worth.
        let slope = 1.5 * (m.peak - m.continuous) / m.params.derate_band;
        let mut t = m.derate_from() - 1.0;
        while t < m.params.max_winding + 1.0 {
            let d = (m.limit(t + 1e-3) - m.limit(t)).abs();
            assert!(d <= slope * 1e-3 * (1.0 + 1e-9), "at {t} °C the limit moves by {d}");
            t += 1e-3;
        }
    }

    #[test]
    fn the_continuous_rating_held_stays_below_the_limit_and_the_peak_reaches_it_in_seconds() {
        let m = model();
        assert!(m.steady(m.continuous) < m.params.max_winding);
        let t = m.time_to(m.params.ambient, m.peak, m.derate_from()).unwrap();
        assert!(t > 0.5 && t < 5.0, "{t} s");
        assert_eq!(m.time_to(m.params.ambient, m.continuous, m.params.max_winding), None);
    }
}
