//! The stages of a tick, in the order the tick runs them, each a plain function of the same
//! shape: the loop's model, its data, the device (`(m, d, dev)`, as MuJoCo's stages take
//! mjModel and mjData). Forces are on the hand; W is the world frame, R the device frame.

use rcube_hal::clock::monotonic_ns;
use rcube_hal::HapticDevice;
use rcube_model::{dynamics, wrist, Configuration, Vector3};
use rcube_render as render;

use super::data::{LoopData, LoopModel};
use super::latest::{LiveState, OperatingState, LATE_WINDOW};
use super::ports::{Install, Retired};
use crate::control::Mode;
use crate::safety::FaultKind;
use crate::telemetry::TickRecord;

/// A stage of the tick.
pub type Stage<D> = fn(&LoopModel, &mut LoopData, &mut D);

/// The tick's stages, in order; `account` then makes its record.
pub fn stages<D: HapticDevice>() -> [Stage<D>; 9] {
    [apply, sense, gate, estimate, command, limit, torque, actuate, account]
}

/// A live session's requests, before the tick reads anything: the scenes loaded for it (each
/// into its slot of the table; what it replaces goes back out to be freed outside the loop)
/// and a clear of the latched faults. The parameters were read first, so a scene they name
/// was pushed before them and is here.
pub fn apply<D: HapticDevice>(_: &LoopModel, d: &mut LoopData, _: &mut D) {
    let Some(link) = d.live.link.as_mut() else { return };
    let sc = &mut d.scene;
    while let Ok(Install { slot, scene, state }) = link.installs.pop() {
        let slot = slot as usize;
        let refused = if slot < sc.table.len() {
            if sc.bound == Some(slot) {
                sc.bound = None;
            }
            Some(std::mem::replace(&mut sc.table[slot], scene))
        } else if slot == sc.table.len() && sc.table.len() < sc.table.capacity() {
            sc.table.push(scene);
            None
        } else {
            Some(scene) // no such slot: the handle never sends one
        };
        for old in refused.map(Retired::Scene).into_iter().chain(state.map(|st| {
            sc.bound = None;
            Retired::State(std::mem::replace(&mut sc.state, st))
        })) {
            // The ring has room for all in flight; were it full, the value is dropped here.
            let _ = link.retired.push(old);
        }
    }
    if d.tick.params.clear != d.live.cleared {
        d.live.cleared = d.tick.params.clear;
        d.live.clear_refused = match d.safety.clear(d.tick.scheduled) {
            Ok(()) => {
                d.scene.bound = None;
                0
            }
            Err(kind) => kind.bit(),
        };
    }
}

/// Read the sensors (a device that fails keeps the last sample and latches a fault) and check
/// them: faults and ramps run on the session clock, the velocity filter on the sensor's. An
/// operator's stop, asked for since the last tick, starts here.
pub fn sense<D: HapticDevice>(_: &LoopModel, d: &mut LoopData, dev: &mut D) {
    let t = d.tick.scheduled;
    if d.run.stop.as_ref().is_some_and(|f| f.load(std::sync::atomic::Ordering::Acquire)) {
        d.safety.begin_stop(t);
    }
    if let Some(s) = dev.simulation() {
        s.press(d.tick.params.press);
    }
    d.tick.reading = match dev.read() {
        Ok(r) => r,
        Err(e) => {
            d.safety.raise(FaultKind::Device(e), t, None, 0.0);
            d.run.last_reading
        }
    };
    d.run.last_reading = d.tick.reading;
    d.run.homed = dev.homed();
    d.safety.set_homed(d.run.homed);
    d.safety.check_timing(t, d.tick.lateness);
    d.safety.check_reading(t, &d.tick.reading);
}

/// Whether force reaches the hand this tick: the client's mode is ENABLED and the presence
/// switch, where the device has one, is closed. The first tick it does again after it did not
/// starts the force afresh, as at the start (the scene engages at a small force, the external
/// force ramps in, the proxy starts where the handle is, a hold's anchor too).
pub fn gate<D: HapticDevice>(_: &LoopModel, d: &mut LoopData, _: &mut D) {
    let present = d.tick.reading.presence != Some(false);
    d.tick.forces_on = d.tick.params.mode == Mode::Enabled && present && d.run.homed;
    d.tick.silent = d.tick.params.mode == Mode::Disabled || !d.run.homed;
    if d.tick.forces_on && !d.run.forces_on && d.run.tick > 0 {
        d.safety.rearm(d.tick.scheduled);
        d.scene.bound = None;
        d.scene.hold_anchor = None;
    }
    d.run.forces_on = d.tick.forces_on;
}

