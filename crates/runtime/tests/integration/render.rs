//! Haptic rendering, driven directly (no servo loop): scripted device points over time at
//! 10 kHz into `render`. One test per effect: walls (force = k·penetration + damping, along
//! the normal), no tunnelling through thin objects at any speed, box edges and corners, meshes,
//! spheres, stick-slip at μ_s·N, the texture's spectrum, passivity of a push-release cycle,
//! force fields, the ice slide, the passivity check, scene-file errors, allocation-free ticks
//! and the shipped scenes.

use std::f64::consts::PI;

use rcube_model::Device;
use rcube_runtime::render::geometry::unit;
use rcube_runtime::render::geometry::Shape;
use rcube_runtime::render::passivity::{self, PassivityPolicy};
use rcube_runtime::render::Vector3;
use rcube_runtime::render::{render, ForceField, Ice, IcePhase, Object, Rendered, Scene, SceneError, SceneState, Texture};
use rcube_runtime::HandScript;

use crate::alloc_counter;
use crate::common;
use crate::shapes;
use alloc_counter::counted;
use shapes::{mm, octahedron, MM};

// ---------------------------------------------------------------------------------------
// Helpers

/// The servo period at 10 kHz (s).
const T: f64 = 1e-4;

/// Uniform random numbers in [lo, hi) and directions (the tests' splitmix64).
struct Rng(common::SplitMix64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0.unit()
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn dir(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0));
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v * (1.0 / n);
            }
        }
    }
}

fn scene(objects: Vec<Object>, fields: Vec<ForceField>) -> Scene {
    Scene::new("test", "", objects, fields).expect("a valid test scene")
}

fn floor(z_mm: f64, k: f64) -> Object {
    Object::plane(mm(Vector3::new(0.0, 0.0, z_mm)), Vector3::new(0.0, 0.0, 1.0), k).unwrap()
}

/// Drive `render` along x(t) for `n` ticks from tick `k0` (velocity by central difference).
fn drive(
    sc: &Scene,
    st: &mut SceneState,
    k0: usize,
    n: usize,
    x: impl Fn(f64) -> Vector3<f64>,
    mut each: impl FnMut(usize, Vector3<f64>, &Rendered),
) {
    for k in k0..k0 + n {
        let t = k as f64 * T;
        let p = x(t);
        let v = (x(t + 0.5 * T) - x(t - 0.5 * T)) * (1.0 / T);
        let r = render(sc, st, p, v, t);
        each(k, p, &r);
    }
}

/// A regular tetrahedron about c (mm), each face wound to face away from the centre.
fn tetrahedron(c: Vector3<f64>, s: f64, k: f64) -> Object {
    let v: Vec<Vector3<f64>> = [Vector3::new(s, s, s), Vector3::new(s, -s, -s), Vector3::new(-s, s, -s), Vector3::new(-s, -s, s)]
        .iter()
        .map(|p| mm(*p + c))
        .collect();
    let centre = mm(c);
    let mut tris = Vec::new();
    for f in [[0u32, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]] {
        let p = f.map(|i| v[i as usize]);
        let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
        let mid = (p[0] + p[1] + p[2]) * (1.0 / 3.0);
        tris.push(if n.dot(&(mid - centre)) > 0.0 { f } else { [f[0], f[2], f[1]] });
    }
    Object::mesh(v, &tris, k).unwrap()
}

/// The force points out of the shape at the proxy: a small step from the proxy along it
/// does not go inside.
fn force_points_out(shape: &Shape, r: &Rendered) -> bool {
    match unit(r.force) {
        None => true,
        Some(f) => shape.signed_distance(r.proxy + f * (1e-7)) >= -1e-9,
    }
}

/// A straight approach from `from` to `to` (m) in `n` ticks, then held for `hold` ticks,
/// checking at each tick that the proxy is not inside and that the force points out.
fn approach_checked(sc: &Scene, from: Vector3<f64>, to: Vector3<f64>, n: usize, hold: usize, what: &str) -> Rendered {
    let shape = &sc.objects()[0].shape;
    let k = sc.objects()[0].stiffness;
    let mut st = SceneState::new(sc);
    let mut last = Rendered::default();
    let path = |t: f64| {
        let s = (t / (n as f64 * T)).clamp(0.0, 1.0);
        rcube_runtime::render::geometry::lerp(from, to, s)
    };
    drive(sc, &mut st, 0, n + hold, path, |tick, x, r| {
        let p = st_proxy(r, x);
        assert!(shape.signed_distance(p) >= -1e-9, "{what}, tick {tick}: proxy inside by {}", -shape.signed_distance(p));
        assert!(force_points_out(shape, r), "{what}, tick {tick}: force {:?} points into the surface", r.force);
        if r.in_contact {
            // Frictionless: the force is the proxy's spring.
            let f = (r.proxy - x) * k;
            assert!((f - r.force).norm() <= 1e-9 * (1.0 + f.norm()), "{what}: force is k (proxy − x)");
        }
        last = *r;
    });
    last
}

fn st_proxy(r: &Rendered, x: Vector3<f64>) -> Vector3<f64> {
    if r.in_contact {
        r.proxy
    } else {
        x
    }
}

// ---------------------------------------------------------------------------------------
// Walls

#[test]
fn steady_press_on_a_wall_gives_k_times_penetration_along_the_normal() {
    let k = 500.0;
    let b = 0.05;
    let sc = scene(vec![floor(-10.0, k).with_damping(b)], vec![]);
    let mut st = SceneState::new(&sc);
    // Down from the centre to 12 mm below it at 10 mm/s, then held.
    let speed = 0.01;
    let path = |t: f64| Vector3::new(0.0, 0.0, -0.009 - (speed * t).min(0.003));
    let mut moving = 0;
    drive(&sc, &mut st, 0, 5000, path, |tick, x, r| {
        let pen = -0.010 - x[2];
        if (tick as f64 * T - 0.3).abs() < 1.5 * T {
            return; // the corner of the path, where the sampled velocity is in between
        }
        if pen > 1e-12 {
            assert!(r.in_contact);
            assert!((r.penetration - pen).abs() < 1e-12, "penetration {} vs {pen}", r.penetration);
            assert!((r.proxy[2] + 0.010).abs() < 1e-12, "the proxy stays on the wall");
            // F = k δ − b v_n, v_n = −speed while moving in.
            let v_n = if x[2] > -0.012 + 1e-12 { -speed } else { 0.0 };
            let want = k * pen - b * v_n;
            assert!((r.force[2] - want).abs() < 1e-9, "F_z {} vs {want}", r.force[2]);
            assert!(r.force[0].abs() < 1e-12 && r.force[1].abs() < 1e-12, "along the normal");
            if v_n != 0.0 {
                moving += 1;
            }
        } else {
            assert!(!r.in_contact && r.force.norm() == 0.0);
        }
    });
    assert!(moving > 100);
    // Held 2 mm deep: exactly 1 N up.
    let r = render(&sc, &mut st, Vector3::new(0.0, 0.0, -0.012), Vector3::zeros(), 1.0);
    assert!((r.force[2] - 1.0).abs() < 1e-9);
    // Pulling out fast: damping never makes the wall pull the hand in.
    let r = render(&sc, &mut st, Vector3::new(0.0, 0.0, -0.0101), Vector3::new(0.0, 0.0, 5.0), 1.0001);
    assert_eq!(r.force, Vector3::zeros());
    assert!(r.in_contact);
}

#[test]
fn a_tilted_wall_pushes_along_its_normal() {
    let n = unit(Vector3::new(0.0, 1.0, 2.0)).unwrap();
    let sc = scene(vec![Object::plane(mm(Vector3::new(0.0, 0.0, -10.0)), Vector3::new(0.0, 1.0, 2.0), 800.0).unwrap()], vec![]);
    let p0 = mm(Vector3::new(0.0, 0.0, -10.0));
    let goal = p0 + n * -0.002 + mm(Vector3::new(3.0, 0.0, 0.0));
    let r = approach_checked(&sc, Vector3::new(0.0, 0.0, 0.0), goal, 200, 20, "tilted wall");
    assert!((r.force - n * (800.0 * 0.002)).norm() < 1e-9, "{:?}", r.force);
}

// ---------------------------------------------------------------------------------------
// No tunnelling

#[test]
fn a_fast_push_never_passes_through_a_thin_box_or_a_plane() {
    let k = 1000.0;
    // A 1 mm plate whose top is 9.5 mm below the centre.
    let plate = Object::cuboid(mm(Vector3::new(0.0, 0.0, -10.0)), mm(Vector3::new(40.0, 40.0, 1.0)), 0.0, k);
    for (what, obj, top) in [("1 mm box", plate, -0.0095), ("plane", floor(-10.0, k), -0.010)] {
        let sc = scene(vec![obj], vec![]);
        let shape = sc.objects()[0].shape.clone();
        // 10 m/s: 1 mm per tick at 10 kHz, from 5 mm above the centre to 60 mm below it.
        let mut st = SceneState::new(&sc);
        drive(
            &sc,
            &mut st,
            0,
            80,
            |t| Vector3::new(0.0, 0.0, (0.005 - 10.0 * t).max(-0.060)),
            |tick, x, r| {
                let p = st_proxy(r, x);
                assert!(p[2] >= top - 1e-9, "{what}, tick {tick}: proxy at z = {} below the top {top}", p[2]);
                assert!(shape.signed_distance(p) >= -1e-9);
                if x[2] < top {
                    assert!(r.in_contact, "{what}, tick {tick}: lost the contact");
                    assert!(r.force[2] > 0.0 && (r.force[2] - k * (top - x[2])).abs() < 1e-9);
                }
            },
        );
        // Any speed: 2 m in one tick (20 km/s), straight through and diagonally.
        for goal in [Vector3::new(0.0, 0.0, -2.0), Vector3::new(0.3, -0.2, -1.0)] {
            let mut st = SceneState::new(&sc);
            render(&sc, &mut st, Vector3::new(0.0, 0.0, 0.0), Vector3::zeros(), 0.0);
            let r = render(&sc, &mut st, goal, Vector3::new(0.0, 0.0, -2e4), T);
            if what == "plane" || goal[0] == 0.0 {
                assert!(r.in_contact, "{what}: {goal:?}");
                assert!(r.proxy[2] >= top - 1e-9 && r.force[2] > 0.0, "{what}: {:?} {:?}", r.proxy, r.force);
            }
            assert!(shape.signed_distance(st_proxy(&r, goal)) >= -1e-9);
        }
    }
}

