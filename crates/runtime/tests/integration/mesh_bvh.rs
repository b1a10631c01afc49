//! The mesh's bounding-volume hierarchy answers the proxy's segment query exactly as a scan of
//! every triangle does (its speed on a 100k-triangle mesh: `make bench`, the render bench).

use crate::common;
use crate::shapes;

use rcube_runtime::render::geometry::Faces;
use rcube_runtime::render::Vector3;
use shapes::bumpy_sphere;

#[test]
fn the_hierarchy_finds_the_same_first_crossing_as_a_scan() {
    let mesh = bumpy_sphere(60, 0.03); // 14 160 triangles
    assert!(mesh.is_closed());
    let mut rng = common::SplitMix64(7);
    let mut hits = 0;
    for _ in 0..20_000 {
        let p = |rng: &mut common::SplitMix64, s: f64| -> Vector3<f64> { Vector3::from_fn(|_, _| (rng.unit() - 0.5) * s) };
        // Segments from around the mesh to points near and through it, some very short.
        let a = p(&mut rng, 0.09);
        let b = if rng.unit() < 0.3 { Vector3::from_fn(|j, _| a[j] + (rng.unit() - 0.5) * 1e-3) } else { p(&mut rng, 0.07) };
        let exclude: Vec<u32> = if rng.unit() < 0.2 { vec![(rng.next_u64() % 14_160) as u32] } else { vec![] };
        let fast = mesh.first_crossing(a, b, &exclude);
        let slow = mesh.first_crossing_scan(a, b, &exclude);
        assert_eq!(fast, slow, "segment {a:?} → {b:?}");
        hits += fast.is_some() as usize;
    }
    assert!(hits > 2000, "only {hits} segments crossed the mesh");
}
