//! One object's contact in one tick: the god-object step, then friction on the proxy, the
//! texture's height and normal under it, the wall's spring and damper, and the ice.
//!
//! Friction (the friction cone on the proxy, Salisbury et al.): with the proxy held where it
//! was (the anchor), the force k (anchor − x) has a normal part F_n and a tangential part
//! F_t. It sticks while |F_t| ≤ μ F_n (μ = μ_s while stuck, μ_d while sliding); otherwise it
//! slides to the point that keeps |F_t| = μ_d F_n, behind the frictionless proxy along the
//! direction of motion. The slide is itself a proxy step from the anchor, so friction can
//! never carry the proxy into a surface.

use super::geometry::{perp, tangent_frame, unit, LocalBox, Shape};
use super::ice::DesiredMotion;
use super::motion::{Motion, Placed};
use super::proxy::{walk, Walk};
use super::scene::{Friction, Object};
use super::state::ObjectState;
use super::texture::Height;

use nalgebra::Vector3;

/// What one object contributes to a tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contact {
    pub force: Vector3<f64>,
    /// Penetration below the (textured) surface (m).
    pub depth: f64,
    /// The proxy on the (textured) surface.
    pub proxy: Vector3<f64>,
    /// The direction of the normal force.
    pub normal: Vector3<f64>,
    /// The normal force, damping included (N).
    pub normal_force: f64,
    pub touching: bool,
    pub sliding: bool,
    pub desired: Option<DesiredMotion>,
}

/// A flat face's texture coordinates: u along `eu`, v along `ev` from `origin`.
#[derive(Clone, Copy, Debug)]
struct Frame {
    origin: Vector3<f64>,
    eu: Vector3<f64>,
    ev: Vector3<f64>,
    n: Vector3<f64>,
}

impl Frame {
    fn of(shape: &Shape, face: u32) -> Option<Frame> {
        match shape {
            Shape::Plane(p) => {
                let (eu, ev) = tangent_frame(p.normal);
                Some(Frame { origin: p.point, eu, ev, n: p.normal })
            }
            Shape::Box(b) => {
                let axis = (face / 2) as usize;
                let mut e1 = Vector3::zeros();
                let mut e2 = Vector3::zeros();
                e1[(axis + 1) % 3] = 1.0;
                e2[(axis + 2) % 3] = 1.0;
                // The next two axes in turn: on the z faces u runs along the box's x, v along y.
                Some(Frame {
                    origin: b.center,
                    eu: b.vec_to_world(e1),
                    ev: b.vec_to_world(e2),
                    n: b.vec_to_world(LocalBox::normal(face)),
                })
            }
            _ => None,
        }
    }
}

#[inline]
fn height_at(obj: &Object, frame: &Option<Frame>, q: Vector3<f64>) -> Height {
    match (obj.texture, frame) {
        (Some(t), Some(f)) => {
            let r = q - f.origin;
            t.height(r.dot(&f.eu), r.dot(&f.ev))
        }
        _ => Height { h: 0.0, du: 0.0, dv: 0.0 },
    }
}

/// Render object `index` for the device point x moving at v at time t.
#[inline]
pub fn render_object(obj: &Object, index: usize, st: &mut ObjectState, x: Vector3<f64>, v: Vector3<f64>, t: f64) -> Contact {
    match &obj.motion {
        None => render_at_rest(obj, index, st, x, v, t),
        Some(m) => render_moving(obj, m, index, st, x, v, t),
    }
}

/// A moving object, rendered in its rest frame: the device point seen from the object (the
/// walk from the proxy carried with the surface to it is the handle's path relative to the
/// surface), its velocity relative to the surface point there (for the damping and the
/// friction's direction), and the contact turned back into W.
fn render_moving(
    obj: &Object,
    m: &Motion,
    index: usize,
    st: &mut ObjectState,
    x: Vector3<f64>,
    v: Vector3<f64>,
    t: f64,
) -> Contact {
    st.motion.advance(&m.path, t);
    let at = Placed::new(&st.motion.pose, m.pivot);
    let v_rel = v - st.motion.velocity_at(m.pivot, x);
    let mut c = render_at_rest(obj, index, st, at.to_rest(x), at.vec_to_rest(v_rel), t);
    c.force = at.vec_to_world(c.force);
    c.proxy = at.to_world(c.proxy);
    c.normal = at.vec_to_world(c.normal);
    c
}