#[test]
fn no_shape_lets_the_proxy_in_under_random_fast_motion() {
    let k = 500.0;
    let shapes = vec![
        ("box", Object::cuboid(mm(Vector3::new(0.0, 0.0, -20.0)), mm(Vector3::new(40.0, 30.0, 20.0)), 0.0, k)),
        ("turned box", Object::cuboid(mm(Vector3::new(5.0, -3.0, -15.0)), mm(Vector3::new(30.0, 10.0, 2.0)), 0.7, k)),
        ("sphere", Object::sphere(mm(Vector3::new(0.0, 0.0, -25.0)), 0.015, k)),
        ("octahedron", octahedron(Vector3::new(0.0, 0.0, -25.0), 15.0, k)),
        ("tetrahedron", tetrahedron(Vector3::new(0.0, 0.0, -25.0), 10.0, k)),
        ("plane", floor(-10.0, k)),
    ];
    let mut rng = Rng(common::SplitMix64(42));
    let tex = Texture { amplitude: 0.3e-3, wavelength: 3e-3, noise: 0.1e-3, seed: 5 };
    for (what, obj) in shapes {
        let flat = matches!(obj.shape, Shape::Plane(_) | Shape::Box(_));
        let mut variants = vec![("", obj.clone()), (" with friction", obj.clone().with_friction(0.6, 0.3))];
        if flat {
            variants.push((" with friction and texture", obj.clone().with_friction(0.6, 0.3).with_texture(tex)));
        }
        for (how, obj) in variants {
            let textured = obj.texture.is_some();
            let sc = scene(vec![obj], vec![]);
            let shape = sc.objects()[0].shape.clone();
            let mut st = SceneState::new(&sc);
            // Start well outside, above everything.
            render(&sc, &mut st, Vector3::new(0.0, 0.0, 0.03), Vector3::zeros(), 0.0);
            let mut x: Vector3<f64> = Vector3::new(0.0, 0.0, 0.03);
            for tick in 1..20_000 {
                // Mostly small steps, now and then a jump of up to 40 mm, around the shape.
                let step = if rng.next() < 0.05 { rng.range(0.0, 0.04) } else { rng.range(0.0, 0.002) };
                x += rng.dir() * step;
                let c = mm(Vector3::new(0.0, 0.0, -20.0));
                if (x - c).norm() > 0.045 {
                    x = c + unit(x - c).unwrap() * 0.045;
                }
                let r = render(&sc, &mut st, x, Vector3::zeros(), tick as f64 * T);
                // The proxy on the (untextured) surface is never inside.
                let p = st.object(0).unwrap().proxy().unwrap();
                assert!(
                    shape.signed_distance(p) >= -1e-9,
                    "{what}{how}, tick {tick}: proxy inside by {}",
                    -shape.signed_distance(p)
                );
                assert!(r.force.iter().all(|f| f.is_finite()));
                if !textured {
                    assert!(force_points_out(&shape, &r), "{what}{how}, tick {tick}: force {:?} points in", r.force);
                }
                if r.in_contact {
                    assert!(r.force.dot(&r.normal) > 0.0, "{what}{how}, tick {tick}: a normal force");
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Boxes, meshes, spheres

#[test]
fn box_faces_edges_and_corners_push_out() {
    let k = 500.0;
    let sc = scene(vec![Object::cuboid(mm(Vector3::new(0.0, 0.0, -20.0)), mm(Vector3::new(40.0, 40.0, 20.0)), 0.0, k)], vec![]);
    // A steady press on the top face: straight up, k·δ.
    let r = approach_checked(&sc, Vector3::new(0.0, 0.0, 0.0), mm(Vector3::new(5.0, 5.0, -12.0)), 300, 10, "top face");
    assert!((r.force - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-9);
    // Into a side face from the side.
    let r = approach_checked(&sc, mm(Vector3::new(40.0, 0.0, -20.0)), mm(Vector3::new(18.0, 0.0, -20.0)), 300, 10, "side face");
    assert!((r.force - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-9);
    // From every direction around the top edges and corners, into the box just inside them.
    let mut rng = Rng(common::SplitMix64(7));
    let c = mm(Vector3::new(0.0, 0.0, -20.0));
    for i in 0..400 {
        let corner = mm(Vector3::new(if i % 2 == 0 { 20.0 } else { -20.0 }, if i % 4 < 2 { 20.0 } else { -20.0 }, -10.0));
        let edge_only = i % 3 == 0;
        let mut target = corner + mm(Vector3::new(rng.range(-3.0, 0.0), rng.range(-3.0, 0.0), rng.range(-3.0, 0.0)));
        for a in 0..2 {
            target[a] = if corner[a] > 0.0 { target[a] } else { 2.0 * corner[a] - target[a] };
        }
        if edge_only {
            target[1] = rng.range(-0.015, 0.015);
        }
        let from = corner + unit(corner - c).unwrap() * 0.01 + rng.dir() * 0.008;
        let from =
            if sc.objects()[0].shape.signed_distance(from) > 0.001 { from } else { corner + mm(Vector3::new(0.0, 0.0, 15.0)) };
        let r = approach_checked(&sc, from, target, 100, 5, &format!("edge/corner approach {i}"));
        assert!(r.in_contact, "approach {i} ends inside the box");
    }
}

#[test]
fn a_box_turned_about_z_pushes_along_its_turned_face_normal() {
    let a = 30f64.to_radians();
    let sc = scene(vec![Object::cuboid(mm(Vector3::new(0.0, 0.0, -20.0)), mm(Vector3::new(40.0, 20.0, 20.0)), a, 600.0)], vec![]);
    let nx = Vector3::new(a.cos(), a.sin(), 0.0);
    let face = mm(Vector3::new(0.0, 0.0, -20.0)) + nx * 0.020;
    let r = approach_checked(&sc, face + nx * 0.02, face + nx * -0.003, 200, 10, "turned box");
    assert!((r.force - nx * (600.0 * 0.003)).norm() < 1e-9, "{:?}", r.force);
}

#[test]
fn meshes_push_out_of_their_faces_edges_and_vertices() {
    let k = 400.0;
    let octa = scene(vec![octahedron(Vector3::new(0.0, 0.0, -25.0), 15.0, k)], vec![]);
    if let Shape::Mesh(m) = &octa.objects()[0].shape {
        assert!(m.is_closed());
        assert!((m.winding_number(mm(Vector3::new(0.0, 0.0, -25.0))) - 1.0).abs() < 1e-9);
    }
    // A steady press on the face facing (1, 1, 1): along its normal, k·depth.
    let n = unit(Vector3::new(1.0, 1.0, 1.0)).unwrap();
    let on_face = mm(Vector3::new(0.0, 0.0, -25.0)) + n * (0.015 / 3f64.sqrt());
    let r = approach_checked(&octa, on_face + n * 0.01, on_face + n * -0.002, 200, 10, "octahedron face");
    assert!((r.force - n * (k * 0.002)).norm() < 1e-9, "{:?}", r.force);
    // The top vertex and the edges around it, from many directions.
    let mut rng = Rng(common::SplitMix64(3));
    for (what, sc, top) in [
        ("octahedron", &octa, mm(Vector3::new(0.0, 0.0, -10.0))),
        (
            "tetrahedron",
            &scene(vec![tetrahedron(Vector3::new(0.0, 0.0, -25.0), 10.0, k)], vec![]),
            mm(Vector3::new(10.0, 10.0, -15.0)),
        ),
    ] {
        let c = mm(Vector3::new(0.0, 0.0, -25.0));
        for i in 0..200 {
            let target = top + (c - top) * rng.range(0.02, 0.3);
            let target = target + rng.dir() * 0.0015;
            let from = top + unit(top - c).unwrap() * 0.01 + rng.dir() * 0.008;
            approach_checked(sc, from, target, 100, 5, &format!("{what} approach {i}"));
        }
    }
}

#[test]
fn an_inside_corner_of_a_mesh_holds_the_proxy_with_three_constraints() {
    // An open mesh: the inside corner of a room, floor z = 0 and walls x = 0 and y = 0, each
    // a 20 mm square of two triangles facing into the room.
    let l = 0.02;
    let v = vec![
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(l, 0.0, 0.0),
        Vector3::new(l, l, 0.0),
        Vector3::new(0.0, l, 0.0),
        Vector3::new(0.0, l, l),
        Vector3::new(0.0, 0.0, l),
        Vector3::new(l, 0.0, l),
    ];
    let t = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5], [0, 5, 6], [0, 6, 1]];
    let k = 500.0;
    let sc = scene(vec![Object::mesh(v, &t, k).unwrap()], vec![]);
    if let Shape::Mesh(m) = &sc.objects()[0].shape {
        assert!(!m.is_closed());
    }
    // Into the corner, beyond all three faces: the proxy sits in the corner.
    let mut st = SceneState::new(&sc);
    let mut last = Rendered::default();
    drive(
        &sc,
        &mut st,
        0,
        300,
        |t| {
            let s = (t / 0.02).min(1.0);
            rcube_runtime::render::geometry::lerp(mm(Vector3::new(5.0, 5.0, 5.0)), mm(Vector3::new(-3.0, -2.0, -4.0)), s)
        },
        |_, _, r| last = *r,
    );
    assert!(last.proxy.norm() < 1e-9, "proxy in the corner: {:?}", last.proxy);
    assert!((last.force - mm(Vector3::new(3.0, 2.0, 4.0)) * k).norm() < 1e-9, "{:?}", last.force);
    // Into the edge between the floor and the wall x = 0 (in front of the wall y = 0).
    let mut st = SceneState::new(&sc);
    drive(
        &sc,
        &mut st,
        0,
        300,
        |t| {
            let s = (t / 0.02).min(1.0);
            rcube_runtime::render::geometry::lerp(mm(Vector3::new(5.0, 8.0, 5.0)), mm(Vector3::new(-2.0, 8.0, -1.0)), s)
        },
        |_, _, r| last = *r,
    );
    assert!((last.proxy - mm(Vector3::new(0.0, 8.0, 0.0))).norm() < 1e-9, "proxy on the edge: {:?}", last.proxy);
    assert!((last.force - mm(Vector3::new(2.0, 0.0, 1.0)) * k).norm() < 1e-9, "{:?}", last.force);
    // Sliding along the floor into the wall x = 0: the floor and the wall both hold it.
    let mut st = SceneState::new(&sc);
    drive(
        &sc,
        &mut st,
        0,
        500,
        |t| {
            let down = (t / 0.01).min(1.0);
            let s = ((t - 0.01) / 0.03).clamp(0.0, 1.0);
            mm(Vector3::new(0.0, 0.0, 1.0 - 2.0 * down))
                + rcube_runtime::render::geometry::lerp(mm(Vector3::new(10.0, 10.0, 0.0)), mm(Vector3::new(-2.0, 10.0, 0.0)), s)
        },
        |_, x, r| {
            if x[2] < 0.0 && x[0] > 0.0 {
                assert!(r.in_contact);
                assert!((r.proxy[2]).abs() < 1e-9);
            }
            last = *r;
        },
    );
    assert!((last.proxy - mm(Vector3::new(0.0, 10.0, 0.0))).norm() < 1e-9, "{:?}", last.proxy);
}

#[test]
fn a_sphere_pushes_radially() {
    let k = 500.0;
    let c = mm(Vector3::new(0.0, 0.0, -30.0));
    let r0 = 0.020;
    let sc = scene(vec![Object::sphere(c, r0, k)], vec![]);
    let mut rng = Rng(common::SplitMix64(11));
    for i in 0..100 {
        let d = rng.dir();
        let depth = rng.range(0.0002, 0.004);
        let target = c + d * (r0 - depth);
        let side = rng.dir() * 0.005;
        let r = approach_checked(&sc, c + d * (r0 + 0.01) + side, target, 150, 30, &format!("sphere {i}"));
        let want = d * (k * depth);
        assert!((r.force - want).norm() < 1e-6 * k * depth, "sphere {i}: {:?} vs {want:?}", r.force);
    }
    // Pushed fast right through the centre, it slides over the surface, never through.
    let r = approach_checked(&sc, mm(Vector3::new(0.0, 0.0, 0.0)), mm(Vector3::new(0.5, 0.0, -40.0)), 8, 50, "sphere fast");
    assert!(r.in_contact);
}

// ---------------------------------------------------------------------------------------
// Friction

#[test]
fn stick_slip_switches_at_mu_s_times_the_normal_force() {
    let (k, mu_s, mu_d) = (1000.0, 0.6, 0.3);
    let sc = scene(vec![floor(0.0, k).with_friction(mu_s, mu_d)], vec![]);
    let mut st = SceneState::new(&sc);
    // Press 2 mm deep (F_n = 2 N) in 0.1 s, then drag along +x at 10 mm/s for 0.5 s, then stop.
    let path = |t: f64| {
        let z = 0.001 - 0.03 * t.min(0.1);
        let x = 0.01 * (t - 0.12).clamp(0.0, 0.5);
        Vector3::new(x, 0.0, z)
    };
    let fn_ = 2.0;
    let mut peak = 0.0f64;
    let mut slip_at = None;
    let mut slid = Vec::new();
    let mut before = 0.0;
    drive(&sc, &mut st, 0, 7000, path, |tick, x, r| {
        let t = tick as f64 * T;
        if t < 0.11 {
            return;
        }
        assert!((r.force[2] - fn_).abs() < 1e-9, "the normal force stays k δ");
        let ft = -r.force[0];
        assert!(ft >= -1e-12, "friction opposes the motion");
        if slip_at.is_none() {
            if r.sliding {
                slip_at = Some((x[0], before));
            } else {
                // Sticking: the tangential force is the proxy spring, k·(displacement).
                assert!((ft - k * x[0]).abs() < 1e-9, "stuck: F_t = k Δx ({ft} vs {})", k * x[0]);
                peak = peak.max(ft);
            }
        } else if t < 0.62 {
            slid.push(ft);
        } else if t > 0.63 {
            // Stopped: it sticks again, holding μ_d N.
            assert!(!r.sliding);
            assert!((ft - mu_d * fn_).abs() < 1e-9);
        }
        before = ft;
    });
    let (x_slip, f_before) = slip_at.expect("it slips");
    assert!((peak - mu_s * fn_).abs() <= k * 1e-6 + 1e-9, "sticks up to μ_s N = {}: peak {peak}", mu_s * fn_);
    assert!((f_before - mu_s * fn_).abs() < 0.01, "{f_before}");
    assert!((x_slip - mu_s * fn_ / k).abs() < 2e-6, "slips after {x_slip} m");
    assert!(slid.len() > 3000);
    for f in &slid {
        assert!((f - mu_d * fn_).abs() < 1e-9, "slides at μ_d N: {f}");
    }
}

#[test]
fn friction_on_a_box_face_and_a_sphere_sticks_and_slides_too() {
    for obj in [
        Object::cuboid(mm(Vector3::new(0.0, 0.0, -20.0)), mm(Vector3::new(60.0, 60.0, 20.0)), 0.3, 800.0),
        Object::sphere(mm(Vector3::new(0.0, 0.0, -110.0)), 0.1, 800.0),
    ] {
        let sc = scene(vec![obj.with_friction(0.5, 0.4)], vec![]);
        let shape = sc.objects()[0].shape.clone();
        let mut st = SceneState::new(&sc);
        let path = |t: f64| Vector3::new(0.02 * (t - 0.12).clamp(0.0, 0.5), 0.0, -0.009 - 0.02 * t.min(0.1));
        let mut stuck = 0;
        let mut sliding = 0;
        drive(&sc, &mut st, 0, 6000, path, |_, x, r| {
            assert!(shape.signed_distance(st_proxy(r, x)) >= -1e-9);
            if r.in_contact && r.normal_force > 0.5 {
                let ft = rcube_runtime::render::geometry::perp(r.force, r.normal).norm();
                let fnn = r.force.dot(&r.normal);
                assert!(ft <= 0.5 * fnn + 1e-6, "inside the static cone");
                if r.sliding {
                    sliding += 1;
                    assert!((ft - 0.4 * fnn).abs() < 0.01 * fnn, "slides on the dynamic cone: {ft} vs {}", 0.4 * fnn);
                } else {
                    stuck += 1;
                }
            }
        });
        assert!(stuck > 100 && sliding > 1000, "{stuck} {sliding}");
    }
}

// ---------------------------------------------------------------------------------------
// Texture

/// |DFT| of `x` (mean removed) at frequency f (Hz), sampled every T.
fn dft(x: &[f64], f: f64) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        let a = 2.0 * PI * f * k as f64 * T;
        re += (v - mean) * a.cos();
        im -= (v - mean) * a.sin();
    }
    (re * re + im * im).sqrt() / x.len() as f64
}

#[test]
fn stroking_the_texture_gives_a_force_spectrum_peaked_at_speed_over_wavelength() {
    let tex = Texture { amplitude: 0.2e-3, wavelength: 3e-3, noise: 0.05e-3, seed: 3 };
    let sc = scene(vec![floor(0.0, 500.0).with_texture(tex)], vec![]);
    for (speed, y) in [(0.03, 0.0), (0.045, 1.1e-3)] {
        let mut st = SceneState::new(&sc);
        render(&sc, &mut st, Vector3::new(0.0, y, 0.002), Vector3::zeros(), 0.0);
        let mut fz = Vec::new();
        let mut fx = Vec::new();
        drive(
            &sc,
            &mut st,
            1,
            20_000,
            |t| Vector3::new(speed * t, y, -0.001),
            |_, _, r| {
                assert!(r.in_contact && r.force[2] > 0.0);
                fz.push(r.force[2]);
                fx.push(r.force[0]);
            },
        );
        let f0 = speed / tex.wavelength;
        for (what, sig) in [("normal", &fz), ("tangential", &fx)] {
            let freqs: Vec<f64> = (2..=120).map(|i| i as f64 * 0.5).collect();
            let amps: Vec<f64> = freqs.iter().map(|&f| dft(sig, f)).collect();
            let (imax, &amax) = amps.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap();
            assert!((freqs[imax] - f0).abs() <= 0.5, "{what} peak at {} Hz, expected {f0} Hz", freqs[imax]);
            let elsewhere = amps
                .iter()
                .zip(&freqs)
                .filter(|(_, &f)| (f - f0).abs() > 1.5 && (f - 2.0 * f0).abs() > 1.5)
                .map(|(a, _)| *a)
                .fold(0.0, f64::max);
            assert!(amax > 4.0 * elsewhere, "{what}: a clear peak ({amax} vs {elsewhere})");
        }
    }
    // Without noise, the bumps' tops lie on the nominal surface (contact starts there) and the
    // hollows 2a below it.
    let smooth = Texture { noise: 0.0, ..tex };
    let sc = scene(vec![floor(0.0, 500.0).with_texture(smooth)], vec![]);
    for (x, y, h) in [(0.0, 0.0, 0.0), (1.5e-3, 0.0, -0.2e-3), (1.5e-3, 1.5e-3, -0.4e-3), (3e-3, 6e-3, 0.0)] {
        let mut st = SceneState::new(&sc);
        render(&sc, &mut st, Vector3::new(x, y, 0.001), Vector3::zeros(), 0.0);
        let r = render(&sc, &mut st, Vector3::new(x, y, h - 1e-6), Vector3::zeros(), T);
        assert!(r.in_contact && (r.force[2] - 500.0 * 1e-6).abs() < 1e-9, "{:?}", r.force);
        assert!((r.proxy[2] - h).abs() < 1e-12, "the proxy on the textured surface");
        let r = render(&sc, &mut st, Vector3::new(x, y, h + 1e-6), Vector3::zeros(), 2.0 * T);
        assert!(!r.in_contact && r.force == Vector3::zeros());
    }
}

// ---------------------------------------------------------------------------------------
// Passivity of a push-release cycle

/// Energy delivered to the hand over push-release cycles into a wall 10 mm below the centre:
/// the force computed at each sample and held (zero-order hold) over the period while the
/// hand moves on, ∫ F·v dt = Σ F_k·(x_{k+1} − x_k), and ∫ v² dt in contact.
fn push_release_energy(k: f64, b: f64) -> (f64, f64) {
    let sc = scene(vec![floor(-10.0, k).with_damping(b)], vec![]);
    let mut st = SceneState::new(&sc);
    // Three presses to 3 mm deep, 0.3 s each (raised cosine), with a 7 Hz ripple on top.
    let path = |t: f64| {
        let s = (t % 0.3) / 0.3;
        let z = -0.008 - 0.0025 * (1.0 - (2.0 * PI * s).cos()) - 0.0003 * (2.0 * PI * 7.0 * t).sin();
        Vector3::new(0.0, 0.0, z)
    };
    let n = 9000;
    let mut energy = 0.0;
    let mut v2 = 0.0;
    drive(&sc, &mut st, 0, n, path, |tick, x, r| {
        let next = path((tick + 1) as f64 * T);
        energy += r.force.dot(&(next - x));
        if r.in_contact {
            let v = (next - x) * (1.0 / T);
            v2 += v.dot(&v) * T;
        }
    });
    (energy, v2)
}

#[test]
fn a_push_release_cycle_delivers_no_net_energy_to_the_hand() {
    let dev = Device::prototype();
    let b_dev = passivity::handle_damping(&dev).unwrap();
    // The shipped wall (500 N/m, 0.05 N·s/m) at 10 kHz: the virtual wall alone absorbs.
    let (e, v2) = push_release_energy(500.0, 0.05);
    assert!(v2 > 1e-4);
    assert!(e <= 0.0, "the damped wall delivers {e} J");
    // Undamped, the sampled spring leaks about (K T/2)∫v² dt (zero-order hold) ...
    let (e0, v2) = push_release_energy(500.0, 0.0);
    assert!(e0 > 0.0 && (e0 - 0.5 * 500.0 * T * v2).abs() < 0.2 * e0, "{e0} vs {}", 0.5 * 500.0 * T * v2);
    // ... which the device's own damping b = 0.237 N·s/m absorbs as long as K < 2b/T.
    assert!(e0 - b_dev * v2 < 0.0);
    // Beyond the bound (K = 6000 N/m > 4734 N/m) it does not.
    let (e1, v2) = push_release_energy(6000.0, 0.0);
    assert!(e1 - b_dev * v2 > 0.0, "{e1} {}", b_dev * v2);
}

// ---------------------------------------------------------------------------------------
// Force fields

#[test]
fn force_fields_give_their_forces() {
    let close = |a: Vector3<f64>, b: Vector3<f64>| (a - b).norm() < 1e-12;
    let v = Vector3::new(0.01, -0.02, 0.03);
    // Viscosity.
    let f = ForceField::Viscosity { damping: 0.2 };
    assert!(close(f.force(Vector3::new(0.1, 0.0, 0.0), v), v * -0.2));
    // Magnet: k·d up to r/2, then k·(r − d) down to 0 at r; nothing beyond; continuous.
    let m = ForceField::Magnet { point: mm(Vector3::new(0.0, 0.0, -10.0)), radius: 0.010, stiffness: 150.0, damping: 0.0 };
    let at = |d: f64| m.force(mm(Vector3::new(0.0, 0.0, -10.0)) + Vector3::new(d, 0.0, 0.0), Vector3::zeros());
    assert!(close(at(0.002), Vector3::new(-0.3, 0.0, 0.0)));
    assert!(close(at(0.007), Vector3::new(-0.45, 0.0, 0.0)));
    assert!(close(at(0.012), Vector3::zeros()));
    assert!((at(0.005 - 1e-9) - at(0.005 + 1e-9)).norm() < 1e-6 && at(0.010 - 1e-9).norm() < 1e-6);
    let md = ForceField::Magnet { point: Vector3::zeros(), radius: 0.01, stiffness: 150.0, damping: 0.1 };
    assert!(close(md.force(Vector3::zeros(), v), v * -0.1) && close(md.force(Vector3::new(0.02, 0.0, 0.0), v), Vector3::zeros()));
    // Snap to a line along x through (0, 0, −10 mm): across the line only.
    let s = ForceField::SnapLine {
        point: mm(Vector3::new(0.0, 0.0, -10.0)),
        direction: Vector3::new(1.0, 0.0, 0.0),
        radius: 0.006,
        stiffness: 100.0,
        damping: 0.0,
    };
    assert!(close(s.force(mm(Vector3::new(25.0, 0.0, -12.0)), v), Vector3::new(0.0, 0.0, 0.2)));
    assert!(close(s.force(mm(Vector3::new(25.0, 0.0, -17.0)), v), Vector3::zeros()));
    // Spring.
    let sp = ForceField::Spring { anchor: mm(Vector3::new(1.0, 2.0, 3.0)), stiffness: 200.0, damping: 2.0 };
    assert!(close(sp.force(mm(Vector3::new(2.0, 2.0, 3.0)), v), Vector3::new(-0.2, 0.0, 0.0) + v * -2.0));
    // Fixtures: free along the line / in the plane, a spring and a damper across.
    let fl = ForceField::FixtureLine {
        point: Vector3::zeros(),
        direction: Vector3::new(0.0, 1.0, 0.0),
        stiffness: 300.0,
        damping: 1.0,
        release: None,
    };
    assert!(close(fl.force(mm(Vector3::new(1.0, 50.0, -2.0)), v), Vector3::new(-0.3 - 0.01, 0.0, 0.6 - 0.03)));
    let fp = ForceField::FixturePlane {
        point: mm(Vector3::new(0.0, 0.0, -5.0)),
        normal: Vector3::new(0.0, 0.0, 1.0),
        stiffness: 300.0,
        damping: 1.0,
        release: None,
    };
    assert!(close(fp.force(mm(Vector3::new(30.0, -20.0, -7.0)), v), Vector3::new(0.0, 0.0, 0.6 - 0.03)));
    // Through a scene, fields add to the objects' forces.
    let sc = scene(vec![floor(-10.0, 500.0)], vec![f.clone(), sp.clone()]);
    let mut st = SceneState::new(&sc);
    render(&sc, &mut st, Vector3::zeros(), Vector3::zeros(), 0.0);
    let r = render(&sc, &mut st, mm(Vector3::new(0.0, 0.0, -12.0)), v, T);
    let want = Vector3::new(0.0, 0.0, 1.0)
        + f.force(mm(Vector3::new(0.0, 0.0, -12.0)), v)
        + sp.force(mm(Vector3::new(0.0, 0.0, -12.0)), v);
    assert!(close(r.force, want), "{:?} vs {want:?}", r.force);
    // Directions given at any length are normalised by the scene.
    let sc = scene(
        vec![],
        vec![ForceField::FixtureLine {
            point: Vector3::zeros(),
            direction: Vector3::new(0.0, 5.0, 0.0),
            stiffness: 300.0,
            damping: 0.0,
            release: None,
        }],
    );
    let mut st = SceneState::new(&sc);
    assert!(close(
        render(&sc, &mut st, mm(Vector3::new(1.0, 9.0, 0.0)), Vector3::zeros(), 0.0).force,
        Vector3::new(-0.3, 0.0, 0.0)
    ));
}

// ---------------------------------------------------------------------------------------
// Ice

#[test]
fn ice_lets_go_past_the_threshold_and_drives_the_slide_profile() {
    let ice = Ice {
        threshold: 1.0,
        slide: 0.02,
        duration: 0.25,
        direction: Vector3::new(1.0, 0.0, 0.3),
        stiffness: 2000.0,
        damping: 0.0,
    };
    let sc = scene(vec![floor(0.0, 500.0).with_friction(0.02, 0.01).with_ice(ice)], vec![]);
    let mut st = SceneState::new(&sc);
    // Press down at 10 mm/s from 1 mm above the floor; the handle then stays put.
    let press = |t: f64| Vector3::new(0.0, 0.0, 0.001 - 0.01 * t.min(0.4));
    let mut started = None;
    let mut desired = Vec::new();
    drive(&sc, &mut st, 0, 6100, press, |tick, x, r| {
        let t = tick as f64 * T;
        if started.is_none() && r.desired.is_some() {
            started = Some((t, r.normal_force));
        }
        if started.is_none() {
            assert!(r.normal_force < 1.0);
        }
        if let Some(d) = r.desired {
            desired.push((t, d));
            // Pulled along the floor by the tangential spring toward the target (friction off),
            // the wall holding the normal.
            assert!((r.force[0] - 2000.0 * (d.position[0] - x[0])).abs() < 1e-9, "{:?} {:?}", r.force, d);
            assert!(d.position[2] == desired[0].1.position[2] && d.velocity[2] == 0.0, "along the floor (projected)");
        }
    });
    let (t0, fn0) = started.expect("the slide starts");
    assert!((1.0..1.01).contains(&fn0), "starts when the normal force passes 1 N ({fn0})");
    assert!((t0 - 0.3).abs() < 2e-4, "at 2 mm deep: t = {t0}");
    // The profile: 20 mm in 0.25 s along +x, at rest at both ends, smooth in between.
    let n = desired.len();
    assert!((n as f64 * T - 0.25).abs() <= 1.5 * T, "{n} ticks");
    let (_, first) = desired[0];
    let (_, last) = desired[n - 1];
    assert!(first.position[0].abs() < 1e-12 && first.velocity.norm() < 1e-12 && first.acceleration.norm() < 1e-9);
    assert!((last.position[0] - 0.02).abs() < 1e-5 && last.velocity.norm() < 1e-3);
    let mid = desired[n / 2].1;
    assert!((mid.velocity[0] - 1.875 * 0.02 / 0.25).abs() < 1e-3, "peak speed 1.875 L/D: {}", mid.velocity[0]);
    let peak_acc = desired.iter().map(|(_, d)| d.acceleration[0].abs()).fold(0.0, f64::max);
    assert!((peak_acc - 5.7735 * 0.02 / 0.0625).abs() < 0.01, "peak acceleration {peak_acc}");
    for w in desired.windows(2) {
        let (a, b) = (w[0].1, w[1].1);
        // Velocity and acceleration are the derivatives of the position.
        assert!(((b.position[0] - a.position[0]) / T - 0.5 * (a.velocity[0] + b.velocity[0])).abs() < 1e-5);
        assert!(((b.velocity[0] - a.velocity[0]) / T - 0.5 * (a.acceleration[0] + b.acceleration[0])).abs() < 1e-3);
        assert!(b.position[0] >= a.position[0], "monotonic");
    }
    // Still pressed after the slide and the release: plain ice, no spring.
    assert_eq!(st.object(0).unwrap().ice().phase, IcePhase::Released);
    let r = render(&sc, &mut st, Vector3::new(0.0, 0.0, -0.004), Vector3::zeros(), 0.61);
    assert!(r.desired.is_none() && r.force[0].abs() < 0.03 * r.force[2] + 1e-9);
    // Lifting off re-arms it; pressing again slides again.
    render(&sc, &mut st, Vector3::new(0.0, 0.0, 0.002), Vector3::zeros(), 0.62);
    assert_eq!(st.object(0).unwrap().ice().phase, IcePhase::Armed);
    let mut again = false;
    drive(
        &sc,
        &mut st,
        6300,
        4000,
        |t| Vector3::new(0.0, 0.0, 0.001 - 0.01 * (t - 0.63).clamp(0.0, 0.4)),
        |_, _, r| {
            again |= r.desired.is_some();
        },
    );
    assert!(again, "re-armed");
}

#[test]
fn ice_with_a_following_hand_needs_almost_no_spring_force() {
    // A hand that follows the slide exactly feels only the damping-free spring's zero error:
    // the device does the work, which is what the servo's feed-forward is for.
    let ice = Ice {
        threshold: 0.5,
        slide: 0.03,
        duration: 0.2,
        direction: Vector3::new(1.0, 0.0, 0.0),
        stiffness: 2000.0,
        damping: 0.1,
    };
    let sc = scene(vec![floor(0.0, 500.0).with_ice(ice)], vec![]);
    let mut st = SceneState::new(&sc);
    let mut x: Vector3<f64> = Vector3::new(0.0, 0.0, 0.001);
    let mut v: Vector3<f64> = Vector3::zeros();
    let mut max_tangential = 0.0f64;
    let mut slid = false;
    for k in 0..4000 {
        let t = k as f64 * T;
        if !slid {
            x[2] = 0.001 - 0.01 * t.min(0.2);
        }
        let r = render(&sc, &mut st, x, v, t);
        if let Some(d) = r.desired {
            slid = true;
            max_tangential = max_tangential.max(r.force[0].abs());
            // Next tick the hand is where the profile wants it.
            let next = d.position[0] + d.velocity[0] * T + 0.5 * d.acceleration[0] * T * T;
            v = Vector3::new(d.velocity[0], 0.0, 0.0);
            x[0] = next;
        }
    }
    assert!(slid);
    assert!(max_tangential < 0.02, "{max_tangential}");
}

// ---------------------------------------------------------------------------------------
// The passivity check

#[test]
fn passivity_check_numbers_for_the_prototype() {
    let dev = Device::prototype();
    let b = passivity::handle_damping(&dev).unwrap();
    assert!((b - 1e-3 / (0.065 * 0.065)).abs() < 1e-12);
    assert!((b - 0.2367).abs() < 1e-4);
    assert!((passivity::k_max(b, 0.0, 10_000.0) - 4733.7).abs() < 0.1);
    assert!((passivity::k_max(b, 0.05, 10_000.0) - 3733.7).abs() < 0.1);
    assert!((passivity::k_max(b, 0.0, 1000.0) - 473.37).abs() < 0.01);
    assert_eq!(passivity::k_max(b, 0.3, 10_000.0), 0.0);
    // The shipped wall passes with its margin.
    let wall = Scene::shipped("wall").unwrap();
    let rep = passivity::check_device(
        &wall,
        &dev,
        10_000.0,
        rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 }.damping_factor(10_000.0),
        None,
    );
    assert!(rep.passive());
    assert_eq!(rep.elements.len(), 1);
    assert!((rep.elements[0].margin() - (3733.7 - 500.0)).abs() < 0.1);
    assert_eq!(rep.enforce(PassivityPolicy::Refuse), Ok(vec![]));
    assert!(rep.describe(&rep.elements[0]).contains("passive at 10000 Hz"));
    // At 1 kHz the same wall breaks it: K_max = 2 (0.2367 − 0.05) 1000 = 373 N/m.
    let rep = passivity::check_device(
        &wall,
        &dev,
        1000.0,
        rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 }.damping_factor(1000.0),
        None,
    );
    assert!(!rep.passive());
    let w = rep.enforce(PassivityPolicy::Warn).unwrap();
    assert_eq!(w.len(), 1);
    assert!(w[0].starts_with("warning: object 0 (plane): K = 500 N/m"), "{}", w[0]);
    assert!(w[0].contains("exceeds it by 126.6 N/m"), "{}", w[0]);
    assert!(w[0].contains("at a servo rate above 1339 Hz"), "{}", w[0]);
    // A 6000 N/m wall at 10 kHz: warn by default, refuse with the flag, saying by how much.
    let stiff = scene(vec![floor(-10.0, 6000.0)], vec![]);
    let rep = passivity::check_device(
        &stiff,
        &dev,
        10_000.0,
        rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 }.damping_factor(10_000.0),
        None,
    );
    let warn = rep.enforce(PassivityPolicy::Warn).unwrap();
    assert!(warn[0].contains("exceeds it by 1266.3 N/m"), "{}", warn[0]);
    let err = rep.enforce(PassivityPolicy::Refuse).unwrap_err();
    assert!(err.contains("object 0 (plane)") && err.contains("1266.3 N/m") && err.contains("b = 0.2367"), "{err}");
    // A measured Z-width at the rate puts its bound beside each element's; the verdict stays
    // the analytic one. Between grid points the lesser neighbour holds.
    let z = passivity::MeasuredZWidth { rate_hz: 10_000.0, points: vec![[0.0, 9000.0], [0.05, 7000.0], [0.1, 5000.0]] };
    assert_eq!((z.k_max(0.0), z.k_max(0.02), z.k_max(0.1), z.k_max(0.2)), (Some(9000.0), Some(7000.0), Some(5000.0), None));
    let g = rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 }.damping_factor(10_000.0);
    let rep = passivity::check_device(&stiff, &dev, 10_000.0, g, Some(&z));
    assert!(!rep.passive());
    assert_eq!(rep.elements[0].measured_k_max, Some(9000.0));
    let line = rep.describe(&rep.elements[0]);
    assert!(line.contains("exceeds it by 1266.3 N/m"), "{line}");
    assert!(line.ends_with("the measured Z-width at 10000 Hz holds K up to 9000.0 N/m at this damping: inside it"), "{line}");
    let z5 = passivity::MeasuredZWidth { rate_hz: 10_000.0, points: vec![[0.0, 5000.0]] };
    let rep5 = passivity::check_device(&stiff, &dev, 10_000.0, g, Some(&z5));
    let line = rep5.describe(&rep5.elements[0]);
    assert!(line.ends_with("holds K up to 5000.0 N/m at this damping: outside it"), "{line}");
    // One measured at another rate is not used.
    let at_1k = passivity::MeasuredZWidth { rate_hz: 1000.0, ..z.clone() };
    let rep = passivity::check_device(&stiff, &dev, 10_000.0, g, Some(&at_1k));
    assert_eq!((rep.measured_rate_hz, rep.elements[0].measured_k_max), (None, None));
    assert!(z.check().is_ok());
    let twice = passivity::MeasuredZWidth { rate_hz: 10_000.0, points: vec![[0.0, 9000.0], [0.0, 7000.0]] };
    assert_eq!(twice.check().unwrap_err().to_string(), "points[1] = 0: each damping once");
    // Virtual damping at or above b: nothing is passive, at any rate.
    let visc = scene(vec![], vec![ForceField::Viscosity { damping: 2.0 }]);
    let rep = passivity::check_device(
        &visc,
        &dev,
        10_000.0,
        rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 }.damping_factor(10_000.0),
        None,
    );
    assert!(!rep.passive());
    assert!(rep.describe(&rep.elements[0]).contains("at any stiffness"));
    // Fields acting everywhere add to each object's K and B.
    let both = scene(
        vec![floor(-10.0, 3000.0).with_damping(0.05)],
        vec![ForceField::Spring { anchor: Vector3::zeros(), stiffness: 500.0, damping: 0.05 }],
    );
    let rep = passivity::check_device(
        &both,
        &dev,
        10_000.0,
        rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 }.damping_factor(10_000.0),
        None,
    );
    let e = rep.elements.iter().find(|e| e.element.starts_with("object 0")).unwrap();
    assert_eq!((e.stiffness, e.damping), (3500.0, 0.1));
    assert!(!e.passive && (e.k_max - 2733.7).abs() < 0.1);
    // Every shipped scene is passive on the prototype at 10 kHz.
    for name in Scene::shipped_names() {
        let rep = passivity::check_device(
            &Scene::shipped(name).unwrap(),
            &dev,
            10_000.0,
            rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 }.damping_factor(10_000.0),
            None,
        );
        assert!(rep.passive(), "{name}: {:?}", rep.enforce(PassivityPolicy::Warn));
    }
    // A device without joint friction has no damping to count on.
    let mut p = dev.params.clone();
    p.friction = None;
    let bare = Device::new(p).unwrap();
    let rep = passivity::check_device(
        &wall,
        &bare,
        10_000.0,
        rcube_runtime::velocity::VelocityConfig::Foaw { window_ms: 6.0, noise_counts: 1.0 }.damping_factor(10_000.0),
        None,
    );
    assert!(!rep.passive() && rep.header().contains("no [friction] section"));
}

