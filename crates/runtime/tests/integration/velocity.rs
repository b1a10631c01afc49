//! The velocity estimators: each on quantised motion, the linear ones against their frequency
//! response, the passivity factor of each, the force-ripple figure, and the estimator chosen
//! in the device file and the session.

use crate::common;

use common::{prototype, stepped};
use rcube_runtime::render::passivity;
use rcube_runtime::servo::Ripple;
use rcube_runtime::velocity::{self, VelocityConfig};
use rcube_runtime::{HandScript, SessionConfig, TwinConfig};

const RATE: f64 = 10_000.0;
const Q: f64 = std::f64::consts::TAU / 20_000.0;

fn all() -> [VelocityConfig; 4] {
    VelocityConfig::all_defaults()
}

/// Run `cfg` over θ(t) = f(t) on every joint, quantised to the encoder's count; the estimates.
fn run(cfg: &VelocityConfig, n: usize, f: impl Fn(f64) -> f64, quantise: bool) -> Vec<f64> {
    let mut e = cfg.estimator(1.0 / RATE, Q);
    (0..n)
        .map(|k| {
            let t = k as f64 / RATE;
            let th = if quantise { (f(t) / Q).round() * Q } else { f(t) };
            e.update(&[th, th, th], t)[0]
        })
        .collect()
}

#[test]
fn every_estimator_follows_a_constant_speed_through_the_quantiser() {
    // 0.5 rad/s: a count every 6.3 ticks. (Levant's differentiator is not among them: below.)
    for cfg in all().into_iter().filter(|c| c.method() != "levant") {
        let v = run(&cfg, 4000, |t| 0.5 * t + 0.3 * Q, true);
        let tail = &v[3000..];
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        assert!((mean - 0.5).abs() < 0.01, "{cfg:?}: mean {mean}");
    }
}

#[test]
fn levant_is_exact_on_a_clean_ramp_and_within_its_bound_through_the_quantiser() {
    let l = 2000.0;
    let cfg = VelocityConfig::Levant { lipschitz_rad_s2: l };
    let clean = run(&cfg, 4000, |t| 0.5 * t + 0.3 * Q, false);
    assert!(clean[2000..].iter().all(|v| (v - 0.5).abs() < 1e-9), "{:?}", &clean[3990..]);
    // With the count as its error ε, the theory bounds the error by a multiple of (L ε)^½:
    // the quantiser's floor, which a smaller L lowers.
    let q = run(&cfg, 4000, |t| 0.5 * t + 0.3 * Q, true);
    let floor = (l * Q).sqrt();
    assert!(q[2000..].iter().all(|v| (v - 0.5).abs() < 2.0 * floor), "floor {floor}");
}

/// The FOAW as its paper states it: every sample of each window checked.
fn foaw_by_the_book(theta: &[f64], time: &[f64], window: f64, d: f64) -> f64 {
    let k = theta.len() - 1;
    let mut best = None;
    for n in 1..theta.len().min(velocity::MAX_WINDOW) {
        if time[k] - time[k - n] > window && best.is_some() {
            break;
        }
        let b = (theta[k] - theta[k - n]) / (time[k] - time[k - n]);
        if (1..n).any(|i| (theta[k - i] - (theta[k] - b * (time[k] - time[k - i]))).abs() > d) {
            break;
        }
        best = Some(b);
    }
    best.unwrap_or(0.0)
}

#[test]
fn the_foaw_checking_only_the_ends_of_runs_is_the_foaw_checking_every_sample() {
    let mut rng = common::SplitMix64(7);
    let cfg = VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 };
    let mut e = cfg.estimator(1.0 / RATE, Q);
    let (mut th, mut tt) = (Vec::new(), Vec::new());
    let mut x = 0.0;
    let mut v = 0.0;
    for k in 0..20_000 {
        // A random walk in acceleration: slow and fast stretches, reversals.
        v += (rng.unit() - 0.5) * 0.3;
        v *= 0.999;
        x += v / RATE;
        let t = k as f64 / RATE;
        let q = (x / Q).round() * Q;
        th.push(q);
        tt.push(t);
        let got = e.update(&[q, -q, 0.5 * q], t);
        let lo = th.len().saturating_sub(velocity::MAX_WINDOW);
        let want = foaw_by_the_book(&th[lo..], &tt[lo..], 6e-3, Q);
        assert_eq!(got[0], want, "tick {k}");
        assert_eq!(got[1], -want, "tick {k}");
    }
}

