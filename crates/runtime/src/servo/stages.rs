//! The stages of a tick, as plain functions over the loop's state and the tick's data, in the
//! order the tick runs them. Forces are on the hand; W is the world frame, R the device frame.

use rcube_model::{dynamics, wrist, Configuration, Device, Vector3};

use super::latest::{LiveState, OperatingState, LATE_WINDOW};
use super::ports::{Install, Retired};
use super::LoopState;
use crate::control::{ControlParams, Mode};
use crate::safety::FaultKind;
use crate::telemetry::TickRecord;
use rcube_hal::clock::monotonic_ns;
use rcube_hal::{HapticDevice, JointReading};
use rcube_render::{self as render, DesiredMotion, Scene};

/// A tick's working data: what each stage computes for the ones after it.
pub struct TickData {
    /// The release point (session s) and how late the tick began (s).
    pub scheduled: f64,
    pub lateness: f64,
    pub params: ControlParams,
    pub reading: JointReading,
    /// The configuration at the measured θ, and J = diag(l_i1 cos θ_i) (eq. 4).
    pub cfg: Option<Configuration>,
    pub jd: Vector3<f64>,
    /// Filtered θ̇ (rad/s); handle velocity in R and W; position in W, and relative to the
    /// workspace centre (m).
    pub dtheta: [f64; 3],
    pub v_r: Vector3<f64>,
    pub v_w: Vector3<f64>,
    pub x_w: Vector3<f64>,
    pub rel: Vector3<f64>,
    /// The commanded force (W): the scene's and the external force's sum; the scene's alone;
    /// and the motion an ice slide drives the handle along.
    pub force_cmd_w: [f64; 3],
    pub force_scene_w: [f64; 3],
    /// The scene waits for a small force at start: it has objects to touch, and no field with
    /// a stiffness.
    pub contact: bool,
    pub desired: Option<DesiredMotion>,
    /// The deepest contact's proxy (W, absolute, m; the handle without contact), its
    /// penetration (m) and how many objects the handle touches, for the views.
    pub proxy_w: [f64; 3],
    pub penetration: f64,
    pub contacts: u32,
    /// Safety's scales of the scene's force and the external force (ramps, watchdog), and of the
    /// torque (motor limits).
    pub force_scale: f64,
    pub external_scale: f64,
    pub torque_scale: f64,
    /// The gravity compensation τ_g (zero when off), and the torque written (N·m).
    pub tau_g: Vector3<f64>,
    pub torque: [f64; 3],
    /// Whether force may reach the hand this tick (`gate`).
    pub forces_on: bool,
}

impl TickData {
    pub fn new(scheduled: f64, lateness: f64, params: ControlParams) -> TickData {
        TickData {
            scheduled,
            lateness,
            params,
            reading: JointReading::default(),
            cfg: None,
            jd: Vector3::zeros(),
            dtheta: [0.0; 3],
            v_r: Vector3::zeros(),
            v_w: Vector3::zeros(),
            x_w: Vector3::zeros(),
            rel: Vector3::zeros(),
            force_cmd_w: [0.0; 3],
            force_scene_w: [0.0; 3],
            contact: false,
            desired: None,
            proxy_w: [f64::NAN; 3],
            penetration: 0.0,
            contacts: 0,
            force_scale: 0.0,
            external_scale: 0.0,
            torque_scale: 0.0,
            tau_g: Vector3::zeros(),
            torque: [0.0; 3],
            forces_on: true,
        }
    }

    fn cfg(&self) -> &Configuration {
        self.cfg.as_ref().expect("estimate runs before the stages that use the configuration")
    }
}