// ---------------------------------------------------------------------------------------
// Scene files

fn load(text: &str) -> Result<Scene, SceneError> {
    Scene::from_toml_str(text, "scenes/bad.toml")
}

const HEAD: &str = "format_version = 1\nname = \"bad\"\n";

#[test]
fn bad_scene_files_give_clear_errors_naming_the_object_and_field() {
    let plane = "[[object]]\ntype = \"plane\"\npoint_mm = [0, 0, -10]\nnormal = [0, 0, 1]\nstiffness_n_per_m = 500\n";
    let cases: Vec<(String, &str)> = vec![
        (
            "[[object]]\ntype = \"plane\"\npoint_mm = [0, 0, -10]\nnormal = [0, 0, 1]\n".into(),
            "scenes/bad.toml: object 0 (plane): stiffness_n_per_m: missing",
        ),
        (
            format!("{plane}[[object]]\ntype = \"box\"\ncenter_mm = [0, 0, 0]\nsize_mm = [1, 1, 1]\nradius_mm = 3\nstiffness_n_per_m = 1\n"),
            "scenes/bad.toml: object 1 (box): radius_mm: unknown field `radius_mm`",
        ),
        (
            "[[object]]\ntype = \"sphere\"\ncenter_mm = [0, 0, 0]\nradius_mm = nan\nstiffness_n_per_m = 1\n".into(),
            "object 0 (sphere): radius_mm: radius_mm = NaN: must be a finite number",
        ),
        (
            "[[object]]\ntype = \"plane\"\npoint_mm = [0, inf, 0]\nnormal = [0, 0, 1]\nstiffness_n_per_m = 1\n".into(),
            "object 0 (plane): point_mm: point_mm = [0, inf, 0]: every coordinate must be a finite number",
        ),
        (
            "[[object]]\ntype = \"plane\"\npoint_mm = [0, 0, 0]\nnormal = [0, 0, 1]\nstiffness_n_per_m = -5\n".into(),
            "object 0 (plane): stiffness_n_per_m: stiffness_n_per_m = -5: must be positive",
        ),
        (
            "[[object]]\ntype = \"plane\"\npoint_mm = [0, 0, 0]\nnormal = [0, 0, 1]\nstiffness_n_per_m = inf\n".into(),
            "object 0 (plane): stiffness_n_per_m: stiffness_n_per_m = inf: must be a finite number",
        ),
        (
            format!("{plane}{plane}[[object]]\ntype = \"box\"\ncenter_mm = [0, 0, 0]\nsize_mm = [10, 0, 5]\nstiffness_n_per_m = 1\n"),
            "object 2 (box): size_mm: size_mm = [10, 0, 5]: every edge length must be a positive finite number",
        ),
        (
            "[[object]]\ntype = \"sphere\"\ncenter_mm = [0, 0, 0]\nradius_mm = 0\nstiffness_n_per_m = 1\n".into(),
            "object 0 (sphere): radius_mm: radius_mm = 0: must be positive",
        ),
        (
            "[[object]]\ntype = \"plane\"\npoint_mm = [0, 0, 0]\nnormal = [0, 0, 0]\nstiffness_n_per_m = 1\n".into(),
            "object 0 (plane): normal: normal = [0, 0, 0]: must not be zero",
        ),
        (
            format!("{plane}friction_static = 0.3\nfriction_dynamic = 0.5\n"),
            "object 0 (plane): friction_dynamic: friction_dynamic = 0.5: must not exceed friction_static = 0.3",
        ),
        (
            format!("{plane}friction_static = -0.3\n"),
            "object 0 (plane): friction_static: friction_static = -0.3: must not be negative",
        ),
        (
            "[[object]]\ntype = \"mesh\"\nvertices_mm = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]\ntriangles = [[0, 2, 1], [0, 1, 9]]\nstiffness_n_per_m = 1\n".into(),
            "object 0 (mesh): triangles[1]: [0, 1, 9]: vertex index 9 is out of range (the mesh has 4 vertices, indices 0..3)",
        ),
        (
            "[[object]]\ntype = \"mesh\"\nvertices_mm = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 0, 1]]\ntriangles = [[0, 1, 3], [0, 1, 2]]\nstiffness_n_per_m = 1\n".into(),
            "object 0 (mesh): triangles[1]: [0, 1, 2]: degenerate triangle (area 0 mm²)",
        ),
        (
            "[[object]]\ntype = \"mesh\"\nvertices_mm = [[0, 0, 0], [1, 0, 0]]\ntriangles = [[0, 1, 1]]\nstiffness_n_per_m = 1\n".into(),
            "object 0 (mesh): triangles[0]: [0, 1, 1]: degenerate triangle",
        ),
        (
            "[[object]]\ntype = \"mesh\"\nvertices_mm = [[0, 0, 0], [1, 0, nan], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nstiffness_n_per_m = 1\n".into(),
            "object 0 (mesh): vertices_mm[1]: vertices_mm[1] = [1, 0, NaN]: every coordinate must be a finite number",
        ),
        (
            "[[object]]\ntype = \"sphere\"\ncenter_mm = [0, 0, 0]\nradius_mm = \"big\"\nstiffness_n_per_m = 1\n".into(),
            "object 0 (sphere): radius_mm: invalid type: string \"big\", expected f64",
        ),
        (
            "[[object]]\ntype = \"sphere\"\ncenter_mm = [0, 0]\nradius_mm = 1\nstiffness_n_per_m = 1\n".into(),
            "object 0 (sphere): center_mm: invalid length 2, expected an array of length 3",
        ),
        (
            "[[object]]\ntype = \"cone\"\n".into(),
            "object 0: type: type = \"cone\": unknown, give one of \"plane\", \"box\", \"sphere\", \"mesh\"",
        ),
        ("[[object]]\nradius_mm = 3\n".into(), "object 0: type: missing"),
        (
            "[[object]]\ntype = \"sphere\"\ncenter_mm = [0, 0, 0]\nradius_mm = 1\nstiffness_n_per_m = 1\n[object.texture]\namplitude_mm = 0.1\nwavelength_mm = 2\n".into(),
            "object 0 (sphere): texture: a texture needs flat faces",
        ),
        (
            format!("{plane}[object.texture]\namplitude_mm = 0.1\nwavelength_mm = 0\n"),
            "object 0 (plane): texture.wavelength_mm: texture.wavelength_mm = 0: must be positive",
        ),
        (
            format!("{plane}[object.texture]\nwavelength_mm = 2\n"),
            "object 0 (plane): texture.amplitude_mm: missing",
        ),
        (
            format!("{plane}[object.texture]\namplitude_mm = 0.1\nwavelength_mm = 2\nroughness = 3\n"),
            "object 0 (plane): texture.roughness: unknown field `roughness`",
        ),
        (
            format!("{plane}[object.ice]\nthreshold_n = 1\nslide_mm = 20\nduration_s = 0.05\ndirection = [1, 0, 0]\n"),
            "object 0 (plane): ice.duration_s: ice.duration_s = 0.05: must be at least 1/7 s",
        ),
        (
            format!("{plane}[object.ice]\nthreshold_n = 1\nslide_mm = 20\nduration_s = 0.3\ndirection = [0, 0, -1]\n"),
            "object 0 (plane): ice.direction: ice.direction = [0, 0, -1]: must run along the plane",
        ),
        (
            format!("{plane}[object.ice]\nthreshold_n = 0\nslide_mm = 20\nduration_s = 0.3\ndirection = [1, 0, 0]\n"),
            "object 0 (plane): ice.threshold_n: ice.threshold_n = 0: must be positive",
        ),
        (
            "[[field]]\ntype = \"magnet\"\npoint_mm = [0, 0, 0]\nstiffness_n_per_m = 100\n".into(),
            "field 0 (magnet): radius_mm: missing",
        ),
        (
            "[[field]]\ntype = \"viscosity\"\ndamping_n_s_per_m = -1\n".into(),
            "field 0 (viscosity): damping_n_s_per_m: damping_n_s_per_m = -1: must not be negative",
        ),
        (
            "[[field]]\ntype = \"fixture_line\"\npoint_mm = [0, 0, 0]\ndirection = [0, 0, 0]\nstiffness_n_per_m = 100\n".into(),
            "field 0 (fixture_line): direction: direction = [0, 0, 0]: must not be zero",
        ),
        ("[[field]]\ntype = \"vortex\"\n".into(), "field 0: type: type = \"vortex\": unknown"),
        ("colour = \"red\"\n".into(), "scenes/bad.toml: colour: unknown key at the top level"),
        ("[object]\ntype = \"plane\"\n".into(), "scenes/bad.toml: object: must be an array of tables: write [[object]]"),
    ];
    for (body, want) in &cases {
        let text = format!("{HEAD}{body}");
        let err = load(&text).expect_err(want).to_string();
        assert!(err.contains(want), "\n got: {err}\nwant: {want}");
        assert!(err.starts_with("scenes/bad.toml: "), "{err}");
    }
    // Top level: version, name, syntax.
    let e = load("name = \"x\"\n").unwrap_err().to_string();
    assert_eq!(e, "scenes/bad.toml: format_version: missing (give format_version = 1)");
    let e = load("format_version = 2\nname = \"x\"\n").unwrap_err().to_string();
    assert!(e.contains("format_version = 2 is not supported"), "{e}");
    let e = load("format_version = 1\n").unwrap_err().to_string();
    assert_eq!(e, "scenes/bad.toml: name: missing");
    let e = load("format_version = 1\nname = \"x\"\n[[object]\n").unwrap_err().to_string();
    assert!(e.contains("line 3"), "{e}");
    let e = Scene::from_toml_file(std::path::Path::new("no/such/scene.toml")).unwrap_err().to_string();
    assert!(e.starts_with("no/such/scene.toml: cannot read the scene file"), "{e}");
    // Built in code, the same checks name the object.
    let e = Scene::new("x", "", vec![floor(0.0, 1.0), Object::sphere(Vector3::zeros(), -1.0, 10.0)], vec![]).unwrap_err();
    assert_eq!(e.to_string(), "scene: object 1 (sphere): radius_mm: radius_mm = -1000: must be positive");
    assert!(Object::plane(Vector3::zeros(), Vector3::zeros(), 1.0).is_err());
}

