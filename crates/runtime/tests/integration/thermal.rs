//! Thermal protection: the motors give their peak torque while the windings are cool, and the
//! limit ramps down smoothly to the continuous rating as the estimated winding temperature
//! nears its limit. The paper's Figure 9 motion is rendered unclipped on the twin; a sustained
//! request over the continuous rating is cut back before the winding's limit and recovers as
//! it cools; the estimate follows the model's analytic solution; a minute of the worst the
//! loop can ask for leaves every winding below its limit.

use crate::common;

use common::{prototype, stepped};
use rcube_model::ThermalModel;
use rcube_runtime::session::SessionOutput;
use rcube_runtime::{HandScript, Safety, SafetyConfig, TwinConfig};

fn model() -> ThermalModel {
    ThermalModel::of(&prototype()).expect("the prototype has a thermal model")
}

/// Figure 9: 7 Hz, 4 cm peak to peak along x(W) about the centre, with the feed-forward on.
fn figure9(safety: SafetyConfig) -> SessionOutput {
    let hand = HandScript::parse("sine:axis=x,amplitude=0.02,freq=7").unwrap();
    stepped(
        2.0,
        10_000.0,
        |c| {
            c.scene = "free".into();
            c.feedforward = true;
            c.safety = safety;
        },
        TwinConfig { hand, ..TwinConfig::default() },
    )
}

#[test]
fn the_figure_9_motion_is_rendered_without_torque_limiting() {
    let dev = prototype();
    // The feed-forward's push on the hand counts against max_force: 4 N would clip it, so the
    // force limit is raised (the motors' peak allows 55 N) to see the motors' own limits.
    let safety = SafetyConfig { max_force: 40.0, ..SafetyConfig::for_device(&dev) };
    let out = figure9(safety);
    let s = &out.summary;
    let continuous = dev.params.motors.as_ref().unwrap().continuous_torque;
    assert!(s["faults"].as_array().unwrap().is_empty(), "{}", s["faults"]);
    // Beyond the continuous rating (the paper's 1.08 N·m is the motion's inverse dynamics)...
    let max = s["max_torque_nm"].as_f64().unwrap();
    assert!(max > 1.5 * continuous, "the motion asks for {max} N·m");
    // ... and not limited, by the torque limits or the force limit.
    assert_eq!(s["torque_limited_ticks"], 0, "{s}");
    assert_eq!(s["force_limited_ticks"], 0, "{s}");
    assert_eq!(s["thermal_limited_s"], 0.0);
    let hottest = s["max_winding_temp_c"].as_f64().unwrap();
    assert!(hottest > model().params.ambient && hottest < model().derate_from(), "{hottest} °C");
    // The old clamp to the continuous rating would have cut it.
    let clamped = figure9(SafetyConfig { max_torque: [continuous; 3], ..safety });
    assert!(clamped.summary["torque_limited_ticks"].as_u64().unwrap() > 1000, "{}", clamped.summary);
}

#[test]
fn a_sustained_request_over_the_rating_is_cut_back_before_the_limit_and_recovers_as_it_cools() {
    let dev = prototype();
    let m = model();
    let mut safety = Safety::new(SafetyConfig::for_device(&dev), &dev);
    let dt = 1e-3;
    let mut t = 0.0;
    let mut last: Option<f64> = None;
    let mut first_cut = None;
    let mut hottest: f64 = 0.0;
    let mut steepest: f64 = 0.0;
    let mut down_at = None;
    // 2 N·m asked of motor 1 for 120 s.
    while t < 120.0 {
        let (tau, _) = safety.limit_torque(t, [2.0, 0.0, 0.0]);
        let temp = safety.winding_temp()[0];
        hottest = hottest.max(temp);
        if tau[0] < 2.0 && first_cut.is_none() {
            first_cut = Some((t, temp));
        }
        if let Some(p) = last {
            steepest = steepest.max((tau[0] - p).abs());
        }
        if tau[0] < 1.1 * m.params.torque_at_limit(m.torque_constant) && down_at.is_none() {
            down_at = Some(t);
        }
        last = Some(tau[0]);
        t += dt;
    }
    let (cut_at, cut_temp) = first_cut.expect("the request is cut back");
    // Full torque at first: the cut comes inside the band, seconds in.
    assert!(cut_at > 1.0 && cut_temp > m.derate_from(), "cut at {cut_at} s, {cut_temp} °C");
    // Never past the winding's limit, and cut back to about the continuous rating: the torque
    // that holds the winding just under its limit, between the rating and the thermal model's.
    assert!(hottest < m.params.max_winding, "{hottest} °C");
    let held = last.unwrap();
    let at_limit = m.params.torque_at_limit(m.torque_constant);
    assert!(held >= m.continuous && held <= at_limit, "{held} N·m after 120 s ({} .. {at_limit})", m.continuous);
    // Smoothly, never as a step: down from 2 N·m over more than 0.1 s, at most 20 mN·m from
    // one millisecond to the next (a step to the rating would be 1.4 N·m).
    let fall = down_at.unwrap() - cut_at;
    assert!(fall > 0.1, "the torque fell from 2 N·m to the rating in {fall} s");
    assert!(steepest < 0.02, "the torque moved {steepest} N·m in one step");
    // Rested, it cools, and the peak is back.
    while t < 420.0 {
        safety.limit_torque(t, [0.0; 3]);
        t += dt;
    }
    assert!(safety.winding_temp()[0] < m.derate_from() - 50.0, "{:?}", safety.winding_temp());
    let (tau, k) = safety.limit_torque(t, [2.0, 0.0, 0.0]);
    assert_eq!((tau[0], k), (2.0, 1.0));
    assert_eq!(safety.torque_limits()[0], m.peak);
}

