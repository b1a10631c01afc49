//! What each tick reports (a plain `Copy` record pushed into an SPSC ring for the recording
//! thread) and the timing statistics the loop keeps without allocating.
//!
//! The record's layout is written once, in `tick_record!`: the struct, its column table
//! (`TickRecord::COLUMNS`: name, width, integer or float, doc), the recording's JSON columns,
//! the bindings' arrays and the playback's parser are all generated from that one list.

use serde_json::{Map, Value};

/// One column of the record: a scalar or a fixed-size array of integers or floats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Column {
    pub name: &'static str,
    /// Values per tick (1 for a scalar).
    pub width: usize,
    /// Stored as integers (i64) rather than floats.
    pub integer: bool,
    pub doc: &'static str,
}

/// A record's columns, gathered over many ticks, flattened row-major.
#[derive(Clone, Debug, PartialEq)]
pub enum ColumnData {
    Float(Vec<f64>),
    Integer(Vec<i64>),
}

/// A value a column holds: how wide it is, how it flattens and how it reads back from JSON.
pub trait Cell: Copy + Default {
    const WIDTH: usize;
    const INTEGER: bool;
    fn push_to(&self, out: &mut ColumnData);
    fn to_json(&self) -> Value;
    /// From a recording's JSON: a JSON null (how a NaN is written) reads as NaN; an integer
    /// column's missing value as 0.
    fn from_json(v: &Value) -> Self;
}

