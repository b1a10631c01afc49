//! The summary of a session (what `rcube run --json` prints and a recording ends with), the
//! passivity check of its scenes, and faults as JSON. `SUMMARY_KEYS` lists every key with
//! its meaning; docs/RUNTIME.md's table is checked against it by a test.

use rcube_model::Device;
use serde_json::{json, Value};

use super::plan::Plan;
use crate::config::SessionConfig;
use crate::error::RuntimeError;
use crate::safety::Fault;
use crate::servo::{Accounts, RunStats};
use crate::velocity::VelocityConfig;
use rcube_render::passivity;

/// Every key of the summary, with its meaning.
pub const SUMMARY_KEYS: [(&str, &str); 49] = [
    ("scene", "the scene at the start"),
    ("hand", "the twin's hand script (its canonical spec), or (playback)"),
    ("backend", "the device driven: twin, playback, or another backend's name"),
    ("mode", "realtime or stepped"),
    ("duration_s", "the schedule run (s): for a playback, the part of the recording played"),
    ("rate_hz_target", "the servo rate asked for (Hz)"),
    ("rate_hz", "ticks per second of wall time (Hz)"),
    ("ticks", "ticks run"),
    ("wall_time_s", "wall time of the run (s)"),
    ("deadline_misses", "ticks begun more than a period late"),
    ("periods_skipped", "release points passed over after a stall"),
    ("release_points_missed", "late plus skipped: the strict count"),
    ("release_points_missed_fraction", "release_points_missed over the release points"),
    ("overrun", "what the loop does after a stall: skip or catch-up (null when stepped)"),
    ("deadline_miss_fraction", "deadline_misses over ticks"),
    ("period_jitter_p50_us", "start lateness, median (µs)"),
    ("period_jitter_p99_us", "start lateness, 99th percentile (µs)"),
    ("period_jitter_max_us", "start lateness, largest (µs)"),
    ("tick_compute_p50_us", "tick start to torque written, median (µs)"),
    ("tick_compute_p99_us", "tick start to torque written, 99th percentile (µs)"),
    ("tick_compute_max_us", "tick start to torque written, largest (µs)"),
    ("rt_policy", "the scheduling the OS granted"),
    ("memory_locked", "whether memory was locked (mlockall)"),
    ("cpu_latency_qos", "whether the zero CPU wake-up latency request was held"),
    ("spin_us", "the final spin of each wait (µs)"),
    ("max_force_n", "the largest force applied to the hand (N)"),
    ("wall_stiffness_n_per_m", "the stiffness of the first object of the session's scene (N/m), null without one"),
    ("max_penetration_mm", "the deepest penetration into a scene object (mm)"),
    ("energy_to_hand_j", "∫ F·v dt: the work of the applied force over the handle's measured motion, Σ ½ (F_k + F_k+1)·Δx: energy the device gave the hand (J)"),
    ("force_ripple_rms_n", "the force's high-frequency part: RMS of |F − its centred 5 ms mean| over the ticks the handle moved faster than 5 mm/s (N), null if it did not"),
    ("velocity", "the velocity estimator: its method and parameter"),
    ("max_torque_nm", "the largest torque written (N·m)"),
    ("torque_limited_ticks", "ticks whose torque was scaled to the motor limits"),
    ("force_limited_ticks", "ticks whose force hit the force limit"),
    ("torque_limited_s", "time the torque limits were acting (s)"),
    ("thermal_limited_s", "time the thermal derating cut a torque below max_torque (s)"),
    ("max_winding_temp_c", "the hottest winding temperature the thermal model estimated (°C), null without a thermal model"),
    ("force_limited_s", "time the force limit was acting (s)"),
    ("telemetry_dropped", "records the telemetry ring had no room for"),
    ("recorded", "the recording's path, null without one"),
    ("faults", "the faults raised: kind, time_s, motor (1..3), value, message"),
    ("passivity", "the passivity check of the scenes at the rate (null without a checked scene)"),
    ("warnings", "what the session warned of (the passivity check's lines)"),
    ("homing", "the homing run before the session (method, zero_counts, stop_counts, span_deg, hall checks, duration_s), null if none ran"),
    ("selftest", "the self-test run before the session (passed, checks, homing, duration_s; startup_checks), null if none ran"),
    ("homed", "whether the device knew its encoders' zero at the end (no torque at all while it does not)"),
    ("interrupted", "an operator stopped the session (Ctrl-C, SIGTERM, SIGHUP) before its end"),
    ("stopped_at_s", "when the stop began (session s), null without one"),
    ("recording_error", "why the recording failed (a full disk), null if it did not: the file holds the ticks up to the failure"),
];