#[test]
fn a_scene_file_gives_the_scene_built_in_code() {
    let text = format!(
        "{HEAD}description = \"two\"\n\
         [[object]]\ntype = \"box\"\ncenter_mm = [1, 2, -20]\nsize_mm = [40, 30, 20]\nrotation_deg = 90\nstiffness_n_per_m = 700\ndamping_n_s_per_m = 0.1\nfriction_static = 0.4\n\
         [object.texture]\namplitude_mm = 0.1\nwavelength_mm = 2\n\
         [[field]]\ntype = \"snap_line\"\npoint_mm = [0, 0, -10]\ndirection = [0, 2, 0]\nradius_mm = 5\nstiffness_n_per_m = 100\n"
    );
    let s = load(&text).unwrap();
    assert_eq!((s.name(), s.description()), ("bad", "two"));
    let o = &s.objects()[0];
    let Shape::Box(b) = &o.shape else { panic!("a box") };
    assert!(
        (b.center - mm(Vector3::new(1.0, 2.0, -20.0))).norm() < 1e-15
            && (b.half - mm(Vector3::new(20.0, 15.0, 10.0))).norm() < 1e-15
    );
    assert!((b.angle - PI / 2.0).abs() < 1e-15);
    assert_eq!((o.stiffness, o.damping, o.friction.mu_static, o.friction.mu_dynamic), (700.0, 0.1, 0.4, 0.4));
    let t = o.texture.unwrap();
    assert_eq!((t.amplitude, t.wavelength, t.noise, t.seed), (0.1 * MM, 2.0 * MM, 0.0, 0));
    let ForceField::SnapLine { direction, radius, .. } = s.fields()[0] else { panic!("a snap line") };
    assert_eq!(direction, Vector3::new(0.0, 1.0, 0.0));
    assert!((radius - 0.005).abs() < 1e-15);
}

