//! Virtual fixtures: the curve fixture (a polyline and a Catmull-Rom spline) against hand-computed
//! forces, free along its tangent, exact at corners, its search against a brute force; the
//! release force of every fixture (the pull-out profile, the hysteresis, the capture) through
//! `render` and its state; allocation-free ticks; the scene file's keys and every refusal.

use rcube_runtime::render::curve::{Curve, MAX_SEGMENTS};
use rcube_runtime::render::Vector3;
use rcube_runtime::render::{drawing, render, ForceField, Scene, SceneError, SceneState, MAX_RELEASING};

use crate::alloc_counter;
use crate::common;
use crate::shapes;
use alloc_counter::counted;
use shapes::{mm, MM};

const T: f64 = 1e-4;

fn close(a: Vector3<f64>, b: Vector3<f64>) -> bool {
    (a - b).norm() < 1e-9
}

fn curve(points_mm: &[Vector3<f64>], spline: bool, k: f64, b: f64, release: Option<f64>) -> ForceField {
    let curve = Curve::new(points_mm.iter().map(|p| mm(*p)).collect(), spline).expect("a valid curve");
    ForceField::FixtureCurve { curve, stiffness: k, damping: b, release }
}

fn scene(fields: Vec<ForceField>) -> Scene {
    Scene::new("fixtures", "", vec![], fields).expect("a valid test scene")
}

/// An L: 20 mm along x, then 20 mm along y.
const L: [Vector3<f64>; 3] = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(20.0, 0.0, 0.0), Vector3::new(20.0, 20.0, 0.0)];

// ---------------------------------------------------------------------------------------
// The curve's force

#[test]
fn a_polyline_pulls_across_its_nearest_segment_and_leaves_the_hand_free_along_it() {
    let f = curve(&L, false, 200.0, 2.0, None);
    // 3 mm off the first leg in y and 1 mm in z: k·(0, −3, −1) mm.
    assert!(close(f.force(mm(Vector3::new(10.0, 3.0, 1.0)), Vector3::zeros()), Vector3::new(0.0, -0.6, -0.2)));
    // Moving along the leg: no damping; across it: −b v_across.
    assert!(close(f.force(mm(Vector3::new(10.0, 3.0, 1.0)), Vector3::new(0.05, 0.0, 0.0)), Vector3::new(0.0, -0.6, -0.2)));
    assert!(close(
        f.force(mm(Vector3::new(10.0, 3.0, 1.0)), Vector3::new(0.05, 0.01, 0.0)),
        Vector3::new(0.0, -0.6 - 0.02, -0.2)
    ));
    // On the second leg: toward it in x, free along y.
    assert!(close(f.force(mm(Vector3::new(21.0, 10.0, 0.0)), Vector3::new(0.0, 0.3, 0.0)), Vector3::new(-0.2, 0.0, 0.0)));
    // On the curve: nothing.
    assert!(close(f.force(mm(Vector3::new(5.0, 0.0, 0.0)), Vector3::new(0.1, 0.0, 0.0)), Vector3::zeros()));
    // Past the end: toward the end point.
    assert!(close(f.force(mm(Vector3::new(-3.0, 4.0, 0.0)), Vector3::zeros()), Vector3::new(0.6, -0.8, 0.0)));
}

