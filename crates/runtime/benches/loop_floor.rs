//! The machine's own floor for the servo loop, printed by `make bench` beside the loop's figures.
//!
//! 1. An empty loop on the servo loop's schedule: its own thread, 10 kHz absolute deadlines,
//!    `clock_nanosleep` then the same final spin, SCHED_FIFO, locked memory, the CPU latency
//!    request and the overrun policy, all through `rcube_runtime::rt` exactly as the servo loop
//!    uses them, with nothing in the tick. Misses and lateness here are the machine's, not the loop's.
//! 2. A stall probe: a thread at SCHED_FIFO that only reads the clock in a busy loop, with no
//!    system call, so that every gap between two readings is time the core was taken away from
//!    it (interrupts, or a hypervisor running something else on the physical core). It spins in
//!    half-second bursts with half-second rests, to stay inside the kernel's real-time
//!    throttling budget (95 % of each second by default).
//!
//! `cargo bench -p rcube-runtime --bench loop_floor -- [--seconds S]` (default 60).

use rcube_runtime::hal::clock::monotonic_ns;
use rcube_runtime::{rt, Histogram, RealTime, Schedule};

const PERIOD_NS: u64 = 100_000;

fn seconds() -> f64 {
    let args: Vec<String> = std::env::args().collect();
    match args.iter().position(|a| a == "--seconds") {
        Some(i) => args
            .get(i + 1)
            .and_then(|s| s.parse::<f64>().ok())
            .filter(|s| *s > 0.0 && s.is_finite())
            .unwrap_or_else(|| panic!("--seconds needs a positive number of seconds")),
        None => 60.0,
    }
}

fn empty_loop(secs: f64, opts: RealTime) -> String {
    std::thread::spawn(move || {
        let (policy, guard) = rt::request(&opts);
        let spin_ns = (opts.spin * 1e9) as u64;
        let ticks = (secs * 1e9 / PERIOD_NS as f64) as u64;
        let mut lateness = Histogram::new();
        let mut schedule = Schedule::new(0, monotonic_ns(), PERIOD_NS, ticks);
        while let Some(due) = schedule.next() {
            rt::sleep_until(due, spin_ns);
            let late = schedule.begin(due, monotonic_ns());
            lateness.add(late as f64 * 1e-9);
            schedule.end(monotonic_ns(), opts.overrun);
        }
        drop(guard);
        format!(
            "empty loop, 10 kHz, {secs} s, spin {:.0} µs, {}: deadline misses {} and release points skipped {} \
             of {ticks} ({:.3} % together), start lateness p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs",
            opts.spin * 1e6,
            policy.policy,
            schedule.misses,
            schedule.skipped,
            100.0 * (schedule.misses + schedule.skipped) as f64 / ticks as f64,
            lateness.quantile(0.5) * 1e6,
            lateness.quantile(0.99) * 1e6,
            lateness.max() * 1e6
        )
    })
    .join()
    .expect("the empty loop's thread panicked")
}

fn stall_probe(secs: f64) -> String {
    std::thread::spawn(move || {
        let (policy, guard) = rt::request(&RealTime::default());
        let (mut over20, mut over100, mut over1000) = (0u64, 0u64, 0u64);
        let (mut lost, mut spun, mut max) = (0u64, 0u64, 0u64);
        let bursts = (secs / 1.0).ceil().max(1.0) as u64;
        for _ in 0..bursts {
            let t0 = monotonic_ns();
            let end = t0 + 500_000_000;
            let mut prev = t0;
            while prev < end {
                let t = monotonic_ns();
                let gap = t - prev;
                if gap > 20_000 {
                    over20 += 1;
                    lost += gap;
                }
                over100 += (gap > 100_000) as u64;
                over1000 += (gap > 1_000_000) as u64;
                max = max.max(gap);
                prev = t;
            }
            spun += prev - t0;
            std::thread::sleep(std::time::Duration::from_millis(500));
        }
        drop(guard);
        let s = spun as f64 * 1e-9;
        format!(
            "stall probe, {s:.1} s of busy clock reads, {}: gaps > 20 µs {over20} ({:.1}/s), > 100 µs {over100} \
             ({:.1}/s), > 1 ms {over1000}, max {:.1} µs; {:.3} % of the time taken away",
            policy.policy,
            over20 as f64 / s,
            over100 as f64 / s,
            max as f64 * 1e-3,
            100.0 * lost as f64 / spun as f64
        )
    })
    .join()
    .expect("the stall probe's thread panicked")
}

fn main() {
    let secs = seconds();
    println!("== the machine's floor (nothing in the tick)");
    println!("{}", empty_loop(secs, RealTime::default()));
    println!("{}", empty_loop(secs, RealTime { fifo_priority: None, ..RealTime::default() }));
    println!("{}", stall_probe(secs));
}
