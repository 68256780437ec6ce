//! Edge cases: empty input, cell borders, duplicates, out-of-bounds policies,
//! non-finite positions, invalid configurations, odd radii, permutations.

mod common;

use common::{brute_force, cloud, grid_hits, grid_point_hits, sorted};
use sph_spatial::{
    CellOrder, Grid, GridConfig, NeighborLists, OutOfBounds, Periodic, SpatialError, Vec2, permute,
};

fn unit_grid(h: f32) -> Grid {
    Grid::new(GridConfig::new(Vec2::ZERO, Vec2::ONE, h)).unwrap()
}

#[test]
fn empty_input_gives_an_empty_grid() {
    let mut g = unit_grid(0.1);
    // Never rebuilt: queries report nothing.
    assert!(g.is_empty());
    g.for_each_neighbor_of_point(&[], Vec2::splat(0.5), 0.1, |_, _, _| panic!("called"));

    g.rebuild(&[]).unwrap();
    assert!(g.is_empty());
    assert_eq!(g.len(), 0);
    g.for_each_neighbor_of_point(&[], Vec2::splat(0.5), 1e9, |_, _, _| panic!("called"));
    assert!(g.sorting_permutation(CellOrder::RowMajor).is_empty());
    assert!(g.sorting_permutation(CellOrder::ZOrder).is_empty());
    let mut lists = NeighborLists::new();
    lists.build(&g, &[], 0.1);
    assert_eq!((lists.len(), lists.total_pairs()), (0, 0));

    g.rebuild_serial(&[]).unwrap();
    assert!(g.is_empty());
}

#[test]
fn borders_go_to_the_higher_cell_and_max_to_the_last() {
    let g = unit_grid(0.25);
    assert_eq!(g.cell_dims(), (4, 4));
    assert_eq!(g.cell_of(Vec2::new(0.0, 0.0)), Some((0, 0)));
    assert_eq!(g.cell_of(Vec2::new(0.25, 0.5)), Some((1, 2)));
    assert_eq!(g.cell_of(Vec2::new(0.2499, 0.7499)), Some((0, 2)));
    assert_eq!(g.cell_of(Vec2::new(1.0, 1.0)), Some((3, 3)));
    assert_eq!(g.cell_of(Vec2::new(f32::NAN, 0.0)), None);

    // An extent that is not a multiple of the cell size: the last cell sticks
    // out beyond max.
    let g = Grid::new(GridConfig::new(Vec2::ZERO, Vec2::new(1.0, 0.3), 0.4)).unwrap();
    assert_eq!(g.cell_dims(), (3, 1));
    assert_eq!(g.cell_of(Vec2::new(1.0, 0.3)), Some((2, 0)));
}

#[test]
fn particles_on_borders_and_at_max_are_found() {
    let mut g = unit_grid(0.25);
    let pos = vec![
        Vec2::new(0.25, 0.25),
        Vec2::new(0.5, 0.25),
        Vec2::new(0.75, 0.75),
        Vec2::new(1.0, 1.0),
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
    ];
    g.rebuild(&pos).unwrap();
    for radius in [0.25, 0.2500001, 0.36, 1.5] {
        for (i, &p) in pos.iter().enumerate() {
            assert_eq!(
                sorted(grid_hits(&g, &pos, i, radius)),
                brute_force(&g, &pos, p, radius),
                "particle {i}, radius {radius}"
            );
        }
    }
    // Strict rule: distance exactly 0.25 is not a neighbour.
    let hits = sorted(grid_hits(&g, &pos, 0, 0.25));
    assert_eq!(hits.iter().map(|h| h.0).collect::<Vec<_>>(), [0]);
}