#[test]
fn a_spline_pulls_toward_the_catmull_rom_curve_through_the_points() {
    // Equal chords (10 mm each, the phantom ends' too): the centripetal spline is the uniform
    // one, whose middle of the span P1 → P2 is (−P0 + 9 P1 + 9 P2 − P3)/16 = (11, 9, 0) mm,
    // its tangent along x by symmetry.
    let p =
        [Vector3::new(0.0, 0.0, 0.0), Vector3::new(6.0, 8.0, 0.0), Vector3::new(16.0, 8.0, 0.0), Vector3::new(22.0, 0.0, 0.0)];
    let f = curve(&p, true, 200.0, 2.0, None);
    let ForceField::FixtureCurve { curve: c, .. } = &f else { panic!("a curve") };
    assert!(c.is_spline() && c.segments() > 3 * 20 && c.segments() <= MAX_SEGMENTS);
    // It passes through every point given.
    for q in p {
        assert!(c.vertices().iter().any(|v| close(*v, mm(q))), "{q:?}");
    }
    // 3 mm above the apex: k·3 mm down, nothing from moving along x, −b v from moving in y.
    assert!(close(f.force(mm(Vector3::new(11.0, 12.0, 0.0)), Vector3::zeros()), Vector3::new(0.0, -0.6, 0.0)));
    assert!(close(f.force(mm(Vector3::new(11.0, 12.0, 0.0)), Vector3::new(0.2, 0.0, 0.0)), Vector3::new(0.0, -0.6, 0.0)));
    assert!(close(f.force(mm(Vector3::new(11.0, 12.0, 0.0)), Vector3::new(0.0, 0.01, 0.0)), Vector3::new(0.0, -0.6 - 0.02, 0.0)));
    // The polyline through the same points is 1 mm lower there: 4 mm away.
    assert!(close(
        curve(&p, false, 200.0, 2.0, None).force(mm(Vector3::new(11.0, 12.0, 0.0)), Vector3::zeros()),
        Vector3::new(0.0, -0.8, 0.0)
    ));
    // Along the spline anywhere, the damping leaves the tangent free: moving along it at a
    // vertex (its chord between the neighbours, within the samples' turn θ there of either
    // segment's tangent) damps by at most b·|v|·sin θ, a few % of b·|v|.
    let mut worst: f64 = 0.0;
    for w in c.vertices().windows(3) {
        let (ta, tb) = (w[1] - w[0], w[2] - w[1]);
        let turn = (ta.dot(&tb) / (ta.norm() * tb.norm())).clamp(-1.0, 1.0).acos();
        let along = (w[2] - w[0]) * (0.1 / (w[2] - w[0]).norm());
        let on = f.force(w[1], along);
        assert!(on.norm() <= 2.0 * 0.1 * turn.sin() + 1e-12, "{on:?} at {:?}", w[1]);
        worst = worst.max(turn);
    }
    assert!(worst < 0.1, "the samples turn by {worst} rad at most");
}

