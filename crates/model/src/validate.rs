//! Validation of a device description. Messages use the device file's names and units.

use crate::device::{Device, DeviceParams};
use crate::error::DeviceError;
use crate::frames::triad;
use crate::units::{G, KG_MM2, MM, RPM};

/// A value converted back to the file's units, rounded to 12 significant digits so that it
/// reads as written (−15.7 g, not −15.699999999999998 after the round trip through SI).
pub(crate) fn as_written(v: f64, scale: f64) -> f64 {
    let x = v / scale;
    if !x.is_finite() || x == 0.0 {
        return x;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

fn finite(field: String, v: f64, scale: f64) -> Result<(), DeviceError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(DeviceError::NotFinite { field, value: as_written(v, scale) })
    }
}

fn positive(field: String, v: f64, scale: f64) -> Result<(), DeviceError> {
    finite(field.clone(), v, scale)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(DeviceError::NotPositive { field, value: as_written(v, scale) })
    }
}

/// Presence is the loader's job; this checks values: finite, positive where physical,
/// parallelograms closed, cranks able to reach the workspace.
pub fn check(p: &DeviceParams) -> Result<(), DeviceError> {
    let b = &p.base;
    finite("base.beta_deg".into(), b.beta.to_degrees(), 1.0)?;
    finite("base.gamma_deg".into(), b.gamma.to_degrees(), 1.0)?;
    finite("base.alpha_deg".into(), b.alpha.to_degrees(), 1.0)?;
    finite("base.gravity_m_s2".into(), b.gravity, 1.0)?;
    if b.gravity < 0.0 {
        return Err(DeviceError::Invalid {
            field: "base.gravity_m_s2".into(),
            value: b.gravity.to_string(),
            reason: "must be zero or positive (its direction is −z(W))".into(),
        });
    }
    positive("platform.mass_g".into(), p.platform_mass, G)?;
    for (k, l) in p.legs.iter().enumerate() {
        let n = k + 1;
        let f = |name: &str| format!("leg{n}.{name}");
        for (name, v) in [
            ("s_mm", l.s),
            ("workspace_mm", l.workspace),
            ("l1_mm", l.l1),
            ("l2_mm", l.l2),
            ("l3_mm", l.l3),
            ("l4_mm", l.l4),
            ("l5_mm", l.l5),
        ] {
            positive(f(name), v, MM)?;
        }
        for (name, v) in [("m1_g", l.m1), ("m2_g", l.m2), ("m3_g", l.m3), ("m4_g", l.m4), ("m5_g", l.m5)] {
            positive(f(name), v, G)?;
        }
        for (name, v) in
            [("i1_kg_mm2", l.i1), ("i3_kg_mm2", l.i3), ("i4_kg_mm2", l.i4), ("i5_kg_mm2", l.i5), ("rotor_kg_mm2", l.rotor)]
        {
            positive(f(name), v, KG_MM2)?;
        }
        for (name, v) in [("lm1_mm", l.lm1), ("lm3_mm", l.lm3)] {
            finite(f(name), v, MM)?;
        }
        for (name, v) in
            [("lm4_mm", l.lm4), ("lm5_mm", l.lm5), ("coupler_joint_mm", l.coupler_joint), ("platform_joint_mm", l.platform_joint)]
        {
            for (j, x) in v.iter().enumerate() {
                finite(format!("leg{n}.{name}[{j}]"), *x, MM)?;
            }
        }
        // The coupler translates only if links i1 and i3 form a parallelogram (§3).
        if (l.l3 - l.l1).abs() > 1e-9 {
            return Err(DeviceError::Invalid {
                field: f("l3_mm"),
                value: format!("{}", as_written(l.l3, MM)),
                reason: format!("must equal l1_mm = {} (links i1 and i3 form a parallelogram)", as_written(l.l1, MM)),
            });
        }
        // Eq. (2): W = 2 l1 sin(θ_T/2) needs θ_T/2 < 90°.
        if l.workspace >= 2.0 * l.l1 {
            return Err(DeviceError::Unreachable {
                leg: n,
                side_mm: as_written(l.workspace, MM),
                l1_mm: as_written(l.l1, MM),
                min_l1_mm: as_written(l.workspace / 2.0, MM),
            });
        }
    }
    for j in 0..3 {
        let w = &p.wrist;
        finite(format!("wrist.gain_deg_per_unit[{j}]"), w.gain[j].to_degrees(), 1.0)?;
        finite(format!("wrist.offset[{j}]"), w.offset[j], 1.0)?;
        if w.gain[j] == 0.0 {
            return Err(DeviceError::Invalid {
                field: format!("wrist.gain_deg_per_unit[{j}]"),
                value: "0".into(),
                reason: "must not be zero".into(),
            });
        }
    }
    if let Some(m) = &p.motors {
        positive("motors.torque_constant_nm_per_a".into(), m.torque_constant, 1.0)?;
        positive("motors.continuous_torque_nm".into(), m.continuous_torque, 1.0)?;
        positive("motors.peak_torque_nm".into(), m.peak_torque, 1.0)?;
        positive("motors.max_speed_rpm".into(), m.max_speed, RPM)?;
        if m.peak_torque < m.continuous_torque {
            return Err(DeviceError::Invalid {
                field: "motors.peak_torque_nm".into(),
                value: m.peak_torque.to_string(),
                reason: format!("must be at least continuous_torque_nm = {}", m.continuous_torque),
            });
        }
    }
    if let Some(f) = &p.friction {
        for (name, v) in [("friction.viscous_nm_s_per_rad", f.viscous), ("friction.coulomb_nm", f.coulomb)] {
            finite(name.into(), v, 1.0)?;
            if v < 0.0 {
                return Err(DeviceError::Invalid {
                    field: name.into(),
                    value: v.to_string(),
                    reason: "must be zero or positive".into(),
                });
            }
        }
    }
    if let Some(e) = &p.encoders {
        if e.counts_per_turn == 0 {
            return Err(DeviceError::Invalid {
                field: "encoders.counts_per_turn".into(),
                value: "0".into(),
                reason: "must be positive".into(),
            });
        }
    }
    if let Some(r) = p.wrist.resolution {
        positive("wrist.resolution".into(), r, 1.0)?;
    }
    finite("validation.singularity_margin_mm".into(), p.singularity_margin, MM)?;
    if p.singularity_margin < 0.0 {
        return Err(DeviceError::Invalid {
            field: "validation.singularity_margin_mm".into(),
            value: as_written(p.singularity_margin, MM).to_string(),
            reason: "must be zero or positive".into(),
        });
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
    let half = |k: usize| p[k].l1 * dev.legs[k].theta_max.sin();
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
