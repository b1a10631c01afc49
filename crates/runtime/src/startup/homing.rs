//! Homing: where each crank's θ = 0 is on its incremental encoder. Each crank is driven at a
//! low speed and torque against its joint stop on either side (the stops are at ±θ_iT/2,
//! MODEL.md), the stall detected, and the zero put midway between the two stops' counts; or,
//! where the device file declares an index pulse (`[encoders] index_deg`), the crank is driven
//! until its index fires, whose count is then at the index's angle. The result is checked:
//! the two stops must lie the joint range apart, every hall transition seen on the way must
//! fall where the halls' states begin, and the handle's potentiometers must read inside their
//! range. The cranks then go back to the centre. A crank that moves against its command (a
//! motor wired reversed, or an encoder counting backwards: the halls tell which) stops it.

use rcube_model::Device;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use super::{At, Procedure, StartupFault};
use crate::error::shown;
use rcube_hal::HapticDevice;
use rcube_model::sensors::{hall_offset, hall_state};

/// Homing's settings (each positive; the ranges are in the schema).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct HomingConfig {
    /// The homing loop's rate (Hz).
    #[schemars(range(min = 100.0, max = 10_000.0), extend("unit" = "Hz"))]
    pub rate_hz: f64,
    /// The cranks' speed towards the stops (rad/s), below `max_speed`.
    #[schemars(range(max = 10.0), extend("exclusiveMinimum" = 0, "unit" = "rad/s"))]
    pub speed: f64,
    /// The torque they may use (N·m): homing drives at low torque.
    #[schemars(range(max = 1.0), extend("exclusiveMinimum" = 0, "unit" = "N·m"))]
    pub torque: f64,
    /// A crank below `stall_speed` (rad/s) for `stall_time` (s) at full torque is at its stop.
    #[schemars(range(max = 0.5), extend("exclusiveMinimum" = 0, "unit" = "rad/s"))]
    pub stall_speed: f64,
    #[schemars(range(max = 1.0), extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub stall_time: f64,
    /// The longest a phase may take (s).
    #[schemars(range(max = 30.0), extend("exclusiveMinimum" = 0, "unit" = "s"))]
    pub timeout: f64,
    /// How far the span between the stops may be from the joint range (rad): at most 5°, or a
    /// crank stopped short of its stop (an obstacle, a hand) would pass for one there.
    #[schemars(range(max = 0.08726646259971647), extend("exclusiveMinimum" = 0, "unit" = "rad"))]
    pub span_tolerance: f64,
    /// Any joint faster than this stops the homing (rad/s): at most 10 (0.65 m/s at the
    /// prototype's handle).
    #[schemars(range(max = 10.0), extend("exclusiveMinimum" = 0, "unit" = "rad/s"))]
    pub max_speed: f64,
}

impl Default for HomingConfig {
    fn default() -> Self {
        HomingConfig {
            rate_hz: 1000.0,
            speed: 2.0,
            torque: 0.5,
            stall_speed: 0.05,
            stall_time: 0.1,
            timeout: 4.0,
            span_tolerance: 1f64.to_radians(),
            max_speed: 5.0,
        }
    }
}

impl HomingConfig {
    /// Every setting in range (its schema), and the speed below `max_speed`; keys relative
    /// to the homing settings (`speed`).
    pub fn check(&self) -> Result<(), rcube_model::SettingError> {
        crate::schema::check(self)?;
        if self.speed >= self.max_speed {
            return Err(rcube_model::SettingError::new(
                "speed",
                shown(self.speed),
                format!("below max_speed, {} rad/s", shown(self.max_speed)),
            ));
        }
        Ok(())
    }
}

