//! Rendering a scene of 10 objects (planes with friction, texture and ice, boxes, a thin
//! plate, spheres, an octahedron and an icosahedron mesh) and 3 fields, per tick: along a
//! device path that touches, slides over and leaves them in turn, and in the worst case, with
//! all ten touched at once; then the same two with all ten objects moving (a third driven by
//! pose updates at 100 Hz, taken in the timed tick, a third on a sine, a third on keyframes);
//! and curve fixtures: a spline, the longest polyline, and the nearest-point search's worst
//! case (the hand at the centre of a circle).
//! Goal: ≤ 2 µs p99 added to a tick, moving or not.
//!
//!   cargo bench -p rcube-runtime --bench render
//!
//! Criterion gives the mean; a manual loop then times every call on its own (1 ns bins) for
//! the p50, p99 and p99.9, and prints the timer's own cost, which those include.

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use rcube_runtime::render::Vector3;
#[path = "../tests/integration/shapes/mod.rs"]
mod shapes;
use shapes::{bumpy_sphere, icosahedron, mm, octahedron};

use rcube_runtime::render::curve::{Curve, MAX_SEGMENTS};
use rcube_runtime::render::motion::{q_axis_angle, Path, MAX_SPEED};
use rcube_runtime::render::{render, ForceField, Ice, Object, PoseUpdate, Scene, SceneState, Texture};

const T: f64 = 1e-4;

fn ten_objects() -> Scene {
    let tex = Texture { amplitude: 0.25e-3, wavelength: 3e-3, noise: 0.05e-3, seed: 7 };
    let ice = Ice {
        threshold: 0.8,
        slide: 0.01,
        duration: 0.25,
        direction: Vector3::new(1.0, 0.0, 0.0),
        stiffness: 2000.0,
        damping: 0.05,
    };
    let objects = vec![
        Object::plane(mm(Vector3::new(0.0, 0.0, -10.0)), Vector3::new(0.0, 0.0, 1.0), 500.0)
            .unwrap()
            .with_damping(0.05)
            .with_friction(0.6, 0.3),
        Object::plane(mm(Vector3::new(30.0, 0.0, 0.0)), Vector3::new(-1.0, 0.0, 0.2), 500.0).unwrap().with_texture(tex),
        Object::plane(mm(Vector3::new(0.0, -30.0, 0.0)), Vector3::new(0.0, 1.0, 0.0), 500.0)
            .unwrap()
            .with_friction(0.02, 0.01)
            .with_ice(ice),
        Object::cuboid(mm(Vector3::new(10.0, 10.0, -8.0)), mm(Vector3::new(12.0, 12.0, 8.0)), 0.4, 600.0).with_friction(0.5, 0.4),
        Object::cuboid(mm(Vector3::new(-12.0, 8.0, -6.0)), mm(Vector3::new(20.0, 20.0, 1.0)), 0.0, 800.0),
        Object::sphere(mm(Vector3::new(-10.0, -10.0, -10.0)), 0.008, 400.0).with_friction(0.3, 0.2),
        Object::sphere(mm(Vector3::new(12.0, -12.0, -4.0)), 0.005, 400.0),
        octahedron(Vector3::new(0.0, 15.0, -8.0), 6.0, 400.0),
        icosahedron(Vector3::new(-15.0, -15.0, 5.0), 8.0, 400.0),
        Object::cuboid(mm(Vector3::new(0.0, 0.0, -25.0)), mm(Vector3::new(60.0, 60.0, 10.0)), 0.0, 500.0),
    ];
    let fields = vec![
        ForceField::Viscosity { damping: 0.05 },
        ForceField::Magnet { point: mm(Vector3::new(0.0, 0.0, 5.0)), radius: 0.01, stiffness: 100.0, damping: 0.02 },
        ForceField::FixturePlane {
            point: Vector3::zeros(),
            normal: Vector3::new(0.0, 1.0, 0.0),
            stiffness: 10.0,
            damping: 0.0,
            release: None,
        },
    ];
    Scene::new("bench", "10 objects, 3 fields", objects, fields).unwrap()
}