#[test]
fn duplicates_report_zero_vectors() {
    let mut g = unit_grid(0.1);
    let p = Vec2::new(0.3, 0.3);
    let pos = vec![p, p, Vec2::new(0.9, 0.9), p];
    g.rebuild(&pos).unwrap();
    let hits = grid_hits(&g, &pos, 1, 0.05);
    assert_eq!(
        hits,
        vec![
            (0, Vec2::ZERO, 0.0),
            (1, Vec2::ZERO, 0.0),
            (3, Vec2::ZERO, 0.0)
        ]
    );
}

#[test]
fn reject_names_the_smallest_out_of_bounds_index() {
    let mut g = unit_grid(0.1);
    let mut pos = cloud(50_000, Vec2::ZERO, Vec2::ONE, 1);
    pos[40_000] = Vec2::new(1.5, 0.5);
    pos[31_234] = Vec2::new(0.5, -0.001);
    for serial in [false, true] {
        let err = if serial {
            g.rebuild_serial(&pos)
        } else {
            g.rebuild(&pos)
        }
        .unwrap_err();
        assert_eq!(
            err,
            SpatialError::OutOfBounds {
                index: 31_234,
                position: Vec2::new(0.5, -0.001),
                min: Vec2::ZERO,
                max: Vec2::ONE
            }
        );
        let msg = err.to_string();
        assert!(msg.contains("particle 31234"), "{msg}");
        assert!(msg.contains("-0.001"), "{msg}");
        assert!(msg.contains("[0, 1] x [0, 1]"), "{msg}");
        // A failed rebuild leaves the grid empty.
        assert!(g.is_empty());
        g.for_each_neighbor_of_point(&pos, Vec2::splat(0.5), 0.1, |_, _, _| panic!("called"));
    }
}

#[test]
fn clamp_keeps_results_exact_far_outside() {
    let config = GridConfig {
        out_of_bounds: OutOfBounds::Clamp,
        ..GridConfig::new(Vec2::ZERO, Vec2::ONE, 0.1)
    };
    let mut g = Grid::new(config).unwrap();
    // A cloud inside, two clusters far outside (one beyond a corner), and a
    // line crossing the border.
    let mut pos = cloud(500, Vec2::ZERO, Vec2::ONE, 3);
    pos.extend(cloud(200, Vec2::new(50.0, 0.2), Vec2::new(50.3, 0.5), 4));
    pos.extend(cloud(200, Vec2::splat(-30.3), Vec2::splat(-30.0), 5));
    pos.extend((0..100).map(|k| Vec2::new(0.95 + 0.002 * k as f32, 0.5)));
    g.rebuild(&pos).unwrap();
    for (i, &p) in pos.iter().enumerate() {
        assert_eq!(
            sorted(grid_hits(&g, &pos, i, 0.1)),
            brute_force(&g, &pos, p, 0.1),
            "particle {i} at {p}"
        );
    }
    for q in [
        Vec2::new(50.1, 0.3),
        Vec2::splat(-30.1),
        Vec2::new(-5.0, 0.5),
    ] {
        assert_eq!(
            sorted(grid_point_hits(&g, &pos, q, 0.1)),
            brute_force(&g, &pos, q, 0.1)
        );
    }
}

#[test]
fn periodic_axes_wrap_and_use_the_minimum_image() {
    let config = GridConfig {
        periodic: Periodic { x: true, y: false },
        ..GridConfig::new(Vec2::ZERO, Vec2::new(1.0, 1.0), 0.1)
    };
    let mut g = Grid::new(config).unwrap();
    // x outside the bounds is wrapped; y is not periodic so must be inside.
    let pos = vec![
        Vec2::new(0.01, 0.5),
        Vec2::new(0.99, 0.5),
        Vec2::new(2.02, 0.5),
    ];
    g.rebuild(&pos).unwrap();
    let hits = sorted(grid_hits(&g, &pos, 0, 0.05));
    assert_eq!(hits.iter().map(|h| h.0).collect::<Vec<_>>(), [0, 1, 2]);
    assert!((hits[1].1 - Vec2::new(0.02, 0.0)).length() < 1e-6);
    assert!((hits[2].1 - Vec2::new(-0.01, 0.0)).length() < 1e-6);
    // y is not periodic: out of bounds there is still rejected.
    let err = g.rebuild(&[Vec2::new(0.5, 1.5)]).unwrap_err();
    assert!(matches!(err, SpatialError::OutOfBounds { index: 0, .. }));
}