#[test]
fn at_a_corner_the_nearest_segment_wins_and_the_force_jumps_no_more_than_the_geometry() {
    let k = 200.0;
    let f = curve(&L, false, k, 0.0, None);
    // Outside the corner, nearer its vertex than either leg's inside: toward the vertex.
    assert!(close(f.force(mm(Vector3::new(23.0, -4.0, 0.0)), Vector3::zeros()), Vector3::new(-0.6, 0.8, 0.0)));
    // Around the outside on a 5 mm circle: always k·5 mm toward the vertex, and continuous.
    let mut last: Option<Vector3<f64>> = None;
    for i in 0..=900 {
        let a = (-90.0 + 0.2 * i as f64).to_radians();
        let x = mm(Vector3::new(20.0 + 5.0 * a.cos(), 5.0 * a.sin(), 0.0));
        let got = f.force(x, Vector3::zeros());
        if (x - mm(Vector3::new(20.0, 0.0, 0.0))).dot(&Vector3::x()) >= 0.0 && x[1] <= 0.0 {
            assert!(close(got, (mm(Vector3::new(20.0, 0.0, 0.0)) - x) * k), "{got:?} at {x:?}");
        }
        if let Some(l) = last {
            // The circle's step is 5 mm × 0.2° = 0.017 mm: the force moves by k times it at most.
            assert!((got - l).norm() <= k * 5.0 * MM * 0.2f64.to_radians() * 1.0001, "{got:?} after {l:?}");
        }
        last = Some(got);
    }
    // Inside the corner, along y = 3 mm: the pull is toward the nearer leg, its size k times
    // the distance to it, which is continuous; its direction turns over on the bisector.
    for i in 0..=400 {
        let x = mm(Vector3::new(15.0 + 0.01 * i as f64, 3.0, 0.0));
        let (to_first, to_second) = (3.0, 20.0 - x[0] / MM);
        let want =
            if to_first < to_second { Vector3::new(0.0, -k * 3.0 * MM, 0.0) } else { Vector3::new(k * to_second * MM, 0.0, 0.0) };
        assert!(close(f.force(x, Vector3::zeros()), want), "at {x:?}");
    }
    // The damping's tangent turns with the hand around the outside of the corner: moving
    // along the first leg just past its end is free, and so is moving along the second just
    // before its start; between, the damping is continuous.
    let fb = curve(&L, false, k, 1.0, None);
    let below = fb.force(mm(Vector3::new(20.5, -5.0, 0.0)), Vector3::new(0.1, 0.0, 0.0));
    let beside = fb.force(mm(Vector3::new(25.0, -0.5, 0.0)), Vector3::new(0.0, 0.1, 0.0));
    assert!((below - fb.force(mm(Vector3::new(20.5, -5.0, 0.0)), Vector3::zeros())).norm() < 0.1 * 0.11);
    assert!((beside - fb.force(mm(Vector3::new(25.0, -0.5, 0.0)), Vector3::zeros())).norm() < 0.1 * 0.11);
    let at = |x: Vector3<f64>| fb.force(x, Vector3::new(0.1, 0.0, 0.0));
    assert!((at(mm(Vector3::new(20.0 + 1e-6, -5.0, 0.0))) - at(mm(Vector3::new(20.0 - 1e-6, -5.0, 0.0)))).norm() < 1e-6);
}

#[test]
fn the_pruned_search_finds_the_nearest_point_of_a_long_curve_as_a_brute_force_does() {
    // A 3000-segment helix and points all around it, a U whose far leg is the nearer.
    let helix: Vec<Vector3<f64>> =
        (0..=3000).map(|i| i as f64 * 0.01).map(|a| Vector3::new(20.0 * a.cos(), 20.0 * a.sin(), -15.0 + a)).collect();
    let k = 100.0;
    let f = curve(&helix, false, k, 0.0, None);
    let ForceField::FixtureCurve { curve: c, .. } = &f else { panic!("a curve") };
    assert_eq!(c.segments(), 3000);
    let mut rng = common::SplitMix64(5);
    for _ in 0..2000 {
        let x = mm(Vector3::new(60.0 * rng.unit() - 30.0, 60.0 * rng.unit() - 30.0, 50.0 * rng.unit() - 25.0));
        let best = c
            .vertices()
            .windows(2)
            .map(|w| {
                let d = w[1] - w[0];
                let s = ((x - w[0]).dot(&d) / d.dot(&d)).clamp(0.0, 1.0);
                Vector3::new(w[0][0] + s * d[0], w[0][1] + s * d[1], w[0][2] + s * d[2]) - x
            })
            .min_by(|a, b| (*a).norm().total_cmp(&(*b).norm()))
            .unwrap();
        let got = f.force(x, Vector3::zeros());
        assert!((got - best * k).norm() < 1e-9, "{got:?} vs {:?} at {x:?}", best * k);
    }
    let u = curve(
        &[Vector3::new(0.0, 30.0, 0.0), Vector3::new(0.0, 0.0, 0.0), Vector3::new(10.0, 0.0, 0.0), Vector3::new(10.0, 30.0, 0.0)],
        false,
        k,
        0.0,
        None,
    );
    assert!(close(u.force(mm(Vector3::new(8.0, 25.0, 0.0)), Vector3::zeros()), Vector3::new(0.2, 0.0, 0.0)));
}

// ---------------------------------------------------------------------------------------
// The release force