#[test]
fn at_rest_between_counts_every_estimator_reads_zero() {
    for cfg in all() {
        let v = run(&cfg, 2000, |_| 0.123, true);
        assert!(v[500..].iter().all(|x| x.abs() < 1e-9), "{cfg:?}");
    }
}

#[test]
fn the_linear_estimators_answer_a_sine_as_their_frequency_response_says() {
    for cfg in [VelocityConfig::Filtered { cutoff_hz: 300.0 }, VelocityConfig::Tracker { bandwidth_hz: 150.0 }] {
        for f in [10.0, 50.0, 400.0] {
            let w = std::f64::consts::TAU * f;
            let v = run(&cfg, 8000, |t| 0.01 * (w * t).sin(), false);
            // Project the last 0.4 s on cos and sin: v ≈ a cos + b sin.
            let (mut a, mut b, mut n) = (0.0, 0.0, 0.0);
            for (k, x) in v.iter().enumerate().skip(4000) {
                let t = k as f64 / RATE;
                a += x * (w * t).cos();
                b += x * (w * t).sin();
                n += 1.0;
            }
            let (a, b) = (2.0 * a / n, 2.0 * b / n);
            // θ = 0.01 sin ωt → the response H at ω gives v = 0.01 |H| sin(ωt + ∠H).
            let h = cfg.response(1.0 / RATE, w).expect("linear");
            let want = (0.01 * h.im, 0.01 * h.re);
            let scale = 0.01 * h.norm();
            assert!((a - want.0).abs() < 2e-3 * scale && (b - want.1).abs() < 2e-3 * scale, "{cfg:?} at {f} Hz");
        }
    }
}

#[test]
fn the_tracker_lags_less_than_the_filtered_difference_at_10_and_50_hz() {
    let phase = |cfg: &VelocityConfig, f: f64| {
        let w = std::f64::consts::TAU * f;
        let h = cfg.response(1.0 / RATE, w).unwrap() / nalgebra::Complex::new(0.0, w);
        h.arg().to_degrees()
    };
    let filtered = VelocityConfig::Filtered { cutoff_hz: 300.0 };
    let tracker = VelocityConfig::Tracker { bandwidth_hz: 150.0 };
    for f in [10.0, 50.0] {
        assert!(phase(&tracker, f) > phase(&filtered, f), "{f} Hz");
    }
    // The filtered difference: the low-pass's atan(f/fc) and half a period.
    let expected = -((10.0f64 / 300.0).atan().to_degrees() + 180.0 * 10.0 / RATE);
    assert!((phase(&filtered, 10.0) - expected).abs() < 0.01, "{}", phase(&filtered, 10.0));
}

#[test]
fn a_stale_or_failed_sample_keeps_the_estimate_and_does_not_poison_it() {
    for cfg in all() {
        let mut e = cfg.estimator(1.0 / RATE, Q);
        let mut last = [0.0; 3];
        for k in 0..2000 {
            let t = k as f64 / RATE;
            let th = ((0.5 * t) / Q).round() * Q;
            last = e.update(&[th; 3], t);
        }
        assert_eq!(e.update(&[5.0; 3], 1999.0 / RATE), last, "{cfg:?}: a repeated time is a stale sample");
        assert_eq!(e.update(&[f64::NAN; 3], 0.2), last, "{cfg:?}");
        assert_eq!(e.update(&[0.1; 3], f64::INFINITY), last, "{cfg:?}");
        let next = e.update(&[((0.5 * 0.2) / Q).round() * Q; 3], 0.2);
        assert!(next.iter().all(|x| x.is_finite()), "{cfg:?}: {next:?}");
    }
}

