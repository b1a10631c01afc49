//! The passivity check of a scene (Colgate and Schenkel 1997): a sampled virtual environment
//! H(z) (force per displacement) on a device of physical damping b at the handle, sampled every
//! T with a zero-order hold, is passive if and only if
//!   b > T/2 · Re{(1 − e^{−jωT}) H(e^{jωT})} / (1 − cos ωT)   for 0 < ω ≤ π/T.
//! For a wall H = K + B D(z), D the velocity estimator (`velocity`), this is
//!   b > K T/2 + B g,   g = max_ω T/2 · Re{(1 − e^{−jωT}) D(e^{jωT})} / (1 − cos ωT),
//! i.e. K < K_max = 2 (b − B g)/T. For the raw backward difference D = (1 − z⁻¹)/T, g = 1
//! (at ω = π/T) and the condition is the familiar b > K T/2 + |B|. A low-pass in the estimator
//! lowers g (its damping is weaker where the sampling makes damping active); the estimator's
//! lag is in D's phase and counted in g too. The adaptive and sliding-mode estimators have no
//! linear response: the FOAW's shortest window is the backward difference (g = 1, its worst
//! case), and Levant's is counted as that too.
//!
//! b comes from the device file's joint viscous friction B_j: J is diagonal in R,
//! J = diag(l_i1 cos θ_i), so the handle damping J⁻ᵀ B_j J⁻¹ along U_i is B_j/(l_i1 cos θ_i)²,
//! least where cos θ_i = 1 (θ_i = 0 is inside every leg's range): b = min_i B_j / l_i1².
//!
//! Every element with a stiffness or a damping is checked: each object's wall (and its ice
//! spring), each magnet and line snap, with the fields that act everywhere (viscosity,
//! springs, fixtures) added to each of them, since they act at the same time. Objects that
//! overlap, so that the handle can touch several at once, are counted too: their stiffnesses
//! add. Where they overlap is sampled (`simultaneous`); the stiffness a texture's slopes add is
//! not counted: keep a margin for it.
//!
//! The condition is sufficient, not necessary: the hand's own damping and the device's Coulomb
//! friction let a real device hold more. A measured Z-width (Colgate and Brown 1994; `rcube
//! zwidth` measures one on the twin), when the caller has one, is reported beside it, element by
//! element ([`MeasuredZWidth`]); the verdict stays the analytic one.

use nalgebra::Vector3;
use rcube_model::Device;

use super::error::{field_item, object_item};
use super::scene::Scene;

/// K_max = 2 (b − |B|)/T (N/m), 0 when |B| ≥ b: the raw backward difference (g = 1).
pub fn k_max(b: f64, virtual_damping: f64, rate_hz: f64) -> f64 {
    k_max_with(b, virtual_damping, rate_hz, 1.0)
}

/// K_max = 2 (b − |B| g)/T (N/m), 0 when |B| g ≥ b, for the estimator's factor g.
pub fn k_max_with(b: f64, virtual_damping: f64, rate_hz: f64, g: f64) -> f64 {
    (2.0 * (b - virtual_damping.abs() * g) * rate_hz).max(0.0)
}

/// b: the least physical damping at the handle over the workspace (N·s/m), from the device
/// file's `[friction] viscous_nm_s_per_rad`; None without a `[friction]` section.
pub fn handle_damping(dev: &Device) -> Option<f64> {
    let f = dev.params.friction.as_ref()?;
    // cos θ_i is largest (1) at θ_i = 0, inside ±θ_max.
    let b = dev.params.legs.iter().map(|l| f.viscous / (l.l1 * l.l1)).fold(f64::INFINITY, f64::min);
    Some(b)
}