// ---------------------------------------------------------------------------------------
// Allocation-free ticks, swaps, odd inputs

fn everything() -> Scene {
    let ice = Ice {
        threshold: 0.5,
        slide: 0.01,
        duration: 0.2,
        direction: Vector3::new(0.0, 1.0, 0.0),
        stiffness: 1500.0,
        damping: 0.05,
    };
    let tex = Texture { amplitude: 0.2e-3, wavelength: 3e-3, noise: 0.05e-3, seed: 1 };
    scene(
        vec![
            floor(-10.0, 500.0).with_damping(0.05).with_texture(tex).with_friction(0.3, 0.2),
            Object::cuboid(mm(Vector3::new(15.0, 0.0, -15.0)), mm(Vector3::new(10.0, 10.0, 10.0)), 0.3, 600.0)
                .with_friction(0.5, 0.3),
            Object::sphere(mm(Vector3::new(-15.0, 0.0, -12.0)), 0.005, 400.0).with_friction(0.4, 0.2),
            octahedron(Vector3::new(0.0, 15.0, -12.0), 6.0, 400.0),
            Object::plane(mm(Vector3::new(0.0, -15.0, 0.0)), Vector3::new(0.0, 1.0, 0.0), 500.0)
                .unwrap()
                .with_ice(Ice { direction: Vector3::new(1.0, 0.0, 0.0), ..ice }),
        ],
        vec![
            ForceField::Viscosity { damping: 0.05 },
            ForceField::Magnet { point: mm(Vector3::new(0.0, 0.0, 10.0)), radius: 0.01, stiffness: 100.0, damping: 0.0 },
            ForceField::FixturePlane {
                point: Vector3::zeros(),
                normal: Vector3::new(1.0, 0.0, 0.0),
                stiffness: 10.0,
                damping: 0.0,
                release: None,
            },
        ],
    )
}

