//! The self-test (`rcube selftest`): with the handle left free, small and safe torque pulses
//! and still readings check what a lab wires by hand.
//! - Each potentiometer reads inside its range, away from its rails (a disconnected wiper
//!   reads a rail), with noise of a few ADC steps at most.
//! - Homing, where the encoders' zero is not known, with its own checks (each crank against
//!   its command, the stops' span, every hall transition against the encoder).
//! - Each motor, in turn, under gravity compensation: a pulse of +τ_p for T, −τ_p for 2T,
//!   +τ_p for T (no net impulse, so the crank ends near where it began) must move its own
//!   encoder the way it pushes: gravity adds the same to both halves of Δθ̇₁ − Δθ̇₂/2, which is
//!   2 τ_p T / M_ii. Every reading meanwhile must agree with the halls' state.
//! - Gravity compensation holds the handle still for half a second.
//!
//! The first failure ends it: zero torque, the device disabled, and a message that names the
//! motor or sensor.

use rcube_model::{dynamics, Configuration, Device, Vector3};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use super::homing::{home, HomingConfig};
use super::{At, Procedure, StartupFault};
use rcube_hal::HapticDevice;
use rcube_model::sensors::hall_offset;

/// The self-test's settings: the pulses stay small and short (a person may be next to it).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SelftestConfig {
    /// The self-test loop's rate (Hz).
    #[schemars(range(min = 100.0, max = 10_000.0), extend("unit" = "Hz"))]
    pub rate_hz: f64,
    /// The pulse's torque (N·m) and its unit length T (s).
    #[schemars(range(max = 0.5), extend("exclusiveMinimum" = 0, "unit" = "N·m"))]
    pub pulse_torque: f64,
    #[schemars(range(max = 0.1), extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub pulse_time: f64,
    /// Damping on every crank between and during pulses (N·m·s/rad).
    #[schemars(range(min = 0.0, max = 0.1), extend("unit" = "N·m·s/rad"))]
    pub damping: f64,
    /// A potentiometer within this many ADC steps of a rail is dead; noisier than this many
    /// steps (RMS of successive differences) is noisy.
    #[schemars(range(max = 1000.0), extend("exclusiveMinimum" = 0, "unit" = "ADC steps"))]
    pub rail_steps: f64,
    #[schemars(range(max = 1000.0), extend("exclusiveMinimum" = 0, "unit" = "ADC steps"))]
    pub noise_steps: f64,
    /// How far the handle may drift in the gravity hold (m) over `hold_time` (s).
    #[schemars(range(max = 0.05), extend("exclusiveMinimum" = 0, "unit" = "m"))]
    pub max_drift: f64,
    #[schemars(range(max = 10.0), extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub hold_time: f64,
    /// Homing, where the encoders' zero is not known.
    pub homing: HomingConfig,
}

impl Default for SelftestConfig {
    fn default() -> Self {
        SelftestConfig {
            rate_hz: 1000.0,
            pulse_torque: 0.05,
            pulse_time: 0.02,
            damping: 0.005,
            rail_steps: 2.0,
            noise_steps: 4.0,
            max_drift: 0.002,
            hold_time: 0.5,
            homing: HomingConfig::default(),
        }
    }
}

impl SelftestConfig {
    /// Every setting in range (its schema, and homing's own rule); keys relative to the
    /// self-test's settings (`pulse_torque`, `homing.speed`).
    pub fn check(&self) -> Result<(), rcube_model::SettingError> {
        crate::schema::check(self)?;
        self.homing.check().map_err(|e| e.at("homing"))
    }
}

/// One check: what it looked at, the motor or sensor (1..3), whether it passed, what it
/// measured, in a sentence.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    pub name: &'static str,
    pub unit: Option<usize>,
    pub passed: bool,
    pub value: f64,
    pub message: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SelftestReport {
    pub checks: Vec<Check>,
    /// The homing it ran, if the encoders' zero was not known.
    pub homing: Option<Value>,
    pub duration: f64,
}

impl SelftestReport {
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }

    pub fn to_json(&self) -> Value {
        json!({
            "passed": self.passed(),
            "checks": self.checks.iter().map(|c| json!({
                "name": c.name, "unit": c.unit, "passed": c.passed, "value": c.value, "message": c.message,
            })).collect::<Vec<_>>(),
            "homing": self.homing,
            "duration_s": self.duration,
        })
    }
}

