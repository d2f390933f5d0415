//! Latest-value slots: one goal and one gains value per primitive of a
//! behaviour, written by the host, taken by the loop. A newer value
//! replaces one the loop has not taken yet (the host counts it as
//! coalesced), so a flood of goals on one primitive never blocks anything
//! and never fills a queue: the loop sees the latest value, once.
//!
//! A slot is an [`AtomicPtr`] to a boxed value: the host swaps a new box in
//! (and frees the box it swapped out), the loop swaps null in and hands the
//! box it took back through the returns ring, so that it is freed off the
//! loop. Both sides are lock-free and the loop allocates nothing.

use std::marker::PhantomData;
use std::ptr;
use std::sync::Mutex;
use std::sync::atomic::{AtomicPtr, Ordering};
use std::time::Instant;

use strata_control::{Gains, Goal};

/// A goal waiting in its slot.
#[derive(Debug)]
pub(crate) struct GoalValue {
    /// The goal, validated off the loop (fields of a value it replaced
    /// that this one leaves unset are merged in, so that none is lost).
    pub goal: Goal,
    /// `"continuous": true` (the goal watchdog watches the stream).
    pub continuous: bool,
    /// When it arrived (goal latency).
    pub received: Instant,
    /// The host's numbers of the goals merged into it, oldest first.
    pub seqs: Vec<u64>,
}

/// Gains waiting in their slot.
#[derive(Debug)]
pub(crate) struct GainsValue {
    /// The primitive's full gains, validated off the loop.
    pub gains: Gains,
    /// The host's numbers of the gains messages applied in it, oldest first.
    pub seqs: Vec<u64>,
}

/// At most one value, owned by whoever swaps it out.
pub(crate) struct Slot<T> {
    ptr: AtomicPtr<T>,
    /// A slot moves a `T` between threads as a `Mutex<Option<Box<T>>>`
    /// would: it is `Send` and `Sync` exactly when that is.
    _owns: PhantomData<Mutex<Option<Box<T>>>>,
}

impl<T> Default for Slot<T> {
    fn default() -> Self {
        Slot {
            ptr: AtomicPtr::new(ptr::null_mut()),
            _owns: PhantomData,
        }
    }
}

impl<T> Slot<T> {
    /// Puts `value` in; returns the value it replaced, if it was not taken.
    pub(crate) fn put(&self, value: Box<T>) -> Option<Box<T>> {
        let old = self.ptr.swap(Box::into_raw(value), Ordering::AcqRel);
        // SAFETY: every non-null pointer stored in a slot comes from
        // `Box::into_raw` (here) and leaves it only through an atomic swap,
        // which hands it to exactly one caller: `old` is owned by us alone
        // and is turned back into its box once.
        (!old.is_null()).then(|| unsafe { Box::from_raw(old) })
    }

    /// Takes the value out, if there is one. Allocation-free.
    pub(crate) fn take(&self) -> Option<Box<T>> {
        if self.ptr.load(Ordering::Acquire).is_null() {
            return None;
        }
        let p = self.ptr.swap(ptr::null_mut(), Ordering::AcqRel);
        // SAFETY: as in `put`: the swap gave `p` to us alone, and it came
        // from `Box::into_raw`.
        (!p.is_null()).then(|| unsafe { Box::from_raw(p) })
    }
}

impl<T> Drop for Slot<T> {
    fn drop(&mut self) {
        drop(self.take());
    }
}

/// The slots of one behaviour (one generation), indexed like its
/// primitives. Shared by the host and the loop's hierarchy through an
/// `Arc`; the loop never drops the last reference (a retired hierarchy
/// goes back to the host).
pub(crate) struct Slots {
    goals: Box<[Slot<GoalValue>]>,
    gains: Box<[Slot<GainsValue>]>,
}

impl Slots {
    /// Empty slots for `n` primitives.
    pub(crate) fn new(n: usize) -> Self {
        Slots {
            goals: (0..n).map(|_| Slot::default()).collect(),
            gains: (0..n).map(|_| Slot::default()).collect(),
        }
    }

    /// Primitive `index`'s goal slot.
    pub(crate) fn goal(&self, index: usize) -> &Slot<GoalValue> {
        &self.goals[index]
    }

