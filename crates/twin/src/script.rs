//! A hand script: the hand's motion (`hand::Motion`) and what its fingers do with the handle's
//! digital inputs: buttons pressed over time intervals and the presence (deadman) switch, held
//! unless the script says otherwise. Written `push:depth=0.01,press=1@2.5-3.0,press=2@4-4.5`,
//! or a CSV file whose header may add `button1`..`button32` and `presence` columns.

use std::fmt;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::hand::{HandScriptError, Motion};

/// The most buttons a handle carries (a bit each in the button mask).
pub const MAX_BUTTONS: u32 = 32;

/// Button `button` (from 1) held down from `from` to `to` (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Press {
    pub button: u32,
    pub from: f64,
    pub to: f64,
}

/// The inputs a CSV script sets per row, held until the next row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InputRows {
    /// The button mask of each row (bit k: button k + 1), when the file has button columns.
    pub buttons: Option<Vec<u32>>,
    /// The presence switch of each row, when the file has a `presence` column.
    pub presence: Option<Vec<bool>>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct HandScript {
    pub motion: Motion,
    pub presses: Vec<Press>,
    /// Whether the hand holds the presence switch at all (`presence=0`: never), and the
    /// intervals it lets go (`release=2.0-2.5`).
    pub presence: bool,
    pub releases: Vec<(f64, f64)>,
    pub rows: InputRows,
}

impl Default for HandScript {
    fn default() -> Self {
        HandScript::from(Motion::Free)
    }
}

impl From<Motion> for HandScript {
    fn from(motion: Motion) -> HandScript {
        HandScript { motion, presses: Vec::new(), presence: true, releases: Vec::new(), rows: InputRows::default() }
    }
}

/// `A-B` (s): finite, 0 ≤ A < B.
fn interval(text: &str, what: &str, spec: &str) -> Result<(f64, f64), HandScriptError> {
    let bad = || HandScriptError(format!("hand script {spec:?}: {what}: {text:?} is not an interval FROM-TO (s)"));
    let (a, b) = text.split_once('-').ok_or_else(bad)?;
    let (a, b): (f64, f64) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
    if !(a.is_finite() && b.is_finite() && a >= 0.0 && b > a) {
        return Err(HandScriptError(format!(
            "hand script {spec:?}: {what}: interval {a}-{b} s must be finite with 0 ≤ from < to"
        )));
    }
    Ok((a, b))
}

