//! The backends a session can name, each registered with its factory (`rcube_hal::Backend`):
//! the twin and a playback are built in; another (real drives) is `register`ed before a
//! session names it. A session's `backend` setting is `{"<name>": <its settings>}`
//! ([`BackendConfig`]); the session schema's `backend` is one of the registered backends'
//! schemas, so a new backend's settings are checked, shown and refused as every other's.

use std::borrow::Cow;
use std::sync::{Arc, RwLock};

use rcube_hal::{Backend, Clock, Context, OpenError, Opened};
use rcube_model::{Device, SettingError};
use schemars::{JsonSchema, Schema, SchemaGenerator};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::{Map, Value};

use crate::error::RuntimeError;
use crate::playback::PlaybackBackend;
use rcube_twin::TwinBackend;

struct Registry {
    backends: Vec<&'static dyn Backend>,
    /// Counts registrations: a schema built before the last one is built again.
    generation: u64,
}

static REGISTRY: RwLock<Registry> = RwLock::new(Registry { backends: Vec::new(), generation: 0 });

fn with<R>(f: impl FnOnce(&[&'static dyn Backend]) -> R) -> R {
    let r = REGISTRY.read().unwrap_or_else(|e| e.into_inner());
    let builtin: [&'static dyn Backend; 2] = [&TwinBackend, &PlaybackBackend];
    let all: Vec<&'static dyn Backend> = builtin.into_iter().chain(r.backends.iter().copied()).collect();
    f(&all)
}

/// Register a backend under its name, refused if the name is taken.
pub fn register(backend: &'static dyn Backend) -> Result<(), SettingError> {
    if find(backend.name()).is_ok() {
        return Err(SettingError::new("backend", backend.name(), "a backend of this name is registered already"));
    }
    let mut r = REGISTRY.write().unwrap_or_else(|e| e.into_inner());
    r.backends.push(backend);
    r.generation += 1;
    Ok(())
}

/// The registered backends' names, the built-in ones first.
pub fn names() -> Vec<&'static str> {
    with(|all| all.iter().map(|b| b.name()).collect())
}

/// The backend of this name.
pub fn find(name: &str) -> Result<&'static dyn Backend, SettingError> {
    with(|all| all.iter().copied().find(|b| b.name() == name))
        .ok_or_else(|| SettingError::new("backend", format!("{name:?}"), format!("a registered backend: {}", names().join(", "))))
}

/// How many registrations there have been (a cached schema older than this is stale).
pub fn generation() -> u64 {
    REGISTRY.read().unwrap_or_else(|e| e.into_inner()).generation
}

/// A session's backend: its name and its settings, as the configuration writes them
/// (`{"twin": {...}}`, `{"playback": "FILE.mcap"}`).
#[derive(Clone, Debug, PartialEq)]
pub struct BackendConfig {
    pub name: String,
    pub settings: Value,
}

impl BackendConfig {
    pub fn new(name: &str, settings: Value) -> BackendConfig {
        BackendConfig { name: name.to_string(), settings }
    }

    /// The twin with these settings.
    pub fn twin(cfg: rcube_twin::TwinConfig) -> BackendConfig {
        BackendConfig::new("twin", serde_json::to_value(cfg).expect("the twin's settings serialise"))
    }

    /// A playback of this recording.
    pub fn playback(path: impl AsRef<std::path::Path>) -> BackendConfig {
        BackendConfig::new("playback", Value::from(path.as_ref().to_string_lossy().into_owned()))
    }

    /// Its factory.
    pub fn backend(&self) -> Result<&'static dyn Backend, SettingError> {
        find(&self.name)
    }

    /// Its key path in a session configuration (`backend.twin`).
    pub fn key(&self) -> String {
        format!("backend.{}", self.name)
    }

    /// Its settings read on their own (`Backend::read`) and written back whole, as a
    /// recording stores them; refusals under `backend.<name>`.
    pub fn read(&mut self) -> Result<(), SettingError> {
        self.settings = self.backend()?.read(&self.settings).map_err(|e| e.at(&self.key()))?;
        Ok(())
    }

    /// Its settings checked against the session (`Backend::check`).
    pub fn check(&self, cx: &Context) -> Result<(), SettingError> {
        self.backend()?.check(cx, &self.settings).map_err(|e| e.at(&self.key()))
    }

    /// The device, opened on `clock`; an error of the runtime's own kinds comes back as it
    /// was, another as `RuntimeError::Backend`.
    pub fn open(&self, dev: &Arc<Device>, rate_hz: f64, duration: f64, clock: &Clock) -> Result<Opened, RuntimeError> {
        let cx = Context { dev, rate_hz, duration };
        self.backend()?.open(&cx, clock, &self.settings).map_err(|e| self.open_error(e))
    }

    fn open_error(&self, e: OpenError) -> RuntimeError {
        let e = match e.downcast::<RuntimeError>() {
            Ok(e) => return *e,
            Err(e) => e,
        };
        let e = match e.downcast::<SettingError>() {
            Ok(e) => return RuntimeError::Setting(e.at(&self.key())),
            Err(e) => e,
        };
        match e.downcast::<rcube_hal::DeviceFault>() {
            Ok(e) => RuntimeError::Device(*e),
            Err(e) => RuntimeError::Backend { backend: self.name.clone(), message: e.to_string() },
        }
    }
}

impl Default for BackendConfig {
    fn default() -> Self {
        BackendConfig::twin(rcube_twin::TwinConfig::default())
    }
}

impl Serialize for BackendConfig {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = Map::new();
        m.insert(self.name.clone(), self.settings.clone());
        m.serialize(s)
    }
}

impl<'de> Deserialize<'de> for BackendConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let m = Map::<String, Value>::deserialize(d)?;
        let mut it = m.into_iter();
        match (it.next(), it.next()) {
            (Some((name, settings)), None) => Ok(BackendConfig { name, settings }),
            _ => Err(serde::de::Error::custom("one backend, as {\"<name>\": <its settings>}")),
        }
    }
}

impl JsonSchema for BackendConfig {
    fn schema_name() -> Cow<'static, str> {
        "Backend".into()
    }

    fn inline_schema() -> bool {
        true
    }

    /// One of the registered backends, each `{"<name>": <its settings' schema>}`.
    fn json_schema(gen: &mut SchemaGenerator) -> Schema {
        let variants: Vec<Value> = with(|all| {
            all.iter()
                .map(|b| {
                    serde_json::json!({
                        "type": "object",
                        "description": b.about(),
                        "properties": {b.name(): b.schema(gen).to_value()},
                        "required": [b.name()],
                        "additionalProperties": false,
                    })
                })
                .collect()
        });
        schemars::json_schema!({"oneOf": variants})
    }
}
