//! Single-state calls do not touch the heap (lib.rs: "no heap allocation in single-state
//! calls"): a counting global allocator, per thread so that the test harness's other threads
//! do not disturb the count, measures every call of the public single-state API.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

use crate::common::{asymmetric, random_state, Rng};
use rcube_model::{dynamics, kinematics, leg_reach, poses, statics, wrist, Configuration, Device, Vector3};

struct Counting;

thread_local! {
    // Const-initialised, no destructor: reading it never allocates.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made on this thread while running `f`.
fn allocations<R>(f: impl FnOnce() -> R) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    black_box(f());
    ALLOCATIONS.with(Cell::get) - before
}

fn assert_no_alloc<R>(what: &str, f: impl FnOnce() -> R) {
    let n = allocations(f);
    assert_eq!(n, 0, "{what} allocated {n} time(s)");
}

#[test]
fn the_counter_counts() {
    assert_eq!(allocations(|| 1 + 1), 0);
    assert!(allocations(|| Vec::<f64>::with_capacity(black_box(16))) >= 1);
    assert!(allocations(|| black_box(vec![1u8; 3]).len()) >= 1);
    assert!(allocations(|| format!("{}", black_box(1.5))) >= 1);
    // An error message is formatted on the heap; the error value itself is not.
    let dev = Device::prototype();
    let far = Vector3::new(1.0, 0.233, 0.233);
    assert_no_alloc("inverse kinematics outside the workspace", || kinematics::inverse(&dev, &far).is_err());
    let e = kinematics::inverse(&dev, &far).unwrap_err();
    assert!(allocations(|| e.to_string()) >= 1);
    // And the measurement is per thread: another thread's allocations are not counted here.
    let handle = std::thread::spawn(|| (0..100).map(|k| vec![k; 10]).collect::<Vec<_>>().len());
    assert_no_alloc("idle", || black_box(2.0f64).sqrt());
    assert_eq!(handle.join().unwrap(), 100);
}

fn single_state_calls_do_not_allocate(dev: &Device, seed: u64) {
    let mut rng = Rng::new(seed);
    let states: Vec<_> = (0..50).map(|_| random_state(dev, &mut rng)).collect();
    let readings = Vector3::new(1.2, 2.5, 4.1);
    for s in &states {
        let (th, dth, ddth, f) = (&s.theta, &s.dtheta, &s.ddtheta, &s.force);
        let z = Vector3::zeros();
        assert_no_alloc("Configuration::new", || Configuration::new(dev, th));
        let cfg = Configuration::new(dev, th);
        assert_no_alloc("Configuration::check", || cfg.check(dev).is_ok());
        let p = kinematics::forward(dev, th);
        assert_no_alloc("kinematics::forward", || kinematics::forward(dev, th));
        assert_no_alloc("kinematics::inverse", || kinematics::inverse(dev, &p).unwrap());
        assert_no_alloc("kinematics::jacobian", || kinematics::jacobian(dev, th));
        assert_no_alloc("kinematics::jacobian_diag", || kinematics::jacobian_diag(dev, th));
        assert_no_alloc("kinematics::cartesian_velocity", || kinematics::cartesian_velocity(dev, th, dth));
        assert_no_alloc("kinematics::joint_velocity", || kinematics::joint_velocity(dev, th, dth).unwrap());
        assert_no_alloc("kinematics::cartesian_acceleration", || kinematics::cartesian_acceleration(dev, th, dth, ddth));
        assert_no_alloc("kinematics::joint_acceleration", || kinematics::joint_acceleration(dev, th, dth, ddth).unwrap());
        assert_no_alloc("kinematics::within_limits", || kinematics::within_limits(dev, th));
        assert_no_alloc("kinematics::workspace_corners", || kinematics::workspace_corners(dev));
        assert_no_alloc("statics::gravity_torque", || statics::gravity_torque(dev, th));
        assert_no_alloc("statics::gravity_parts", || statics::gravity_parts(dev, th));
        assert_no_alloc("statics::gravity_parts_at", || statics::gravity_parts_at(dev, &cfg));
        assert_no_alloc("statics::task_torque", || statics::task_torque(dev, th, f));
        assert_no_alloc("statics::static_torque", || statics::static_torque(dev, th, f));
        for gravity in [true, false] {
            assert_no_alloc("dynamics::inverse_dynamics", || dynamics::inverse_dynamics(dev, th, dth, ddth, f, gravity));
            assert_no_alloc("dynamics::inverse_dynamics_at", || dynamics::inverse_dynamics_at(dev, &cfg, dth, ddth, f, gravity));
            assert_no_alloc("dynamics::inverse_dynamics_parts", || {
                dynamics::inverse_dynamics_parts(dev, th, dth, ddth, f, gravity)
            });
            let tau = dynamics::inverse_dynamics(dev, th, dth, ddth, f, gravity);
            assert_no_alloc("dynamics::forward_dynamics", || dynamics::forward_dynamics(dev, th, dth, &tau, f, gravity));
        }
        assert_no_alloc("dynamics::mass_matrix", || dynamics::mass_matrix(dev, th));
        assert_no_alloc("dynamics::mass_matrix_at", || dynamics::mass_matrix_at(dev, &cfg));
        assert_no_alloc("dynamics::bias", || dynamics::bias(dev, th, dth));
        assert_no_alloc("dynamics::kinetic_energy", || dynamics::kinetic_energy(dev, th, dth));
        assert_no_alloc("dynamics::potential_energy", || dynamics::potential_energy(dev, th));
        assert_no_alloc("dynamics::inverse_dynamics (zero state)", || dynamics::inverse_dynamics(dev, &z, &z, &z, &z, true));
        assert_no_alloc("poses::body_poses", || poses::body_poses(dev, th));
        assert_no_alloc("poses::body_poses_at", || poses::body_poses_at(dev, &cfg));
        assert_no_alloc("poses::leg_angles", || poses::leg_angles(dev, th));
        let q = wrist::joint_angles(dev, &readings);
        assert_no_alloc("wrist::joint_angles", || wrist::joint_angles(dev, &readings));
        assert_no_alloc("wrist::readings", || wrist::readings(dev, &q));
        assert_no_alloc("wrist::handle_rotation", || wrist::handle_rotation(dev, &q));
        assert_no_alloc("wrist::handle_quaternion", || wrist::handle_quaternion(dev, &q));
    }
    for i in 0..3 {
        assert_no_alloc("leg_reach", || leg_reach(dev, i).min);
    }
    // The error paths too (the error values are plain data).
    let out = dev.workspace_center() + Vector3::new(0.0, 0.5, 0.0);
    assert_no_alloc("kinematics::inverse (outside)", || kinematics::inverse(dev, &out).is_err());
    // Leg 1 stretched beyond l4 + l5: cos θ_1 = −1 and W_2, W_3 at their largest.
    let h = std::f64::consts::FRAC_PI_2;
    let far = Vector3::new(2.0 * h, h, h);
    let cfg = Configuration::new(dev, &far);
    assert_no_alloc("Configuration::check (leg out of reach)", || cfg.check(dev).is_err());
    assert!(cfg.check(dev).is_err());
}

#[test]
fn prototype_single_state_calls_do_not_allocate() {
    single_state_calls_do_not_allocate(&Device::prototype(), 1);
}

#[test]
fn asymmetric_single_state_calls_do_not_allocate() {
    single_state_calls_do_not_allocate(&asymmetric(), 2);
}