/// A Z-width measured at one servo rate: the largest stable stiffness K (N/m) at each virtual
/// damping B (N·s/m) of its grid.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MeasuredZWidth {
    /// The servo rate it was measured at (Hz).
    #[schemars(extend("exclusiveMinimum" = 0, "unit" = "Hz"))]
    pub rate_hz: f64,
    /// [B, the largest stable K] per damping of the grid (N·s/m, N/m).
    #[schemars(length(min = 1), inner(length(min = 2, max = 2)))]
    pub points: Vec<[f64; 2]>,
}

impl MeasuredZWidth {
    /// The largest stable K at damping B: the lesser of the bounds measured at the grid's
    /// dampings next below and next above B (between grid points the bound is taken to fall
    /// no faster than the grid shows: conservative where it falls with B). None past the
    /// largest damping measured.
    pub fn k_max(&self, damping: f64) -> Option<f64> {
        let below = self.points.iter().filter(|p| p[0] <= damping).max_by(|a, b| a[0].total_cmp(&b[0]));
        let above = self.points.iter().filter(|p| p[0] >= damping).min_by(|a, b| a[0].total_cmp(&b[0]))?;
        Some(below.map_or(above[1], |b| b[1].min(above[1])))
    }

    /// Dampings finite, not negative and each once; bounds not negative (keys below the map).
    pub fn check(&self) -> Result<(), rcube_model::SettingError> {
        for (i, p) in self.points.iter().enumerate() {
            if !(p[0].is_finite() && p[0] >= 0.0 && p[1] >= 0.0 && !p[1].is_nan()) {
                let shown = format!("[{}, {}]", p[0], p[1]);
                return Err(rcube_model::SettingError::new(
                    format!("points[{i}]"),
                    shown,
                    "a damping finite and ≥ 0 N·s/m and a stiffness ≥ 0 N/m",
                ));
            }
            if self.points[..i].iter().any(|q| q[0] == p[0]) {
                return Err(rcube_model::SettingError::new(format!("points[{i}]"), p[0], "each damping once"));
            }
        }
        Ok(())
    }
}

/// One element's check.
#[derive(Clone, Debug, PartialEq)]
pub struct ElementCheck {
    /// e.g. "object 0 (plane)" or "object 1 (plane) ice spring".
    pub element: String,
    /// K and |B| counted for it, the fields acting everywhere included (N/m, N·s/m).
    pub stiffness: f64,
    pub damping: f64,
    pub k_max: f64,
    pub passive: bool,
    /// The measured Z-width's largest stable K at its damping (N/m), when the check had one at
    /// this rate and the damping is on its grid's range.
    pub measured_k_max: Option<f64>,
}

impl ElementCheck {
    /// K_max − K (N/m): negative when the condition is broken.
    pub fn margin(&self) -> f64 {
        self.k_max - self.stiffness
    }
}

/// A scene's check against a device's damping at a servo rate.
#[derive(Clone, Debug, PartialEq)]
pub struct PassivityReport {
    /// b (N·s/m).
    pub b: f64,
    pub rate_hz: f64,
    /// The velocity estimator's factor g on the damping (1: the backward difference).
    pub damping_factor: f64,
    pub elements: Vec<ElementCheck>,
    /// Why b is what it is, when it is not from the device file.
    pub note: Option<String>,
    /// The rate of the measured Z-width the elements' `measured_k_max` come from.
    pub measured_rate_hz: Option<f64>,
}

/// What to do with a scene that breaks the condition.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PassivityPolicy {
    /// Run it, with a warning per element.
    #[default]
    Warn,
    /// Do not run it.
    Refuse,
}

impl PassivityReport {
    pub fn passive(&self) -> bool {
        self.elements.iter().all(|e| e.passive)
    }

    pub fn violations(&self) -> impl Iterator<Item = &ElementCheck> {
        self.elements.iter().filter(|e| !e.passive)
    }

