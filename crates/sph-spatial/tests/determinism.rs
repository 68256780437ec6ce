//! Determinism: repeated builds, serial vs parallel builds and different
//! rayon thread counts all give bit-identical callback sequences,
//! permutations and neighbour lists.

mod common;

use common::{all_sequences, cloud};
use sph_spatial::{CellOrder, Grid, GridConfig, NeighborLists, OutOfBounds, Periodic, Vec2};

/// Large enough for the parallel build path to run.
const N: usize = 24_000;
const RADIUS: f32 = 0.02;

fn configs() -> Vec<GridConfig> {
    let base = GridConfig::new(Vec2::ZERO, Vec2::ONE, RADIUS);
    vec![
        base,
        GridConfig {
            periodic: Periodic { x: true, y: true },
            ..base
        },
        GridConfig {
            periodic: Periodic { x: false, y: true },
            out_of_bounds: OutOfBounds::Clamp,
            ..base
        },
    ]
}

/// Positions spilling outside the unit square (wrapped or clamped there),
/// with a dense clump so some cells hold many particles.
fn positions(config: &GridConfig) -> Vec<Vec2> {
    let (lo, hi) = if config.periodic.x || config.out_of_bounds == OutOfBounds::Clamp {
        (Vec2::splat(-0.3), Vec2::splat(1.3))
    } else {
        (Vec2::ZERO, Vec2::ONE)
    };
    let mut p = cloud(N, lo, hi, 42);
    let clump = cloud(1500, Vec2::splat(0.5), Vec2::splat(0.51), 7);
    p.extend(clump);
    p.iter_mut().for_each(|q| {
        *q = q.clamp(
            if config.periodic.y {
                lo
            } else {
                Vec2::new(lo.x, 0.0)
            },
            if config.periodic.y {
                hi
            } else {
                Vec2::new(hi.x, 1.0)
            },
        )
    });
    p
}

struct Snapshot {
    sequences: Vec<(usize, u32, u32, u32)>,
    row_major: Vec<u32>,
    z_order: Vec<u32>,
    lists: Vec<u32>,
    offsets: Vec<usize>,
}

fn snapshot(grid: &Grid, pos: &[Vec2]) -> Snapshot {
    let mut lists = NeighborLists::new();
    lists.build(grid, pos, RADIUS);
    Snapshot {
        sequences: all_sequences(grid, pos, RADIUS),
        row_major: grid.sorting_permutation(CellOrder::RowMajor),
        z_order: grid.sorting_permutation(CellOrder::ZOrder),
        lists: lists.indices().to_vec(),
        offsets: lists.offsets().to_vec(),
    }
}

fn assert_same(a: &Snapshot, b: &Snapshot, what: &str) {
    assert!(
        a.sequences == b.sequences,
        "{what}: callback sequences differ"
    );
    assert!(
        a.row_major == b.row_major,
        "{what}: row-major permutation differs"
    );
    assert!(
        a.z_order == b.z_order,
        "{what}: z-order permutation differs"
    );
    assert!(a.lists == b.lists, "{what}: neighbour lists differ");
    assert!(a.offsets == b.offsets, "{what}: list offsets differ");
}

#[test]
fn serial_parallel_and_thread_counts_agree() {
    for config in configs() {
        let pos = positions(&config);
        let mut serial = Grid::new(config).unwrap();
        serial.rebuild_serial(&pos).unwrap();
        let reference = snapshot(&serial, &pos);
        assert!(!reference.sequences.is_empty());

        let mut parallel = Grid::new(config).unwrap();
        parallel.rebuild(&pos).unwrap();
        assert_same(&reference, &snapshot(&parallel, &pos), "global pool");

        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let snap = pool.install(|| {
                let mut g = Grid::new(config).unwrap();
                g.rebuild(&pos).unwrap();
                snapshot(&g, &pos)
            });
            assert_same(&reference, &snap, &format!("{threads}-thread pool"));
        }
    }
}

#[test]
fn repeated_builds_are_identical() {
    let config = configs()[0];
    let pos = positions(&config);
    let mut g = Grid::new(config).unwrap();
    g.rebuild(&pos).unwrap();
    let first = all_sequences(&g, &pos, RADIUS);
    // A different build in between must leave no trace.
    g.rebuild(&pos[..1000]).unwrap();
    g.rebuild(&pos).unwrap();
    assert!(first == all_sequences(&g, &pos, RADIUS));
    let mut other = Grid::new(config).unwrap();
    other.rebuild(&pos).unwrap();
    assert!(first == all_sequences(&other, &pos, RADIUS));
}

/// The documented order: rows of cells bottom to top, cells left to right,
/// ascending index inside a cell (non-periodic grid, so no wrap).
#[test]
fn callback_order_is_row_major_then_index() {
    let config = GridConfig::new(Vec2::ZERO, Vec2::ONE, 0.1);
    let pos = cloud(3000, Vec2::ZERO, Vec2::ONE, 5);
    let mut g = Grid::new(config).unwrap();
    g.rebuild(&pos).unwrap();
    for i in (0..pos.len()).step_by(7) {
        let mut keys = Vec::new();
        g.for_each_neighbor(&pos, i, 0.1, |j, _, _| {
            let (cx, cy) = g.cell_of(pos[j]).unwrap();
            keys.push((cy, cx, j));
        });
        assert!(
            keys.windows(2).all(|w| w[0] < w[1]),
            "particle {i}: {keys:?}"
        );
    }
}
