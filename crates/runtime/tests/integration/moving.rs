//! Moving objects, rendered directly at 10 kHz (no servo loop): no tunnelling of walls, boxes
//! and spheres passing through the handle at up to 2 m/s with pose updates 10 ms apart, the
//! energy a moving wall gives a free mass (against the elastic collision's 2 m u²) and a held
//! handle (½ k d²), friction and damping on the velocity relative to a moving surface, the
//! interpolation between an application's updates, the speed limit on implausible jumps,
//! refusal of bad updates, allocation-free ticks, and motions from scene files.

use std::f64::consts::PI;

use rcube_runtime::render::motion::{q_axis_angle, Path, PoseUpdate, MAX_SPEED};
use rcube_runtime::render::{render, Object, Rendered, Scene, SceneState};
use rcube_runtime::render::{Quaternion, Vector3};

use crate::alloc_counter;
use crate::shapes;
use alloc_counter::counted;
use shapes::mm;

/// The servo period at 10 kHz (s), and an application's update interval (s).
const T: f64 = 1e-4;
const APP: f64 = 0.01;

fn scene(objects: Vec<Object>) -> Scene {
    Scene::new("test", "", objects, Vec::new()).expect("a valid test scene")
}

fn update(offset: Vector3<f64>) -> PoseUpdate {
    PoseUpdate::checked(offset, None, None, MAX_SPEED).expect("a sane update")
}

/// A constant-speed path for a scripted object: from offset 0 at u (m/s) for `secs` (s).
fn glide(u: Vector3<f64>, secs: f64) -> Path {
    Path::Keyframes {
        times: vec![0.0, secs],
        offsets: vec![Vector3::zeros(), u * secs],
        axis: Vector3::new(0.0, 0.0, 1.0),
        angles: vec![0.0, 0.0],
        repeat: false,
    }
}

// ---------------------------------------------------------------------------------------
// No tunnelling

/// An object made at a centre (m).
type Make<'a> = dyn Fn(Vector3<f64>) -> Object + 'a;

/// The handle held still at the origin while object 0 (made where it starts, `start`, m),
/// driven by an application at 100 Hz, passes through it at `speed` (m/s) along `dir`,
/// turning by `turn` (rad about z) over the pass. `check` sees every tick's result with the
/// proxy in the object's rest frame relative to `start`.
fn pass_through(
    obj: impl Fn(Vector3<f64>) -> Object,
    start: Vector3<f64>,
    dir: Vector3<f64>,
    speed: f64,
    turn: f64,
    mut check: impl FnMut(&Rendered, Vector3<f64>),
) {
    let sc = scene(vec![obj(start).driven()]);
    let mut st = SceneState::new(&sc);
    let secs = 2.0 * start.norm() / speed;
    let ticks = (secs / T) as usize + 1000;
    let per_update = (APP / T).round() as usize;
    for k in 0..ticks {
        let t = k as f64 * T;
        if k % per_update == 0 {
            // The application's pose now: the path so far (and it stays at the far end).
            let s = (t / secs).min(1.0);
            let offset = dir * (speed * t.min(secs));
            let q = q_axis_angle(Vector3::z(), turn * s);
            let u = PoseUpdate::checked(offset, Some(q.into_inner()), Some(dir * speed), MAX_SPEED).unwrap();
            assert!(st.drive(&sc, 0, &u, t));
        }
        let r = render(&sc, &mut st, Vector3::zeros(), Vector3::zeros(), t);
        let rest = st.object(0).unwrap().proxy().unwrap() - start;
        check(&r, rest);
    }
}

