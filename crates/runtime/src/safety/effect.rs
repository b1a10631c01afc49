//! The torque's effect, checked at run time: a motor wired backwards (or a drive whose
//! polarity is wrong) pushes the handle the other way, and the force limit, which acts on the
//! commanded torque, cannot see it. Nothing measures the hand's force, so the check looks for
//! what a hand cannot do: follow the commanded torque's fast changes the wrong way round.
//!
//! Over windows of `WINDOW` (s), per motor j:
//! - the measured momentum change p = M(θ) (v̄ₖ − v̄ₖ₋₁) (eq. 22), v̄ the window's mean θ̇ from the
//!   encoder counts themselves (no estimator lag, the counts' rounding over a whole window);
//! - the motor's commanded impulse uⱼ = ∫ w τⱼ dt over the same span, w the triangle that turns
//!   ∫ θ̈ into v̄ₖ − v̄ₖ₋₁ (exactly: v̄ₖ − v̄ₖ₋₁ = ∫ w θ̈ dt, w peaking at the windows' boundary). Of
//!   the gravity compensation, uⱼ keeps what it was when it came on: how it then follows the
//!   handle is the hand's doing (a hand moving the handle changes it), not an excitation;
//! - both high-passed twice (`FAST`): a hand's push and motion are slow, and what a hand does
//!   to the slow part no check can tell from a fault;
//! - the regression βⱼ of pⱼ on uⱼ over `MEMORY`, ridged by the counts' noise, with its standard
//!   error from what it leaves unexplained (the hand's share, the rounding).
//!
//! A healthy motor's βⱼ is ρ ∈ (0, 1] for a change of the force (ρ the share of the motion the
//! device's own inertia takes: the hand's mass takes the rest) and 0 for a change of the
//! gravity compensation (it balances the load: no motion). A reversed motor's is −ρ for the
//! force and −2ρ for the compensation (the motor now pulls with gravity). βⱼ below −ρ_min/2
//! (`threshold`: half a reversed motor's response to a force change with the heaviest hand) by
//! `SIGNIFICANCE` standard errors, for `CONFIRM` windows in a row, and below the other motors'
//! by as much (a hand's push reaches every joint its direction has a part along: a push down,
//! all three alike; a reversed motor only its own), latches `motion_against_command` on that
//! motor.
//!
//! The hand assumed (docs/SAFETY.md): a mass of at most `HAND_MASS` at the handle, springs and
//! dampers of any size (passive: they slow the motion, never reverse it), and a voluntary push
//! whose fast part is small. A hand that holds the handle still hides the effect entirely: the
//! statics of a reversed motor are those of a healthy one pushed against.
//!
//! Fixed-size state only: nothing here allocates.

use rcube_model::{dynamics, Configuration, Device, Matrix3, Vector3};

/// The windows (s): long enough for the counts to resolve a motion, short against a hand.
pub const WINDOW: f64 = 0.005;
/// The high-passes' time constant (s): slower than this is a hand's business (twice, 40 dB a
/// decade: a hand's 3 Hz comes through at 1/100).
pub const FAST: f64 = 0.005;
/// The regression's memory (s).
pub const MEMORY: f64 = 0.03;
/// How many standard errors βⱼ must lie below the threshold.
pub const SIGNIFICANCE: f64 = 2.0;
/// Windows in a row below the threshold before the fault latches.
pub const CONFIRM: u32 = 2;
/// The heaviest hand assumed at the handle (kg).
pub const HAND_MASS: f64 = 0.5;

/// One window under way: its start, the torque's integrals over it.
#[derive(Clone, Copy, Debug)]
struct Open {
    t0: f64,
    theta0: [f64; 3],
    /// ∫ τ dt and ∫ τ (t − t0) dt over the window so far (N·m·s, N·m·s²).
    s0: [f64; 3],
    s1: [f64; 3],
}

/// A window closed: its mean velocity, and the rising half of the triangle over it.
#[derive(Clone, Copy, Debug)]
struct Closed {
    vbar: [f64; 3],
    rise: [f64; 3],
}

#[derive(Clone, Debug)]
pub struct EffectMonitor {
    quantum: f64,
    threshold: f64,
    open: Option<Open>,
    closed: Option<Closed>,
    /// The torque written last (its compensation as it came on), acting since the last
    /// reading, and that reading's time.
    torque: [f64; 3],
    /// The gravity compensation when it came on (N·m).
    g_on: Option<[f64; 3]>,
    last: Option<f64>,
    /// The two high-passes' slow parts of p and u, per motor.
    slow_p: [[f64; 3]; 2],
    slow_u: [[f64; 3]; 2],
    /// The regression's sums, per motor.
    suu: [f64; 3],
    sup: [f64; 3],
    spp: [f64; 3],
    strikes: [u32; 3],
}

impl EffectMonitor {
    pub fn new(dev: &Device) -> EffectMonitor {
        EffectMonitor {
            quantum: dev.encoder_quantum,
            threshold: threshold(dev),
            open: None,
            closed: None,
            torque: [0.0; 3],
            g_on: None,
            last: None,
            slow_p: [[0.0; 3]; 2],
            slow_u: [[0.0; 3]; 2],
            suu: [0.0; 3],
            sup: [0.0; 3],
            spp: [0.0; 3],
            strikes: [0; 3],
        }
    }

    /// The torque just written, `held` of it the gravity compensation (N·m): it acts until the
    /// next reading.
    pub fn written(&mut self, tau: [f64; 3], held: [f64; 3]) {
        let on = if held == [0.0; 3] { None } else { Some(*self.g_on.get_or_insert(held)) };
        self.g_on = on;
        let g = on.unwrap_or([0.0; 3]);
        self.torque = std::array::from_fn(|i| tau[i] - held[i] + g[i]);
    }

