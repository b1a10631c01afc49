//! The digital twin: the device's full closed-chain dynamics (the model's M, h, τ_g),
//! integrated by classical Runge-Kutta 4 at a fixed internal step up to the time of each
//! reading, with the mechanical joint stops, joint friction, motor torque limits, encoder and
//! potentiometer quantisation, a scripted hand and injected faults. It implements
//! `HapticDevice` like real hardware would: `read` returns the sensors at the clock's time;
//! what only a simulation can do (its hand, its hidden state) is its `Simulated` side.

use std::sync::Arc;

use rcube_hal::{button_mask, Clock, DeviceFault, DeviceOutput, HapticDevice, JointReading, OutputValue, Simulated};
use rcube_model::{dynamics, kinematics, wrist, Configuration, Device, Matrix3, Vector3};
use serde::Serialize;

use crate::config::{DroppedTicks, EncoderGlitch, StuckEncoder, TwinConfig, Wiring};

/// What the twin knows that its sensors do not say (for tests and analyses).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct TwinTruth {
    pub time: f64,
    pub theta: [f64; 3],
    pub dtheta: [f64; 3],
    /// Torque the motors actually apply after their limits (N·m).
    pub motor_torque: [f64; 3],
    /// Force the hand applies to the handle, world frame (N).
    pub hand_force_w: [f64; 3],
    /// The windings' temperature (°C; NaN without a thermal model), from the torque the
    /// motors deliver (the host's estimate uses the torque it commands).
    pub winding_temp: [f64; 3],
    /// Hand target, world frame, absolute (m).
    pub hand_target_w: [f64; 3],
}

pub struct Twin {
    dev: Arc<Device>,
    cfg: TwinConfig,
    clock: Clock,
    t: f64,
    theta: Vector3<f64>,
    dtheta: Vector3<f64>,
    /// Commanded torque, held until the next write.
    command: [f64; 3],
    enabled: bool,
    /// The encoders' angle per count, and the hall states' width where the motors have halls (rad).
    quantum: f64,
    hall_sector: Option<f64>,
    /// The handle's buttons and presence switch, as the device file declares them.
    inputs: Option<rcube_model::InputParams>,
    peak_torque: f64,
    max_speed: f64,
    viscous: f64,
    coulomb: f64,
    centre_w: Vector3<f64>,
    last_reading: JointReading,
    /// Buttons a client presses (`Simulated::press`), beside the script's.
    pressed: u32,
    dropped_left: u32,
    dropped_started: bool,
    stuck_counts: Option<i64>,
    last_hand_force_w: [f64; 3],
    /// When the last command arrived (clock s).
    last_write: f64,
    /// The windings' thermal model and temperatures (°C).
    thermal: Option<rcube_model::ThermalModel>,
    winding: [f64; 3],
    winding_max: [f64; 3],
    /// The encoders' raw count at θ = 0 (unknown to the host until homing) and the host's
    /// zero (set by homing); the index pulse's angle and each encoder's latched count.
    offset: [i64; 3],
    zero: Option<[i64; 3]>,
    index_angle: Option<f64>,
    index: [Option<i64>; 3],
    /// The hand has let go (a start-up procedure runs with the handle free).
    hands_off: bool,
    /// Homing and the self-test passed since power-up: a twin built healthy, with its zero
    /// known, starts so; one built miswired or with an unknown zero does not.
    checked: bool,
}