/// What homing found.
#[derive(Clone, Debug, PartialEq)]
pub struct HomingReport {
    /// `stops` or `index`.
    pub method: &'static str,
    /// The raw counts at θ = 0.
    pub zero: [i64; 3],
    /// Per crank, the raw counts at its − and + stops (with `stops`).
    pub stops: Option<[[i64; 2]; 3]>,
    /// The angle between the stops (rad), and the joint range expected (rad).
    pub span: Option<[f64; 3]>,
    pub expected_span: [f64; 3],
    /// Hall transitions checked and the largest offset from a state's edge (states).
    pub hall_transitions: usize,
    pub hall_worst: f64,
    /// How long it took (s).
    pub duration: f64,
}

impl HomingReport {
    pub fn to_json(&self) -> Value {
        json!({
            "method": self.method,
            "zero_counts": self.zero,
            "stop_counts": self.stops,
            "span_deg": self.span.map(|s| s.map(f64::to_degrees)),
            "expected_span_deg": self.expected_span.map(f64::to_degrees),
            "hall_transitions": self.hall_transitions,
            "hall_worst_states": self.hall_worst,
            "duration_s": self.duration,
        })
    }
}

/// The torque limit's rise at the start of each phase (s).
const SOFT_START: f64 = 0.5;

/// Each crank's velocity loop towards its target speed, torque-limited, with the direction
/// check and the stall detector.
struct Drive {
    /// When the phase began (s): the torque limit rises over its first `SOFT_START` seconds,
    /// so that a crank wired to run away does so slowly, past a few hall states.
    began: f64,
    integral: [f64; 3],
    slow_since: [Option<f64>; 3],
    against_since: [Option<f64>; 3],
    /// The hall steps counted when the crank began to move against its command.
    against_start: [i64; 3],
    /// Net hall steps seen per crank (forward +1, back −1) and the last state.
    hall_steps: [i64; 3],
    last_hall: Option<[u8; 3]>,
}

impl Drive {
    fn new() -> Drive {
        Drive {
            began: 0.0,
            integral: [0.0; 3],
            slow_since: [None; 3],
            against_since: [None; 3],
            against_start: [0; 3],
            hall_steps: [0; 3],
            last_hall: None,
        }
    }

    /// The torque towards `v_ref` (rad/s) per crank, within ±`limit` (N·m), and which cranks
    /// are stalled (slow at full torque for `stall_time`). A crank that moves fast against its
    /// command is a wiring fault: the halls, where there are any, say whether the motor or the
    /// encoder is reversed.
    fn torque<D: HapticDevice>(
        &mut self,
        p: &Procedure<D>,
        v_ref: [f64; 3],
        cfg: &HomingConfig,
    ) -> Result<([f64; 3], [bool; 3]), StartupFault> {
        let (kp, ki) = (0.05, 2.0);
        let dt = p.period();
        let limit = cfg.torque * (0.2 + 0.8 * ((p.time - self.began) / SOFT_START)).min(1.0);
        let mut tau = [0.0; 3];
        let mut stalled = [false; 3];
        if let (Some(last), Some(now)) = (self.last_hall, p.reading.halls) {
            for i in 0..3 {
                let d = (now[i] as i64 - last[i] as i64).rem_euclid(6);
                self.hall_steps[i] += match d {
                    1 => 1,
                    5 => -1,
                    _ => 0,
                };
            }
        }
        self.last_hall = p.reading.halls;
        for i in 0..3 {
            let v = p.velocity[i];
            let e = v_ref[i] - v;
            self.integral[i] = (self.integral[i] + ki * e * dt).clamp(-limit, limit);
            tau[i] = (kp * e + self.integral[i]).clamp(-limit, limit);
            // Against the command at the full torque homing allows, which is more than gravity
            // and friction (so not the crank sagging while its loop takes hold).
            let full = tau[i] * v_ref[i] > 0.0 && tau[i].abs() >= 0.95 * cfg.torque;
            let against = full && v * v_ref[i] < 0.0 && v.abs() > 0.3;
            if against && self.against_since[i].is_none() {
                self.against_start[i] = self.hall_steps[i];
            }
            let since = if against { *self.against_since[i].get_or_insert(p.time) } else { p.time };
            self.against_since[i] = against.then_some(since);
            if against && p.time - since > 0.05 {
                return Err(against_fault(i, v, v_ref[i], self.hall_steps[i] - self.against_start[i], p.reading.halls.is_some()));
            }
            let slow = v.abs() < cfg.stall_speed && tau[i].abs() > 0.9 * cfg.torque;
            let since = if slow { *self.slow_since[i].get_or_insert(p.time) } else { p.time };
            self.slow_since[i] = slow.then_some(since);
            stalled[i] = slow && p.time - since >= cfg.stall_time;
        }
        Ok((tau, stalled))
    }

