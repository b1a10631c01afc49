//! `rcube._native.Device`: a validated device and batched calls over (N, 3) arrays.
//! The public, shape-friendly API is `rcube.Device` in Python, which wraps this class.

use numpy::PyReadonlyArray2;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rcube_model::device_file::{self, Field, Value};
use rcube_model::{dynamics, kinematics, leg_reach, poses, statics, wrist, Configuration, Device, DeviceError, Matrix3, Vector3};

use crate::batch::{array, map, map_x4, rows, Input};
use rcube_model::dynamics::f64x4;

fn device_error(e: DeviceError) -> PyErr {
    match &e {
        DeviceError::InFile { source, .. } if matches!(**source, DeviceError::Io(_)) => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// `d[key] = v`: a number, a list of numbers or of axis names, or None.
fn set(d: &Bound<PyDict>, key: &str, v: &Value) -> PyResult<()> {
    match v {
        Value::Number(x) => d.set_item(key, x),
        Value::Numbers(xs) => d.set_item(key, xs),
        Value::Absent => d.set_item(key, None::<f64>),
        Value::Count(n) => d.set_item(key, n),
        Value::Flag(b) => d.set_item(key, b),
        Value::Axes(axes) => d.set_item(key, axes.map(|a| a.name())),
        Value::Text(s) => d.set_item(key, s),
    }
}

/// A parameter struct's fields as a dict, by their names.
fn fields<'py>(py: Python<'py>, fields: Vec<(&Field, Value)>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (f, v) in &fields {
        set(&d, f.name, v)?;
    }
    Ok(d)
}

fn put3(dst: &mut [f64], v: &Vector3<f64>) {
    dst.copy_from_slice(v.as_slice());
}

/// Row-major 3×3 into 9 floats.
fn put33(dst: &mut [f64], m: &Matrix3<f64>) {
    for r in 0..3 {
        for c in 0..3 {
            dst[3 * r + c] = m[(r, c)];
        }
    }
}

/// The inputs of a dynamics call: three (N, 3) state arrays and an optional force.
fn state_inputs<'a>(states: [(&'static str, &'a Arr<'a>); 3], force: Option<&'a Arr<'a>>) -> PyResult<Vec<Input<'a>>> {
    let mut ins = Vec::with_capacity(4);
    for (name, a) in states {
        ins.push(rows(name, a)?);
    }
    if let Some(f) = force {
        ins.push(rows("force", f)?);
    }
    Ok(ins)
}

/// A batched dynamics call through a four-lane kernel over `state_inputs`: the kernel gets the
/// three states and the force (zero when none was given), and gives three numbers per state.
fn with_force_x4<'py, K>(py: Python<'py>, dev: &Device, ins: &[Input], kernel: K) -> Out<'py>
where
    K: Fn(&[[f64x4; 3]], &[f64x4; 3]) -> [f64x4; 3] + Sync,
{
    let zero = [f64x4::ZERO; 3];
    let (n, v) = map_x4(py, ins, |a| kernel(a, a.get(3).unwrap_or(&zero)), explain(dev))?;
    array(py, v, &[n, 3])
}

/// Why a state gave a non-finite result: a leg that cannot be assembled, or else say so.
fn explain(dev: &Device) -> impl Fn(&[Vector3<f64>]) -> String + Sync + '_ {
    move |a: &[Vector3<f64>]| match Configuration::new(dev, &a[0]).check(dev) {
        Err(e) => e.to_string(),
        Ok(()) => "the result is not finite".into(),
    }
}

#[pyclass(name = "Device", module = "rcube._native", frozen)]
pub struct PyDevice {
    pub dev: Device,
}

type Arr<'py> = PyReadonlyArray2<'py, f64>;
type Out<'py> = PyResult<Bound<'py, PyAny>>;

#[pymethods]
impl PyDevice {
    #[staticmethod]
    fn prototype() -> Self {
        PyDevice { dev: Device::prototype() }
    }

    #[staticmethod]
    fn from_toml(path: &str) -> PyResult<Self> {
        Device::from_toml_file(std::path::Path::new(path)).map(|dev| PyDevice { dev }).map_err(device_error)
    }

    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml_str(text: &str, origin: &str) -> PyResult<Self> {
        Device::from_toml_str(text, origin).map(|dev| PyDevice { dev }).map_err(device_error)
    }