/// Ten objects all touched at once around the origin (the worst case per tick): the device
/// comes down from above and circles 1.5 mm deep under surfaces that all pass near z = 0.
fn ten_in_contact() -> Scene {
    let tex = Texture { amplitude: 0.1e-3, wavelength: 3e-3, noise: 0.02e-3, seed: 1 };
    let ice = Ice {
        threshold: 0.5,
        slide: 0.005,
        duration: 0.2,
        direction: Vector3::new(1.0, 0.0, 0.0),
        stiffness: 1000.0,
        damping: 0.0,
    };
    let objects = vec![
        Object::plane(Vector3::zeros(), Vector3::new(0.0, 0.0, 1.0), 200.0).unwrap().with_friction(0.5, 0.3).with_texture(tex),
        Object::plane(Vector3::zeros(), Vector3::new(0.3, 0.0, 1.0), 200.0).unwrap().with_friction(0.4, 0.3),
        Object::plane(Vector3::zeros(), Vector3::new(-0.3, 0.2, 1.0), 200.0).unwrap().with_friction(0.02, 0.01).with_ice(ice),
        Object::cuboid(mm(Vector3::new(0.0, 0.0, -20.0)), mm(Vector3::new(60.0, 60.0, 40.0)), 0.0, 200.0).with_friction(0.5, 0.4),
        Object::cuboid(mm(Vector3::new(0.0, 0.0, -20.0)), mm(Vector3::new(50.0, 50.0, 40.0)), 0.5, 200.0).with_texture(tex),
        Object::sphere(mm(Vector3::new(0.0, 0.0, -100.0)), 0.1, 200.0),
        Object::sphere(mm(Vector3::new(0.0, 0.0, -50.0)), 0.05, 200.0).with_friction(0.3, 0.2),
        icosahedron(Vector3::new(0.0, 0.0, -30.0), 30.0, 200.0),
        octahedron(Vector3::new(0.0, 0.0, -20.0), 20.0, 200.0),
        Object::cuboid(mm(Vector3::new(0.0, 0.0, -0.5)), mm(Vector3::new(40.0, 40.0, 1.0)), 0.0, 200.0).with_friction(0.6, 0.5),
    ];
    let fields = vec![
        ForceField::Viscosity { damping: 0.05 },
        ForceField::Magnet { point: Vector3::zeros(), radius: 0.01, stiffness: 100.0, damping: 0.02 },
        ForceField::FixturePlane {
            point: Vector3::zeros(),
            normal: Vector3::new(0.0, 1.0, 0.0),
            stiffness: 10.0,
            damping: 0.0,
            release: None,
        },
    ];
    Scene::new("bench, all in contact", "", objects, fields).unwrap()
}

/// A curve fixture with a release force: `points` (mm), a spline or a polyline.
fn curve_fixture(points: Vec<Vector3<f64>>, spline: bool) -> Scene {
    let curve = Curve::new(points.into_iter().map(mm).collect(), spline).unwrap();
    let field = ForceField::FixtureCurve { curve, stiffness: 300.0, damping: 0.5, release: Some(3.0) };
    Scene::new("curve", "", vec![], vec![field]).unwrap()
}

/// A wavy spline across the workspace through 9 points.
fn spline_fixture() -> Scene {
    curve_fixture(
        (0..9)
            .map(|i| i as f64)
            .map(|i| Vector3::new(-28.0 + 7.0 * i, 12.0 * (1.3 * i).sin(), -10.0 + 6.0 * (0.7 * i).cos()))
            .collect(),
        true,
    )
}

/// The most segments a curve may have: a 4096-segment helix of 25 mm radius, 4 turns.
fn helix_fixture() -> Scene {
    let a = |i: usize| i as f64 * 8.0 * std::f64::consts::PI / MAX_SEGMENTS as f64;
    curve_fixture(
        (0..=MAX_SEGMENTS).map(|i| Vector3::new(25.0 * a(i).cos(), 25.0 * a(i).sin(), -20.0 + 40.0 * a(i) / 25.0)).collect(),
        false,
    )
}

/// The pruning's worst case: a 4096-segment circle about the hand, every segment as near.
fn circle_fixture() -> Scene {
    let a = |i: usize| i as f64 * 2.0 * std::f64::consts::PI / MAX_SEGMENTS as f64;
    curve_fixture((0..=MAX_SEGMENTS).map(|i| Vector3::new(25.0 * a(i).cos(), 25.0 * a(i).sin(), 0.0)).collect(), false)
}

fn at_centre(t: f64) -> Vector3<f64> {
    Vector3::new(1e-4 * (t * 10.0).sin(), 0.0, 0.0)
}