    /// A reading of θ taken at `sampled` (device s) at configuration `cfg`: the torque written
    /// since the last one is integrated, and a window that is over is judged. Returns the
    /// motor (0-based) and its βⱼ when motion against the command is confirmed.
    pub fn check(&mut self, dev: &Device, cfg: &Configuration, sampled: f64, theta: &[f64; 3]) -> Option<(usize, f64)> {
        let Some(last) = self.last.filter(|&l| sampled > l) else {
            if self.last.is_none_or(|l| sampled < l) {
                // The first reading, or a clock that went back (its own fault): start afresh.
                self.open = Some(Open { t0: sampled, theta0: *theta, s0: [0.0; 3], s1: [0.0; 3] });
                self.closed = None;
                self.last = Some(sampled);
            }
            return None;
        };
        self.last = Some(sampled);
        let w = self.open.as_mut()?;
        let dt = sampled - last;
        let mid = 0.5 * (last + sampled) - w.t0;
        for i in 0..3 {
            w.s0[i] += self.torque[i] * dt;
            w.s1[i] += self.torque[i] * dt * mid;
        }
        let span = sampled - w.t0;
        if span < WINDOW * (1.0 - 1e-9) {
            return None;
        }
        // The window is over: v̄ over it, the triangle's halves (the rise ∫ τ (t − t0)/T dt, the
        // fall ∫ τ (1 − (t − t0)/T) dt).
        let vbar: [f64; 3] = std::array::from_fn(|i| (theta[i] - w.theta0[i]) / span);
        let rise: [f64; 3] = std::array::from_fn(|i| w.s1[i] / span);
        let fall: [f64; 3] = std::array::from_fn(|i| w.s0[i] - rise[i]);
        self.open = Some(Open { t0: sampled, theta0: *theta, s0: [0.0; 3], s1: [0.0; 3] });
        let closed = Closed { vbar, rise };
        let prev = self.closed.replace(closed)?;
        let m = dynamics::mass_matrix_at(dev, cfg);
        let dv = Vector3::from_fn(|i, _| vbar[i] - prev.vbar[i]);
        let p = m * dv;
        let u: [f64; 3] = std::array::from_fn(|i| prev.rise[i] + fall[i]);
        self.judge(&m, span, p.into(), u)
    }

    /// One window's p and u into the regression; the motor confirmed against its command.
    fn judge(&mut self, m: &Matrix3<f64>, span: f64, p: [f64; 3], u: [f64; 3]) -> Option<(usize, f64)> {
        let a_slow = 1.0 - (-span / FAST).exp();
        let keep = (-span / MEMORY).exp();
        let windows = 1.0 / (1.0 - keep);
        let mut beta = [0.0; 3];
        let mut se = [0.0; 3];
        for j in 0..3 {
            let (mut ph, mut uh) = (p[j], u[j]);
            for k in 0..2 {
                ph -= self.slow_p[k][j];
                uh -= self.slow_u[k][j];
                self.slow_p[k][j] += a_slow * ph;
                self.slow_u[k][j] += a_slow * uh;
            }
            self.suu[j] = keep * self.suu[j] + uh * uh;
            self.sup[j] = keep * self.sup[j] + uh * ph;
            self.spp[j] = keep * self.spp[j] + ph * ph;
            // The counts' rounding in p: (θ₂ − 2θ₁ + θ₀)/T per window, through row j of M; the
            // ridge is a window's worth of its variance for each window of memory.
            let noise = (m.row(j).norm() * self.quantum / span).powi(2);
            let (suu, sup, spp) = (self.suu[j] + windows * noise, self.sup[j], self.spp[j]);
            beta[j] = sup / suu;
            // What β leaves unexplained, per window (never less than the rounding), and β's
            // standard error from it.
            let unexplained =
                ((spp - 2.0 * beta[j] * sup + beta[j] * beta[j] * self.suu[j]) / (windows - 1.0).max(1.0)).max(noise);
            se[j] = (unexplained / suu).sqrt();
        }
        let mut out = None;
        for j in 0..3 {
            // Below the threshold, significantly, and on its own: a hand's push reaches every
            // joint its direction has a part along (a push down, all three alike), a reversed
            // motor only its own.
            let others = (0..3).filter(|&i| i != j).map(|i| beta[i]).fold(f64::INFINITY, f64::min);
            if beta[j] + SIGNIFICANCE * se[j] < self.threshold && beta[j] < others + self.threshold {
                self.strikes[j] += 1;
                if self.strikes[j] >= CONFIRM && out.is_none() {
                    out = Some((j, beta[j]));
                }
            } else {
                self.strikes[j] = 0;
            }
        }
        out
    }
}

/// The βⱼ below which a motor moves against its command: −ρ_min/2 (`inertia_share`).
pub fn threshold(dev: &Device) -> f64 {
    -0.5 * inertia_share(dev)
}

/// The share ρ of a force change's motion that the device's own inertia takes against the
/// heaviest hand assumed, the smallest over the joints at the workspace centre: M_jj over M_jj
/// plus the hand's mass through the joint's lever (J diagonal, eq. 4).
pub fn inertia_share(dev: &Device) -> f64 {
    let cfg = Configuration::new(dev, &Vector3::zeros());
    let m = dynamics::mass_matrix_at(dev, &cfg);
    (0..3)
        .map(|j| {
            let lever = dev.params.legs[j].l1 * cfg.cos[j];
            m[(j, j)] / (m[(j, j)] + HAND_MASS * lever * lever)
        })
        .fold(1.0, f64::min)
}