    #[staticmethod]
    fn prototype_toml() -> &'static str {
        rcube_model::PROTOTYPE_TOML
    }

    fn to_toml(&self) -> String {
        device_file::to_toml_string(&self.dev.params)
    }

    /// Parameters (SI) and derived constants as a dict: each parameter struct's fields by
    /// their names, the base and the wrist flat at the top.
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.dev.params;
        let d = PyDict::new(py);
        d.set_item("name", &p.name)?;
        d.set_item("platform_mass", p.platform_mass)?;
        // base_beta, base_gamma, base_alpha and gravity, the names Device.params has always had.
        for (f, v) in p.base.fields() {
            let key = if f.name == "gravity" { f.name.to_string() } else { format!("base_{}", f.name) };
            set(&d, &key, &v)?;
        }
        d.set_item("singularity_margin", p.singularity_margin)?;
        let legs = pyo3::types::PyList::empty(py);
        for (l, k) in p.legs.iter().zip(self.dev.legs.iter()) {
            let ld = fields(py, l.fields())?;
            for (key, v) in [
                ("theta_max", k.theta_max),
                ("normal_mass", k.normal_mass),
                ("shaft_inertia", k.shaft_inertia),
                ("parallelogram_moment", k.parallelogram_moment),
            ] {
                ld.set_item(key, v)?;
            }
            legs.append(ld)?;
        }
        d.set_item("legs", legs)?;
        for (f, v) in p.wrist.fields() {
            set(&d, &format!("wrist_{}", f.name), &v)?;
        }
        // Optional sections: None where the device file has none.
        d.set_item("motors", p.motors.as_ref().map(|m| fields(py, m.fields())).transpose()?)?;
        d.set_item("friction", p.friction.as_ref().map(|f| fields(py, f.fields())).transpose()?)?;
        d.set_item("encoder_counts_per_turn", p.encoders.as_ref().map(|e| e.counts_per_turn))?;
        d.set_item("hall_pole_pairs", p.halls.as_ref().map(|h| h.pole_pairs))?;
        d.set_item("buttons", p.inputs.as_ref().map(|i| i.buttons))?;
        d.set_item("presence_switch", p.inputs.as_ref().map(|i| i.presence_switch))?;
        d.set_item("handle", p.handle.as_ref().map(|h| fields(py, h.fields())).transpose()?)?;
        d.set_item("velocity", p.velocity.as_ref().map(|v| fields(py, v.fields())).transpose()?)?;
        d.set_item("thermal", p.thermal.as_ref().map(|v| fields(py, v.fields())).transpose()?)?;
        d.set_item("encoder_index", p.encoders.as_ref().and_then(|e| e.index))?;
        Ok(d)
    }

    /// C(W,R), row-major nested lists.
    fn c_wr(&self) -> Vec<Vec<f64>> {
        (0..3).map(|r| (0..3).map(|c| self.dev.c_wr[(r, c)]).collect()).collect()
    }

    fn gravity_r(&self) -> Vec<f64> {
        self.dev.gravity_r.as_slice().to_vec()
    }

    fn theta_max(&self) -> Vec<f64> {
        self.dev.legs.iter().map(|k| k.theta_max).collect()
    }

    fn workspace_corners(&self) -> Vec<Vec<f64>> {
        kinematics::workspace_corners(&self.dev).iter().map(|c| c.as_slice().to_vec()).collect()
    }

    /// Per leg: (min, max) of |p_i5 − p_i3| over the workspace, the points attaining them, and
    /// the singular radii.
    fn leg_reach<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        (0..3)
            .map(|i| {
                let r = leg_reach(&self.dev, i);
                let (lo, hi) = self.dev.singular_radii(i);
                let d = PyDict::new(py);
                d.set_item("min", r.min)?;
                d.set_item("min_at", r.min_at.to_vec())?;
                d.set_item("max", r.max)?;
                d.set_item("max_at", r.max_at.to_vec())?;
                d.set_item("singular_radii", (lo, hi))?;
                Ok(d)
            })
            .collect()
    }

    fn forward_kinematics<'py>(&self, py: Python<'py>, theta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("theta", &theta)?],
            3,
            |a, o| {
                put3(o, &kinematics::forward(dev, &a[0]));
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3])
    }

    fn inverse_kinematics<'py>(&self, py: Python<'py>, p: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("p", &p)?],
            3,
            |a, o| {
                put3(o, &kinematics::inverse(dev, &a[0]).map_err(|e| e.to_string())?);
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3])
    }

    fn jacobian<'py>(&self, py: Python<'py>, theta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("theta", &theta)?],
            9,
            |a, o| {
                put33(o, &kinematics::jacobian(dev, &a[0]));
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3, 3])
    }

    fn cartesian_velocity<'py>(&self, py: Python<'py>, theta: Arr<'py>, dtheta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("theta", &theta)?, rows("dtheta", &dtheta)?],
            3,
            |a, o| {
                put3(o, &kinematics::cartesian_velocity(dev, &a[0], &a[1]));
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3])
    }

    fn joint_velocity<'py>(&self, py: Python<'py>, theta: Arr<'py>, v: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, out) = map(
            py,
            &[rows("theta", &theta)?, rows("v", &v)?],
            3,
            |a, o| {
                put3(o, &kinematics::joint_velocity(dev, &a[0], &a[1]).map_err(|e| e.to_string())?);
                Ok(())
            },
            explain(dev),
        )?;
        array(py, out, &[n, 3])
    }

    fn cartesian_acceleration<'py>(&self, py: Python<'py>, theta: Arr<'py>, dtheta: Arr<'py>, ddtheta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let ins = [rows("theta", &theta)?, rows("dtheta", &dtheta)?, rows("ddtheta", &ddtheta)?];
        let (n, v) = map(
            py,
            &ins,
            3,
            |a, o| {
                put3(o, &kinematics::cartesian_acceleration(dev, &a[0], &a[1], &a[2]));
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3])
    }

    fn joint_acceleration<'py>(&self, py: Python<'py>, theta: Arr<'py>, dtheta: Arr<'py>, a: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let ins = [rows("theta", &theta)?, rows("dtheta", &dtheta)?, rows("a", &a)?];
        let (n, v) = map(
            py,
            &ins,
            3,
            |x, o| {
                put3(o, &kinematics::joint_acceleration(dev, &x[0], &x[1], &x[2]).map_err(|e| e.to_string())?);
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3])
    }

    fn task_torque<'py>(&self, py: Python<'py>, theta: Arr<'py>, force: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("theta", &theta)?, rows("force", &force)?],
            3,
            |a, o| {
                put3(o, &statics::task_torque(dev, &a[0], &a[1]));
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3])
    }

    /// (N, 4, 3): platform and legs' normal part, legs in plane, parallelograms, total.
    fn gravity_parts<'py>(&self, py: Python<'py>, theta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("theta", &theta)?],
            12,
            |a, o| {
                let cfg = Configuration::new(dev, &a[0]);
                let g = statics::gravity_parts_at(dev, &cfg);
                for (k, part) in [g.platform_and_legs_normal, g.legs_in_plane, g.parallelograms, g.total].iter().enumerate() {
                    put3(&mut o[3 * k..3 * k + 3], part);
                }
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 4, 3])
    }

    /// The windings' temperatures (°C) after each row of torques (N·m), each held for `dt`
    /// seconds from `start` °C (the ambient by default): the runtime's thermal model, step by
    /// step, as the safety layer runs it.
    #[pyo3(signature = (torque, dt, start=None))]
    fn winding_temperature<'py>(&self, py: Python<'py>, torque: Arr<'py>, dt: f64, start: Option<f64>) -> Out<'py> {
        let Some(m) = rcube_model::ThermalModel::of(&self.dev) else {
            return Err(PyValueError::new_err(format!("device {:?} has no [thermal] table", self.dev.params.name)));
        };
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(PyValueError::new_err(format!("dt = {dt} s: must be a positive number")));
        }
        let t0 = start.unwrap_or(m.params.ambient);
        if !t0.is_finite() {
            return Err(PyValueError::new_err(format!("start = {t0} °C: must be finite")));
        }
        let tau = rows("torque", &torque)?;
        if let Some(k) = tau.data.iter().position(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!("torque[{}, {}] = {}: must be finite", k / 3, k % 3, tau.data[k])));
        }
        let mut temp = [t0; 3];
        let mut out = Vec::with_capacity(tau.data.len());
        for row in tau.data.chunks_exact(3) {
            for (t, tau) in temp.iter_mut().zip(row) {
                *t = m.step(*t, *tau, dt);
            }
            out.extend_from_slice(&temp);
        }
        array(py, out, &[tau.data.len() / 3, 3])
    }

    /// The torque limit the thermal derating allows at each winding temperature (°C → N·m).
    fn thermal_torque_limit(&self, temp: Vec<f64>) -> PyResult<Vec<f64>> {
        let m = rcube_model::ThermalModel::of(&self.dev)
            .ok_or_else(|| PyValueError::new_err(format!("device {:?} has no [thermal] table", self.dev.params.name)))?;
        Ok(temp.iter().map(|t| m.limit(*t)).collect())
    }

    fn gravity_torque<'py>(&self, py: Python<'py>, theta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let zero = [f64x4::ZERO; 3];
        let (n, v) = map_x4(
            py,
            &[rows("theta", &theta)?],
            |a| dynamics::inverse_dynamics_x4(dev, &a[0], &zero, &zero, &zero, true),
            explain(dev),
        )?;
        array(py, v, &[n, 3])
    }

    fn mass_matrix<'py>(&self, py: Python<'py>, theta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map_x4(
            py,
            &[rows("theta", &theta)?],
            |a| {
                let m = dynamics::mass_matrix_x4(dev, &a[0]);
                std::array::from_fn::<_, 9, _>(|k| m[k / 3][k % 3])
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3, 3])
    }

    fn bias<'py>(&self, py: Python<'py>, theta: Arr<'py>, dtheta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let z = Vector3::zeros();
        let (n, v) = map(
            py,
            &[rows("theta", &theta)?, rows("dtheta", &dtheta)?],
            3,
            |a, o| {
                let cfg = Configuration::new(dev, &a[0]);
                put3(o, &dynamics::inverse_dynamics_at(dev, &cfg, &a[1], &z, &z, false));
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3])
    }

    #[pyo3(signature = (theta, dtheta, ddtheta, force = None, gravity = true))]
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        theta: Arr<'py>,
        dtheta: Arr<'py>,
        ddtheta: Arr<'py>,
        force: Option<Arr<'py>>,
        gravity: bool,
    ) -> Out<'py> {
        let dev = &self.dev;
        let ins = state_inputs([("theta", &theta), ("dtheta", &dtheta), ("ddtheta", &ddtheta)], force.as_ref())?;
        with_force_x4(py, dev, &ins, |a, f| dynamics::inverse_dynamics_x4(dev, &a[0], &a[1], &a[2], f, gravity))
    }

    /// (N, 8, 3): lagrangian, newton_euler, gravity (platform+legs normal, legs in plane,
    /// parallelograms, total), task, total.
    #[pyo3(signature = (theta, dtheta, ddtheta, force = None, gravity = true))]
    fn inverse_dynamics_parts<'py>(
        &self,
        py: Python<'py>,
        theta: Arr<'py>,
        dtheta: Arr<'py>,
        ddtheta: Arr<'py>,
        force: Option<Arr<'py>>,
        gravity: bool,
    ) -> Out<'py> {
        let dev = &self.dev;
        let ins = state_inputs([("theta", &theta), ("dtheta", &dtheta), ("ddtheta", &ddtheta)], force.as_ref())?;
        let (n, v) = map(
            py,
            &ins,
            24,
            |a, o| {
                let f = a.get(3).copied().unwrap_or_else(Vector3::zeros);
                let p = dynamics::inverse_dynamics_parts(dev, &a[0], &a[1], &a[2], &f, gravity);
                let g = p.gravity;
                let all = [
                    p.lagrangian,
                    p.newton_euler,
                    g.platform_and_legs_normal,
                    g.legs_in_plane,
                    g.parallelograms,
                    g.total,
                    p.task,
                    p.total,
                ];
                for (k, part) in all.iter().enumerate() {
                    put3(&mut o[3 * k..3 * k + 3], part);
                }
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 8, 3])
    }

    #[pyo3(signature = (theta, dtheta, tau, force = None, gravity = true))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        theta: Arr<'py>,
        dtheta: Arr<'py>,
        tau: Arr<'py>,
        force: Option<Arr<'py>>,
        gravity: bool,
    ) -> Out<'py> {
        let dev = &self.dev;
        let ins = state_inputs([("theta", &theta), ("dtheta", &dtheta), ("tau", &tau)], force.as_ref())?;
        with_force_x4(py, dev, &ins, |a, f| dynamics::forward_dynamics_x4(dev, &a[0], &a[1], &a[2], f, gravity))
    }

    fn kinetic_energy<'py>(&self, py: Python<'py>, theta: Arr<'py>, dtheta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("theta", &theta)?, rows("dtheta", &dtheta)?],
            1,
            |a, o| {
                o[0] = dynamics::kinetic_energy(dev, &a[0], &a[1]);
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n])
    }

    fn potential_energy<'py>(&self, py: Python<'py>, theta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("theta", &theta)?],
            1,
            |a, o| {
                o[0] = dynamics::potential_energy(dev, &a[0]);
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n])
    }

    /// (N, 3, 2): (α_i1, α_i2) per leg.
    fn leg_angles<'py>(&self, py: Python<'py>, theta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("theta", &theta)?],
            6,
            |a, o| {
                let cfg = Configuration::new(dev, &a[0]);
                for (i, lp) in cfg.legs.iter().enumerate() {
                    let (a1, a2) = lp.angles();
                    o[2 * i] = a1;
                    o[2 * i + 1] = a2;
                }
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3, 2])
    }

    /// (N, 3 legs, 7 points, 3): pivot, tip, crank3_pivot, crank3_tip, p3, p4, p5.
    fn joint_points<'py>(&self, py: Python<'py>, theta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("theta", &theta)?],
            63,
            |a, o| {
                let cfg = Configuration::new(dev, &a[0]);
                let bp = poses::body_poses_at(dev, &cfg);
                for (i, p) in bp.points.iter().enumerate() {
                    for (k, x) in [p.pivot, p.tip, p.crank3_pivot, p.crank3_tip, p.p3, p.p4, p.p5].iter().enumerate() {
                        put3(&mut o[21 * i + 3 * k..21 * i + 3 * k + 3], x);
                    }
                }
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3, 7, 3])
    }

    /// (N, 16, 15): per body (crank, coupler, crank3, link4, link5 of legs 1-3, then the
    /// platform) its rotation (9, row-major), frame origin (3) and centre of mass (3).
    fn body_poses<'py>(&self, py: Python<'py>, theta: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("theta", &theta)?],
            16 * 15,
            |a, o| {
                let cfg = Configuration::new(dev, &a[0]);
                let bp = poses::body_poses_at(dev, &cfg);
                let mut k = 0;
                let mut put = |p: &poses::Pose| {
                    put33(&mut o[15 * k..15 * k + 9], &p.rotation);
                    put3(&mut o[15 * k + 9..15 * k + 12], &p.position);
                    put3(&mut o[15 * k + 12..15 * k + 15], &p.com);
                    k += 1;
                };
                for l in &bp.legs {
                    for p in [&l.crank, &l.coupler, &l.crank3, &l.link4, &l.link5] {
                        put(p);
                    }
                }
                put(&bp.platform);
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 16, 15])
    }

    fn wrist_angles<'py>(&self, py: Python<'py>, readings: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("readings", &readings)?],
            3,
            |a, o| {
                put3(o, &wrist::joint_angles(dev, &a[0]));
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3])
    }

    fn wrist_readings<'py>(&self, py: Python<'py>, q: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("q", &q)?],
            3,
            |a, o| {
                put3(o, &wrist::readings(dev, &a[0]));
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3])
    }

    fn handle_rotation<'py>(&self, py: Python<'py>, q: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("q", &q)?],
            9,
            |a, o| {
                put33(o, &wrist::handle_rotation(dev, &a[0]));
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 3, 3])
    }

    fn handle_quaternion<'py>(&self, py: Python<'py>, q: Arr<'py>) -> Out<'py> {
        let dev = &self.dev;
        let (n, v) = map(
            py,
            &[rows("q", &q)?],
            4,
            |a, o| {
                o.copy_from_slice(&wrist::handle_quaternion(dev, &a[0]));
                Ok(())
            },
            explain(dev),
        )?;
        array(py, v, &[n, 4])
    }
}

/// Eq. (2): crank length for a workspace side and a total sweep (rad).
#[pyfunction]
pub fn link_length(side: f64, theta_total: f64) -> f64 {
    kinematics::link_length(side, theta_total)
}

/// Eq. (2) inverted: the total sweep (rad) a crank of length l1 needs for a side.
#[pyfunction]
pub fn total_sweep(side: f64, l1: f64) -> PyResult<f64> {
    if !(side > 0.0 && l1 > 0.0) || side >= 2.0 * l1 {
        return Err(PyValueError::new_err(format!(
            "a crank of {} mm cannot sweep a workspace side of {} mm (needs side < 2 l1)",
            l1 * 1e3,
            side * 1e3
        )));
    }
    Ok(kinematics::total_sweep(side, l1))
}