/// Pull the hand off a fixture along `off` (unit) from 0 to 10 mm and back, 0.05 mm a tick,
/// through `render`: the force's component along `off` and whether the fixture is released.
fn pull_out_and_back(f: ForceField, start: Vector3<f64>, off: Vector3<f64>) -> Vec<(f64, f64, bool)> {
    let sc = scene(vec![f]);
    let mut st = SceneState::new(&sc);
    let mut out = Vec::new();
    let steps: Vec<f64> = (0..=200).chain((0..200).rev()).map(|i| i as f64 * 0.05 * MM).collect();
    for (tick, d) in steps.into_iter().enumerate() {
        let x = Vector3::new(start[0] + d * off[0], start[1] + d * off[1], start[2] + d * off[2]);
        let r = render(&sc, &mut st, x, Vector3::zeros(), tick as f64 * T);
        out.push((d, r.force.dot(&off), st.released(&sc, 0).unwrap()));
    }
    out
}

#[test]
fn every_fixture_lets_go_past_its_release_force_and_takes_hold_again_within_the_capture_distance() {
    // k = 500 N/m, R = 2 N: the pull is k·d up to 4 mm, falls to 0 at 8 mm, where it lets go;
    // it takes hold again within 2 mm.
    let (k, r) = (500.0, 2.0);
    let fixtures = [
        (
            ForceField::FixtureLine {
                point: Vector3::zeros(),
                direction: Vector3::new(0.0, 1.0, 0.0),
                stiffness: k,
                damping: 0.0,
                release: Some(r),
            },
            Vector3::new(1.0, 0.0, 0.0),
        ),
        (
            ForceField::FixturePlane {
                point: Vector3::zeros(),
                normal: Vector3::new(0.0, 0.0, 1.0),
                stiffness: k,
                damping: 0.0,
                release: Some(r),
            },
            Vector3::new(0.0, 0.0, -1.0),
        ),
        (curve(&L, false, k, 0.0, Some(r)), Vector3::new(0.0, 1.0, 0.0)),
    ];
    for (f, off) in fixtures {
        let kind = f.kind();
        let start = if kind == "fixture_curve" { mm(Vector3::new(5.0, 0.0, 0.0)) } else { Vector3::zeros() };
        let trace = pull_out_and_back(f, start, off);
        let mut released_at = None;
        let mut captured_at = None;
        let mut last: Option<f64> = None;
        for (i, &(d, along, released)) in trace.iter().enumerate() {
            let back = i > 200;
            let pull = -along;
            // Never more than the release force.
            assert!(pull <= r + 1e-9, "{kind}: {pull} N at {d}");
            if !back && d <= 4.0 * MM {
                assert!((pull - k * d).abs() < 1e-9, "{kind}: {pull} N at {} mm", d / MM);
            }
            if !back && d > 4.0 * MM && d < 8.0 * MM {
                assert!((pull - k * (8.0 * MM - d)).abs() < 1e-9 && !released, "{kind}: {pull} N at {} mm", d / MM);
            }
            // On the way out the force moves by k times the step at most: no step at the release.
            if let (Some(l), false) = (last, back) {
                assert!((pull - l).abs() <= k * 0.05 * MM + 1e-9, "{kind}: {l} then {pull} N at {} mm", d / MM);
            }
            last = Some(pull);
            if released && released_at.is_none() {
                released_at = Some(d);
            }
            if back && !released && captured_at.is_none() {
                captured_at = Some((d, pull));
            }
            // Released: nothing, on the way back too, until within the capture distance.
            if released {
                assert_eq!(along, 0.0, "{kind} at {} mm", d / MM);
            }
            if back && d > 2.0 * MM + 1e-9 {
                assert!(released, "{kind}: held again at {} mm", d / MM);
            }
        }
        // At 8 mm (where the pull has fallen to zero), or the next tick if rounding puts 8 mm a
        // hair short.
        let released_at = released_at.expect("released");
        assert!((8.0 * MM - 1e-9..=8.05 * MM + 1e-9).contains(&released_at), "{kind}: released at {} mm", released_at / MM);
        let (at, pull) = captured_at.expect("captured again");
        assert!(at <= 2.0 * MM + 1e-9 && at > 1.9 * MM, "{kind}: captured at {} mm", at / MM);
        assert!((pull - k * at).abs() < 1e-9, "{kind}: {pull} N on capture");
    }
}

