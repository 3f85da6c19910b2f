//! A counting global allocator proves `Policy::parse` and `act()` allocate nothing. It counts per
//! thread, so the test harness's own threads do not disturb the count.

mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use policy_runtime::Policy;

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