fn pass(name: &'static str, unit: Option<usize>, value: f64, message: String) -> Check {
    Check { name, unit, passed: true, value, message }
}

fn fail(f: StartupFault) -> Check {
    Check { name: f.kind, unit: f.motor, passed: false, value: f64::NAN, message: f.message }
}

/// Run the self-test on `device`. A failed check is in the report (not an error): the device
/// is then left disabled, and the checks after it are not run.
pub fn selftest<D: HapticDevice>(device: &mut D, dev: &Device, at: &At, cfg: &SelftestConfig) -> SelftestReport {
    let t0 = at.clock.now();
    let mut checks = Vec::new();
    let mut homing = None;
    let out = cfg
        .check()
        .map_err(|e| StartupFault::new("setting", None, e.at("selftest").to_string()))
        .and_then(|_| run(device, dev, at, cfg, &mut checks, &mut homing));
    if let Err(f) = out {
        checks.push(fail(f));
    }
    rcube_hal::zero_and_disable(device);
    SelftestReport { checks, homing, duration: at.clock.now() - t0 }
}

fn run<D: HapticDevice>(
    device: &mut D,
    dev: &Device,
    at: &At,
    cfg: &SelftestConfig,
    checks: &mut Vec<Check>,
    homing: &mut Option<Value>,
) -> Result<(), StartupFault> {
    check_potentiometers(device, dev, at, cfg, checks)?;
    if !device.homed() {
        let r = home(device, dev, at, &cfg.homing)?;
        checks.push(pass(
            "homing",
            None,
            r.duration,
            format!(
                "homed at the {} in {:.2} s, {} hall transitions within {:.2} states",
                r.method, r.duration, r.hall_transitions, r.hall_worst
            ),
        ));
        *homing = Some(r.to_json());
    }
    let q = dev.encoder_quantum;
    let halls = dev
        .params
        .halls
        .as_ref()
        .map(|h| (h.sector(), crate::safety::SafetyConfig::for_device(dev).hall_tolerance + q / h.sector()));
    let mut p = Procedure::start(device, dev, at, cfg.rate_hz, cfg.homing.max_speed)?;
    check_halls(&p, halls)?;
    // From wherever the cranks came to rest with the amplifiers off, to the centre.
    super::to_centre(&mut p, Some(dev), cfg.homing.speed, cfg.homing.torque)?;
    settle(&mut p, dev, cfg, 0.1)?;
    for m in 0..3 {
        checks.push(check_motor(&mut p, dev, cfg, halls, m)?);
    }
    checks.push(check_gravity_hold(&mut p, dev, cfg)?);
    Ok(())
}

/// Step 1, the potentiometers, with the amplifiers off (nothing is known yet of how the motors
/// are wired): each inside its travel, away from the rails, and quiet.
fn check_potentiometers<D: HapticDevice>(
    device: &mut D,
    dev: &Device,
    at: &At,
    cfg: &SelftestConfig,
    checks: &mut Vec<Check>,
) -> Result<(), StartupFault> {
    let mut p = Procedure::listen(device, dev, at, cfg.rate_hz)?;
    let n = (0.2 * cfg.rate_hz) as usize;
    let mut samples = Vec::with_capacity(n);
    for _ in 0..n {
        p.step([0.0; 3])?;
        samples.push(p.reading.pots);
    }
    // Unpowered, a free handle sinks to its stops: what follows starts from rest.
    let mut still = 0.0;
    while still < 0.2 && p.time < 5.0 {
        p.step([0.0; 3])?;
        still = if p.velocity.iter().all(|v| v.abs() < 0.05) { still + p.period() } else { 0.0 };
    }
    for j in 0..3 {
        checks.push(check_potentiometer(dev, cfg, &samples, j)?);
    }
    Ok(())
}

