//! A bounded property test of hostile command streams: random external forces (NaN, inf,
//! ±1e300, huge and ordinary), scene switches (valid and past the table), compensation
//! toggles and bursts of updates reach the loop through its triple buffer. Whatever comes, the
//! torque written never exceeds the motor limits, the force it puts on the hand (from the
//! torque and the model) never exceeds the force limit, and a finite force within reach is
//! never dropped silently: it is applied, or a fault says why not.

use crate::common;

use common::{builtin, prototype};
use rcube_model::{dynamics, Configuration, Vector3};
use rcube_runtime::hal::clock::Clock;
use rcube_runtime::render::Scene;
use rcube_runtime::{
    ControlParams, External, HandScript, HapticDevice, Safety, SafetyConfig, Servo, ServoConfig, Twin, TwinConfig,
};

/// The tests' splitmix64, with a pick.
struct Rng(common::SplitMix64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn unit(&mut self) -> f64 {
        self.0.unit()
    }
    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[(self.next() % xs.len() as u64) as usize]
    }
}

/// A force component: in half the streams anything (NaN and inf latch a fault, as they must),
/// in the others finite and huge (f64::MAX itself overflows on the way into the device frame,
/// and is a latched `non_finite_force`).
fn hostile_value(r: &mut Rng, finite: bool) -> f64 {
    match r.next() % 8 {
        0..=2 if finite => r.pick(&[1e300, -1e300, 1e155, -1e155, f64::MIN_POSITIVE]),
        0 => f64::NAN,
        1 => r.pick(&[f64::INFINITY, f64::NEG_INFINITY]),
        2 => r.pick(&[1e300, -1e300, 1e155, -1e155, f64::MAX, f64::MIN_POSITIVE]),
        _ => (r.unit() - 0.5) * 12.0, // ±6 N: over and under the 4 N limit
    }
}

#[test]
fn no_command_stream_pushes_past_the_limits_or_is_dropped_silently() {
    let dev = prototype();
    let limits = SafetyConfig::for_device(&dev);
    let scenes = vec![builtin("free"), builtin("spring"), std::sync::Arc::new(Scene::shipped("wall").unwrap())];
    let mut rng = Rng(common::SplitMix64(0x5eed));
    let mut applied_checks = 0;
    let mut faulted = 0;
    for stream in 0..24 {
        let clock = Clock::simulated();
        let hand = HandScript::parse("circle:radius=0.02,period=1").unwrap();
        let mut twin = Twin::new(dev.clone(), TwinConfig { hand, ..TwinConfig::default() }, clock.clone());
        twin.enable().unwrap();
        let (mut input, output) = triple_buffer::triple_buffer(&ControlParams::default());
        let mut servo = Servo::new(dev.clone(), twin, output, None, Safety::new(limits, &dev), ServoConfig::default())
            .with_scenes(scenes.clone());
        let mut seq = 0;
        let mut current = ControlParams::default();
        for k in 0..3000u64 {
            // A burst of 0..3 updates before the tick (only the last is seen), none most ticks.
            for _ in 0..(if rng.next().is_multiple_of(4) { rng.next() % 4 } else { 0 }) {
                seq += 1;
                let mut p = current;
                match rng.next() % 6 {
                    // Scenes past the table (a latched fault) in the streams that may fault.
                    0 if stream % 2 == 0 => p.scene = rng.pick(&[0, 1, 2]),
                    0 => p.scene = rng.pick(&[0, 1, 2, 7, u16::MAX]),
                    1 => p.gravity_compensation = !p.gravity_compensation,
                    2 => p.feedforward = !p.feedforward,
                    3 => p.external = None,
                    _ => {
                        let finite = stream % 2 == 0;
                        let force = [0; 3].map(|_| hostile_value(&mut rng, finite));
                        p.external = Some(External { force, seq, watchdog: None });
                    }
                }
                current = p;
                input.write(p);
            }
            clock.set_ns(k * 100_000);
            let r = servo.tick(k as f64 * 1e-4, 0.0);
            // The limits, from the torque written and the model.
            for (i, t) in r.torque.iter().enumerate() {
                assert!(t.abs() <= limits.max_torque[i] * (1.0 + 1e-12), "stream {stream} tick {k}: torque {:?}", r.torque);
            }
            let th = Vector3::from(r.theta);
            let c = Configuration::new(&dev, &th);
            let z = Vector3::zeros();
            let tau_g = if current.gravity_compensation { dynamics::inverse_dynamics_at(&dev, &c, &z, &z, &z, true) } else { z };
            let jd = Vector3::from_fn(|i, _| dev.params.legs[i].l1 * c.cos[i]);
            let f = (Vector3::from(r.torque) - tau_g).component_div(&jd);
            if r.fault_bits == 0 || r.torque != [0.0; 3] {
                assert!(f.norm() <= limits.max_force * (1.0 + 1e-9), "stream {stream} tick {k}: {} N on the hand", f.norm());
            }
            // A finite external force, alone (free space, after the ramp-in), the handle slow and
            // away from the walls: applied as commanded (limited), unless a fault says why not.
            if let Some(e) = current.external {
                let cmd = Vector3::from(e.force);
                let alone = current.scene == 0 && !current.feedforward && r.external_scale == 1.0;
                if alone && cmd.iter().all(|x| x.is_finite()) && cmd.norm() > 0.1 && cmd.norm() < 1e100 && r.fault_bits == 0 {
                    let want = cmd.norm().min(limits.max_force);
                    assert!((dev.c_wr * f).norm() > 0.99 * want, "stream {stream} tick {k}: {cmd:?} gave {f:?}");
                    applied_checks += 1;
                }
            }
        }
        let faults: Vec<_> = servo.safety().faults().map(|f| f.kind).collect();
        if stream % 2 == 0 {
            // Finite commands and valid scenes: at most the limits acted, or the handle went too fast.
            assert!(
                faults.iter().all(|k| matches!(k, rcube_runtime::FaultKind::VelocityLimit | rcube_runtime::FaultKind::Watchdog)),
                "stream {stream}: {faults:?}"
            );
        } else if !faults.is_empty() {
            faulted += 1;
        }
    }
    assert!(applied_checks > 300, "only {applied_checks} ticks checked that a force was applied");
    assert!(faulted >= 6, "only {faulted} of the streams that may fault did");
}
