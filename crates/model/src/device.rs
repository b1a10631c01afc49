//! The constant description of one device (like MuJoCo's mjModel): parameters in SI and the
//! constants derived from them once, on construction. Nothing here changes per call.

use nalgebra::{Matrix3, Vector3};

/// One leg: its parallelogram (links i1, i2, i3), its planar RRR leg (links i4, i5) and its
/// actuator. SI units; see `docs/MODEL.md` §3-4 for the meaning of each field.
#[derive(Clone, Debug, PartialEq)]
pub struct LegParams {
    /// S_i: shaft position along U_i (m).
    pub s: f64,
    /// W_i: side of the cubic workspace along U_i (m); sets the joint limits (eq. 2).
    pub workspace: f64,
    pub l1: f64,
    pub l2: f64,
    pub l3: f64,
    pub l4: f64,
    pub l5: f64,
    pub m1: f64,
    pub m2: f64,
    pub m3: f64,
    pub m4: f64,
    pub m5: f64,
    /// Inertias about each part's centre of mass (kg·m²): i1, i3 about U_a; i4, i5 about U_i.
    pub i1: f64,
    pub i3: f64,
    pub i4: f64,
    pub i5: f64,
    /// I_ai: rotor inertia about U_a (kg·m²).
    pub rotor: f64,
    /// Centre of mass of crank i1 / i3 along u_i from its pivot (m).
    pub lm1: f64,
    pub lm3: f64,
    /// Centre of mass of link i4 from p_i3 along (e_i4, n_i4), of link i5 from p_i4 (m).
    pub lm4: [f64; 2],
    pub lm5: [f64; 2],
    /// (c_a, c_n): p_i3 from the crank tip along (U_a, U_n) (m).
    pub coupler_joint: [f64; 2],
    /// (p_a, p_n): p_i5 from W_r along (U_a, U_n) (m).
    pub platform_joint: [f64; 2],
}

/// The passive spherical wrist (§3b): potentiometer calibration and joint axes in W.
#[derive(Clone, Debug, PartialEq)]
pub struct WristParams {
    /// Joint axes, in order of application: R_handle = R_a0(q4) R_a1(q5) R_a2(q6).
    pub axes: [Axis; 3],
    /// q = gain · (reading − offset), gain in rad per reading unit.
    pub gain: [f64; 3],
    pub offset: [f64; 3],
    /// Smallest step of a reading (reading units; the ADC's quantum), if known.
    pub resolution: Option<f64>,
}

/// A world axis about which a wrist joint turns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn unit(self) -> Vector3<f64> {
        match self {
            Axis::X => Vector3::x(),
            Axis::Y => Vector3::y(),
            Axis::Z => Vector3::z(),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
    /// The axis of a name: "x", "y" or "z".
    pub fn from_name(name: &str) -> Option<Axis> {
        [Axis::X, Axis::Y, Axis::Z].into_iter().find(|a| a.name() == name)
    }
}

/// Base orientation: C(W,R) = R_z(alpha) · R_y(−gamma) · R_x(beta) (MODEL.md §1), gravity g.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseParams {
    pub alpha: f64,
    pub beta: f64,
    pub gamma: f64,
    pub gravity: f64,
}

/// The actuators' envelope (the same for the three motors).
#[derive(Clone, Debug, PartialEq)]
pub struct MotorParams {
    /// N·m per A.
    pub torque_constant: f64,
    /// Torque the motor sustains indefinitely (N·m).
    pub continuous_torque: f64,
    /// Torque the motor gives for short bursts (N·m).
    pub peak_torque: f64,
    /// Largest shaft speed (rad/s).
    pub max_speed: f64,
}

/// Joint friction at each actuated shaft (the whole leg's friction lumped there).
#[derive(Clone, Debug, PartialEq)]
pub struct FrictionParams {
    /// Viscous coefficient (N·m·s/rad).
    pub viscous: f64,
    /// Coulomb friction torque (N·m).
    pub coulomb: f64,
}

