//! The device-side records, byte for byte as `shaders/step/common.wgsl`
//! declares them, and how a [`BackendScene`] becomes them: the parameters
//! and pair constants, the wall particles sorted into the grid's cells, the
//! wall edges with what the collision needs of their walls.

use bytemuck::{Pod, Zeroable};
use glam::Vec2;
use sph_solver::boundary::{FluidSide, WallMotion};
use sph_solver::pairs::PairConstants;
use sph_solver::{
    BackendScene, DensityKernel, EquationOfState, FluidScheme, Integrator, PressureForce,
    PressureKernel, TimeStep, WallModel,
};

use crate::GpuError;

/// The run's parameters (`Params` in the shaders; 224 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub(crate) struct Params {
    pub n: u32,
    pub n_cells: u32,
    pub nx: u32,
    pub ny: u32,
    pub n_wall: u32,
    pub wall_cells: u32,
    pub n_blocks: u32,
    pub n_groups: u32,
    pub grid_min: [f32; 2],
    pub inv_w: [f32; 2],
    pub extent: [f32; 2],
    pub half_extent: [f32; 2],
    pub body: [f32; 2],
    pub domain_min: [f32; 2],
    pub domain_max: [f32; 2],
    pub gravity: [f32; 2],
    pub h: f32,
    pub inv_h: f32,
    pub h2: f32,
    pub mass: f32,
    pub rest_density: f32,
    pub sound_speed: f32,
    pub eos_b: f32,
    pub gamma: f32,
    pub viscosity: f32,
    pub artificial: f32,
    pub xsph: f32,
    pub background: f32,
    pub smoothing: f32,
    pub r_floor: f32,
    pub wendland_value: f32,
    pub wendland_gradient: f32,
    pub poly6_value: f32,
    pub poly6_gradient: f32,
    pub spiky_gradient: f32,
    pub laplacian: f32,
    pub viscous_scale: f32,
    pub contact: f32,
    pub max_density: f32,
    pub courant: f32,
    pub force_coefficient: f32,
    pub viscous_dt: f32,
    pub max_dt: f32,
    pub fixed_dt: f32,
    pub move_limit: f32,
    pub head_floor: f32,
    pub _pad: [f32; 2],
}

const _: () = assert!(std::mem::size_of::<Params>() == 224);

/// A wall particle (`WallParticle`; 96 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub(crate) struct WallParticle {
    pub position: [f32; 2],
    pub volume: f32,
    pub no_slip: f32,
    pub velocity: [f32; 2],
    pub acceleration: [f32; 2],
    pub sides: [[f32; 4]; 3],
    pub edge: u32,
    pub _pad: [u32; 3],
}

const _: () = assert!(std::mem::size_of::<WallParticle>() == 96);

/// A wall edge (`Edge`; 80 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub(crate) struct Edge {
    pub a: [f32; 2],
    pub b: [f32; 2],
    pub normal: [f32; 2],
    pub prev_normal: [f32; 2],
    pub next_normal: [f32; 2],
    pub va: [f32; 2],
    pub vb: [f32; 2],
    pub wall: u32,
    pub flags: u32,
    pub restitution: f32,
    pub friction: f32,
    pub _pad: [u32; 2],
}

const _: () = assert!(std::mem::size_of::<Edge>() == 80);

/// A step's report (`StepRecord`; 48 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct StepRecord {
    pub dt: f32,
    pub adaptive_dt: f32,
    pub limit: u32,
    pub max_density: f32,
    pub max_acceleration: f32,
    pub max_speed: f32,
    pub kinetic: f32,
    pub potential: f32,
    pub contacts: u32,
    pub _pad: [u32; 3],
}

/// Size of the per-particle force output (`Acceleration`).
pub(crate) const ACCELERATION_BYTES: u64 = 32;

