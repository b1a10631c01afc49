//! The measured Z-width (Colgate and Brown 1994: the range of impedances a device renders
//! stably): one trial is a stepped session on the twin, with its friction, encoder and
//! potentiometer quantisation, the session's velocity estimator, the hand's impedance and the
//! safety layer as configured, against a virtual wall of stiffness K and damping B at a servo
//! rate. The hand presses the handle into the wall, holds it there, and lets it come back out.
//!
//! A trial is stable when all of these hold (the criterion `docs/RUNTIME.md` states):
//! - **no sustained oscillation**: while the press is held, and again after the release, the
//!   handle's true speed (RMS, from the twin's state: a buzz within an encoder count, which the
//!   loop cannot see, is an oscillation the hand feels) over the window's last 0.1 s is below
//!   `OSCILLATION` (1 mm/s), or has fallen from its first 0.1 s at least at half the rate the
//!   hand's damping alone would take it down: the press and the release set the hand ringing on
//!   the wall, and with the arm's damping c on its mass m the ringing decays as e^{−σt},
//!   σ = c/2m (8 /s for the default arm), whatever the wall's stiffness; a wall that leaks
//!   energy slows that (Colgate's negative damping K T/2) until it rings on. So the late RMS
//!   must be below the early one times e^{−σ Δt / 2}, Δt the time between the windows;
//! - **bounded energy**: over the impact, the press and the release, the energy the device gave
//!   the hand, ∫ F·v dt with the handle's true motion (the twin's state), is at most `ENERGY`
//!   (+0.5 mJ): a passive wall returns at most what it was given;
//! - no fault is raised (a runaway trips the velocity limit).
//!
//! `bisect` finds, for one B and rate, the largest stable K on a log scale; the sweep over B
//! and the rates, run on every core, and its cache are the Python package's (`rcube zwidth`).

use std::sync::Arc;

use rcube_model::{kinematics, Device, Vector3};

use crate::config::{BackendConfig, SessionConfig};
use crate::error::RuntimeError;
use crate::session::stepper::Stepper;
use rcube_hal::Backend;
use rcube_render::{Object, Scene};
use rcube_twin::{HandScript, Motion, TwinBackend, TwinConfig};

/// The wall: a horizontal plane this far below the workspace centre (m), facing up.
pub const WALL_BELOW: f64 = 0.003;
/// The hand's press: down by `PRESS_DEPTH` (m) over `MOVE` (s), held for `HOLD` (s), back up
/// over `MOVE`; then `SETTLE` (s) with the handle out of the wall.
pub const PRESS_DEPTH: f64 = 0.010;
pub const MOVE: f64 = 0.2;
pub const HOLD: f64 = 0.5;
pub const SETTLE: f64 = 0.3;
/// The criterion's bounds: the speed's RMS (m/s) below which the handle is still, the share of
/// its early RMS the late RMS must fall below otherwise, and the energy given to the hand (J).
pub const OSCILLATION: f64 = 0.001;
/// The share of the hand's own decay rate σ = c/2m the ringing must keep.
pub const DECAY: f64 = 0.5;
pub const ENERGY: f64 = 0.5e-3;
/// The length of each window the speed is taken over (s).
const WINDOW: f64 = 0.1;
/// The stiffness range bisected (N/m) and the ratio it stops at.
pub const K_RANGE: (f64, f64) = (20.0, 200_000.0);
pub const K_RATIO: f64 = 1.05;

/// One trial's figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trial {
    pub rate_hz: f64,
    pub stiffness: f64,
    pub damping: f64,
    /// The speed's RMS over the first and the last 0.1 s of the held press, and of the time after
    /// the release (m/s).
    pub hold_speed: [f64; 2],
    pub release_speed: [f64; 2],
    /// ∫ F·v dt over the trial with the true motion (J), and the deepest penetration (m).
    pub energy_to_hand: f64,
    pub max_penetration: f64,
    /// Whether the safety layer's force or torque limit acted, and a fault was raised.
    pub saturated: bool,
    pub faulted: bool,
    pub stable: bool,
}

/// The wall scene.
pub fn wall(stiffness: f64, damping: f64) -> Result<Scene, RuntimeError> {
    let mut o = Object::plane(Vector3::new(0.0, 0.0, -WALL_BELOW), Vector3::z(), stiffness)?;
    o.damping = damping;
    Ok(Scene::new("zwidth wall", "the Z-width's wall", vec![o], Vec::new())?)
}

