//! Properties the model must have on random states over the whole workspace (MODEL.md §6),
//! beyond the ten reference vectors: power balance, M symmetric positive definite and
//! consistent with the inverse dynamics, forward/inverse dynamics inverse of each other,
//! cyclic leg symmetry, kinematic round trips and derivatives, gravity torque = ∂V/∂θ, eq. (2),
//! and the same on a device whose three legs differ and on other base orientations.

use crate::common::{asymmetric, asymmetric_toml, d8, inf, random_state, random_theta, reoriented, Rng, State};
use rcube_model::{dynamics, kinematics, statics, Configuration, Device, Matrix3, ModelError, Vector3};

const N_STATES: usize = 500;

// ---------------------------------------------------------------------------------------------
// Smooth trajectories θ_i(t) = θ0_i + A_i sin(ω_i t + φ_i), inside the joint limits, with
// |θ̇| ≤ 10 rad/s and |θ̈| ≤ 1000 rad/s².

#[derive(Clone, Copy, Debug)]
struct Traj {
    th0: Vector3<f64>,
    amp: Vector3<f64>,
    w: Vector3<f64>,
    ph: Vector3<f64>,
}

impl Traj {
    fn random(dev: &Device, rng: &mut Rng) -> Traj {
        let mut t = Traj { th0: Vector3::zeros(), amp: Vector3::zeros(), w: Vector3::zeros(), ph: Vector3::zeros() };
        for i in 0..3 {
            let tm = dev.legs[i].theta_max;
            t.th0[i] = rng.sym(0.8 * tm);
            t.amp[i] = rng.uniform(0.05, tm - t.th0[i].abs());
            let wmax = (10.0 / t.amp[i]).min((1000.0 / t.amp[i]).sqrt());
            t.w[i] = rng.uniform(2.0, wmax);
            t.ph[i] = rng.sym(std::f64::consts::PI);
        }
        t
    }
    fn theta(&self, t: f64) -> Vector3<f64> {
        Vector3::from_fn(|i, _| self.th0[i] + self.amp[i] * (self.w[i] * t + self.ph[i]).sin())
    }
    fn dtheta(&self, t: f64) -> Vector3<f64> {
        Vector3::from_fn(|i, _| self.amp[i] * self.w[i] * (self.w[i] * t + self.ph[i]).cos())
    }
    fn ddtheta(&self, t: f64) -> Vector3<f64> {
        Vector3::from_fn(|i, _| -self.amp[i] * self.w[i] * self.w[i] * (self.w[i] * t + self.ph[i]).sin())
    }
    /// A step for the 8th-order stencil: 1/100 of the fastest joint's radian period.
    fn step(&self) -> f64 {
        0.01 / self.w.max()
    }
}

#[test]
fn trajectories_stay_inside_the_limits() {
    let dev = Device::prototype();
    let mut rng = Rng::new(11);
    for _ in 0..200 {
        let tr = Traj::random(&dev, &mut rng);
        for k in 0..50 {
            let t = k as f64 * 0.02;
            assert!(kinematics::within_limits(&dev, &tr.theta(t)));
            assert!(inf(&tr.dtheta(t)) <= 10.0 * (1.0 + 1e-12));
            assert!(inf(&tr.ddtheta(t)) <= 1000.0 * (1.0 + 1e-12));
        }
    }
}

/// τ·θ̇ = d/dt (T + V) along random trajectories, F = 0, gravity on. dE/dt by an 8th-order
/// central difference; its own error is measured by repeating it with twice the step (the
/// truncation error grows 256×) and must be 10× below the tolerance of the check.
fn power_balance(dev: &Device, seed: u64, n_traj: usize, what: &str) {
    let mut rng = Rng::new(seed);
    let z = Vector3::zeros();
    let (mut worst, mut worst_fd) = (0.0f64, 0.0f64);
    for _ in 0..n_traj {
        let tr = Traj::random(dev, &mut rng);
        let energy = |t: f64| {
            let th = tr.theta(t);
            dynamics::kinetic_energy(dev, &th, &tr.dtheta(t)) + dynamics::potential_energy(dev, &th)
        };
        let ts: Vec<f64> = (0..12).map(|_| rng.uniform(0.0, 1.0)).collect();
        let power: Vec<f64> = ts
            .iter()
            .map(|&t| {
                let tau = dynamics::inverse_dynamics(dev, &tr.theta(t), &tr.dtheta(t), &tr.ddtheta(t), &z, true);
                tau.dot(&tr.dtheta(t))
            })
            .collect();
        let scale = power.iter().fold(0.0f64, |m, p| m.max(p.abs()));
        assert!(scale > 1e-3, "{what}: trajectory {tr:?} has no power to speak of ({scale:e} W)");
        let h = tr.step();
        for (&t, &p) in ts.iter().zip(&power) {
            let de = d8(energy, t, h);
            let de2 = d8(energy, t, 2.0 * h);
            let fd_err = (de - de2).abs() / scale;
            assert!(fd_err < 1e-10, "{what}: the finite difference itself is not accurate enough ({fd_err:e}) on {tr:?}");
            let err = (p - de).abs() / scale;
            assert!(
                err <= 1e-9,
                "{what}: power balance fails at t = {t} on {tr:?}: τ·θ̇ = {p:.15e} W, dE/dt = {de:.15e} W (rel. {err:e})"
            );
            worst = worst.max(err);
            worst_fd = worst_fd.max(fd_err);
        }
    }
    eprintln!("{what}: power balance worst rel. error {worst:.2e} (finite-difference self-check {worst_fd:.2e})");
}

