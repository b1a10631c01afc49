//! Real-time scheduling for the servo thread: SCHED_FIFO, mlockall and a CPU wake-up latency
//! request when the OS grants them (the loop runs anyway when it does not, and reports what it
//! got), and absolute-deadline sleeping with clock_nanosleep(TIMER_ABSTIME) plus a final spin.

use std::fs::File;
use std::io::Write;

/// What the OS granted the servo thread.
#[derive(Clone, Debug, PartialEq)]
pub struct RtPolicy {
    /// e.g. "SCHED_FIFO priority 80" or "SCHED_OTHER (SCHED_FIFO refused: ...)".
    pub policy: String,
    pub fifo: bool,
    pub memory_locked: bool,
    /// The CPU wake-up latency request (PM QoS, /dev/cpu_dma_latency = 0) is held.
    pub latency_qos: bool,
}

/// Holds what `request` obtained for as long as it lives: dropping it closes the latency
/// request (the kernel drops it with the file) and undoes mlockall.
pub struct RtGuard {
    _qos: Option<File>,
    memory_locked: bool,
}

impl Drop for RtGuard {
    fn drop(&mut self) {
        if self.memory_locked {
            unlock_memory();
        }
    }
}

/// How many running sessions hold the memory lock. mlockall is process-wide: the first
/// session locks, the last one to end unlocks, so two sessions at once keep each other's
/// memory locked.
static MEMORY_LOCKS: std::sync::Mutex<usize> = std::sync::Mutex::new(0);

fn lock_memory() -> bool {
    let mut n = MEMORY_LOCKS.lock().unwrap_or_else(|e| e.into_inner());
    // SAFETY: plain syscall with valid flags.
    if *n == 0 && unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
        return false;
    }
    *n += 1;
    true
}

fn unlock_memory() {
    let mut n = MEMORY_LOCKS.lock().unwrap_or_else(|e| e.into_inner());
    *n = n.saturating_sub(1);
    if *n == 0 {
        // SAFETY: no arguments; undoes mlockall.
        unsafe { libc::munlockall() };
    }
}

/// Sessions holding the memory lock now (for tests).
pub fn memory_lock_holders() -> usize {
    *MEMORY_LOCKS.lock().unwrap_or_else(|e| e.into_inner())
}

/// Ask the kernel's PM QoS for zero CPU wake-up latency, as cyclictest does: idle CPUs then
/// poll instead of entering idle states (in a VM, instead of halting the virtual CPU), which
/// takes tens of microseconds off every wake-up. Held while the file stays open.
fn cpu_latency_qos() -> Option<File> {
    let mut f = std::fs::OpenOptions::new().write(true).open("/dev/cpu_dma_latency").ok()?;
    f.write_all(&0i32.to_ne_bytes()).ok()?;
    Some(f)
}

/// Ask for what `opts` asks for on the calling thread: SCHED_FIFO at its priority (None: stay
/// SCHED_OTHER), a CPU to run on, locked memory and zero CPU wake-up latency; report what was
/// granted. Whatever is refused, the loop runs anyway.
pub fn request(opts: &RealTime) -> (RtPolicy, RtGuard) {
    let (fifo, mut policy) = match opts.fifo_priority {
        Some(priority) => {
            let param = libc::sched_param { sched_priority: priority };
            // SAFETY: plain syscall on the calling thread with a valid argument.
            let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
            if rc == 0 {
                (true, format!("SCHED_FIFO priority {priority}"))
            } else {
                (false, format!("SCHED_OTHER (SCHED_FIFO refused: {})", std::io::Error::from_raw_os_error(rc)))
            }
        }
        None => (false, "SCHED_OTHER (not requested)".to_string()),
    };
    if let Some(cpu) = opts.cpu {
        policy.push_str(&match pin_to(cpu) {
            Ok(()) => format!(", on CPU {cpu}"),
            Err(e) => format!(", CPU {cpu} refused: {e}"),
        });
    }
    let memory_locked = opts.lock_memory && lock_memory();
    let qos = if opts.latency_qos { cpu_latency_qos() } else { None };
    if opts.latency_qos {
        policy.push_str(if qos.is_some() { ", CPU latency 0 µs" } else { ", CPU latency request refused" });
    }
    let rt = RtPolicy { policy, fifo, memory_locked, latency_qos: qos.is_some() };
    (rt, RtGuard { _qos: qos, memory_locked })
}

/// Keep the calling thread, and the threads it starts from now on, off `cpu` (the servo's):
/// its allowed set less that one. Refused if nothing would be left.
pub fn avoid_cpu(cpu: usize) -> Result<(), String> {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(format!("past the {} CPUs a set can name", libc::CPU_SETSIZE));
    }
    // SAFETY: a zeroed cpu_set_t is a valid set for sched_getaffinity to fill; CPU_CLR and
    // CPU_COUNT stay within it (checked above); pid 0 is the calling thread.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Err(std::io::Error::last_os_error().to_string());
        }
        libc::CPU_CLR(cpu, &mut set);
        if libc::CPU_COUNT(&set) == 0 {
            return Err(format!("CPU {cpu} is the only one this process may run on"));
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error().to_string())
    }
}