impl Twin {
    pub fn new(dev: Arc<Device>, cfg: TwinConfig, clock: Clock) -> Twin {
        let p = &dev.params;
        let (peak, speed) = p.motors.as_ref().map(|m| (m.peak_torque, m.max_speed)).unwrap_or((f64::INFINITY, f64::INFINITY));
        let (viscous, coulomb) = p.friction.as_ref().map(|f| (f.viscous, f.coulomb)).unwrap_or((0.0, 0.0));
        let centre_w = dev.c_wr * dev.workspace_center();
        let t0 = clock.now();
        let thermal = rcube_model::ThermalModel::of(&dev);
        let winding = [cfg.winding_start_c.or(thermal.as_ref().map(|m| m.params.ambient)).unwrap_or(f64::NAN); 3];
        let offset = match cfg.unknown_zero_seed {
            // Where the cranks were at power-up, anywhere in their range (splitmix64).
            Some(seed) => {
                let mut z = seed;
                std::array::from_fn(|i| {
                    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
                    let mut x = z;
                    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                    let u = ((x ^ (x >> 31)) >> 11) as f64 / (1u64 << 53) as f64;
                    let span = dev.legs[i].theta_max / dev.encoder_quantum;
                    ((2.0 * u - 1.0) * span).round() as i64
                })
            }
            None => [0; 3],
        };
        let zero = cfg.unknown_zero_seed.is_none().then_some([0; 3]);
        let checked = zero.is_some() && cfg.wiring == Wiring::default();
        Twin {
            checked,
            offset,
            zero,
            index_angle: p.encoders.as_ref().and_then(|e| e.index),
            index: [None; 3],
            hands_off: false,
            thermal,
            winding,
            winding_max: winding,
            theta: Vector3::from(cfg.initial_theta),
            dtheta: Vector3::from(cfg.initial_dtheta),
            cfg,
            clock,
            t: t0,
            command: [0.0; 3],
            enabled: false,
            quantum: dev.encoder_quantum,
            hall_sector: p.halls.as_ref().map(|h| h.sector()),
            inputs: p.inputs.clone(),
            peak_torque: peak,
            max_speed: speed,
            viscous,
            coulomb,
            centre_w,
            last_reading: JointReading::default(),
            pressed: 0,
            dropped_left: 0,
            dropped_started: false,
            stuck_counts: None,
            last_hand_force_w: [0.0; 3],
            last_write: t0,
            dev,
        }
    }

    pub fn config(&self) -> &TwinConfig {
        &self.cfg
    }

    /// Torque the motors deliver for a command at speed θ̇: clamped to the peak torque, and
    /// falling linearly to zero at the speed limit when it drives the motion (back-EMF).
    fn motor_torque(&self, t: f64, dth: &Vector3<f64>) -> [f64; 3] {
        // The drive's own watchdog: no command for `watchdog` (s), no current.
        if !self.enabled || t > self.last_write + self.cfg.watchdog {
            return [0.0; 3];
        }
        std::array::from_fn(|i| {
            let t = Wiring::sign(self.cfg.wiring.reversed_motor, i) * self.command[i].clamp(-self.peak_torque, self.peak_torque);
            if self.max_speed.is_finite() && t * dth[i] > 0.0 {
                t * (1.0 - dth[i].abs() / self.max_speed).max(0.0)
            } else {
                t
            }
        })
    }

    /// Force the hand applies to the handle in W, with the hand mass handled separately.
    fn hand_force_w(&self, t: f64, x_w: &Vector3<f64>, v_w: &Vector3<f64>) -> Option<Vector3<f64>> {
        if self.hands_off {
            return None;
        }
        let (p, v) = self.cfg.hand.target(t)?;
        let arm = &self.cfg.arm;
        let target = self.centre_w + Vector3::from(p);
        Some(arm.stiffness * (target - x_w) + arm.damping * (Vector3::from(v) - v_w))
    }