#[test]
fn a_released_fixture_gives_no_damping_and_a_reset_or_a_new_scene_holds_again() {
    let f = ForceField::FixtureLine {
        point: Vector3::zeros(),
        direction: Vector3::new(0.0, 1.0, 0.0),
        stiffness: 500.0,
        damping: 1.0,
        release: Some(1.0),
    };
    let sc = scene(vec![ForceField::Viscosity { damping: 0.0 }, f]);
    let mut st = SceneState::new(&sc);
    assert_eq!(st.released(&sc, 0), None, "viscosity has no hold");
    assert_eq!(st.released(&sc, 1), Some(false));
    // 5 mm off (past 2·R/k = 4 mm): released, moving fast across it: no force.
    let r = render(&sc, &mut st, mm(Vector3::new(5.0, 0.0, 0.0)), Vector3::new(-0.5, 0.0, 0.0), 0.0);
    assert_eq!((r.force, st.released(&sc, 1)), (Vector3::zeros(), Some(true)));
    let r = render(&sc, &mut st, mm(Vector3::new(1.5, 0.0, 0.0)), Vector3::new(-0.5, 0.0, 0.0), T);
    assert_eq!((r.force, st.released(&sc, 1)), (Vector3::zeros(), Some(true)));
    st.reset();
    assert_eq!(st.released(&sc, 1), Some(false));
    let r = render(&sc, &mut st, mm(Vector3::new(1.5, 0.0, 0.0)), Vector3::new(-0.5, 0.0, 0.0), 2.0 * T);
    assert!(close(r.force, Vector3::new(-0.75 + 0.5, 0.0, 0.0)), "{:?}", r.force);
    // Released, then another scene: its fixtures hold.
    render(&sc, &mut st, mm(Vector3::new(5.0, 0.0, 0.0)), Vector3::zeros(), 3.0 * T);
    let other = scene(vec![f_line(Some(1.0))]);
    let r = render(&other, &mut st, mm(Vector3::new(1.5, 0.0, 0.0)), Vector3::zeros(), 4.0 * T);
    assert!(close(r.force, Vector3::new(-0.75, 0.0, 0.0)) && st.released(&other, 0) == Some(false));
    // Without a release force, a fixture pulls from anywhere.
    let held = scene(vec![f_line(None)]);
    let mut st = SceneState::new(&held);
    assert!(close(
        render(&held, &mut st, mm(Vector3::new(50.0, 0.0, 0.0)), Vector3::zeros(), 0.0).force,
        Vector3::new(-25.0, 0.0, 0.0)
    ));
    assert_eq!(st.released(&held, 0), None);
}

fn f_line(release: Option<f64>) -> ForceField {
    ForceField::FixtureLine {
        point: Vector3::zeros(),
        direction: Vector3::new(0.0, 1.0, 0.0),
        stiffness: 500.0,
        damping: 0.0,
        release,
    }
}

