//! How a session finds its device: a backend is registered by name with a factory that reads
//! its own settings (`{"<name>": {...}}` in a session configuration), states their schema and
//! defaults, checks them against the session, and opens the device. The runtime keeps the
//! registry (`rcube_runtime::backends`); the twin, a playback and real drives are factories,
//! so adding one touches no code that lists the others.

use std::sync::Arc;

use rcube_model::{Device, SettingError};
use schemars::{Schema, SchemaGenerator};
use serde_json::Value;

use crate::clock::Clock;
use crate::device::HapticDevice;
use crate::simulated::DeviceOutput;

/// An error opening a device, of whatever type the backend has (the runtime gives its own
/// types back as they were: a setting, a file, a device fault).
pub type OpenError = Box<dyn std::error::Error + Send + Sync>;

/// What a backend is checked against and opened for: the device and the session.
pub struct Context<'a> {
    pub dev: &'a Arc<Device>,
    /// The servo rate (Hz).
    pub rate_hz: f64,
    /// The session's length (s).
    pub duration: f64,
}

/// A backend: a factory of devices of one kind, under one name.
pub trait Backend: Send + Sync {
    /// The name its settings go under (`twin`, `playback`, `ethercat`).
    fn name(&self) -> &'static str;
    /// What it is, in a line (the schema's description of its variant).
    fn about(&self) -> &'static str;
    /// The JSON Schema of its settings (ranges, units, help), generated into `gen`.
    fn schema(&self, gen: &mut SchemaGenerator) -> Schema;
    /// Its settings when a configuration gives none.
    fn defaults(&self) -> Value;
    /// Its settings read on their own, as a session is configured (what the schema cannot
    /// say: a script's text), and given back whole, as a recording stores them so that it
    /// replays alone (a hand script's CSV file as its rows). Refusals name the key below the
    /// backend (`hand`, `faults.x`).
    fn read(&self, settings: &Value) -> Result<Value, SettingError>;
    /// Its settings checked against the session (the device, the rate) before anything runs.
    fn check(&self, cx: &Context, settings: &Value) -> Result<(), SettingError>;
    /// The device, disabled and at zero torque, on `clock` (a simulated one when stepped: a
    /// simulated device follows it).
    fn open(&self, cx: &Context, clock: &Clock, settings: &Value) -> Result<Opened, OpenError>;
}

/// A device as a backend opened it, with what the session must know of it.
pub struct Opened {
    pub device: Box<dyn HapticDevice>,
    /// At most this many ticks (a recording's length); None: as many as the session asks.
    pub ticks: Option<u64>,
    /// When stepped, each tick's scheduled time and lateness (s) to follow (a recording's).
    pub times: Option<Vec<(f64, f64)>>,
    /// Called once the session has ended.
    pub finish: Option<Finish>,
}

impl Opened {
    pub fn device(device: Box<dyn HapticDevice>) -> Opened {
        Opened { device, ticks: None, times: None, finish: None }
    }
}

/// What a backend adds to a session's result once it has ended.
pub type Finish = Box<dyn FnOnce(&Ended) -> Finished + Send>;

/// A session as it ended, for `Opened::finish`.
pub struct Ended<'a> {
    /// The safety faults raised: (their kind's name, session time in s).
    pub faults: Vec<(String, f64)>,
    pub ticks: u64,
    pub output: &'a DeviceOutput,
}

/// What `Opened::finish` adds: warnings, and an entry of the session's summary.
#[derive(Default)]
pub struct Finished {
    pub warnings: Vec<String>,
    pub summary: Option<(&'static str, Value)>,
}
