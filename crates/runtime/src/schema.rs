//! The session schema as a JSON Schema, derived from the configuration types by `schemars`:
//! each setting's type, its range (`minimum`, `exclusiveMinimum`, `maximum`, ...), its unit
//! (`"unit"`), its help (`"description"`, from the doc comment) and its default (`"default"`,
//! the device's: `SessionConfig::schema`). A new setting is a field with its attributes; the
//! bindings, the CLI's help and the refusals all read it from here.
//!
//! `validate` is the one checker of those rules: it walks a schema beside a value (type,
//! range, `enum`, `const`, `required`, `additionalProperties`, `items`, `anyOf`/`oneOf`) and
//! refuses the first setting that breaks one as a `SettingError` naming its key path, the
//! value and the rule (`safety.overrun_fraction = 1.5: more than 0 and less than 1`). The
//! rules that depend on the device or on several settings stay in code
//! (`session::plan`), with the same error.
//!
//! One extension of the dialect: a number schema with `"nonfinite": true` also takes the
//! strings "NaN", "inf" and "-inf" (JSON has no such numbers; `config::nonfinite`), and its
//! range then applies to the number they stand for. Every other number must be finite.

use rcube_model::{shown, SettingError};
use schemars::generate::SchemaSettings;
use schemars::{JsonSchema, Schema, SchemaGenerator};
use serde::Serialize;
use serde_json::{json, Map, Value};

/// The schema of `T`, every subschema inline (no `$ref`), as JSON.
pub fn of<T: JsonSchema>() -> Value {
    let gen = SchemaSettings::draft2020_12().with(|s| s.inline_subschemas = true).into_generator();
    gen.into_root_schema_for::<T>().to_value()
}

/// `x` checked against its own type's schema (keys relative to it: `max_force`, not
/// `safety.max_force`; `SettingError::at` prefixes them).
pub fn check<T: JsonSchema + Serialize>(x: &T) -> Result<(), SettingError> {
    validate(&of::<T>(), &serde_json::to_value(x).expect("a configuration serialises"))
}

/// The schema of a number that may be non-finite (`config::nonfinite`).
pub fn nonfinite(_: &mut SchemaGenerator) -> Schema {
    schemars::json_schema!({"type": "number", "nonfinite": true})
}

/// The same for an optional three-vector.
pub fn nonfinite_vec3(_: &mut SchemaGenerator) -> Schema {
    schemars::json_schema!({
        "type": ["array", "null"],
        "items": {"type": "number", "nonfinite": true},
        "minItems": 3,
        "maxItems": 3,
    })
}

/// Every item of an array schema more than 0 (a `transform` for arrays of positive numbers).
pub fn positive_items(schema: &mut Schema) {
    if let Some(items) = schema.get_mut("items").and_then(Value::as_object_mut) {
        items.insert("exclusiveMinimum".into(), json!(0));
    }
}

/// Each property's `"default"` set from `defaults` (a whole configuration as JSON), through
/// nested objects and into the variants of a one-of whose keys the default's value has.
pub fn fill_defaults(schema: &mut Value, defaults: &Value) {
    let Some(obj) = schema.as_object_mut() else { return };
    if let (Some(Value::Object(props)), Value::Object(d)) = (obj.get_mut("properties"), defaults) {
        for (k, sub) in props.iter_mut() {
            if let Some(v) = d.get(k) {
                if let Some(s) = sub.as_object_mut() {
                    s.insert("default".into(), v.clone());
                }
                fill_defaults(sub, v);
            }
        }
    }
    for key in ["anyOf", "oneOf"] {
        if let Some(Value::Array(variants)) = obj.get_mut(key) {
            for variant in variants {
                let fits = match (variant.get("properties").and_then(Value::as_object), defaults) {
                    (Some(p), Value::Object(d)) => d.keys().all(|k| p.contains_key(k)) && consts_match(variant, d),
                    _ => false,
                };
                if fits {
                    fill_defaults(variant, defaults);
                }
            }
        }
    }
}

/// A variant's `const` properties (a tag such as `method`) all equal in `d`.
fn consts_match(variant: &Value, d: &Map<String, Value>) -> bool {
    variant["properties"]
        .as_object()
        .is_none_or(|p| p.iter().all(|(k, s)| s.get("const").is_none_or(|c| d.get(k).is_none_or(|v| v == c))))
}

/// The first rule of `schema` that `value` breaks, with its key path.
pub fn validate(schema: &Value, value: &Value) -> Result<(), SettingError> {
    walk(schema, value, "", None)
}

pub use rcube_hal::settings::show;

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn refuse(path: &str, value: &Value, rule: impl Into<String>) -> SettingError {
    SettingError::new(if path.is_empty() { "(the configuration)" } else { path }, show(value), rule)
}

/// The number a value stands for, where the schema takes non-finite words.
fn number(value: &Value, nonfinite: bool) -> Option<f64> {
    match value {
        Value::Number(n) => n.as_f64(),
        Value::String(w) if nonfinite => match w.as_str() {
            "NaN" | "nan" => Some(f64::NAN),
            "inf" | "Infinity" => Some(f64::INFINITY),
            "-inf" | "-Infinity" => Some(f64::NEG_INFINITY),
            _ => None,
        },
        _ => None,
    }
}

