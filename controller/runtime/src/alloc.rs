//! A counting global allocator with a fixed small-block pool, for the controller process.
//!
//! iceoryx2 0.10 allocates one small `Rc` (48 bytes) for every `loan_uninit()` of a publisher,
//! and frees it when the sample is sent. No port configuration avoids it (`send_copy` loans
//! too). So the controller process puts a fixed pool of small blocks behind its global
//! allocator: it is reserved statically (no heap), switched on when the steady-state cycle
//! begins ([`PoolAlloc::activate`]), and from then on serves every request of at most
//! `BLOCK` bytes and alignment at most 16 from the pool, lock-free (a bitmap of free blocks).
//! Everything else, and a request the full pool cannot serve, goes to the system allocator and
//! is counted.
//!
//! The process reports both figures: *heap* allocations after init (system allocator: the
//! claim "no heap allocation in the steady-state cycle" is that this is 0) and *pool*
//! allocations after init (one per published command), with the pool's high-water mark, which
//! shows the pool never grows past a few blocks.

use core::alloc::{GlobalAlloc, Layout};
use core::cell::{Cell, UnsafeCell};
use core::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::alloc::System;

/// Largest alignment the pool serves.
pub const POOL_ALIGN: usize = 16;

#[repr(C, align(16))]
struct Blocks<const BLOCK: usize, const WORDS: usize>(UnsafeCell<[[u8; BLOCK]; WORDS]>);

/// A counting allocator with a pool of `64 * WORDS` blocks of `BLOCK` bytes.
pub struct PoolAlloc<const BLOCK: usize, const WORDS: usize> {
    // 64 blocks per bitmap word; the storage is WORDS * 64 blocks.
    storage: [Blocks<BLOCK, 64>; WORDS],
    used: [AtomicU64; WORDS],
    active: AtomicBool,
    heap_allocs: AtomicU64,
    pool_allocs: AtomicU64,
    pool_fallbacks: AtomicU64,
    in_use: AtomicUsize,
    high_water: AtomicUsize,
}

std::thread_local! {
    // This thread's (heap, pool) allocations through a `PoolAlloc`. A `const` initialiser and
    // a type without a destructor: reading it never allocates (no lazy registration), so the
    // allocator itself may use it.
    static THREAD_COUNTS: Cell<(u64, u64)> = const { Cell::new((0, 0)) };
}

fn count_thread(pool: bool) {
    // `try_with`: a thread being torn down has no counter any more; its last frees are not
    // allocations anyway.
    let _ = THREAD_COUNTS.try_with(|c| {
        let (h, p) = c.get();
        c.set(if pool { (h, p + 1) } else { (h + 1, p) });
    });
}

/// The calling thread's allocations through any [`PoolAlloc`] so far: (heap, pool). In the
/// controller process, whose global allocator is one, every allocation of the thread; zero in
/// a process whose global allocator is not a `PoolAlloc`.
#[must_use]
pub fn thread_counts() -> (u64, u64) {
    THREAD_COUNTS.try_with(Cell::get).unwrap_or((0, 0))
}

// SAFETY: the storage is only handed out block by block, each block to one owner at a time
// (claimed by an atomic bit), so sharing the allocator between threads is sound.
unsafe impl<const BLOCK: usize, const WORDS: usize> Sync for PoolAlloc<BLOCK, WORDS> {}

/// Counters of a [`PoolAlloc`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AllocCounts {
    /// Allocations (alloc, alloc_zeroed, realloc) served by the system allocator.
    pub heap: u64,
    /// Allocations served by the pool.
    pub pool: u64,
    /// Requests the pool could have served but it was full (also counted in `heap`).
    pub pool_fallbacks: u64,
    /// Most pool blocks in use at once.
    pub pool_high_water: usize,
}