/// Kinematics at the measured θ (eqs. 1-4), the estimated velocity (`velocity`), and θ̈ from
/// successive estimates, for the feed-forward.
pub fn estimate<D: HapticDevice>(m: &LoopModel, d: &mut LoopData, _: &mut D) {
    let (dev, t) = (&*m.device, &mut d.tick);
    let th = Vector3::from(t.reading.theta);
    t.dtheta = d.estimate.estimator.update(&t.reading.theta, t.reading.time);
    let cfg = Configuration::new(dev, &th);
    t.jd = Vector3::from_fn(|i, _| dev.params.legs[i].l1 * cfg.cos[i]);
    t.v_r = t.jd.component_mul(&Vector3::from(t.dtheta));
    t.x_w = dev.c_wr * cfg.wrist;
    t.v_w = dev.c_wr * t.v_r;
    t.rel = t.x_w - m.centre_w;
    d.safety.check_effect(t.scheduled, dev, &cfg, t.reading.time, &t.reading.theta);
    t.cfg = Some(cfg);
    if !t.silent {
        let ddtheta = acceleration(m, d);
        d.tick.ddtheta = ddtheta;
    }
}

/// θ̈ from successive filtered velocities, over at least one period: catch-up ticks
/// microseconds apart after a stall must not turn one count into a huge θ̈. Through the
/// acceleration low-pass where the loop has one (a difference of velocities is mostly the
/// encoder's noise); kept up every tick force may be written, so the feed-forward starts from
/// a settled value.
fn acceleration(m: &LoopModel, d: &mut LoopData) -> Vector3<f64> {
    let (e, t) = (&mut d.estimate, &d.tick);
    let ddth = match e.prev_dtheta {
        Some((p, t0)) if t.reading.time > t0 => {
            let dt = (t.reading.time - t0).max(m.period);
            let raw: [f64; 3] = std::array::from_fn(|i| (t.dtheta[i] - p[i]) / dt);
            match m.config.acceleration_cutoff_hz {
                Some(fc) => {
                    let a = 1.0 - (-std::f64::consts::TAU * fc * dt).exp();
                    for (f, r) in e.ddtheta.iter_mut().zip(raw) {
                        *f += a * (r - *f);
                    }
                }
                None => e.ddtheta = raw,
            }
            Vector3::from(e.ddtheta)
        }
        _ => Vector3::zeros(),
    };
    e.prev_dtheta = Some((t.dtheta, t.reading.time));
    ddth
}

/// The force to apply: the scene of the table the parameters name, rendered, with a hold's
/// spring, plus the external force. A scene index past the table is a command fault (zero
/// torque, latched).
pub fn command<D: HapticDevice>(m: &LoopModel, d: &mut LoopData, _: &mut D) {
    let mut f = render_scene(d);
    let (sc, t) = (&mut d.scene, &mut d.tick);
    match t.params.hold.filter(|_| t.forces_on) {
        Some(h) => {
            // The anchor starts at the handle and moves to the target at the hold's speed.
            let a = sc.hold_anchor.get_or_insert(t.x_w);
            let to = Vector3::from(h.target) - *a;
            let step = h.speed * m.period;
            let n = to.norm();
            *a += if n > step { to * (step / n) } else { to };
            sc.hold_moving = n > step;
            let spring = (*a - t.x_w) * h.stiffness - t.v_w * h.damping;
            f += spring;
        }
        None => {
            sc.hold_anchor = None;
            sc.hold_moving = false;
        }
    }
    t.force_scene_w = f.into();
    let ext = external(d);
    let t = &mut d.tick;
    if let Some(e) = ext {
        f += Vector3::from(e);
    }
    t.external_w = ext;
    t.force_cmd_w = f.into();
}

/// The external force this tick (W, N): the parameters', blended over `TAKEOVER_RAMP` from the
/// force applied until a hand-over to another commander (none: towards zero).
fn external(d: &mut LoopData) -> Option<[f64; 3]> {
    let (l, t) = (&mut d.live, &d.tick);
    if t.params.takeover != l.takeover {
        l.takeover = t.params.takeover;
        l.blend = Some((l.external_w, t.scheduled));
    }
    let to = t.params.external.map(|e| e.force);
    let out = match l.blend {
        Some((from, t0)) => {
            let s = ((t.scheduled - t0) / crate::control::TAKEOVER_RAMP).clamp(0.0, 1.0);
            if s >= 1.0 {
                l.blend = None;
            }
            let to = to.unwrap_or([0.0; 3]);
            Some(std::array::from_fn(|i| from[i] + (to[i] - from[i]) * s)).filter(|_| s < 1.0 || t.params.external.is_some())
        }
        None => to,
    };
    l.external_w = out.unwrap_or([0.0; 3]);
    out
}

