//! The ROS 2 message layouts the service speaks, each defined once here as a serde type and
//! encoded as ROS 2 does: the 4-byte encapsulation header of little-endian CDR (00 01 00 00),
//! then the fields in order, each aligned to its size from the body's start. A bridge
//! (rmw_zenoh, zenoh-bridge-ros2dds) then carries them as they are; the tests decode them with
//! an independent implementation (`rosbags`).

use byteorder::LittleEndian;
use serde::{Deserialize, Serialize};

/// The encapsulation header of a little-endian CDR payload.
pub const CDR_LE: [u8; 4] = [0, 1, 0, 0];

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// From seconds since the epoch (CLOCK_REALTIME), as ROS 2 stamps are.
    pub fn from_secs(t: f64) -> Time {
        let sec = t.floor();
        let nanosec = ((t - sec) * 1e9).round().min(999_999_999.0) as u32;
        Time { sec: sec as i32, nanosec }
    }

    pub fn secs(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl From<[f64; 3]> for Vector3 {
    fn from(v: [f64; 3]) -> Vector3 {
        Vector3 { x: v[0], y: v[1], z: v[2] }
    }
}

impl From<Vector3> for [f64; 3] {
    fn from(v: Vector3) -> [f64; 3] {
        [v.x, v.y, v.z]
    }
}

/// `geometry_msgs/msg/Quaternion` (x, y, z, w: ROS's order).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Quaternion {
        Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}

/// `geometry_msgs/msg/Pose` (its `position` is a `Point`: the same layout as `Vector3`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    pub header: Header,
    pub twist: Twist,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub force: Vector3,
    pub torque: Vector3,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    pub header: Header,
    pub wrench: Wrench,
}

/// `sensor_msgs/msg/JointState`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

/// `sensor_msgs/msg/Joy`: the handle's buttons (1 pressed), no axes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Joy {
    pub header: Header,
    pub axes: Vec<f32>,
    pub buttons: Vec<i32>,
}

/// `std_msgs/msg/String`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StringMsg {
    pub data: String,
}

/// `rcube_msgs/msg/OperatingState`: `crtk_msgs/msg/OperatingState`'s fields (header, state,
/// is_homed, is_busy) in its order, then the faults latched now, by name (docs/SERVICE.md).
/// A reader of the CRTK message reads the first four and leaves the list.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OperatingState {
    pub header: Header,
    pub state: String,
    pub is_homed: bool,
    pub is_busy: bool,
    pub faults: Vec<String>,
}

/// `rcube_msgs/msg/MotorThermal`: each motor's winding temperature as the thermal model
/// estimates it (°C; NaN without a model) and the torque limit in force (N·m), with the
/// winding's temperature limit (°C).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MotorThermal {
    pub header: Header,
    pub name: Vec<String>,
    pub winding_temperature: Vec<f64>,
    pub torque_limit: Vec<f64>,
    pub max_winding: f64,
}

/// `rcube_msgs/msg/TeleopMaster`: what the master of a teleoperation link sends its slave at
/// the link's rate (`rcube_runtime::teleop::MasterSample`; W, SI units, the stamp on
/// CLOCK_REALTIME when the sample was taken).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TeleopMaster {
    pub header: Header,
    pub seq: u64,
    pub position: Vector3,
    pub velocity: Vector3,
    pub force: Vector3,
    pub buttons: u32,
    pub stabiliser: String,
    pub energy_in: f64,
    pub energy_out: f64,
    pub dissipated: f64,
    pub observed: f64,
    pub wave: Vector3,
}

/// `rcube_msgs/msg/TeleopSlave`: what the slave sends back (`rcube_runtime::teleop::SlaveSample`):
/// the force for the hand, as `servo_cf`'s, with what the stabiliser needs beside it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TeleopSlave {
    pub header: Header,
    pub seq: u64,
    pub force: Vector3,
    pub wave: Vector3,
    pub energy_in: f64,
    pub energy_out: f64,
    pub dissipated: f64,
    pub observed: f64,
    pub contact: Vector3,
    pub clutched: bool,
}

/// The `.msg` definitions of the teleoperation link's messages.
pub const TELEOP_MASTER_MSG: &str =
    "std_msgs/Header header\nuint64 seq\ngeometry_msgs/Vector3 position\ngeometry_msgs/Vector3 velocity\n\
geometry_msgs/Vector3 force\nuint32 buttons\nstring stabiliser\nfloat64 energy_in\nfloat64 energy_out\nfloat64 dissipated\n\
float64 observed\ngeometry_msgs/Vector3 wave\n";
pub const TELEOP_SLAVE_MSG: &str =
    "std_msgs/Header header\nuint64 seq\ngeometry_msgs/Vector3 force\ngeometry_msgs/Vector3 wave\n\
float64 energy_in\nfloat64 energy_out\nfloat64 dissipated\nfloat64 observed\ngeometry_msgs/Vector3 contact\nbool clutched\n";

/// The `.msg` definitions a `ros2msg` schema of these types needs beside their own.
const HEADER_MSG: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const TIME_MSG: &str = "int32 sec\nuint32 nanosec\n";
const VECTOR3_MSG: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const WRENCH_MSG: &str = "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n";
const WRENCH_STAMPED_MSG: &str = "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n";