#[test]
fn walls_boxes_and_spheres_passing_through_the_handle_at_up_to_2_m_s_never_let_the_proxy_through() {
    let k = 500.0;
    for speed in [0.1, 0.5, 1.0, 2.0] {
        // A thin plate (1 mm), a box and a sphere sweeping down through the handle along −z
        // from 30 mm above: seen from them the handle rises through them from below, and the
        // proxy must stay below them, the force pushing the handle down.
        let plate = |c: Vector3<f64>| Object::cuboid(c, mm(Vector3::new(40.0, 40.0, 1.0)), 0.3, k);
        let cube = |c: Vector3<f64>| Object::cuboid(c, mm(Vector3::new(20.0, 20.0, 20.0)), 0.0, k);
        let ball = |c: Vector3<f64>| Object::sphere(c, 0.008, k);
        let shapes: [(&str, &Make<'_>, f64); 3] =
            [("thin plate", &plate, 0.5e-3), ("box", &cube, 10e-3), ("sphere", &ball, 8e-3)];
        for (what, obj, half) in shapes {
            let mut touched = 0;
            pass_through(obj, Vector3::new(0.0, 0.0, 0.03), Vector3::new(0.0, 0.0, -1.0), speed, 0.0, |r, rest| {
                assert!(rest[2] <= -half + 1e-9, "{what} at {speed} m/s: the proxy went through (rest z = {} m)", rest[2]);
                assert!(r.force[2] <= 1e-9, "{what} at {speed} m/s: the force pulls into the surface: {:?}", r.force);
                if r.in_contact {
                    touched += 1;
                    assert!(r.force.dot(&r.normal) >= 0.0);
                }
            });
            assert!(touched > 100, "{what} at {speed} m/s: it did push the handle");
        }
        // A plane (a one-sided wall) coming in along +x from 30 mm on the −x side, facing +x
        // toward the handle.
        let wall = |c: Vector3<f64>| Object::plane(c, Vector3::new(1.0, 0.0, 0.0), k).unwrap();
        pass_through(wall, Vector3::new(-0.03, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0), speed, 0.0, |r, rest| {
            assert!(rest[0] >= -1e-9, "wall at {speed} m/s: the proxy went behind it ({rest:?})");
            assert!(r.force[0] >= -1e-9, "wall at {speed} m/s: the force pulls into it: {:?}", r.force);
        });
    }
}

#[test]
fn a_box_turning_as_it_passes_through_the_handle_keeps_the_proxy_outside_and_pushes_out() {
    let k = 500.0;
    for speed in [0.5, 2.0] {
        let start = Vector3::new(0.0, 0.03, 0.0);
        let obj = |c: Vector3<f64>| Object::cuboid(c, mm(Vector3::new(30.0, 6.0, 6.0)), 0.0, k);
        let shape = obj(start).shape.clone();
        let mut touched = 0;
        pass_through(obj, start, Vector3::new(0.0, -1.0, 0.0), speed, PI / 2.0, |r, rest| {
            assert!(shape.signed_distance(start + rest * 1.0) >= -1e-9, "at {speed} m/s the proxy is inside the box: {rest:?}");
            if r.in_contact {
                touched += 1;
                assert!(r.force.dot(&r.normal) > 0.0, "the force points out of the face");
            }
        });
        assert!(touched > 50, "it did push the handle ({touched} ticks)");
    }
}

#[test]
fn a_pose_jump_far_past_the_handle_moves_the_object_at_the_speed_limit_and_cannot_kick() {
    let k = 500.0;
    let sc = scene(vec![Object::cuboid(mm(Vector3::new(0.0, 0.0, 5.0)), mm(Vector3::new(40.0, 40.0, 1.0)), 0.0, k).driven()]);
    let mut st = SceneState::new(&sc);
    let mut last = 0.0f64;
    for tick in 0..1000 {
        let t = tick as f64 * T;
        if tick == 10 {
            // 50 mm down in one update: through the handle and well past it.
            assert!(st.drive(&sc, 0, &update(Vector3::new(0.0, 0.0, -0.05)), t));
        }
        let r = render(&sc, &mut st, Vector3::zeros(), Vector3::zeros(), t);
        let m = st.object(0).unwrap().motion();
        assert!(m.velocity.norm() <= MAX_SPEED * (1.0 + 1e-9), "moves at {} m/s", m.velocity.norm());
        let f = r.force.norm();
        assert!(f - last <= k * MAX_SPEED * T + 1e-9, "the force jumped by {} N in a tick", f - last);
        last = f;
        assert!(st.object(0).unwrap().proxy().unwrap()[2] <= 4.5e-3 + 1e-9, "the proxy stays below the plate");
    }
}

// ---------------------------------------------------------------------------------------
// Energy

/// A free point mass m (kg) at rest at the origin, hit by `wall` moving at u (m/s) along +x
/// (`drive_it` moves it each tick); semi-implicit Euler at 10 kHz. Returns the mass's final
/// velocity along x.
fn launch(sc: &Scene, m: f64, mut drive_it: impl FnMut(&mut SceneState, f64)) -> f64 {
    let mut st = SceneState::new(sc);
    let (mut x, mut v) = (Vector3::zeros(), Vector3::zeros());
    for tick in 0..3000 {
        let t = tick as f64 * T;
        drive_it(&mut st, t);
        let r = render(sc, &mut st, x, v, t);
        v = Vector3::from_fn(|i, _| v[i] + r.force[i] / m * T);
        x = Vector3::from_fn(|i, _| x[i] + v[i] * T);
    }
    v[0]
}

#[test]
fn a_wall_moving_at_u_launches_a_free_mass_at_2u_with_kinetic_energy_2_m_u_squared() {
    // An elastic wall (no damping) seen from the wall: the mass comes in at u and leaves at u,
    // so at 2u in W. The contact lasts π √(m/k) = 44 ms, 444 ticks; semi-implicit Euler keeps
    // the oscillator's energy to within order (ω T)² = 5·10⁻⁵ (ω = √(k/m) = 70.7 rad/s), so
    // the energy is compared within 10⁻⁴ of 2 m u².
    let (m, k, u) = (0.1, 500.0, 0.5);
    let expected = 2.0 * m * u * u;
    let wall = || Object::plane(Vector3::new(-0.02, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0), k).unwrap();
    let scripted = scene(vec![wall().with_motion(glide(Vector3::new(u, 0.0, 0.0), 1.0))]);
    let driven = scene(vec![wall().driven()]);
    let cases: [(&str, &Scene, bool); 3] = [
        ("scripted", &scripted, false),
        ("driven at 100 Hz with velocities", &driven, true),
        ("driven at 100 Hz", &driven, false),
    ];
    for (what, sc, with_v) in cases {
        let v = launch(sc, m, |st, t| {
            let k = (t / T).round() as usize;
            if sc.objects()[0].is_driven() && k.is_multiple_of(100) {
                let vel = with_v.then_some(Vector3::new(u, 0.0, 0.0));
                st.drive(sc, 0, &PoseUpdate::checked(Vector3::new(u * t, 0.0, 0.0), None, vel, MAX_SPEED).unwrap(), t);
            }
        });
        let e = 0.5 * m * v * v;
        assert!((e - expected).abs() <= 1e-4 * expected, "{what}: leaves at {v} m/s, {e} J against 2 m u² = {expected} J");
    }
}

#[test]
fn a_wall_pushed_into_a_held_handle_by_d_does_the_work_half_k_d_squared() {
    // The handle held at the origin; the wall comes in at 50 mm/s until 4 mm deep. The work
    // the wall does is ∫ F·u dt: with F growing by k u T a tick from 0, the sum over the n =
    // d / (u T) = 800 ticks in contact is ½ k d² (1 − 1/n), within 0.2 % of ½ k d².
    let (k, u, d) = (500.0, 0.05, 0.004);
    let path = Path::Keyframes {
        times: vec![0.0, (0.01 + d) / u, 1.0],
        offsets: vec![Vector3::zeros(), Vector3::new(0.01 + d, 0.0, 0.0), Vector3::new(0.01 + d, 0.0, 0.0)],
        axis: Vector3::new(0.0, 0.0, 1.0),
        angles: vec![0.0; 3],
        repeat: false,
    };
    let sc = scene(vec![Object::plane(Vector3::new(-0.01, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0), k).unwrap().with_motion(path)]);
    let mut st = SceneState::new(&sc);
    let mut work = 0.0;
    let mut last = Vector3::zeros();
    for tick in 0..5000 {
        let t = tick as f64 * T;
        let r = render(&sc, &mut st, Vector3::zeros(), Vector3::zeros(), t);
        work += r.force.dot(&st.object(0).unwrap().motion().velocity) * T;
        last = r.force;
    }
    let expected = 0.5 * k * d * d;
    assert!((last[0] - k * d).abs() < 1e-9, "held {} N deep: k d = {} N", last[0], k * d);
    assert!((work - expected).abs() <= 0.002 * expected, "work {work} J against ½ k d² = {expected} J");
    let n = d / (u * T);
    assert!((work - expected * (1.0 - 1.0 / n)).abs() <= 1e-9 * expected, "work {work} J: the sum is ½ k d² (1 − 1/n)");
}

#[test]
fn a_moving_walls_damping_acts_on_the_velocity_relative_to_the_surface() {
    // A wall with damping b coming in at u into a handle held still: F_n = k δ + b u; a handle
    // moving along with the wall feels no damping.
    let (k, b, u) = (500.0, 2.0, 0.1);
    let wall = Object::plane(Vector3::new(-0.001, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0), k)
        .unwrap()
        .with_damping(b)
        .with_motion(glide(Vector3::new(u, 0.0, 0.0), 1.0));
    let sc = scene(vec![wall]);
    for (what, hand_v) in [("held", 0.0), ("moving with it", u)] {
        let mut st = SceneState::new(&sc);
        for tick in 0..300 {
            let t = tick as f64 * T;
            // Held: the wall reaches it at 10 ms. Moving with it: pressed 1 mm in from 10 ms on.
            let x = match (hand_v == 0.0, t < 0.01) {
                (true, _) => 0.0,
                (false, true) => u * t,
                (false, false) => -0.002 + u * t,
            };
            let r = render(&sc, &mut st, Vector3::new(x, 0.0, 0.0), Vector3::new(hand_v, 0.0, 0.0), t);
            if t > 0.012 {
                let delta = st.object(0).unwrap().motion().offset()[0] - 0.001 - x;
                let want = k * delta + b * (u - hand_v);
                assert!((r.force[0] - want).abs() < 1e-6, "{what} at {t} s: {} N against k δ + b (u − v) = {want} N", r.force[0]);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Friction

#[test]
fn a_surface_sliding_under_a_pressed_handle_drags_it_with_mu_d_n_and_carries_it_when_it_follows() {
    let (k, mu_s, mu_d, u) = (1000.0, 0.6, 0.4, 0.05);
    let n = 2.0;
    // A floor sliding along +x at u; the handle pressed 2 mm into it (N = 2 N) from above.
    let sc = scene(vec![Object::plane(Vector3::zeros(), Vector3::new(0.0, 0.0, 1.0), k)
        .unwrap()
        .with_friction(mu_s, mu_d)
        .with_motion(glide(Vector3::new(u, 0.0, 0.0), 1.0))]);
    let press = |t: f64| 0.001 - 0.03 * t.min(0.1);
    // Held still in x: once the anchor's spring reaches μ_s N it slides, dragging the hand along
    // +x with μ_d N.
    let mut st = SceneState::new(&sc);
    let mut slid = 0;
    for tick in 0..3000 {
        let t = tick as f64 * T;
        let r = render(&sc, &mut st, Vector3::new(0.0, 0.0, press(t)), Vector3::zeros(), t);
        if t > 0.11 {
            assert!((r.force[2] - n).abs() < 1e-9, "the normal force stays k δ: {:?}", r.force);
            assert!(r.force[0] >= -1e-12 && r.force[1].abs() < 1e-12, "friction drags along the surface's motion");
            assert!(r.force[0] <= mu_s * n + 1e-9, "never above μ_s N");
            if r.sliding {
                slid += 1;
                assert!((r.force[0] - mu_d * n).abs() < 1e-9, "slides at μ_d N = {}: {} N", mu_d * n, r.force[0]);
            }
        }
    }
    assert!(slid > 1500, "it slides ({slid} ticks)");
    // Following the surface at u: it sticks, with no tangential force.
    let mut st = SceneState::new(&sc);
    for tick in 0..3000 {
        let t = tick as f64 * T;
        let r = render(&sc, &mut st, Vector3::new(u * t, 0.0, press(t)), Vector3::new(u, 0.0, 0.0), t);
        if t > 0.11 {
            assert!(!r.sliding, "it sticks");
            assert!(r.force[0].abs() < 1e-9 && (r.force[2] - n).abs() < 1e-9, "{:?}", r.force);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Interpolation

/// The pivot offset of driven object 0 over `ticks`, for updates `at(t)` sent every `every`
/// (s), the update's velocity given or not.
fn follow(
    pose: impl Fn(f64) -> Vector3<f64>,
    vel: impl Fn(f64) -> Option<Vector3<f64>>,
    mut every: impl FnMut(usize) -> f64,
    ticks: usize,
) -> Vec<Vector3<f64>> {
    let sc = scene(vec![Object::sphere(Vector3::new(0.0, 0.0, -0.5), 0.01, 100.0).driven()]);
    let mut st = SceneState::new(&sc);
    let mut next = 0.0;
    let mut n = 0;
    (0..ticks)
        .map(|tick| {
            let t = tick as f64 * T;
            if t >= next - 1e-12 {
                st.drive(&sc, 0, &PoseUpdate::checked(pose(t), None, vel(t), MAX_SPEED).unwrap(), t);
                n += 1;
                next = t + every(n);
            }
            render(&sc, &mut st, Vector3::zeros(), Vector3::zeros(), t);
            st.object(0).unwrap().motion().offset()
        })
        .collect()
}

#[test]
fn updates_without_velocity_are_followed_one_interval_late_and_with_velocity_without_delay() {
    let u = Vector3::new(0.2, -0.1, 0.05);
    let at = |t: f64| u * t;
    let late = follow(at, |_| None, |_| APP, 3000);
    let now = follow(at, |_| Some(u), |_| APP, 3000);
    for tick in 300..3000 {
        let t = tick as f64 * T;
        let want = at(t - APP);
        assert!((late[tick] - want).norm() < 1e-9, "at {t} s: {:?}, one interval late: {want:?}", late[tick]);
        assert!((now[tick] - at(t)).norm() < 1e-9, "at {t} s: {:?}, with its velocity: {:?}", now[tick], at(t));
    }
}

#[test]
fn jittery_updates_are_interpolated_without_jumps() {
    // A circle of 20 mm at 1 turn a second sent at 80 to 200 Hz: the rendered pose moves
    // continuously (each tick within the speed limit) and follows the path's chords: within
    // their sag over 40 ms (the measured interval and the next one, 12.5 ms each at most, and
    // where the one before left off), plus half the 0.1 ms sampling of the path here.
    let path = |t: f64| Vector3::new(0.02 * (2.0 * PI * t).cos(), 0.02 * (2.0 * PI * t).sin(), 0.0);
    let mut seed = 7u64;
    let every = move |_| {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        0.005 + 0.0075 * ((seed >> 33) as f64 / (1u64 << 31) as f64)
    };
    let offsets = follow(path, |_| None, every, 20_000);
    let (r, w, window) = (0.02, 2.0 * PI, 0.04);
    let bound = r * (1.0 - (0.5 * w * window).cos()) + 0.5 * r * w * T;
    for (tick, p) in offsets.windows(2).enumerate() {
        let step = (p[1] - p[0]).norm();
        assert!(step <= MAX_SPEED * T * (1.0 + 1e-9), "a jump of {step} m at tick {tick}");
        if tick > 2000 {
            let t = tick as f64 * T;
            let off = (0..=(window / T) as usize).map(|j| (p[0] - path(t - j as f64 * T)).norm()).fold(f64::INFINITY, f64::min);
            assert!(off <= bound, "at {t} s, {off} m off the path's last 40 ms (bound {bound} m)");
        }
    }
}

// ---------------------------------------------------------------------------------------
// Refusals, allocation, scene files

/// What the refusal names; position, orientation, velocity.
type BadUpdate = (&'static str, Vector3<f64>, Option<[f64; 4]>, Option<Vector3<f64>>);

#[test]
fn bad_pose_updates_are_refused_with_what_is_wrong() {
    let bad: [BadUpdate; 7] = [
        ("finite", Vector3::new(f64::NAN, 0.0, 0.0), None, None),
        ("finite", Vector3::new(0.0, f64::INFINITY, 0.0), None, None),
        ("more than 1 m", Vector3::new(2.0, 0.0, 0.0), None, None),
        ("quaternion", Vector3::zeros(), Some([0.0; 4]), None),
        ("quaternion", Vector3::zeros(), Some([f64::NAN, 0.0, 0.0, 1.0]), None),
        ("finite", Vector3::zeros(), None, Some(Vector3::new(0.0, f64::NEG_INFINITY, 0.0))),
        ("faster than", Vector3::zeros(), None, Some(Vector3::new(5.0, 0.0, 0.0))),
    ];
    for (why, p, q, v) in bad {
        let e = PoseUpdate::checked(p, q.map(|[w, x, y, z]| Quaternion::new(w, x, y, z)), v, MAX_SPEED).expect_err(why);
        assert!(e.contains(why), "{p:?} {q:?} {v:?}: {e}");
    }
    // What the state takes: the scene it is bound to, a driven object that is there.
    let sc = scene(vec![Object::sphere(Vector3::zeros(), 0.01, 100.0), Object::sphere(Vector3::zeros(), 0.01, 100.0).driven()]);
    let other = scene(vec![Object::sphere(Vector3::zeros(), 0.01, 100.0).driven()]);
    let mut st = SceneState::new(&sc);
    let u = update(Vector3::new(0.01, 0.0, 0.0));
    assert!(!st.drive(&sc, 0, &u, 0.0), "an object without a driven motion");
    assert!(!st.drive(&sc, 2, &u, 0.0), "no object 2");
    assert!(!st.drive(&other, 0, &u, 0.0), "another scene");
    assert!(!st.drive(&sc, 1, &u, f64::NAN), "a time that is not finite");
    let raw = PoseUpdate { offset: Vector3::new(f64::NAN, 0.0, 0.0), ..u };
    assert!(!st.drive(&sc, 1, &raw, 0.0), "an update not checked");
    assert!(st.drive(&sc, 1, &u, 0.0));
    assert_eq!(st.object(1).unwrap().motion().updates(), 1);
}

#[test]
fn rendering_moving_objects_does_not_allocate() {
    let sc = scene(vec![
        Object::plane(Vector3::new(0.0, 0.0, -0.01), Vector3::new(0.0, 0.0, 1.0), 500.0)
            .unwrap()
            .with_friction(0.5, 0.3)
            .driven(),
        Object::cuboid(Vector3::zeros(), mm(Vector3::new(10.0, 10.0, 10.0)), 0.2, 500.0).with_motion(Path::Periodic {
            amplitude: Vector3::new(0.01, 0.0, 0.005),
            period: 0.5,
            phase: 0.0,
        }),
        Object::sphere(Vector3::zeros(), 0.006, 400.0).with_motion(Path::Keyframes {
            times: vec![0.0, 0.2, 0.4],
            offsets: vec![Vector3::zeros(), Vector3::new(0.0, 0.01, 0.0), Vector3::zeros()],
            axis: Vector3::new(0.0, 0.0, 1.0),
            angles: vec![0.0, 1.0, 0.0],
            repeat: true,
        }),
    ]);
    let mut st = SceneState::new(&sc);
    let mut total = 0;
    let mut contacts = 0;
    for tick in 0..20_000usize {
        let t = tick as f64 * T;
        let x = Vector3::new(0.012 * (7.0 * t).sin(), 0.008 * (5.0 * t).cos(), -0.008 + 0.004 * (3.0 * t).sin());
        let u = update(Vector3::new(0.0, 0.0, 0.004 * (2.0 * t).sin()));
        let (r, n) = counted(|| {
            if tick.is_multiple_of(100) {
                st.drive(&sc, 0, &u, t);
            }
            render(&sc, &mut st, x, Vector3::zeros(), t)
        });
        total += n;
        contacts += r.contacts;
    }
    assert!(contacts > 5000, "the path touches the objects ({contacts})");
    assert_eq!(total, 0, "rendering allocated {total} times");
}

fn load(text: &str) -> Result<Scene, String> {
    Scene::from_toml_str(text, "moving.toml").map_err(|e| e.to_string())
}

const MOVING_FILE: &str = r#"
format_version = 1
name = "moving"

[[object]]
type = "plane"
name = "floor"
point_mm = [0, 0, -10]
normal = [0, 0, 1]
stiffness_n_per_m = 500
motion = { type = "periodic", amplitude_mm = [0, 0, 2], period_s = 0.5 }

[[object]]
type = "box"
name = "lid"
center_mm = [0, 0, 20]
size_mm = [30, 30, 2]
stiffness_n_per_m = 600
motion = { type = "driven", max_speed_mm_s = 500 }

[[object]]
type = "sphere"
center_mm = [20, 0, 0]
radius_mm = 5
stiffness_n_per_m = 400
motion = { type = "keyframes", times_s = [0, 0.5, 1], offsets_mm = [[0, 0, 0], [-10, 0, 0], [0, 0, 0]], repeat = true }
"#;

#[test]
fn a_scene_file_gives_its_objects_names_and_motions_in_its_units() {
    let sc = load(MOVING_FILE).unwrap();
    assert_eq!(sc.object_index("lid"), Some(1));
    assert_eq!(sc.object_index("2"), Some(2));
    assert_eq!(sc.object_index("nothing"), None);
    assert_eq!(sc.object_index("3"), None);
    let o = sc.objects();
    assert_eq!(
        o[0].motion.as_ref().unwrap().path,
        Path::Periodic { amplitude: Vector3::new(0.0, 0.0, 0.002), period: 0.5, phase: 0.0 }
    );
    assert!(o[1].is_driven());
    assert_eq!(o[1].motion.as_ref().unwrap().path, Path::Driven { max_speed: 0.5, max_angular: 4.0 * PI });
    assert_eq!(o[1].motion.as_ref().unwrap().pivot, Vector3::new(0.0, 0.0, 0.02));
    // The keyframed sphere is where its keyframes put it: 5 mm in at 0.25 s (halfway to −10 mm).
    let mut st = SceneState::new(&sc);
    for tick in 0..=2500 {
        render(&sc, &mut st, Vector3::zeros(), Vector3::zeros(), tick as f64 * T);
    }
    let m = st.object(2).unwrap().motion();
    assert!((m.offset()[0] + 0.005).abs() < 1e-12 && (m.velocity[0] + 0.02).abs() < 1e-12, "{m:?}");
}

#[test]
fn bad_motions_in_a_scene_file_are_refused_naming_the_object_and_key() {
    let object = |extra: &str| {
        format!(
            "format_version = 1\nname = \"bad\"\n[[object]]\ntype = \"sphere\"\ncenter_mm = [0, 0, 0]\nradius_mm = 5\nstiffness_n_per_m = 400\n{extra}\n"
        )
    };
    let cases = [
        ("motion = { type = \"spin\" }", "motion.type", "unknown"),
        ("motion = { period_s = 1 }", "motion.type", "missing"),
        ("motion = { type = \"driven\", period_s = 1 }", "motion.period_s", "periodic motion's key"),
        ("motion = { type = \"driven\", max_speed_mm_s = -1 }", "motion.max_speed_mm_s", "positive"),
        ("motion = { type = \"periodic\", amplitude_mm = [100, 0, 0], period_s = 0.1 }", "motion", "at most 2000 mm/s"),
        ("motion = { type = \"periodic\", amplitude_mm = [1, 0, 0] }", "motion.period_s", "missing"),
        (
            "motion = { type = \"keyframes\", times_s = [0.5, 1], offsets_mm = [[0, 0, 0], [1, 0, 0]] }",
            "motion.times_s",
            "at 0 s",
        ),
        (
            "motion = { type = \"keyframes\", times_s = [0, 1, 1], offsets_mm = [[0, 0, 0], [1, 0, 0], [0, 0, 0]] }",
            "motion.times_s[2]",
            "after",
        ),
        ("motion = { type = \"keyframes\", times_s = [0, 1], offsets_mm = [[0, 0, 0]] }", "motion.times_s", "one of each"),
        (
            "motion = { type = \"keyframes\", times_s = [0, 1], offsets_mm = [[0, 0, 0], [2000, 0, 0]] }",
            "motion.offsets_mm[1]",
            "within",
        ),
        (
            "motion = { type = \"keyframes\", times_s = [0, 1], offsets_mm = [[0, 0, 0], [1, 0, 0]], axis = [0, 0, 0] }",
            "motion.axis",
            "zero",
        ),
        ("motion = { type = \"driven\", speed = 1 }", "motion.speed", "unknown field"),
        ("name = \"\"", "name", "give a name"),
    ];
    for (extra, key, why) in cases {
        let e = load(&object(extra)).expect_err(extra);
        assert!(e.contains("object 0 (sphere)") && e.contains(key) && e.contains(why), "{extra}: {e}");
    }
    let twice = format!(
        "{}[[object]]\ntype = \"sphere\"\ncenter_mm = [9, 0, 0]\nradius_mm = 1\nstiffness_n_per_m = 1\nname = \"a\"\n",
        object("name = \"a\"")
    );
    let e = load(&twice).unwrap_err();
    assert!(e.contains("object 1 (sphere)") && e.contains("object 0 has that name"), "{e}");
    let iced = "format_version = 1\nname = \"bad\"\n[[object]]\ntype = \"plane\"\npoint_mm = [0, 0, 0]\nnormal = [0, 0, 1]\nstiffness_n_per_m = 400\n\
                ice = { threshold_n = 1, slide_mm = 5, duration_s = 0.3, direction = [1, 0, 0] }\nmotion = { type = \"driven\" }\n";
    let e = load(iced).unwrap_err();
    assert!(e.contains("object 0 (plane)") && e.contains("motion") && e.contains("either ice or a motion"), "{e}");
}
