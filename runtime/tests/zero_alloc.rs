//! A counting global allocator proves `Policy::parse` and `act()` allocate nothing.
//! (One test in this binary, so no other test thread allocates while it counts.)

mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use policy_runtime::Policy;

/// Forwards to the system allocator, counting every allocation and reallocation.
struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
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

    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let policy = Policy::parse(&bytes).unwrap();
    for observation in &cases {
        policy.act(observation, &mut action).unwrap();
        checksum ^= action.iter().fold(0, |c, a| c ^ a.to_bits());
    }
    let errors = policy.act(&cases[0][..3], &mut action).is_err();
    let after = ALLOCATIONS.load(Ordering::SeqCst);

    assert!(errors && checksum != 0, "the loop really ran");
    assert!(
        ALLOCATIONS.load(Ordering::SeqCst) > 0,
        "the counter counts (the encoder allocated)"
    );
    assert_eq!(
        after - before,
        0,
        "allocations during parse + {} act() calls",
        cases.len()
    );
}
