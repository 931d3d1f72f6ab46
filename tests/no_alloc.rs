//! Steady-state frame execution allocates nothing: a counting global
//! allocator watches this thread while frames run.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use oramg_core::rig::Rig;
use oramg_core::sphere::synthetic_sphere_ranges;
use oramg_cpu_ref::{Executor, OwnedPlan};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: defers every call to the system allocator unchanged; the counter
// is a const-initialised thread-local, so counting itself never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as our caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as our caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as our caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn executing_frames_allocates_nothing() {
    let rig = Rig::thesis_default(16, 1024)
        .and_then(Rig::into_valid)
        .unwrap();
    let plan = OwnedPlan::build(&rig).unwrap();
    let mut ranges = vec![0; plan.header().shape().points() as usize];
    synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).unwrap();
    let mut ex = Executor::new(plan.header());
    let view = plan.view();
    // Prove the counter works before trusting a zero.
    let before = allocations();
    let v: Vec<u8> = Vec::with_capacity(16);
    drop(v);
    assert_eq!(
        allocations(),
        before + 1,
        "the counting allocator must see allocations"
    );

    let before = allocations();
    let mut total = 0;
    for frame in 0..5 {
        ranges[frame * 100] = 0; // frames differ
        total += ex.execute(&view, &ranges).unwrap().triangles();
    }
    assert_eq!(allocations(), before, "frame execution allocated");
    assert!(total > 0);
}
