//! A counting global allocator for the allocation-free tests: it counts allocations made on
//! the calling thread while `counted` runs (other threads of the harness do not disturb it).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;
// Both per thread: whether this thread counts, and its count, so that tests counting on
// other threads at the same time add nothing here.
thread_local! {
    static COUNT_HERE: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
    static FREES: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNT_HERE.try_with(|c| c.get()).unwrap_or(false) {
            let _ = ALLOCS.try_with(|n| n.set(n.get() + 1));
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        if COUNT_HERE.try_with(|c| c.get()).unwrap_or(false) {
            let _ = FREES.try_with(|n| n.set(n.get() + 1));
        }
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Run `f` and return its result with the number of allocations it made on this thread.
pub fn counted<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let before = ALLOCS.with(Cell::get);
    COUNT_HERE.with(|c| c.set(true));
    let r = f();
    COUNT_HERE.with(|c| c.set(false));
    (r, ALLOCS.with(Cell::get) - before)
}

/// Run `f` and return its result with the allocations and the frees it made on this thread.
#[allow(dead_code)]
pub fn counted_both<R>(f: impl FnOnce() -> R) -> (R, usize, usize) {
    let frees = FREES.with(Cell::get);
    let (r, n) = counted(f);
    (r, n, FREES.with(Cell::get) - frees)
}