/// A message type's `ros2msg` schema, as MCAP and Foxglove take it: its definition, then each
/// type it uses after a line of `=` and `MSG: <type>`. For the types a teleoperation recording
/// holds.
pub fn ros2msg_schema(ty: &str) -> Option<String> {
    let (own, deps): (&str, &[(&str, &str)]) = match ty {
        "rcube_msgs/msg/TeleopMaster" => (TELEOP_MASTER_MSG, &[]),
        "rcube_msgs/msg/TeleopSlave" => (TELEOP_SLAVE_MSG, &[]),
        "geometry_msgs/msg/WrenchStamped" => (WRENCH_STAMPED_MSG, &[("geometry_msgs/Wrench", WRENCH_MSG)]),
        _ => return None,
    };
    let common = [("std_msgs/Header", HEADER_MSG), ("builtin_interfaces/Time", TIME_MSG), ("geometry_msgs/Vector3", VECTOR3_MSG)];
    let mut out = own.to_string();
    for (name, def) in deps.iter().chain(&common) {
        out.push_str(&format!("{}\nMSG: {name}\n{def}", "=".repeat(80)));
    }
    Some(out)
}

impl TeleopMaster {
    pub fn of(s: &rcube_runtime::teleop::MasterSample) -> TeleopMaster {
        let name = rcube_runtime::teleop::Stabiliser::from_code(s.stabiliser).unwrap_or_default().name();
        TeleopMaster {
            header: Header { stamp: Time::from_secs(s.stamp), frame_id: "world".into() },
            seq: s.seq,
            position: s.position.into(),
            velocity: s.velocity.into(),
            force: s.force.into(),
            buttons: s.buttons,
            stabiliser: name.into(),
            energy_in: s.energy_in,
            energy_out: s.energy_out,
            dissipated: s.dissipated,
            observed: s.observed,
            wave: s.wave.into(),
        }
    }
}

impl TeleopSlave {
    pub fn sample(&self) -> rcube_runtime::teleop::SlaveSample {
        rcube_runtime::teleop::SlaveSample {
            seq: self.seq,
            stamp: self.header.stamp.secs(),
            force: self.force.into(),
            wave: self.wave.into(),
            energy_in: self.energy_in,
            energy_out: self.energy_out,
            dissipated: self.dissipated,
            observed: self.observed,
            contact: self.contact.into(),
            clutched: self.clutched,
        }
    }
}

/// The message types by their ROS 2 names, for the bindings and the docs.
pub const TYPES: [&str; 12] = [
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/TwistStamped",
    "geometry_msgs/msg/WrenchStamped",
    "sensor_msgs/msg/JointState",
    "sensor_msgs/msg/Joy",
    "std_msgs/msg/String",
    "rcube_msgs/msg/OperatingState",
    "rcube_msgs/msg/MotorThermal",
    "rcube_msgs/msg/TeleopMaster",
    "rcube_msgs/msg/TeleopSlave",
    "std_msgs/msg/Header",
    "builtin_interfaces/msg/Time",
];

/// The `.msg` definitions of the state messages that are rcube's own.
pub const OPERATING_STATE_MSG: &str = "std_msgs/Header header\nstring state\nbool is_homed\nbool is_busy\nstring[] faults\n";
pub const MOTOR_THERMAL_MSG: &str =
    "std_msgs/Header header\nstring[] name\nfloat64[] winding_temperature\nfloat64[] torque_limit\nfloat64 max_winding\n";

/// Why a payload did not decode.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DecodeError {
    #[error("not little-endian CDR: the payload begins {0:02x?}, not 00 01 00 00")]
    Encapsulation(Vec<u8>),
    #[error("malformed {ty}: {message}")]
    Malformed { ty: &'static str, message: String },
    #[error("{ty}: {extra} bytes after the message")]
    Trailing { ty: &'static str, extra: usize },
}

/// A message to its CDR payload.
pub fn encode<T: Serialize>(msg: &T) -> Vec<u8> {
    let mut out = CDR_LE.to_vec();
    // Serialising plain structs of numbers, strings and sequences into a Vec cannot fail.
    out.extend(cdr_encoding::to_vec::<T, LittleEndian>(msg).expect("CDR serialisation of a message"));
    out
}

/// A CDR payload to its message: the header checked, every byte used (up to the 3 bytes of
/// padding a writer may add at the end), and the payload the one encoding of what it decoded
/// to (a string without its NUL, a bool that is not 0 or 1, stray padding: malformed).
pub fn decode<T: Serialize + for<'de> Deserialize<'de>>(bytes: &[u8], ty: &'static str) -> Result<T, DecodeError> {
    if bytes.len() < 4 || bytes[..4] != CDR_LE {
        return Err(DecodeError::Encapsulation(bytes.iter().take(4).copied().collect()));
    }
    let body = &bytes[4..];
    let (msg, used) =
        cdr_encoding::from_bytes::<T, LittleEndian>(body).map_err(|e| DecodeError::Malformed { ty, message: e.to_string() })?;
    let extra = body.len() - used.min(body.len());
    if extra > 3 {
        return Err(DecodeError::Trailing { ty, extra });
    }
    let again = encode(&msg);
    let canonical =
        bytes.len() >= again.len() && bytes[..again.len()] == again[..] && bytes[again.len()..].iter().all(|b| *b == 0);
    if !canonical {
        return Err(DecodeError::Malformed {
            ty,
            message: "not the message's own encoding (a string without its NUL, a bool not 0 or 1, bytes that are not padding)"
                .into(),
        });
    }
    Ok(msg)
}
