//! The reference vectors of docs/MODEL.md §6: ten prototype states from an independent
//! closed-chain computation, cross-checked against MuJoCo. Matched to ~1e-12.

use std::sync::Mutex;

use rcube_model::real::Kernel;
use rcube_model::{dynamics, kinematics, poses, statics, Configuration, Device, Vector3};
use serde_json::Value;

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap())
}

fn close(what: &str, k: usize, got: f64, want: f64, tol: f64) {
    assert!((got - want).abs() <= tol, "state {k}: {what}: got {got:.17e}, want {want:.17e} (|Δ| = {:.3e})", (got - want).abs());
}

fn close3(what: &str, k: usize, got: &Vector3<f64>, want: &Vector3<f64>, tol: f64) {
    for i in 0..3 {
        close(&format!("{what}[{i}]"), k, got[i], want[i], tol);
    }
}

fn reference() -> Value {
    serde_json::from_str(include_str!("vectors.json")).unwrap()
}

#[test]
fn frames_match_reference() {
    let r = reference();
    let dev = Device::prototype();
    close3("gravity_R", 0, &dev.gravity_r, &v3(&r["gravity_R_m_s2"]), 1e-14);
    for row in 0..3 {
        for col in 0..3 {
            close("C_WR", 0, dev.c_wr[(row, col)], r["C_WR"][row][col].as_f64().unwrap(), 1e-15);
        }
    }
}

#[test]
fn states_match_reference() {
    let r = reference();
    let dev = Device::prototype();
    let states = r["states"].as_array().unwrap();
    assert_eq!(states.len(), 10);
    for (k, s) in states.iter().enumerate() {
        let th = v3(&s["theta_rad"]);
        let dth = v3(&s["dtheta_rad_s"]);
        let ddth = v3(&s["ddtheta_rad_s2"]);
        let f = v3(&s["force_R_N"]);
        close3("wrist", k, &kinematics::forward(&dev, &th), &v3(&s["wrist_R_m"]), 1e-15);
        let cfg = Configuration::new(&dev, &th);
        let angles = poses::leg_angles(&dev, &th);
        let pts = poses::body_poses(&dev, &th).points;
        for i in 0..3 {
            let leg = &s["legs"][i];
            close(&format!("alpha1 leg {}", i + 1), k, angles[i].0, leg["alpha1_rad"].as_f64().unwrap(), 1e-12);
            close(&format!("alpha2 leg {}", i + 1), k, angles[i].1, leg["alpha2_rad"].as_f64().unwrap(), 1e-12);
            close3(&format!("p3 leg {}", i + 1), k, &pts[i].p3, &v3(&leg["p3_m"]), 1e-15);
            close3(&format!("p5 leg {}", i + 1), k, &pts[i].p5, &v3(&leg["p5_m"]), 1e-15);
        }
        close3("gravity torque", k, &statics::gravity_torque(&dev, &th), &v3(&s["gravity_torque_Nm"]), 1e-13);
        let m = dynamics::mass_matrix_at(&dev, &cfg);
        for row in 0..3 {
            for col in 0..3 {
                close(&format!("M[{row},{col}]"), k, m[(row, col)], s["mass_matrix_kg_m2"][row][col].as_f64().unwrap(), 1e-15);
            }
        }
        let tau = dynamics::inverse_dynamics(&dev, &th, &dth, &ddth, &f, true);
        close3("inverse dynamics", k, &tau, &v3(&s["inverse_dynamics_Nm"]), 1e-12);
        let z = Vector3::zeros();
        let tau0 = dynamics::inverse_dynamics(&dev, &th, &dth, &ddth, &z, false);
        close3("inverse dynamics (no gravity, no force)", k, &tau0, &v3(&s["inverse_dynamics_no_gravity_no_force_Nm"]), 1e-12);
        let parts = dynamics::inverse_dynamics_parts(&dev, &th, &dth, &ddth, &f, true);
        close3("parts total", k, &parts.total, &tau, 1e-12);
    }
}

/// Every compiled copy of the four-lane kernels this CPU runs (the baseline's, and the AVX2
/// copy where it has AVX2), each selected in turn: the tests below hold for each.
/// The selection is process-wide: the tests that switch it take turns.
fn each_kernel(mut f: impl FnMut(Kernel)) {
    static TURN: Mutex<()> = Mutex::new(());
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let before = Kernel::selected();
    for k in Kernel::ALL.into_iter().filter(|k| k.available()) {
        k.select().unwrap();
        f(k);
    }
    before.select().unwrap();
}

#[test]
fn four_lane_kernel_is_bit_identical_to_single_state() {
    each_kernel(|_| four_lanes_as_single_states());
}

