//! Real-time scheduling for the servo thread: SCHED_FIFO and mlockall when the OS grants them
//! (the loop runs anyway when it does not, and reports what it got), and absolute-deadline
//! sleeping with clock_nanosleep(TIMER_ABSTIME) plus an optional final spin.

/// What the OS granted the servo thread.
#[derive(Clone, Debug, PartialEq)]
pub struct RtPolicy {
    /// e.g. "SCHED_FIFO priority 80" or "SCHED_OTHER (SCHED_FIFO refused: ...)".
    pub policy: String,
    pub fifo: bool,
    pub memory_locked: bool,
}

/// Ask for SCHED_FIFO at `priority` for the calling thread and lock memory.
pub fn request(priority: i32, lock_memory: bool) -> RtPolicy {
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: plain syscalls on the calling thread with valid arguments.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    let (fifo, policy) = if rc == 0 {
        (true, format!("SCHED_FIFO priority {priority}"))
    } else {
        (false, format!("SCHED_OTHER (SCHED_FIFO refused: {})", std::io::Error::from_raw_os_error(rc)))
    };
    let memory_locked = lock_memory && unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0;
    RtPolicy { policy, fifo, memory_locked }
}

/// Stay SCHED_OTHER (for comparisons): reports the policy as such.
pub fn normal() -> RtPolicy {
    RtPolicy { policy: "SCHED_OTHER (not requested)".into(), fifo: false, memory_locked: false }
}

/// Undo mlockall at the end of a session.
pub fn release(p: &RtPolicy) {
    if p.memory_locked {
        // SAFETY: no arguments; undoes mlockall.
        unsafe { libc::munlockall() };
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
    while crate::clock::monotonic_ns() < deadline_ns {
        std::hint::spin_loop();
    }
}