#[test]
fn on_a_slow_ramp_the_foaw_and_the_tracker_are_nearer_the_speed_than_the_filtered_difference() {
    // A count every 20 ticks: the backward difference is a train of 3 rad/s spikes.
    let want = 0.05 * Q * RATE;
    let rms = |cfg: &VelocityConfig| {
        let v = run(cfg, 4000, |t| want * t + 0.5 * Q, true);
        (v[1000..].iter().map(|x| (x - want).powi(2)).sum::<f64>() / 3000.0).sqrt()
    };
    let filtered = rms(&VelocityConfig::Filtered { cutoff_hz: 300.0 });
    for cfg in [VelocityConfig::Foaw { window_ms: 4.0, noise_counts: 1.0 }, VelocityConfig::Tracker { bandwidth_hz: 150.0 }] {
        assert!(rms(&cfg) < 0.5 * filtered, "{cfg:?}: {} against {filtered} rad/s", rms(&cfg));
    }
}

#[test]
fn the_passivity_factor_is_one_for_the_backward_difference_and_below_for_a_low_pass() {
    let foaw = VelocityConfig::Foaw { window_ms: 2.0, noise_counts: 1.0 };
    let g = foaw.damping_factor(RATE);
    assert!((g - 1.0).abs() < 1e-6, "{g}");
    assert_eq!((VelocityConfig::Levant { lipschitz_rad_s2: 2000.0 }).damping_factor(RATE), 1.0);
    let lp = (VelocityConfig::Filtered { cutoff_hz: 300.0 }).damping_factor(RATE);
    assert!(lp > 0.0 && lp < 0.5, "{lp}");
    // The factor falls as the low-pass tightens.
    let tighter = (VelocityConfig::Filtered { cutoff_hz: 100.0 }).damping_factor(RATE);
    assert!(tighter < lp, "{tighter} vs {lp}");
    // With g = 1 the bound is Colgate's 2 (b − |B|)/T.
    assert_eq!(passivity::k_max_with(0.237, 0.05, RATE, 1.0), passivity::k_max(0.237, 0.05, RATE));
}

#[test]
fn the_ripple_of_a_smooth_force_is_nothing_and_of_a_fast_one_its_rms() {
    let mut r = Ripple::new(RATE);
    for k in 0..20_000 {
        let t = k as f64 / RATE;
        r.push([1.0 + 2.0 * t, 0.5, 0.0], 0.01);
    }
    assert!(r.rms().unwrap() < 1e-12, "{:?}", r.rms());
    // A sine of amplitude 0.1 N with ten periods in the 51-tick window: its mean there is nil.
    let mut r = Ripple::new(RATE);
    let f = 10.0 * RATE / 51.0;
    for k in 0..20_000 {
        let t = k as f64 / RATE;
        r.push([0.1 * (std::f64::consts::TAU * f * t).sin(), 0.0, 0.0], 0.01);
    }
    let want = 0.1 / 2f64.sqrt();
    assert!((r.rms().unwrap() - want).abs() < 0.01 * want, "{:?}", r.rms());
    // A handle at rest is not counted.
    let mut r = Ripple::new(RATE);
    for k in 0..1000 {
        r.push([(k % 2) as f64, 0.0, 0.0], 0.001);
    }
    assert_eq!(r.rms(), None);
}

fn spring_push(velocity: VelocityConfig) -> serde_json::Value {
    let twin = TwinConfig { hand: HandScript::parse("push").unwrap(), ..TwinConfig::default() };
    let out = stepped(
        4.0,
        RATE,
        |c: &mut SessionConfig| {
            c.scene = "spring".into();
            c.servo.velocity = velocity;
        },
        twin,
    );
    out.summary
}

#[test]
fn the_foaw_cuts_the_spring_push_ripple_five_fold_against_the_filtered_difference() {
    let before = spring_push(VelocityConfig::default());
    let after = spring_push(VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 });
    let (b, a) = (before["force_ripple_rms_n"].as_f64().unwrap(), after["force_ripple_rms_n"].as_f64().unwrap());
    assert!(a < b / 5.0, "ripple {a} N with the FOAW against {b} N filtered");
    assert_eq!(after["velocity"]["method"], "foaw");
    assert_eq!(before["velocity"]["cutoff_hz"], 300.0);
    // The spring is the same: the peak force differs by the ripple the filtered run adds to it
    // (its peak is higher), a few percent.
    let (fb, fa) = (before["max_force_n"].as_f64().unwrap(), after["max_force_n"].as_f64().unwrap());
    assert!(fa < fb && fa > 0.9 * fb, "{fa} vs {fb}");
}

