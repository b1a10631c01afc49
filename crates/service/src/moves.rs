//! The `scene` command's pose update for a driven object: a JSON object instead of a scene,
//! `{"move": "plate", "position": [x, y, z], "orientation": [w, x, y, z], "velocity": [x, y, z]}`
//! (m, W relative to the workspace centre as the scene's; m/s; orientation and velocity
//! optional). The object is its name or its index. Checked by the live session
//! (`LiveSession::move_object`).

use serde::Deserialize;
use serde_json::Value;

use crate::msgs::DecodeError;

/// A decoded update.
#[derive(Clone, Debug, PartialEq)]
pub struct Move {
    pub object: String,
    pub position: [f64; 3],
    pub orientation: Option<[f64; 4]>,
    pub velocity: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    #[serde(rename = "move")]
    object: Value,
    position: [f64; 3],
    orientation: Option<[f64; 4]>,
    velocity: Option<[f64; 3]>,
}

/// Whether a `scene` command's text is a pose update (a scene file's text never opens with `{`).
pub fn is_move(text: &str) -> bool {
    text.trim_start().starts_with('{')
}

pub fn parse(text: &str) -> Result<Move, DecodeError> {
    let bad = |message: String| DecodeError::Malformed { ty: "scene move", message };
    let raw: Raw = serde_json::from_str(text)
        .map_err(|e| bad(format!("{e} (give {{\"move\": name or index, \"position\": [x, y, z]}}, m)")))?;
    let object = match raw.object {
        Value::String(s) => s,
        Value::Number(n) if n.as_u64().is_some() => n.to_string(),
        other => return Err(bad(format!("\"move\": {other}: an object's name or its index"))),
    };
    Ok(Move { object, position: raw.position, orientation: raw.orientation, velocity: raw.velocity })
}