/// A live session's requests, before the tick reads anything: the scenes loaded for it (each
/// into its slot of the table; what it replaces goes back out to be freed outside the loop)
/// and a clear of the latched faults. The parameters were read first, so a scene they name
/// was pushed before them and is here.
pub fn apply(scenes: &mut Vec<std::sync::Arc<Scene>>, s: &mut LoopState, d: &TickData) {
    let Some(link) = s.live.as_mut() else { return };
    while let Ok(Install { slot, scene, state }) = link.installs.pop() {
        let slot = slot as usize;
        let refused = if slot < scenes.len() {
            if s.bound == Some(slot) {
                s.bound = None;
            }
            Some(std::mem::replace(&mut scenes[slot], scene))
        } else if slot == scenes.len() && scenes.len() < scenes.capacity() {
            scenes.push(scene);
            None
        } else {
            Some(scene) // no such slot: the handle never sends one
        };
        for old in refused.map(Retired::Scene).into_iter().chain(state.map(|st| {
            s.bound = None;
            Retired::State(std::mem::replace(&mut s.scene_state, st))
        })) {
            // The ring has room for all in flight; were it full, the value is dropped here.
            let _ = link.retired.push(old);
        }
    }
    if d.params.clear != s.cleared {
        s.cleared = d.params.clear;
        s.clear_refused = match s.safety.clear(d.scheduled) {
            Ok(()) => {
                s.bound = None;
                0
            }
            Err(kind) => kind.bit(),
        };
    }
}

/// Read the sensors (a device that fails keeps the last sample and latches a fault) and check
/// them: faults and ramps run on the session clock, the velocity filter on the sensor's. An
/// operator's stop, asked for since the last tick, starts here.
pub fn sense<D: HapticDevice>(device: &mut D, s: &mut LoopState, d: &mut TickData) {
    let t = d.scheduled;
    if s.stop.as_ref().is_some_and(|f| f.load(std::sync::atomic::Ordering::Acquire)) {
        s.safety.begin_stop(t);
    }
    if let Some(s) = device.simulation() {
        s.press(d.params.press);
    }
    d.reading = match device.read() {
        Ok(r) => r,
        Err(e) => {
            s.safety.raise(FaultKind::Device(e), t, None, 0.0);
            s.last_reading
        }
    };
    s.last_reading = d.reading;
    s.homed = device.homed();
    s.safety.set_homed(s.homed);
    s.safety.check_timing(t, d.lateness);
    s.safety.check_reading(t, &d.reading);
}

/// Whether force reaches the hand this tick: the client's mode is ENABLED and the presence
/// switch, where the device has one, is closed. The first tick it does again after it did not
/// starts the force afresh, as at the start (the scene engages at a small force, the external
/// force ramps in, the proxy starts where the handle is, a hold's anchor too).
pub fn gate(s: &mut LoopState, d: &mut TickData) {
    let present = d.reading.presence != Some(false);
    d.forces_on = d.params.mode == Mode::Enabled && present && s.homed;
    if d.forces_on && !s.forces_on && s.tick > 0 {
        s.safety.rearm(d.scheduled);
        s.bound = None;
        s.hold_anchor = None;
    }
    s.forces_on = d.forces_on;
}

/// Kinematics at the measured θ (eqs. 1-4) and the estimated velocity (`velocity`).
pub fn estimate(dev: &Device, centre_w: Vector3<f64>, s: &mut LoopState, d: &mut TickData) {
    let th = Vector3::from(d.reading.theta);
    d.dtheta = s.estimator.update(&d.reading.theta, d.reading.time);
    let cfg = Configuration::new(dev, &th);
    d.jd = Vector3::from_fn(|i, _| dev.params.legs[i].l1 * cfg.cos[i]);
    d.v_r = d.jd.component_mul(&Vector3::from(d.dtheta));
    d.x_w = dev.c_wr * cfg.wrist;
    d.v_w = dev.c_wr * d.v_r;
    d.rel = d.x_w - centre_w;
    d.cfg = Some(cfg);
}