#[test]
fn power_balance_prototype() {
    power_balance(&Device::prototype(), 1, 40, "prototype");
}

#[test]
fn power_balance_asymmetric() {
    power_balance(&asymmetric(), 2, 25, "asymmetric device");
}

#[test]
fn power_balance_reoriented() {
    power_balance(&reoriented(0.7, -0.4, 1.3), 3, 15, "reoriented prototype");
}

// ---------------------------------------------------------------------------------------------
// Mass matrix.

fn mass_matrix_spd(dev: &Device, seed: u64, what: &str) {
    let mut rng = Rng::new(seed);
    // M = diag(shaft inertias) + Σ (positive semidefinite link terms): λ_min ≥ min shaft inertia.
    let floor = dev.legs.iter().map(|k| k.shaft_inertia).fold(f64::INFINITY, f64::min);
    for _ in 0..N_STATES {
        let th = random_theta(dev, &mut rng);
        let m = dynamics::mass_matrix(dev, &th);
        for r in 0..3 {
            for c in 0..3 {
                assert!(m[(r, c)].is_finite());
                assert!((m[(r, c)] - m[(c, r)]).abs() <= 1e-18, "{what}: M not symmetric at θ = {th:?}: {m}");
            }
        }
        assert!(m.cholesky().is_some(), "{what}: Cholesky of M fails at θ = {th:?}: {m}");
        let lmin = m.symmetric_eigen().eigenvalues.min();
        assert!(lmin > 0.0, "{what}: M not positive definite at θ = {th:?}: λ_min = {lmin:e}");
        assert!(lmin >= floor * (1.0 - 1e-12), "{what}: λ_min(M) = {lmin:e} below the shaft inertia {floor:e} at θ = {th:?}");
        // The mass matrix at a configuration and at θ agree, and ½ θ̇ᵀ M θ̇ is the kinetic energy.
        assert_eq!(m, dynamics::mass_matrix_at(dev, &Configuration::new(dev, &th)));
    }
}

#[test]
fn mass_matrix_symmetric_positive_definite() {
    mass_matrix_spd(&Device::prototype(), 21, "prototype");
    mass_matrix_spd(&asymmetric(), 22, "asymmetric device");
}

/// τ(θ, θ̇, θ̈) − τ(θ, θ̇, 0) = M θ̈, with gravity and force on and off.
fn acceleration_is_linear_through_m(dev: &Device, seed: u64, what: &str) {
    let mut rng = Rng::new(seed);
    let z = Vector3::zeros();
    for _ in 0..N_STATES {
        let s = random_state(dev, &mut rng);
        let m = dynamics::mass_matrix(dev, &s.theta);
        let mdd = m * s.ddtheta;
        for (force, gravity) in [(z, false), (s.force, true), (s.force, false), (z, true)] {
            let t1 = dynamics::inverse_dynamics(dev, &s.theta, &s.dtheta, &s.ddtheta, &force, gravity);
            let t0 = dynamics::inverse_dynamics(dev, &s.theta, &s.dtheta, &z, &force, gravity);
            let scale = inf(&t1).max(inf(&t0)).max(inf(&mdd));
            let err = inf(&(t1 - t0 - mdd)) / scale;
            assert!(err <= 1e-12, "{what}: τ(θ̈) − τ(0) ≠ M θ̈ (rel. {err:e}, gravity {gravity}) at {s:?}");
        }
    }
}

#[test]
fn inverse_dynamics_minus_bias_is_m_times_acceleration() {
    acceleration_is_linear_through_m(&Device::prototype(), 31, "prototype");
    acceleration_is_linear_through_m(&asymmetric(), 32, "asymmetric device");
}