#[test]
fn the_device_file_chooses_the_estimator_and_refuses_an_unknown_method() {
    let dev = prototype();
    let base = rcube_model::device_file::to_toml_string(&dev.params);
    let with = format!("{base}\n[velocity]\nmethod = \"foaw\"\nwindow_ms = 3.0\n");
    let d = rcube_model::device_file::from_toml_str(&with, "variant.toml").expect("valid");
    assert_eq!(VelocityConfig::for_device(&d), VelocityConfig::Foaw { window_ms: 3.0, noise_counts: 1.0 });
    assert_eq!(SessionConfig::new(&d).servo.velocity, VelocityConfig::for_device(&d));
    // Written back, the table survives.
    let again = rcube_model::device_file::to_toml_string(&d.params);
    assert_eq!(rcube_model::device_file::from_toml_str(&again, "again.toml").unwrap().params.velocity, d.params.velocity);
    let bad = format!("{base}\n[velocity]\nmethod = \"kalman\"\n");
    let e = rcube_model::device_file::from_toml_str(&bad, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("bad.toml") && e.contains("velocity.method") && e.contains("kalman") && e.contains("tracker"), "{e}");
    let neg = format!("{base}\n[velocity]\nbandwidth_hz = -5\n");
    let e = rcube_model::device_file::from_toml_str(&neg, "neg.toml").unwrap_err().to_string();
    assert!(e.contains("velocity.bandwidth_hz"), "{e}");
    assert_eq!(VelocityConfig::for_device(&dev), VelocityConfig::Filtered { cutoff_hz: 300.0 });
}

#[test]
fn the_session_schema_takes_the_estimator_and_reads_the_older_cutoff() {
    let dev = prototype();
    let c = SessionConfig::from_json(&dev, &serde_json::json!({"servo": {"velocity": {"method": "levant"}}})).unwrap();
    assert_eq!(c.servo.estimator(), VelocityConfig::Levant { lipschitz_rad_s2: 2000.0 });
    let old = SessionConfig::from_json(&dev, &serde_json::json!({"servo": {"velocity_cutoff_hz": 120.0}})).unwrap();
    assert_eq!(old.servo.estimator(), VelocityConfig::Filtered { cutoff_hz: 120.0 });
    for bad in [
        serde_json::json!({"servo": {"velocity": {"method": "kalman"}}}),
        serde_json::json!({"servo": {"velocity": {"method": "tracker", "window_ms": 2}}}),
    ] {
        assert!(SessionConfig::from_json(&dev, &bad).is_err(), "{bad}");
    }
    // A bandwidth past the Nyquist rate is refused when the session is planned, by its key.
    let mut cfg = SessionConfig::new(&dev);
    cfg.servo.rate_hz = 1000.0;
    cfg.servo.velocity = VelocityConfig::Tracker { bandwidth_hz: 600.0 };
    let e = rcube_runtime::session::plan(&dev, &cfg).err().expect("refused").to_string();
    assert!(e.contains("servo.velocity") && e.contains("600"), "{e}");
    // Values whose arithmetic would overflow, or that would stop the estimator estimating.
    for (bad, key) in [
        (VelocityConfig::Levant { lipschitz_rad_s2: 1e308 }, "lipschitz_rad_s2"),
        (VelocityConfig::Tracker { bandwidth_hz: 1e-300 }, "bandwidth_hz"),
        (VelocityConfig::Foaw { window_ms: 1e9, noise_counts: 1.0 }, "window_ms"),
        (VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1e9 }, "noise_counts"),
        (VelocityConfig::Filtered { cutoff_hz: f64::NAN }, "cutoff_hz"),
    ] {
        let e = bad.check(10_000.0).unwrap_err();
        assert_eq!(e.key, key, "{e}");
    }
    assert!(dev.encoder_quantum > 0.0);
}
