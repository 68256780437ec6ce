//! Property tests: the grid's neighbour sets equal an O(N²) brute force for
//! many kinds of clouds, radii, periodic axes and out-of-bounds policies.

mod common;

use common::{brute_force, grid_hits, grid_point_hits, sorted};
use proptest::collection::vec;
use proptest::prelude::*;
use sph_spatial::{Grid, GridConfig, NeighborLists, OutOfBounds, Periodic, Vec2};

const MIN: Vec2 = Vec2::new(-1.0, -2.0);
const MAX: Vec2 = Vec2::new(3.5, 2.0);

/// Kinds of clouds, chosen to stress the cell logic differently.
#[derive(Debug, Clone, Copy)]
enum Shape {
    Uniform,
    /// A few gaussian blobs.
    Clustered,
    Horizontal,
    Vertical,
    Diagonal,
    /// Every particle at the same position.
    OnePoint,
    /// A lattice with spacing exactly `cell_size`: many particles on cell
    /// borders and pairs at distance exactly `cell_size`.
    Lattice,
}

#[derive(Debug, Clone)]
struct Scenario {
    config: GridConfig,
    radius: f32,
    positions: Vec<Vec2>,
    queries: Vec<Vec2>,
}

/// Maps unit coordinates to the domain. An axis that may hold out-of-bounds
/// positions (clamp policy or periodic) spreads `[0, 1]` to 1.6 times the
/// extent; otherwise coordinates are clamped inside.
fn to_domain(u: Vec2, config: &GridConfig) -> Vec2 {
    let spill = |t: f32, open: bool| {
        if open {
            0.5 + (t - 0.5) * 1.6
        } else {
            t.clamp(0.0, 1.0)
        }
    };
    let clamp = config.out_of_bounds == OutOfBounds::Clamp;
    let t = Vec2::new(
        spill(u.x, clamp || config.periodic.x),
        spill(u.y, clamp || config.periodic.y),
    );
    (MIN + (MAX - MIN) * t).clamp(MIN - (MAX - MIN), MAX + (MAX - MIN))
}

fn positions_for(shape: Shape, raw: &[(f32, f32, f32)], config: &GridConfig) -> Vec<Vec2> {
    let first = raw.first().copied().unwrap_or((0.5, 0.5, 0.5));
    match shape {
        Shape::Uniform => raw
            .iter()
            .map(|&(a, b, _)| to_domain(Vec2::new(a, b), config))
            .collect(),
        Shape::Clustered => {
            let centers: Vec<Vec2> = raw
                .iter()
                .take(3)
                .map(|&(a, b, _)| Vec2::new(a, b))
                .collect();
            raw.iter()
                .map(|&(a, b, c)| {
                    let center = centers[((c * 3.0) as usize).min(centers.len() - 1)];
                    // Box-Muller from two uniforms.
                    let rad = (-2.0 * a.max(1e-6).ln()).sqrt() * 0.05;
                    let ang = std::f32::consts::TAU * b;
                    to_domain(center + rad * Vec2::new(ang.cos(), ang.sin()), config)
                })
                .collect()
        }
        Shape::Horizontal => raw
            .iter()
            .map(|&(a, _, _)| to_domain(Vec2::new(a, first.1), config))
            .collect(),
        Shape::Vertical => raw
            .iter()
            .map(|&(a, _, _)| to_domain(Vec2::new(first.0, a), config))
            .collect(),
        Shape::Diagonal => raw
            .iter()
            .map(|&(a, _, _)| to_domain(Vec2::new(a, a), config))
            .collect(),
        Shape::OnePoint => raw
            .iter()
            .map(|_| to_domain(Vec2::new(first.0, first.1), config))
            .collect(),
        Shape::Lattice => {
            let h = config.cell_size;
            let m = ((MAX.x - MIN.x) / h) as usize + 1;
            let mut v: Vec<Vec2> = (0..raw.len())
                .map(|k| MIN + Vec2::new((k % m) as f32, (k / m) as f32) * h)
                .filter(|p| p.cmple(MAX).all())
                .collect();
            v.push(MAX);
            v
        }
    }
}

fn shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        Just(Shape::Uniform),
        Just(Shape::Clustered),
        Just(Shape::Horizontal),
        Just(Shape::Vertical),
        Just(Shape::Diagonal),
        Just(Shape::OnePoint),
        Just(Shape::Lattice),
    ]
}