fn types(schema: &Value) -> Vec<&str> {
    match schema.get("type") {
        Some(Value::String(t)) => vec![t.as_str()],
        Some(Value::Array(ts)) => ts.iter().filter_map(Value::as_str).collect(),
        _ => Vec::new(),
    }
}

fn has_type(schema: &Value, value: &Value, t: &str) -> bool {
    match t {
        "null" => value.is_null(),
        "boolean" => value.is_boolean(),
        "string" => value.is_string(),
        "object" => value.is_object(),
        "array" => value.is_array(),
        "integer" => value.as_i64().is_some() || value.as_u64().is_some(),
        "number" => number(value, schema.get("nonfinite") == Some(&Value::Bool(true))).is_some(),
        _ => true,
    }
}

/// What a schema takes, in words ("a number", "true or false", "a list of 3 numbers", ...).
pub fn describe(schema: &Value) -> String {
    if let Some(c) = schema.get("const") {
        return c.to_string();
    }
    if let Some(Value::Array(e)) = schema.get("enum") {
        return format!(
            "one of {}",
            e.iter().map(|v| v.as_str().map_or(v.to_string(), str::to_string)).collect::<Vec<_>>().join(", ")
        );
    }
    for key in ["anyOf", "oneOf"] {
        if let Some(Value::Array(vs)) = schema.get(key) {
            return vs.iter().map(describe).collect::<Vec<_>>().join(" or ");
        }
    }
    let words: Vec<String> = types(schema)
        .into_iter()
        .map(|t| match t {
            "null" => "null".to_string(),
            "boolean" => "true or false".to_string(),
            "string" => "a string".to_string(),
            "integer" => "a whole number".to_string(),
            "number" => "a finite number".to_string(),
            "array" => {
                let item = schema.get("items").map_or_else(|| "values".into(), plural);
                match (schema.get("minItems").and_then(Value::as_u64), schema.get("maxItems").and_then(Value::as_u64)) {
                    (Some(a), Some(b)) if a == b => format!("a list of {a} {item}"),
                    _ => format!("a list of {item}"),
                }
            }
            "object" => {
                let props = schema.get("properties").and_then(Value::as_object);
                // A variant tagged by a constant (`{method: "foaw", ...}`) is named by its tag.
                let tag = props.and_then(|p| p.iter().find_map(|(k, v)| v.get("const").map(|c| format!("{k}: {c}"))));
                match (tag, schema.get("required").and_then(Value::as_array)) {
                    (Some(tag), _) => format!("{{{tag}, ...}}"),
                    (None, Some(r)) if r.len() == 1 && props.is_some_and(|p| p.len() == 1) => {
                        format!("{{{}: ...}}", r[0].as_str().unwrap_or("?"))
                    }
                    _ => "a table of settings".to_string(),
                }
            }
            other => other.to_string(),
        })
        .collect();
    if words.is_empty() {
        "anything".into()
    } else {
        words.join(" or ")
    }
}

/// What a list of items of this schema holds, in words ("numbers", "tables of settings").
fn plural(item: &Value) -> String {
    let ts = types(item);
    match ts.first().copied() {
        Some("number") => "numbers".into(),
        Some("integer") => "whole numbers".into(),
        Some("string") => "strings".into(),
        Some("boolean") => "true or false values".into(),
        Some("object") => "tables of settings".into(),
        _ => "values".into(),
    }
}

/// The range of a number schema in words ("more than 0 and at most 60 s"); None without one.
pub fn range_rule(schema: &Value, unit: Option<&str>) -> Option<String> {
    // Whole numbers in full (a count's ±2147483648), others as `shown` writes them.
    let f = |k: &str| schema.get(k).map(|v| v.as_i64().map_or_else(|| v.as_f64().map(shown), |i| Some(i.to_string())));
    let mut parts = Vec::new();
    if let Some(Some(m)) = f("exclusiveMinimum") {
        parts.push(format!("more than {m}"));
    } else if let Some(Some(m)) = f("minimum") {
        parts.push(format!("at least {m}"));
    }
    if let Some(Some(m)) = f("exclusiveMaximum") {
        parts.push(format!("less than {m}"));
    } else if let Some(Some(m)) = f("maximum") {
        parts.push(format!("at most {m}"));
    }
    if parts.is_empty() {
        return None;
    }
    let mut rule = parts.join(" and ");
    if let Some(u) = unit {
        rule = format!("{rule} {u}");
    }
    Some(rule)
}

/// Whether `value` is an object that names this variant: every key it requires is there, and
/// every tag (a `const` property) it gives matches.
fn names(variant: &Value, value: &Value) -> bool {
    let Value::Object(entries) = value else { return false };
    let required = variant.get("required").and_then(Value::as_array);
    required.is_some_and(|r| !r.is_empty() && r.iter().filter_map(Value::as_str).all(|k| entries.contains_key(k)))
        && consts_match(variant, entries)
}