    /// Primitive `index`'s gains slot.
    pub(crate) fn gains(&self, index: usize) -> &Slot<GainsValue> {
        &self.gains[index]
    }

    /// Number of primitives.
    pub(crate) fn len(&self) -> usize {
        self.goals.len()
    }

    /// Empties every slot; returns the indices of the primitives whose goal
    /// or gains were still waiting (a behaviour that retired before the
    /// loop took them).
    pub(crate) fn clear(&self) -> Vec<usize> {
        (0..self.len())
            .filter(|&i| {
                let goal = self.goals[i].take().is_some();
                let gains = self.gains[i].take().is_some();
                goal || gains
            })
            .collect()
    }
}

impl std::fmt::Debug for Slots {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Slots({})", self.len())
    }
}

/// Merges into `newer` the fields of `older` that it leaves unset: a goal
/// that only moves the velocity keeps the position of the one it replaced.
pub(crate) fn merge_goal(newer: &mut Goal, older: Goal) {
    let Goal {
        position,
        orientation,
        velocity,
        acceleration,
        force,
        measured_force,
        posture,
    } = older;
    newer.position = newer.position.or(position);
    newer.orientation = newer.orientation.or(orientation);
    newer.velocity = newer.velocity.or(velocity);
    newer.acceleration = newer.acceleration.or(acceleration);
    newer.force = newer.force.or(force);
    newer.measured_force = newer.measured_force.or(measured_force);
    if newer.posture.is_none() {
        newer.posture = posture;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use std::sync::atomic::AtomicUsize;

    /// Counts its drops, to prove that every value is freed exactly once.
    struct Counted(u64, Arc<AtomicUsize>);
    impl Drop for Counted {
        fn drop(&mut self) {
            self.1.fetch_add(1, Ordering::Relaxed);
        }
    }

    #[test]
    fn a_newer_value_replaces_one_not_taken_and_take_empties_the_slot() {
        let drops = Arc::new(AtomicUsize::new(0));
        let slot = Slot::default();
        assert!(slot.put(Box::new(Counted(1, drops.clone()))).is_none());
        let replaced = slot.put(Box::new(Counted(2, drops.clone()))).unwrap();
        assert_eq!(replaced.0, 1);
        assert_eq!(slot.take().unwrap().0, 2);
        assert!(slot.take().is_none());
        drop(replaced);
        assert_eq!(drops.load(Ordering::Relaxed), 2);
        slot.put(Box::new(Counted(3, drops.clone())));
        drop(slot);
        assert_eq!(
            drops.load(Ordering::Relaxed),
            3,
            "a dropped slot frees its value"
        );
    }

    #[test]
    fn across_threads_the_taker_sees_values_in_order_the_last_one_wins_and_each_is_freed_once() {
        const N: u64 = 20_000;
        let drops = Arc::new(AtomicUsize::new(0));
        let slot = Arc::new(Slot::default());
        let writer = {
            let (slot, drops) = (slot.clone(), drops.clone());
            std::thread::spawn(move || {
                let mut replaced = 0u64;
                for i in 1..=N {
                    replaced += u64::from(slot.put(Box::new(Counted(i, drops.clone()))).is_some());
                }
                replaced
            })
        };
        let mut taken = Vec::new();
        while taken.last() != Some(&N) {
            if let Some(v) = slot.take() {
                taken.push(v.0);
            }
        }
        let replaced = writer.join().unwrap();
        assert!(taken.windows(2).all(|w| w[0] < w[1]), "out of order");
        assert_eq!(taken.len() as u64 + replaced, N);
        assert_eq!(drops.load(Ordering::Relaxed) as u64, N);
    }

    #[test]
    fn a_merged_goal_keeps_the_fields_the_newer_one_leaves_unset() {
        let mut newer = Goal {
            velocity: Some([1.0; 6]),
            ..Goal::default()
        };
        let older = Goal {
            position: Some([0.1, 0.2, 0.3]),
            velocity: Some([0.0; 6]),
            ..Goal::default()
        };
        merge_goal(&mut newer, older);
        assert_eq!(newer.position, Some([0.1, 0.2, 0.3]));
        assert_eq!(newer.velocity, Some([1.0; 6]));
    }
}