#[test]
fn curve_and_releasing_fixtures_render_without_allocating_in_a_state_sized_for_no_objects() {
    let fields: Vec<ForceField> = (0..MAX_RELEASING)
        .map(|i| if i % 2 == 0 { curve(&L, i % 4 == 0, 300.0, 0.5, Some(1.0)) } else { f_line(Some(0.5)) })
        .collect();
    let sc = scene(fields);
    // As the servo sizes it, for the most objects of its scenes (none here).
    let mut st = SceneState::with_capacity(0);
    let mut released = 0;
    let mut total = 0;
    for i in 0..20_000 {
        let t = i as f64 * T;
        let x = mm(Vector3::new(10.0 + 8.0 * (7.0 * t).sin(), 6.0 * (5.0 * t).sin(), 3.0 * (3.0 * t).cos()));
        let (r, n) = counted(|| render(&sc, &mut st, x, Vector3::new(0.01, 0.0, 0.0), t));
        total += n;
        assert!(r.force.iter().all(|c| c.is_finite()));
        released += (0..MAX_RELEASING).filter(|&j| st.released(&sc, j) == Some(true)).count();
    }
    assert!(released > 0, "the path releases fixtures");
    assert_eq!(total, 0, "rendering allocated {total} times");
    // One more releasing fixture than the state holds is refused.
    let mut too_many: Vec<ForceField> = (0..=MAX_RELEASING).map(|_| f_line(Some(1.0))).collect();
    too_many.insert(0, f_line(None));
    let e = Scene::new("x", "", vec![], too_many).unwrap_err().to_string();
    assert_eq!(
        e,
        format!("scene: field {} (fixture_line): release_force_n: release_force_n = 1: a scene takes at most {MAX_RELEASING} fixtures with a release force", MAX_RELEASING + 1)
    );
}

#[test]
fn a_curve_fixture_is_a_global_field_to_the_passivity_check_and_is_drawn_as_its_polyline() {
    let f = curve(&L, true, 300.0, 0.5, Some(1.5));
    assert_eq!((f.stiffness_damping(), f.is_global(), f.kind()), ((300.0, 0.5), true, "fixture_curve"));
    let sc = scene(vec![f.clone()]);
    let d = drawing(&sc);
    let drawn = &d["fields"][0];
    let ForceField::FixtureCurve { curve: c, .. } = &f else { panic!("a curve") };
    assert_eq!(drawn["type"], "fixture_curve");
    assert_eq!(drawn["points"].as_array().unwrap().len(), c.vertices().len());
    assert_eq!(drawn["release_force"], 1.5);
    assert_eq!(drawn["spline"], true);
}

// ---------------------------------------------------------------------------------------
// The scene file

fn load(text: &str) -> Result<Scene, SceneError> {
    Scene::from_toml_str(text, "scenes/bad.toml")
}

const HEAD: &str = "format_version = 1\nname = \"guides\"\n";

#[test]
fn a_scene_file_gives_curve_fixtures_and_release_forces() {
    let text = format!(
        "{HEAD}[[field]]\ntype = \"fixture_curve\"\npoints_mm = [[0, 0, 0], [20, 0, 0], [20, 20, 0]]\nstiffness_n_per_m = 300\n\
         [[field]]\ntype = \"fixture_curve\"\npoints_mm = [[0, 0, 0], [6, 8, 0], [16, 8, 0], [22, 0, 0]]\nspline = true\n\
         stiffness_n_per_m = 200\ndamping_n_s_per_m = 0.5\nrelease_force_n = 3\n\
         [[field]]\ntype = \"fixture_line\"\npoint_mm = [0, 0, 0]\ndirection = [0, 1, 0]\nstiffness_n_per_m = 100\nrelease_force_n = 1.5\n\
         [[field]]\ntype = \"fixture_plane\"\npoint_mm = [0, 0, -5]\nnormal = [0, 0, 2]\nstiffness_n_per_m = 100\nrelease_force_n = 0.5\n"
    );
    let s = load(&text).unwrap();
    let ForceField::FixtureCurve { curve: c, stiffness, damping, release } = &s.fields()[0] else { panic!("a curve") };
    assert_eq!((c.is_spline(), c.points().len(), c.segments(), *stiffness, *damping, *release), (false, 3, 2, 300.0, 0.0, None));
    assert!(close(c.points()[1], Vector3::new(0.02, 0.0, 0.0)));
    let ForceField::FixtureCurve { curve: c, stiffness, damping, release } = &s.fields()[1] else { panic!("a curve") };
    assert_eq!((c.is_spline(), *stiffness, *damping, *release), (true, 200.0, 0.5, Some(3.0)));
    assert_eq!(
        *c,
        Curve::new(
            [
                Vector3::new(0.0, 0.0, 0.0),
                Vector3::new(6.0, 8.0, 0.0),
                Vector3::new(16.0, 8.0, 0.0),
                Vector3::new(22.0, 0.0, 0.0)
            ]
            .map(mm)
            .to_vec(),
            true
        )
        .unwrap()
    );
    assert_eq!(s.fields()[2].release(), Some(1.5));
    let ForceField::FixturePlane { normal, release, .. } = s.fields()[3] else { panic!("a plane") };
    assert_eq!((normal, release), (Vector3::new(0.0, 0.0, 1.0), Some(0.5)));
}

