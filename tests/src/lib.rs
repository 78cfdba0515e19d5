//! Test support shared by the integration tests in `tests/tests/`: a counting global allocator,
//! ([`rig`]) starting the real binaries for the two-process tests, and ([`run_to_end`]) a
//! program run to its end under a time limit.
//!
//! Each integration-test binary that proves a no-alloc claim installs [`CountingAlloc`] as its
//! global allocator and measures a closure with [`count_allocations`]. Counts are per thread, so
//! tests running in parallel threads of the same binary do not see each other's allocations.

pub mod rig;
pub mod run_to_end;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// A global allocator that forwards to [`System`] and counts allocations (alloc, alloc_zeroed and
/// realloc) made by the current thread.
pub struct CountingAlloc;

// SAFETY: every method forwards to the system allocator with the caller's arguments unchanged;
// the counter is a const-initialised thread-local `Cell`, which does not allocate.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: forwarded contract.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: forwarded contract.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded contract.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: forwarded contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

fn bump() {
    // `try_with` so that an allocation during thread teardown is not a panic.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

/// Allocations made by the current thread so far (only meaningful where [`CountingAlloc`] is the
/// global allocator).
#[must_use]
pub fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// Runs `f` and returns its result with the number of allocations it made on this thread.
pub fn count_allocations<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = allocations();
    let r = f();
    (r, allocations() - before)
}
