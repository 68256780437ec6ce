//! Colormaps as 256-entry tables shared by both renderers, and the mapping of
//! a scalar onto them.
//!
//! The tables are built from published control points (sRGB, linear
//! interpolation between them). The GPU receives exactly these tables in a
//! uniform buffer and looks them up with the same formula as [`lookup`], so
//! the two renderers colour a particle identically.

/// Number of entries in every colormap table.
pub const LUT_SIZE: usize = 256;

/// A colormap: maps a value in [0, 1] to an sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Colormap {
    /// Perceptually uniform, sequential, colour-blind friendly (matplotlib's
    /// default, van der Walt & Smith 2015). For magnitudes: speed, density.
    #[default]
    Viridis,
    /// Sequential from dark blue through magenta to yellow (matplotlib). For
    /// activation variables such as a membrane potential.
    Plasma,
    /// Diverging blue–grey–red (Moreland 2009). For signed fields such as
    /// pressure or vorticity; pair it with [`Range::Symmetric`].
    Coolwarm,
    /// Black to white.
    Grayscale,
}

/// Ten samples of matplotlib's viridis at t = 0, 1/9, …, 1.
const VIRIDIS: [[u8; 3]; 10] = [
    [0x44, 0x01, 0x54],
    [0x48, 0x28, 0x78],
    [0x3e, 0x49, 0x89],
    [0x31, 0x68, 0x8e],
    [0x26, 0x82, 0x8e],
    [0x1f, 0x9e, 0x89],
    [0x35, 0xb7, 0x79],
    [0x6e, 0xce, 0x58],
    [0xb5, 0xde, 0x2b],
    [0xfd, 0xe7, 0x25],
];

/// Ten samples of matplotlib's plasma at t = 0, 1/9, …, 1.
const PLASMA: [[u8; 3]; 10] = [
    [0x0d, 0x08, 0x87],
    [0x46, 0x03, 0x9f],
    [0x72, 0x01, 0xa8],
    [0x9c, 0x17, 0x9e],
    [0xbd, 0x37, 0x86],
    [0xd8, 0x57, 0x6b],
    [0xed, 0x79, 0x53],
    [0xfb, 0x9f, 0x3a],
    [0xfd, 0xca, 0x26],
    [0xf0, 0xf9, 0x21],
];

/// Nine samples of Moreland's cool-warm map at t = 0, 1/8, …, 1.
const COOLWARM: [[u8; 3]; 9] = [
    [59, 76, 192],
    [98, 130, 234],
    [141, 176, 254],
    [184, 208, 249],
    [221, 221, 221],
    [245, 196, 173],
    [244, 154, 123],
    [222, 96, 77],
    [180, 4, 38],
];

const GRAYSCALE: [[u8; 3]; 2] = [[0, 0, 0], [255, 255, 255]];

impl Colormap {
    fn control_points(self) -> &'static [[u8; 3]] {
        match self {
            Colormap::Viridis => &VIRIDIS,
            Colormap::Plasma => &PLASMA,
            Colormap::Coolwarm => &COOLWARM,
            Colormap::Grayscale => &GRAYSCALE,
        }
    }

    /// The 256-entry table (sRGB in [0, 1], alpha 1) both renderers use.
    pub fn table(self) -> [[f32; 4]; LUT_SIZE] {
        let points = self.control_points();
        let segments = (points.len() - 1) as f32;
        let mut table = [[0.0; 4]; LUT_SIZE];
        for (i, entry) in table.iter_mut().enumerate() {
            let u = i as f32 / (LUT_SIZE - 1) as f32 * segments;
            let k = (u.floor() as usize).min(points.len() - 2);
            let f = u - k as f32;
            for c in 0..3 {
                let a = f32::from(points[k][c]) / 255.0;
                let b = f32::from(points[k + 1][c]) / 255.0;
                entry[c] = a + (b - a) * f;
            }
            entry[3] = 1.0;
        }
        table
    }
}

/// How the scalar range of a colormap is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Range {
    /// From the smallest to the largest finite value in the data.
    #[default]
    Auto,
    /// Symmetric about zero: ±(largest finite |value|). For diverging maps.
    Symmetric,
    /// A fixed range; values outside are clamped to the ends of the map.
    Fixed {
        /// Value drawn with the first colour.
        min: f32,
        /// Value drawn with the last colour.
        max: f32,
    },
}

impl Range {
    /// The concrete `(min, max)` for `values` (min < max always; a constant or
    /// empty data set gets a unit-wide range around its value).
    pub fn resolve(self, values: &[f32]) -> (f32, f32) {
        let (lo, hi) = match self {
            Range::Fixed { min, max } => (min, max),
            Range::Auto => finite_extent(values),
            Range::Symmetric => {
                let (lo, hi) = finite_extent(values);
                let m = lo.abs().max(hi.abs());
                (-m, m)
            }
        };
        if lo.is_finite() && hi.is_finite() && lo < hi {
            (lo, hi)
        } else if lo.is_finite() {
            (lo - 0.5, lo + 0.5)
        } else {
            (0.0, 1.0)
        }
    }
}

fn finite_extent(values: &[f32]) -> (f32, f32) {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for &v in values.iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi { (0.0, 0.0) } else { (lo, hi) }
}

/// Looks `t` (0 = first colour, 1 = last) up in `table` with linear
/// interpolation between entries: the same formula the shaders use.
#[inline]
pub fn lookup(table: &[[f32; 4]; LUT_SIZE], t: f32) -> [f32; 4] {
    let u = t.clamp(0.0, 1.0) * (LUT_SIZE - 1) as f32;
    // u >= 0 (or NaN, which casts to 0), so truncation is the floor.
    let i = (u as usize).min(LUT_SIZE - 2);
    let f = u - i as f32;
    let (a, b) = (table[i], table[i + 1]);
    [
        a[0] + (b[0] - a[0]) * f,
        a[1] + (b[1] - a[1]) * f,
        a[2] + (b[2] - a[2]) * f,
        a[3] + (b[3] - a[3]) * f,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_hit_their_control_points_at_the_ends() {
        for map in [
            Colormap::Viridis,
            Colormap::Plasma,
            Colormap::Coolwarm,
            Colormap::Grayscale,
        ] {
            let table = map.table();
            let first = map.control_points()[0];
            let last = *map.control_points().last().unwrap();
            for c in 0..3 {
                assert!((table[0][c] - f32::from(first[c]) / 255.0).abs() < 1e-6);
                assert!((table[255][c] - f32::from(last[c]) / 255.0).abs() < 1e-6);
            }
            assert_eq!(lookup(&table, 1.0), table[255]);
            assert_eq!(lookup(&table, -3.0), table[0]);
        }
    }

    #[test]
    fn ranges_resolve_to_a_nonempty_interval() {
        assert_eq!(Range::Auto.resolve(&[1.0, f32::NAN, 3.0]), (1.0, 3.0));
        assert_eq!(Range::Symmetric.resolve(&[-1.0, 3.0]), (-3.0, 3.0));
        assert_eq!(Range::Auto.resolve(&[2.0, 2.0]), (1.5, 2.5));
        assert_eq!(Range::Auto.resolve(&[]), (-0.5, 0.5));
        assert_eq!(Range::Fixed { min: 5.0, max: 1.0 }.resolve(&[]), (4.5, 5.5));
    }
}
