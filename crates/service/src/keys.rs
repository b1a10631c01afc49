//! The service's key expressions, under `rcube/<name>/`, with CRTK's names: what each carries,
//! its type, frame and rate. docs/SERVICE.md is written from this table, and the Python client
//! reads it through the binding: the names are defined here only.

/// What a key is to a client.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// The service publishes it.
    State,
    /// Clients put commands on it.
    Command,
    /// Clients query it.
    Query,
    /// The service's liveliness token.
    Liveliness,
    /// A teleoperation slave publishes it (`rcube slave`), under the master's name.
    Slave,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::State => "state",
            Role::Command => "command",
            Role::Query => "query",
            Role::Liveliness => "liveliness",
            Role::Slave => "slave",
        }
    }
}

/// One key: its suffix after `rcube/<name>/`, role, payload type, frame and what it holds.
#[derive(Clone, Copy, Debug)]
pub struct Key {
    pub suffix: &'static str,
    pub role: Role,
    pub ty: &'static str,
    pub frame: &'static str,
    pub doc: &'static str,
}

pub const MEASURED_CP: &str = "measured_cp";
pub const MEASURED_CV: &str = "measured_cv";
pub const MEASURED_CF: &str = "measured_cf";
pub const MEASURED_JS: &str = "measured_js";
pub const OPERATING_STATE: &str = "operating_state";
pub const MOTOR_THERMAL: &str = "motor_thermal";
pub const BUTTONS: &str = "buttons";
pub const STATUS: &str = "status";
pub const TELEMETRY: &str = "telemetry";
pub const VIEW: &str = "view";
pub const PRESS: &str = "press";
pub const SCENE_INFO: &str = "scene_info";
pub const SERVO_CF: &str = "servo_cf";
pub const SERVO_CP: &str = "servo_cp";
pub const SCENE: &str = "scene";
pub const STATE_COMMAND: &str = "state_command";
pub const INFO: &str = "info";
pub const MODEL: &str = "model";
pub const LEASE: &str = "lease";
pub const STATS: &str = "stats";
pub const ALIVE: &str = "alive";
pub const TELEOP_MASTER: &str = "teleop/master";
pub const TELEOP_SLAVE: &str = "teleop/slave";
pub const TELEOP_CONTACT: &str = "teleop/contact";
pub const TELEOP_SLAVE_STATE: &str = "teleop/slave_state";