    /// θ̈ of the twin: (M + m_h JᵀJ) θ̈ = τ_m − τ_friction + τ_stop − (h + τ_g − Jᵀ F_hand) − m_h Jᵀ J̇θ̇.
    fn acceleration(&self, t: f64, th: &Vector3<f64>, dth: &Vector3<f64>) -> Vector3<f64> {
        let dev = &*self.dev;
        let cfg = Configuration::new(dev, th);
        let mut tau = Vector3::from(self.motor_torque(t, dth));
        if self.cfg.friction {
            for i in 0..3 {
                tau[i] -= self.viscous * dth[i] + self.coulomb * (dth[i] / self.cfg.coulomb_smoothing).tanh();
            }
        }
        for i in 0..3 {
            let lim = dev.legs[i].theta_max;
            let over = if th[i] > lim {
                th[i] - lim
            } else if th[i] < -lim {
                th[i] + lim
            } else {
                0.0
            };
            if over != 0.0 {
                tau[i] -= self.cfg.stop_stiffness * over + self.cfg.stop_damping * dth[i];
            }
        }
        let jd = Vector3::from_fn(|i, _| dev.params.legs[i].l1 * cfg.cos[i]);
        let mut mass = dynamics::mass_matrix_at(dev, &cfg);
        let mut force_r = Vector3::zeros(); // force of the device on the hand, F = −F_hand
        if !self.hands_off && self.cfg.hand.target(t).is_some() {
            let x_w = dev.c_wr * cfg.wrist;
            let v_w = dev.c_wr * jd.component_mul(dth);
            if let Some(fh) = self.hand_force_w(t, &x_w, &v_w) {
                force_r = -(dev.c_wr.transpose() * fh);
            }
            let mh = self.cfg.arm.mass;
            mass += Matrix3::from_diagonal(&jd.component_mul(&jd)) * mh;
            // m_h ẍ = m_h (J θ̈ + J̇ θ̇): the J̇ θ̇ part, J̇_ii = −l1 sin θ_i θ̇_i.
            for i in 0..3 {
                let jdot = -dev.params.legs[i].l1 * cfg.sin[i] * dth[i];
                tau[i] -= mh * jd[i] * jdot * dth[i];
            }
        }
        let bias = dynamics::inverse_dynamics_at(dev, &cfg, dth, &Vector3::zeros(), &force_r, self.cfg.gravity);
        match mass.cholesky() {
            Some(ch) => ch.solve(&(tau - bias)),
            None => Vector3::repeat(f64::NAN),
        }
    }