/// The estimator as the schema spells it: `{"method": ..., its parameter: value}`.
pub fn velocity_json(v: &VelocityConfig) -> Value {
    serde_json::to_value(v).unwrap_or(Value::Null)
}

pub fn fault_json(f: &Fault) -> Value {
    json!({"kind": f.kind.name(), "time_s": f.time, "motor": f.motor.map(|m| m + 1), "value": f.value, "message": f.to_string()})
}

/// The passivity check of every checked scene at the servo rate: the summary's `passivity`
/// (null without one: whether all are passive, the least margin K_max − K, each element) and
/// the warning lines, or an error under `PassivityPolicy::Refuse`.
pub fn check_passivity(dev: &Device, cfg: &SessionConfig, plan: &Plan) -> Result<(Value, Vec<String>), RuntimeError> {
    let checked: Vec<_> = plan.scenes.iter().zip(&plan.checked).filter(|(_, c)| **c).map(|(s, _)| s).collect();
    if checked.is_empty() {
        return Ok((Value::Null, Vec::new()));
    }
    let mut elements = Vec::new();
    let mut warnings = Vec::new();
    let mut lines = Vec::new();
    let mut refused = Vec::new();
    let mut passive = true;
    let mut margin = f64::INFINITY;
    let mut b = 0.0;
    let mut g = 1.0;
    for scene in checked {
        let factor = cfg.servo.estimator().damping_factor(cfg.servo.rate_hz);
        let r = passivity::check_device(scene, dev, cfg.servo.rate_hz, factor, cfg.zwidth.as_ref());
        b = r.b;
        g = r.damping_factor;
        passive &= r.passive();
        for e in &r.elements {
            margin = margin.min(e.margin());
            elements.push(json!({
                "scene": scene.name(), "element": e.element, "stiffness_n_per_m": e.stiffness,
                "damping_n_s_per_m": e.damping, "k_max_n_per_m": e.k_max, "margin_n_per_m": e.margin(),
                "passive": e.passive, "measured_k_max_n_per_m": e.measured_k_max,
            }));
        }
        match r.enforce(cfg.passivity) {
            Ok(w) => {
                if !w.is_empty() {
                    lines.push(format!("scene {}: {}", scene.name(), r.header()));
                }
                for m in w {
                    lines.push(format!("scene {}: {m}", scene.name()));
                    warnings.push(format!("scene {}: {m}", scene.name()));
                }
            }
            Err(e) => refused.push(format!("scene {} is not passive (refused): {e}", scene.name())),
        }
    }
    if !refused.is_empty() {
        return Err(RuntimeError::NotPassive(refused.join("\n")));
    }
    if elements.is_empty() {
        // Free space: nothing with a stiffness or a damping to check.
        return Ok((Value::Null, lines));
    }
    let value = json!({
        "passive": passive,
        "b_n_s_per_m": b,
        "damping_factor": g,
        "rate_hz": cfg.servo.rate_hz,
        "measured_zwidth": cfg.zwidth.is_some(),
        "margin_n_per_m": if margin.is_finite() { json!(margin) } else { Value::Null },
        "warnings": warnings,
        "elements": elements,
    });
    Ok((value, lines))
}

/// The passivity of the checked scenes at the rate the loop achieved (`rate_hz`, Hz): a loop
/// slower than planned samples its walls more coarsely, and K_max = 2 (b − |B|)/T falls with
/// it. Null without a checked scene; else whether all are passive and the least margin.
pub fn passivity_at(dev: &Device, plan: &Plan, rate_hz: f64, velocity: &VelocityConfig) -> Value {
    let checked: Vec<_> = plan.scenes.iter().zip(&plan.checked).filter(|(_, c)| **c).map(|(s, _)| s).collect();
    if checked.is_empty() || !(rate_hz > 0.0 && rate_hz.is_finite()) {
        return Value::Null;
    }
    let mut passive = true;
    let mut margin = f64::INFINITY;
    for scene in checked {
        // (A measured Z-width holds at its own rate, not at the one achieved.)
        let r = passivity::check_device(scene, dev, rate_hz, velocity.damping_factor(rate_hz), None);
        passive &= r.passive();
        margin = r.elements.iter().map(|e| e.margin()).fold(margin, f64::min);
    }
    json!({"rate_hz": rate_hz, "passive": passive, "margin_n_per_m": if margin.is_finite() { json!(margin) } else { Value::Null }})
}