impl HandScript {
    pub const NAMES: [&'static str; 7] = Motion::NAMES;

    /// Parse `NAME[:key=value,...]`, e.g. `push:depth=0.015,hold=2,press=1@2.5-3.0` or
    /// `sine:axis=z,amplitude=0.01,freq=2`, or the path of a CSV file (`FILE.csv[:press=...]`).
    /// Lengths in m, times in s. Besides the motion's own keys, any script takes `press=B@FROM-TO`
    /// (button B, from 1, held over the interval; repeat it for more), `release=FROM-TO` (the
    /// hand lets go of the presence switch; repeatable) and `presence=0` (it never holds it).
    pub fn parse(spec: &str) -> Result<HandScript, HandScriptError> {
        let (name, args) = spec.split_once(':').unwrap_or((spec, ""));
        let mut kv: Vec<(String, String)> = Vec::new();
        let (mut presses, mut releases, mut presence) = (Vec::new(), Vec::new(), None);
        for item in args.split(',').filter(|s| !s.is_empty()) {
            let (k, v) = item
                .split_once('=')
                .ok_or_else(|| HandScriptError(format!("hand script {spec:?}: {item:?} is not key=value")))?;
            let (k, v) = (k.trim(), v.trim());
            match k {
                "press" => {
                    let bad = || HandScriptError(format!("hand script {spec:?}: press={v} is not BUTTON@FROM-TO"));
                    let (b, iv) = v.split_once('@').ok_or_else(bad)?;
                    let button: u32 = b.trim().parse().map_err(|_| bad())?;
                    if !(1..=MAX_BUTTONS).contains(&button) {
                        return Err(HandScriptError(format!(
                            "hand script {spec:?}: press={v}: button {button} must be from 1 to {MAX_BUTTONS}"
                        )));
                    }
                    let (from, to) = interval(iv, &format!("press={v}"), spec)?;
                    presses.push(Press { button, from, to });
                }
                "release" => releases.push(interval(v, &format!("release={v}"), spec)?),
                "presence" => {
                    if presence.is_some() {
                        return Err(HandScriptError(format!("hand script {spec:?}: presence given twice")));
                    }
                    presence = Some(match v {
                        "1" => true,
                        "0" => false,
                        _ => return Err(HandScriptError(format!("hand script {spec:?}: presence={v} must be 0 or 1"))),
                    });
                }
                _ => {
                    if kv.iter().any(|(seen, _)| seen == k) {
                        return Err(HandScriptError(format!("hand script {spec:?}: {k} given twice")));
                    }
                    kv.push((k.to_string(), v.to_string()));
                }
            }
        }
        let (motion, rows) = if name.ends_with(".csv") {
            if let Some((k, _)) = kv.first() {
                return Err(HandScriptError(format!("hand script {spec:?}: unknown parameter {k:?} for a CSV hand")));
            }
            let text = std::fs::read_to_string(name).map_err(|e| HandScriptError(format!("{name}: {e}")))?;
            read_csv(&text, name)?
        } else {
            (Motion::parse(name, &kv, spec)?, InputRows::default())
        };
        Ok(HandScript { motion, presses, presence: presence.unwrap_or(true), releases, rows })
    }

    /// A CSV script of `t,x,y,z` rows (s, m; times increasing). A header line is allowed, and
    /// with one the file may add `button1`..`button32` and `presence` columns (0 or 1 per row,
    /// held until the next row).
    pub fn from_csv_str(text: &str, origin: &str) -> Result<HandScript, HandScriptError> {
        let (motion, rows) = read_csv(text, origin)?;
        Ok(HandScript { rows, ..HandScript::from(motion) })
    }

    /// Target position and velocity at time t (world frame, relative to the workspace
    /// centre), or None when no hand holds the handle.
    pub fn target(&self, t: f64) -> Option<([f64; 3], [f64; 3])> {
        self.motion.target(t)
    }

    /// The button mask (bit k: button k + 1) and the presence switch at time t.
    pub fn inputs(&self, t: f64) -> (u32, bool) {
        let row = match &self.motion {
            Motion::Csv { t: ts, .. } => Some(ts.partition_point(|&x| x <= t).saturating_sub(1)),
            _ => None,
        };
        let mut mask = self.presses.iter().filter(|p| p.from <= t && t < p.to).fold(0u32, |m, p| m | 1 << (p.button - 1));
        if let (Some(k), Some(b)) = (row, &self.rows.buttons) {
            mask |= b[k];
        }
        let mut held = self.presence && !self.releases.iter().any(|&(a, b)| a <= t && t < b);
        if let (Some(k), Some(p)) = (row, &self.rows.presence) {
            held &= p[k];
        }
        (mask, held)
    }

    /// The highest button the script presses (0: none), to check against the device's.
    pub fn highest_button(&self) -> u32 {
        let rows = self.rows.buttons.iter().flatten().fold(0u32, |m, b| m | b);
        let from_rows = if rows == 0 { 0 } else { 32 - rows.leading_zeros() };
        self.presses.iter().map(|p| p.button).fold(from_rows, u32::max)
    }

    /// The inputs' arguments as the spec writes them (`,press=1@2.5-3,...`).
    fn input_args(&self) -> String {
        let mut out = String::new();
        for p in &self.presses {
            out += &format!(",press={}@{}-{}", p.button, p.from, p.to);
        }
        for (a, b) in &self.releases {
            out += &format!(",release={a}-{b}");
        }
        if !self.presence {
            out += ",presence=0";
        }
        out
    }
}

/// The canonical spec, which `HandScript::parse` reads back to the same script.
impl fmt::Display for HandScript {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let args = self.input_args();
        let motion = self.motion.to_string();
        if args.is_empty() {
            write!(f, "{motion}")
        } else if motion.contains(':') {
            write!(f, "{motion}{args}")
        } else {
            write!(f, "{motion}:{}", &args[1..])
        }
    }
}

