//! The faults: their kinds and bits, what each latches, which a client may clear, how each
//! is said; and the record of a run's faults (the first of each kind, with its time, motor
//! and value), with the responses latched now.

use std::fmt;

use rcube_hal::DeviceFault;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultKind {
    NonFiniteReading,
    NonFiniteForce,
    NonFiniteTorque,
    EncoderJump,
    StaleReadings,
    /// The sensor clock went backwards.
    TimeReversed,
    VelocityLimit,
    Watchdog,
    /// The loop was told to render a scene its table does not have.
    InvalidCommand,
    /// The sensor clock leapt forward by more than `MAX_CLOCK_JUMP`.
    ClockJump,
    /// An encoder's angle left the state its motor's hall sensors report.
    HallMismatch,
    /// The loop missed too many of its release points.
    Overrun,
    /// The loop stalled for longer than `max_stall`.
    LoopStall,
    /// A motor's torque moves the handle against its command (`effect`): wired or set up
    /// backwards.
    MotionAgainstCommand,
    /// A wrist potentiometer reads at a rail of its range: dead, or its wiper disconnected.
    DeadPotentiometer,
    Device(DeviceFault),
}

impl FaultKind {
    /// Every kind (a device fault stands for all of its causes: they share one bit).
    pub const ALL: [FaultKind; 16] = [
        FaultKind::NonFiniteReading,
        FaultKind::NonFiniteForce,
        FaultKind::NonFiniteTorque,
        FaultKind::EncoderJump,
        FaultKind::StaleReadings,
        FaultKind::TimeReversed,
        FaultKind::VelocityLimit,
        FaultKind::Watchdog,
        FaultKind::InvalidCommand,
        FaultKind::ClockJump,
        FaultKind::HallMismatch,
        FaultKind::Overrun,
        FaultKind::LoopStall,
        FaultKind::MotionAgainstCommand,
        FaultKind::DeadPotentiometer,
        FaultKind::Device(DeviceFault::Disconnected),
    ];

    pub fn bit(self) -> u32 {
        match self {
            FaultKind::NonFiniteReading => 1,
            FaultKind::NonFiniteForce => 2,
            FaultKind::NonFiniteTorque => 4,
            FaultKind::EncoderJump => 8,
            FaultKind::StaleReadings => 16,
            FaultKind::VelocityLimit => 32,
            FaultKind::Watchdog => 64,
            FaultKind::Device(_) => 128,
            FaultKind::TimeReversed => 256,
            FaultKind::InvalidCommand => 512,
            FaultKind::ClockJump => 1024,
            FaultKind::HallMismatch => 2048,
            FaultKind::Overrun => 4096,
            FaultKind::LoopStall => 8192,
            FaultKind::MotionAgainstCommand => 16384,
            FaultKind::DeadPotentiometer => 32768,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            FaultKind::NonFiniteReading => "non_finite_reading",
            FaultKind::NonFiniteForce => "non_finite_force",
            FaultKind::NonFiniteTorque => "non_finite_torque",
            FaultKind::EncoderJump => "encoder_jump",
            FaultKind::StaleReadings => "stale_readings",
            FaultKind::VelocityLimit => "velocity_limit",
            FaultKind::Watchdog => "watchdog",
            FaultKind::Device(_) => "device",
            FaultKind::TimeReversed => "time_reversed",
            FaultKind::InvalidCommand => "invalid_command",
            FaultKind::ClockJump => "clock_jump",
            FaultKind::HallMismatch => "hall_mismatch",
            FaultKind::Overrun => "overrun",
            FaultKind::LoopStall => "loop_stall",
            FaultKind::MotionAgainstCommand => "motion_against_command",
            FaultKind::DeadPotentiometer => "dead_potentiometer",
        }
    }

    /// Whether the fault latches zero torque (until the session ends, or a client's `clear`
    /// where it may be cleared).
    pub fn zeroes_torque(self) -> bool {
        !matches!(self, FaultKind::VelocityLimit | FaultKind::Watchdog)
    }

    /// Whether a client may clear the fault and go on. Not the faults of the sensors, the
    /// clock or the drive (the device is no longer known to read and act right: restart it,
    /// and home it), nor a non-finite torque (the model failed): only those a cause outside
    /// the device raised and that are gone once it is.
    pub fn clearable(self) -> bool {
        matches!(
            self,
            FaultKind::VelocityLimit
                | FaultKind::Watchdog
                | FaultKind::NonFiniteForce
                | FaultKind::InvalidCommand
                | FaultKind::Overrun
                | FaultKind::LoopStall
        )
    }

