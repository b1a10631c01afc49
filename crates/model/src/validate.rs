//! Validation of a device description. Messages use the device file's names and units.

use crate::device::{Device, DeviceParams, VELOCITY_METHODS};
use crate::device_file::{self, Field, Rule, Value};
use crate::error::DeviceError;
use crate::frames::triad;
use crate::units::{Unit, MM};

/// A value converted back to the file's units, rounded to 12 significant digits so that it
/// reads as written (−15.7 g, not −15.699999999999998 after the round trip through SI). A
/// value that was not converted is shown as it is.
pub(crate) fn as_written(v: f64, unit: Unit) -> f64 {
    let x = unit.from_si(v);
    if unit == Unit::One || !x.is_finite() || x == 0.0 {
        return x;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// The largest magnitude a number of a desktop haptic device takes, by unit (SI) or, for the
/// numbers taken as they are, by key: a value past it is a typo or an attack (a mass of 1e308
/// g), refused before it reaches the motors as a steady push.
fn plausible_max(f: &Field) -> Option<(f64, &'static str)> {
    Some(match f.unit {
        Unit::Mm => (2.0, "2000 mm"),
        Unit::G => (50.0, "50000 g"),
        Unit::KgMm2 => (10.0, "1e7 kg·mm²"),
        Unit::Deg => (std::f64::consts::TAU, "360°"),
        Unit::Rpm => (1e5 * crate::units::RPM, "1e5 rpm"),
        Unit::One => match f.key {
            "gravity_m_s2" => (50.0, "50 m/s²"),
            "torque_constant_nm_per_a" | "continuous_torque_nm" | "peak_torque_nm" => (100.0, "100 N·m"),
            "viscous_nm_s_per_rad" | "coulomb_nm" => (10.0, "10"),
            "winding_resistance_ohm" => (1000.0, "1000 Ω"),
            "thermal_resistance_k_per_w" => (100.0, "100 K/W"),
            "time_constant_s" => (1e5, "1e5 s"),
            "max_winding_c" | "ambient_c" => (300.0, "300 °C"),
            "derate_band_k" => (200.0, "200 K"),
            _ => return None,
        },
    })
}

fn plausible(field: String, f: &Field, x: f64) -> Result<(), DeviceError> {
    match plausible_max(f) {
        Some((max, shown)) if x.abs() > max => Err(DeviceError::Invalid {
            field,
            value: as_written(x, f.unit).to_string(),
            reason: format!("is not plausible for a desktop haptic device: its size is at most {shown}"),
        }),
        _ => Ok(()),
    }
}

/// One number of field `f`, named `field` in the messages, against the field's rule.
fn check_number(field: String, f: &Field, x: f64) -> Result<(), DeviceError> {
    let value = as_written(x, f.unit);
    if !x.is_finite() {
        return Err(DeviceError::NotFinite { field, value });
    }
    let reason = match f.rule {
        Rule::Positive if x <= 0.0 => return Err(DeviceError::NotPositive { field, value }),
        Rule::NonNegative if x < 0.0 => "must be zero or positive",
        Rule::NonZero if x == 0.0 => "must not be zero",
        _ => return plausible(field, f, x),
    };
    let reason = if f.note.is_empty() { reason.to_string() } else { format!("{reason} ({})", f.note) };
    Err(DeviceError::Invalid { field, value: value.to_string(), reason })
}

fn check_field(field: String, f: &Field, v: &Value) -> Result<(), DeviceError> {
    match v {
        Value::Number(x) => check_number(field, f, *x),
        Value::Numbers(xs) => xs.iter().enumerate().try_for_each(|(j, x)| check_number(format!("{field}[{j}]"), f, *x)),
        Value::Count(0) if f.rule == Rule::Positive => {
            Err(DeviceError::Invalid { field, value: "0".into(), reason: "must be positive".into() })
        }
        // A BLDC motor of a desktop device has a few to a few tens of pole pairs; past 100 the
        // hall states would be finer than the cross-check with the encoder can use.
        Value::Count(n) if f.key == "pole_pairs" && *n > 100 => Err(DeviceError::Invalid {
            field,
            value: n.to_string(),
            reason: "is not plausible for a desktop haptic device: at most 100 pole pairs".into(),
        }),
        // An encoder coarser than this cannot render a wall (a count is a millimetre and more at
        // the handle) nor resolve a hall state for the cross-check; haptic devices have 10^3 to 10^6.
        Value::Count(n) if f.key == "counts_per_turn" && *n < 1000 => Err(DeviceError::Invalid {
            field,
            value: n.to_string(),
            reason: "is not plausible for a haptic device's encoder: at least 1000 counts per turn".into(),
        }),
        // A handle's buttons are a few; a Joy message and the button mask carry up to 32.
        Value::Count(n) if f.key == "buttons" && *n > 32 => Err(DeviceError::Invalid {
            field,
            value: n.to_string(),
            reason: "is more buttons than the runtime carries: at most 32".into(),
        }),
        Value::Text(s) if f.key == "method" && !VELOCITY_METHODS.contains(&s.as_str()) => Err(DeviceError::Invalid {
            field,
            value: format!("{s:?}"),
            reason: format!("is not a velocity estimator: one of {}", VELOCITY_METHODS.join(", ")),
        }),
        Value::Count(_) | Value::Flag(_) | Value::Absent | Value::Axes(_) | Value::Text(_) => Ok(()),
    }
}

/// Presence is the loader's job; this checks values: each field against its rule in the
/// device file's schema, then the relations between fields: parallelograms closed, cranks able
/// to reach the workspace, peak torque not below the continuous.
pub fn check(p: &DeviceParams) -> Result<(), DeviceError> {
    for (table, fields) in device_file::tables(p) {
        for (f, v) in &fields {
            check_field(format!("{table}.{}", f.key), f, v)?;
        }
    }
    for (k, l) in p.legs.iter().enumerate() {
        let n = k + 1;
        // The coupler translates only if links i1 and i3 form a parallelogram (§3).
        if (l.l3 - l.l1).abs() > 1e-9 {
            return Err(DeviceError::Invalid {
                field: format!("leg{n}.l3_mm"),
                value: format!("{}", as_written(l.l3, Unit::Mm)),
                reason: format!("must equal l1_mm = {} (links i1 and i3 form a parallelogram)", as_written(l.l1, Unit::Mm)),
            });
        }
        // Eq. (2): W = 2 l1 sin(θ_T/2) needs θ_T/2 < 90°.
        if l.workspace >= 2.0 * l.l1 {
            return Err(DeviceError::Unreachable {
                leg: n,
                side_mm: as_written(l.workspace, Unit::Mm),
                l1_mm: as_written(l.l1, Unit::Mm),
                min_l1_mm: as_written(l.workspace / 2.0, Unit::Mm),
            });
        }
    }
    if let Some(m) = &p.motors {
        if m.peak_torque < m.continuous_torque {
            return Err(DeviceError::Invalid {
                field: "motors.peak_torque_nm".into(),
                value: m.peak_torque.to_string(),
                reason: format!("must be at least continuous_torque_nm = {}", m.continuous_torque),
            });
        }
    }
    if let Some(th) = &p.thermal {
        let invalid = |key: &str, value: f64, reason: String| DeviceError::Invalid {
            field: format!("thermal.{key}"),
            value: value.to_string(),
            reason,
        };
        let Some(m) = &p.motors else {
            return Err(DeviceError::Invalid {
                field: "thermal".into(),
                value: "a table".into(),
                reason: "needs a [motors] table: the winding's current is τ / torque_constant_nm_per_a, its limits the motors' ratings".into(),
            });
        };
        if th.max_winding - th.derate_band <= th.ambient {
            return Err(invalid(
                "derate_band_k",
                th.derate_band,
                format!(
                    "leaves no room between ambient_c = {} °C and max_winding_c = {} °C: the band must end above the ambient",
                    th.ambient, th.max_winding
                ),
            ));
        }
        // The continuous rating is the torque the winding bears indefinitely: held, it must not
        // heat the winding past its limit, or the limit it falls back to would overheat it.
        let hot = th.steady_temperature(m.continuous_torque, m.torque_constant);
        if hot > th.max_winding {
            return Err(DeviceError::Invalid {
                field: "motors.continuous_torque_nm".into(),
                value: m.continuous_torque.to_string(),
                reason: format!(
                    "heats the winding to {hot:.1} °C when held (ambient_c + thermal_resistance_k_per_w × winding_resistance_ohm × \
                     (τ/k_t)²), above thermal.max_winding_c = {} °C: at most {:.4} N·m",
                    th.max_winding,
                    th.torque_at_limit(m.torque_constant)
                ),
            });
        }
    }
    if let Some(index) = p.encoders.as_ref().and_then(|e| e.index) {
        // The index must lie where the cranks can go, or homing never sees it.
        for (k, leg) in p.legs.iter().enumerate() {
            let reach = (leg.workspace / (2.0 * leg.l1)).asin();
            if index.abs() >= reach {
                return Err(DeviceError::Invalid {
                    field: "encoders.index_deg".into(),
                    value: index.to_degrees().to_string(),
                    reason: format!(
                        "lies outside leg {}'s joint range of ±{:.2}°: homing would never reach it",
                        k + 1,
                        reach.to_degrees()
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Range of |p_i5 − p_i3| over the whole workspace cube, exactly, with the points that attain
/// its ends. In leg i's plane, d_a = W_a + p_a − c_a depends on W_a only and
/// d_n = W_n + p_n − c_n − l1 cos θ_i on (W_n, θ_i) only, so over the cube (d_a, d_n) sweeps a
/// rectangle: |d| is smallest at the rectangle's point nearest the origin and largest at a corner.
pub struct LegReach {
    pub min: f64,
    pub min_at: [f64; 3],
    pub max: f64,
    pub max_at: [f64; 3],
}

pub fn leg_reach(dev: &Device, i: usize) -> LegReach {
    let (_, a, n) = triad(i);
    let p = &dev.params.legs;
    let li = &p[i];
    let half = |k: usize| dev.legs[k].half_side;
    let ka = li.platform_joint[0] - li.coupler_joint[0];
    let kn = li.platform_joint[1] - li.coupler_joint[1];
    let cos_lo = dev.legs[i].theta_max.cos();
    // d_a over W_a ∈ [S_a − h_a, S_a + h_a]; d_n over W_n and l1 cos θ_i ∈ [l1 cos θmax, l1].
    let (a0, a1) = (p[a].s - half(a) + ka, p[a].s + half(a) + ka);
    let (n0, n1) = (p[n].s - half(n) + kn - li.l1, p[n].s + half(n) + kn - li.l1 * cos_lo);
    // A workspace point (in R) realising a given (d_a, d_n) inside the rectangle.
    let point = |da: f64, dn: f64| -> [f64; 3] {
        let wa = da - ka;
        // Prefer W_n at the centre and solve for θ_i; else put θ_i at a bound and solve W_n.
        let c = (p[n].s + kn - dn) / li.l1;
        let (wn, cth) = if c >= cos_lo && c <= 1.0 {
            (p[n].s, c)
        } else {
            let cth = if c > 1.0 { 1.0 } else { cos_lo };
            (dn - kn + li.l1 * cth, cth)
        };
        let mut w = [0.0; 3];
        w[i] = li.s + li.l1 * (1.0 - cth * cth).max(0.0).sqrt();
        w[a] = wa;
        w[n] = wn;
        w
    };
    let (da, dn) = (0f64.clamp(a0, a1), 0f64.clamp(n0, n1));
    let min = da.hypot(dn);
    let min_at = point(da, dn);
    let (da, dn) = (if a0.abs() > a1.abs() { a0 } else { a1 }, if n0.abs() > n1.abs() { n0 } else { n1 });
    let max = da.hypot(dn);
    let max_at = point(da, dn);
    LegReach { min, min_at, max, max_at }
}

/// Every leg keeps |p_i5 − p_i3| strictly inside (|l4 − l5|, l4 + l5), less the margin, over the
/// whole workspace (MODEL.md §3): outside it the leg's elbow passes a singularity.
pub fn check_leg_band(dev: &Device) -> Result<(), DeviceError> {
    let margin = dev.params.singularity_margin;
    for i in 0..3 {
        let (lo, hi) = dev.singular_radii(i);
        let r = leg_reach(dev, i);
        let bad = if r.min <= lo + margin {
            Some((r.min, r.min_at, "within the margin of (or inside)", lo))
        } else if r.max >= hi - margin {
            Some((r.max, r.max_at, "within the margin of (or beyond)", hi))
        } else {
            None
        };
        if let Some((dist, at, side, radius)) = bad {
            return Err(DeviceError::LegBand {
                leg: i + 1,
                dist_mm: dist / MM,
                x_mm: at[0] / MM,
                y_mm: at[1] / MM,
                z_mm: at[2] / MM,
                side,
                radius_mm: radius / MM,
                lo_mm: lo / MM,
                hi_mm: hi / MM,
                margin_mm: margin / MM,
                min_mm: r.min / MM,
                max_mm: r.max / MM,
            });
        }
    }
    Ok(())
}