fn four_lanes_as_single_states() {
    use rcube_model::dynamics::f64x4;
    let r = reference();
    let dev = Device::prototype();
    let states = r["states"].as_array().unwrap();
    for chunk in states.chunks(4) {
        let pick = |key: &str, j: usize| -> f64x4 {
            f64x4::new(std::array::from_fn(|k| chunk[k.min(chunk.len() - 1)][key][j].as_f64().unwrap()))
        };
        let lanes = |key: &str| [pick(key, 0), pick(key, 1), pick(key, 2)];
        for gravity in [true, false] {
            let tau = dynamics::inverse_dynamics_x4(
                &dev,
                &lanes("theta_rad"),
                &lanes("dtheta_rad_s"),
                &lanes("ddtheta_rad_s2"),
                &lanes("force_R_N"),
                gravity,
            );
            for (k, s) in chunk.iter().enumerate() {
                let one = dynamics::inverse_dynamics(
                    &dev,
                    &v3(&s["theta_rad"]),
                    &v3(&s["dtheta_rad_s"]),
                    &v3(&s["ddtheta_rad_s2"]),
                    &v3(&s["force_R_N"]),
                    gravity,
                );
                for i in 0..3 {
                    assert_eq!(tau[i].as_array()[k].to_bits(), one[i].to_bits(), "lane {k}, motor {i}");
                }
            }
            // Forward dynamics from the same states' torques, and the mass matrix.
            let ddth = dynamics::forward_dynamics_x4(
                &dev,
                &lanes("theta_rad"),
                &lanes("dtheta_rad_s"),
                &tau,
                &lanes("force_R_N"),
                gravity,
            );
            for (k, s) in chunk.iter().enumerate() {
                let tau_k = rcube_model::Vector3::from_fn(|i, _| tau[i].as_array()[k]);
                let one = dynamics::forward_dynamics(
                    &dev,
                    &v3(&s["theta_rad"]),
                    &v3(&s["dtheta_rad_s"]),
                    &tau_k,
                    &v3(&s["force_R_N"]),
                    gravity,
                );
                for i in 0..3 {
                    assert_eq!(ddth[i].as_array()[k].to_bits(), one[i].to_bits(), "forward dynamics: lane {k}, motor {i}");
                }
            }
        }
        let m = dynamics::mass_matrix_x4(&dev, &lanes("theta_rad"));
        for (k, s) in chunk.iter().enumerate() {
            let one = dynamics::mass_matrix(&dev, &v3(&s["theta_rad"]));
            for r in 0..3 {
                for c in 0..3 {
                    assert_eq!(m[r][c].as_array()[k].to_bits(), one[(r, c)].to_bits(), "M: lane {k}, ({r}, {c})");
                }
            }
        }
    }
}

/// The kernels' copies give the same bits on random states over the workspace and beyond it
/// (angles up to 1e6 rad, where the argument reduction works hardest), and sin/cos stay within
/// an ulp or two of the C library's.
#[test]
fn kernel_copies_agree_to_the_bit() {
    use rcube_model::dynamics::f64x4;
    use rcube_model::real::sincos;
    let dev = Device::prototype();
    let mut seed = 0x5eed_u64;
    let mut sym = |r: f64| {
        seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        r * (2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0)
    };
    let blocks: Vec<[[f64x4; 3]; 4]> = (0..512)
        .map(|b| {
            let th = if b % 8 == 7 { 1e6 } else { dev.legs[0].theta_max };
            let mut lane = |r: f64| f64x4::new(std::array::from_fn(|_| sym(r)));
            [
                [lane(th), lane(th), lane(th)],
                [lane(10.0), lane(10.0), lane(10.0)],
                [lane(1000.0), lane(1000.0), lane(1000.0)],
                [lane(1.0), lane(1.0), lane(1.0)],
            ]
        })
        .collect();
    let mut runs: Vec<(Kernel, Vec<u64>)> = vec![];
    each_kernel(|k| {
        let mut bits = vec![];
        for [th, dth, ddth, f] in &blocks {
            let tau = dynamics::inverse_dynamics_x4(&dev, th, dth, ddth, f, true);
            let ddq = dynamics::forward_dynamics_x4(&dev, th, dth, &tau, f, true);
            let m = dynamics::mass_matrix_x4(&dev, th);
            for v in tau.iter().chain(&ddq).chain(m.iter().flatten()) {
                // Any NaN as one (a NaN's payload depends on the operands' order, which
                // vectorised code may swap): the states outside the workspace give NaN.
                bits.extend(v.as_array().iter().map(|x| if x.is_nan() { u64::MAX } else { x.to_bits() }));
            }
        }
        runs.push((k, bits));
    });
    for (k, bits) in &runs[1..] {
        let differ = bits.iter().zip(&runs[0].1).filter(|(a, b)| a != b).count();
        assert_eq!(differ, 0, "{} and {} differ in {differ} of {} numbers", k.name(), runs[0].0.name(), bits.len());
    }
    for k in 0..200_000 {
        let x = (k as f64 - 100_000.0) * 1.37e-3;
        let (s, c) = sincos(x);
        assert!((s - x.sin()).abs() <= 2.0 * f64::EPSILON, "sin({x}) = {s}, libm {}", x.sin());
        assert!((c - x.cos()).abs() <= 2.0 * f64::EPSILON, "cos({x}) = {c}, libm {}", x.cos());
    }
    for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let (s, c) = sincos(x);
        assert!(s.is_nan() && c.is_nan(), "sincos({x}) = ({s}, {c})");
    }
    assert_eq!(sincos(-0.0).0.to_bits(), (-0.0f64).to_bits());
}