impl<const BLOCK: usize, const WORDS: usize> Default for PoolAlloc<BLOCK, WORDS> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const BLOCK: usize, const WORDS: usize> PoolAlloc<BLOCK, WORDS> {
    const CHECK: () = assert!(BLOCK >= POOL_ALIGN && BLOCK.is_multiple_of(POOL_ALIGN) && WORDS > 0);

    /// An inactive pool (everything goes to the system allocator until [`Self::activate`]).
    #[must_use]
    pub const fn new() -> Self {
        let () = Self::CHECK;
        Self {
            storage: [const { Blocks(UnsafeCell::new([[0; BLOCK]; 64])) }; WORDS],
            used: [const { AtomicU64::new(0) }; WORDS],
            active: AtomicBool::new(false),
            heap_allocs: AtomicU64::new(0),
            pool_allocs: AtomicU64::new(0),
            pool_fallbacks: AtomicU64::new(0),
            in_use: AtomicUsize::new(0),
            high_water: AtomicUsize::new(0),
        }
    }

    /// Number of blocks.
    #[must_use]
    pub const fn capacity(&self) -> usize {
        64 * WORDS
    }

    /// Starts serving small requests from the pool (call when the steady state begins).
    pub fn activate(&self) {
        self.active.store(true, Ordering::SeqCst);
    }

    /// The counters so far.
    #[must_use]
    pub fn counts(&self) -> AllocCounts {
        AllocCounts {
            heap: self.heap_allocs.load(Ordering::Relaxed),
            pool: self.pool_allocs.load(Ordering::Relaxed),
            pool_fallbacks: self.pool_fallbacks.load(Ordering::Relaxed),
            pool_high_water: self.high_water.load(Ordering::Relaxed),
        }
    }

    fn fits(layout: Layout) -> bool {
        layout.size() <= BLOCK && layout.align() <= POOL_ALIGN
    }

    fn block_ptr(&self, index: usize) -> *mut u8 {
        let (w, b) = (index / 64, index % 64);
        // SAFETY: w < WORDS and b < 64 by construction; the pointer stays inside the array.
        unsafe { (self.storage[w].0.get() as *mut u8).add(b * BLOCK) }
    }

    /// The block index of `ptr` if it points into the pool.
    fn index_of(&self, ptr: *mut u8) -> Option<usize> {
        let a = ptr as usize;
        for (w, s) in self.storage.iter().enumerate() {
            let lo = s.0.get() as usize;
            if a >= lo && a < lo + 64 * BLOCK {
                return Some(w * 64 + (a - lo) / BLOCK);
            }
        }
        None
    }

    fn claim(&self) -> Option<*mut u8> {
        for (w, word) in self.used.iter().enumerate() {
            let mut cur = word.load(Ordering::Relaxed);
            while cur != u64::MAX {
                let bit = (!cur).trailing_zeros() as usize;
                match word.compare_exchange_weak(
                    cur,
                    cur | (1 << bit),
                    Ordering::Acquire,
                    Ordering::Relaxed,
                ) {
                    Ok(_) => {
                        let n = self.in_use.fetch_add(1, Ordering::Relaxed) + 1;
                        self.high_water.fetch_max(n, Ordering::Relaxed);
                        self.pool_allocs.fetch_add(1, Ordering::Relaxed);
                        count_thread(true);
                        return Some(self.block_ptr(w * 64 + bit));
                    }
                    Err(now) => cur = now,
                }
            }
        }
        None
    }

    fn release(&self, index: usize) {
        self.used[index / 64].fetch_and(!(1 << (index % 64)), Ordering::Release);
        self.in_use.fetch_sub(1, Ordering::Relaxed);
    }

    fn small(&self, layout: Layout) -> Option<*mut u8> {
        if !(Self::fits(layout) && self.active.load(Ordering::Relaxed)) {
            return None;
        }
        let p = self.claim();
        if p.is_none() {
            self.pool_fallbacks.fetch_add(1, Ordering::Relaxed);
        }
        p
    }
}

