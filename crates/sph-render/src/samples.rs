//! Seeded synthetic inputs: a dam-break-like lattice block, a random cloud, a
//! ring wall with a travelling excitation, and the loader of the stored
//! solver snapshot. Used by the golden images, the benchmark and the example;
//! handy for trying styles without a solver.

use glam::Vec2;

use crate::scene::Rect;

/// A rectangular block of particles on a square lattice in the lower left of
/// `world` (40 % of its width, 70 % of its height), about `count` particles.
/// Returns the positions and the lattice spacing.
pub fn lattice_block(count: usize, world: Rect) -> (Vec<Vec2>, f32) {
    let size = world.size() * Vec2::new(0.4, 0.7);
    let spacing = (size.x * size.y / count.max(1) as f32).sqrt();
    let columns = ((size.x / spacing).round() as usize).max(1);
    let rows = count.div_ceil(columns);
    let positions = (0..rows * columns)
        .take(count)
        .map(|i| {
            world.min
                + Vec2::new(
                    ((i % columns) as f32 + 0.5) * spacing,
                    ((i / columns) as f32 + 0.5) * spacing,
                )
        })
        .collect();
    (positions, spacing)
}

/// A small, seeded generator (xorshift64*), so inputs are the same on every
/// machine without a random-number crate.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed (any value, zero included).
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// The next value, uniform in [0, 1).
    pub fn next_f32(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40;
        bits as f32 / (1u64 << 24) as f32
    }
}

/// `count` particles scattered over three overlapping Gaussian-ish blobs in
/// `world`, from `seed`, with a signed scalar (a pressure-like pattern
/// `sin 3x · cos 2y` over the unit square of the world).
pub fn random_cloud(count: usize, world: Rect, seed: u64) -> (Vec<Vec2>, Vec<f32>) {
    let mut rng = Rng::new(seed);
    let size = world.size();
    let centers = [
        Vec2::new(0.3, 0.4),
        Vec2::new(0.65, 0.6),
        Vec2::new(0.5, 0.25),
    ];
    let mut positions = Vec::with_capacity(count);
    let mut scalars = Vec::with_capacity(count);
    for i in 0..count {
        let c = centers[i % centers.len()];
        // Sum of uniforms: a bell-shaped offset without transcendental functions.
        let dx = (rng.next_f32() + rng.next_f32() + rng.next_f32() - 1.5) * 0.18;
        let dy = (rng.next_f32() + rng.next_f32() + rng.next_f32() - 1.5) * 0.18;
        let unit = (c + Vec2::new(dx, dy)).clamp(Vec2::ZERO, Vec2::ONE);
        positions.push(world.min + unit * size);
        scalars.push(
            (3.0 * std::f32::consts::TAU * unit.x / 2.0).sin()
                * (2.0 * std::f32::consts::TAU * unit.y / 2.0).cos(),
        );
    }
    (positions, scalars)
}

/// A closed ring of `vertices` points of `radius` around `center`, with a
/// membrane-potential-like scalar per vertex: an excitation pulse centred at
/// angle `phase` (radians), 1 at its peak and 0 at rest.
pub fn ring_wall(center: Vec2, radius: f32, vertices: usize, phase: f32) -> (Vec<Vec2>, Vec<f32>) {
    (0..vertices)
        .map(|i| {
            let angle = i as f32 / vertices as f32 * std::f32::consts::TAU;
            let point = center + radius * Vec2::new(angle.cos(), angle.sin());
            let lag = (angle - phase).rem_euclid(std::f32::consts::TAU);
            // Sharp rise ahead of the pulse, slow recovery behind it.
            let potential = (-lag / 1.2).exp() * (1.0 - (-lag * 8.0).exp()) * 1.6;
            (point, potential)
        })
        .unzip()
}

/// A stored solver frame: positions and densities with the world rectangle
/// and particle spacing from its header.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// The tank.
    pub world: Rect,
    /// Particle spacing of the scene (m).
    pub spacing: f32,
    /// Particle positions (m).
    pub positions: Vec<Vec2>,
    /// Particle densities (kg/m³).
    pub densities: Vec<f32>,
}

impl Snapshot {
    /// Parses the CSV of `tests/golden/dam_break_snapshot.csv`: `#` comment
    /// lines (one of them `# world x0 y0 x1 y1 spacing s`), a header line
    /// `x,y,density`, then one particle per line. `None` if malformed.
    pub fn parse(text: &str) -> Option<Self> {
        let mut world = None;
        let mut spacing = None;
        let mut positions = Vec::new();
        let mut densities = Vec::new();
        for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
            if let Some(comment) = line.strip_prefix('#') {
                let words: Vec<&str> = comment.split_whitespace().collect();
                if let ["world", x0, y0, x1, y1, "spacing", s] = words.as_slice() {
                    let n = |w: &str| w.parse::<f32>().ok();
                    world = Some(Rect::new(
                        Vec2::new(n(x0)?, n(y0)?),
                        Vec2::new(n(x1)?, n(y1)?),
                    ));
                    spacing = Some(n(s)?);
                }
                continue;
            }
            if line.starts_with('x') {
                continue;
            }
            let mut fields = line.split(',').map(|f| f.trim().parse::<f32>().ok());
            let (x, y, density) = (fields.next()??, fields.next()??, fields.next()??);
            positions.push(Vec2::new(x, y));
            densities.push(density);
        }
        Some(Self {
            world: world?,
            spacing: spacing?,
            positions,
            densities,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_are_seeded_and_sized() {
        let world = Rect::new(Vec2::ZERO, Vec2::new(2.0, 1.0));
        let (block, spacing) = lattice_block(1000, world);
        assert_eq!(block.len(), 1000);
        assert!(spacing > 0.0);
        let (a, sa) = random_cloud(500, world, 7);
        let (b, sb) = random_cloud(500, world, 7);
        assert_eq!(a, b);
        assert_eq!(sa, sb);
        assert!(
            a.iter()
                .all(|p| p.x >= 0.0 && p.x <= 2.0 && p.y >= 0.0 && p.y <= 1.0)
        );
        let (ring, potential) = ring_wall(Vec2::ZERO, 1.0, 64, 0.0);
        assert_eq!((ring.len(), potential.len()), (64, 64));
    }

    #[test]
    fn snapshot_parses_and_rejects_garbage() {
        let text = "# world 0 0 4 3 spacing 0.025\nx,y,density\n0.5,0.25,1000.5\n1,2,999\n";
        let snapshot = Snapshot::parse(text).expect("valid");
        assert_eq!(snapshot.positions.len(), 2);
        assert_eq!(snapshot.densities[1], 999.0);
        assert_eq!(snapshot.world.max, Vec2::new(4.0, 3.0));
        assert!(Snapshot::parse("x,y,density\n1,2\n").is_none());
        assert!(
            Snapshot::parse("x,y,density\n1,2,3\n").is_none(),
            "no world header"
        );
    }
}