/// The actuators' position encoders: incremental, so their zero is found by homing (at the
/// joint stops, or at an index pulse where the encoders have one).
#[derive(Clone, Debug, PartialEq)]
pub struct EncoderParams {
    pub counts_per_turn: u32,
    /// The crank angle θ at which each encoder's index pulse fires (rad), if it has one.
    pub index: Option<f64>,
}

/// The motors' windings as one thermal node each (an I²t model): copper losses R i² at the
/// current i = τ/k_t heat a thermal capacity that loses heat to the ambient through R_th, with
/// the time constant τ_th = R_th C. The runtime allows the peak torque while the winding's
/// estimated temperature is below its limit, and ramps the limit down to the continuous rating
/// over the last `derate_band` kelvin below it.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermalParams {
    /// Winding resistance R for the copper losses R i² (Ω).
    pub winding_resistance: f64,
    /// Winding to ambient (K/W).
    pub thermal_resistance: f64,
    /// τ_th = R_th C (s).
    pub time_constant: f64,
    /// The winding's temperature limit and the ambient (°C).
    pub max_winding: f64,
    pub ambient: f64,
    /// The torque limit falls from peak to continuous over this span below `max_winding` (K).
    pub derate_band: f64,
}

impl ThermalParams {
    /// The winding's temperature after a torque held long enough (°C): T_amb + R_th R (τ/k_t)².
    pub fn steady_temperature(&self, torque: f64, torque_constant: f64) -> f64 {
        let i = torque / torque_constant;
        self.ambient + self.thermal_resistance * self.winding_resistance * i * i
    }

    /// The torque that holds the winding at its limit indefinitely (N·m).
    pub fn torque_at_limit(&self, torque_constant: f64) -> f64 {
        torque_constant * ((self.max_winding - self.ambient) / (self.thermal_resistance * self.winding_resistance)).sqrt()
    }
}

/// The BLDC motors' hall sensors: three per motor, six states per electrical turn, so one
/// state spans 2π / (6 p) rad of the shaft for p pole pairs. State 0 begins at θ = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct HallParams {
    pub pole_pairs: u32,
}

impl HallParams {
    /// The shaft angle one hall state spans (rad).
    pub fn sector(&self) -> f64 {
        std::f64::consts::TAU / (6.0 * self.pole_pairs as f64)
    }
}

/// The velocity estimators the runtime offers (`[velocity] method`).
pub const VELOCITY_METHODS: [&str; 4] = ["filtered", "foaw", "tracker", "levant"];

/// How the runtime estimates the joint velocities from the encoders (docs/RUNTIME.md): the
/// method and each method's parameter; a device without the table takes the runtime's default.
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityParams {
    pub method: String,
    /// `filtered`: the low-pass cutoff of the backward difference (Hz).
    pub cutoff_hz: f64,
    /// `foaw`: the longest window (ms) and the fit's noise bound (encoder counts).
    pub window_ms: f64,
    pub noise_counts: f64,
    /// `tracker`: the bandwidth of the constant-acceleration tracker (Hz).
    pub bandwidth_hz: f64,
    /// `levant`: the bound on |θ̈| the differentiator is tuned for (rad/s²).
    pub lipschitz: f64,
}

/// The handle's digital inputs: its buttons (numbered from 1) and whether it has a presence
/// (deadman) switch, which the runtime then requires closed for any force on the hand.
#[derive(Clone, Debug, PartialEq)]
pub struct InputParams {
    pub buttons: u32,
    pub presence_switch: bool,
}

/// The drawing geometry of the passive wrist and its handle, for the 3D views: the wrist's
/// gimbal drawn as rings of `gimbal_radius` about the wrist point, the handle a stylus of
/// `length` and `radius` along the handle frame's z axis from the wrist point (m). It has no
/// part in the model: the mass properties of the wrist are in the platform's.
#[derive(Clone, Debug, PartialEq)]
pub struct HandleParams {
    pub gimbal_radius: f64,
    pub length: f64,
    pub radius: f64,
}

