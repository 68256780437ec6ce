//! Parity of the fast passes with a plain scalar reference.
//!
//! The reference evaluates the same pair formulas ([`crate::pairs`], scalar)
//! by brute force over every particle pair (minimum image on periodic axes)
//! with plain `if`s on the run's settings, summing in `f64`. The fast passes
//! (cell spans, SIMD lanes, masks, one monomorphised instantiation per
//! setting) must agree within `1e-5` of the sum of the terms' magnitudes, on
//! seeded random particle sets in a box with an obstacle (walls and
//! corners), and in a channel periodic in x, for every method option and
//! both wall models. Wall particles are found with the walls' own query
//! (`Boundaries::for_each_near`), which both sides share; the dummy wall
//! particles' extrapolated pressures and ghost velocities are checked
//! against their own brute-force sums.

use glam::{DVec2, Vec2};

use crate::boundary::{FluidSide, Wall, WallModel};
use crate::pairs::{
    DensityShape, GradientShape, PairConstants, Poly6Shape, SpikyShape, Wendland, support_fraction,
    viscosity_laplacian,
};
use crate::params::{DensityKernel, FluidParameters, PressureForce, PressureKernel};
use crate::scene::{Domain, Scene};
use crate::{Periodic, Solver};

/// A small deterministic generator (xorshift64*), so the test needs no crate.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A jittered lattice with random velocities, in a box with a circular
/// obstacle, or in a channel periodic in x.
fn scene(fluid: FluidParameters, periodic: bool, seed: u64) -> Scene {
    let dx = fluid.particle_spacing;
    let mut rng = Rng(seed);
    let (min, max) = (Vec2::ZERO, Vec2::new(0.3, 0.2));
    let mut scene = Scene::empty(
        "parity",
        fluid,
        Domain {
            min: if periodic {
                min
            } else {
                min - Vec2::splat(0.05)
            },
            max: if periodic {
                Vec2::new(max.x, max.y)
            } else {
                max + Vec2::splat(0.05)
            },
            periodic: Periodic {
                x: periodic,
                y: false,
            },
        },
    );
    let center = Vec2::new(0.15, 0.1);
    let radius = 0.03;
    if periodic {
        scene
            .walls
            .push(Wall::segment(Vec2::new(-1.0, 0.0), Vec2::new(1.3, 0.0)));
        scene
            .walls
            .push(Wall::segment(Vec2::new(-1.0, 0.2), Vec2::new(1.3, 0.2)));
    } else {
        scene
            .walls
            .push(Wall::rectangle(min, max, FluidSide::Inside));
        scene
            .walls
            .push(Wall::circle(center, radius, FluidSide::Outside, dx));
    }
    scene.fill(
        min,
        max,
        |x| periodic || x.distance(center) > radius + dx,
        |_| Vec2::ZERO,
    );
    for (x, v) in scene.positions.iter_mut().zip(&mut scene.velocities) {
        let jitter = Vec2::new(rng.next() - 0.5, rng.next() - 0.5) * (0.3 * dx);
        let moved = *x + jitter;
        let inside = moved.y > 0.25 * dx
            && moved.y < max.y - 0.25 * dx
            && (periodic
                || (moved.x > 0.25 * dx
                    && moved.x < max.x - 0.25 * dx
                    && moved.distance(center) > radius + 0.5 * dx));
        if inside {
            *x = moved;
        }
        *v = Vec2::new(rng.next() - 0.5, rng.next() - 0.5) * 2.0;
    }
    scene.expected_speed = 1.0;
    scene
}

/// The reference density `m Σ_j W_ij + ρ0 Σ_b V_b W_ib` and the magnitude
/// scale of its terms.
fn reference_density(s: &Solver, i: usize) -> (f64, f64) {
    let p = &s.world.parameters;
    let c = PairConstants::new(p.support_radius());
    let xs = &s.world.particles.positions;
    let weight = |d: f32| -> f32 {
        let t = support_fraction(d, &c);
        match p.density_kernel {
            DensityKernel::WendlandC2 => Wendland::weight(d * d, t, 1.0, &c),
            DensityKernel::Poly6 => Poly6Shape::weight(d * d, t, 1.0, &c),
        }
    };
    let mut sum = 0.0f64;
    for j in 0..xs.len() {
        let d = s.world.grid.displacement(xs[i], xs[j]).length();
        if d < p.support_radius() {
            sum += f64::from(s.world.mass * weight(d));
        }
    }
    s.world
        .boundaries
        .for_each_near(xs[i], |_, _, d, volume, _, _| {
            sum += f64::from(p.rest_density * volume * weight(d));
        });
    (sum, sum.abs())
}