/// The stiffness of the first object of the session's initial scene, else of the first
/// scene in its table that has objects; None without one.
fn wall_stiffness(plan: &Plan) -> Option<f64> {
    let first = plan.scenes.get(plan.initial.scene as usize).and_then(|s| s.objects().first());
    first.or_else(|| plan.scenes.iter().find_map(|s| s.objects().first())).map(|o| o.stiffness)
}

/// What the session did, for `summarize`.
pub struct Ran<'a> {
    pub cfg: &'a SessionConfig,
    pub plan: &'a Plan,
    pub stats: &'a RunStats,
    pub accounts: &'a Accounts,
    /// Ticks whose torque / force the safety layer limited.
    pub saturation: (u64, u64),
    pub backend: &'a str,
    /// The simulated hand's script, if the device has one.
    pub hand: Option<String>,
    pub faults: &'a [Fault],
}

pub fn summarize(r: &Ran) -> Value {
    let (cfg, stats, a) = (r.cfg, r.stats, r.accounts);
    let us = 1e6;
    let (torque_scaled, force_limited) = r.saturation;
    // Release points not served on time either way: the strict count of a real-time run.
    let missed = stats.deadline_misses + stats.skipped;
    // A simulated hand's script; otherwise what holds the handle, e.g. `(playback)`.
    let hand = r.hand.clone().unwrap_or_else(|| format!("({})", r.backend));
    let mut v = json!({
        "scene": cfg.scene,
        "hand": hand,
        "backend": r.backend,
        "mode": if cfg.realtime.is_some() { "realtime" } else { "stepped" },
        "duration_s": (stats.ticks + stats.skipped) as f64 / cfg.servo.rate_hz,
        "rate_hz_target": cfg.servo.rate_hz,
        "rate_hz": stats.ticks as f64 / stats.wall_time.max(1e-12),
        "ticks": stats.ticks,
        "wall_time_s": stats.wall_time,
        "deadline_misses": stats.deadline_misses,
        "periods_skipped": stats.skipped,
        "release_points_missed": missed,
        "release_points_missed_fraction": missed as f64 / (stats.ticks + stats.skipped).max(1) as f64,
        "overrun": cfg.realtime.map(|r| r.overrun.name()),
        "deadline_miss_fraction": stats.deadline_misses as f64 / stats.ticks.max(1) as f64,
        "period_jitter_p50_us": stats.lateness.quantile(0.5) * us,
        "period_jitter_p99_us": stats.lateness.quantile(0.99) * us,
        "period_jitter_max_us": stats.lateness.max() * us,
        "tick_compute_p50_us": stats.compute.quantile(0.5) * us,
        "tick_compute_p99_us": stats.compute.quantile(0.99) * us,
        "tick_compute_max_us": stats.compute.max() * us,
        "rt_policy": stats.rt_policy.policy,
        "memory_locked": stats.rt_policy.memory_locked,
        "cpu_latency_qos": stats.rt_policy.latency_qos,
        "spin_us": stats.spin * us,
        "max_force_n": a.max_force,
        "wall_stiffness_n_per_m": wall_stiffness(r.plan),
        "max_penetration_mm": a.max_penetration * 1e3,
        "energy_to_hand_j": a.energy_to_hand,
        "max_torque_nm": a.max_torque,
        "torque_limited_ticks": torque_scaled,
        "force_limited_ticks": force_limited,
        "torque_limited_s": a.torque_limited_s,
        "force_limited_s": a.force_limited_s,
        "telemetry_dropped": a.dropped_records,
        "recorded": cfg.record.as_ref().map(|p| p.display().to_string()),
        "faults": r.faults.iter().map(fault_json).collect::<Vec<_>>(),
        "passivity": Value::Null,
        "warnings": Vec::<String>::new(),
        "interrupted": false,
        "stopped_at_s": Value::Null,
    });
    v["recording_error"] = Value::Null;
    v["force_ripple_rms_n"] = json!(a.force_ripple_rms);
    v["thermal_limited_s"] = json!(a.thermal_limited_s);
    v["max_winding_temp_c"] = if a.max_winding_temp.is_finite() { json!(a.max_winding_temp) } else { Value::Null };
    v["velocity"] = velocity_json(&cfg.servo.estimator());
    v
}