#[test]
fn bad_curve_fixtures_and_release_forces_give_clear_errors() {
    let curve = |rest: &str| format!("[[field]]\ntype = \"fixture_curve\"\nstiffness_n_per_m = 100\n{rest}\n");
    let two = "points_mm = [[0, 0, 0], [10, 0, 0]]";
    let line = "[[field]]\ntype = \"fixture_line\"\npoint_mm = [0, 0, 0]\ndirection = [0, 1, 0]\nstiffness_n_per_m = 100\n";
    let plane = "[[field]]\ntype = \"fixture_plane\"\npoint_mm = [0, 0, 0]\nnormal = [0, 0, 1]\nstiffness_n_per_m = 100\n";
    let long: Vec<String> = (0..=MAX_SEGMENTS + 1).map(|i| format!("[{i}, 0, 0]")).collect();
    let cases: Vec<(String, &str)> = vec![
        (curve(""), "field 0 (fixture_curve): points_mm: missing"),
        (curve("points_mm = []"), "field 0 (fixture_curve): points_mm: points_mm has 0 points: a curve needs at least 2"),
        (curve("points_mm = [[1, 2, 3]]"), "field 0 (fixture_curve): points_mm: points_mm has 1 point: a curve needs at least 2"),
        (
            curve("points_mm = [[0, 0, 0], [1, nan, 0]]"),
            "field 0 (fixture_curve): points_mm[1]: points_mm[1] = [1, NaN, 0]: every coordinate must be a finite number",
        ),
        (
            curve("points_mm = [[0, 0, 0], [1, 0, 0], [inf, 0, 0]]\nspline = true"),
            "field 0 (fixture_curve): points_mm[2]: points_mm[2] = [inf, 0, 0]: every coordinate must be a finite number",
        ),
        (
            curve("points_mm = [[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 0, 0]]"),
            "field 0 (fixture_curve): points_mm[2]: points_mm[2] = [1, 0, 0] is 0 mm from points_mm[1]: consecutive points must be at least 0.001 mm apart",
        ),
        (
            curve("points_mm = [[0, 0, 0], [0, 0, 0]]\nspline = true"),
            "field 0 (fixture_curve): points_mm[1]: points_mm[1] = [0, 0, 0] is 0 mm from points_mm[0]",
        ),
        (
            curve(&format!("points_mm = [{}]", long.join(", "))),
            "field 0 (fixture_curve): points_mm: points_mm has 4098 points, 4097 segments: over 4096, give fewer",
        ),
        (
            curve("points_mm = [[0, 0, 0], [2999.7, 0, 0]]\nspline = true"),
            "field 0 (fixture_curve): spline: spline = true: the spline through 2 points samples to 6000 segments of at most 0.5 mm, over 4096",
        ),
        (curve(&format!("{two}\nspline = \"yes\"")), "field 0 (fixture_curve): spline: invalid type: string \"yes\", expected a boolean"),
        (curve(&format!("{two}\nradius_mm = 3")), "field 0 (fixture_curve): radius_mm: unknown field `radius_mm`"),
        (curve("points_mm = [[0, 0], [1, 0, 0]]"), "field 0 (fixture_curve): points_mm: invalid length 2, expected an array of length 3"),
        (
            format!("[[field]]\ntype = \"fixture_curve\"\n{two}\nstiffness_n_per_m = -5\n"),
            "field 0 (fixture_curve): stiffness_n_per_m: stiffness_n_per_m = -5: must be positive",
        ),
        (
            format!("[[field]]\ntype = \"fixture_curve\"\n{two}\nstiffness_n_per_m = nan\n"),
            "field 0 (fixture_curve): stiffness_n_per_m: stiffness_n_per_m = NaN: must be a finite number",
        ),
        (format!("[[field]]\ntype = \"fixture_curve\"\n{two}\n"), "field 0 (fixture_curve): stiffness_n_per_m: missing"),
        (
            curve(&format!("{two}\ndamping_n_s_per_m = -0.1")),
            "field 0 (fixture_curve): damping_n_s_per_m: damping_n_s_per_m = -0.1: must not be negative",
        ),
        (
            curve(&format!("{two}\nrelease_force_n = 0")),
            "field 0 (fixture_curve): release_force_n: release_force_n = 0: must be positive",
        ),
        (
            format!("{line}release_force_n = -1\n"),
            "field 0 (fixture_line): release_force_n: release_force_n = -1: must be positive",
        ),
        (
            format!("{plane}release_force_n = nan\n"),
            "field 0 (fixture_plane): release_force_n: release_force_n = NaN: must be a finite number",
        ),
        (
            format!("{plane}release_force_n = inf\n"),
            "field 0 (fixture_plane): release_force_n: release_force_n = inf: must be a finite number",
        ),
        (
            format!("{line}{plane}release_force_n = 0\n"),
            "field 1 (fixture_plane): release_force_n: release_force_n = 0: must be positive",
        ),
        (
            "[[field]]\ntype = \"spring\"\nanchor_mm = [0, 0, 0]\nstiffness_n_per_m = 100\nrelease_force_n = 1\n".into(),
            "field 0 (spring): release_force_n: unknown field `release_force_n`",
        ),
    ];
    for (body, want) in &cases {
        let err = load(&format!("{HEAD}{body}")).expect_err(want).to_string();
        assert!(err.contains(want), "\n got: {err}\nwant: {want}");
        assert!(err.starts_with("scenes/bad.toml: field "), "{err}");
    }
    // Built in code, the curve says what is wrong the same way.
    let e = Curve::new(vec![Vector3::zeros()], false).unwrap_err();
    let e = rcube_runtime::render::scene::curve_error(&e, None).to_string();
    assert_eq!(e, "scene: points_mm: points_mm has 1 point: a curve needs at least 2");
}

