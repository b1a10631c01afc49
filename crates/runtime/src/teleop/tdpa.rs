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
//! - At the slave (admittance causality: the coupling's force in, a motion out) it is parallel,
//!   on the motion sent on: Δx' = Δx − β F (eq. 14).
//!
//! Both gains are capped, so that the damper itself stays within what a sampled device renders:
//! an excess the cap leaves is taken out over the next samples, as the energies are sums.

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

    /// The master's port for one sample of `dt` (s): the force `f` (N) the link asks on the hand
    /// (W), which moves at `v` (m/s). Returns the force to apply, with the series damper when
    /// this step would let out more than `remote_in` (J); the damper's gain is at most `alpha_max`
    /// (N·s/m). Observes the step's energy as applied.
    pub fn master(&mut self, f: [f64; 3], v: [f64; 3], dt: f64, remote_in: f64, alpha_max: f64, control: bool) -> [f64; 3] {
        let out = dot(f, v) * dt;
        let vv = dot(v, v);
        let mut f = f;
        if control && vv * dt > 0.0 {
            let excess = self.e_out + out.max(0.0) - remote_in;
            if excess > 0.0 {
                let alpha = (excess / (vv * dt)).min(alpha_max);
                f = std::array::from_fn(|i| f[i] - alpha * v[i]);
                self.dissipated += alpha * vv * dt;
            }
        }
        // (Power from the hand into the link is −F·v.)
        self.observe(-dot(f, v) * dt);
        f
    }

    /// The slave's port for one sample: the coupling's force `f` (N, on the probe, scaled to the
    /// master's units) and the reference's displacement `dx` (m) the link brings this sample.
    /// Returns the displacement to apply, with the parallel damper when this step would let out
    /// more than `remote_in` (J); it takes at most `beta_max` (m/N) per sample. Observes the step.
    pub fn slave(&mut self, f: [f64; 3], dx: [f64; 3], remote_in: f64, beta_max: f64, control: bool) -> [f64; 3] {
        let out = dot(f, dx);
        let ff = dot(f, f);
        let mut dx = dx;
        if control && ff > 0.0 {
            let excess = self.e_out + out.max(0.0) - remote_in;
            if excess > 0.0 {
                let beta = (excess / ff).min(beta_max);
                dx = std::array::from_fn(|i| dx[i] - beta * f[i]);
                self.dissipated += beta * ff;
            }
        }
        // (The link moves the coupling's end against its force: F·Δx leaves the link.)
        self.observe(-dot(f, dx));
        dx
    }
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