fn f64_of(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

impl Cell for f64 {
    const WIDTH: usize = 1;
    const INTEGER: bool = false;
    fn push_to(&self, out: &mut ColumnData) {
        if let ColumnData::Float(v) = out {
            v.push(*self)
        }
    }
    fn to_json(&self) -> Value {
        serde_json::json!(self)
    }
    fn from_json(v: &Value) -> f64 {
        f64_of(v)
    }
}

macro_rules! integer_cell {
    ($t:ty) => {
        impl Cell for $t {
            const WIDTH: usize = 1;
            const INTEGER: bool = true;
            fn push_to(&self, out: &mut ColumnData) {
                if let ColumnData::Integer(v) = out {
                    v.push(*self as i64)
                }
            }
            fn to_json(&self) -> Value {
                serde_json::json!(self)
            }
            fn from_json(v: &Value) -> $t {
                v.as_i64().and_then(|x| <$t>::try_from(x).ok()).unwrap_or(0)
            }
        }
    };
}
integer_cell!(u64);
integer_cell!(u32);
integer_cell!(i64);

impl<T: Cell, const N: usize> Cell for [T; N]
where
    [T; N]: Default,
{
    const WIDTH: usize = N * T::WIDTH;
    const INTEGER: bool = T::INTEGER;
    fn push_to(&self, out: &mut ColumnData) {
        for x in self {
            x.push_to(out);
        }
    }
    fn to_json(&self) -> Value {
        Value::Array(self.iter().map(Cell::to_json).collect())
    }
    fn from_json(v: &Value) -> [T; N] {
        std::array::from_fn(|i| T::from_json(&v[i]))
    }
}

macro_rules! tick_record {
    ($(#[doc = $doc:literal])* pub struct $name:ident { $( $(#[doc = $fdoc:literal])+ pub $field:ident : $ty:ty, )* }) => {
        $(#[doc = $doc])*
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct $name { $( $(#[doc = $fdoc])+ pub $field: $ty, )* }

        impl $name {
            /// The columns, in the order of the struct.
            pub const COLUMNS: &'static [Column] = &[$(Column {
                name: stringify!($field),
                width: <$ty as Cell>::WIDTH,
                integer: <$ty as Cell>::INTEGER,
                doc: concat!($($fdoc),+),
            }),*];

            /// A batch as JSON columns: {"tick": [...], "theta": [[..3..], ...], ...}.
            pub fn batch_json(batch: &[$name]) -> Value {
                let mut m = Map::new();
                $( m.insert(stringify!($field).to_string(), Value::Array(batch.iter().map(|r| r.$field.to_json()).collect())); )*
                Value::Object(m)
            }

            /// One record as a JSON object of its columns: {"tick": 7, "theta": [..3..], ...}.
            pub fn row_json(&self) -> Value {
                let mut m = Map::new();
                $( m.insert(stringify!($field).to_string(), self.$field.to_json()); )*
                Value::Object(m)
            }

            /// Read back a batch of `batch_json`; a column left out reads as NaN / 0.
            pub fn from_batch_json(v: &Value) -> Vec<$name> {
                let n = v["tick"].as_array().map(Vec::len).unwrap_or(0);
                (0..n).map(|k| $name { $( $field: <$ty as Cell>::from_json(&v[stringify!($field)][k]), )* }).collect()
            }

            /// Every column over `recs`, flattened row-major, in the order of `COLUMNS`.
            pub fn columns(recs: &[$name]) -> Vec<(Column, ColumnData)> {
                let mut out = Vec::with_capacity(Self::COLUMNS.len());
                let mut i = 0;
                $(
                    let c = Self::COLUMNS[i];
                    let mut data = if c.integer {
                        ColumnData::Integer(Vec::with_capacity(recs.len() * c.width))
                    } else {
                        ColumnData::Float(Vec::with_capacity(recs.len() * c.width))
                    };
                    for r in recs {
                        r.$field.push_to(&mut data);
                    }
                    out.push((c, data));
                    i += 1;
                )*
                let _ = i;
                out
            }
        }
    };
}

tick_record! {
    /// One tick of the servo loop. Positions in W are absolute (m); forces are those the device
    /// applies to the hand (N); times in session seconds.
    pub struct TickRecord {
        /// Tick number.
        pub tick: u64,
        /// When the tick was scheduled to start (s).
        pub scheduled: f64,
        /// How late it started (s).
        pub lateness: f64,
        /// From tick start to torque written, the twin's step included (s).
        pub compute: f64,
        /// Sensor time of the reading (s).
        pub time: f64,
        /// Raw encoder counts.
        pub counts: [i64; 3],
        /// The motors' hall states (0..5); −1 without hall sensors.
        pub halls: [i64; 3],
        /// Actuator angles from the encoders (rad).
        pub theta: [f64; 3],
        /// Filtered joint velocity (rad/s).
        pub dtheta: [f64; 3],
        /// Handle position, W, absolute (m).
        pub pos_w: [f64; 3],
        /// Handle velocity, W (m/s).
        pub vel_w: [f64; 3],
        /// The controller's force before safety, W (N).
        pub force_cmd_w: [f64; 3],
        /// The force applied to the hand after safety, W (N).
        pub force_w: [f64; 3],
        /// Motor torques written (N·m).
        pub torque: [f64; 3],
        /// Wrist potentiometer readings (device units).
        pub pots: [f64; 3],
        /// Wrist joint angles (rad).
        pub wrist_q: [f64; 3],
        /// Handle orientation in W as a quaternion (w, x, y, z).
        pub quat: [f64; 4],
        /// Safety: the scene force's scale: 0 until it engaged at start-up (`start_force`), then 1
        /// (less in an operator's stop's ramp).
        pub force_scale: f64,
        /// Safety: the external force's scale (its ramp-in and watchdog), 0..1.
        pub external_scale: f64,
        /// Safety: the torque scale to the motor limits, 0..1.
        pub torque_scale: f64,
        /// Bits of the faults raised so far.
        pub fault_bits: u32,
        /// Bits of the faults latched now (a client's `clear` lifts the clearable ones).
        pub latched_faults: u32,
        /// The handle's buttons pressed (bit k: button k + 1).
        pub buttons: u32,
        /// The presence switch: 1 closed, 0 open, −1 no switch.
        pub presence: i64,
        /// The operating state: 0 DISABLED, 1 ENABLED, 2 PAUSED, 3 FAULT.
        pub state: u32,
        /// The deepest contact's proxy on its surface, W, absolute (m): the handle's position
        /// without contact; NaN when no scene is rendered (a command fault) and in a recording
        /// from before this column.
        pub proxy_w: [f64; 3],
        /// How deep the handle is below that surface (m), 0 without contact.
        pub penetration: f64,
        /// How many of the scene's objects the handle touches.
        pub contacts: u32,
        /// The motors' winding temperatures the thermal model estimates (°C); NaN without a
        /// thermal model and in a recording from before this column.
        pub winding_temp: [f64; 3],
        /// The per-motor torque limits in force (N·m): the configured limit, lowered by the
        /// thermal derating as the windings heat.
        pub torque_limit: [f64; 3],
    }
}

/// A fixed-bin histogram of durations: 0.1 µs bins up to 2 ms, then one overflow bin.
#[derive(Clone, Debug)]
pub struct Histogram {
    bins: Vec<u32>,
    count: u64,
    max: f64,
    sum: f64,
}

const BIN: f64 = 1e-7;
const BINS: usize = 20_000;

impl Default for Histogram {
    fn default() -> Self {
        Histogram::new()
    }
}

impl Histogram {
    /// Allocates its bins once, before the loop starts.
    pub fn new() -> Histogram {
        Histogram { bins: vec![0; BINS + 1], count: 0, max: 0.0, sum: 0.0 }
    }

    #[inline]
    pub fn add(&mut self, seconds: f64) {
        let s = seconds.max(0.0);
        let k = ((s / BIN) as usize).min(BINS);
        self.bins[k] += 1;
        self.count += 1;
        self.sum += s;
        if s > self.max {
            self.max = s;
        }
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    pub fn max(&self) -> f64 {
        self.max
    }

    pub fn mean(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum / self.count as f64
        }
    }

    /// The q-quantile (0..1), to the bin's upper edge (s); the maximum for the overflow bin.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let target = (q * self.count as f64).ceil().max(1.0) as u64;
        let mut seen = 0u64;
        for (k, &n) in self.bins.iter().enumerate() {
            seen += n as u64;
            if seen >= target {
                return if k == BINS { self.max } else { ((k + 1) as f64 * BIN).min(self.max) };
            }
        }
        self.max
    }
}