/// An object where the scene defines it (or a moving one in its rest frame).
fn render_at_rest(obj: &Object, index: usize, st: &mut ObjectState, x: Vector3<f64>, v: Vector3<f64>, t: f64) -> Contact {
    let mut out = Contact { proxy: x, ..Contact::default() };
    if !st.ready {
        *st = ObjectState { ready: true, proxy: x, motion: st.motion, ..ObjectState::default() };
        return out;
    }
    let drives = obj.ice.is_some() && st.ice.drives();
    let w = walk(&obj.shape, st.proxy, x);
    let mut proxy = w.proxy;
    let mut touching = false;
    let mut sliding = false;
    let mut n = Vector3::zeros();
    if w.contact {
        n = unit(w.proxy - x).unwrap_or(w.normal);
        let frame = if obj.texture.is_some() { Frame::of(&obj.shape, w.face) } else { None };
        let fr = if drives { Friction::NONE } else { obj.friction };
        let (p, h, s) = with_friction(obj, &frame, st, &w, x, n, fr);
        proxy = p;
        let h = h.unwrap_or_else(|| height_at(obj, &frame, proxy));
        touching = press(obj, &frame, h, proxy, x, v, n, &mut out);
        sliding = s && touching;
    }
    st.proxy = proxy;
    st.in_contact = touching;
    st.sliding = sliding;
    out.touching = touching;
    out.sliding = sliding;
    if let Some(ice) = &obj.ice {
        let (f, desired) = st.ice.update(ice, index, touching, out.normal_force, n, x, v, t);
        out.force += f;
        out.desired = desired;
    }
    out
}

/// The proxy under Coulomb friction about its anchor (where it stuck last tick, or where the
/// path first met the surface): it sticks while the tangential pull is within μ times the
/// penetration, else it slides after the hand, lagging by μ_d times the depth. Gives the
/// proxy, the texture's height there when it sticks, and whether it slides.
fn with_friction(
    obj: &Object,
    frame: &Option<Frame>,
    st: &ObjectState,
    w: &Walk,
    x: Vector3<f64>,
    n: Vector3<f64>,
    fr: Friction,
) -> (Vector3<f64>, Option<Height>, bool) {
    if fr.mu_static <= 0.0 {
        return (w.proxy, None, false);
    }
    let anchor = if st.in_contact { st.proxy } else { w.first_hit.unwrap_or(w.proxy) };
    let ha = height_at(obj, frame, anchor);
    let dn = (anchor - x).dot(&n) + ha.h;
    let tangential = perp(anchor - x, n);
    let mu = if st.sliding { fr.mu_dynamic } else { fr.mu_static };
    if dn <= 0.0 {
        return (w.proxy, None, false);
    }
    if tangential.norm() <= mu * dn {
        return (anchor, Some(ha), false);
    }
    match unit(tangential) {
        Some(u) => {
            let depth = (w.proxy - x).dot(&n) + height_at(obj, frame, w.proxy).h;
            let lag = fr.mu_dynamic * depth.max(0.0);
            (walk(&obj.shape, anchor, w.proxy + u * lag).proxy, None, true)
        }
        None => (w.proxy, None, false),
    }
}

/// The wall's force on the hand at `x` with the proxy at `proxy` (K times the penetration
/// along n, the texture's height added, minus B times the speed into it; never pulling), into
/// `out`; whether the proxy is pressed at all.
#[allow(clippy::too_many_arguments)]
fn press(
    obj: &Object,
    frame: &Option<Frame>,
    h: Height,
    proxy: Vector3<f64>,
    x: Vector3<f64>,
    v: Vector3<f64>,
    n: Vector3<f64>,
    out: &mut Contact,
) -> bool {
    let delta = (proxy - x).dot(&n) + h.h;
    if delta <= 0.0 {
        return false;
    }
    let k = obj.stiffness;
    let (n_dir, shown) = match frame {
        Some(f) => (unit(f.n - f.eu * h.du - f.ev * h.dv).unwrap_or(n), proxy + f.n * h.h),
        None => (n, proxy),
    };
    let f_t = perp(proxy - x, n) * k;
    let f_n = (k * delta - obj.damping * v.dot(&n)).max(0.0);
    out.force = f_t + n_dir * f_n;
    out.depth = delta;
    out.proxy = shown;
    out.normal = n_dir;
    out.normal_force = f_n;
    true
}
