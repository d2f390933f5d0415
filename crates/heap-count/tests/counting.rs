//! The counter itself: it sees this thread's heap operations inside
//! `heap_ops`, and nothing outside it or on other threads.

use strata_heap_count::{CountingAllocator, heap_ops};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn an_allocation_and_its_free_count_two() {
    let (n, _) = heap_ops(|| drop(std::hint::black_box(vec![1.0f64; 16])));
    assert_eq!(n, 2);
}

#[test]
fn a_growing_vector_counts_its_reallocations() {
    let (n, v) = heap_ops(|| {
        let mut v = Vec::with_capacity(1);
        for i in 0..64 {
            v.push(std::hint::black_box(i));
        }
        v
    });
    assert!(n >= 2, "{n}");
    drop(v);
}

#[test]
fn arithmetic_counts_nothing() {
    let (n, _) = heap_ops(|| std::hint::black_box(2.0f64).sqrt());
    assert_eq!(n, 0);
}

#[test]
fn other_threads_allocating_meanwhile_are_not_counted() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let stop = Arc::new(AtomicBool::new(false));
    let made = Arc::new(AtomicUsize::new(0));
    let worker = {
        let (stop, made) = (stop.clone(), made.clone());
        std::thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                drop(std::hint::black_box(vec![0u8; 64]));
                made.fetch_add(1, Ordering::Relaxed);
            }
        })
    };
    let (n, _) = heap_ops(|| {
        // Wait (without allocating) until the worker has allocated a lot.
        while made.load(Ordering::Relaxed) < 10_000 {
            std::hint::spin_loop();
        }
    });
    stop.store(true, Ordering::Relaxed);
    worker.join().unwrap();
    assert_eq!(n, 0);
}