/// h = bias(θ, θ̇) = inverse dynamics at θ̈ = 0 without gravity and force; it is quadratic in
/// θ̇ (no velocity-linear term: no friction), the full inverse dynamics is the sum of its parts
/// (M θ̈ + h + τ_g + Jᵀ F), and `inverse_dynamics_parts` splits it consistently.
fn decomposition(dev: &Device, seed: u64, what: &str) {
    let mut rng = Rng::new(seed);
    let z = Vector3::zeros();
    for _ in 0..N_STATES {
        let s = random_state(dev, &mut rng);
        let h = dynamics::bias(dev, &s.theta, &s.dtheta);
        assert_eq!(h, dynamics::inverse_dynamics(dev, &s.theta, &s.dtheta, &z, &z, false));
        assert_eq!(dynamics::bias(dev, &s.theta, &z), z, "{what}: h(θ, 0) ≠ 0");
        let k = 2.5;
        let hk = dynamics::bias(dev, &s.theta, &(s.dtheta * k));
        assert!(inf(&(hk - h * (k * k))) <= 1e-13 * inf(&hk), "{what}: h not quadratic in θ̇ at {s:?}");
        let hm = dynamics::bias(dev, &s.theta, &(-s.dtheta));
        assert!(inf(&(hm - h)) <= 1e-13 * inf(&h), "{what}: h(−θ̇) ≠ h(θ̇) at {s:?}");

        let m = dynamics::mass_matrix(dev, &s.theta);
        let tg = statics::gravity_torque(dev, &s.theta);
        let tf = statics::task_torque(dev, &s.theta, &s.force);
        let tau = dynamics::inverse_dynamics(dev, &s.theta, &s.dtheta, &s.ddtheta, &s.force, true);
        let sum = m * s.ddtheta + h + tg + tf;
        assert!(inf(&(tau - sum)) <= 1e-12 * inf(&tau), "{what}: τ ≠ Mθ̈ + h + τ_g + JᵀF at {s:?}");
        // Quasi-static: τ = τ_g + Jᵀ F.
        let qs = dynamics::inverse_dynamics(dev, &s.theta, &z, &z, &s.force, true);
        let st = statics::static_torque(dev, &s.theta, &s.force);
        assert!(inf(&(qs - st)) <= 1e-13 * inf(&qs), "{what}: quasi-static inverse dynamics ≠ τ_g + JᵀF at {s:?}");
        assert_eq!(st, tg + tf);
        // Jᵀ F with J = diag(l1 cos θ).
        let j = kinematics::jacobian(dev, &s.theta);
        assert!(inf(&(j.transpose() * s.force - tf)) <= 1e-16);

        let parts = dynamics::inverse_dynamics_parts(dev, &s.theta, &s.dtheta, &s.ddtheta, &s.force, true);
        assert!(inf(&(parts.total - tau)) <= 1e-12 * inf(&tau), "{what}: parts total ≠ inverse dynamics at {s:?}");
        assert!(inf(&(parts.gravity.total - tg)) <= 1e-15, "{what}: parts' gravity ≠ gravity torque");
        assert!(inf(&(parts.task - tf)) <= 1e-15, "{what}: parts' task ≠ Jᵀ F");
        let motion = parts.lagrangian + parts.newton_euler;
        assert!(inf(&(motion - m * s.ddtheta - h)) <= 1e-12 * inf(&motion), "{what}: T_d1 + T_d2 ≠ Mθ̈ + h at {s:?}");
        let no_g = dynamics::inverse_dynamics_parts(dev, &s.theta, &s.dtheta, &s.ddtheta, &s.force, false);
        assert_eq!(no_g.gravity.total, z);
        assert!(inf(&(no_g.total - (motion + tf))) <= 1e-15);
    }
}

#[test]
fn bias_and_torque_decomposition() {
    decomposition(&Device::prototype(), 41, "prototype");
    decomposition(&asymmetric(), 42, "asymmetric device");
}

fn forward_inverts_inverse(dev: &Device, seed: u64, what: &str) {
    let mut rng = Rng::new(seed);
    let z = Vector3::zeros();
    for _ in 0..N_STATES {
        let s = random_state(dev, &mut rng);
        for (force, gravity) in [(s.force, true), (z, false), (s.force, false), (z, true)] {
            let tau = dynamics::inverse_dynamics(dev, &s.theta, &s.dtheta, &s.ddtheta, &force, gravity);
            let dd = dynamics::forward_dynamics(dev, &s.theta, &s.dtheta, &tau, &force, gravity);
            let err = inf(&(dd - s.ddtheta)) / inf(&s.ddtheta);
            assert!(
                err <= 1e-9,
                "{what}: forward dynamics does not recover θ̈ (rel. {err:e}, gravity {gravity}) at {s:?}: {dd:?}"
            );
        }
    }
}

#[test]
fn forward_dynamics_inverts_inverse_dynamics() {
    forward_inverts_inverse(&Device::prototype(), 51, "prototype");
    forward_inverts_inverse(&asymmetric(), 52, "asymmetric device");
}

// ---------------------------------------------------------------------------------------------
// Cyclic symmetry of the prototype.
//
// Leg i is built on the triad (U_i, U_{i+1}, U_{i+2}) and sees (θ_i, W_{i+1}, W_{i+2}). With
// θ'_k = θ_{σ(k)}, σ(k) = k − 1 (mod 3), i.e. θ' = (θ3, θ1, θ2), leg k of the primed state sees
// (θ_{k−1}, W_k, W_{k+1}): exactly what leg k − 1 sees in the original state. As all legs are
// equal and g(R) ∝ (1, 1, 1), τ'_k = τ_{k−1}: the torques permute the same way, and
// M'[i][j] = M[σ(i)][σ(j)].