/// The scene's force: the table's scene the parameters name, bound afresh when it was not
/// the last one rendered, its driven objects moved, rendered at the handle.
fn render_scene(d: &mut LoopData) -> Vector3<f64> {
    let (sc, t) = (&mut d.scene, &mut d.tick);
    let i = t.params.scene as usize;
    let Some(scene) = sc.table.get(i) else {
        sc.bound = None;
        d.safety.raise(FaultKind::InvalidCommand, t.scheduled, None, i as f64);
        return Vector3::zeros();
    };
    if sc.bound != Some(i) {
        // A scene (re)entered starts afresh: no stale proxy from an earlier visit.
        sc.state.bind(scene);
        sc.bound = Some(i);
    }
    if let Some(link) = d.live.link.as_mut() {
        // The driven objects' pose updates (one for another scene is refused there).
        while let Ok(p) = link.poses.pop() {
            sc.state.drive(scene, p.object as usize, &p.update, t.scheduled);
        }
    }
    let r = render::render(scene, &mut sc.state, t.rel, t.v_w, t.scheduled);
    let a = &mut d.account.accounts;
    if r.penetration.is_finite() && r.penetration > a.max_penetration {
        a.max_penetration = r.penetration;
    }
    t.desired = r.desired;
    t.contact = scene.waits_at_start();
    t.proxy_w = (r.proxy + (t.x_w - t.rel)).into();
    t.penetration = r.penetration;
    t.contacts = r.contacts as u32;
    r.force
}

/// Safety on the force (ramps, velocity fault, soft walls, the force limit) in R, and the
/// gravity compensation τ_g (eq. 18), held whole through an operator's stop's hold and then
/// ramped out.
pub fn limit<D: HapticDevice>(m: &LoopModel, d: &mut LoopData, _: &mut D) {
    let (dev, t, s) = (&*m.device, &mut d.tick, &mut d.safety);
    if t.silent {
        return;
    }
    let cfg = t.cfg();
    let to_r = |f: [f64; 3]| -> [f64; 3] { (dev.c_wr.transpose() * Vector3::from(f)).into() };
    // (The blend of a hand-over, `external`, keeps the sequence of the update it blends towards:
    // a blend from a force no longer sent does not feed the watchdog.)
    let seq = t.params.external.map_or(0, |e| e.seq);
    let external = t.external_w.map(|f| (to_r(f), seq));
    s.set_link_watchdog(t.params.external.and_then(|e| e.watchdog));
    // Paused, or the presence switch open: no force from the scene or outside, but the soft
    // walls and the velocity fault's damping still act, and the compensation holds the handle.
    let (scene_f, external) = if t.forces_on { (to_r(t.force_scene_w), external) } else { ([0.0; 3], None) };
    let contact = t.contact && t.forces_on;
    let (f_r, force_scale, external_scale) =
        s.limit_force(t.scheduled, scene_f, contact, external, &cfg.wrist.into(), &t.v_r.into(), &m.bounds);
    let zero = Vector3::zeros();
    let mut tau_g =
        if t.params.gravity_compensation { dynamics::inverse_dynamics_at(dev, cfg, &zero, &zero, &zero, true) } else { zero };
    let hold = s.gravity_scale(t.scheduled);
    if hold < 1.0 {
        // An operator's stop: the compensation held, then ramped out.
        tau_g *= hold;
    }
    (t.force_r, t.force_scale, t.external_scale, t.tau_g) = (f_r, force_scale, external_scale, tau_g);
}