/// The reference acceleration, XSPH drift and transport shift of particle
/// `i`, with the magnitude scale of each.
fn reference_forces(s: &Solver, i: usize) -> ([DVec2; 3], [f64; 3]) {
    let p = &s.world.parameters;
    let h = p.support_radius();
    let c = PairConstants::new(h);
    let smoothing = 0.5 * h;
    let (xs, vs) = (&s.world.particles.positions, &s.world.particles.velocities);
    let (rhos, ps) = (&s.world.particles.densities, &s.world.particles.pressures);
    let mass = s.world.mass;
    let mu = p.dynamic_viscosity * s.world.viscosity_calibration;
    let alpha_c = p.artificial_viscosity * p.sound_speed;
    let gradient = |d: f32| -> f32 {
        let t = support_fraction(d, &c);
        match (p.pressure_kernel, p.density_kernel) {
            (PressureKernel::Spiky, _) => SpikyShape::factor(d * d, d, t, 1.0, &c),
            (PressureKernel::Density, DensityKernel::WendlandC2) => {
                Wendland::factor(d * d, d, t, 1.0, &c)
            }
            (PressureKernel::Density, DensityKernel::Poly6) => {
                Poly6Shape::factor(d * d, d, t, 1.0, &c)
            }
        }
    };
    let symmetric = p.pressure_force == PressureForce::Symmetric;
    let (xi, vi, rho_i, p_i) = (xs[i], vs[i], rhos[i], ps[i]);
    let mut acc = DVec2::ZERO;
    let mut drift = DVec2::ZERO;
    let mut shift = DVec2::ZERO;
    let mut scale = [0.0f64; 3];
    let mut add = |k: usize, target: &mut DVec2, v: Vec2| {
        let v = v.as_dvec2();
        *target += v;
        scale[k] += v.length();
    };
    for j in 0..xs.len() {
        let r = s.world.grid.displacement(xi, xs[j]);
        let d = r.length();
        if d >= h {
            continue;
        }
        let t = support_fraction(d, &c);
        let grad = gradient(d);
        let (vj, rho_j, p_j) = (vs[j], rhos[j], ps[j]);
        let pressure = if symmetric {
            p_i / (rho_i * rho_i) + p_j / (rho_j * rho_j)
        } else {
            0.5 * (p_i + p_j) / rho_j / rho_i
        };
        add(0, &mut acc, -mass * pressure * grad * r);
        let lap = viscosity_laplacian(t, &c);
        add(0, &mut acc, (mu / rho_i) * mass * lap / rho_j * (vj - vi));
        if p.artificial_viscosity > 0.0 {
            let approach = (vi - vj).dot(r).min(0.0);
            let mu_ij = smoothing * approach / (d * d + 0.01 * smoothing * smoothing);
            add(
                0,
                &mut acc,
                alpha_c * mass * 2.0 * mu_ij / (rho_i + rho_j) * grad * r,
            );
        }
        if p.xsph > 0.0 {
            let u = (c.h2 - d * d).max(0.0);
            let w = c.poly6_value * u * u * u;
            add(
                1,
                &mut drift,
                p.xsph * mass * 2.0 * w / (rho_i + rho_j) * (vj - vi),
            );
        }
        if p.transport_pressure > 0.0 {
            let b = 1.0 / (rho_i * rho_i) + 1.0 / (rho_j * rho_j);
            add(2, &mut shift, -p.transport_pressure * mass * b * grad * r);
        }
    }
    let b = &s.world.boundaries;
    let dummy = b.dummy_state();
    b.for_each_near(xi, |w, r, d, volume, vb, no_slip| {
        if d <= 0.0 {
            return;
        }
        let t = support_fraction(d, &c);
        let grad = gradient(d);
        let lap = viscosity_laplacian(t, &c);
        let m_w = p.rest_density * volume;
        if let Some((pressures, densities, ghosts)) = dummy {
            let (p_w, rho_w) = (pressures[w], densities[w]);
            let pressure = if symmetric {
                p_i / (rho_i * rho_i) + p_w / (rho_w * rho_w)
            } else {
                0.5 * (p_i + p_w) / rho_w / rho_i
            };
            add(0, &mut acc, -m_w * pressure * grad * r);
            add(
                0,
                &mut acc,
                (mu / rho_i) * m_w / rho_w * lap * (ghosts[w] - vi),
            );
            if p.artificial_viscosity > 0.0 {
                let approach = (vi - vb).dot(r).min(0.0);
                let mu_ib = smoothing * approach / (d * d + 0.01 * smoothing * smoothing);
                add(
                    0,
                    &mut acc,
                    alpha_c * m_w * 2.0 * mu_ib / (rho_i + rho_w) * grad * r,
                );
            }
            if p.transport_pressure > 0.0 {
                let q = 1.0 / (rho_i * rho_i) + 1.0 / (rho_w * rho_w);
                add(2, &mut shift, -p.transport_pressure * m_w * q * grad * r);
            }
        } else {
            add(0, &mut acc, -m_w * p_i / (rho_i * rho_i) * grad * r);
            add(
                0,
                &mut acc,
                (mu / rho_i) * b.viscous_scale() * no_slip * volume * lap * (vb - vi),
            );
            if p.artificial_viscosity > 0.0 {
                let approach = (vi - vb).dot(r).min(0.0);
                let mu_ib = smoothing * approach / (d * d + 0.01 * smoothing * smoothing);
                add(0, &mut acc, alpha_c * m_w * mu_ib / rho_i * grad * r);
            }
        }
    });
    let body = (p.gravity + s.world.body_force).as_dvec2();
    acc += body;
    scale[0] += body.length();
    ([acc, drift, shift], scale)
}