#[test]
fn the_estimate_follows_the_analytic_solution_of_the_winding_model() {
    // τ = A sin(ωt): with u = T − T_amb, τ_th u' = a sin²(ωt) − u, a = R_th R (A/k_t)², from u(0) = 0.
    let dev = prototype();
    let m = model();
    let p = &m.params;
    let (amp, w, tau_th) = (1.0, std::f64::consts::TAU * 2.0, p.time_constant);
    let a = p.thermal_resistance * p.winding_resistance * (amp / m.torque_constant).powi(2);
    let r = 2.0 * w * tau_th;
    let exact = |t: f64| {
        p.ambient + a / 2.0
            - a / 2.0 * ((2.0 * w * t).cos() + r * (2.0 * w * t).sin()) / (1.0 + r * r)
            - a / 2.0 * (1.0 - 1.0 / (1.0 + r * r)) * (-t / tau_th).exp()
    };
    let mut safety = Safety::new(SafetyConfig::for_device(&dev), &dev);
    let h = 1e-4;
    let mut worst: f64 = 0.0;
    for k in 0..=200_000 {
        let t = k as f64 * h;
        // The estimate at t heats with the torque written at the tick before (held since).
        safety.limit_torque(t, [amp * (w * t).sin(), 0.0, -amp * (w * t).sin()]);
        let got = safety.winding_temp();
        worst = worst.max((got[0] - exact(t)).abs()).max((got[2] - exact(t)).abs());
        assert_eq!(got[1], p.ambient);
    }
    let end = exact(20.0) - p.ambient;
    assert!(end > 30.0, "the profile heats the winding by {end} K");
    assert!(worst < 0.05, "the estimate is off the analytic solution by {worst} K");
}

#[test]
fn a_minute_of_the_largest_request_leaves_every_winding_below_its_limit() {
    // The worst the loop can ask: a stiff spring to the workspace's edge at the highest force
    // the motors can give pulls on a handle the hand holds, every motor saturated, for 60 s.
    let dev = prototype();
    let m = model();
    let hand = HandScript::parse("hold").unwrap();
    let out = stepped(
        60.0,
        1000.0,
        |c| {
            c.scene = "spring".into();
            // (The anchor at the workspace's edge, 1e5 N/m: kilonewtons asked for, everywhere.)
            (c.anchor, c.stiffness, c.damping) = (Some([0.05, 0.05, -0.05]), Some(1e5), Some(0.0));
            c.safety =
                SafetyConfig { max_force: 55.0, start_force: f64::INFINITY, ramp_in: 0.0, ..SafetyConfig::for_device(&dev) };
        },
        TwinConfig { hand, ..TwinConfig::default() },
    );
    let s = &out.summary;
    let hottest = s["max_winding_temp_c"].as_f64().unwrap();
    assert!(hottest < p_max(&m) && hottest > m.derate_from(), "estimate {hottest} °C");
    // The twin's windings (heated by the torque delivered) stay below it too.
    let truth = out.vector3("max_winding_temp").unwrap();
    assert!(truth.iter().all(|t| *t < p_max(&m)), "twin {truth:?}");
    assert!(s["thermal_limited_s"].as_f64().unwrap() > 30.0, "{s}");
    // The first seconds at the peak: the derating came later, after the windings heated.
    let first = out.telemetry.iter().find(|r| r.torque_limit.iter().any(|l| *l < m.peak)).expect("the derating acts");
    assert!(first.scheduled > 0.5, "derated from {} s", first.scheduled);
    let peak_used = out.telemetry.iter().take(300).flat_map(|r| r.torque).fold(0.0f64, |a, t| a.max(t.abs()));
    assert!(peak_used > 2.0, "at the start the motors give {peak_used} N·m");
}

fn p_max(m: &ThermalModel) -> f64 {
    m.params.max_winding
}