/// The force to apply: the scene of the table the parameters name, rendered, with a hold's
/// spring, plus the external force. A scene index past the table is a command fault (zero
/// torque, latched).
pub fn command(scenes: &[std::sync::Arc<Scene>], period: f64, s: &mut LoopState, d: &mut TickData) {
    let i = d.params.scene as usize;
    let mut f = match scenes.get(i) {
        Some(scene) => {
            if s.bound != Some(i) {
                // A scene (re)entered starts afresh: no stale proxy from an earlier visit.
                s.scene_state.bind(scene);
                s.bound = Some(i);
            }
            if let Some(link) = s.live.as_mut() {
                // The driven objects' pose updates (one for another scene is refused there).
                while let Ok(p) = link.poses.pop() {
                    s.scene_state.drive(scene, p.object as usize, &p.update, d.scheduled);
                }
            }
            let r = render::render(scene, &mut s.scene_state, d.rel, d.v_w, d.scheduled);
            if r.penetration.is_finite() && r.penetration > s.accounts.max_penetration {
                s.accounts.max_penetration = r.penetration;
            }
            d.desired = r.desired;
            d.contact = scene.waits_at_start();
            d.proxy_w = (r.proxy + (d.x_w - d.rel)).into();
            d.penetration = r.penetration;
            d.contacts = r.contacts as u32;
            r.force
        }
        None => {
            s.bound = None;
            s.safety.raise(FaultKind::InvalidCommand, d.scheduled, None, i as f64);
            Vector3::zeros()
        }
    };
    match d.params.hold.filter(|_| d.forces_on) {
        Some(h) => {
            // The anchor starts at the handle and moves to the target at the hold's speed.
            let a = s.hold_anchor.get_or_insert(d.x_w);
            let to = Vector3::from(h.target) - *a;
            let step = h.speed * period;
            let n = to.norm();
            *a += if n > step { to * (step / n) } else { to };
            s.hold_moving = n > step;
            let spring = (*a - d.x_w) * h.stiffness - d.v_w * h.damping;
            f += spring;
        }
        None => {
            s.hold_anchor = None;
            s.hold_moving = false;
        }
    }
    d.force_scene_w = f.into();
    if let Some(e) = &d.params.external {
        f += Vector3::from(e.force);
    }
    d.force_cmd_w = f.into();
}

/// Safety on the force (ramps, velocity fault, soft walls, the force limit), then
/// τ = Jᵀ F (eq. 7) + τ_g (eq. 18) + the feed-forward, within the motor limits.
pub fn limit(dev: &Device, bounds: &[[f64; 2]; 3], period: f64, s: &mut LoopState, d: &mut TickData) {
    let t = d.scheduled;
    if d.params.mode == Mode::Disabled || !s.homed {
        // Nothing at all: no force, no compensation (before homing θ is not known, nor τ_g).
        let (tau, _) = s.safety.limit_torque(t, [0.0; 3]);
        (d.force_scale, d.external_scale, d.torque_scale, d.tau_g, d.torque) = (0.0, 0.0, 1.0, Vector3::zeros(), tau);
        return;
    }
    let cfg = d.cfg();
    let to_r = |f: [f64; 3]| -> [f64; 3] { (dev.c_wr.transpose() * Vector3::from(f)).into() };
    let external = d.params.external.map(|e| (to_r(e.force), e.seq));
    s.safety.set_link_watchdog(d.params.external.and_then(|e| e.watchdog));
    // Paused, or the presence switch open: no force from the scene or outside, but the soft
    // walls and the velocity fault's damping still act, and the compensation holds the handle.
    let (scene_f, external) = if d.forces_on { (to_r(d.force_scene_w), external) } else { ([0.0; 3], None) };
    let contact = d.contact && d.forces_on;
    let (f_r, force_scale, external_scale) =
        s.safety.limit_force(t, scene_f, contact, external, &cfg.wrist.into(), &d.v_r.into(), bounds);
    // The feed-forward (M θ̈ + h of the measured motion, an ice slide's drive) moves the handle,
    // so it obeys what limits the force: the ramps scale it, a velocity fault or a latched fault
    // (scale 0) drops it, and its share of the force on the hand counts against the force
    // limit. Gravity compensation only holds the mechanism up: it is kept whole, and the motor
    // limits scale what is left.
    let zero = Vector3::zeros();
    let mut tau_g =
        if d.params.gravity_compensation { dynamics::inverse_dynamics_at(dev, cfg, &zero, &zero, &zero, true) } else { zero };
    let hold = s.safety.gravity_scale(t);
    if hold < 1.0 {
        // An operator's stop: the compensation held, then ramped out.
        tau_g *= hold;
    }
    // θ̈ from successive filtered velocities, over at least one period: catch-up ticks
    // microseconds apart after a stall must not turn one count into a huge θ̈. Through the
    // acceleration low-pass where the loop has one (a difference of velocities is mostly the
    // encoder's noise); kept up every tick, so the feed-forward starts from a settled value.
    let ddth = match s.prev_dtheta {
        Some((p, t0)) if d.reading.time > t0 => {
            let dt = (d.reading.time - t0).max(period);
            let raw: [f64; 3] = std::array::from_fn(|i| (d.dtheta[i] - p[i]) / dt);
            match s.acceleration_cutoff {
                Some(fc) => {
                    let a = 1.0 - (-std::f64::consts::TAU * fc * dt).exp();
                    for (f, r) in s.ddtheta.iter_mut().zip(raw) {
                        *f += a * (r - *f);
                    }
                }
                None => s.ddtheta = raw,
            }
            Vector3::from(s.ddtheta)
        }
        _ => zero,
    };
    let mut ff = zero;
    if force_scale > 0.0 && d.forces_on {
        if d.params.feedforward {
            ff = dynamics::inverse_dynamics_at(dev, cfg, &Vector3::from(d.dtheta), &ddth, &zero, false);
        }
        if let Some(m) = &d.desired {
            ff += render::feedforward_torque(dev, cfg, m);
        }
        ff *= force_scale;
    }
    s.prev_dtheta = Some((d.dtheta, d.reading.time));
    let force = d.jd.component_mul(&Vector3::from(f_r));
    let tau_req: [f64; 3] = if ff == zero {
        (force + tau_g).into()
    } else {
        // The force on the hand the feed-forward adds: τ = Jᵀ F (eq. 7), J diagonal.
        let total: [f64; 3] = (Vector3::from(f_r) + ff.component_div(&d.jd)).into();
        match s.safety.limit_total_force(total) {
            (_, 1.0) => (force + tau_g + ff).into(),
            (limited, _) => (d.jd.component_mul(&Vector3::from(limited)) + tau_g).into(),
        }
    };
    let (tau, torque_scale) = s.safety.limit_torque_holding(t, tau_req, tau_g.into());
    d.force_scale = force_scale;
    d.external_scale = external_scale;
    d.torque_scale = torque_scale;
    // A latched fault writes zero torque: the compensation is off too, so the force the motors
    // put on the hand is zero (the mechanism's weight is no longer theirs to hold).
    d.tau_g = if s.safety.torque_is_zeroed() { zero } else { tau_g };
    d.torque = tau;
}

