//! A session stepped from outside, a few ticks at a time, on a simulated clock: for harnesses
//! that run the servo in lockstep with something else (a teleoperation link and its slave's
//! physics engine), deterministically. The same tick as every session; no recording, no
//! schedule: the caller sets the parameters between steps.

use std::sync::Arc;

use rcube_model::{Device, SettingError};

use crate::config::SessionConfig;
use crate::control::{ControlParams, External};
use crate::error::RuntimeError;
use crate::safety::Safety;
use crate::servo::Servo;
use crate::session::plan;
use crate::telemetry::TickRecord;
use rcube_hal::clock::Clock;
use rcube_hal::HapticDevice;

pub struct Stepper {
    servo: Servo<Box<dyn HapticDevice>>,
    input: triple_buffer::Input<ControlParams>,
    params: ControlParams,
    clock: Clock,
    tick: u64,
    last: TickRecord,
}

impl Stepper {
    /// A stepped session on the simulated device its configuration describes (no schedule, no recording).
    pub fn new(dev: Arc<Device>, cfg: &SessionConfig) -> Result<Stepper, RuntimeError> {
        Stepper::build(dev, cfg, None)
    }

    /// The same on `scene`, built in code, instead of the configuration's (which is not loaded).
    pub fn with_scene(dev: Arc<Device>, cfg: &SessionConfig, scene: rcube_render::Scene) -> Result<Stepper, RuntimeError> {
        Stepper::build(dev, cfg, Some(scene))
    }

    fn build(dev: Arc<Device>, cfg: &SessionConfig, scene: Option<rcube_render::Scene>) -> Result<Stepper, RuntimeError> {
        if cfg.realtime.is_some() {
            return Err(
                SettingError::new("realtime", "(set)", "a stepped session runs on a simulated clock: give no realtime").into()
            );
        }
        if !cfg.schedule.is_empty() || cfg.record.is_some() {
            let (key, value) = if cfg.record.is_some() {
                ("record", "(set)".to_string())
            } else {
                ("schedule", format!("{} entries", cfg.schedule.len()))
            };
            return Err(SettingError::new(
                key,
                value,
                "a stepped session takes its changes from its caller: no schedule or record",
            )
            .into());
        }
        let mut plan = match &scene {
            // The configuration's own scene is then free space: nothing to load.
            Some(_) => plan::plan(&dev, &SessionConfig { scene: "free".into(), ..cfg.clone() })?,
            None => plan::plan(&dev, cfg)?,
        };
        if let Some(s) = scene {
            plan.scenes = vec![Arc::new(s)];
            plan.initial.scene = 0;
        }
        let clock = Clock::simulated();
        clock.set_ns(0);
        let mut device = cfg.backend.open(&dev, cfg.servo.rate_hz, cfg.duration, &clock)?.device;
        if !device.simulation_ref().is_some_and(|s| s.simulated_hand()) {
            return Err(SettingError::new(
                cfg.backend.key(),
                device.name(),
                "a stepped session runs on a simulated device with a simulated hand (the twin)",
            )
            .into());
        }
        device.enable()?;
        let (input, output) = triple_buffer::triple_buffer(&plan.initial);
        let mut servo = Servo::new(dev.clone(), device, output, None, Safety::new(cfg.safety, &dev), cfg.servo)
            .with_scenes(plan.scenes.clone());
        if let Some(s) = servo.device.simulation() {
            s.begin();
        }
        Ok(Stepper { servo, input, params: plan.initial, clock, tick: 0, last: TickRecord::default() })
    }

    /// The parameters from the next tick on.
    pub fn set_params(&mut self, p: ControlParams) {
        self.params = p;
        self.input.write(p);
    }

    pub fn params(&self) -> ControlParams {
        self.params
    }

    /// An external force (W, N) with its sequence number and watchdog, as a live session's
    /// `set_link_force` gives the loop; None takes it away.
    pub fn set_external(&mut self, e: Option<External>) {
        let p = ControlParams { external: e, ..self.params };
        self.set_params(p);
    }

    /// Run `n` ticks; the last one's record.
    pub fn step(&mut self, n: u64) -> TickRecord {
        let period_ns = 1e9 / self.servo.model.config.rate_hz;
        for _ in 0..n {
            let t_ns = (self.tick as f64 * period_ns).round() as u64;
            self.clock.set_ns(t_ns);
            let t = t_ns as f64 * 1e-9;
            let rec = self.servo.tick(t, 0.0);
            self.servo.publish_waiting(rec);
            self.last = rec;
            self.tick += 1;
        }
        self.last
    }

    /// The session time of the next tick (s).
    pub fn time(&self) -> f64 {
        (self.tick as f64 * 1e9 / self.servo.model.config.rate_hz).round() * 1e-9
    }

    pub fn last(&self) -> &TickRecord {
        &self.last
    }

    pub fn servo(&self) -> &Servo<Box<dyn HapticDevice>> {
        &self.servo
    }
}