/// Everything a device file says, in SI. `Device::new` validates it.
#[derive(Clone, Debug, PartialEq)]
pub struct DeviceParams {
    pub name: String,
    pub base: BaseParams,
    /// GTM: platform with wrist and handle (kg).
    pub platform_mass: f64,
    pub legs: [LegParams; 3],
    pub wrist: WristParams,
    /// Clearance kept from the leg singular radii over the whole workspace (m).
    pub singularity_margin: f64,
    /// Optional sections: the analyses and the runtime use them where given.
    pub motors: Option<MotorParams>,
    pub friction: Option<FrictionParams>,
    pub encoders: Option<EncoderParams>,
    pub halls: Option<HallParams>,
    pub inputs: Option<InputParams>,
    pub handle: Option<HandleParams>,
    pub velocity: Option<VelocityParams>,
    pub thermal: Option<ThermalParams>,
}

/// Per-leg constants derived once from the parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct LegConstants {
    /// θ_iT / 2: the mechanical joint limit, ± about θ_i = 0 (eq. 2).
    pub theta_max: f64,
    /// The workspace cube's half side along U_i, l_i1 sin(θ_iT / 2) (m, eq. 2).
    pub half_side: f64,
    /// Mass carried along U_i by actuator i: GTM + m_i4 + m_i5 (eqs. 8, 22).
    pub normal_mass: f64,
    /// Parallelogram and rotor inertia about the shaft (eq. 22):
    /// I_ai + I_ci1 + m_i1 l_mi1² + m_i2 l_i1² + I_ci3 + m_i3 l_mi3².
    pub shaft_inertia: f64,
    /// First moment of the parallelogram links about the shaft (eq. 17):
    /// m_i1 l_mi1 + m_i2 l_i1 + m_i3 l_mi3.
    pub parallelogram_moment: f64,
    /// Reciprocals used by the leg's closed form: 1/(2 l4 l5), 1/l4, 1/l5.
    pub inv_2l4l5: f64,
    pub inv_l4: f64,
    pub inv_l5: f64,
}

/// A validated device: parameters plus derived constants. Immutable; share it freely.
#[derive(Clone, Debug, PartialEq)]
pub struct Device {
    pub params: DeviceParams,
    pub legs: [LegConstants; 3],
    /// C(W,R): maps device-frame vectors to world-frame vectors.
    pub c_wr: Matrix3<f64>,
    /// Gravity expressed in R (m/s²), eq. (9).
    pub gravity_r: Vector3<f64>,
    /// The angle of one encoder count (rad): 2π over `[encoders] counts_per_turn`, or over 2^20
    /// without an `[encoders]` table (the resolution the twin then simulates).
    pub encoder_quantum: f64,
}

impl Device {
    pub fn leg(&self, i: usize) -> &LegParams {
        &self.params.legs[i]
    }

    /// Workspace centre: W_r at θ = 0, (S_1, S_2, S_3) in R (m).
    pub fn workspace_center(&self) -> Vector3<f64> {
        Vector3::from_fn(|i, _| self.params.legs[i].s)
    }

    /// The workspace cube along each U_i: [S_i − h_i, S_i + h_i] in R (m, eq. 1).
    pub fn workspace_bounds(&self) -> [[f64; 2]; 3] {
        std::array::from_fn(|i| [self.params.legs[i].s - self.legs[i].half_side, self.params.legs[i].s + self.legs[i].half_side])
    }

    /// The smallest of the workspace's half sides (m): the largest ball about the centre that
    /// stays inside the cube.
    pub fn min_half_side(&self) -> f64 {
        self.legs.iter().map(|l| l.half_side).fold(f64::INFINITY, f64::min)
    }

    /// Leg i's singular radii (|l4 − l5|, l4 + l5) (m): |p_i5 − p_i3| must stay strictly inside.
    pub fn singular_radii(&self, i: usize) -> (f64, f64) {
        let l = &self.params.legs[i];
        ((l.l4 - l.l5).abs(), l.l4 + l.l5)
    }
}