/// Refuses what the GPU step does not do, naming it and what to do instead.
pub(crate) fn check_supported(s: &BackendScene<'_>) -> Result<(), GpuError> {
    let p = s.parameters;
    let refuse = |what: String| Err(GpuError::Unsupported { what });
    if p.scheme != FluidScheme::Wcsph {
        return refuse(format!(
            "fluid.scheme = \"{}\" (the GPU backend has the WCSPH step only)",
            sph_solver::variant_name(&p.scheme).unwrap_or("?")
        ));
    }
    if s.openings > 0 {
        return refuse(format!(
            "{} opening(s) (inflows and outflows run on the CPU only)",
            s.openings
        ));
    }
    if s.holds > 0 {
        return refuse(format!("{} hold(s) (holds run on the CPU only)", s.holds));
    }
    for (k, wall) in s.boundaries.walls().iter().enumerate() {
        if wall.motion == WallMotion::Kinematic {
            return refuse(format!(
                "wall {k} driven by the caller (a deforming wall, as the heart's); the GPU backend has walls that stand still or move by a prescribed law"
            ));
        }
    }
    if s.grid.cells.0 < 3 && s.grid.periodic.x || s.grid.cells.1 < 3 && s.grid.periodic.y {
        return refuse("a periodic axis shorter than 3 support radii".into());
    }
    let cells = u64::from(s.grid.cells.0) * u64::from(s.grid.cells.1);
    if cells > 1 << 26 {
        return refuse(format!(
            "a domain of {cells} grid cells (the GPU grid is dense: at most {} cells; shrink the domain)",
            1u64 << 26
        ));
    }
    Ok(())
}

/// The pipeline constants of the run's settings (`override`s of `common.wgsl`).
pub(crate) fn pipeline_constants(s: &BackendScene<'_>) -> Vec<(&'static str, f64)> {
    let p = s.parameters;
    let b = |x: bool| if x { 1.0 } else { 0.0 };
    let density = match p.density_kernel {
        DensityKernel::WendlandC2 => 0.0,
        DensityKernel::Poly6 => 1.0,
    };
    let gradient = match (p.pressure_kernel, p.density_kernel) {
        (PressureKernel::Spiky, _) => 2.0,
        (PressureKernel::Density, DensityKernel::WendlandC2) => 0.0,
        (PressureKernel::Density, DensityKernel::Poly6) => 1.0,
    };
    let (tait, tait7) = match p.equation_of_state {
        EquationOfState::Tait { gamma } => (true, gamma == 7.0),
        EquationOfState::Linear => (false, false),
    };
    vec![
        ("DENSITY_KERNEL", density),
        ("GRADIENT_KERNEL", gradient),
        ("MULLER", b(p.pressure_force == PressureForce::Muller2003)),
        ("ARTIFICIAL", b(p.artificial_viscosity > 0.0)),
        ("TRANSPORT", b(p.transport_pressure > 0.0)),
        ("XSPH", b(p.xsph > 0.0)),
        ("TAIT", b(tait)),
        ("TAIT7", b(tait7)),
        ("CLAMP", b(p.clamp_negative_pressure)),
        ("PERIODIC_X", b(s.grid.periodic.x)),
        ("PERIODIC_Y", b(s.grid.periodic.y)),
        ("AKINCI", b(p.wall_model == WallModel::Akinci)),
        ("FIXED_STEP", b(matches!(p.time_step, TimeStep::Fixed(_)))),
        ("VERLET", b(p.integrator == Integrator::VelocityVerlet)),
    ]
}

/// The parameters for `n` particles (the counts are filled by the caller).
pub(crate) fn params(s: &BackendScene<'_>) -> Params {
    let p = s.parameters;
    let h = p.support_radius();
    let c = PairConstants::new(h);
    let smoothing = 0.5 * h;
    let (courant, force, viscous, max, fixed) = match p.time_step {
        TimeStep::Adaptive {
            courant,
            force,
            viscous,
            max,
        } => (courant, force, viscous, max, 0.0),
        TimeStep::Fixed(dt) => (0.4, 0.25, 0.125, f32::INFINITY, dt),
    };
    let viscous_dt = if p.dynamic_viscosity > 0.0 {
        viscous * smoothing * smoothing / p.kinematic_viscosity()
    } else {
        f32::INFINITY
    };
    let (eos_b, gamma) = match p.equation_of_state {
        EquationOfState::Tait { gamma } => (
            p.rest_density * p.sound_speed * p.sound_speed / gamma,
            gamma,
        ),
        EquationOfState::Linear => (1.0, 1.0),
    };
    let g = &s.grid;
    let extent = g.max - g.min;
    let (nx, ny) = g.cells;
    let n_cells = nx * ny;
    Params {
        n_cells,
        nx,
        ny,
        wall_cells: n_cells + 1,
        n_blocks: n_cells.div_ceil(1024),
        grid_min: g.min.to_array(),
        inv_w: g.inv_width.to_array(),
        extent: extent.to_array(),
        half_extent: (0.5 * extent).to_array(),
        body: s.body.to_array(),
        domain_min: s.domain_min.to_array(),
        domain_max: s.domain_max.to_array(),
        gravity: p.gravity.to_array(),
        h,
        inv_h: c.inv_h,
        h2: c.h2,
        mass: s.mass,
        rest_density: p.rest_density,
        sound_speed: p.sound_speed,
        eos_b,
        gamma,
        viscosity: s.viscosity,
        artificial: p.artificial_viscosity * p.sound_speed,
        xsph: p.xsph,
        background: p.transport_pressure,
        smoothing,
        r_floor: c.r_floor,
        wendland_value: c.wendland_value,
        wendland_gradient: c.wendland_gradient,
        poly6_value: c.poly6_value,
        poly6_gradient: c.poly6_gradient,
        spiky_gradient: c.spiky_gradient,
        laplacian: c.laplacian,
        viscous_scale: s.boundaries.viscous_scale(),
        contact: s.boundaries.contact_distance(),
        max_density: p.max_density_ratio * p.rest_density,
        courant,
        force_coefficient: force,
        viscous_dt,
        max_dt: max,
        fixed_dt: fixed,
        move_limit: 0.5 * h,
        head_floor: f32::MIN_POSITIVE,
        ..Params::default()
    }
}