    /// Integrate from the twin's time to `t_end` by RK4 steps of at most `max_step`.
    fn advance(&mut self, t_end: f64) {
        let span = t_end - self.t;
        if span <= 0.0 {
            return;
        }
        let n = (span / self.cfg.max_step).ceil().max(1.0) as usize;
        let h = span / n as f64;
        for _ in 0..n {
            let (t, x, v) = (self.t, self.theta, self.dtheta);
            let a1 = self.acceleration(t, &x, &v);
            let (x2, v2) = (x + 0.5 * h * v, v + 0.5 * h * a1);
            let a2 = self.acceleration(t + 0.5 * h, &x2, &v2);
            let (x3, v3) = (x + 0.5 * h * v2, v + 0.5 * h * a2);
            let a3 = self.acceleration(t + 0.5 * h, &x3, &v3);
            let (x4, v4) = (x + h * v3, v + h * a3);
            let a4 = self.acceleration(t + h, &x4, &v4);
            if let Some(m) = &self.thermal {
                // The current over the step, as the torque delivered at its start (held).
                let tau = self.motor_torque(t, &v);
                self.winding = std::array::from_fn(|i| m.step(self.winding[i], tau[i], h));
                self.winding_max = std::array::from_fn(|i| self.winding_max[i].max(self.winding[i]));
            }
            self.theta = x + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4);
            if let Some(a) = self.index_angle {
                // The index fires where the shaft crosses its angle: latch the count there.
                for i in 0..3 {
                    if (x[i] - a) * (self.theta[i] - a) <= 0.0 && x[i] != self.theta[i] {
                        self.index[i] = Some(self.raw_count(i, a));
                    }
                }
            }
            self.dtheta = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
            self.t = t + h;
        }
    }

    /// The state the sensors do not show.
    pub fn truth(&self) -> TwinTruth {
        let dev = &*self.dev;
        let x_w = dev.c_wr * kinematics::forward(dev, &self.theta);
        let v_w = dev.c_wr * kinematics::cartesian_velocity(dev, &self.theta, &self.dtheta);
        let fh = self.hand_force_w(self.t, &x_w, &v_w).unwrap_or_else(Vector3::zeros);
        let target = self.cfg.hand.target(self.t).map(|(p, _)| self.centre_w + Vector3::from(p)).unwrap_or(x_w);
        TwinTruth {
            time: self.t,
            theta: self.theta.into(),
            dtheta: self.dtheta.into(),
            motor_torque: self.motor_torque(self.t, &self.dtheta),
            hand_force_w: fh.into(),
            hand_target_w: target.into(),
            winding_temp: self.winding,
        }
    }

    /// Kinetic plus potential energy of the mechanism (J), for integrator checks.
    pub fn energy(&self) -> f64 {
        dynamics::kinetic_energy(&self.dev, &self.theta, &self.dtheta) + dynamics::potential_energy(&self.dev, &self.theta)
    }

    fn wrist_readings(&self, t: f64) -> [f64; 3] {
        let q = Vector3::from_fn(|j, _| {
            self.cfg.wrist_amplitude[j] * (2.0 * std::f64::consts::PI * self.cfg.wrist_freq[j] * t).sin()
        });
        let r = wrist::readings(&self.dev, &q);
        match self.cfg.pot_quantum.or(self.dev.params.wrist.resolution) {
            Some(qn) if qn > 0.0 => std::array::from_fn(|j| (r[j] / qn).round() * qn),
            _ => r.into(),
        }
    }

    pub fn last_hand_force_w(&self) -> [f64; 3] {
        self.last_hand_force_w
    }

    /// The raw counts at θ = 0 (what homing must find; the host does not know them).
    pub fn encoder_offset(&self) -> [i64; 3] {
        std::array::from_fn(|i| self.raw_count(i, 0.0))
    }

    /// What encoder i's register holds with the shaft at θ: counts from its power-up position,
    /// backwards when its channels are swapped.
    fn raw_count(&self, i: usize, theta: f64) -> i64 {
        let c = (theta / self.quantum).round() as i64 + self.offset[i];
        if self.cfg.wiring.swapped_encoder == Some(i + 1) {
            -c
        } else {
            c
        }
    }
}

impl HapticDevice for Twin {
    fn homed(&self) -> bool {
        self.zero.is_some()
    }
    fn set_zero(&mut self, counts: [i64; 3]) {
        self.zero = Some(counts);
    }
    fn checked(&self) -> bool {
        self.checked
    }
    fn set_checked(&mut self) {
        self.checked = true;
    }
    fn enable(&mut self) -> Result<(), DeviceFault> {
        self.enabled = true;
        Ok(())
    }

    fn disable(&mut self) {
        self.command = [0.0; 3];
        self.enabled = false;
    }

    fn read(&mut self) -> Result<JointReading, DeviceFault> {
        let now = self.clock.now();
        self.advance(now);
        self.last_hand_force_w = self.truth().hand_force_w;
        let f = &self.cfg.faults;
        if let Some(DroppedTicks { t: t0, count }) = f.dropped_ticks {
            if now >= t0 && !self.dropped_started {
                self.dropped_started = true;
                self.dropped_left = count;
            }
            if self.dropped_left > 0 {
                self.dropped_left -= 1;
                return Ok(self.last_reading);
            }
        }
        let q = self.quantum;
        let mut counts: [i64; 3] = std::array::from_fn(|i| self.raw_count(i, self.theta[i]));
        // Motors 1..3 (the schema's range); an index out of range injects nothing.
        if let Some(EncoderGlitch { t: t0, motor, counts: jump }) = f.encoder_glitch {
            if let Some(c) = counts.get_mut(motor.wrapping_sub(1)).filter(|_| now >= t0) {
                *c += jump;
            }
        }
        if let Some(StuckEncoder { t: t0, motor }) = f.stuck_encoder {
            if let Some(c) = counts.get_mut(motor.wrapping_sub(1)).filter(|_| now >= t0) {
                *c = *self.stuck_counts.get_or_insert(*c);
            }
        }
        // The halls see the rotor itself: a stuck or glitching encoder does not move them.
        let halls = self.hall_sector.map(|w| std::array::from_fn(|i| rcube_model::sensors::hall_state(w, self.theta[i])));
        // The hand's fingers on the buttons the device has, and on its presence switch if any.
        let (pressed, held) = self.cfg.hand.inputs(now);
        let pressed = pressed | self.pressed;
        let (buttons, presence) = match &self.inputs {
            Some(i) => (pressed & button_mask(i.buttons), i.presence_switch.then_some(held)),
            None => (0, None),
        };
        // The host's angle from its zero (none before homing: counts from power-up).
        let zero = self.zero.unwrap_or([0; 3]);
        let mut pots = self.wrist_readings(now);
        if let Some(p) = self.cfg.wiring.dead_pot.and_then(|m| m.checked_sub(1)).and_then(|i| pots.get_mut(i)) {
            *p = 0.0;
        }
        let reading = JointReading {
            time: now,
            counts,
            theta: std::array::from_fn(|i| (counts[i] - zero[i]) as f64 * q),
            pots,
            halls,
            buttons,
            presence,
            index: self.index,
        };
        self.last_reading = reading;
        Ok(reading)
    }

