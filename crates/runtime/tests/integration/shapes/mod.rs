//! Shapes shared by the rendering tests and the rendering benchmark (lengths in mm).
#![allow(dead_code)]

use rcube_runtime::render::geometry::Mesh;
use rcube_runtime::render::Object;
use rcube_runtime::render::Vector3;

pub use rcube_model::units::MM;

pub fn mm(v: Vector3<f64>) -> Vector3<f64> {
    v * MM
}

/// A closed octahedron |x| + |y| + |z| = r about c (mm), triangles wound outward.
pub fn octahedron(c: Vector3<f64>, r: f64, k: f64) -> Object {
    let v: Vec<Vector3<f64>> = [
        Vector3::new(r, 0.0, 0.0),
        Vector3::new(-r, 0.0, 0.0),
        Vector3::new(0.0, r, 0.0),
        Vector3::new(0.0, -r, 0.0),
        Vector3::new(0.0, 0.0, r),
        Vector3::new(0.0, 0.0, -r),
    ]
    .iter()
    .map(|p| mm(*p + c))
    .collect();
    let t = [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
    Object::mesh(v, &t, k).unwrap()
}

/// A regular icosahedron of circumradius r about c (mm).
pub fn icosahedron(c: Vector3<f64>, r: f64, k: f64) -> Object {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let raw = [
        Vector3::new(-1.0, g, 0.0),
        Vector3::new(1.0, g, 0.0),
        Vector3::new(-1.0, -g, 0.0),
        Vector3::new(1.0, -g, 0.0),
        Vector3::new(0.0, -1.0, g),
        Vector3::new(0.0, 1.0, g),
        Vector3::new(0.0, -1.0, -g),
        Vector3::new(0.0, 1.0, -g),
        Vector3::new(g, 0.0, -1.0),
        Vector3::new(g, 0.0, 1.0),
        Vector3::new(-g, 0.0, -1.0),
        Vector3::new(-g, 0.0, 1.0),
    ];
    let s = r / (1.0 + g * g).sqrt();
    let v: Vec<Vector3<f64>> = raw.iter().map(|p| mm(c) + *p * (s * MM)).collect();
    let t = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    Object::mesh(v, &t, k).unwrap()
}

/// A closed, bumpy sphere of `rings` × `2 rings` quads (two triangles each), radius `r` (m).
pub fn bumpy_sphere(rings: usize, r: f64) -> Mesh {
    let seg = 2 * rings;
    let mut v: Vec<Vector3<f64>> = vec![Vector3::new(0.0, 0.0, r), Vector3::new(0.0, 0.0, -r)];
    for i in 1..rings {
        let th = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..seg {
            let ph = std::f64::consts::TAU * j as f64 / seg as f64;
            let rr = r * (1.0 + 0.05 * (5.0 * th).sin() * (7.0 * ph).cos());
            v.push(Vector3::new(rr * th.sin() * ph.cos(), rr * th.sin() * ph.sin(), rr * th.cos()));
        }
    }
    let at = |i: usize, j: usize| (2 + (i - 1) * seg + j % seg) as u32;
    let mut t = Vec::new();
    for j in 0..seg {
        t.push([0, at(1, j), at(1, j + 1)]);
        t.push([1, at(rings - 1, j + 1), at(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..seg {
            t.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            t.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    Mesh::new(v, &t).expect("a valid mesh")
}
