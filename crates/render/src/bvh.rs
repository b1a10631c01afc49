//! A bounding-volume hierarchy over a mesh's triangles, for the segment query of the proxy's
//! walk: a tick's cost on a mesh then grows with the logarithm of its triangles, not with
//! their number. Axis-aligned boxes, split at the median of the centroids along the longest
//! axis, four triangles or fewer a leaf. Built once at load; the query uses a fixed-size
//! stack and does not allocate.

use nalgebra::Vector3;

/// Triangles per leaf at most.
const LEAF: usize = 4;
/// The deepest a query's stack goes: a median split halves the triangles at each level.
const STACK: usize = 64;
/// Boxes are grown by this (m): the crossing test accepts points this far outside a face.
const PAD: f64 = 1e-8;

#[derive(Clone, Debug, PartialEq)]
struct Node {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    /// A leaf: `order[start..start + count]`; an inner node: children at `start`, `start + 1`.
    start: u32,
    count: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// Triangle indices in leaf order.
    order: Vec<u32>,
}

impl Bvh {
    /// Over triangles given by their corners.
    pub fn new(corners: &[[Vector3<f64>; 3]]) -> Bvh {
        let mut order: Vec<u32> = (0..corners.len() as u32).collect();
        let centroid = |t: u32| -> Vector3<f64> {
            let c = &corners[t as usize];
            Vector3::from_fn(|j, _| (c[0][j] + c[1][j] + c[2][j]) / 3.0)
        };
        let mut nodes = vec![Node { lo: Vector3::zeros(), hi: Vector3::zeros(), start: 0, count: corners.len() as u32 }];
        // Nodes to split: (node, first, last) over `order`.
        let mut todo = vec![(0usize, 0usize, corners.len())];
        while let Some((n, a, b)) = todo.pop() {
            let (lo, hi) = bounds(corners, &order[a..b]);
            nodes[n].lo = lo;
            nodes[n].hi = hi;
            if b - a <= LEAF {
                nodes[n].start = a as u32;
                nodes[n].count = (b - a) as u32;
                continue;
            }
            let start = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
            let (clo, chi) = order[a..b].iter().fold(start, |(l, h), &t| {
                let c = centroid(t);
                (Vector3::from_fn(|j, _| l[j].min(c[j])), Vector3::from_fn(|j, _| h[j].max(c[j])))
            });
            let axis = (0..3).max_by(|&i, &j| (chi[i] - clo[i]).total_cmp(&(chi[j] - clo[j]))).unwrap_or(0);
            let mid = (a + b) / 2;
            order[a..b].select_nth_unstable_by(mid - a, |&s, &t| centroid(s)[axis].total_cmp(&centroid(t)[axis]));
            let left = nodes.len();
            nodes.push(Node { lo: Vector3::zeros(), hi: Vector3::zeros(), start: 0, count: 0 });
            nodes.push(Node { lo: Vector3::zeros(), hi: Vector3::zeros(), start: 0, count: 0 });
            nodes[n].start = left as u32;
            nodes[n].count = 0;
            todo.push((left, a, mid));
            todo.push((left + 1, mid, b));
        }
        Bvh { nodes, order }
    }

    /// Visit every triangle whose box the segment a → b meets at a parameter t ≤ `limit()`
    /// (the best crossing so far, which `visit` may lower), nearest boxes first.
    #[inline]
    pub fn visit(&self, a: Vector3<f64>, b: Vector3<f64>, mut limit: impl FnMut() -> f64, mut visit: impl FnMut(u32)) {
        if self.order.is_empty() {
            return;
        }
        let d = b - a;
        let inv: Vector3<f64> = d.map(|x| 1.0 / x);
        let mut stack = [0u32; STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            // (With a little slack: a crossing's t may lie a rounding error before the box's.)
            match entry(node, a, inv) {
                Some(t) if t <= limit() + 1e-6 => {}
                _ => continue,
            }
            if node.count > 0 {
                for &k in &self.order[node.start as usize..(node.start + node.count) as usize] {
                    visit(k);
                }
            } else if top + 2 <= STACK {
                // The farther child first onto the stack, so that the nearer one is searched
                // first and lowers the limit.
                let (l, r) = (node.start, node.start + 1);
                let tl = entry(&self.nodes[l as usize], a, inv).unwrap_or(f64::INFINITY);
                let tr = entry(&self.nodes[r as usize], a, inv).unwrap_or(f64::INFINITY);
                let (near, far) = if tl <= tr { (l, r) } else { (r, l) };
                stack[top] = far;
                stack[top + 1] = near;
                top += 2;
            }
        }
    }
}

impl Bvh {
    /// The most triangles a query visits over `n` segments of one tick's travel (up to 2 mm)
    /// about the mesh's surface, the same at every load: what the query's cost grows with. A
    /// mesh of overlapping triangles defeats the hierarchy, and this counts it.
    pub fn worst_visits(&self, corners: &[[Vector3<f64>; 3]], n: usize) -> usize {
        // A low-discrepancy sequence (golden-ratio steps): spread, and the same every load.
        let frac = |x: f64| x - x.floor();
        let mut k = 0.0;
        let mut unit = move || {
            k += 1.0;
            frac(k * 0.618_033_988_749_894_9)
        };
        let mut worst = 0;
        for _ in 0..n.min(corners.len().max(1) * 4) {
            let c = &corners[((unit() * corners.len() as f64) as usize).min(corners.len().saturating_sub(1))];
            let (u, v) = (unit(), unit());
            let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
            let on = Vector3::from_fn(|j, _| c[0][j] + u * (c[1][j] - c[0][j]) + v * (c[2][j] - c[0][j]));
            let a = Vector3::from_fn(|j, _| on[j] + (unit() - 0.5) * 2e-3);
            let b = Vector3::from_fn(|j, _| on[j] + (unit() - 0.5) * 2e-3);
            let mut count = 0;
            self.visit(a, b, || f64::INFINITY, |_| count += 1);
            worst = worst.max(count);
        }
        worst
    }
}

/// Where the segment a + t d, t ∈ [0, 1], enters the node's box (slab test), if it does.
#[inline]
fn entry(n: &Node, a: Vector3<f64>, inv: Vector3<f64>) -> Option<f64> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for j in 0..3 {
        let (lo, hi) = (n.lo[j] - PAD, n.hi[j] + PAD);
        if inv[j].is_infinite() {
            // Parallel to the slab: inside it or never.
            if a[j] < lo || a[j] > hi {
                return None;
            }
            continue;
        }
        let (mut ta, mut tb) = ((lo - a[j]) * inv[j], (hi - a[j]) * inv[j]);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
        if t0 > t1 {
            return None;
        }
    }
    Some(t0)
}

fn bounds(corners: &[[Vector3<f64>; 3]], tris: &[u32]) -> (Vector3<f64>, Vector3<f64>) {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for &t in tris {
        for p in &corners[t as usize] {
            for j in 0..3 {
                lo[j] = lo[j].min(p[j]);
                hi[j] = hi[j].max(p[j]);
            }
        }
    }
    (lo, hi)
}