const SIGMA: [usize; 3] = [2, 0, 1];

fn perm(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::from_fn(|k, _| v[SIGMA[k]])
}

#[test]
fn cyclic_leg_symmetry_of_the_prototype() {
    let dev = Device::prototype();
    // The precondition: g(R) = −(g/√3)(1, 1, 1).
    let g3 = Vector3::repeat(-9.81 / 3f64.sqrt());
    assert!(inf(&(dev.gravity_r - g3)) <= 1e-14, "g(R) = {:?}", dev.gravity_r);
    assert!(perm(&Vector3::new(1.0, 2.0, 3.0)) == Vector3::new(3.0, 1.0, 2.0));
    let mut rng = Rng::new(61);
    let z = Vector3::zeros();
    for _ in 0..N_STATES {
        let s = random_state(&dev, &mut rng);
        let p = State { theta: perm(&s.theta), dtheta: perm(&s.dtheta), ddtheta: perm(&s.ddtheta), force: perm(&s.force) };
        for (force, fp, gravity) in [(s.force, p.force, true), (z, z, false)] {
            let tau = dynamics::inverse_dynamics(&dev, &s.theta, &s.dtheta, &s.ddtheta, &force, gravity);
            let taup = dynamics::inverse_dynamics(&dev, &p.theta, &p.dtheta, &p.ddtheta, &fp, gravity);
            let err = inf(&(taup - perm(&tau))) / inf(&tau);
            assert!(err <= 1e-13, "inverse dynamics not cyclic (rel. {err:e}): τ = {tau:?}, τ' = {taup:?} at {s:?}");
        }
        let tg = statics::gravity_torque(&dev, &s.theta);
        let tgp = statics::gravity_torque(&dev, &p.theta);
        assert!(inf(&(tgp - perm(&tg))) <= 1e-13 * inf(&tg), "gravity torque not cyclic: {tg:?} vs {tgp:?}");
        let m = dynamics::mass_matrix(&dev, &s.theta);
        let mp = dynamics::mass_matrix(&dev, &p.theta);
        let m_sigma = Matrix3::from_fn(|i, j| m[(SIGMA[i], SIGMA[j])]);
        assert!((mp - m_sigma).amax() <= 1e-13 * m.amax(), "mass matrix not cyclic: M = {m}, M' = {mp}");
        // And the legs' angles move with them.
        let a = rcube_model::poses::leg_angles(&dev, &s.theta);
        let ap = rcube_model::poses::leg_angles(&dev, &p.theta);
        for k in 0..3 {
            assert!((ap[k].0 - a[SIGMA[k]].0).abs() <= 1e-13 && (ap[k].1 - a[SIGMA[k]].1).abs() <= 1e-13);
        }
    }
}

#[test]
fn asymmetric_device_is_not_cyclic() {
    // The counterpart of the symmetry test: it is not vacuous, a device with different legs
    // breaks it (so the permutation above does test something).
    let dev = asymmetric();
    let th = Vector3::new(0.3, -0.2, 0.5);
    let tg = statics::gravity_torque(&dev, &th);
    let tgp = statics::gravity_torque(&dev, &perm(&th));
    assert!(inf(&(tgp - perm(&tg))) > 1e-6 * inf(&tg));
}

// ---------------------------------------------------------------------------------------------
// Kinematics.

fn half_side(dev: &Device, i: usize) -> f64 {
    dev.params.legs[i].l1 * dev.legs[i].theta_max.sin()
}

fn kinematic_round_trips(dev: &Device, seed: u64, what: &str) {
    let mut rng = Rng::new(seed);
    for _ in 0..N_STATES {
        // A point uniform over the cube: FK(IK(p)) = p.
        let p = Vector3::from_fn(|i, _| dev.params.legs[i].s + rng.sym(half_side(dev, i)));
        let th = kinematics::inverse(dev, &p).unwrap_or_else(|e| panic!("{what}: IK of {p:?} inside the cube: {e}"));
        assert!(kinematics::within_limits(dev, &th));
        let back = kinematics::forward(dev, &th);
        assert!(inf(&(back - p)) <= 1e-15, "{what}: FK∘IK ≠ id at {p:?}: {back:?}");
        // θ uniform over the limits: IK(FK(θ)) = θ; FK agrees with the configuration's wrist
        // (to an ulp or so: the two may use different sine routines).
        let th = random_theta(dev, &mut rng);
        let w = kinematics::forward(dev, &th);
        assert!(inf(&(w - Configuration::new(dev, &th).wrist)) <= 1e-16, "{what}: FK ≠ configuration's wrist at {th:?}");
        let back = kinematics::inverse(dev, &w).unwrap_or_else(|e| panic!("{what}: IK of FK({th:?}): {e}"));
        assert!(inf(&(back - th)) <= 1e-12, "{what}: IK∘FK ≠ id at {th:?}: {back:?}");
    }
}