/// The reference pressure and ghost velocity of dummy wall particle `b`
/// (brute force over every fluid particle, in `f64`), with the magnitude
/// scale of each.
fn reference_wall_state(s: &Solver, b: usize) -> ((f64, DVec2), (f64, f64)) {
    let p = &s.world.parameters;
    let h = p.support_radius();
    let c = PairConstants::new(h);
    let walls = &s.world.boundaries;
    let fluid = &s.world.particles;
    let xb = walls.positions()[b];
    let load = (p.gravity + s.world.body_force - walls.accelerations()[b]).as_dvec2();
    let head_scale = 1.0 / (load.length() * f64::from(h)).max(f64::from(f32::MIN_POSITIVE));
    let (mut weight, mut pressure, mut scale, mut velocity, mut speeds) =
        (0.0f64, 0.0f64, 0.0f64, DVec2::ZERO, 0.0f64);
    for j in 0..fluid.len() {
        let r = s.world.grid.displacement(xb, fluid.positions[j]);
        let d = r.length();
        let on_side = walls.sides()[b]
            .iter()
            .all(|&(n, bound)| (-r).dot(n) > bound);
        if d >= h || !on_side {
            continue;
        }
        let w = f64::from(Poly6Shape::weight(d * d, 0.0, 1.0, &c));
        let (p_j, rho_j) = (f64::from(fluid.pressures[j]), f64::from(fluid.densities[j]));
        let pressed = (p_j * head_scale / rho_j).clamp(0.0, 1.0);
        let term = (p_j + pressed * rho_j * load.dot(r.as_dvec2())) * w;
        weight += w;
        pressure += term;
        // The weight (h² − r²)³ from an f32 r² (a few ulps) carries a
        // relative error of about 3 ε h²/(h² − r²): near the edge of the
        // support the f32 sum cannot do better than that.
        let u = f64::from(h * h) - f64::from(d) * f64::from(d);
        let conditioning = 4.0 * f64::from(f32::EPSILON) * f64::from(h * h) / u.max(1e-30) / 1e-5;
        let spread = 1.0 + 3.0 * conditioning;
        scale += term.abs() * spread;
        velocity += w * fluid.velocities[j].as_dvec2();
        speeds += w * f64::from(fluid.velocities[j].length()) * spread;
    }
    let vb = walls.velocities()[b].as_dvec2();
    let no_slip = f64::from(walls.no_slip()[b]);
    if weight == 0.0 {
        return ((0.0, vb), (0.0, vb.length()));
    }
    let mut p_w = pressure / weight;
    if p.clamp_negative_pressure {
        p_w = p_w.max(0.0);
    }
    let ghost = vb + no_slip * (vb - velocity / weight);
    let ghost_scale = vb.length() * (1.0 + no_slip) + no_slip * speeds / weight;
    ((p_w, ghost), (scale / weight, ghost_scale))
}