/// Potentiometer `j` over its samples: inside its 340° travel less `rail_steps`, with at most
/// `noise_steps` of noise (RMS of sample-to-sample steps, over √2).
fn check_potentiometer(dev: &Device, cfg: &SelftestConfig, samples: &[[f64; 3]], j: usize) -> Result<Check, StartupFault> {
    let step = rcube_model::sensors::pot_step(dev);
    let (lo, hi) = rcube_model::sensors::pot_rails(dev, j);
    let (min, max) = samples.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| (a.min(s[j]), b.max(s[j])));
    let margin = cfg.rail_steps * step;
    if min <= lo + margin || max >= hi - margin {
        let rail = if min <= lo + margin { lo } else { hi };
        return Err(StartupFault::new(
            "potentiometer",
            Some(j),
            format!(
                "potentiometer {} (wrist joint q{}) reads {:.4} at the rail of its range {lo:.3}..{hi:.3} ({rail:.3}): dead, or its wiper is disconnected",
                j + 1,
                j + 4,
                if rail == lo { min } else { max }
            ),
        ));
    }
    let d: Vec<f64> = samples.windows(2).map(|s| s[1][j] - s[0][j]).collect();
    let noise = (d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64 / 2.0).sqrt() / step;
    if noise > cfg.noise_steps {
        return Err(StartupFault::new(
            "potentiometer",
            Some(j),
            format!(
                "potentiometer {} (wrist joint q{}) is noisy: {noise:.1} ADC steps RMS, more than {}",
                j + 1,
                j + 4,
                cfg.noise_steps
            ),
        ));
    }
    Ok(pass(
        "potentiometer",
        Some(j + 1),
        noise,
        format!("potentiometer {}: {min:.3}..{max:.3} inside {lo:.3}..{hi:.3}, noise {noise:.2} steps", j + 1),
    ))
}

/// τ_g at θ (eq. 18).
fn gravity(dev: &Device, th: &[f64; 3]) -> [f64; 3] {
    let zero = Vector3::zeros();
    let c = Configuration::new(dev, &Vector3::from(*th));
    dynamics::inverse_dynamics_at(dev, &c, &zero, &zero, &zero, true).into()
}

/// Every encoder inside the state its motor's halls report (`halls`: the sector width and the
/// tolerance, in states), where the device has halls.
fn check_halls<D: HapticDevice>(p: &Procedure<D>, halls: Option<(f64, f64)>) -> Result<(), StartupFault> {
    let (Some((sector, tol)), Some(h)) = (halls, p.reading.halls) else { return Ok(()) };
    for (i, (&theta, &hall)) in p.reading.theta.iter().zip(&h).enumerate() {
        let d = hall_offset(sector, theta, hall);
        if d > tol {
            return Err(StartupFault::new(
                "halls",
                Some(i),
                format!(
                    "encoder {} reads θ = {:.2}°, {d:.2} hall states outside the state its motor's halls report ({}): the encoder counts against the halls (A and B swapped), or is not this motor's",
                    i + 1,
                    theta.to_degrees(),
                    hall
                ),
            ));
        }
    }
    Ok(())
}

/// `secs` under gravity compensation with damping: the cranks come to rest.
fn settle<D: HapticDevice>(p: &mut Procedure<D>, dev: &Device, cfg: &SelftestConfig, secs: f64) -> Result<(), StartupFault> {
    let n = (secs / p.period()).round() as usize;
    for _ in 0..n {
        let g = gravity(dev, &p.reading.theta);
        let tau: [f64; 3] = std::array::from_fn(|i| g[i] - cfg.damping * p.velocity[i]);
        step_compensated(p, tau)?;
    }
    Ok(())
}

