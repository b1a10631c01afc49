//! Scene errors: every message names where the scene came from (a file, or "scene" for one
//! built in code), the object or field at fault by index and type (e.g. `object 2 (box)`),
//! the key as written in the scene file, and its value in the file's units.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    /// The file, or "scene" for one built in code.
    pub origin: String,
    /// e.g. "object 2 (box)" or "field 0 (magnet)"; None for the top level.
    pub item: Option<String>,
    /// The key, e.g. "size_mm" or "texture.wavelength_mm".
    pub key: Option<String>,
    /// What is wrong, with the value.
    pub message: String,
}

impl SceneError {
    pub fn new(item: Option<String>, key: Option<&str>, message: impl Into<String>) -> SceneError {
        SceneError { origin: "scene".into(), item, key: key.map(str::to_string), message: message.into() }
    }

    /// The same error, said of `origin`.
    pub fn in_origin(mut self, origin: &str) -> SceneError {
        self.origin = origin.to_string();
        self
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.origin)?;
        if let Some(item) = &self.item {
            write!(f, ": {item}")?;
        }
        if let Some(key) = &self.key {
            write!(f, ": {key}")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SceneError {}

/// "object 2 (box)".
pub fn object_item(index: usize, kind: &str) -> Option<String> {
    Some(format!("object {index} ({kind})"))
}

/// "field 0 (magnet)".
pub fn field_item(index: usize, kind: &str) -> Option<String> {
    Some(format!("field {index} ({kind})"))
}

/// A number as the scene file would show it.
pub fn num(x: f64) -> String {
    format!("{x}")
}

/// A vector as the scene file would show it.
pub fn vec3(v: nalgebra::Vector3<f64>) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}
