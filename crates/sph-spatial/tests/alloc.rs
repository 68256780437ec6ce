//! Warm rebuilds, queries, neighbour-list builds and permutations allocate
//! nothing: checked with a counting global allocator.
//!
//! The only test in this binary, so no other test allocates concurrently.

// A `GlobalAlloc` impl is unsafe by definition; this one only forwards to the
// system allocator and counts, and exists only in this test binary.
#![allow(unsafe_code)]

mod common;

use common::cloud;
use sph_spatial::{CellOrder, Grid, GridConfig, NeighborLists, Periodic, Vec2, permute};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded unchanged to `System`.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn warm_operations_do_not_allocate() {
    let config = GridConfig {
        periodic: Periodic { x: true, y: false },
        ..GridConfig::new(Vec2::ZERO, Vec2::ONE, 0.01)
    };
    let pos = cloud(100_000, Vec2::ZERO, Vec2::ONE, 1);
    let small = &pos[..30_000];
    let mut grid = Grid::new(config).unwrap();
    let mut lists = NeighborLists::new();
    let mut order = Vec::new();
    let mut moved = Vec::new();

    // Warm-up: buffers grow, rayon starts its threads.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| {
        grid.rebuild(&pos).unwrap();
        lists.build(&grid, &pos, 0.01);
    });
    grid.rebuild_serial(&pos).unwrap();
    grid.sorting_permutation_into(CellOrder::ZOrder, &mut order);
    pool.install(|| permute(&pos, &order, &mut moved));

    let serial = allocations_during(|| {
        grid.rebuild_serial(&pos).unwrap();
        grid.rebuild_serial(small).unwrap();
        grid.rebuild_serial(&pos).unwrap();
        let mut n = 0;
        for i in 0..1000 {
            grid.for_each_neighbor(&pos, i, 0.01, |_, _, _| n += 1);
        }
        assert!(n > 1000);
        grid.sorting_permutation_into(CellOrder::RowMajor, &mut order);
        grid.sorting_permutation_into(CellOrder::ZOrder, &mut order);
    });
    assert_eq!(
        serial, 0,
        "serial rebuild, queries and permutations allocated"
    );

    // Rayon's own bookkeeping (job queues) may allocate now and then; the
    // grid's buffers must not. Several rounds, so an occasional rayon block
    // allocation cannot hide a per-call allocation of ours.
    let rounds = 20;
    let parallel = pool.install(|| {
        allocations_during(|| {
            for _ in 0..rounds {
                grid.rebuild(&pos).unwrap();
                grid.rebuild(small).unwrap();
                grid.rebuild(&pos).unwrap();
                lists.build(&grid, &pos, 0.01);
                permute(&pos, &order, &mut moved);
            }
        })
    });
    assert!(
        parallel < rounds,
        "parallel operations allocated {parallel} times in {rounds} rounds"
    );
}