    /// One line on the condition and the numbers it uses.
    pub fn header(&self) -> String {
        let mut s = format!(
            "passivity (Colgate and Schenkel: b > K T/2 + |B| g, i.e. K < 2 (b − |B| g)/T): b = {:.4} N·s/m at the \
             handle, T = {:.1} µs ({} Hz), g = {:.3} (the velocity estimator's factor on the damping)",
            self.b,
            1e6 / self.rate_hz,
            self.rate_hz,
            self.damping_factor
        );
        if let Some(n) = &self.note {
            s.push_str(&format!(" ({n})"));
        }
        s
    }

    /// One line per element: passive with its margin, or broken by how much and what would
    /// make it passive.
    pub fn describe(&self, e: &ElementCheck) -> String {
        let line = self.analytic(e);
        match (e.measured_k_max, self.measured_rate_hz) {
            (Some(k), Some(rate)) => {
                let verdict = if e.stiffness < k { "inside it" } else { "outside it" };
                format!("{line}; the measured Z-width at {rate} Hz holds K up to {k:.1} N/m at this damping: {verdict}")
            }
            _ => line,
        }
    }

    fn analytic(&self, e: &ElementCheck) -> String {
        let what = format!("{}: K = {} N/m, |B| = {} N·s/m", e.element, e.stiffness, e.damping);
        if e.passive {
            let share = if e.k_max > 0.0 { 100.0 * e.stiffness / e.k_max } else { 0.0 };
            format!(
                "{what}: passive at {} Hz: K_max = {:.1} N/m, margin {:.1} N/m (K is {share:.1} % of K_max)",
                self.rate_hz,
                e.k_max,
                e.margin()
            )
        } else if e.damping * self.damping_factor >= self.b {
            format!(
                "{what}: breaks the passivity condition b > K T/2 + |B| g at any stiffness: |B| g = {:.4} N·s/m is \
                 not below the device's damping b = {:.4} N·s/m, so no stiffness is passive; lower the damping below \
                 b/g = {:.4} N·s/m",
                e.damping * self.damping_factor,
                self.b,
                self.b / self.damping_factor
            )
        } else {
            let rate = e.stiffness / (2.0 * (self.b - e.damping * self.damping_factor));
            format!(
                "{what}: breaks the passivity condition b > K T/2 + |B| g at {} Hz: K_max = {:.1} N/m and K exceeds \
                 it by {:.1} N/m ({:.0} % of K_max); passive with K < {:.1} N/m, or at a servo rate above {:.0} Hz",
                self.rate_hz,
                e.k_max,
                -e.margin(),
                100.0 * e.stiffness / e.k_max.max(1e-300),
                e.k_max,
                rate
            )
        }
    }

    /// Under `policy`: Ok with the warnings to show (empty when passive), or Err with the
    /// reasons to refuse the scene.
    pub fn enforce(&self, policy: PassivityPolicy) -> Result<Vec<String>, String> {
        let bad: Vec<String> = self.violations().map(|e| self.describe(e)).collect();
        if bad.is_empty() {
            return Ok(Vec::new());
        }
        match policy {
            PassivityPolicy::Warn => Ok(bad.into_iter().map(|m| format!("warning: {m}")).collect()),
            PassivityPolicy::Refuse => Err(format!("{}\n{}", self.header(), bad.join("\n"))),
        }
    }
}