fn read_csv(text: &str, origin: &str) -> Result<(Motion, InputRows), HandScriptError> {
    let mut t = Vec::new();
    let mut p = Vec::new();
    // Which extra column sets what: Some(k) a button (from 0), None the presence switch.
    let mut extra: Vec<Option<u32>> = Vec::new();
    let mut buttons: Vec<u32> = Vec::new();
    let mut presence: Vec<bool> = Vec::new();
    let mut header_seen = false;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        let nums: Result<Vec<f64>, _> = cols.iter().map(|c| c.parse::<f64>()).collect();
        let nums = match nums {
            Ok(v) => v,
            Err(_) if t.is_empty() && !header_seen => {
                header_seen = true;
                for name in cols.iter().skip(4) {
                    extra.push(match *name {
                        "presence" => None,
                        b => match b.strip_prefix("button").and_then(|k| k.parse::<u32>().ok()) {
                            Some(k) if (1..=MAX_BUTTONS).contains(&k) => Some(k - 1),
                            _ => {
                                return Err(HandScriptError(format!(
                                    "{origin}:{}: column {name:?}: the columns after t,x,y,z are button1..button{MAX_BUTTONS} and presence",
                                    n + 1
                                )))
                            }
                        },
                    });
                }
                continue;
            }
            Err(_) => return Err(HandScriptError(format!("{origin}:{}: expected numbers t,x,y,z, got {line:?}", n + 1))),
        };
        let want = 4 + extra.len();
        if nums.len() != want || nums.iter().any(|x| !x.is_finite()) {
            return Err(HandScriptError(format!("{origin}:{}: expected {want} finite numbers, got {line:?}", n + 1)));
        }
        if let Some(&last) = t.last() {
            if nums[0] <= last {
                return Err(HandScriptError(format!("{origin}:{}: time {} does not increase", n + 1, nums[0])));
            }
        }
        let (mut mask, mut held) = (0u32, true);
        for (col, x) in extra.iter().zip(&nums[4..]) {
            let on = match *x {
                0.0 => false,
                1.0 => true,
                _ => return Err(HandScriptError(format!("{origin}:{}: an input column holds {x}: 0 or 1", n + 1))),
            };
            match col {
                Some(k) => mask |= u32::from(on) << k,
                None => held = on,
            }
        }
        t.push(nums[0]);
        p.push([nums[1], nums[2], nums[3]]);
        buttons.push(mask);
        presence.push(held);
    }
    let has_buttons = extra.iter().any(Option::is_some);
    let has_presence = extra.iter().any(Option::is_none);
    let rows = InputRows { buttons: has_buttons.then_some(buttons), presence: has_presence.then_some(presence) };
    Ok((Motion::from_rows(t, p, origin)?, rows))
}

/// How a hand script is written in a session configuration: its spec (`push:depth=0.01`, a
/// CSV path), or a CSV's rows themselves (what a recording stores, so that it replays without
/// the file), with the spec's input arguments beside them.
#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum HandRepr {
    Spec(String),
    Rows {
        csv: CsvRows,
        #[serde(default, skip_serializing_if = "String::is_empty")]
        inputs: String,
    },
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CsvRows {
    t: Vec<f64>,
    p: Vec<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    buttons: Option<Vec<u32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    presence: Option<Vec<bool>>,
}

impl schemars::JsonSchema for HandScript {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "HandScript".into()
    }

    /// Its spec, or a CSV's rows (what a recording stores).
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({"anyOf": [{"type": "string"}, {"type": "object", "required": ["csv"]}]})
    }
}

impl Serialize for HandScript {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match &self.motion {
            Motion::Csv { t, p } => HandRepr::Rows {
                csv: CsvRows {
                    t: t.clone(),
                    p: p.clone(),
                    buttons: self.rows.buttons.clone(),
                    presence: self.rows.presence.clone(),
                },
                inputs: self.input_args().trim_start_matches(',').to_string(),
            }
            .serialize(s),
            _ => HandRepr::Spec(self.to_string()).serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for HandScript {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<HandScript, D::Error> {
        use serde::de::Error;
        let err = |e: HandScriptError| D::Error::custom(e);
        match HandRepr::deserialize(d)? {
            HandRepr::Spec(spec) => HandScript::parse(&spec).map_err(err),
            HandRepr::Rows { csv, inputs } => {
                let n = csv.t.len();
                let rows = InputRows { buttons: csv.buttons, presence: csv.presence };
                if rows.buttons.as_ref().is_some_and(|b| b.len() != n) || rows.presence.as_ref().is_some_and(|p| p.len() != n) {
                    return Err(D::Error::custom(format!("hand csv: {n} rows, but the input columns are not as long")));
                }
                let motion = Motion::from_rows(csv.t, csv.p, "hand csv").map_err(err)?;
                // The inputs' arguments, parsed on a motion that takes none.
                let parsed = HandScript::parse(&format!("free:{inputs}")).map_err(err)?;
                Ok(HandScript { motion, rows, ..parsed })
            }
        }
    }
}