#[test]
fn forward_and_inverse_kinematics_round_trip() {
    kinematic_round_trips(&Device::prototype(), 71, "prototype");
    kinematic_round_trips(&asymmetric(), 72, "asymmetric device");
}

#[test]
fn inverse_kinematics_outside_the_workspace_is_an_error() {
    for dev in [Device::prototype(), asymmetric()] {
        let c = dev.workspace_center();
        for axis in 0..3 {
            for sign in [-1.0, 1.0] {
                for beyond in [1e-9, 1e-6, 0.01] {
                    let mut p = c + Vector3::new(0.004, -0.007, 0.011);
                    p[axis] = c[axis] + sign * (half_side(&dev, axis) + beyond);
                    match kinematics::inverse(&dev, &p) {
                        Err(e @ ModelError::OutsideWorkspace { axis: a, .. }) => {
                            assert_eq!(a, axis + 1, "wrong axis named for {p:?}");
                            let msg = e.to_string();
                            let pt = format!("({:.6}, {:.6}, {:.6}) mm", p[0] * 1e3, p[1] * 1e3, p[2] * 1e3);
                            assert!(msg.contains(&pt), "message {msg:?} does not name the point {pt}");
                            assert!(msg.contains(&format!("U{} coordinate", axis + 1)), "message {msg:?} does not name the axis");
                            assert!(msg.contains("outside the workspace"), "{msg}");
                        }
                        other => panic!("IK of {p:?} ({beyond} m beyond axis {}): {other:?}", axis + 1),
                    }
                }
            }
        }
        // A non-finite point is an error too, not a NaN angle.
        let mut p = c;
        p[1] = f64::NAN;
        assert!(matches!(kinematics::inverse(&dev, &p), Err(ModelError::NotFinite { .. })));
        // The corners are reachable and land on the joint limits.
        for (k, corner) in kinematics::workspace_corners(&dev).iter().enumerate() {
            let th = kinematics::inverse(&dev, corner).unwrap_or_else(|e| panic!("corner {k} {corner:?}: {e}"));
            for i in 0..3 {
                let want = if (k >> i) & 1 == 1 { dev.legs[i].theta_max } else { -dev.legs[i].theta_max };
                assert!((th[i] - want).abs() <= 1e-12, "corner {k}: θ_{} = {} ≠ {want}", i + 1, th[i]);
                assert!(((corner[i] - c[i]).abs() - half_side(&dev, i)).abs() <= 1e-16, "corner {k} is not on the cube's face");
            }
            assert!(inf(&(kinematics::forward(&dev, &th) - corner)) <= 1e-15);
        }
    }
}

#[test]
fn jacobian_matches_finite_differences_of_forward_kinematics() {
    for (dev, seed) in [(Device::prototype(), 81), (asymmetric(), 82)] {
        let mut rng = Rng::new(seed);
        for _ in 0..N_STATES {
            let th = random_theta(&dev, &mut rng);
            let j = kinematics::jacobian(&dev, &th);
            assert_eq!(j.diagonal(), kinematics::jacobian_diag(&dev, &th));
            for c in 0..3 {
                let col = d8(
                    |x| {
                        let mut t = th;
                        t[c] = x;
                        kinematics::forward(&dev, &t)
                    },
                    th[c],
                    1e-3,
                );
                for r in 0..3 {
                    assert!((j[(r, c)] - col[r]).abs() <= 1e-12, "J[{r},{c}] = {} vs FD {} at {th:?}", j[(r, c)], col[r]);
                }
            }
        }
    }
}