fn walk(schema: &Value, value: &Value, path: &str, unit: Option<&str>) -> Result<(), SettingError> {
    let schema = match schema {
        Value::Bool(true) => return Ok(()),
        Value::Bool(false) => return Err(refuse(path, value, "not a setting")),
        s => s,
    };
    let unit = schema.get("unit").and_then(Value::as_str).or(unit);
    for key in ["anyOf", "oneOf"] {
        if let Some(Value::Array(variants)) = schema.get(key) {
            // The variant that fits; else the refusal of the one the value names (its keys
            // and tags: `{"twin": ...}`, `{"method": "foaw", ...}`), or of the only one.
            let candidates: Vec<&Value> = variants.iter().filter(|v| types(v) != ["null"] || value.is_null()).collect();
            if candidates.iter().any(|v| walk(v, value, path, unit).is_ok()) {
                return Ok(());
            }
            let named: Vec<&Value> = candidates.iter().copied().filter(|v| names(v, value)).collect();
            return Err(match (named.as_slice(), candidates.as_slice()) {
                ([v], _) | (_, [v]) => walk(v, value, path, unit).expect_err("refused above"),
                _ => refuse(path, value, format!("must be {}", describe(schema))),
            });
        }
    }
    if let Some(c) = schema.get("const") {
        if value != c {
            return Err(refuse(path, value, format!("must be {c}")));
        }
    }
    if let Some(Value::Array(allowed)) = schema.get("enum") {
        if !allowed.contains(value) {
            return Err(refuse(path, value, format!("must be {}", describe(schema))));
        }
    }
    let ts = types(schema);
    if !ts.is_empty() && !ts.iter().any(|t| has_type(schema, value, t)) {
        let mut why = format!("must be {}", describe(schema));
        // 1e2 or 100.0 is shown as 100: say why that is not taken for one.
        if ts.contains(&"integer") && value.as_f64().is_some_and(|x| x.abs() < 9.0e15 && x.fract() == 0.0) {
            why.push_str(", written without a decimal point or an exponent");
        }
        return Err(refuse(path, value, why));
    }
    if let (Value::String(text), Some(min)) = (value, schema.get("minLength").and_then(Value::as_u64)) {
        if (text.chars().count() as u64) < min {
            return Err(refuse(
                path,
                value,
                if min == 1 { "must not be empty".to_string() } else { format!("at least {min} characters") },
            ));
        }
    }
    let nonfinite = schema.get("nonfinite") == Some(&Value::Bool(true));
    if ts.iter().any(|t| *t == "number" || *t == "integer") {
        if let Some(x) = number(value, nonfinite) {
            let rule = || range_rule(schema, unit).unwrap_or_else(|| "must be a number".into());
            let f = |k: &str| schema.get(k).and_then(Value::as_f64);
            let ranged = ["minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"].iter().any(|k| schema.get(*k).is_some());
            let ok = !(x.is_nan() && ranged)
                && f("minimum").is_none_or(|m| x >= m)
                && f("exclusiveMinimum").is_none_or(|m| x > m)
                && f("maximum").is_none_or(|m| x <= m)
                && f("exclusiveMaximum").is_none_or(|m| x < m);
            if !ok {
                return Err(refuse(path, value, rule()));
            }
        }
    }
    if let Value::Array(items) = value {
        let n = items.len() as u64;
        let count = |k: &str| schema.get(k).and_then(Value::as_u64);
        if count("minItems").is_some_and(|m| n < m) || count("maxItems").is_some_and(|m| n > m) {
            return Err(refuse(path, value, format!("must be {}", describe(schema))));
        }
        let prefix = schema.get("prefixItems").and_then(Value::as_array);
        for (i, item) in items.iter().enumerate() {
            let sub = prefix.and_then(|p| p.get(i)).or_else(|| schema.get("items"));
            if let Some(sub) = sub {
                walk(sub, item, &format!("{path}[{i}]"), unit)?;
            }
        }
    }
    if let Value::Object(entries) = value {
        let props = schema.get("properties").and_then(Value::as_object);
        if let Some(Value::Array(required)) = schema.get("required") {
            for r in required.iter().filter_map(Value::as_str) {
                if !entries.contains_key(r) {
                    return Err(SettingError::new(join(path, r), "(not given)", "required"));
                }
            }
        }
        for (k, v) in entries {
            match props.and_then(|p| p.get(k)) {
                Some(sub) => walk(sub, v, &join(path, k), None)?,
                None => match schema.get("additionalProperties") {
                    Some(Value::Bool(false)) => {
                        let known = props.map(|p| p.keys().cloned().collect::<Vec<_>>().join(", ")).unwrap_or_default();
                        return Err(refuse(&join(path, k), v, format!("unknown setting: use one of {known}")));
                    }
                    Some(sub @ Value::Object(_)) => walk(sub, v, &join(path, k), None)?,
                    _ => {}
                },
            }
        }
    }
    Ok(())
}