/// Check `scene` for a device damping b (N·s/m) at `rate_hz`, the damping seen through an
/// estimator of factor g (`damping_factor`).
pub fn check(scene: &Scene, b: f64, rate_hz: f64, g: f64) -> PassivityReport {
    let mut elements = Vec::new();
    let mut global_k = 0.0;
    let mut global_b = 0.0;
    let mut globals = Vec::new();
    for (i, f) in scene.fields().iter().enumerate() {
        if f.is_global() {
            let (k, d) = f.stiffness_damping();
            global_k += k;
            global_b += d.abs();
            globals.push(field_item(i, f.kind()).unwrap_or_default());
        }
    }
    let with_globals = if globals.is_empty() { String::new() } else { " with the fields acting everywhere".into() };
    let mut push = |element: String, k: f64, d: f64| {
        let km = k_max_with(b, d, rate_hz, g);
        let passive = d * g < b && k < km;
        elements.push(ElementCheck { element, stiffness: k, damping: d, k_max: km, passive, measured_k_max: None });
    };
    if !globals.is_empty() {
        push(format!("fields acting everywhere ({})", globals.join(", ")), global_k, global_b);
    }
    for (i, o) in scene.objects().iter().enumerate() {
        let name = object_item(i, o.kind()).unwrap_or_default();
        push(format!("{name}{with_globals}"), o.stiffness + global_k, o.damping.abs() + global_b);
        if let Some(ice) = &o.ice {
            push(format!("{name} ice spring{with_globals}"), ice.stiffness + global_k, ice.damping.abs() + global_b);
        }
    }
    for (i, f) in scene.fields().iter().enumerate() {
        if !f.is_global() {
            let (k, d) = f.stiffness_damping();
            let name = field_item(i, f.kind()).unwrap_or_default();
            push(format!("{name}{with_globals}"), k + global_k, d.abs() + global_b);
        }
    }
    if let Some(c) = simultaneous(scene) {
        let shown: Vec<String> = c.objects.iter().take(8).map(|i| i.to_string()).collect();
        let more = if c.objects.len() > 8 { format!(" and {} more", c.objects.len() - 8) } else { String::new() };
        let at = c.at.iter().map(|x| format!("{:.1}", x * 1e3)).collect::<Vec<_>>().join(", ");
        push(
            format!(
                "{} objects touched at once (objects {}{more}, at ({at}) mm){with_globals}",
                c.objects.len(),
                shown.join(", ")
            ),
            c.stiffness + global_k,
            c.damping + global_b,
        );
    }
    PassivityReport { b, rate_hz, damping_factor: g, elements, note: None, measured_rate_hz: None }
}

/// Check `scene` on `dev` at `rate_hz` with a velocity estimator whose factor on the damping is
/// `g` (the runtime's `VelocityConfig::damping_factor`; 1 for the backward difference); a device file without
/// `[friction]` gives b = 0 (nothing with a stiffness or damping is then passive), said in the
/// report's note. `measured`, a Z-width measured at `rate_hz`, puts its bound beside each
/// element's (one measured at another rate is not used).
pub fn check_device(scene: &Scene, dev: &Device, rate_hz: f64, g: f64, measured: Option<&MeasuredZWidth>) -> PassivityReport {
    let mut r = check_b(scene, dev, rate_hz, g);
    if let Some(z) = measured.filter(|z| z.rate_hz == rate_hz) {
        r.measured_rate_hz = Some(z.rate_hz);
        for e in &mut r.elements {
            e.measured_k_max = z.k_max(e.damping);
        }
    }
    r
}

fn check_b(scene: &Scene, dev: &Device, rate_hz: f64, g: f64) -> PassivityReport {
    match handle_damping(dev) {
        Some(b) => {
            let mut r = check(scene, b, rate_hz, g);
            let viscous = dev.params.friction.as_ref().map(|f| f.viscous).unwrap_or(0.0);
            r.note = Some(format!("from {}'s joint viscous friction {viscous} N·m·s/rad", dev.params.name));
            r
        }
        None => {
            let mut r = check(scene, 0.0, rate_hz, g);
            r.note = Some(format!("{} has no [friction] section: no physical damping to count on", dev.params.name));
            r
        }
    }
}

/// Where the most stiffness acts at once: the objects whose insides share a point, with their
/// summed stiffness (N/m) and damping (N·s/m), and the point (m, scene frame).
#[derive(Clone, Debug, PartialEq)]
pub struct Simultaneous {
    pub objects: Vec<usize>,
    pub stiffness: f64,
    pub damping: f64,
    pub at: Vector3<f64>,
}