// SAFETY: pool blocks are BLOCK bytes aligned to 16 (BLOCK is a multiple of 16 and the storage
// is 16-aligned), handed out to one owner at a time; everything else forwards to `System`.
unsafe impl<const BLOCK: usize, const WORDS: usize> GlobalAlloc for PoolAlloc<BLOCK, WORDS> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if let Some(p) = self.small(layout) {
            return p;
        }
        self.heap_allocs.fetch_add(1, Ordering::Relaxed);
        count_thread(false);
        // SAFETY: forwarded contract.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if let Some(p) = self.small(layout) {
            // SAFETY: p points to a block of at least layout.size() bytes.
            unsafe { core::ptr::write_bytes(p, 0, layout.size()) };
            return p;
        }
        self.heap_allocs.fetch_add(1, Ordering::Relaxed);
        count_thread(false);
        // SAFETY: forwarded contract.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        match self.index_of(ptr) {
            Some(i) => self.release(i),
            // SAFETY: not a pool block, so it came from System with this layout.
            None => unsafe { System.dealloc(ptr, layout) },
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if let Some(i) = self.index_of(ptr) {
            if new_size <= BLOCK {
                return ptr;
            }
            // SAFETY: the caller's contract: new_size is a valid size for layout.align().
            let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
            // SAFETY: forwarded contract (alloc counts it).
            let p = unsafe { self.alloc(new_layout) };
            if !p.is_null() {
                // SAFETY: both regions are valid for layout.size() bytes and do not overlap.
                unsafe { core::ptr::copy_nonoverlapping(ptr, p, layout.size()) };
                self.release(i);
            }
            return p;
        }
        self.heap_allocs.fetch_add(1, Ordering::Relaxed);
        count_thread(false);
        // SAFETY: forwarded contract (not a pool block).
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pool_serves_small_blocks_only_when_active_and_never_overlaps() {
        let a: PoolAlloc<64, 1> = PoolAlloc::new();
        let small = Layout::from_size_align(48, 8).unwrap();
        let big = Layout::from_size_align(256, 8).unwrap();
        // SAFETY (whole test): every pointer is freed once with its own layout.
        unsafe {
            let p = a.alloc(small);
            assert!(a.index_of(p).is_none(), "inactive pool must not serve");
            a.dealloc(p, small);
            a.activate();
            let mut ps = Vec::new();
            for i in 0..64 {
                let p = a.alloc(small);
                assert_eq!(p as usize % 16, 0);
                assert!(a.index_of(p).is_some());
                core::ptr::write_bytes(p, i as u8, 48);
                ps.push(p);
            }
            // Every block is distinct and kept its contents.
            for (i, &p) in ps.iter().enumerate() {
                assert!((0..48).all(|j| *p.add(j) == i as u8));
            }
            // Full: falls back to the system and counts it.
            let q = a.alloc(small);
            assert!(a.index_of(q).is_none());
            a.dealloc(q, small);
            let r = a.alloc(big);
            assert!(a.index_of(r).is_none());
            a.dealloc(r, big);
            // Growing a pool block moves it to the system with its contents.
            let g = a.realloc(ps[3], small, 200);
            assert!(a.index_of(g).is_none() && (0..48).all(|j| *g.add(j) == 3));
            a.dealloc(g, Layout::from_size_align(200, 8).unwrap());
            for &p in ps.iter().filter(|&&p| p != ps[3]) {
                a.dealloc(p, small);
            }
            let c = a.counts();
            assert_eq!((c.pool, c.pool_fallbacks, c.pool_high_water), (64, 1, 64));
            // This thread made every one of them (the test's own Vec is not counted: the
            // test binary's global allocator is the system's).
            assert_eq!(thread_counts(), (4, 64));
            // System: the inactive small one, the fallback, the big one, the realloc.
            assert_eq!(c.heap, 4);
            // All blocks are free again.
            let p = a.alloc(small);
            assert!(a.index_of(p).is_some());
            a.dealloc(p, small);
        }
    }
}
