//! The two runners of the same tick: real time (absolute release points on CLOCK_MONOTONIC,
//! the schedule of `rt::Schedule`) and stepped (a simulated clock, deterministic).

use super::Servo;
use crate::error::RuntimeError;
use crate::rt::{self, RealTime, RtPolicy, Schedule, MAX_SPIN_SHARE};
use crate::telemetry::Histogram;
use rcube_hal::clock::{monotonic_ns, Clock};
use rcube_hal::{zero_and_disable, HapticDevice};

/// Timing of a run.
#[derive(Clone, Debug)]
pub struct RunStats {
    pub ticks: u64,
    pub wall_time: f64,
    /// Start lateness against the absolute schedule (s).
    pub lateness: Histogram,
    /// Tick start to torque written (s).
    pub compute: Histogram,
    /// Ticks that started more than one period late.
    pub deadline_misses: u64,
    /// Release points passed over after a stall (`Overrun::Skip`): no tick ran for them.
    pub skipped: u64,
    pub rt_policy: RtPolicy,
    /// The final spin of each wait that the run used (s; 0 on a simulated clock).
    pub spin: f64,
}

/// Run the `ticks` release points t_k = k T of an absolute schedule on CLOCK_MONOTONIC (from
/// the clock's start), on the calling thread: one tick each, except those `Overrun::Skip`
/// passes over after a stall (counted in `skipped`). `between` runs after each tick (off the
/// critical path): the session uses it to apply scheduled parameter changes.
pub fn run_realtime<D: HapticDevice>(
    servo: &mut Servo<D>,
    clock: &Clock,
    ticks: u64,
    opts: RealTime,
    mut between: impl FnMut(u64, f64),
) -> RunStats {
    let (policy, guard) = rt::request(&opts);
    let period_ns = (1e9 / servo.model.config.rate_hz).round() as u64;
    let spin_ns = ((opts.spin.max(0.0) * 1e9) as u64).min((period_ns as f64 * MAX_SPIN_SHARE) as u64);
    let start = clock.start_ns();
    let mut lateness = Histogram::new();
    let mut compute = Histogram::new();
    if let Some(s) = servo.device.simulation() {
        s.begin();
    }
    let t_begin = monotonic_ns();
    let mut schedule = Schedule::new(start, t_begin, period_ns, ticks);
    while let Some(due) = schedule.next() {
        rt::sleep_until(due, spin_ns);
        let begun = monotonic_ns();
        let late = schedule.begin(due, begun) as f64 * 1e-9;
        let scheduled = (due - start) as f64 * 1e-9;
        let mut rec = servo.tick(scheduled, late);
        rec.compute = servo.written_ns().saturating_sub(begun) as f64 * 1e-9;
        lateness.add(late);
        compute.add(rec.compute);
        servo.publish(rec);
        between(schedule.ran - 1, scheduled);
        schedule.end(monotonic_ns(), opts.overrun);
        if servo.stop_finished() {
            break;
        }
    }
    let wall = (monotonic_ns() - t_begin) as f64 * 1e-9;
    drop(guard);
    RunStats {
        ticks: schedule.ran,
        wall_time: wall,
        lateness,
        compute,
        deadline_misses: schedule.misses,
        skipped: schedule.skipped,
        rt_policy: policy,
        spin: spin_ns as f64 * 1e-9,
    }
}

/// Run a runner on the servo; should it panic, write zero torque and disable the device at once
/// and report the panic as an error (the servo's `Drop` would too, later: a crashed loop must
/// not leave the motors driven while its caller unwinds).
pub fn zero_on_panic<D: HapticDevice, T>(servo: &mut Servo<D>, run: impl FnOnce(&mut Servo<D>) -> T) -> Result<T, RuntimeError> {
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(&mut *servo)));
    if r.is_err() {
        zero_and_disable(&mut servo.device);
    }
    r.map_err(|_| RuntimeError::Panicked)
}

/// Run `ticks` ticks on a simulated clock: t_k = k T exactly, no sleeping, deterministic.
/// Compute times are measured for the statistics but kept out of the records.
pub fn run_stepped<D: HapticDevice>(servo: &mut Servo<D>, clock: &Clock, ticks: u64, between: impl FnMut(u64, f64)) -> RunStats {
    let period_ns = 1e9 / servo.model.config.rate_hz;
    stepped(servo, clock, ticks, |k| ((k as f64 * period_ns).round() as u64 as f64 * 1e-9, 0.0), between)
}

/// Run one tick at each of the release points `times` (session s, with how late each tick
/// began) on a simulated clock: the stepped playback of a real-time recording follows its
/// recorded schedule, gaps after stalls and late starts included, so that the time-driven
/// parts of the loop (ramps, watchdog, timing supervision) replay exactly.
pub fn run_stepped_at<D: HapticDevice>(
    servo: &mut Servo<D>,
    clock: &Clock,
    times: &[(f64, f64)],
    between: impl FnMut(u64, f64),
) -> RunStats {
    stepped(servo, clock, times.len() as u64, |k| times[k as usize], between)
}

fn stepped<D: HapticDevice>(
    servo: &mut Servo<D>,
    clock: &Clock,
    ticks: u64,
    time_of: impl Fn(u64) -> (f64, f64),
    mut between: impl FnMut(u64, f64),
) -> RunStats {
    let mut compute = Histogram::new();
    clock.set_ns(0);
    if let Some(s) = servo.device.simulation() {
        s.begin();
    }
    let t_begin = monotonic_ns();
    let mut ran = ticks;
    for k in 0..ticks {
        let (t, late) = time_of(k);
        clock.set_ns((t * 1e9).round() as u64);
        let begun = monotonic_ns();
        let rec = servo.tick(t, late);
        compute.add(servo.written_ns().saturating_sub(begun) as f64 * 1e-9);
        servo.publish_waiting(rec);
        between(k, t);
        if servo.stop_finished() {
            ran = k + 1;
            break;
        }
    }
    let wall = (monotonic_ns() - t_begin) as f64 * 1e-9;
    let mut lateness = Histogram::new();
    lateness.add(0.0);
    RunStats {
        ticks: ran,
        wall_time: wall,
        lateness,
        compute,
        deadline_misses: 0,
        skipped: 0,
        spin: 0.0,
        rt_policy: RtPolicy { policy: "stepped (simulated clock)".into(), fifo: false, memory_locked: false, latency_qos: false },
    }
}