#[test]
fn rendering_a_tick_does_not_allocate() {
    let sc = everything();
    let other = Scene::shipped("box").unwrap();
    let mut st = SceneState::with_capacity(8);
    let (_, n) = counted(|| vec![0u8; 16].len());
    assert!(n >= 1, "the counter counts");
    let path = |t: f64| {
        let w = 2.0 * PI * 0.5;
        Vector3::new(0.02 * (w * t).sin(), -0.018 * (0.7 * w * t).cos(), -0.011 + 0.004 * (3.0 * w * t).sin())
    };
    let mut total = 0;
    let mut contacts = 0;
    let mut slid = false;
    let mut slipped = false;
    for k in 0..40_000 {
        let t = k as f64 * T;
        let x = path(t);
        let v = (path(t + T) - x) * (1.0 / T);
        // Swap to another scene and back now and then (within the capacity).
        let sc_now = if (k / 5000) % 4 == 3 { &other } else { &sc };
        let (r, n) = counted(|| render(sc_now, &mut st, x, v, t));
        total += n;
        contacts += r.contacts;
        slid |= r.sliding;
        slipped |= r.desired.is_some();
        assert!(r.force.iter().all(|f| f.is_finite()));
    }
    assert!(contacts > 10_000 && slid && slipped, "the path exercises contacts, friction and ice");
    assert_eq!(total, 0, "rendering allocated {total} times");
}