/// Half the side of the sampled cube (m): past any hand's reach (`twin::hand::MAX_REACH`).
const SAMPLED: f64 = 0.1;
/// Grid points per side of the sampled cube.
const GRID: usize = 21;
/// How deep inside its surface each object is also sampled (m): a penetration a wall allows.
const DEPTH: f64 = 1e-3;
/// How far inside a surface the pairwise points are taken (m): inside the thinnest plate.
const SKIN: f64 = 1e-5;
/// Up to this many objects, every pair is also sampled where the two come closest.
const PAIRWISE: usize = 100;

/// The largest stiffness of two or more objects touched at once, None if no two overlap. The
/// insides are sampled on a grid over the reach, at a point 1 mm inside each object's surface
/// (nearest the centre), and, in scenes of up to 100 objects, for every pair at each one's
/// centre and where each one's surface comes nearest the other's centre, just inside (a lens
/// of two spheres, two thin plates crossing); a mesh counts as its bounding sphere.
pub fn simultaneous(scene: &Scene) -> Option<Simultaneous> {
    use super::geometry::Shape;
    let objects = scene.objects();
    if objects.len() < 2 {
        return None;
    }
    let inside = |o: &super::scene::Object, p: Vector3<f64>| match &o.shape {
        Shape::Mesh(m) => {
            let d = p - m.bound_center;
            d.dot(&d) < m.bound_radius * m.bound_radius
        }
        s => s.signed_distance(p) < 0.0,
    };
    let grid = (0..GRID * GRID * GRID).map(|n| {
        let c = |k: usize| SAMPLED * (2.0 * k as f64 / (GRID - 1) as f64 - 1.0);
        Vector3::new(c(n % GRID), c(n / GRID % GRID), c(n / (GRID * GRID)))
    });
    let near_surface = objects.iter().filter(|o| !matches!(o.shape, Shape::Mesh(_))).map(|o| {
        let q = o.shape.closest_point(Vector3::zeros());
        let n = q.norm();
        // From the surface point nearest the centre, DEPTH further in (away from the centre
        // when the centre is outside, towards it when inside).
        let sign = if o.shape.signed_distance(Vector3::zeros()) > 0.0 { 1.0 } else { -1.0 };
        if n > 0.0 {
            q.map(|x| x + sign * DEPTH * x / n)
        } else {
            q
        }
    });
    let centre = |o: &super::scene::Object| -> Vector3<f64> {
        match &o.shape {
            Shape::Plane(s) => s.point,
            Shape::Box(s) => s.center,
            Shape::Sphere(s) => s.center,
            Shape::Mesh(m) => m.bound_center,
        }
    };
    let mut pairs = Vec::new();
    if objects.len() <= PAIRWISE {
        for (i, a) in objects.iter().enumerate() {
            for b in &objects[i + 1..] {
                for (x, y) in [(a, b), (b, a)] {
                    let c = centre(y);
                    pairs.push(c);
                    if !matches!(x.shape, Shape::Mesh(_)) {
                        // x's surface point nearest y's centre, a skin's depth into x.
                        let q = x.shape.closest_point(c);
                        let d = c - q;
                        let n = d.norm();
                        let inward = if x.shape.signed_distance(c) > 0.0 { -1.0 } else { 1.0 };
                        if n > 0.0 {
                            pairs.push(Vector3::from_fn(|j, _| q[j] + inward * SKIN * d[j] / n));
                        }
                    }
                }
            }
        }
    }
    let mut best: Option<Simultaneous> = None;
    for p in grid.chain(near_surface).chain(pairs) {
        let (mut k, mut d, mut count) = (0.0, 0.0, 0usize);
        for o in objects {
            if inside(o, p) {
                k += o.stiffness;
                d += o.damping.abs();
                count += 1;
            }
        }
        if count >= 2 && best.as_ref().is_none_or(|b| k > b.stiffness) {
            let ids = objects.iter().enumerate().filter(|(_, o)| inside(o, p)).map(|(i, _)| i).collect();
            best = Some(Simultaneous { objects: ids, stiffness: k, damping: d, at: p });
        }
    }
    best
}