/// A point's cell index, as `cell_coord` and `cell_index` compute it.
pub(crate) fn cell_of(params: &Params, x: Vec2) -> u32 {
    let u = (x - Vec2::from(params.grid_min)) * Vec2::from(params.inv_w);
    let cx = (u.x.max(0.0).floor() as i64).clamp(0, i64::from(params.nx) - 1) as u32;
    let cy = (u.y.max(0.0).floor() as i64).clamp(0, i64::from(params.ny) - 1) as u32;
    cy * params.nx + cx
}

/// The wall particles sorted by cell (stably), their cell starts
/// (`n_cells + 1` entries) and, per sorted particle, its index in the
/// solver's order.
pub(crate) fn wall_particles(
    s: &BackendScene<'_>,
    params: &Params,
    edge_base: &[u32],
) -> (Vec<WallParticle>, Vec<u32>, Vec<u32>) {
    let b = s.boundaries;
    let n = b.particle_count();
    let cells: Vec<u32> = b.positions().iter().map(|x| cell_of(params, *x)).collect();
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_by_key(|&k| cells[k as usize]);
    let mut starts = vec![0u32; params.n_cells as usize + 1];
    for &c in &cells {
        starts[c as usize + 1] += 1;
    }
    for k in 0..params.n_cells as usize {
        starts[k + 1] += starts[k];
    }
    let particles = order
        .iter()
        .map(|&k| {
            let k = k as usize;
            let (wall, edge) = b.particle_edge(k);
            let side = |(n, c): (Vec2, f32)| [n.x, n.y, c, 0.0];
            let [sa, sb, sc] = b.sides()[k];
            WallParticle {
                position: b.positions()[k].to_array(),
                volume: b.volumes()[k],
                no_slip: b.no_slip()[k],
                velocity: b.velocities()[k].to_array(),
                acceleration: b.accelerations()[k].to_array(),
                sides: [side(sa), side(sb), side(sc)],
                edge: edge_base[wall] + edge as u32,
                _pad: [0; 3],
            }
        })
        .collect();
    (particles, starts, order)
}

/// Every wall's edges, numbered wall by wall, and each wall's first edge.
pub(crate) fn edges(s: &BackendScene<'_>) -> (Vec<Edge>, Vec<u32>) {
    let mut edges = Vec::new();
    let mut base = Vec::new();
    for (w, wall) in s.boundaries.walls().iter().enumerate() {
        base.push(edges.len() as u32);
        let count = wall.edge_count();
        let n = wall.vertices().len();
        let closed = wall.is_closed();
        for e in 0..count {
            let (a, b) = wall.edge(e);
            let has_prev = closed || e > 0;
            let has_next = closed || e + 1 < count;
            let prev = if has_prev {
                wall.edge_normal((e + n - 1) % n)
            } else {
                Vec2::ZERO
            };
            let next = if has_next {
                wall.edge_normal((e + 1) % n)
            } else {
                Vec2::ZERO
            };
            let flags = u32::from(has_prev)
                | (u32::from(has_next) << 1)
                | (u32::from(wall.side() == FluidSide::Both) << 2);
            edges.push(Edge {
                a: a.to_array(),
                b: b.to_array(),
                normal: wall.edge_normal(e).to_array(),
                prev_normal: prev.to_array(),
                next_normal: next.to_array(),
                va: wall.velocity_at(e, 0.0).to_array(),
                vb: wall.velocity_at(e, 1.0).to_array(),
                wall: w as u32,
                flags,
                restitution: wall.restitution,
                friction: wall.friction,
                _pad: [0; 2],
            });
        }
    }
    (edges, base)
}