#[test]
fn velocity_and_acceleration_maps() {
    for (dev, seed) in [(Device::prototype(), 91), (asymmetric(), 92)] {
        let mut rng = Rng::new(seed);
        for _ in 0..N_STATES {
            let s = random_state(&dev, &mut rng);
            let v = kinematics::cartesian_velocity(&dev, &s.theta, &s.dtheta);
            assert!(inf(&(v - kinematics::jacobian(&dev, &s.theta) * s.dtheta)) <= 1e-16);
            let dth = kinematics::joint_velocity(&dev, &s.theta, &v).unwrap();
            assert!(inf(&(dth - s.dtheta)) <= 1e-13 * inf(&s.dtheta), "joint_velocity∘cartesian_velocity at {s:?}");
            let v2 = rng.sym3(0.5);
            let back = kinematics::cartesian_velocity(&dev, &s.theta, &kinematics::joint_velocity(&dev, &s.theta, &v2).unwrap());
            assert!(inf(&(back - v2)) <= 1e-16, "cartesian_velocity∘joint_velocity at {s:?}");

            let a = kinematics::cartesian_acceleration(&dev, &s.theta, &s.dtheta, &s.ddtheta);
            let ddth = kinematics::joint_acceleration(&dev, &s.theta, &s.dtheta, &a).unwrap();
            let scale = inf(&s.ddtheta).max(inf(&s.dtheta).powi(2));
            assert!(inf(&(ddth - s.ddtheta)) <= 1e-13 * scale, "joint_acceleration∘cartesian_acceleration at {s:?}");
            let a2 = rng.sym3(50.0);
            let back = kinematics::cartesian_acceleration(
                &dev,
                &s.theta,
                &s.dtheta,
                &kinematics::joint_acceleration(&dev, &s.theta, &s.dtheta, &a2).unwrap(),
            );
            assert!(inf(&(back - a2)) <= 1e-13 * inf(&a2).max(1.0), "cartesian_acceleration∘joint_acceleration at {s:?}");
        }
        // Ẅ = d/dt (J(θ) θ̇) and Ẇ = d/dt FK(θ) along trajectories.
        for _ in 0..40 {
            let tr = Traj::random(&dev, &mut rng);
            let h = tr.step();
            for _ in 0..5 {
                let t = rng.uniform(0.0, 1.0);
                let a = kinematics::cartesian_acceleration(&dev, &tr.theta(t), &tr.dtheta(t), &tr.ddtheta(t));
                let fd = d8(|x| kinematics::cartesian_velocity(&dev, &tr.theta(x), &tr.dtheta(x)), t, h);
                assert!(inf(&(a - fd)) <= 1e-9 * inf(&a), "Ẅ vs FD of Ẇ: {a:?} vs {fd:?} on {tr:?}");
                let v = kinematics::cartesian_velocity(&dev, &tr.theta(t), &tr.dtheta(t));
                let fd = d8(|x| kinematics::forward(&dev, &tr.theta(x)), t, h);
                assert!(inf(&(v - fd)) <= 1e-9 * inf(&v), "Ẇ vs FD of W: {v:?} vs {fd:?} on {tr:?}");
            }
        }
    }
}

