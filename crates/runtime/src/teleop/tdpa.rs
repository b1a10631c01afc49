//! The time-domain passivity approach (TDPA). A passivity observer (PO) at a port of the
//! network adds up the energy that enters it (E_in) and leaves it (E_out) from the power at
//! the port; a passivity controller (PC) adds a variable damper when the port has let out more
//! energy than the other port let in (Ryu, Artigas & Preusche 2010, eq. 9: E_out,local(k) ≤
//! E_in,remote(k − T)), the remote figure as last received over the link. The damper takes out
//! the excess and no more: the link stays passive, whatever its delay, and transparent while it
//! does not generate energy.
//!
//! - At the master (impedance causality: the hand's velocity in, a force out) the damper is in
//!   series: F' = F − α v (Ryu & Hannaford 2002, eq. 11).
//! - At the slave (admittance causality: the coupling's force in, a motion out) it acts on the
//!   motion sent on: Δx' = λ Δx, λ ∈ [0, 1] (the flow modification of eq. 14, along the motion).
//!   The energy of a sample is taken with the force that acts over it, F = F₀ + G Δx (a coupling
//!   of stiffness k and damping c moved by Δx in a step T: G = k + c/T): the force before the
//!   step would miss G |Δx|², the work of a fast reference on its damper, and let an active
//!   slave pass for a passive one.
//!
//! Both dampers are bounded: at most they stop the sample's output (the master's force along the
//! motion cancelled, the slave's reference held along the force), never reverse it. An unbounded
//! damper sized on a noisy velocity (a count of the encoder is 30 µm at the handle) would put
//! forces larger than the link's own on the hand, and on the slave move the reference by more
//! than the master did, each such step asking for the next. The gains are capped as well, so that
//! the damper stays within what a sampled device renders; an excess the bounds leave is held
//! (nothing more leaves the port until the other side's energy arrives). The
//! controllers act only once the excess passes a small `reserve` (J): the sampled energies of
//! two ports a sample apart differ by that much in a passive exchange, and a damper switched on
//! by them would put the velocity's noise on the hand as chatter. The link may so generate at
//! most `reserve`, once: passivity with a bounded initial energy.

/// One port's energy accounts (J).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Port {
    /// Energy that entered the network through this port.
    pub e_in: f64,
    /// Energy that left the network through this port.
    pub e_out: f64,
    /// Energy this port's controller took out.
    pub dissipated: f64,
}

impl Port {
    /// Add the energy `e` (J) that flowed into the network through the port (out if negative).
    pub fn observe(&mut self, e: f64) {
        if e > 0.0 {
            self.e_in += e;
        } else {
            self.e_out -= e;
        }
    }

    /// The observed energy: what entered at the other port (as last heard) less what left here.
    /// Negative: the link has generated energy.
    pub fn observed(&self, remote_in: f64) -> f64 {
        remote_in - self.e_out
    }

    /// The master's controller for the coming sample of `dt` (s): the force `f` (N) the link asks
    /// on the hand (W), which moves at `v` (m/s). Returns the force to apply, with the series
    /// damper when the sample would let out more than `remote_in` + `reserve` (J); the damper's
    /// gain is at most `alpha_max` (N·s/m). The energy is observed afterwards, as it was
    /// exchanged (`observe`: −F·Δx, the force applied over the handle's displacement).
    #[allow(clippy::too_many_arguments)]
    pub fn master(
        &mut self,
        f: [f64; 3],
        v: [f64; 3],
        dt: f64,
        remote_in: f64,
        alpha_max: f64,
        reserve: f64,
        control: bool,
    ) -> [f64; 3] {
        let out = dot(f, v) * dt;
        let vv = dot(v, v);
        let mut f = f;
        if control && vv * dt > 0.0 {
            let excess = self.e_out + out.max(0.0) - remote_in - reserve;
            if excess > 0.0 && out > 0.0 {
                let alpha = (excess.min(out) / (vv * dt)).min(alpha_max);
                f = std::array::from_fn(|i| f[i] - alpha * v[i]);
                self.dissipated += alpha * vv * dt;
            }
        }
        f
    }

    /// The slave's port for one sample: the coupling's force before the step `f0` (N, on the
    /// probe, in the master's units), its gain `g` on the reference's displacement (N/m, F = F₀ +
    /// G Δx) and the displacement `dx` (m) the link asks this sample. Returns the displacement to
    /// apply, shortened (λ Δx) when it would let out more than `remote_in` + `reserve` (J).
    /// Observes the sample: F·Δx leaves the link (it moves the coupling's end against its force).
    #[allow(clippy::too_many_arguments)]
    pub fn slave(&mut self, f0: [f64; 3], g: f64, dx: [f64; 3], remote_in: f64, reserve: f64, control: bool) -> [f64; 3] {
        let (dx, lambda, withheld) = self.slave_step(f0, g, dx, remote_in, reserve, control);
        if lambda < 1.0 {
            self.dissipated += withheld;
        }
        dx
    }

    /// A correction of the reference (the drift the controller left, made up), only as far as the
    /// energy the link has to spare allows: as `slave`, but what it holds back is not counted as
    /// dissipated (it is asked for again at the next sample).
    pub fn slave_spare(&mut self, f0: [f64; 3], g: f64, dx: [f64; 3], remote_in: f64, reserve: f64) -> [f64; 3] {
        self.slave_step(f0, g, dx, remote_in, reserve, true).0
    }

    fn slave_step(
        &mut self,
        f0: [f64; 3],
        g: f64,
        dx: [f64; 3],
        remote_in: f64,
        reserve: f64,
        control: bool,
    ) -> ([f64; 3], f64, f64) {
        let (a, b) = (dot(f0, dx), g.max(0.0) * dot(dx, dx));
        let out = |l: f64| l * a + l * l * b;
        let mut lambda = 1.0;
        let allowed = (remote_in + reserve - self.e_out).max(0.0);
        if control && out(1.0) > allowed {
            // The largest λ ≤ 1 with λ a + λ² b ≤ allowed (b ≥ 0; λ = 0 always meets it).
            lambda = if b > 0.0 {
                ((-a + (a * a + 4.0 * b * allowed).sqrt()) / (2.0 * b)).clamp(0.0, 1.0)
            } else if a > 0.0 {
                (allowed / a).clamp(0.0, 1.0)
            } else {
                1.0
            };
        }
        self.observe(-out(lambda));
        (dx.map(|x| x * lambda), lambda, out(1.0) - out(lambda))
    }
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
