//! Thermal protection: the windings' temperatures estimated from the torque written
//! (`rcube_model::thermal`), and the per-motor torque limits they allow, below `max_torque`.

use rcube_model::thermal::{ThermalModel, Windings};

#[derive(Clone, Debug)]
pub struct Thermal {
    /// The windings' model, if the device has one, and their estimated temperatures.
    model: Option<ThermalModel>,
    windings: Windings,
    /// The torque limits in force, the ticks the derating cut a torque, and whether the last did.
    pub limits: [f64; 3],
    pub limited: u64,
    pub now: bool,
}

impl Thermal {
    pub fn new(dev: &rcube_model::Device, max_torque: [f64; 3]) -> Thermal {
        let model = ThermalModel::of(dev);
        let windings = Windings::at(model.as_ref().map_or(f64::NAN, |m| m.params.ambient));
        Thermal { model, windings, limits: max_torque, limited: 0, now: false }
    }

    /// The windings' estimated temperatures (°C; NaN without a thermal model).
    pub fn temp(&self) -> [f64; 3] {
        self.windings.temp
    }

    /// The limits at `time`: the estimate is brought to it first (the last torque held since
    /// it was written), each limit lowered where its winding is hot.
    pub fn limits_at(&mut self, time: f64, max_torque: [f64; 3]) -> [f64; 3] {
        let mut limits = max_torque;
        if let Some(m) = &self.model {
            self.windings.advance(m, time);
            for (lim, temp) in limits.iter_mut().zip(self.windings.temp) {
                *lim = lim.min(m.limit(temp));
            }
        }
        self.limits = limits;
        limits
    }

    /// The torque `out` is written (requested `tau`, scaled by `k`): the windings heat with it,
    /// and the derating cut it where a motor was over a limit the derating lowered.
    pub fn written(&mut self, out: [f64; 3], tau: [f64; 3], k: f64, max_torque: [f64; 3]) {
        self.now = k < 1.0 && (0..3).any(|i| self.limits[i] < max_torque[i] && tau[i].abs() > self.limits[i]);
        self.limited += u64::from(self.now);
        self.windings.written(out);
    }
}