#[test]
fn non_finite_positions_name_the_smallest_index() {
    let mut g = unit_grid(0.1);
    let mut pos = cloud(40_000, Vec2::ZERO, Vec2::ONE, 9);
    pos[35_000] = Vec2::new(0.5, f32::INFINITY);
    pos[20_007] = Vec2::new(f32::NAN, 0.5);
    pos[30_000] = Vec2::new(7.0, 0.5); // out of bounds, but a later index
    for serial in [false, true] {
        let err = if serial {
            g.rebuild_serial(&pos)
        } else {
            g.rebuild(&pos)
        }
        .unwrap_err();
        assert!(
            matches!(err, SpatialError::NonFinite { index: 20_007, position } if position.x.is_nan()),
            "{err:?}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("particle 20007") && msg.contains("NaN"),
            "{msg}"
        );
    }
    // Non-finite positions are an error under Clamp and periodic axes too.
    let config = GridConfig {
        out_of_bounds: OutOfBounds::Clamp,
        periodic: Periodic { x: true, y: true },
        ..GridConfig::new(Vec2::ZERO, Vec2::ONE, 0.1)
    };
    let mut g = Grid::new(config).unwrap();
    let err = g
        .rebuild(&[Vec2::ZERO, Vec2::new(f32::NEG_INFINITY, 0.0)])
        .unwrap_err();
    assert!(err.to_string().contains("particle 1"), "{err}");
}

#[test]
fn invalid_configs_are_rejected_with_clear_messages() {
    let ok = GridConfig::new(Vec2::ZERO, Vec2::ONE, 0.1);
    let cases: Vec<(GridConfig, &str, &str)> = vec![
        (
            GridConfig {
                min: Vec2::new(f32::NAN, 0.0),
                ..ok
            },
            "min.x",
            "NaN",
        ),
        (
            GridConfig {
                max: Vec2::new(1.0, f32::INFINITY),
                ..ok
            },
            "max.y",
            "inf",
        ),
        (
            GridConfig {
                max: Vec2::new(0.0, 1.0),
                ..ok
            },
            "max.x",
            "max > min",
        ),
        (
            GridConfig {
                min: Vec2::new(0.0, 2.0),
                ..ok
            },
            "max.y",
            "max > min",
        ),
        (
            GridConfig {
                min: Vec2::splat(-3e38),
                max: Vec2::splat(3e38),
                ..ok
            },
            "max.x",
            "finite extent",
        ),
        (
            GridConfig {
                cell_size: 0.0,
                ..ok
            },
            "cell_size",
            "> 0",
        ),
        (
            GridConfig {
                cell_size: -1.0,
                ..ok
            },
            "cell_size",
            "-1",
        ),
        (
            GridConfig {
                cell_size: f32::NAN,
                ..ok
            },
            "cell_size",
            "finite",
        ),
        (
            // More cells along one axis than u32 counts (10¹² cells in all
            // are fine: the sparse store holds only the occupied ones).
            GridConfig {
                cell_size: 1e-10,
                ..ok
            },
            "cell_size",
            "4294967295",
        ),
        (
            GridConfig {
                cell_size: 0.6,
                periodic: Periodic { x: true, y: false },
                ..ok
            },
            "periodic.x",
            "2 * cell_size",
        ),
        (
            GridConfig {
                cell_size: 0.6,
                periodic: Periodic { x: false, y: true },
                ..ok
            },
            "periodic.y",
            "2 * cell_size",
        ),
    ];
    for (config, field, text) in cases {
        let err = Grid::new(config).unwrap_err();
        let SpatialError::InvalidConfig { field: f, .. } = &err else {
            panic!("{config:?}: unexpected {err:?}");
        };
        assert_eq!(*f, field, "{config:?}");
        let msg = err.to_string();
        assert!(msg.contains(field) && msg.contains(text), "{msg}");
        assert!(msg.contains("allowed"), "{msg}");
    }
    // Exactly two cells on a periodic axis is allowed.
    let config = GridConfig {
        cell_size: 0.5,
        periodic: Periodic { x: true, y: true },
        ..ok
    };
    assert_eq!(Grid::new(config).unwrap().cell_dims(), (2, 2));
}