/// Write the torques; a device that refuses latches a fault and is sent zero.
pub fn actuate<D: HapticDevice>(device: &mut D, s: &mut LoopState, d: &mut TickData) {
    if let Err(e) = device.write(&d.torque) {
        s.safety.raise(FaultKind::Device(e), d.scheduled, None, 0.0);
        let _ = device.write(&[0.0; 3]);
    }
    s.written_ns = monotonic_ns();
}

/// The run's figures and the tick's record. What reaches the hand is the torque written beyond
/// what holds the mechanism up against gravity, feed-forward included (the device pushes the
/// hand with it); each tick's power is held until the next tick begins, so the energy and the
/// limited times use the real time between tick starts.
pub fn account(dev: &Device, s: &mut LoopState, d: &TickData) -> TickRecord {
    let cfg = d.cfg();
    let zero = Vector3::zeros();
    let tau_g =
        if d.params.gravity_compensation { d.tau_g } else { dynamics::inverse_dynamics_at(dev, cfg, &zero, &zero, &zero, true) };
    let f_applied_r = (Vector3::from(d.torque) - tau_g).component_div(&d.jd);
    let f_applied_w = dev.c_wr * f_applied_r;
    let a = &mut s.accounts;
    let fnorm = f_applied_w.norm();
    if fnorm.is_finite() && fnorm > a.max_force {
        a.max_force = fnorm;
    }
    for x in d.torque {
        if x.abs() > a.max_torque {
            a.max_torque = x.abs();
        }
    }
    let start = d.scheduled + d.lateness;
    if let Some(prev) = s.prev_start {
        let dt = (start - prev).max(0.0);
        // The work over the handle's measured motion, with the force of both ends of the step
        // (the trapezoid, ½ (F₀ + F₁)·Δx): free of the velocity estimator's lag, and of the bias
        // the held force alone gets from the encoder's count (each count crossed would add
        // K q²/2). For a spring it is the change of its energy, for a damper −B ∫ v² dt.
        let (f, x) = s.prev_force;
        let f_now = if f_applied_w.iter().all(|c| c.is_finite()) { f_applied_w } else { Vector3::zeros() };
        let work = 0.5 * (f + f_now).dot(&(d.x_w - x));
        if work.is_finite() {
            a.energy_to_hand += work;
        }
        a.force_limited_s += if s.prev_limited.0 { dt } else { 0.0 };
        a.torque_limited_s += if s.prev_limited.1 { dt } else { 0.0 };
        a.thermal_limited_s += if s.prev_limited.2 { dt } else { 0.0 };
    }
    let winding_temp = s.safety.winding_temp();
    for t in winding_temp {
        // (NaN without a thermal model: the maximum stays NaN.)
        if t > a.max_winding_temp || (a.max_winding_temp.is_nan() && t.is_finite()) {
            a.max_winding_temp = t;
        }
    }
    s.ripple.push(f_applied_w.into(), d.v_w.norm());
    a.force_ripple_rms = s.ripple.rms();
    s.prev_force = (if f_applied_w.iter().all(|c| c.is_finite()) { f_applied_w } else { Vector3::zeros() }, d.x_w);
    s.prev_start = Some(start);
    s.prev_limited = (s.safety.force_limited_now(), d.torque_scale < 1.0, s.safety.thermal_limited().1);
    let q = wrist::joint_angles(dev, &Vector3::from(d.reading.pots));
    let rec = TickRecord {
        tick: s.tick,
        scheduled: d.scheduled,
        lateness: d.lateness,
        compute: 0.0,
        time: d.reading.time,
        counts: d.reading.counts,
        halls: d.reading.halls.map_or([-1; 3], |h| h.map(i64::from)),
        theta: d.reading.theta,
        dtheta: d.dtheta,
        pos_w: d.x_w.into(),
        vel_w: d.v_w.into(),
        force_cmd_w: d.force_cmd_w,
        force_w: f_applied_w.into(),
        torque: d.torque,
        pots: d.reading.pots,
        wrist_q: q.into(),
        quat: wrist::handle_quaternion(dev, &q),
        force_scale: d.force_scale,
        external_scale: d.external_scale,
        torque_scale: d.torque_scale,
        fault_bits: s.safety.fault_bits(),
        latched_faults: s.safety.latched_bits(),
        buttons: d.reading.buttons,
        presence: d.reading.presence.map_or(-1, i64::from),
        state: operating_state(s, d).code(),
        proxy_w: d.proxy_w,
        penetration: d.penetration,
        contacts: d.contacts,
        winding_temp,
        torque_limit: s.safety.torque_limits(),
    };
    s.gravity_on = d.params.gravity_compensation;
    if let Some(e) = &d.params.external {
        if s.applied.0 != e.seq {
            s.applied = (e.seq, s.written_ns);
        }
    }
    s.tick += 1;
    rec
}

