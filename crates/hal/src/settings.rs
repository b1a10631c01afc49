//! A backend's settings as JSON: read into its own type with a refusal that names the key
//! path and the value, as every session setting's refusal does.

use rcube_model::{shown, SettingError};
use serde::de::DeserializeOwned;
use serde_json::Value;

/// `settings` read as `T`; a refusal names the key path in them (`hand`, `faults.x.t`), the
/// value there and the rule (`SettingError::at` puts it under its parent).
pub fn read<T: DeserializeOwned>(settings: &Value) -> Result<T, SettingError> {
    serde_path_to_error::deserialize(settings).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        let value = value_at(settings, &path).map_or_else(|| "?".to_string(), show);
        SettingError::new(path, value, e.into_inner().to_string())
    })
}

/// The value at a serde key path (`a.b[2].c`) in `v`.
pub fn value_at<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    let mut at = v;
    for part in path.split('.').filter(|p| !p.is_empty() && *p != "?") {
        let (key, indices) = part.split_once('[').map_or((part, ""), |(k, rest)| (k, rest));
        if !key.is_empty() {
            at = at.get(key)?;
        }
        for i in indices.split('[').filter(|s| !s.is_empty()) {
            at = at.get(i.trim_end_matches(']').parse::<usize>().ok()?)?;
        }
    }
    Some(at)
}

/// A value as a refusal shows it: numbers as `shown` writes them, the strings that stand for
/// non-finite numbers bare, anything long cut at 80 characters.
pub fn show(v: &Value) -> String {
    match v {
        Value::String(w) if matches!(w.as_str(), "NaN" | "nan" | "inf" | "Infinity" | "-inf" | "-Infinity") => w.clone(),
        Value::Number(n) if n.is_f64() => shown(n.as_f64().unwrap_or(f64::NAN)),
        Value::Array(a) if a.iter().all(Value::is_number) && a.len() <= 8 => {
            format!("[{}]", a.iter().map(show).collect::<Vec<_>>().join(", "))
        }
        _ => {
            let s = v.to_string();
            if s.chars().count() > 80 {
                format!("{}…", s.chars().take(77).collect::<String>())
            } else {
                s
            }
        }
    }
}