    fn write(&mut self, torque: &[f64; 3]) -> Result<(), DeviceFault> {
        if !self.enabled {
            return Err(DeviceFault::NotEnabled);
        }
        if self.dropped_left > 0 {
            return Ok(()); // lost on the way
        }
        self.command = *torque;
        self.last_write = self.clock.now();
        Ok(())
    }

    fn name(&self) -> &'static str {
        "twin"
    }

    fn watchdog(&self) -> Option<f64> {
        Some(self.cfg.watchdog)
    }

    fn simulation(&mut self) -> Option<&mut dyn Simulated> {
        Some(self)
    }

    fn simulation_ref(&self) -> Option<&dyn Simulated> {
        Some(self)
    }
}

impl Simulated for Twin {
    /// Start the simulation at the clock's present time: the time the session spent setting
    /// up (spawning threads, locking memory) passes with the mechanism held as it was, rather
    /// than integrated all at once in the loop's first tick (which made that tick, and the
    /// ones that caught up after it, late in real time). No effect on a stepped run (clock 0).
    /// After homing, the session's clock starts again at zero: the twin's time follows it back.
    fn begin(&mut self) {
        let now = self.clock.now();
        self.t = now;
        self.last_write = now;
    }

    fn output(&mut self) -> DeviceOutput {
        let t = self.truth();
        DeviceOutput::from([
            ("time", OutputValue::Scalar(t.time)),
            ("theta", OutputValue::Vector(t.theta.to_vec())),
            ("dtheta", OutputValue::Vector(t.dtheta.to_vec())),
            ("motor_torque", OutputValue::Vector(t.motor_torque.to_vec())),
            ("hand_force_w", OutputValue::Vector(t.hand_force_w.to_vec())),
            ("hand_target_w", OutputValue::Vector(t.hand_target_w.to_vec())),
            ("winding_temp", OutputValue::Vector(t.winding_temp.to_vec())),
            ("max_winding_temp", OutputValue::Vector(self.winding_max.to_vec())),
            ("encoder_offset", OutputValue::Vector(self.encoder_offset().map(|c| c as f64).to_vec())),
        ])
    }

    fn simulated_hand(&self) -> bool {
        true
    }

    fn press(&mut self, buttons: u32) {
        self.pressed = buttons;
    }

    fn hands_off(&mut self, off: bool) {
        self.hands_off = off;
    }

    fn hand(&self) -> Option<String> {
        Some(self.cfg.hand.to_string())
    }

    fn true_encoder_offset(&self) -> Option<[i64; 3]> {
        Some(self.encoder_offset())
    }

    fn true_joints(&self) -> Option<([f64; 3], [f64; 3])> {
        Some((self.theta.into(), self.dtheta.into()))
    }
}