prop_compose! {
    fn scenario(max_frac: f32)(
        cell_size in 0.15f32..1.5,
        frac in prop_oneof![Just(1.0f32), 0.01f32..max_frac],
        px in any::<bool>(),
        py in any::<bool>(),
        clamp in any::<bool>(),
        shape in shape(),
        raw in vec((0f32..1.0, 0f32..1.0, 0f32..1.0), 0..250),
        queries in vec((-0.5f32..1.5, -0.5f32..1.5), 0..8),
    ) -> Scenario {
        let config = GridConfig {
            out_of_bounds: if clamp { OutOfBounds::Clamp } else { OutOfBounds::Reject },
            periodic: Periodic { x: px, y: py },
            ..GridConfig::new(MIN, MAX, cell_size)
        };
        let positions = positions_for(shape, &raw, &config);
        let queries = queries
            .into_iter()
            .map(|(a, b)| MIN + (MAX - MIN) * Vec2::new(a, b))
            .collect();
        Scenario { config, radius: frac * cell_size, positions, queries }
    }
}

/// Checks every particle and every query point against the brute force.
fn check(s: &Scenario) -> Result<(), TestCaseError> {
    let mut grid = Grid::new(s.config).expect("valid config");
    grid.rebuild(&s.positions).expect("positions accepted");
    prop_assert_eq!(grid.len(), s.positions.len());
    for (i, &p) in s.positions.iter().enumerate() {
        let got = sorted(grid_hits(&grid, &s.positions, i, s.radius));
        let want = brute_force(&grid, &s.positions, p, s.radius);
        prop_assert_eq!(got, want, "particle {} at {}", i, p);
    }
    for &q in &s.queries {
        let got = sorted(grid_point_hits(&grid, &s.positions, q, s.radius));
        let want = brute_force(&grid, &s.positions, q, s.radius);
        prop_assert_eq!(got, want, "query point {}", q);
    }
    let mut lists = NeighborLists::new();
    lists.build(&grid, &s.positions, s.radius);
    for i in 0..s.positions.len() {
        let from_grid: Vec<u32> = grid_hits(&grid, &s.positions, i, s.radius)
            .into_iter()
            .map(|h| h.0 as u32)
            .collect();
        prop_assert_eq!(lists.neighbors(i), &from_grid[..]);
    }
    Ok(())
}

proptest! {
    #[test]
    fn neighbours_match_brute_force(s in scenario(1.0)) {
        check(&s)?;
    }

    /// Radii above `cell_size` are allowed too; they just scan more cells.
    #[test]
    fn larger_radii_match_brute_force(s in scenario(3.0)) {
        check(&s)?;
    }

    /// `displacement` agrees with a textbook minimum image, independently of
    /// the grid's wrap arithmetic.
    #[test]
    fn displacement_is_the_minimum_image(
        a in (-20f32..20.0, -20f32..20.0),
        b in (-20f32..20.0, -20f32..20.0),
        px in any::<bool>(),
        py in any::<bool>(),
    ) {
        let config = GridConfig {
            periodic: Periodic { x: px, y: py },
            out_of_bounds: OutOfBounds::Clamp,
            ..GridConfig::new(MIN, MAX, 0.5)
        };
        let grid = Grid::new(config).unwrap();
        let (a, b) = (Vec2::new(a.0, a.1), Vec2::new(b.0, b.1));
        let d = grid.displacement(a, b);
        let ext = MAX - MIN;
        let naive = |r: f32, l: f32, periodic: bool| {
            if periodic { r - l * (r / l).round() } else { r }
        };
        let r = a - b;
        let want = Vec2::new(naive(r.x, ext.x, px), naive(r.y, ext.y, py));
        // Near half the period both images are minimal; compare the length.
        prop_assert!((d.length() - want.length()).abs() < 1e-4, "{} vs {}", d, want);
        if px { prop_assert!(d.x.abs() <= 0.5 * ext.x + 1e-5); } else { prop_assert_eq!(d.x, r.x); }
        if py { prop_assert!(d.y.abs() <= 0.5 * ext.y + 1e-5); } else { prop_assert_eq!(d.y, r.y); }
    }
}
