//! Teleoperation: the device as the master of a remote slave (a robot, a physics engine's
//! probe), the slave's force rendered on the hand. What is here is pure and transport-free, so
//! that the service's Zenoh link and a deterministic lockstep harness run the same code:
//!
//! - `tdpa`: the time-domain passivity observer and controller (Ryu & Hannaford 2002), in the
//!   energy-exchanging form for delayed links (Ryu, Artigas & Preusche 2010), for both ports;
//! - `wave`: wave variables (Niemeyer & Slotine 1991), the alternative stabiliser;
//! - `master`: the master's port, run at the link's rate on the device's latest state;
//! - `impair`: a link with a seeded delay, jitter, loss and (optionally) reordering.
//!
//! Units: the master's port works in the master's frame W (m, m/s, N). The slave maps the
//! master's motion by a scale `s` and returns the force times `s`, so that power (F·v) and
//! energy are the same number on both sides and the two ports' energies can be compared.

pub mod impair;
pub mod master;
pub mod tdpa;
pub mod wave;

pub use impair::{Impairment, Link};
pub use master::{Drops, MasterPort, MasterSample, Refused, SlaveSample, TeleopConfig};
pub use tdpa::Port;

/// How the link is kept stable under delay.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Stabiliser {
    /// Time-domain passivity on both ports (the default).
    #[default]
    Tdpa,
    /// Wave variables.
    Wave,
    /// None: the plain coupling, for comparison.
    None,
}

impl Stabiliser {
    pub const ALL: [Stabiliser; 3] = [Stabiliser::Tdpa, Stabiliser::Wave, Stabiliser::None];

    pub fn name(self) -> &'static str {
        match self {
            Stabiliser::Tdpa => "tdpa",
            Stabiliser::Wave => "wave",
            Stabiliser::None => "none",
        }
    }

    pub fn parse(s: &str) -> Option<Stabiliser> {
        Stabiliser::ALL.into_iter().find(|x| x.name() == s)
    }

    pub fn code(self) -> u32 {
        match self {
            Stabiliser::Tdpa => 0,
            Stabiliser::Wave => 1,
            Stabiliser::None => 2,
        }
    }

    pub fn from_code(c: u32) -> Option<Stabiliser> {
        Stabiliser::ALL.into_iter().find(|x| x.code() == c)
    }
}