    fn reset(&mut self, now: f64) {
        self.began = now;
        self.integral = [0.0; 3];
        self.slow_since = [None; 3];
        self.against_since = [None; 3];
        self.hall_steps = [0; 3];
        self.against_start = [0; 3];
    }
}

fn against_fault(i: usize, v: f64, v_ref: f64, hall_steps: i64, halls: bool) -> StartupFault {
    let m = i + 1;
    let moved = format!("crank {m} turns at {v:+.2} rad/s by its encoder when driven at {v_ref:+.2} rad/s");
    if !halls || hall_steps == 0 {
        let why = if halls { "its halls saw no step to tell which" } else { "no halls to tell which" };
        return StartupFault::new(
            "against_command",
            Some(i),
            format!("{moved}: motor {m} or its encoder is wired reversed ({why}); homing stopped, device disabled"),
        );
    }
    // The halls see the rotor itself: they agree with the encoder if the motor is reversed.
    if (hall_steps > 0) == (v > 0.0) && hall_steps != 0 {
        StartupFault::new(
            "against_command",
            Some(i),
            format!("{moved}, and its halls agree: motor {m} turns against its command (its phases are reversed, or it gives no torque); homing stopped, device disabled"),
        )
    } else {
        StartupFault::new(
            "encoder_backwards",
            Some(i),
            format!("{moved}, while its halls step the other way ({hall_steps:+}): encoder {m} counts backwards (its A and B channels are swapped); homing stopped, device disabled"),
        )
    }
}

/// A crank flung past the speed limit against its command, at the low torque homing uses, is
/// not something gravity does (the velocity loop holds it against that within tens of
/// milliseconds): it is a wiring fault, or a motor that gives no torque.
fn step<D: HapticDevice>(p: &mut Procedure<D>, drive: &Drive, tau: [f64; 3], v_ref: [f64; 3]) -> Result<(), StartupFault> {
    p.step(tau).map_err(|f| match f.motor.map(|m| m - 1) {
        Some(i) if f.kind == "speed" && p.velocity[i] * v_ref[i] < 0.0 => {
            let steps = drive.hall_steps[i] - if drive.against_since[i].is_some() { drive.against_start[i] } else { 0 };
            against_fault(i, p.velocity[i], v_ref[i], steps, p.reading.halls.is_some())
        }
        _ => f,
    })
}

/// Mean of the raw counts over a window, per crank (the stall's last samples).
struct CountWindow {
    sum: [i64; 3],
    n: i64,
}