/// The trial at `rate_hz`, K (N/m), B (N·s/m), on `base` (its servo's estimator, its safety,
/// its twin's friction and arm; its scene, hand, duration and rate are the trial's).
pub fn trial(dev: &Arc<Device>, base: &SessionConfig, rate_hz: f64, stiffness: f64, damping: f64) -> Result<Trial, RuntimeError> {
    let mut cfg = base.clone();
    cfg.servo.rate_hz = rate_hz;
    cfg.realtime = None;
    cfg.record = None;
    cfg.schedule.clear();
    cfg.keep_telemetry = false;
    let duration = 2.0 * MOVE + HOLD + SETTLE;
    cfg.duration = duration;
    // Measured on the twin: a base on another backend gives it the twin's defaults.
    let mut twin = if base.backend.name == TwinBackend.name() {
        TwinBackend::config(&base.backend.settings)?
    } else {
        TwinConfig::default()
    };
    twin.hand = HandScript {
        motion: Motion::Push { depth: PRESS_DEPTH, move_time: MOVE, hold_time: HOLD },
        ..HandScript::parse("free").expect("free is a hand script")
    };
    let arm = twin.arm;
    cfg.backend = BackendConfig::twin(twin);
    let mut s = Stepper::with_scene(dev.clone(), &cfg, wall(stiffness, damping)?)?;
    let ticks = (duration * rate_hz).round() as u64;
    // The windows' starts: the held press's first and last 0.1 s, the release's (s).
    let released = 2.0 * MOVE + HOLD;
    let starts = [MOVE, MOVE + HOLD - WINDOW, released, duration - WINDOW];
    let mut sq = [0.0; 4];
    let mut n = [0u64; 4];
    let mut faulted = false;
    // The true work: each tick's applied force over the handle's true motion until the next.
    let mut energy = 0.0;
    let mut held: Option<(Vector3<f64>, Vector3<f64>)> = None;
    for _ in 0..ticks {
        let t = s.time();
        let r = s.step(1);
        let (theta, dtheta) = s.servo().device.simulation_ref().and_then(|d| d.true_joints()).expect("the twin's joints");
        let th = Vector3::from(theta);
        let v = kinematics::cartesian_velocity(dev, &th, &Vector3::from(dtheta));
        let x = dev.c_wr * kinematics::forward(dev, &th);
        if let Some((f, x0)) = held {
            energy += f.dot(&(x - x0));
        }
        let f = Vector3::from(r.force_w);
        held = Some((if f.iter().all(|c| c.is_finite()) { f } else { Vector3::zeros() }, x));
        let v2 = v.norm_squared();
        for w in 0..4 {
            if t >= starts[w] && t < starts[w] + WINDOW {
                sq[w] += v2;
                n[w] += 1;
            }
        }
        faulted |= r.latched_faults != 0;
    }
    let servo = s.servo();
    let a = servo.accounts();
    let (torque_scaled, force_limited) = servo.safety().saturation_counts();
    let rms = |w: usize| if n[w] > 0 { (sq[w] / n[w] as f64).sqrt() } else { 0.0 };
    let (hold_speed, release_speed) = ([rms(0), rms(1)], [rms(2), rms(3)]);
    let sigma = arm.damping / (2.0 * arm.mass.max(1e-6));
    let dies_away = |[early, late]: [f64; 2], gap: f64| {
        late.is_finite() && (late < OSCILLATION || late < early * (-DECAY * sigma * gap).exp())
    };
    let stable = dies_away(hold_speed, starts[1] - starts[0])
        && dies_away(release_speed, starts[3] - starts[2])
        && energy <= ENERGY
        && !faulted;
    Ok(Trial {
        rate_hz,
        stiffness,
        damping,
        hold_speed,
        release_speed,
        energy_to_hand: energy,
        max_penetration: a.max_penetration,
        saturated: torque_scaled > 0 || force_limited > 0,
        faulted,
        stable,
    })
}

/// The largest stable K for B and the rate, bisected on a log scale over `K_RANGE` to within
/// `K_RATIO`: (the bound, every trial run). The bound is `K_RANGE.1` when even that is stable,
/// 0 when even `K_RANGE.0` is not. Stability is taken to fall once with K (checked at both ends).
pub fn bisect(
    dev: &Arc<Device>,
    base: &SessionConfig,
    rate_hz: f64,
    damping: f64,
    mut on_trial: impl FnMut(&Trial),
) -> Result<(f64, Vec<Trial>), RuntimeError> {
    let mut trials = Vec::new();
    let mut run = |k: f64, trials: &mut Vec<Trial>| -> Result<bool, RuntimeError> {
        let t = trial(dev, base, rate_hz, k, damping)?;
        on_trial(&t);
        trials.push(t);
        Ok(t.stable)
    };
    let (mut lo, mut hi) = K_RANGE;
    if !run(lo, &mut trials)? {
        return Ok((0.0, trials));
    }
    if run(hi, &mut trials)? {
        return Ok((hi, trials));
    }
    while hi / lo > K_RATIO {
        let mid = (lo * hi).sqrt();
        if run(mid, &mut trials)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok((lo, trials))
}