#[test]
fn swapping_scenes_resets_the_state_and_a_handle_inside_feels_nothing_until_it_leaves() {
    let wall = Scene::shipped("wall").unwrap();
    let block = Scene::shipped("box").unwrap();
    let mut st = SceneState::new(&wall);
    render(&wall, &mut st, Vector3::new(0.0, 0.0, 0.0), Vector3::zeros(), 0.0);
    let r = render(&wall, &mut st, Vector3::new(0.0, 0.0, -0.012), Vector3::zeros(), T);
    assert!(r.in_contact && r.force[2] > 0.0);
    // Swapped while the handle is 2 mm inside the box: no force (no jolt) ...
    let r = render(&block, &mut st, Vector3::new(0.0, 0.0, -0.012), Vector3::zeros(), 2.0 * T);
    assert_eq!(st.scene_id(), block.id());
    assert_eq!(r.force, Vector3::zeros());
    let r = render(&block, &mut st, Vector3::new(0.0, 0.0, -0.013), Vector3::zeros(), 3.0 * T);
    assert_eq!(r.force, Vector3::zeros());
    // ... until the handle has come out; then the box is solid.
    render(&block, &mut st, Vector3::new(0.0, 0.0, -0.009), Vector3::zeros(), 4.0 * T);
    let r = render(&block, &mut st, Vector3::new(0.0, 0.0, -0.012), Vector3::zeros(), 5.0 * T);
    assert!(r.in_contact && (r.force[2] - 500.0 * 0.002).abs() < 1e-9);
    // A clone is the same scene (no reset); reset() starts afresh.
    let again = block.clone();
    let r = render(&again, &mut st, Vector3::new(0.0, 0.0, -0.012), Vector3::zeros(), 6.0 * T);
    assert!(r.in_contact);
    st.reset();
    assert!(st.object(0).unwrap().proxy().is_none());
    let r = render(&again, &mut st, Vector3::new(0.0, 0.0, -0.012), Vector3::zeros(), 7.0 * T);
    assert!(!r.in_contact);
}

