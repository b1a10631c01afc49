//! Errors of the model crate: every message names the file, field, leg or point at fault.

use thiserror::Error;

/// A device description that cannot be used. Messages name the field as written in the
/// device file (e.g. `leg2.m4_g`) with its value in the file's units.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum DeviceError {
    #[error("{path}: {source}")]
    InFile { path: String, source: Box<DeviceError> },
    #[error("cannot read the device file: {0}")]
    Io(String),
    #[error("{0}")]
    Syntax(String),
    #[error("format_version = {found} is not supported: this rcube reads format_version = {supported}")]
    Version { found: String, supported: u32 },
    #[error("{field}: missing (give it in [{table}])")]
    Missing { field: String, table: String },
    #[error("{field} = {value}: must be a finite number")]
    NotFinite { field: String, value: f64 },
    #[error("{field} = {value}: must be positive")]
    NotPositive { field: String, value: f64 },
    #[error("{field} = {value}: {reason}")]
    Invalid { field: String, value: String, reason: String },
    #[error(
        "leg {leg}: the crank cannot reach the workspace: workspace_mm = {side_mm} needs \
         l1_mm > {min_l1_mm} (eq. 2: W = 2 l1 sin(θ_T/2) with θ_T/2 < 90°), got l1_mm = {l1_mm}"
    )]
    Unreachable { leg: usize, side_mm: f64, l1_mm: f64, min_l1_mm: f64 },
    #[error(
        "leg {leg}: |p_{leg}5 − p_{leg}3| = {dist_mm:.3} mm at the workspace point \
         ({x_mm:.3}, {y_mm:.3}, {z_mm:.3}) mm (R frame) is {side} the leg's singular radius \
         {radius_mm:.3} mm (allowed band ({lo_mm:.3}, {hi_mm:.3}) mm less the margin \
         singularity_margin_mm = {margin_mm}); over the workspace it spans {min_mm:.3}..{max_mm:.3} mm"
    )]
    LegBand {
        leg: usize,
        dist_mm: f64,
        x_mm: f64,
        y_mm: f64,
        z_mm: f64,
        side: &'static str,
        radius_mm: f64,
        lo_mm: f64,
        hi_mm: f64,
        margin_mm: f64,
        min_mm: f64,
        max_mm: f64,
    },
}

/// A state the model cannot evaluate (outside the joint limits, a non-finite input, ...).
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ModelError {
    #[error(
        "point ({x_mm:.6}, {y_mm:.6}, {z_mm:.6}) mm (R frame) is outside the workspace: its \
         U{axis} coordinate {value_mm:.6} mm is not in [{lo_mm:.6}, {hi_mm:.6}] mm \
         (leg {axis} joint limit ±{limit_deg:.4}°)"
    )]
    OutsideWorkspace { axis: usize, x_mm: f64, y_mm: f64, z_mm: f64, value_mm: f64, lo_mm: f64, hi_mm: f64, limit_deg: f64 },
    #[error("{what} is not finite: {value}")]
    NotFinite { what: &'static str, value: f64 },
    #[error(
        "leg {leg} cannot be assembled: |p_{leg}5 − p_{leg}3| = {dist_mm:.3} mm is outside its \
         reach ({lo_mm:.3}, {hi_mm:.3}) mm"
    )]
    LegOutOfReach { leg: usize, dist_mm: f64, lo_mm: f64, hi_mm: f64 },
    #[error("joint velocity is undefined at θ_{axis} = ±90° (cos θ = 0, singular Jacobian)")]
    Singular { axis: usize },
}

/// A setting refused: its key path as the schema writes it (`safety.max_force`,
/// `schedule[2].scene`), the value given, as written, and the rule it breaks
/// (`at most 12 N`). Every crate above the model refuses a setting with this one type, so
/// that the key is never lost on the way to the user.
#[derive(Clone, Debug, Error, PartialEq, Eq)]
#[error("{key} = {value}: {rule}")]
pub struct SettingError {
    pub key: String,
    pub value: String,
    pub rule: String,
}

impl SettingError {
    pub fn new(key: impl Into<String>, value: impl std::fmt::Display, rule: impl Into<String>) -> SettingError {
        SettingError { key: key.into(), value: value.to_string(), rule: rule.into() }
    }

    /// The same refusal under a parent key: `at("safety")` makes `max_force` `safety.max_force`
    /// (an index such as `[2]` is joined without a dot).
    pub fn at(mut self, parent: &str) -> SettingError {
        self.key = if self.key.is_empty() {
            parent.to_string()
        } else if self.key.starts_with('[') {
            format!("{parent}{}", self.key)
        } else {
            format!("{parent}.{}", self.key)
        };
        self
    }
}

/// A number as a message shows it: in scientific form where the plain one would be very long
/// or all zeros (1e308 in full would fill the screen).
pub fn shown(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Whether a name a file gives (a device's, a scene's) can be printed as it is: at most `most`
/// characters, no control characters (terminal codes) and no marks that reorder text as a
/// terminal shows it (U+061C, U+200E/F, U+202A..E, U+2066..9).
pub fn printable(s: &str, most: usize) -> bool {
    let reorders =
        |c: char| matches!(c, '\u{061c}' | '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}');
    s.chars().count() <= most && !s.chars().any(|c| c.is_control() || reorders(c))
}