/// The same scene with every object moving by up to `reach` (m), turning by up to 0.05 rad:
/// object i driven (i % 3 = 0), on a sine (1) or on repeating keyframes (2); ice, which needs
/// a surface that stays put, is taken off.
fn moving(sc: &Scene, reach: f64) -> Scene {
    let objects = sc
        .objects()
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let mut o = o.clone();
            o.ice = None;
            match i % 3 {
                0 => o.driven(),
                1 => o.with_motion(Path::Periodic {
                    amplitude: Vector3::new(reach, 0.5 * reach, 0.0),
                    period: 0.5,
                    phase: i as f64,
                }),
                _ => o.with_motion(Path::Keyframes {
                    times: vec![0.0, 0.2, 0.5],
                    offsets: vec![Vector3::zeros(), Vector3::new(0.0, reach, 0.5 * reach), Vector3::zeros()],
                    axis: Vector3::new(0.0, 0.0, 1.0),
                    angles: vec![0.0, 0.05, 0.0],
                    repeat: true,
                }),
            }
        })
        .collect();
    Scene::new(format!("{}, moving", sc.name()), "", objects, sc.fields().to_vec()).unwrap()
}

/// The application's updates for the driven objects, every 100 ticks (100 Hz): made and
/// checked outside the tick, as the live session does, and handed to it.
fn updates(scene: &Scene, k: usize, t: f64, reach: f64) -> [Option<PoseUpdate>; 10] {
    let mut out = [None; 10];
    if !k.is_multiple_of(100) {
        return out;
    }
    let w = 2.0 * std::f64::consts::PI * 0.7;
    for (i, o) in scene.objects().iter().enumerate().take(10) {
        if o.is_driven() {
            let offset = Vector3::new(reach * (w * t).sin(), 0.0, 0.5 * reach * (w * t).cos());
            let q = q_axis_angle(Vector3::z(), 0.05 * (w * t).sin());
            out[i] = Some(PoseUpdate::checked(offset, Some(q.into_inner()), None, MAX_SPEED).unwrap());
        }
    }
    out
}

/// The tick's side of the updates: each goes to its object's state.
#[inline]
fn drive_objects(scene: &Scene, state: &mut SceneState, ups: &[Option<PoseUpdate>; 10], t: f64) {
    for (i, u) in ups.iter().enumerate() {
        if let Some(u) = u {
            state.drive(scene, i, u, t);
        }
    }
}

fn lissajous(t: f64) -> Vector3<f64> {
    let w = 2.0 * std::f64::consts::PI;
    Vector3::new(0.028 * (0.7 * w * t).sin(), 0.028 * (0.5 * w * t).cos(), -0.010 + 0.006 * (1.3 * w * t).sin())
}

fn circling(t: f64) -> Vector3<f64> {
    let w = 2.0 * std::f64::consts::PI * 2.0;
    let down = (t / 0.1).min(1.0);
    Vector3::new(0.003 * (w * t).sin() * down, 0.003 * (w * t).cos() * down - 0.003 * (1.0 - down), 0.005 - 0.0065 * down)
}

const N: usize = 1 << 16;

fn inputs(path: fn(f64) -> Vector3<f64>) -> Vec<(Vector3<f64>, Vector3<f64>, f64)> {
    (0..N)
        .map(|k| {
            let t = k as f64 * T;
            let x = path(t);
            let v = (path(t + T) - x) * (1.0 / T);
            (x, v, t)
        })
        .collect()
}

fn quantile(h: &[u64], n: u64, p: f64) -> usize {
    let want = (p * n as f64).ceil() as u64;
    let mut seen = 0;
    for (i, c) in h.iter().enumerate() {
        seen += c;
        if seen >= want {
            return i;
        }
    }
    h.len() - 1
}

/// Every call timed on its own over the whole path, several laps: 1 ns bins up to 100 µs.
fn timed(name: &str, scene: &Scene, inputs: &[(Vector3<f64>, Vector3<f64>, f64)], reach: f64) {
    let mut state = SceneState::new(scene);
    let bins = 100_000usize;
    let mut hist = vec![0u64; bins + 1];
    let mut contacts = 0usize;
    let mut total = 0u64;
    for _ in 0..8 {
        state.reset();
        for (k, &(x, v, t)) in inputs.iter().enumerate() {
            let ups = updates(scene, k, t, reach);
            let t0 = Instant::now();
            drive_objects(scene, &mut state, &ups, t);
            let r = render(scene, &mut state, black_box(x), black_box(v), t);
            let ns = t0.elapsed().as_nanos() as usize;
            black_box(r.force);
            contacts += r.contacts;
            hist[ns.min(bins)] += 1;
            total += 1;
        }
    }
    let mut timer = vec![0u64; 10_001];
    for _ in 0..200_000 {
        let t0 = Instant::now();
        let ns = black_box(t0).elapsed().as_nanos() as usize;
        timer[ns.min(10_000)] += 1;
    }
    let mean = hist.iter().enumerate().map(|(i, c)| i as f64 * *c as f64).sum::<f64>() / total as f64;
    println!(
        "{name}: {total} ticks timed one by one ({:.2} objects in contact on average): mean {mean:.0} ns, \
         p50 {} ns, p99 {} ns, p99.9 {} ns, max {} ns (the timer itself: p50 {} ns, p99 {} ns, included)",
        contacts as f64 / total as f64,
        quantile(&hist, total, 0.5),
        quantile(&hist, total, 0.99),
        quantile(&hist, total, 0.999),
        hist.iter().rposition(|&c| c > 0).unwrap_or(0),
        quantile(&timer, 200_000, 0.5),
        quantile(&timer, 200_000, 0.99),
    );
}