/// Find the encoders' zero and set it on the device (`HapticDevice::set_zero`), then bring
/// the cranks to the centre. The device is left at zero torque, disabled.
pub fn home<D: HapticDevice>(device: &mut D, dev: &Device, at: &At, cfg: &HomingConfig) -> Result<HomingReport, StartupFault> {
    cfg.check().map_err(|e| StartupFault::new("setting", None, e.at("homing").to_string()))?;
    let q = dev.encoder_quantum;
    let expected: [f64; 3] = std::array::from_fn(|i| 2.0 * dev.legs[i].theta_max);
    let index = dev.params.encoders.as_ref().and_then(|e| e.index);
    let mut p = Procedure::start(device, dev, at, cfg.rate_hz, cfg.max_speed)?;
    let t0 = p.time;
    let mut drive = Drive::new();
    let mut halls = Transitions::new(&p);
    let (zero, stops, span, method) = match index {
        Some(angle) => {
            let found = find_index(&mut p, &mut drive, cfg, &mut halls)?;
            let zero: [i64; 3] = std::array::from_fn(|i| found[i] - (angle / q).round() as i64);
            (zero, None, None, "index")
        }
        None => {
            let ends = find_stops(&mut p, &mut drive, cfg, &mut halls)?;
            let span = check_span(&ends, &expected, q, cfg)?;
            let zero: [i64; 3] = std::array::from_fn(|i| ((ends[i][0] + ends[i][1]) as f64 / 2.0).round() as i64);
            (zero, Some(ends), Some(span), "stops")
        }
    };
    let hall_worst = check_hall_transitions(dev, &halls.seen, &zero)?;
    p.set_zero(zero)?;
    // The cranks now read θ from the zero: back to the centre.
    super::to_centre(&mut p, None, cfg.speed, cfg.torque)?;
    let duration = p.time - t0;
    drop(p);
    Ok(HomingReport {
        method,
        zero,
        stops,
        span,
        expected_span: expected,
        hall_transitions: halls.seen.len(),
        hall_worst,
        duration,
    })
}

/// Every hall transition on the way, with the raw count where it happened.
struct Transitions {
    last: Option<[u8; 3]>,
    /// (motor, count, from, to).
    seen: Vec<(usize, i64, u8, u8)>,
}

impl Transitions {
    fn new<D: HapticDevice>(p: &Procedure<D>) -> Transitions {
        Transitions { last: p.reading.halls, seen: Vec::new() }
    }

    fn record<D: HapticDevice>(&mut self, p: &Procedure<D>) {
        if let (Some(l), Some(h)) = (self.last, p.reading.halls) {
            for i in 0..3 {
                if l[i] != h[i] {
                    self.seen.push((i, p.reading.counts[i], l[i], h[i]));
                }
            }
        }
        self.last = p.reading.halls;
    }
}

/// Forward until each index fires (a latch newer than the one at the start); back if a crank
/// reaches its stop first. The raw count latched at each index.
fn find_index<D: HapticDevice>(
    p: &mut Procedure<D>,
    drive: &mut Drive,
    cfg: &HomingConfig,
    halls: &mut Transitions,
) -> Result<[i64; 3], StartupFault> {
    let before = p.reading.index;
    let mut found: [Option<i64>; 3] = [None; 3];
    let mut dir = [1.0f64; 3];
    let start = p.time;
    while found.iter().any(Option::is_none) {
        if p.time - start > 2.0 * cfg.timeout {
            let i = found.iter().position(Option::is_none).unwrap_or(0);
            return Err(StartupFault::new(
                "no_index",
                Some(i),
                format!(
                    "encoder {}: no index pulse between the stops: check the index wiring, or the device file's index_deg",
                    i + 1
                ),
            ));
        }
        let v_ref: [f64; 3] = std::array::from_fn(|i| if found[i].is_some() { 0.0 } else { dir[i] * cfg.speed });
        let (tau, stalled) = drive.torque(p, v_ref, cfg)?;
        for i in 0..3 {
            if found[i].is_none() && stalled[i] {
                dir[i] = -dir[i]; // at a stop without the index: the other way
                drive.slow_since[i] = None;
                drive.integral[i] = 0.0;
            }
        }
        step(p, drive, tau, v_ref)?;
        halls.record(p);
        for i in 0..3 {
            if found[i].is_none() && p.reading.index[i].is_some() && p.reading.index[i] != before[i] {
                found[i] = p.reading.index[i];
            }
        }
    }
    Ok(found.map(|f| f.unwrap_or(0)))
}