/// The operating state a client sees: FAULT while the safety layer holds the device, else the
/// client's mode (ENABLED with an open presence switch stays ENABLED: the switch is an input).
fn operating_state(s: &LoopState, d: &TickData) -> OperatingState {
    if s.safety.in_fault() {
        return OperatingState::Fault;
    }
    match d.params.mode {
        Mode::Enabled => OperatingState::Enabled,
        Mode::Disabled => OperatingState::Disabled,
        Mode::Paused => OperatingState::Paused,
    }
}

/// A live session's latest state, for its clients (wait-free; nothing without a link).
pub fn show(s: &mut LoopState, rec: &TickRecord) {
    let (applied, hold, cleared, refused, written) = (s.applied, s.hold_anchor, s.cleared, s.clear_refused, s.written_ns);
    let moving = s.hold_moving;
    let (n, worst) = s.late_window;
    let worst = if rec.lateness > worst { rec.lateness } else { worst };
    s.late_window = if n + 1 >= LATE_WINDOW {
        s.late_peak = worst;
        (0, 0.0)
    } else {
        (n + 1, worst)
    };
    let (scene, gc) = (s.bound.map_or(u16::MAX, |b| b as u16), rec.state != 0 && s.gravity_on);
    if let Some(link) = s.live.as_mut() {
        if let Some(tap) = link.telemetry.as_mut() {
            if tap.push(*rec).is_err() {
                link.telemetry_dropped += 1;
            }
        }
        link.latest.write(LiveState {
            rec: *rec,
            written_ns: written,
            external_seq: applied.0,
            external_applied_ns: applied.1,
            cleared,
            clear_refused: refused,
            scene,
            gravity_compensation: gc,
            hold_anchor: hold.map(Into::into),
            hold_moving: moving,
            homed: s.homed,
            late_peak: s.late_peak,
        });
    }
}