fn bench(c: &mut Criterion) {
    let (path, contact) = (ten_objects(), ten_in_contact());
    // Moving: by 3 mm along the path; by 0.5 mm in contact (all ten stay touched).
    let cases = [
        ("render, 10 objects + 3 fields, Lissajous path", path.clone(), inputs(lissajous), 0.0),
        ("render, 10 objects all in contact + 3 fields", contact.clone(), inputs(circling), 0.0),
        ("render, 10 moving objects + 3 fields, Lissajous path", moving(&path, 0.003), inputs(lissajous), 0.003),
        ("render, 10 moving objects all in contact + 3 fields", moving(&contact, 0.0005), inputs(circling), 0.0005),
        ("render, spline fixture (9 points), Lissajous path", spline_fixture(), inputs(lissajous), 0.0),
        ("render, 4096-segment helix fixture, Lissajous path", helix_fixture(), inputs(lissajous), 0.0),
        ("render, 4096-segment circle fixture, hand at its centre", circle_fixture(), inputs(at_centre), 0.0),
    ];
    for (name, scene, inputs, reach) in &cases {
        let mut state = SceneState::new(scene);
        let mut k = 0usize;
        c.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) & (N - 1);
                if k == 0 {
                    state.reset();
                }
                let (x, v, t) = inputs[k];
                let ups = updates(scene, k, t, *reach);
                drive_objects(scene, &mut state, &ups, t);
                render(black_box(scene), &mut state, black_box(x), black_box(v), t)
            })
        });
    }
    // Every case's single calls, static and moving side by side, whatever criterion's filter.
    for (name, scene, inputs, reach) in &cases {
        timed(name, scene, inputs, *reach);
    }
    mesh_query(c);
}

/// The proxy's segment query on a 101 760-triangle mesh: the hierarchy against a scan of every
/// triangle (what a mesh cost a tick before it), side by side in one run. Segments of one
/// tick's travel at up to 0.5 m/s, around and through the surface.
fn mesh_query(c: &mut Criterion) {
    use rcube_runtime::render::geometry::Faces;
    let mesh = bumpy_sphere(160, 0.04);
    let mut rng = 0x1234_5678_u64;
    let mut unit = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let segs: Vec<(Vector3<f64>, Vector3<f64>)> = (0..N)
        .map(|_| {
            let dir = Vector3::from_fn(|_, _| unit() - 0.5);
            let r = 0.04 * (0.9 + 0.2 * unit());
            let n = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
            let a: Vector3<f64> = dir.map(|x| x / n * r);
            let b = Vector3::from_fn(|j, _| a[j] + (unit() - 0.5) * 1e-4);
            (a, b)
        })
        .collect();
    let mut k = 0usize;
    let mut time = |name: &str, f: &dyn Fn(Vector3<f64>, Vector3<f64>) -> bool| -> f64 {
        let mut mean = 0.0;
        c.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    k = (k + 1) & (N - 1);
                    let (a, b) = segs[k];
                    black_box(f(black_box(a), black_box(b)));
                }
                let e = start.elapsed();
                mean = e.as_secs_f64() / iters as f64;
                e
            })
        });
        mean
    };
    let fast = time("mesh 100k triangles: segment query, hierarchy", &|a, b| mesh.first_crossing(a, b, &[]).is_some());
    let slow = time("mesh 100k triangles: segment query, scan", &|a, b| mesh.first_crossing_scan(a, b, &[]).is_some());
    println!(
        "mesh of {} triangles, segment query: hierarchy {:.3} µs, scan {:.1} µs: {:.0}× faster",
        mesh.triangles.len(),
        fast * 1e6,
        slow * 1e6,
        slow / fast
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_secs(1)).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
