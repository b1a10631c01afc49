//! The Z-width's trial and bisection on the prototype's twin.

use crate::common;

use common::prototype;
use rcube_runtime::zwidth;
use rcube_runtime::SessionConfig;

#[test]
fn a_soft_wall_is_stable_and_a_stiff_one_at_a_low_rate_is_not() {
    let dev = prototype();
    let base = SessionConfig::new(&dev);
    let soft = zwidth::trial(&dev, &base, 10_000.0, 500.0, 0.0).unwrap();
    assert!(soft.stable, "{soft:?}");
    // Within the criterion's bound: the sampled, quantised spring gives back a little more than
    // it took (K q²/2 at each count crossed, q = 20 µm, a tenth of a millijoule here).
    assert!(soft.energy_to_hand.abs() < zwidth::ENERGY, "{soft:?}");
    // The press sinks the handle into the wall: 7 mm of the target's depth, against 300 N/m of
    // arm and 500 N/m of wall.
    assert!(soft.max_penetration > 1e-3, "{soft:?}");
    let stiff = zwidth::trial(&dev, &base, 1000.0, 100_000.0, 0.0).unwrap();
    assert!(!stiff.stable, "{stiff:?}");
    // It rings on: 0.4 s into the press still above a quarter of its early speed, where the
    // arm's damping alone (σ = 8 /s) would have left 4 %.
    let [early, late] = stiff.hold_speed;
    assert!(late > 0.25 * early && !stiff.faulted, "{stiff:?}");
}

#[test]
fn the_bisection_brackets_the_bound_and_a_faster_loop_renders_stiffer() {
    let dev = prototype();
    let base = SessionConfig::new(&dev);
    let (k1, trials) = zwidth::bisect(&dev, &base, 1000.0, 0.0, |_| {}).unwrap();
    assert!(k1 > zwidth::K_RANGE.0 && k1 < zwidth::K_RANGE.1, "{k1}");
    // The bound is stable; the next trial above it within the ratio is not.
    let at = trials.iter().find(|t| t.stiffness == k1).expect("the bound was tried");
    assert!(at.stable);
    let above = trials.iter().filter(|t| t.stiffness > k1).map(|t| t.stiffness).fold(f64::INFINITY, f64::min);
    assert!(above / k1 <= zwidth::K_RATIO * 1.0001 && !trials.iter().find(|t| t.stiffness == above).unwrap().stable);
    let (k5, _) = zwidth::bisect(&dev, &base, 5000.0, 0.0, |_| {}).unwrap();
    assert!(k5 > k1, "5 kHz {k5} N/m against 1 kHz {k1} N/m");
}
