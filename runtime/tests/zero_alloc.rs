//! A counting global allocator proves `Policy::parse`, `act()`, `Policy::pack` and the packed
//! policy's `act()` and `act_batch()` allocate nothing. It counts per
//! thread, so the test harness's own threads do not disturb the count.

mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use policy_runtime::{Batch, Policy};

/// Forwards to the system allocator, counting every allocation and reallocation.
struct CountingAllocator;

thread_local! {
    /// Allocations and reallocations made by this thread (const-initialised: itself allocation-free).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn parse_and_act_allocate_nothing() {
    let bytes = support::hopper_def().encode().unwrap();
    let cases = support::observations(15, 64, 3);
    let mut action = [0.0f32; 3];
    let mut checksum = 0u32;

    let before = allocations();
    let policy = Policy::parse(&bytes).unwrap();
    for observation in &cases {
        policy.act(observation, &mut action).unwrap();
        checksum ^= action.iter().fold(0, |c, a| c ^ a.to_bits());
    }
    let errors = policy.act(&cases[0][..3], &mut action).is_err();
    let after = allocations();

    assert!(errors && checksum != 0, "the loop really ran");
    assert!(
        allocations() > 0,
        "the counter counts (the encoder allocated)"
    );
    assert_eq!(
        after - before,
        0,
        "allocations during parse + {} act() calls",
        cases.len()
    );
}

#[test]
fn pack_and_the_packed_act_allocate_nothing() {
    let bytes = support::hopper_def().encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let cases = support::observations(15, 64, 5);
    let flat: Vec<f32> = cases.iter().flatten().copied().collect();
    let (mut buffer, mut actions) = (vec![0.0f32; policy.packed_len()], vec![0.0f32; 64 * 3]);
    let mut action = [0.0f32; 3];
    let batch = Batch {
        rows: 64,
        observation_stride: 15,
        action_stride: 3,
    };

    let before = allocations();
    let packed = policy.pack(&mut buffer).unwrap();
    for observation in &cases {
        packed.act(observation, &mut action).unwrap();
    }
    packed.act_batch(&flat, &mut actions, batch).unwrap();
    let after = allocations();

    assert_eq!(&actions[63 * 3..], &action[..], "the loops really ran");
    assert_eq!(
        after - before,
        0,
        "allocations during pack, 64 act() and one act_batch()"
    );
}
