//! Wave variables (Niemeyer & Slotine 1991). The link carries u = (F + b ẋ)/√(2b) forward and
//! v = (F − b ẋ)/√(2b) back instead of motion and force: the power into the link at each end is
//! (u² − v²)/2, so a delay only stores energy in transit and the link is passive for any delay.
//! F is the force into the link along ẋ, b (N·s/m) the wave impedance: the link feels like a
//! damper b in free motion, the price of its passivity.

/// The master's end: from the hand's velocity `v` and the wave `back` from the slave, the force
/// the hand puts into the link (N) and the wave to send forward.
pub fn master(v: [f64; 3], back: [f64; 3], b: f64) -> ([f64; 3], [f64; 3]) {
    let r = (2.0 * b).sqrt();
    let f = std::array::from_fn(|i| b * v[i] + r * back[i]);
    let u = std::array::from_fn(|i| r * v[i] + back[i]);
    (f, u)
}

/// The slave's end, with the coupling solved in the same step: the forward wave `u`, the
/// coupling's stiffness `k` and damping `c` between the link's end (at `x_end`) and the probe
/// (at `x_p`, moving at `v_p`), the step `dt`. Returns the coupling's force on the probe (N), the
/// link end's velocity and the wave to send back. (F = k (x_end + ẋ dt − x_p) + c (ẋ − v_p) and
/// ẋ = (√(2b) u − F)/b, solved for F.)
#[allow(clippy::too_many_arguments)]
pub fn slave(
    u: [f64; 3],
    x_end: [f64; 3],
    x_p: [f64; 3],
    v_p: [f64; 3],
    k: f64,
    c: f64,
    dt: f64,
    b: f64,
) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let r = (2.0 * b).sqrt();
    let g = (k * dt + c) / b;
    let f: [f64; 3] = std::array::from_fn(|i| (k * (x_end[i] - x_p[i]) - c * v_p[i] + g * r * u[i]) / (1.0 + g));
    let xd = std::array::from_fn(|i| (r * u[i] - f[i]) / b);
    let back = std::array::from_fn(|i| (2.0 / b).sqrt() * f[i] - u[i]);
    (f, xd, back)
}