/// Each crank to its + stop, then its − stop, every crank pushing until all are there; the raw
/// count at each stop, averaged over 50 ms of samples there ([−, +] per crank).
fn find_stops<D: HapticDevice>(
    p: &mut Procedure<D>,
    drive: &mut Drive,
    cfg: &HomingConfig,
    halls: &mut Transitions,
) -> Result<[[i64; 2]; 3], StartupFault> {
    let mut ends = [[0i64; 2]; 3];
    for (side, sign) in [(1usize, 1.0f64), (0usize, -1.0f64)] {
        drive.reset(p.time);
        let start = p.time;
        let mut done = [false; 3];
        let mut window: [Option<CountWindow>; 3] = [None, None, None];
        while done.iter().any(|d| !d) {
            if p.time - start > cfg.timeout {
                let i = done.iter().position(|d| !d).unwrap_or(0);
                let which = if sign > 0.0 { "+" } else { "−" };
                return Err(StartupFault::new(
                    "no_stop",
                    Some(i),
                    format!(
                        "crank {} did not reach its {which} stop within {} s at {} N·m: something holds it, or its motor gives no torque",
                        i + 1,
                        cfg.timeout,
                        cfg.torque
                    ),
                ));
            }
            let v_ref = [sign * cfg.speed; 3];
            let (tau, stalled) = drive.torque(p, v_ref, cfg)?;
            step(p, drive, tau, v_ref)?;
            halls.record(p);
            for i in 0..3 {
                if stalled[i] && !done[i] {
                    let w = window[i].get_or_insert(CountWindow { sum: [0; 3], n: 0 });
                    w.sum[i] += p.reading.counts[i];
                    w.n += 1;
                    if w.n as f64 * p.period() >= 0.05 {
                        ends[i][side] = (w.sum[i] as f64 / w.n as f64).round() as i64;
                        done[i] = true;
                    }
                }
            }
        }
    }
    Ok(ends)
}

/// The angle between each crank's stops (rad): + above −, and the joint range within
/// `span_tolerance`.
fn check_span(ends: &[[i64; 2]; 3], expected: &[f64; 3], q: f64, cfg: &HomingConfig) -> Result<[f64; 3], StartupFault> {
    let span: [f64; 3] = std::array::from_fn(|i| (ends[i][1] - ends[i][0]) as f64 * q);
    for i in 0..3 {
        if span[i] < 0.0 {
            return Err(StartupFault::new(
                "against_command",
                Some(i),
                format!("crank {}: its + stop was found below its − stop: motor {} or its encoder is reversed", i + 1, i + 1),
            ));
        }
        if (span[i] - expected[i]).abs() > cfg.span_tolerance {
            return Err(StartupFault::new(
                "span",
                Some(i),
                format!(
                    "crank {}: {:.2}° between its stops, not the joint range of {:.2}° (±{:.1}°): something blocks it, or its coupling slips",
                    i + 1,
                    span[i].to_degrees(),
                    expected[i].to_degrees(),
                    cfg.span_tolerance.to_degrees()
                ),
            ));
        }
    }
    Ok(span)
}

/// The halls' states begin at multiples of their width from θ = 0 (MODEL.md, `[halls]`): every
/// transition seen must lie at one, within the halls' placement, from the new `zero`. The
/// worst offset (states).
fn check_hall_transitions(dev: &Device, seen: &[(usize, i64, u8, u8)], zero: &[i64; 3]) -> Result<f64, StartupFault> {
    let Some(h) = &dev.params.halls else { return Ok(0.0) };
    let q = dev.encoder_quantum;
    let sector = h.sector();
    let tolerance = crate::safety::SafetyConfig::for_device(dev).hall_tolerance + q / sector;
    let mut worst: f64 = 0.0;
    for &(i, count, from, to) in seen {
        let theta = (count - zero[i]) as f64 * q;
        let d = hall_offset(sector, theta, from).max(hall_offset(sector, theta, to));
        worst = worst.max(d);
        if d > tolerance {
            return Err(StartupFault::new(
                "halls",
                Some(i),
                format!(
                    "encoder {}: after homing, the halls' change from state {from} to {to} lies at θ = {:.2}°, {d:.2} states from where their states begin (state {} there): the encoder and the motor do not agree",
                    i + 1,
                    theta.to_degrees(),
                    hall_state(sector, theta)
                ),
            ));
        }
    }
    Ok(worst)
}