/// Step 3, motor `m` against its encoder and halls, under gravity compensation: a pulse with
/// no net impulse (+T, −2T, +T) must move its crank the way it pushes, by 30-300 % of the
/// model's 2 τ T / M_mm (gravity's share, the same per unit time in both halves, cancels).
fn check_motor<D: HapticDevice>(
    p: &mut Procedure<D>,
    dev: &Device,
    cfg: &SelftestConfig,
    halls: Option<(f64, f64)>,
    m: usize,
) -> Result<Check, StartupFault> {
    let k = (cfg.pulse_time / p.period()).round().max(1.0) as usize;
    let mut dv = [0.0; 3];
    for (phase, (sign, len)) in [(1.0, k), (-1.0, 2 * k), (1.0, k)].into_iter().enumerate() {
        let v0 = p.velocity[m];
        for _ in 0..len {
            let g = gravity(dev, &p.reading.theta);
            let tau: [f64; 3] = std::array::from_fn(|i| {
                let pulse = if i == m { sign * cfg.pulse_torque } else { 0.0 };
                g[i] + pulse - if i == m { 0.0 } else { cfg.damping * p.velocity[i] }
            });
            step_compensated(p, tau)?;
            check_halls(p, halls)?;
        }
        if phase < 2 {
            dv[phase] = p.velocity[m] - v0;
        }
    }
    settle(p, dev, cfg, 0.15)?;
    let response = dv[0] - dv[1] / 2.0;
    let c = Configuration::new(dev, &Vector3::from(p.reading.theta));
    let mii = dynamics::mass_matrix_at(dev, &c)[(m, m)];
    let expected = 2.0 * cfg.pulse_torque * k as f64 * p.period() / mii;
    let ratio = response / expected;
    if ratio < 0.0 {
        return Err(StartupFault::new(
            "against_command",
            Some(m),
            format!(
                "motor {}: a push of +{} N·m moved encoder {} the other way ({:+.3} rad/s of the {:+.3} expected): the motor's phases or the encoder's channels are reversed",
                m + 1,
                cfg.pulse_torque,
                m + 1,
                response,
                expected
            ),
        ));
    }
    if !(0.3..=3.0).contains(&ratio) {
        return Err(StartupFault::new(
            "no_motion",
            Some(m),
            format!(
                "motor {}: a pulse of {} N·m moved its crank {:.0} % of what the model's inertia gives: no current, a loose coupling, or a wrong torque constant",
                m + 1,
                cfg.pulse_torque,
                ratio * 100.0
            ),
        ));
    }
    Ok(pass(
        "motor_direction",
        Some(m + 1),
        ratio,
        format!(
            "motor {} moves encoder {} as commanded ({:.0} % of the model's response), halls agree",
            m + 1,
            m + 1,
            ratio * 100.0
        ),
    ))
}

/// Step 4, gravity compensation alone holds the handle within `max_drift` for `hold_time`.
fn check_gravity_hold<D: HapticDevice>(p: &mut Procedure<D>, dev: &Device, cfg: &SelftestConfig) -> Result<Check, StartupFault> {
    let start = kinematic_point(dev, &p.reading.theta);
    let n = (cfg.hold_time / p.period()).round() as usize;
    let mut worst: f64 = 0.0;
    for _ in 0..n {
        let g = gravity(dev, &p.reading.theta);
        step_compensated(p, g)?;
        worst = worst.max((kinematic_point(dev, &p.reading.theta) - start).norm());
    }
    if worst > cfg.max_drift {
        return Err(StartupFault::new(
            "drift",
            None,
            format!(
                "under gravity compensation alone the handle drifts {:.1} mm in {} s (at most {:.1} mm): the model's masses or a motor's torque constant are off",
                worst * 1e3,
                cfg.hold_time,
                cfg.max_drift * 1e3
            ),
        ));
    }
    Ok(pass(
        "gravity_hold",
        None,
        worst,
        format!("gravity compensation holds the handle within {:.2} mm for {} s", worst * 1e3, cfg.hold_time),
    ))
}

/// A step under gravity compensation: a crank that runs past the speed limit then does not
/// obey its motor (the compensation pushes it the wrong way, or not at all).
fn step_compensated<D: HapticDevice>(p: &mut Procedure<D>, tau: [f64; 3]) -> Result<(), StartupFault> {
    p.step(tau).map_err(|f| match f.motor {
        Some(m) if f.kind == "speed" => StartupFault::new(
            "against_command",
            Some(m - 1),
            format!(
                "motor {m}: under gravity compensation its crank runs away ({:+.2} rad/s): motor {m} turns against its command (its phases are reversed), its encoder counts backwards, or it gives no torque; device disabled",
                p.velocity[m - 1]
            ),
        ),
        _ => f,
    })
}

fn kinematic_point(dev: &Device, theta: &[f64; 3]) -> Vector3<f64> {
    rcube_model::kinematics::forward(dev, &Vector3::from(*theta))
}