fn check(s: &mut Solver, label: &str) {
    s.evaluate().expect("the parity scenes evaluate");
    let n = s.world.particles.len();
    for i in 0..n {
        let (rho, scale) = reference_density(s, i);
        let got = f64::from(s.world.particles.densities[i]);
        assert!(
            (got - rho).abs() <= 1e-5 * scale + 1e-9,
            "{label}: density of particle {i}: fast {got}, reference {rho}"
        );
    }
    let walls = &s.world.boundaries;
    if let Some((pressures, _, ghosts)) = walls.dummy_state() {
        for b in 0..walls.particle_count() {
            let ((pressure, ghost), (p_scale, v_scale)) = reference_wall_state(s, b);
            let (got_p, got_v) = (f64::from(pressures[b]), ghosts[b].as_dvec2());
            assert!(
                (got_p - pressure).abs() <= 1e-5 * p_scale + 1e-9,
                "{label}: pressure of wall particle {b}: fast {got_p}, reference {pressure}"
            );
            assert!(
                (got_v - ghost).length() <= 1e-5 * v_scale + 1e-9,
                "{label}: ghost velocity of wall particle {b}: fast {got_v}, reference {ghost}"
            );
        }
    }
    let (fast_drift, fast_shift) = s.scheme.advection();
    let xsph_on = !fast_drift.is_empty();
    for i in 0..n {
        let ([acc, drift, shift], scale) = reference_forces(s, i);
        let fast = [
            s.world.particles.accelerations[i].as_dvec2(),
            if xsph_on {
                fast_drift[i].as_dvec2()
            } else {
                DVec2::ZERO
            },
            if xsph_on {
                fast_shift[i].as_dvec2()
            } else {
                DVec2::ZERO
            },
        ];
        for (k, (want, name)) in [(acc, "acceleration"), (drift, "drift"), (shift, "shift")]
            .into_iter()
            .enumerate()
        {
            let err = (fast[k] - want).length();
            assert!(
                err <= 1e-5 * scale[k] + 1e-9,
                "{label}: {name} of particle {i}: fast {}, reference {want} (scale {})",
                fast[k],
                scale[k]
            );
        }
    }
}

#[test]
fn fast_passes_match_the_scalar_reference_for_every_option() {
    let mut cases = 0;
    for periodic in [false, true] {
        for wall_model in [WallModel::Dummy, WallModel::Akinci] {
            for density_kernel in [DensityKernel::WendlandC2, DensityKernel::Poly6] {
                if wall_model == WallModel::Akinci && density_kernel != DensityKernel::Poly6 {
                    continue; // the Akinci sheet is calibrated for poly6 only
                }
                for pressure_kernel in [PressureKernel::Density, PressureKernel::Spiky] {
                    for pressure_force in [PressureForce::Symmetric, PressureForce::Muller2003] {
                        for flags in 0..8u32 {
                            let mut fluid = FluidParameters::water(0.01);
                            fluid.wall_model = wall_model;
                            fluid.density_kernel = density_kernel;
                            fluid.pressure_kernel = pressure_kernel;
                            fluid.pressure_force = pressure_force;
                            fluid.dynamic_viscosity = 1e-2;
                            fluid.max_density_ratio = 10.0;
                            fluid.artificial_viscosity = if flags & 1 != 0 { 0.1 } else { 0.0 };
                            fluid.transport_pressure = if flags & 2 != 0 { 1e4 } else { 0.0 };
                            fluid.xsph = if flags & 4 != 0 { 0.5 } else { 0.0 };
                            let label = format!(
                                "periodic {periodic}, {wall_model:?}, {density_kernel:?}, \
                                 {pressure_kernel:?}, {pressure_force:?}, flags {flags:03b}"
                            );
                            let scene = scene(fluid, periodic, 17 + u64::from(flags));
                            let mut solver = Solver::new(scene).expect(&label);
                            check(&mut solver, &label);
                            cases += 1;
                        }
                    }
                }
            }
        }
    }
    assert_eq!(cases, 2 * (2 + 1) * 2 * 2 * 8);
}