/// Run the calling thread on `cpu` only.
fn pin_to(cpu: usize) -> Result<(), String> {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(format!("past the {} CPUs a set can name", libc::CPU_SETSIZE));
    }
    // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET stays within it (checked above);
    // sched_setaffinity(0) applies to the calling thread.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error().to_string())
    }
}

/// How to run in real time.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RealTime {
    /// Ask for SCHED_FIFO at this priority (None: stay SCHED_OTHER).
    #[schemars(range(min = 1, max = 99))]
    pub fifo_priority: Option<i32>,
    /// Lock the process's memory (mlockall), so that no page fault stalls the loop.
    pub lock_memory: bool,
    /// Hold a zero CPU wake-up latency request (PM QoS) while running.
    pub latency_qos: bool,
    /// Spin for the last part of each wait (s), at most `MAX_SPIN_SHARE` of the period.
    #[schemars(range(min = 0.0), extend("unit" = "s"))]
    pub spin: f64,
    /// After a stall past the next release point: go on from the latest one (skip) or run
    /// every tick late (catch-up).
    pub overrun: Overrun,
    /// Pin the servo thread to this CPU (None: wherever the OS runs it).
    pub cpu: Option<usize>,
}

/// The spin never takes more than this share of a period, so that the servo thread sleeps in
/// every period: the kernel's real-time throttling stops a SCHED_FIFO thread that never
/// sleeps for 50 ms of every second.
pub const MAX_SPIN_SHARE: f64 = 0.7;

impl Default for RealTime {
    fn default() -> Self {
        // 70 µs: waking up on this kind of virtual machine takes up to tens of µs, and spinning
        // longer than that makes the loop miss fewer deadlines (measured against 30, 50 and
        // 80 µs at 10 kHz); at 10 kHz it leaves the thread asleep about a quarter of each period.
        RealTime { fifo_priority: Some(80), lock_memory: true, latency_qos: true, spin: 70e-6, overrun: Overrun::Skip, cpu: None }
    }
}

/// What the loop does when a stall has taken it more than a period past its next release point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub enum Overrun {
    /// Go on from the latest release point passed, and count the ones passed over, as a
    /// periodic real-time task does: after a 10 ms stall at 10 kHz the device gets one late
    /// update, not a hundred back to back on the same sensor state.
    #[serde(rename = "skip")]
    Skip,
    /// Run every tick, late, until the loop is back on schedule.
    #[serde(rename = "catch-up")]
    CatchUp,
}

impl Overrun {
    pub const ALL: [Overrun; 2] = [Overrun::Skip, Overrun::CatchUp];

    pub fn name(self) -> &'static str {
        match self {
            Overrun::Skip => "skip",
            Overrun::CatchUp => "catch-up",
        }
    }
}

/// The absolute schedule of a real-time run: release points t_k = start + (first + k) T for
/// k < len, with its misses (ticks begun more than a period late) and the release points an
/// `Overrun::Skip` passed over.
#[derive(Clone, Debug)]
pub struct Schedule {
    start: u64,
    first: u64,
    period: u64,
    len: u64,
    k: u64,
    pub ran: u64,
    pub misses: u64,
    pub skipped: u64,
}

impl Schedule {
    /// From a clock start and the present (ns): the first release point is the next whole
    /// period after `now`, so that the first tick can be on time.
    pub fn new(start: u64, now: u64, period: u64, len: u64) -> Schedule {
        Schedule { start, first: (now - start) / period + 1, period, len, k: 0, ran: 0, misses: 0, skipped: 0 }
    }

    /// The next release point (ns), None after the last.
    pub fn next(&self) -> Option<u64> {
        (self.k < self.len).then(|| self.start + (self.first + self.k) * self.period)
    }

    /// The tick for release point `due` began at `begun`: its lateness (ns).
    pub fn begin(&mut self, due: u64, begun: u64) -> u64 {
        if begun > due + self.period {
            self.misses += 1;
        }
        self.ran += 1;
        begun.saturating_sub(due)
    }

    /// The tick ended at `now`: on to the next release point, or, under `Overrun::Skip` when
    /// that is already more than a period past, to the latest one passed.
    pub fn end(&mut self, now: u64, overrun: Overrun) {
        self.k += 1;
        if overrun == Overrun::Skip && now > self.start + (self.first + self.k + 1) * self.period {
            let latest = ((now - self.start) / self.period - self.first).min(self.len);
            self.skipped += latest - self.k;
            self.k = latest;
        }
    }
}

/// Sleep until CLOCK_MONOTONIC reaches `deadline_ns − spin_ns`, then spin to `deadline_ns`.
#[inline]
pub fn sleep_until(deadline_ns: u64, spin_ns: u64) {
    let wake = deadline_ns.saturating_sub(spin_ns);
    let ts = libc::timespec { tv_sec: (wake / 1_000_000_000) as libc::time_t, tv_nsec: (wake % 1_000_000_000) as libc::c_long };
    loop {
        // SAFETY: valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let rc = unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
        if rc != libc::EINTR {
            break;
        }
    }
    while rcube_hal::clock::monotonic_ns() < deadline_ns {
        std::hint::spin_loop();
    }
}
