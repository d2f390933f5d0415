//! # strata-heap-count
//!
//! The real-time rule (DESIGN.md §2) says a control cycle never touches the
//! heap; the tests that prove it install [`CountingAllocator`] as their
//! binary's global allocator and wrap the code under test in [`heap_ops`]:
//!
//! ```
//! #[global_allocator]
//! static GLOBAL: strata_heap_count::CountingAllocator = strata_heap_count::CountingAllocator;
//!
//! fn main() {
//!     let q = vec![0.1_f64; 37];
//!     let (ops, norm) = strata_heap_count::heap_ops(|| q.iter().map(|x| x * x).sum::<f64>());
//!     assert_eq!(ops, 0, "a real-time path touches no heap");
//!     assert!(norm > 0.0);
//!     let (ops, _) = strata_heap_count::heap_ops(|| q.clone());
//!     assert_eq!(ops, 1, "a clone allocates");
//! }
//! ```
//!
//! Every allocation, zeroed allocation, reallocation and free counts, but
//! only on the calling thread and only inside [`heap_ops`]: the test
//! harness's other threads (other tests, output capture, Zenoh) never
//! pollute the count. A test binary that installs the allocator wraps
//! nothing but itself, so give each such test its own file in `tests/`.
//! Test support only; never a dependency of a library.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: the allocator also runs while thread-locals are torn down.
    if ARMED.try_with(Cell::get).unwrap_or(false) {
        let _ = COUNT.try_with(|n| n.set(n.get() + 1));
    }
}

/// The system allocator, counting the heap operations of an armed thread.
pub struct CountingAllocator;

// SAFETY: every call is forwarded unchanged to `System`; the bookkeeping
// only touches const-initialised thread-locals without destructors, which
// never allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Runs `f` and returns the heap operations it made on this thread
/// (allocations, reallocations and frees), with its result. Counts only
/// when [`CountingAllocator`] is the global allocator.
pub fn heap_ops<R>(f: impl FnOnce() -> R) -> (usize, R) {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    let r = f();
    ARMED.with(|a| a.set(false));
    (COUNT.with(Cell::get), r)
}