#[test]
fn configuration_is_assembled_over_the_workspace() {
    for (dev, seed) in [(Device::prototype(), 95), (asymmetric(), 96)] {
        let mut rng = Rng::new(seed);
        for _ in 0..N_STATES {
            let th = random_theta(&dev, &mut rng);
            let cfg = Configuration::new(&dev, &th);
            cfg.check(&dev).unwrap();
            for i in 0..3 {
                let lp = &cfg.legs[i];
                let l = dev.leg(i);
                // The chain closes: p3 + l4 e4 + l5 e5 = p5, |e| = 1, on the elbow branch.
                assert!((lp.p3 + l.l4 * lp.e4 + l.l5 * lp.e5 - lp.p5).amax() <= 1e-15);
                assert!((lp.e4.norm() - 1.0).abs() <= 1e-14 && (lp.e5.norm() - 1.0).abs() <= 1e-14);
                assert!(lp.sin_a2 > 0.0 && rcube_model::leg::cross(lp.e4, lp.e5) > 0.0);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Statics: τ_g = ∂V/∂θ.

fn gravity_is_gradient_of_potential(dev: &Device, seed: u64, what: &str) {
    let mut rng = Rng::new(seed);
    let mut worst = 0.0f64;
    for _ in 0..200 {
        let th = random_theta(dev, &mut rng);
        let tg = statics::gravity_torque(dev, &th);
        let grad = |h: f64| {
            Vector3::from_fn(|c, _| {
                d8(
                    |x| {
                        let mut t = th;
                        t[c] = x;
                        dynamics::potential_energy(dev, &t)
                    },
                    th[c],
                    h,
                )
            })
        };
        let (g1, g2) = (grad(1e-3), grad(2e-3));
        let scale = inf(&tg);
        assert!(inf(&(g1 - g2)) <= 1e-10 * scale, "{what}: FD of V not converged at {th:?}");
        let err = inf(&(tg - g1)) / scale;
        assert!(err <= 1e-9, "{what}: τ_g ≠ ∂V/∂θ at {th:?}: {tg:?} vs {g1:?} (rel. {err:e})");
        worst = worst.max(err);

        let parts = statics::gravity_parts(dev, &th);
        assert_eq!(parts.total, tg);
        let sum = parts.platform_and_legs_normal + parts.legs_in_plane + parts.parallelograms;
        assert!(inf(&(sum - parts.total)) <= 1e-16, "{what}: gravity parts do not sum to the total");
    }
    eprintln!("{what}: τ_g vs ∂V/∂θ worst rel. error {worst:.2e}");
}

#[test]
fn gravity_torque_is_gradient_of_potential_energy() {
    gravity_is_gradient_of_potential(&Device::prototype(), 101, "prototype");
    gravity_is_gradient_of_potential(&reoriented(0.3, 1.1, -0.4), 102, "reoriented (0.3, 1.1, −0.4)");
    gravity_is_gradient_of_potential(&reoriented(-2.0, 0.2, 2.5), 103, "reoriented (−2.0, 0.2, 2.5)");
    gravity_is_gradient_of_potential(&asymmetric(), 104, "asymmetric device");
}

#[test]
fn reoriented_base_changes_gravity_in_r() {
    // The reoriented devices used above really have another g(R): the test of the general form
    // of eq. (17) is not the symmetric case again.
    let d = reoriented(0.3, 1.1, -0.4);
    assert!((d.gravity_r.norm() - 9.81).abs() <= 1e-14);
    assert!((d.gravity_r[0] - d.gravity_r[1]).abs() > 1.0 && (d.gravity_r[1] - d.gravity_r[2]).abs() > 0.1);
    // C(W,R) is a rotation, and g(R) = C(W,R)ᵀ (0, 0, −g).
    assert!((d.c_wr.transpose() * d.c_wr - Matrix3::identity()).amax() <= 1e-15);
    assert!(inf(&(d.c_wr.transpose() * Vector3::new(0.0, 0.0, -9.81) - d.gravity_r)) <= 1e-15);
}

#[test]
#[allow(clippy::approx_constant)] // MODEL.md §1's six-digit axes, 0.707107 among them
fn prototype_gravity_loads_the_three_actuators_equally() {
    let dev = Device::prototype();
    // The device axes in W (MODEL.md §1) and g(R) = −(g/√3)(1, 1, 1).
    let u = [(0.816497, 0.0, 0.577350), (-0.408248, 0.707107, 0.577350), (-0.408248, -0.707107, 0.577350)];
    for (i, (x, y, z)) in u.iter().enumerate() {
        assert!(inf(&(dev.c_wr.column(i) - Vector3::new(*x, *y, *z))) <= 1e-6);
    }
    assert!(inf(&(dev.gravity_r + Vector3::repeat(9.81 / 3f64.sqrt()))) <= 1e-14);
    let parts = statics::gravity_parts(&dev, &Vector3::zeros());
    let n = parts.platform_and_legs_normal;
    assert!(n[0] > 0.0, "holding the platform up takes positive torque at θ = 0: {n:?}");
    assert!((n[0] - n[1]).abs() <= 1e-15 * n[0].abs() && (n[1] - n[2]).abs() <= 1e-15 * n[0].abs(), "{n:?}");
    // −(GTM + m4 + m5) g_i l1 cos 0.
    let want = (0.1405 + 0.0441 + 0.0613) * 9.81 / 3f64.sqrt() * 0.065;
    assert!((n[0] - want).abs() <= 1e-15, "{} vs {want}", n[0]);
    let t = parts.total;
    assert!((t[0] - t[1]).abs() <= 1e-14 * t[0].abs() && (t[1] - t[2]).abs() <= 1e-14 * t[0].abs(), "{t:?}");
}

// ---------------------------------------------------------------------------------------------
// Eq. (2).

#[test]
fn crank_length_and_total_sweep() {
    let tt = kinematics::total_sweep(0.120, 0.065);
    assert!((tt.to_degrees() - 134.76).abs() <= 0.005, "θ_T = {}°", tt.to_degrees());
    assert!((tt - 2.0 * (60.0f64 / 65.0).asin()).abs() <= 1e-15);
    assert!((kinematics::link_length(0.120, tt) - 0.065).abs() <= 1e-15);
    let l = kinematics::link_length(0.120, 134.76f64.to_radians());
    assert!((l - 0.065).abs() <= 1e-6, "l1 = {l}");
    let dev = Device::prototype();
    assert!((2.0 * dev.legs[0].theta_max - tt).abs() <= 1e-15);
    let mut rng = Rng::new(111);
    for _ in 0..100 {
        let side = rng.uniform(0.01, 0.3);
        let tt = rng.uniform(0.1, 3.0);
        let l = kinematics::link_length(side, tt);
        assert!((kinematics::total_sweep(side, l) - tt).abs() <= 1e-12 * tt.max(1.0) / (0.5 * tt).cos().abs().max(1e-3));
    }
    assert!(kinematics::total_sweep(0.2, 0.065).is_nan(), "unreachable side");
}

// ---------------------------------------------------------------------------------------------
// The asymmetric device really is asymmetric (per-leg tables override [leg]).

#[test]
fn asymmetric_device_file_overrides_per_leg() {
    let dev = asymmetric();
    let p = Device::prototype();
    assert!(asymmetric_toml().contains("[leg2]"));
    assert_eq!(dev.leg(1).m4, 0.060);
    assert!((dev.leg(1).l4 - 0.100).abs() <= 1e-16 && (dev.leg(1).s - 0.240).abs() <= 1e-16);
    assert_eq!(dev.leg(1).coupler_joint, [0.035, 0.125]);
    assert!((dev.leg(2).l1 - 0.070).abs() <= 1e-16);
    assert_eq!(dev.leg(0).l4, p.leg(0).l4);
    assert_eq!(dev.leg(1).l5, p.leg(1).l5);
    assert_ne!(dev.legs[0], dev.legs[2]);
    assert!((dev.gravity_r[0] - dev.gravity_r[1]).abs() > 0.1);
}

// ---------------------------------------------------------------------------------------------
// The passive wrist (MODEL.md §3b): R_handle = R_z(q4) · R_y(q5) · R_x(q6) in W.

fn rot(axis: usize, q: f64) -> Matrix3<f64> {
    let (s, c) = q.sin_cos();
    match axis {
        0 => Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
        1 => Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
        _ => Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
    }
}

#[test]
fn wrist_orientation() {
    use rcube_model::wrist;
    let dev = Device::prototype();
    // Calibration: q = 68°/unit · (reading − 2.5).
    let q = wrist::joint_angles(&dev, &Vector3::new(2.5, 3.5, 0.5));
    assert!(inf(&(q - Vector3::new(0.0, 68f64.to_radians(), -136f64.to_radians()))) <= 1e-15, "{q:?}");
    assert_eq!(wrist::handle_rotation(&dev, &Vector3::zeros()), Matrix3::identity());
    assert_eq!(wrist::handle_quaternion(&dev, &Vector3::zeros()), [1.0, 0.0, 0.0, 0.0]);
    let mut rng = Rng::new(121);
    for _ in 0..N_STATES {
        let reading = Vector3::from_fn(|_, _| rng.uniform(0.0, 5.0));
        let q = wrist::joint_angles(&dev, &reading);
        assert!(inf(&(wrist::readings(&dev, &q) - reading)) <= 1e-14);
        let r = wrist::handle_rotation(&dev, &q);
        let want = rot(2, q[0]) * rot(1, q[1]) * rot(0, q[2]);
        assert!((r - want).amax() <= 1e-15, "R_handle ≠ R_z R_y R_x at q = {q:?}");
        assert!((r.transpose() * r - Matrix3::identity()).amax() <= 1e-15 && (r.determinant() - 1.0).abs() <= 1e-15);
        // The handle's long axis is its local x: R_x(q6) turns the handle about it.
        let x_axis = r.column(0).into_owned();
        let r2 = wrist::handle_rotation(&dev, &Vector3::new(q[0], q[1], q[2] + 0.3));
        assert!(inf(&(r2.column(0) - x_axis)) <= 1e-15);
        let [w, x, y, z] = wrist::handle_quaternion(&dev, &q);
        assert!(w >= 0.0 && ((w * w + x * x + y * y + z * z) - 1.0).abs() <= 1e-15);
        let from_q = Matrix3::new(
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        );
        assert!((from_q - r).amax() <= 1e-14, "quaternion ≠ rotation at q = {q:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Known defects, kept as reproducers (run with `cargo test -- --ignored`).

#[test]
fn joint_velocity_is_singular_at_ninety_degrees() {
    let dev = Device::prototype();
    let th = Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0);
    let v = Vector3::new(0.1, 0.0, 0.0);
    assert!(matches!(kinematics::joint_velocity(&dev, &th, &v), Err(ModelError::Singular { axis: 1 })));
    assert!(matches!(kinematics::joint_acceleration(&dev, &th, &v, &v), Err(ModelError::Singular { axis: 1 })));
}

#[test]
fn wrist_calibration_recovers_known_gains_and_offsets() {
    use rcube_model::wrist::calibrate;
    let gain = [1.19, -0.87, 1.05];
    let offset = [2.41, 2.62, 2.5];
    let poses: Vec<[f64; 3]> = (0..7)
        .map(|k| {
            let t = k as f64 / 6.0 - 0.5;
            [1.2 * t, -0.8 * t + 0.1 * t * t, 2.0 * t]
        })
        .collect();
    let readings: Vec<[f64; 3]> = poses.iter().map(|q| std::array::from_fn(|j| q[j] / gain[j] + offset[j])).collect();
    let cal = calibrate(&readings, &poses).unwrap();
    for j in 0..3 {
        assert!((cal.gain[j] - gain[j]).abs() < 1e-12, "gain {j}: {}", cal.gain[j]);
        assert!((cal.offset[j] - offset[j]).abs() < 1e-12, "offset {j}: {}", cal.offset[j]);
        assert!(cal.rms_residual[j] < 1e-12);
    }
    // a noisy reading shows in the residual; identical readings cannot give a gain
    let mut noisy = readings.clone();
    noisy[3][1] += 0.01;
    assert!(calibrate(&noisy, &poses).unwrap().rms_residual[1] > 1e-4);
    let flat = vec![[2.5; 3]; 3];
    let err = calibrate(&flat, &poses[..3]).unwrap_err();
    assert!(err.contains("joint 4") && err.contains("same reading"), "{err}");
    assert!(calibrate(&readings[..1], &poses[..1]).unwrap_err().contains("at least 2"));
}