    /// The kinds a set of fault bits holds.
    pub fn from_bits(bits: u32) -> impl Iterator<Item = FaultKind> {
        FaultKind::ALL.into_iter().filter(move |k| bits & k.bit() != 0)
    }
}

/// A fault: what, when (session time, s), on which motor if any, and the offending value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    pub kind: FaultKind,
    pub time: f64,
    pub motor: Option<usize>,
    pub value: f64,
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self.kind {
            FaultKind::NonFiniteReading => "a sensor reading is not finite: zero torque, latched".to_string(),
            FaultKind::NonFiniteForce => "the controller force is not finite: zero torque, latched".to_string(),
            FaultKind::NonFiniteTorque => "a torque is not finite: zero torque, latched".to_string(),
            FaultKind::EncoderJump => {
                format!(
                    "encoder step implies a joint acceleration of {:.3e} rad/s², beyond the bound: zero torque, latched",
                    self.value
                )
            }
            FaultKind::HallMismatch => {
                format!("encoder angle {:.2} hall states outside the state the halls report: zero torque, latched", self.value)
            }
            FaultKind::StaleReadings => format!("{} readings in a row repeat the same sample: zero torque, latched", self.value),
            FaultKind::TimeReversed => format!("the sensor clock went back by {:.6} s: zero torque, latched", self.value),
            FaultKind::VelocityLimit => format!("handle speed {:.3} m/s over the limit: damping only, latched", self.value),
            FaultKind::Watchdog => format!("external force not updated for {:.3} s: force ramps to zero", self.value),
            FaultKind::Overrun => {
                format!("the loop missed {:.1} % of its release points over the window: zero torque, latched", self.value * 100.0)
            }
            FaultKind::LoopStall => format!("the loop stalled for {:.1} ms: zero torque, latched", self.value * 1e3),
            FaultKind::InvalidCommand => format!("no scene {} in the session's table: zero torque, latched", self.value),
            FaultKind::ClockJump => format!("the sensor clock leapt forward by {:.3} s: zero torque, latched", self.value),
            FaultKind::MotionAgainstCommand => format!(
                "the handle moves against the motor's commanded torque (response {:.2} of the command's): wired or set up backwards: zero torque, latched",
                self.value
            ),
            FaultKind::DeadPotentiometer => {
                format!("the wrist potentiometer reads {:.4}, at a rail of its range: dead or disconnected: zero torque, latched", self.value)
            }
            FaultKind::Device(d) => format!("device fault: {d}: zero torque, latched"),
        };
        match self.motor {
            Some(m) => write!(f, "t = {:.6} s: motor {}: {what}", self.time, m + 1),
            None => write!(f, "t = {:.6} s: {what}", self.time),
        }
    }
}

const MAX_FAULTS: usize = 16;

/// The faults raised, and the responses latched now: zero torque, or damping only.
#[derive(Clone, Debug, Default)]
pub struct Faults {
    list: [Option<Fault>; MAX_FAULTS],
    count: usize,
    /// Every kind raised in the run.
    pub bits: u32,
    /// The faults latched now: `bits` less those a `clear` lifted.
    pub latched: u32,
    pub zero_torque: bool,
    pub velocity_latched: bool,
}

impl Faults {
    /// Record a fault (once per kind) and latch its response.
    pub fn raise(&mut self, kind: FaultKind, time: f64, motor: Option<usize>, value: f64) {
        if kind.zeroes_torque() {
            self.zero_torque = true;
        }
        if kind == FaultKind::VelocityLimit {
            self.velocity_latched = true;
        }
        if self.latched & kind.bit() == 0 {
            self.record(Fault { kind, time, motor, value });
        }
        if kind != FaultKind::Watchdog {
            self.latched |= kind.bit();
        }
    }

    /// Keep a fault in the list (the first `MAX_FAULTS`) and set its bit.
    pub fn record(&mut self, f: Fault) {
        if self.count < MAX_FAULTS {
            self.list[self.count] = Some(f);
            self.count += 1;
        }
        self.bits |= f.kind.bit();
    }

    pub fn iter(&self) -> impl Iterator<Item = &Fault> {
        self.list[..self.count].iter().flatten()
    }

    /// Lift the latched faults if every one of them may be cleared; otherwise change nothing
    /// and return the first that may not.
    pub fn clear(&mut self) -> Result<(), FaultKind> {
        if let Some(k) = FaultKind::from_bits(self.latched).find(|k| !k.clearable()) {
            return Err(k);
        }
        self.latched = 0;
        self.zero_torque = false;
        self.velocity_latched = false;
        Ok(())
    }
}