/// τ = Jᵀ F (eq. 7) + τ_g + the feed-forward, within the motor limits. The feed-forward
/// (M θ̈ + h of the measured motion, an ice slide's drive) moves the handle, so it obeys what
/// limits the force: the ramps scale it, a velocity fault or a latched fault (scale 0) drops it, and
/// its share of the force on the hand counts against the force limit. Gravity compensation
/// only holds the mechanism up: it is kept whole, and the motor limits scale what is left.
pub fn torque<D: HapticDevice>(m: &LoopModel, d: &mut LoopData, _: &mut D) {
    let (dev, t, s) = (&*m.device, &mut d.tick, &mut d.safety);
    let zero = Vector3::zeros();
    if t.silent {
        // Nothing at all: no force, no compensation (before homing θ is not known, nor τ_g).
        let (tau, _) = s.limit_torque(t.scheduled, [0.0; 3]);
        (t.force_scale, t.external_scale, t.torque_scale, t.tau_g, t.torque) = (0.0, 0.0, 1.0, zero, tau);
        return;
    }
    let cfg = t.cfg();
    let mut ff = zero;
    if t.force_scale > 0.0 && t.forces_on {
        if t.params.feedforward {
            ff = dynamics::inverse_dynamics_at(dev, cfg, &Vector3::from(t.dtheta), &t.ddtheta, &zero, false);
        }
        if let Some(motion) = &t.desired {
            ff += render::feedforward_torque(dev, cfg, motion);
        }
        ff *= t.force_scale;
    }
    let f_r = Vector3::from(t.force_r);
    let force = t.jd.component_mul(&f_r);
    let tau_req: [f64; 3] = if ff == zero {
        (force + t.tau_g).into()
    } else {
        // The force on the hand the feed-forward adds: τ = Jᵀ F (eq. 7), J diagonal.
        let total: [f64; 3] = (f_r + ff.component_div(&t.jd)).into();
        match s.limit_total_force(total) {
            (_, 1.0) => (force + t.tau_g + ff).into(),
            (limited, _) => (t.jd.component_mul(&Vector3::from(limited)) + t.tau_g).into(),
        }
    };
    let (tau, torque_scale) = s.limit_torque_holding(t.scheduled, tau_req, t.tau_g.into());
    t.torque_scale = torque_scale;
    // A latched fault writes zero torque: the compensation is off too, so the force the motors
    // put on the hand is zero (the mechanism's weight is no longer theirs to hold).
    if s.torque_is_zeroed() {
        t.tau_g = zero;
    }
    t.torque = tau;
}

/// Write the torques; a device that refuses latches a fault and is sent zero.
pub fn actuate<D: HapticDevice>(_: &LoopModel, d: &mut LoopData, dev: &mut D) {
    if let Err(e) = dev.write(&d.tick.torque) {
        d.safety.raise(FaultKind::Device(e), d.tick.scheduled, None, 0.0);
        let _ = dev.write(&[0.0; 3]);
    }
    d.run.written_ns = monotonic_ns();
}

/// The run's figures. What reaches the hand is the torque written beyond what holds the
/// mechanism up against gravity, feed-forward included (the device pushes the hand with it);
/// each tick's power is held until the next tick begins, so the energy and the limited times
/// use the real time between tick starts.
pub fn account<D: HapticDevice>(m: &LoopModel, d: &mut LoopData, _: &mut D) {
    let (dev, t) = (&*m.device, &mut d.tick);
    let zero = Vector3::zeros();
    let tau_g = if t.params.gravity_compensation {
        t.tau_g
    } else {
        dynamics::inverse_dynamics_at(dev, t.cfg(), &zero, &zero, &zero, true)
    };
    t.force_w = dev.c_wr * (Vector3::from(t.torque) - tau_g).component_div(&t.jd);
    let (ac, s) = (&mut d.account, &d.safety);
    let a = &mut ac.accounts;
    let fnorm = t.force_w.norm();
    if fnorm.is_finite() && fnorm > a.max_force {
        a.max_force = fnorm;
    }
    for x in t.torque {
        if x.abs() > a.max_torque {
            a.max_torque = x.abs();
        }
    }
    let start = t.scheduled + t.lateness;
    let finite = if t.force_w.iter().all(|c| c.is_finite()) { t.force_w } else { zero };
    if let Some(prev) = ac.prev_start {
        let dt = (start - prev).max(0.0);
        // The work over the handle's measured motion, with the force of both ends of the step
        // (the trapezoid, ½ (F₀ + F₁)·Δx): free of the velocity estimator's lag, and of the bias
        // the held force alone gets from the encoder's count (each count crossed would add
        // K q²/2). For a spring it is the change of its energy, for a damper −B ∫ v² dt.
        let (f, x) = ac.prev_force;
        let work = 0.5 * (f + finite).dot(&(t.x_w - x));
        if work.is_finite() {
            a.energy_to_hand += work;
        }
        a.force_limited_s += if ac.prev_limited.0 { dt } else { 0.0 };
        a.torque_limited_s += if ac.prev_limited.1 { dt } else { 0.0 };
        a.thermal_limited_s += if ac.prev_limited.2 { dt } else { 0.0 };
    }
    for w in s.winding_temp() {
        // (NaN without a thermal model: the maximum stays NaN.)
        if w > a.max_winding_temp || (a.max_winding_temp.is_nan() && w.is_finite()) {
            a.max_winding_temp = w;
        }
    }
    ac.ripple.push(t.force_w.into(), t.v_w.norm());
    a.force_ripple_rms = ac.ripple.rms();
    ac.prev_force = (finite, t.x_w);
    ac.prev_start = Some(start);
    ac.prev_limited = (s.force_limited_now(), t.torque_scale < 1.0, s.thermal_limited().1);
}