#[test]
fn degenerate_radii() {
    let mut g = unit_grid(0.1);
    let pos = cloud(300, Vec2::ZERO, Vec2::ONE, 2);
    g.rebuild(&pos).unwrap();
    for r in [0.0, -1.0, f32::NAN, f32::NEG_INFINITY] {
        g.for_each_neighbor(&pos, 0, r, |_, _, _| panic!("radius {r} reported"));
    }
    g.for_each_neighbor_of_point(&pos, Vec2::new(f32::NAN, 0.0), 0.1, |_, _, _| panic!());
    // Infinite radius: everybody, once.
    assert_eq!(
        sorted(grid_hits(&g, &pos, 0, f32::INFINITY)).len(),
        pos.len()
    );
    assert_eq!(
        sorted(grid_hits(&g, &pos, 5, 0.7)),
        brute_force(&g, &pos, pos[5], 0.7)
    );
}

#[test]
fn permutations_group_cells_contiguously() {
    let config = GridConfig::new(Vec2::ZERO, Vec2::new(3.0, 2.0), 0.25);
    let mut g = Grid::new(config).unwrap();
    let pos = cloud(5000, Vec2::ZERO, Vec2::new(3.0, 2.0), 8);
    g.rebuild(&pos).unwrap();
    let (nx, _) = g.cell_dims();
    let morton = |cx: u32, cy: u32| {
        (0..16).fold(0u64, |m, b| {
            m | (u64::from((cx >> b) & 1) << (2 * b)) | (u64::from((cy >> b) & 1) << (2 * b + 1))
        })
    };
    for order in [CellOrder::RowMajor, CellOrder::ZOrder] {
        let perm = g.sorting_permutation(order);
        let mut seen = perm.clone();
        seen.sort_unstable();
        assert!(
            seen.iter().copied().eq(0..pos.len() as u32),
            "{order:?}: not a permutation"
        );
        let rank = |i: u32| {
            let (cx, cy) = g.cell_of(pos[i as usize]).unwrap();
            let r = match order {
                CellOrder::RowMajor => u64::from(cy * nx + cx),
                CellOrder::ZOrder => morton(cx, cy),
            };
            (r, i)
        };
        // Sorted by (cell rank, index) means cells contiguous, in order, and
        // ascending index inside each cell.
        assert!(
            perm.windows(2).all(|w| rank(w[0]) < rank(w[1])),
            "{order:?}"
        );

        let mut into = vec![7u32; 3];
        g.sorting_permutation_into(order, &mut into);
        assert_eq!(into, perm);

        // Reordered positions give the same neighbour sets, up to renaming.
        let mut moved = Vec::new();
        permute(&pos, &perm, &mut moved);
        let mut g2 = Grid::new(config).unwrap();
        g2.rebuild(&moved).unwrap();
        for k in (0..moved.len()).step_by(97) {
            let mut a: Vec<u32> = grid_hits(&g2, &moved, k, 0.2)
                .iter()
                .map(|h| perm[h.0])
                .collect();
            let mut b: Vec<u32> = grid_hits(&g, &pos, perm[k] as usize, 0.2)
                .iter()
                .map(|h| h.0 as u32)
                .collect();
            a.sort_unstable();
            b.sort_unstable();
            assert_eq!(a, b);
        }
    }
}