pub const KEYS: [Key; 25] = [
    Key {
        suffix: MEASURED_CP,
        role: Role::State,
        ty: "geometry_msgs/msg/PoseStamped",
        frame: "world",
        doc: "the handle: the wrist point's position (m) and the handle's orientation from the wrist's potentiometers",
    },
    Key {
        suffix: MEASURED_CV,
        role: Role::State,
        ty: "geometry_msgs/msg/TwistStamped",
        frame: "world",
        doc: "the wrist point's velocity (m/s), from the filtered joint velocity; the angular part is not measured (0)",
    },
    Key {
        suffix: MEASURED_CF,
        role: Role::State,
        ty: "geometry_msgs/msg/WrenchStamped",
        frame: "world",
        doc: "the force the device applies to the hand after safety, (τ − τ_g)/J (N; +z pushes the hand up); not a sensed force; torque 0",
    },
    Key {
        suffix: MEASURED_JS,
        role: Role::State,
        ty: "sensor_msgs/msg/JointState",
        frame: "",
        doc: "the actuators theta1..3: θ (rad), filtered θ̇ (rad/s), torque written (N·m)",
    },
    Key {
        suffix: OPERATING_STATE,
        role: Role::State,
        ty: "rcube_msgs/msg/OperatingState",
        frame: "",
        doc: "DISABLED, ENABLED, PAUSED or FAULT, is_homed, is_busy (a hold moving), the faults latched now",
    },
    Key {
        suffix: MOTOR_THERMAL,
        role: Role::State,
        ty: "rcube_msgs/msg/MotorThermal",
        frame: "",
        doc: "motor1..3: the winding temperatures the thermal model estimates (°C, NaN without one), the torque limits in force (N·m, lowered as a winding heats), the winding's limit (°C)",
    },
    Key {
        suffix: BUTTONS,
        role: Role::State,
        ty: "sensor_msgs/msg/Joy",
        frame: "",
        doc: "the handle's buttons (1 pressed), in the device file's order; with a presence switch, one more entry last: 1 while it is held",
    },
    Key {
        suffix: STATUS,
        role: Role::State,
        ty: "application/json",
        frame: "",
        doc: "one message per refused command: the key, the sender, the cause, a message, the lease's holder",
    },
    Key {
        suffix: TELEMETRY,
        role: Role::State,
        ty: "application/json",
        frame: "world",
        doc: "every tick, in batches of 100 in the recording's columnar layout (with --telemetry)",
    },
    Key {
        suffix: VIEW,
        role: Role::State,
        ty: "application/json",
        frame: "world",
        doc: "for views, at up to 60 Hz: the latest tick's record (the recording's columns, proxy and penetration included), the scene's id, the hold's anchor, the greatest lateness of recent ticks",
    },
    Key {
        suffix: SERVO_CF,
        role: Role::Command,
        ty: "geometry_msgs/msg/WrenchStamped",
        frame: "world or device",
        doc: "a force on the hand (N), added to the scene's; under the watchdog (send it again within its timeout); torque ignored",
    },
    Key {
        suffix: SERVO_CP,
        role: Role::Command,
        ty: "geometry_msgs/msg/PoseStamped",
        frame: "world or device",
        doc: "hold the handle at a point through a spring (m, absolute); orientation ignored (the device translates only)",
    },
    Key {
        suffix: SCENE,
        role: Role::Command,
        ty: "std_msgs/msg/String",
        frame: "",
        doc: "switch the scene: a built-in or shipped scene's name, or a scene file's text (checked: budget, passivity); or move a driven object: {\"move\": name or index, \"position\": [x, y, z] (m), \"orientation\": [w, x, y, z], \"velocity\": [x, y, z] (m/s)}",
    },
    Key {
        suffix: STATE_COMMAND,
        role: Role::Command,
        ty: "std_msgs/msg/String",
        frame: "",
        doc: "enable, disable, pause, resume, clear; release (lets go of a servo_cp hold); gravity_compensation_on, gravity_compensation_off",
    },
    Key {
        suffix: PRESS,
        role: Role::Command,
        ty: "sensor_msgs/msg/Joy",
        frame: "",
        doc: "press the twin's buttons (1 pressed, in the device file's order) until the next press; refused on a device with a hand of its own",
    },
    Key {
        suffix: INFO,
        role: Role::Query,
        ty: "application/json",
        frame: "world",
        doc: "the device: name, workspace, limits, rates, frames, buttons, the stiffness rendered passively, the keys",
    },
    Key {
        suffix: MODEL,
        role: Role::Query,
        ty: "application/json",
        frame: "world",
        doc: "at the current pose: θ, the mass matrix M(θ), the Jacobian, the apparent mass at the hand",
    },
    Key {
        suffix: SCENE_INFO,
        role: Role::Query,
        ty: "application/json",
        frame: "world, relative to the workspace centre",
        doc: "the scene last set (rendered from the loop's next tick), for drawing: its id, name, objects (shape, surface) and force fields",
    },
    Key {
        suffix: LEASE,
        role: Role::Query,
        ty: "application/json",
        frame: "",
        doc: "who holds the command lease; a query with payload \"take\" takes it over",
    },
    Key {
        suffix: STATS,
        role: Role::Query,
        ty: "application/json",
        frame: "",
        doc: "what the service has sent, received and refused (by cause), its lease changes",
    },
    Key {
        suffix: TELEOP_MASTER,
        role: Role::State,
        ty: "rcube_msgs/msg/TeleopMaster",
        frame: "world",
        doc: "a teleoperation link's master sample at the link's rate (1 kHz): the handle's position, velocity and force, the buttons, the master port's energies (J), the forward wave; only with `serve --teleop`",
    },
    Key {
        suffix: TELEOP_SLAVE,
        role: Role::Command,
        ty: "rcube_msgs/msg/TeleopSlave",
        frame: "world",
        doc: "the slave's answer: the force for the hand (N, as servo_cf's) or the backward wave, the slave port's energies; under the lease and the link's own watchdog; only with `serve --teleop`",
    },
    Key {
        suffix: TELEOP_CONTACT,
        role: Role::Slave,
        ty: "geometry_msgs/msg/WrenchStamped",
        frame: "slave",
        doc: "the slave's probe's contact force with its world (N, MuJoCo's contacts summed in the world frame of the slave)",
    },
    Key {
        suffix: TELEOP_SLAVE_STATE,
        role: Role::Slave,
        ty: "application/json",
        frame: "slave",
        doc: "the slave's state at 100 Hz: its probe and reference, clutch, mapping, the link's counts and latencies",
    },
    Key { suffix: ALIVE, role: Role::Liveliness, ty: "", frame: "", doc: "present while the service runs: `rcube list` finds services by it" },
];

/// The key of `suffix` for the service `name`.
pub fn key(name: &str, suffix: &str) -> String {
    format!("rcube/{name}/{suffix}")
}

/// A service name: lower-case letters, digits and dashes (it is one chunk of a key).
pub fn check_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-')
        && !name.starts_with('-');
    if ok {
        Ok(())
    } else {
        Err(format!("service name {name:?}: use 1 to 64 lower-case letters, digits and dashes"))
    }
}

/// The default name of a device's service: its name in lower case, runs of anything else as
/// one dash ("R-CUBE prototype" → "r-cube-prototype").
pub fn default_name(device_name: &str) -> String {
    let mut out = String::new();
    for c in device_name.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') && !out.is_empty() {
            out.push('-');
        }
    }
    let out = out.trim_end_matches('-').to_string();
    if out.is_empty() {
        "rcube".into()
    } else {
        out
    }
}