#[test]
fn a_curve_counts_its_segments_in_the_tick_budget() {
    use rcube_runtime::render::cost::{check_budget, tick_cost, SEGMENT};
    let circle = |n: usize| -> Vec<Vector3<f64>> {
        (0..=n)
            .map(|i| i as f64 * 2.0 * std::f64::consts::PI / n as f64)
            .map(|a| Vector3::new(25.0 * a.cos(), 25.0 * a.sin(), 0.0))
            .collect()
    };
    let one = scene(vec![curve(&circle(MAX_SEGMENTS), false, 100.0, 0.0, None)]);
    let empty = scene(vec![]);
    assert!((tick_cost(&one) - tick_cost(&empty) - 50e-9 - SEGMENT * MAX_SEGMENTS as f64).abs() < 1e-12);
    // The longest curve fits at 10 kHz; two do not, and the message says the rate they fit at.
    assert!(check_budget(&one, 10_000.0).is_ok());
    let two =
        scene(vec![curve(&circle(MAX_SEGMENTS), false, 100.0, 0.0, None), curve(&circle(MAX_SEGMENTS), false, 100.0, 0.0, None)]);
    let e = check_budget(&two, 10_000.0).unwrap_err();
    assert!(e.contains("over the budget of 30.00 µs at 10000 Hz"), "{e}");
}