#[test]
fn non_finite_inputs_give_zero_force_and_leave_the_state() {
    let wall = Scene::shipped("wall").unwrap();
    let mut st = SceneState::new(&wall);
    render(&wall, &mut st, Vector3::zeros(), Vector3::zeros(), 0.0);
    render(&wall, &mut st, Vector3::new(0.0, 0.0, -0.012), Vector3::zeros(), T);
    let before = *st.object(0).unwrap();
    for (x, v) in
        [(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros()), (Vector3::zeros(), Vector3::new(0.0, f64::INFINITY, 0.0))]
    {
        let r = render(&wall, &mut st, x, v, 2.0 * T);
        assert_eq!(r.force, Vector3::zeros());
        assert_eq!(*st.object(0).unwrap(), before);
    }
}

// ---------------------------------------------------------------------------------------
// The shipped scenes

#[test]
fn all_shipped_scenes_load_and_meet_the_push_and_stroke_scripts() {
    let names = Scene::shipped_names();
    assert_eq!(names, ["wall", "box", "ice", "stick-slip", "texture", "viscous", "magnet"]);
    // Every file in scenes/ is shipped, and the compiled-in text is the file's.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    on_disk.sort();
    let mut shipped: Vec<String> = names.iter().map(|n| format!("{n}.toml")).collect();
    shipped.sort();
    assert_eq!(on_disk, shipped);
    for name in names {
        let sc = Scene::shipped(name).unwrap();
        assert_eq!(sc.name(), name);
        assert!(!sc.description().is_empty());
        let from_file = Scene::from_toml_file(&dir.join(format!("{name}.toml"))).unwrap();
        assert_eq!(from_file.objects(), sc.objects());
        assert_eq!(Scene::shipped_text(name).unwrap(), std::fs::read_to_string(dir.join(format!("{name}.toml"))).unwrap());
    }
    assert!(Scene::shipped("nope").is_none());
    // The push script's target path (taken as the device point): the surfaces are met 10 mm
    // below the centre.
    let push = HandScript::parse("push").unwrap();
    for name in ["wall", "box", "ice", "stick-slip", "texture"] {
        let sc = Scene::shipped(name).unwrap();
        let mut st = SceneState::new(&sc);
        let mut first = None;
        drive(
            &sc,
            &mut st,
            0,
            15_000,
            |t| push.target(t.max(0.0)).unwrap().0.into(),
            |_, x, r| {
                if r.in_contact && first.is_none() {
                    first = Some(x[2]);
                }
                if r.in_contact {
                    assert!(r.force[2] > 0.0, "{name}: pushes up");
                }
            },
        );
        let z = first.unwrap_or_else(|| panic!("{name}: push meets no surface"));
        assert!(z <= -0.010 && z > -0.0101, "{name}: met at z = {z}");
    }
    // The ice lets go under the push's press (the twin's steady press is about 0.94 N; here
    // the hand is rigid, so the force reaches k·5 mm = 2.5 N).
    let ice = Scene::shipped("ice").unwrap();
    let mut st = SceneState::new(&ice);
    let mut slipped = false;
    drive(&ice, &mut st, 0, 15_000, |t| push.target(t.max(0.0)).unwrap().0.into(), |_, _, r| slipped |= r.desired.is_some());
    assert!(slipped);
    // The stroke stays on the box's top; a wider one runs off its edge at x = 40 mm: contact is
    // lost past it, and the handle never gets into the block.
    let stroke = HandScript::parse("stroke").unwrap();
    let bx = Scene::shipped("box").unwrap();
    let mut st = SceneState::new(&bx);
    drive(
        &bx,
        &mut st,
        0,
        50_000,
        |t| stroke.target(t.max(0.0)).unwrap().0.into(),
        |_, x, r| {
            if x[2] < -0.0101 {
                assert!(r.in_contact && (r.proxy[2] + 0.010).abs() < 1e-12);
            }
        },
    );
    let stroke = HandScript::parse("stroke:amplitude=0.045").unwrap();
    let mut st = SceneState::new(&bx);
    let mut off_edge = false;
    drive(
        &bx,
        &mut st,
        0,
        50_000,
        |t| stroke.target(t.max(0.0)).unwrap().0.into(),
        |_, x, r| {
            if x[0] > 0.041 && x[2] < -0.0149 {
                off_edge |= !r.in_contact;
            }
            assert!(bx.objects()[0].shape.signed_distance(st_proxy(r, x)) >= -1e-9);
        },
    );
    assert!(off_edge);
    // Viscous: −b v; magnet: pulls the push down into it.
    let visc = Scene::shipped("viscous").unwrap();
    let mut st = SceneState::new(&visc);
    let r = render(&visc, &mut st, Vector3::zeros(), Vector3::new(0.0, 0.0, -0.02), 0.0);
    assert!((r.force - Vector3::new(0.0, 0.0, 0.2 * 0.02)).norm() < 1e-12);
    let mag = Scene::shipped("magnet").unwrap();
    let mut st = SceneState::new(&mag);
    let r = render(&mag, &mut st, push.target(0.3).unwrap().0.into(), Vector3::zeros(), 0.3);
    assert!(r.force[2] < -0.05, "{:?}", r.force);
}

#[test]
fn the_slide_feedforward_is_the_models_inverse_dynamics_along_the_profile() {
    use rcube_model::{dynamics, kinematics, Configuration, Vector3};
    use rcube_runtime::render::ice::min_jerk;
    use rcube_runtime::render::{feedforward_torque, DesiredMotion};
    let dev = Device::prototype();
    let centre_w = dev.c_wr * dev.workspace_center();
    // A 30 mm slide along x(W) in 1/7 s, 10 mm below the centre.
    let (l, d) = (0.03, 1.0 / 7.0);
    let desired = |t: f64| {
        let (s, ds, dds) = min_jerk(t / d);
        DesiredMotion {
            position: Vector3::new(l * s, 0.0, -0.01),
            velocity: Vector3::new(l * ds / d, 0.0, 0.0),
            acceleration: Vector3::new(l * dds / (d * d), 0.0, 0.0),
            object: 0,
            progress: t / d,
        }
    };
    let theta_at = |t: f64| {
        let p = centre_w + Vector3::from(desired(t).position);
        kinematics::inverse(&dev, &(dev.c_wr.transpose() * p)).unwrap()
    };
    let mut peak = 0.0f64;
    for i in 1..40 {
        let t = i as f64 / 40.0 * d;
        let h = 1e-5;
        let (th, a, b) = (theta_at(t), theta_at(t - h), theta_at(t + h));
        let dth = (b - a) / (2.0 * h);
        let ddth = (b - 2.0 * th + a) / (h * h);
        let want = dynamics::inverse_dynamics(&dev, &th, &dth, &ddth, &Vector3::zeros(), false);
        let got = feedforward_torque(&dev, &Configuration::new(&dev, &th), &desired(t));
        for j in 0..3 {
            assert!((got[j] - want[j]).abs() < 1e-4 * (1.0 + want[j].abs()), "t = {t}: {got:?} vs {want:?}");
        }
        peak = peak.max(got.iter().fold(0.0, |m, x| m.max(x.abs())));
    }
    // About 0.2 N·m at the worst instant of this slide on the prototype.
    assert!(peak > 0.1 && peak < 0.3, "{peak}");
}