/// The tick's record, and what the next tick's live state needs of this one.
pub fn record(m: &LoopModel, d: &mut LoopData) -> TickRecord {
    let (dev, t, s) = (&*m.device, &d.tick, &d.safety);
    let q = wrist::joint_angles(dev, &Vector3::from(t.reading.pots));
    let rec = TickRecord {
        tick: d.run.tick,
        scheduled: t.scheduled,
        lateness: t.lateness,
        compute: 0.0,
        time: t.reading.time,
        counts: t.reading.counts,
        halls: t.reading.halls.map_or([-1; 3], |h| h.map(i64::from)),
        theta: t.reading.theta,
        dtheta: t.dtheta,
        pos_w: t.x_w.into(),
        vel_w: t.v_w.into(),
        force_cmd_w: t.force_cmd_w,
        force_w: t.force_w.into(),
        torque: t.torque,
        pots: t.reading.pots,
        wrist_q: q.into(),
        quat: wrist::handle_quaternion(dev, &q),
        force_scale: t.force_scale,
        external_scale: t.external_scale,
        torque_scale: t.torque_scale,
        fault_bits: s.fault_bits(),
        latched_faults: s.latched_bits(),
        buttons: t.reading.buttons,
        presence: t.reading.presence.map_or(-1, i64::from),
        state: operating_state(d).code(),
        proxy_w: t.proxy_w,
        penetration: t.penetration,
        contacts: t.contacts,
        winding_temp: s.winding_temp(),
        torque_limit: s.torque_limits(),
    };
    d.live.gravity_on = t.params.gravity_compensation;
    if let Some(e) = &t.params.external {
        if d.live.applied.0 != e.seq {
            d.live.applied = (e.seq, d.run.written_ns);
        }
    }
    d.run.tick += 1;
    rec
}

/// The operating state a client sees: FAULT while the safety layer holds the device, else the
/// client's mode (ENABLED with an open presence switch stays ENABLED: the switch is an input).
fn operating_state(d: &LoopData) -> OperatingState {
    if d.safety.in_fault() {
        return OperatingState::Fault;
    }
    match d.tick.params.mode {
        Mode::Enabled => OperatingState::Enabled,
        Mode::Disabled => OperatingState::Disabled,
        Mode::Paused => OperatingState::Paused,
    }
}

/// A live session's latest state, for its clients (wait-free; nothing without a link).
pub fn show(d: &mut LoopData, rec: &TickRecord) {
    let l = &mut d.live;
    let (n, worst) = l.late_window;
    let worst = if rec.lateness > worst { rec.lateness } else { worst };
    l.late_window = if n + 1 >= LATE_WINDOW {
        l.late_peak = worst;
        (0, 0.0)
    } else {
        (n + 1, worst)
    };
    let Some(link) = l.link.as_mut() else { return };
    if let Some(tap) = link.telemetry.as_mut() {
        if tap.push(*rec).is_err() {
            link.telemetry_dropped += 1;
        }
    }
    link.latest.write(LiveState {
        rec: *rec,
        written_ns: d.run.written_ns,
        external_seq: l.applied.0,
        external_applied_ns: l.applied.1,
        cleared: l.cleared,
        clear_refused: l.clear_refused,
        scene: d.scene.bound.map_or(u16::MAX, |b| b as u16),
        gravity_compensation: rec.state != 0 && l.gravity_on,
        hold_anchor: d.scene.hold_anchor.map(Into::into),
        hold_moving: d.scene.hold_moving,
        homed: d.run.homed,
        late_peak: l.late_peak,
    });
}
