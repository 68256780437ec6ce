//! Boundaries (`docs/physics.md` § Walls): walls sampled with particles that take part in
//! density, pressure and viscosity, and the collision safety net with
//! Newton's law of restitution.
//!
//! Two layers, both always on:
//! 1. **Wall particles**, by [`WallModel`]:
//!    - [`WallModel::Dummy`] (the default; Adami, Hu & Adams 2012): `ceil(h/dx)`
//!      layers of particles at depths `(k + ½) dx` on the solid side of every
//!      wall, at spacing ≈ dx, each layer the edge offset by its depth and
//!      mitred to its neighbours, so a box corner is filled by a lattice that
//!      continues the fluid's (a straight wall across a whole period, which has
//!      no ends, is sampled at the centres of its intervals for the same reason). A particle has the fluid's volume m/ρ0 (scaled by
//!      its spacing along the layer), so it adds `m W_ib` to a fluid density
//!      exactly as the missing fluid row would. Every evaluation its pressure
//!      is extrapolated from the fluid around it,
//!      `p_w = Σ_f (p_f + φ_f ρ_f (g − a_w)·r_wf) W_wf / Σ_f W_wf`, its density
//!      follows from the inverse equation of state, and its velocity in the
//!      viscosity is the no-slip ghost `v_w + s (v_w − ũ)` (ũ the Shepard
//!      average of the fluid velocity, s = [`Wall::no_slip`]); the fluid sees it
//!      through its ordinary pressure and viscosity forms. φ_f =
//!      clamp(p_f/(ρ_f |g − a_w| h), 0, 1) is our addition: a fluid particle
//!      carries the hydrostatic head to the wall only in so far as it is pressed
//!      into the liquid, so a lone drop (p = 0) meets a wall at its own pressure
//!      and rebounds by the restitution law alone.
//!      A two-sided open wall ([`FluidSide::Both`]) has layers on both sides,
//!      each serving only the fluid on the other side of its edge and, where
//!      the layer is mitred outward, inside the wedge of the neighbouring edge.
//!      A one-sided open wall ([`FluidSide::Left`], [`FluidSide::Right`]) has
//!      them on its solid side only and serves all fluid, as a closed wall
//!      does. Where the layers of two one-sided or closed walls would stand for
//!      the same solid (a septum thinner than 2h), a particle clearly nearer
//!      another edge, on that edge's solid side, is dropped (decided once, at
//!      construction, also for moving walls), and of the two facing layers
//!      that meet near the septum's middle less than dx/2 apart, one (static
//!      walls; see `drop_twins`). A caller-driven (deforming)
//!      wall's dummy volumes follow its edge lengths.
//!    - [`WallModel::Akinci`] (the earlier model, poly6 only): one sheet at
//!      spacing `dx/2` along every wall, with volume `ψ_b = γ/Σ_b' W_bb'`
//!      (Akinci et al. 2012, times a calibration γ). They add `ρ0 ψ_b W_ib` to
//!      a fluid particle's density, push back with Akinci's
//!      `a_i = −ρ0 ψ_b (p_i/ρ_i²) ∇W_ib` (conservative) and carry the wall
//!      velocity into the viscosity sum (scaled by [`Wall::no_slip`] and by
//!      [`flat_wall_viscous_calibration`]). γ makes the first fluid row next to
//!      a flat wall sit exactly at ρ0 ([`flat_wall_calibration`]; a single sheet
//!      with `1/Σ W_bb'` volumes puts it at 1.59 ρ0 for h/dx = 2). The sheet
//!      pushes back about 5× weaker than the fluid rows it stands for, so the
//!      near-wall layer is squeezed (hydrostatic error 16–30 % of ρ0gH, see
//!      `docs/validation.md`).
//! 2. **Collision**: after the position update a fluid particle closer than
//!    `r_c = dx/4` to a wall (signed distance, so one that crossed it too) is
//!    put back at `r_c` along the wall normal, and its velocity relative to
//!    the wall loses its normal part by the restitution `e`:
//!    `v_n' = −e v_n`, `v_t' = (1 − μ_f) v_t`.

pub mod geometry;
mod wall;

pub use wall::{FluidSide, Wall, WallDistance, WallMotion};

use glam::Vec2;
use rayon::prelude::*;
use sph_kernels::{Kernel, Poly6};
use sph_spatial::{Grid, GridConfig, OutOfBounds};

use crate::error::SolverError;
use crate::passes::{ExtrapolationPoint, FluidInputs, extrapolation_sums};

/// Where a wall particle sits: wall, edge, parameter along the edge (outside
/// [0, 1] for the corner particles of a dummy layer), and offset along the
/// edge's normal ([`Wall::edge_normal`]; negative: on the solid side).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Anchor {
    wall: u32,
    edge: u32,
    along: f32,
    offset: f32,
}

/// One wall particle near a fluid particle, as the density pass found it:
/// its index `b`, `r = x_i − x_b` and `d = |r|` (16 bytes).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct WallPair {
    pub b: u32,
    pub d: f32,
    pub r: Vec2,
}

/// The fluid-to-wall neighbours of one evaluation: for every fluid slot the
/// wall particles within h that serve it, in the order the wall grid's
/// search reports them ([`Boundaries::for_each_near`]). The density pass
/// records them once per evaluation (positions and order are fixed until the
/// particles move), and the wall force pass and DFSPH's wall gradient read
/// them instead of searching the wall grid again, so they see the same
/// neighbours in the same order and sum to the same bits.
///
/// Kept per chunk of slots (each chunk is filled by one task of the density
/// pass, so the build is parallel and its layout does not depend on the
/// thread count): per slot the end of its run in the chunk's pair list (4
/// bytes a particle) and 16 bytes a near-wall pair. The buffers keep their
/// capacity between steps.
#[derive(Clone, Debug, Default)]
pub(crate) struct WallPairs {
    chunk: usize,
    lists: Vec<ChunkPairs>,
}

/// The pairs of one chunk of slots: `ends[k]` is the end of slot
/// `first + k`'s run in `pairs` (its start is the previous slot's end).
#[derive(Clone, Debug, Default)]
pub(crate) struct ChunkPairs {
    pub ends: Vec<u32>,
    pub pairs: Vec<WallPair>,
}

impl ChunkPairs {
    /// Empties the lists, keeping their capacity.
    pub(crate) fn clear(&mut self) {
        self.ends.clear();
        self.pairs.clear();
    }

    /// Closes the current slot's run.
    #[inline]
    pub(crate) fn end_slot(&mut self) {
        self.ends.push(self.pairs.len() as u32);
    }
}

impl WallPairs {
    /// The chunk lists for `count` slots in chunks of `chunk`, to be filled
    /// one chunk per task (each is cleared by its filler).
    pub(crate) fn chunks_mut(&mut self, count: usize, chunk: usize) -> &mut [ChunkPairs] {
        self.chunk = chunk;
        self.lists
            .resize_with(count.div_ceil(chunk), ChunkPairs::default);
        &mut self.lists
    }

    /// The recorded wall neighbours of slot `i`.
    #[inline]
    pub(crate) fn of(&self, i: usize) -> &[WallPair] {
        let list = &self.lists[i / self.chunk];
        let k = i % self.chunk;
        let start = if k == 0 { 0 } else { list.ends[k - 1] as usize };
        &list.pairs[start..list.ends[k] as usize]
    }
}

/// How walls take part in density, pressure and viscosity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallModel {
    /// Layers of dummy particles filling the solid to the kernel depth, their
    /// pressure extrapolated from the fluid and their velocity mirrored for
    /// no-slip (Adami, Hu & Adams 2012). The default.
    Dummy,
    /// A single sheet of particles at dx/2 with calibrated Akinci (2012)
    /// volumes, the conservative force `−ρ0 ψ_b (p_i/ρ_i²) ∇W_ib` and a
    /// calibrated viscous term (the earlier model; see the module docs).
    Akinci,
}

/// The walls of a scene and the particles sampled on them.
#[derive(Clone, Debug)]
pub struct Boundaries {
    walls: Vec<Wall>,
    anchors: Vec<Anchor>,
    positions: Vec<Vec2>,
    velocities: Vec<Vec2>,
    /// Akinci volume ψ_b, or a dummy particle's volume (m², per metre of depth).
    volumes: Vec<f32>,
    /// No-slip factor of the wall each particle belongs to.
    no_slip: Vec<f32>,
    /// The region a particle serves: fluid at `x` interacts with wall
    /// particle `b` only if `(x − x_b)·n > c` for each of its three `(n, c)`.
    /// Two-sided open walls carry dummy layers on both sides, each serving the
    /// fluid on the other: the first test is the side of the particle's own edge, the
    /// others the sides of the neighbouring edges where the served fluid sits
    /// in a wedge (the layer is mitred outward there), so that fluid beyond
    /// the wedge (behind another part of the wall) does not count the layer.
    /// Closed and one-sided walls and the Akinci model: `(0, −1)` (always true).
    sides: Vec<[(Vec2, f32); 3]>,
    /// Wall acceleration at each particle (m/s²; prescribed motions only).
    accelerations: Vec<Vec2>,
    /// What the wall model keeps of its own.
    model: ModelData,
    grid: Grid,
    kernel: Kernel<Poly6, f32, 2>,
    contact_distance: f32,
}

/// The data of one wall model, beside the wall particles every model shares
/// (positions, velocities, volumes, sides): the passes of a model read it
/// through their [`crate::passes`] wall form, matched once per pass.
#[derive(Clone, Debug)]
pub(crate) enum ModelData {
    /// [`WallModel::Dummy`].
    Dummy(DummyData),
    /// [`WallModel::Akinci`].
    Akinci(AkinciData),
}

/// The dummy layers' own data: the state extrapolated from the fluid every
/// evaluation, and the volumes and edge lengths as laid out.
#[derive(Clone, Debug)]
pub(crate) struct DummyData {
    /// Pressure (Pa) of each dummy particle.
    pub(crate) pressures: Vec<f32>,
    /// Density (kg/m³), by the inverse equation of state of the pressure.
    pub(crate) densities: Vec<f32>,
    /// Ghost velocity (m/s) for the no-slip viscosity.
    pub(crate) ghost_velocities: Vec<Vec2>,
    /// A particle's volume and its edge's length as laid out: on a
    /// caller-driven (deforming) wall the particles spread or bunch with
    /// their edge, and their volumes scale with its length so the wall keeps
    /// standing for the same solid.
    laid_volumes: Vec<f32>,
    laid_lengths: Vec<f32>,
}

/// The Akinci sheet's own data: its two calibrations.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AkinciData {
    /// The calibration γ of the volumes `ψ_b = γ / Σ_k W_bk`.
    volume_scale: f32,
    /// The calibration of the wall term of the viscosity force.
    viscous_scale: f32,
}

impl AkinciData {
    /// The calibration of the wall term of the viscosity force
    /// ([`flat_wall_viscous_calibration`]).
    pub(crate) fn viscous_scale(&self) -> f32 {
        self.viscous_scale
    }
}

impl Boundaries {
    /// Samples `walls` at spacing ≤ `particle_spacing/2` and computes volumes.
    /// `grid_config` is the fluid grid's configuration (same bounds and periodicity).
    pub(crate) fn new(
        walls: Vec<Wall>,
        particle_spacing: f32,
        support_radius: f32,
        particle_mass: f32,
        rest_density: f32,
        grid_config: GridConfig,
        model: WallModel,
    ) -> Result<Self, SolverError> {
        for (k, wall) in walls.iter().enumerate() {
            wall.validate(k)?;
        }
        let spacing = 0.5 * particle_spacing;
        let mut anchors = Vec::new();
        let mut sizes = Vec::new();
        if model == WallModel::Dummy {
            let period = grid_config.max - grid_config.min;
            let spans_period = |wall: &Wall| {
                let (first, last) = (
                    wall.vertices()[0],
                    wall.vertices()[wall.vertices().len() - 1],
                );
                let d = (last - first).abs();
                let across = |periodic: bool, d: f32, p: f32, other: f32| {
                    periodic && (d - p).abs() <= 1e-6 * p && other <= 1e-6 * p
                };
                !wall.is_closed()
                    && wall.edge_count() == 1
                    && (across(grid_config.periodic.x, d.x, period.x, d.y)
                        || across(grid_config.periodic.y, d.y, period.y, d.x))
            };
            dummy_layers(
                &walls,
                particle_spacing,
                support_radius,
                spans_period,
                &mut anchors,
                &mut sizes,
            );
        }
        for (w, wall) in walls.iter().enumerate() {
            if model == WallModel::Dummy {
                break;
            }
            for e in 0..wall.edge_count() {
                let (a, b) = wall.edge(e);
                let count = (a.distance(b) / spacing).ceil().max(1.0) as usize;
                for k in 0..count {
                    anchors.push(Anchor {
                        wall: w as u32,
                        edge: e as u32,
                        along: k as f32 / count as f32,
                        offset: 0.0,
                    });
                }
            }
            if !wall.is_closed() {
                let last = wall.edge_count() - 1;
                anchors.push(Anchor {
                    wall: w as u32,
                    edge: last as u32,
                    along: 1.0,
                    offset: 0.0,
                });
            }
        }
        // On a periodic axis a wall that spans the whole period ends where it
        // starts: drop the particles at or beyond the upper end, which would
        // double the ones at the lower end.
        let (min, max, periodic) = (grid_config.min, grid_config.max, grid_config.periodic);
        if sizes.len() != anchors.len() {
            sizes = vec![0.0; anchors.len()];
        }
        let mut keep: Vec<bool> = anchors
            .par_iter()
            .map(|anchor| {
                let x = anchor_position(&walls[anchor.wall as usize], anchor);
                let wraps_x = periodic.x && (x.x >= max.x - 1e-6 * (max.x - min.x));
                let wraps_y = periodic.y && (x.y >= max.y - 1e-6 * (max.y - min.y));
                !(wraps_x || wraps_y || shadowed(&walls, anchor, x, particle_spacing))
            })
            .collect();
        drop_twins(&walls, &anchors, &mut keep, particle_spacing);
        let mut k = 0;
        anchors.retain(|_| {
            k += 1;
            keep[k - 1]
        });
        let mut k = 0;
        sizes.retain(|_| {
            k += 1;
            keep[k - 1]
        });
        let count = anchors.len();
        let no_slip = anchors
            .iter()
            .map(|a| walls[a.wall as usize].no_slip)
            .collect();
        // A dummy particle stands for the solid area size × dx at the fluid's
        // particle volume m/ρ0, so a full lattice of them continues the fluid's.
        let fluid_volume = particle_mass / rest_density;
        let volumes: Vec<f32> = sizes
            .iter()
            .map(|s| fluid_volume * s / particle_spacing)
            .collect();
        let model_data = match model {
            WallModel::Dummy => ModelData::Dummy(DummyData {
                pressures: vec![0.0; count],
                densities: vec![rest_density; count],
                ghost_velocities: vec![Vec2::ZERO; count],
                laid_volumes: volumes.clone(),
                laid_lengths: anchors
                    .iter()
                    .map(|a| {
                        let (p, q) = walls[a.wall as usize].edge(a.edge as usize);
                        p.distance(q)
                    })
                    .collect(),
            }),
            WallModel::Akinci => {
                let volume_scale = flat_wall_calibration(
                    particle_spacing,
                    support_radius,
                    particle_mass,
                    rest_density,
                );
                ModelData::Akinci(AkinciData {
                    volume_scale,
                    viscous_scale: flat_wall_viscous_calibration(
                        particle_spacing,
                        support_radius,
                        particle_mass,
                        rest_density,
                        volume_scale,
                    ),
                })
            }
        };
        let sides = anchors
            .iter()
            .map(|a| {
                let wall = &walls[a.wall as usize];
                if model == WallModel::Dummy && wall.side() == FluidSide::Both {
                    [
                        (Vec2::ZERO, a.offset.abs()),
                        (Vec2::ZERO, -1.0),
                        (Vec2::ZERO, -1.0),
                    ]
                } else {
                    [(Vec2::ZERO, -1.0); 3]
                }
            })
            .collect();
        let mut boundaries = Self {
            walls,
            anchors,
            positions: vec![Vec2::ZERO; count],
            velocities: vec![Vec2::ZERO; count],
            volumes,
            no_slip,
            sides,
            accelerations: vec![Vec2::ZERO; count],
            model: model_data,
            grid: Grid::new(GridConfig {
                out_of_bounds: OutOfBounds::Clamp,
                ..grid_config
            })?,
            kernel: Kernel::new(support_radius),
            contact_distance: 0.25 * particle_spacing,
        };
        boundaries.update(0.0)?;
        Ok(boundaries)
    }

    /// Recomputes wall-particle positions, velocities, the grid and volumes
    /// from the walls' current vertices.
    fn update(&mut self, t: f32) -> Result<(), SolverError> {
        let walls = &self.walls;
        self.anchors
            .par_iter()
            .zip(
                self.positions
                    .par_iter_mut()
                    .zip(self.velocities.par_iter_mut()),
            )
            .zip(
                self.sides
                    .par_iter_mut()
                    .zip(self.accelerations.par_iter_mut()),
            )
            .for_each(|((anchor, (x, v)), (side, acceleration))| {
                let wall = &walls[anchor.wall as usize];
                let e = anchor.edge as usize;
                *x = anchor_position(wall, anchor);
                *v = wall.velocity_at(e, anchor.along.clamp(0.0, 1.0));
                *acceleration = wall.acceleration_at(e, anchor.along.clamp(0.0, 1.0), t);
                if side[0].1 >= 0.0 {
                    // Serves the side opposite its offset.
                    let sign = -anchor.offset.signum();
                    side[0].0 = sign * wall.edge_normal(e);
                    let edges = wall.edge_count();
                    let ends = [
                        (e > 0).then(|| (e - 1, wall.edge(e).0)),
                        (e + 1 < edges).then(|| (e + 1, wall.edge(e).1)),
                    ];
                    for (k, end) in ends.into_iter().enumerate() {
                        side[k + 1] = (Vec2::ZERO, -1.0);
                        if let Some((other, vertex)) = end {
                            let before = e.min(other);
                            if mitre_extension(wall, before, anchor.offset) > 0.0 {
                                let normal = sign * wall.edge_normal(other);
                                side[k + 1] = (normal, (vertex - *x).dot(normal));
                            }
                        }
                    }
                }
            });
        self.grid.rebuild(&self.positions)?;
        match &self.model {
            ModelData::Dummy(dummy) => {
                let (anchors, laid, lengths) =
                    (&self.anchors, &dummy.laid_volumes, &dummy.laid_lengths);
                self.volumes
                    .par_iter_mut()
                    .enumerate()
                    .for_each(|(b, volume)| {
                        let anchor = anchors[b];
                        let wall = &walls[anchor.wall as usize];
                        if wall.motion == WallMotion::Kinematic && lengths[b] > 0.0 {
                            let (p, q) = wall.edge(anchor.edge as usize);
                            *volume = laid[b] * p.distance(q) / lengths[b];
                        }
                    });
            }
            ModelData::Akinci(akinci) => {
                let (grid, positions, kernel, scale) = (
                    &self.grid,
                    &self.positions,
                    &self.kernel,
                    akinci.volume_scale,
                );
                let h = kernel.support_radius();
                self.volumes
                    .par_iter_mut()
                    .enumerate()
                    .for_each(|(b, volume)| {
                        let mut sum = 0.0;
                        grid.for_each_neighbor(positions, b, h, |_, _, r| sum += kernel.value(r));
                        *volume = scale / sum;
                    });
            }
        }
        Ok(())
    }

    /// Moves every non-static wall to time `t` (its state after a step of
    /// `dt`) and refreshes the wall particles if anything moved.
    pub(crate) fn advance(&mut self, t: f32, dt: f32) -> Result<(), SolverError> {
        let mut moved = false;
        for wall in &mut self.walls {
            moved |= wall.advance(t, dt);
        }
        if moved { self.update(t) } else { Ok(()) }
    }

    /// Sets a caller-driven wall's vertex positions and velocities.
    pub(crate) fn set_wall_state(
        &mut self,
        wall: usize,
        positions: &[Vec2],
        velocities: &[Vec2],
        time: f64,
    ) -> Result<(), SolverError> {
        let count = self.walls.len();
        let target = self.walls.get_mut(wall).ok_or_else(|| {
            SolverError::InvalidScene(format!(
                "wall index {wall} out of range (the scene has {count} walls)"
            ))
        })?;
        target.set_state(positions, velocities, time)?;
        self.update(time as f32)
    }

    /// Restores every wall's moving state (a checkpoint) and the wall
    /// particles at time `t`. The caller has checked the shapes.
    pub(crate) fn restore_walls(
        &mut self,
        states: &[crate::WallSnapshot],
        t: f64,
    ) -> Result<(), SolverError> {
        for (wall, state) in self.walls.iter_mut().zip(states) {
            wall.restore_moving_state(
                &state.vertices,
                &state.velocities,
                &state.accelerations,
                state.state_time,
            );
        }
        self.update(t as f32)
    }

    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// Number of wall particles.
    pub fn particle_count(&self) -> usize {
        self.positions.len()
    }

    /// The index (in [`Boundaries::walls`]) of the wall that wall particle
    /// `b` belongs to.
    pub fn particle_wall(&self, b: usize) -> usize {
        self.anchors[b].wall as usize
    }

    /// Wall-particle positions (m).
    pub fn positions(&self) -> &[Vec2] {
        &self.positions
    }

    /// Wall-particle velocities (m/s).
    pub fn velocities(&self) -> &[Vec2] {
        &self.velocities
    }

    /// Wall-particle volumes (m² per metre of depth): Akinci's ψ_b, or a dummy
    /// particle's share of the solid (the fluid's m/ρ0 times its spacing/dx).
    pub fn volumes(&self) -> &[f32] {
        &self.volumes
    }

    /// The calibration factor γ of the Akinci wall volumes (see the module
    /// docs); 1 for dummy walls.
    pub fn volume_scale(&self) -> f32 {
        match &self.model {
            ModelData::Akinci(a) => a.volume_scale,
            ModelData::Dummy(_) => 1.0,
        }
    }

    /// The calibration factor of the Akinci wall term of the viscosity force
    /// (see [`flat_wall_viscous_calibration`]); 1 for dummy walls.
    pub fn viscous_scale(&self) -> f32 {
        match &self.model {
            ModelData::Akinci(a) => a.viscous_scale,
            ModelData::Dummy(_) => 1.0,
        }
    }

    /// The contact distance r_c (m) the collision keeps particles at.
    pub fn contact_distance(&self) -> f32 {
        self.contact_distance
    }

    /// Calls `f(b, r_ib, |r_ib|, ψ_b, v_b, no_slip_b)` for every wall particle within the
    /// support radius of `point`.
    #[inline]
    pub(crate) fn for_each_near<F: FnMut(usize, Vec2, f32, f32, Vec2, f32)>(
        &self,
        point: Vec2,
        mut f: F,
    ) {
        let h = self.kernel.support_radius();
        self.grid
            .for_each_neighbor_of_point(&self.positions, point, h, |b, r, d| {
                let [a, b1, c] = self.sides[b];
                if r.dot(a.0) > a.1 && r.dot(b1.0) > b1.1 && r.dot(c.0) > c.1 {
                    f(
                        b,
                        r,
                        d,
                        self.volumes[b],
                        self.velocities[b],
                        self.no_slip[b],
                    );
                }
            });
    }

    /// [`Boundaries::for_each_near`] over pairs it recorded before (the same
    /// arguments in the same order, without searching the grid).
    #[inline]
    pub(crate) fn for_each_recorded<F: FnMut(usize, Vec2, f32, f32, Vec2, f32)>(
        &self,
        pairs: &[WallPair],
        mut f: F,
    ) {
        for pair in pairs {
            let b = pair.b as usize;
            f(
                b,
                pair.r,
                pair.d,
                self.volumes[b],
                self.velocities[b],
                self.no_slip[b],
            );
        }
    }

    /// `false` if no wall particle lies in the 3 × 3 cells around cell
    /// `(cx, cy)` of the fluid grid (the wall grid has the same cells). A
    /// wall particle within h of a fluid particle lies there, unless rounding
    /// puts a pair at distance just under h two cells apart, where the kernel
    /// weight is ~0; the collision layer only acts far closer to a wall.
    #[inline]
    pub(crate) fn block_may_be_near(&self, cx: u32, cy: u32) -> bool {
        self.grid.block_occupied(cx, cy)
    }

    /// The region each wall particle serves: fluid at `x` interacts with
    /// particle `b` only if `(x − x_b)·n > c` for each of its three `(n, c)`
    /// (always true except on two-sided open walls).
    pub fn sides(&self) -> &[[(Vec2, f32); 3]] {
        &self.sides
    }

    /// The no-slip factor of each wall particle's wall.
    pub fn no_slip(&self) -> &[f32] {
        &self.no_slip
    }

    /// Wall acceleration at each particle (m/s²; prescribed motions).
    pub fn accelerations(&self) -> &[Vec2] {
        &self.accelerations
    }

    /// The wall and edge each particle was laid on, `(wall, edge)`.
    pub fn particle_edge(&self, b: usize) -> (usize, usize) {
        let a = self.anchors[b];
        (a.wall as usize, a.edge as usize)
    }

    /// The dummy particles' pressures (Pa), densities (kg/m³) and no-slip
    /// ghost velocities (m/s), as extrapolated for the last step; `None`
    /// for the Akinci sheet, which has no state of its own.
    pub fn dummy_state(&self) -> Option<(&[f32], &[f32], &[Vec2])> {
        self.dummy()
            .map(|d| (&d.pressures[..], &d.densities[..], &d.ghost_velocities[..]))
    }

    /// The wall model.
    pub fn model(&self) -> WallModel {
        match &self.model {
            ModelData::Dummy(_) => WallModel::Dummy,
            ModelData::Akinci(_) => WallModel::Akinci,
        }
    }

    /// The dummy layers' data, if the walls are dummy layers.
    pub(crate) fn dummy(&self) -> Option<&DummyData> {
        match &self.model {
            ModelData::Dummy(d) => Some(d),
            ModelData::Akinci(_) => None,
        }
    }

    /// [`Self::dummy`], to overwrite.
    pub(crate) fn dummy_mut(&mut self) -> Option<&mut DummyData> {
        match &mut self.model {
            ModelData::Dummy(d) => Some(d),
            ModelData::Akinci(_) => None,
        }
    }

    /// The Akinci sheet's data, if the walls are one.
    pub(crate) fn akinci(&self) -> Option<&AkinciData> {
        match &self.model {
            ModelData::Akinci(a) => Some(a),
            ModelData::Dummy(_) => None,
        }
    }

    /// Fills the dummy particles' pressure, density and ghost velocity from
    /// the fluid (Adami, Hu & Adams 2012):
    /// `p_w = (Σ_f p_f W_wf + (g − a_w)·Σ_f φ_f ρ_f r_wf W_wf) / Σ_f W_wf`
    /// (φ_f ∈ [0, 1] below),
    /// `ρ_w` by the inverse equation of state, and for no-slip
    /// `u_w = v_w + s (v_w − ũ)` with `ũ = Σ_f v_f W_wf / Σ_f W_wf` and `s`
    /// the wall's no-slip factor. The sums run over the fluid particles
    /// within h of the wall particle on the side it serves
    /// ([`extrapolation_sums`], SIMD lanes over the fluid grid's cell spans).
    /// `p`'s gravity plus `body_force` is the body force; `p`'s clamp and
    /// equation of state set the pressure's floor and the density.
    pub(crate) fn extrapolate(
        &mut self,
        fluid: &FluidInputs<'_>,
        p: &crate::params::FluidParameters,
        body_force: Vec2,
    ) {
        let ModelData::Dummy(dummy) = &mut self.model else {
            return;
        };
        let (body, clamp, rest_density) = (
            p.gravity + body_force,
            p.clamp_negative_pressure,
            p.rest_density,
        );
        let (positions, velocities, accelerations, sides, no_slip) = (
            &self.positions,
            &self.velocities,
            &self.accelerations,
            &self.sides,
            &self.no_slip,
        );
        let h = self.kernel.support_radius();
        dummy
            .pressures
            .par_iter_mut()
            .zip(dummy.densities.par_iter_mut())
            .zip(dummy.ghost_velocities.par_iter_mut())
            .enumerate()
            .for_each(|(b, ((pressure, density), ghost))| {
                let load = body - accelerations[b];
                // A fluid particle carries the head ρ (g − a_w)·r to the wall
                // only in so far as it is pressed into the liquid: by the
                // weight p_f/(ρ_f |g − a_w| h) ∈ [0, 1]. A lone drop or spray
                // particle (p = 0) then meets a wall at its own pressure, and
                // bounces by the restitution law alone.
                let sums = extrapolation_sums(
                    fluid,
                    &ExtrapolationPoint {
                        position: positions[b],
                        sides: sides[b],
                        load,
                        head_scale: 1.0 / (load.length() * h).max(f32::MIN_POSITIVE),
                    },
                );
                let vb = velocities[b];
                if sums.weight > 0.0 {
                    let inv = 1.0 / sums.weight;
                    let mut p_w = sums.pressure * inv;
                    if clamp {
                        p_w = p_w.max(0.0);
                    }
                    *pressure = p_w;
                    *density = p.density_from_pressure(p_w);
                    *ghost = vb + no_slip[b] * (vb - sums.velocity * inv);
                } else {
                    *pressure = 0.0;
                    *density = rest_density;
                    *ghost = vb;
                }
            });
    }

    /// Applies the collision law to one fluid particle: `x` is its new
    /// position, `v` its velocity, `previous` its position before the step,
    /// `resting_speed` the speed its forces add in one step (|a| dt).
    /// Returns whether it touched a wall.
    ///
    /// An approach slower than twice `resting_speed` is a resting contact,
    /// not an impact: the normal relative velocity becomes zero instead of
    /// `−e v_n`, so a particle pressed against a wall by gravity or its
    /// neighbours does not jitter at `e |a| dt` forever.
    pub(crate) fn collide(
        &self,
        x: &mut Vec2,
        v: &mut Vec2,
        previous: Vec2,
        resting_speed: f32,
    ) -> bool {
        if self.positions.is_empty() {
            return false;
        }
        // The edges near the particle, found through their wall particles
        // (spacing dx/2 < h, so any wall point within h − dx/4 has one within h).
        let mut candidates = [(0u32, 0u32); 48];
        let mut count = 0;
        let h = self.kernel.support_radius();
        self.grid
            .for_each_neighbor_of_point(&self.positions, *x, h, |b, _, _| {
                let anchor = self.anchors[b];
                let key = (anchor.wall, anchor.edge);
                // Hits come in wall-grid order, neighbours along an edge
                // mostly together: the last key first, then the rest.
                if count > 0 && candidates[count - 1] == key {
                    return;
                }
                if count < candidates.len() && !candidates[..count].contains(&key) {
                    candidates[count] = key;
                    count += 1;
                }
            });
        if count == 0 {
            return false;
        }
        let candidates = &mut candidates[..count];
        candidates.sort_unstable();
        let mut touched = false;
        // Two passes settle a particle caught in a corner between two walls.
        for _ in 0..2 {
            let mut start = 0;
            while start < candidates.len() {
                let wall_index = candidates[start].0;
                let end = start
                    + candidates[start..]
                        .iter()
                        .take_while(|c| c.0 == wall_index)
                        .count();
                let wall = &self.walls[wall_index as usize];
                let edges = candidates[start..end].iter().map(|c| c.1 as usize);
                if let Some(d) = wall.local_distance(*x, previous, edges)
                    && d.distance < self.contact_distance
                {
                    touched = true;
                    *x = d.closest + d.normal * self.contact_distance;
                    let wall_velocity = wall.velocity_at(d.edge, d.along);
                    let relative = *v - wall_velocity;
                    let normal_speed = relative.dot(d.normal);
                    if normal_speed < 0.0 {
                        let tangential = relative - normal_speed * d.normal;
                        let restitution = if -normal_speed > 2.0 * resting_speed {
                            wall.restitution
                        } else {
                            0.0
                        };
                        let reflected = -restitution * normal_speed * d.normal
                            + (1.0 - wall.friction) * tangential;
                        *v = wall_velocity + reflected;
                    }
                }
                start = end;
            }
        }
        touched
    }
}

/// A wall particle's position from its anchor on the wall's current vertices.
#[inline]
fn anchor_position(wall: &Wall, anchor: &Anchor) -> Vec2 {
    let e = anchor.edge as usize;
    let (a, b) = wall.edge(e);
    let x = a + anchor.along * (b - a);
    if anchor.offset == 0.0 {
        x
    } else {
        x + anchor.offset * wall.edge_normal(e)
    }
}

/// Mitre extension (m) of the offset line of edge `e` past its end vertex,
/// towards edge `e + 1`, for an offset `o` along the edge normals: positive
/// where the offset lines diverge (the outer side of the turn), negative
/// where they cross; 0 at the end of an open wall or with no turn.
fn mitre_extension(wall: &Wall, e: usize, o: f32) -> f32 {
    let edges = wall.edge_count();
    if !wall.is_closed() && e + 1 >= edges {
        return 0.0;
    }
    let next = (e + 1) % wall.vertices().len();
    let (a, b) = wall.edge(e);
    let (_, c) = wall.edge(next);
    let (t, u) = ((b - a).normalize(), (c - b).normalize());
    let cross = t.perp_dot(u);
    if cross.abs() < 1e-4 {
        return 0.0;
    }
    let (n, m) = (wall.edge_normal(e), wall.edge_normal(next));
    let s = o * (m - n).perp_dot(u) / cross;
    s.clamp(-0.5 * a.distance(b), 2.0 * o.abs())
}

/// Whether the dummy particle of `anchor` at `x` stands for solid that
/// another one-sided edge's layers already stand for: `x` lies on that edge's
/// solid side and clearly nearer to it than to its own edge (a quarter
/// spacing). Where two walls' solids overlap within the kernel depth (a
/// septum thinner than 2h between two channels) each point of the solid is
/// then counted once, as the nearest wall's. Mitred corner particles are
/// equidistant from their two edges and stay. Two-sided walls have their own
/// side tests and take no part.
fn shadowed(walls: &[Wall], anchor: &Anchor, x: Vec2, dx: f32) -> bool {
    if anchor.offset == 0.0 || walls[anchor.wall as usize].side() == FluidSide::Both {
        return false;
    }
    let depth = anchor.offset.abs();
    walls.iter().enumerate().any(|(w, wall)| {
        wall.side() != FluidSide::Both
            && (0..wall.edge_count()).any(|e| {
                if w == anchor.wall as usize && e == anchor.edge as usize {
                    return false;
                }
                let (closest, _) = wall.closest_on_edge(e, x);
                let d = closest.distance(x);
                d < depth - 0.25 * dx && (x - closest).dot(wall.edge_normal(e)) < 0.0
            })
    })
}

/// Where the layers of two faces of one solid meet inside it (a septum
/// whose thickness is not a whole number of spacings), the two faces' layers
/// nearest the middle both survive [`shadowed`] (neither is clearly nearer
/// the other face) and may stand less than dx/2 apart: the same solid twice
/// (measured: the heart's 4 mm septum at dx = 1.4 mm put the first fluid
/// column of the aortic stub at 1.032 ρ0). Of two kept dummy particles of
/// different, non-adjacent, facing edges (normals more than 120° apart) of
/// static one-sided or closed walls that stand less than dx/2 apart, each
/// on the other's edge's solid side, the later one (in laying order) is
/// dropped. Decided once, at construction.
fn drop_twins(walls: &[Wall], anchors: &[Anchor], keep: &mut [bool], dx: f32) {
    use std::collections::HashMap;
    let reach = 0.5 * dx;
    // Static walls only: walls that move keep their layers whole (two that
    // touch at construction may part later).
    let candidate = |a: &Anchor| {
        let wall = &walls[a.wall as usize];
        a.offset != 0.0 && wall.side() != FluidSide::Both && wall.motion == WallMotion::Static
    };
    let positions: Vec<Vec2> = anchors
        .iter()
        .map(|a| anchor_position(&walls[a.wall as usize], a))
        .collect();
    let cell = |x: Vec2| ((x.x / reach).floor() as i64, (x.y / reach).floor() as i64);
    let mut cells: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, a) in anchors.iter().enumerate() {
        if keep[i] && candidate(a) {
            cells.entry(cell(positions[i])).or_default().push(i);
        }
    }
    // Adjacent edges of one wall meet in a mitre, which spaces them already.
    let related = |a: &Anchor, b: &Anchor| {
        if a.wall != b.wall {
            return false;
        }
        let wall = &walls[a.wall as usize];
        let (e, f, n) = (a.edge as usize, b.edge as usize, wall.edge_count());
        e == f || e.abs_diff(f) == 1 || (wall.is_closed() && ((e + 1) % n == f || (f + 1) % n == e))
    };
    // On the solid side of `b`'s edge: the side its layers were laid on.
    let solid_of = |b: &Anchor, x: Vec2| {
        let wall = &walls[b.wall as usize];
        let (closest, _) = wall.closest_on_edge(b.edge as usize, x);
        (x - closest).dot(wall.edge_normal(b.edge as usize)) * b.offset.signum() > 0.0
    };
    // Opposite faces of one solid: their fluid-side normals point apart (at
    // a rounded convex lip the layers of its arc's edges converge too, but
    // they stand for solid that is there: dropping them there let the jet
    // squeeze into the lip, 6.7 % at dx = 1.4 mm).
    let normal = |a: &Anchor| walls[a.wall as usize].edge_normal(a.edge as usize);
    for i in 0..anchors.len() {
        if !(keep[i] && candidate(&anchors[i])) {
            continue;
        }
        let (x, (cx, cy)) = (positions[i], cell(positions[i]));
        let mut twin = false;
        'search: for gx in cx - 1..=cx + 1 {
            for gy in cy - 1..=cy + 1 {
                for &j in cells.get(&(gx, gy)).map_or(&[][..], Vec::as_slice) {
                    if j < i
                        && keep[j]
                        && !related(&anchors[i], &anchors[j])
                        && positions[j].distance(x) < reach
                        && normal(&anchors[i]).dot(normal(&anchors[j])) < -0.5
                        && solid_of(&anchors[j], x)
                        && solid_of(&anchors[i], positions[j])
                    {
                        twin = true;
                        break 'search;
                    }
                }
            }
        }
        if twin {
            keep[i] = false;
        }
    }
}

/// About how many wall particles walls `wall_length` long (m) get at
/// spacing `particle_spacing` and h/dx = `support_ratio`, before they are laid
/// (an upper estimate, for refusing scenes too large to build).
pub fn estimated_wall_particles(
    wall_length: f64,
    particle_spacing: f64,
    support_ratio: f32,
) -> f64 {
    // The sheet at dx/2 plus the dummy layers at dx, on both sides at most.
    let layers = dummy_layer_count(support_ratio) as f64;
    wall_length / particle_spacing * (2.0 + 2.0 * layers)
}

/// The number of dummy layers behind a wall for support ratio h/dx:
/// `ceil(h/dx)` (a ratio a hair over a whole number counts as that number).
/// The deepest layer lies `(layers − ½) dx` behind the wall.
pub fn dummy_layer_count(support_ratio: f32) -> usize {
    (support_ratio - 1e-3).ceil().max(1.0) as usize
}

/// Lays the dummy layers of every wall: `ceil(h/dx)` lines at depths
/// `(k + ½) dx` on the solid side (both sides of an open wall), each the
/// edge offset by that depth and extended or trimmed to meet its neighbours'
/// offsets (a mitre), sampled at spacing ≈ dx. A box corner is then filled
/// by a square lattice continuing the fluid's. Pushes the anchors and each
/// particle's size along its line (m) into `sizes`.
fn dummy_layers(
    walls: &[Wall],
    dx: f32,
    h: f32,
    // Whether a wall is one straight segment across a whole periodic axis.
    spans_period: impl Fn(&Wall) -> bool,
    anchors: &mut Vec<Anchor>,
    sizes: &mut Vec<f32>,
) {
    let layers = dummy_layer_count(h / dx);
    for (w, wall) in walls.iter().enumerate() {
        // A straight wall across a whole period has no ends: its samples sit
        // at the centres of their intervals, as a fill puts the fluid at cell
        // centres, so each layer continues the fluid's lattice (at the ends,
        // staggered by dx/2, the first row would sit 0.1 % above ρ0 for
        // Wendland C2 at h/dx = 2).
        let phase = if spans_period(wall) { 0.5 } else { 0.0 };
        let edges = wall.edge_count();
        let closed = wall.is_closed();
        let signs: &[f32] = if wall.side() == FluidSide::Both {
            &[-1.0, 1.0]
        } else {
            &[-1.0]
        };
        let extension = |e: usize, o: f32| mitre_extension(wall, e, o);
        for &sign in signs {
            for k in 0..layers {
                let offset = sign * (k as f32 + 0.5) * dx;
                for e in 0..edges {
                    let (a, b) = wall.edge(e);
                    let length = a.distance(b);
                    let start = if closed || e > 0 {
                        extension((e + edges - 1) % edges, offset)
                    } else {
                        0.0
                    };
                    let end = extension(e, offset);
                    let line = length + start + end;
                    if line <= 1e-6 * dx {
                        continue;
                    }
                    let count = (line / dx).round().max(1.0) as usize;
                    let size = line / count as f32;
                    let last = if !closed && e + 1 == edges && phase == 0.0 {
                        count
                    } else {
                        count - 1
                    };
                    for i in 0..=last {
                        let along = (-start + size * (i as f32 + phase)) / length;
                        anchors.push(Anchor {
                            wall: w as u32,
                            edge: e as u32,
                            along,
                            offset,
                        });
                        sizes.push(size);
                    }
                }
            }
        }
    }
}

/// The reference configuration of the flat-wall calibrations: a square fluid
/// lattice of spacing dx whose first row passes through the origin, and a
/// straight wall dx/2 below it sampled at dx/2 (as [`Boundaries`] samples walls).
struct FlatWall {
    dx: f64,
    reach: i64,
    poly6: Kernel<Poly6, f64, 2>,
}

impl FlatWall {
    fn new(particle_spacing: f32, support_radius: f32) -> Self {
        let (dx, h) = (f64::from(particle_spacing), f64::from(support_radius));
        Self {
            dx,
            reach: (h / dx).ceil() as i64 + 1,
            poly6: Kernel::new(h),
        }
    }

    /// `Σ f(x, y, r)` over lattice points `(i dx, k dx)` for every column `i`
    /// in reach and the rows `k` given (k ≥ 0 above the wall, k < 0 beyond it).
    fn lattice(
        &self,
        rows: std::ops::RangeInclusive<i64>,
        f: impl Fn(f64, f64, f64) -> f64,
    ) -> f64 {
        let mut sum = 0.0;
        for i in -self.reach..=self.reach {
            for k in rows.clone() {
                let (x, y) = (i as f64 * self.dx, k as f64 * self.dx);
                sum += f(x, y, (x * x + y * y).sqrt());
            }
        }
        sum
    }

    /// `Σ_b f(r_b) / Σ_b' W_bb'` over the wall samples, `r_b` their distance
    /// from the origin: the wall sum with Akinci volumes (γ = 1).
    fn sheet(&self, f: impl Fn(f64) -> f64) -> f64 {
        let spacing = 0.5 * self.dx;
        let reach = 2 * self.reach + 1;
        let self_sum: f64 = (-reach..=reach)
            .map(|k| self.poly6.value((k as f64 * spacing).abs()))
            .sum();
        let offset = 0.5 * self.dx;
        let sum: f64 = (-reach..=reach)
            .map(|k| {
                let x = k as f64 * spacing;
                f((x * x + offset * offset).sqrt())
            })
            .sum();
        sum / self_sum
    }
}

/// The factor γ that makes the first row of a fluid lattice next to a flat
/// wall sit exactly at rest density: `ρ = m Σ_fluid W + ρ0 γ Σ_b W_ib/Σ_b' W_bb' = ρ0`,
/// computed in f64 for a lattice of spacing `dx` whose first row is dx/2
/// from a straight wall sampled at dx/2.
pub fn flat_wall_calibration(
    particle_spacing: f32,
    support_radius: f32,
    particle_mass: f32,
    rest_density: f32,
) -> f32 {
    let wall = FlatWall::new(particle_spacing, support_radius);
    let fluid = wall.lattice(0..=wall.reach, |_, _, r| wall.poly6.value(r));
    let sheet = wall.sheet(|r| wall.poly6.value(r));
    let rho0 = f64::from(rest_density);
    ((rho0 - f64::from(particle_mass) * fluid) / (rho0 * sheet)) as f32
}

/// The factor that makes a flat no-slip wall give a linear shear flow no
/// spurious viscous force: for `u = γ̇ (y − y_wall)` the wall sheet's term
/// `Σ_b ψ_b (u_b − u_i) ∇²W_ib` on the first fluid row, times this factor,
/// equals the term `Σ_j V_j (u_j − u_i) ∇²W_ij` of the missing rows beyond the
/// wall (whose velocity continues the linear profile). 2.8 at h/dx = 2:
/// a single sheet of small Akinci volumes is a weak no-slip wall without it.
pub fn flat_wall_viscous_calibration(
    particle_spacing: f32,
    support_radius: f32,
    particle_mass: f32,
    rest_density: f32,
    volume_scale: f32,
) -> f32 {
    let wall = FlatWall::new(particle_spacing, support_radius);
    let laplacian = Kernel::<sph_kernels::Viscosity, f64, 2>::new(f64::from(support_radius));
    let volume = f64::from(particle_mass) / f64::from(rest_density);
    // Missing rows at y = −k dx carry u − u_i = γ̇ y; the wall samples carry −γ̇ dx/2.
    let missing = wall.lattice(-wall.reach..=-1, |_, y, r| {
        volume * laplacian.laplacian(r) * y
    });
    let half = 0.5 * wall.dx;
    let sheet = f64::from(volume_scale) * wall.sheet(|r| laplacian.laplacian(r) * -half);
    (missing / sheet) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Domain, FluidParameters, Periodic, Scene, Solver};

    /// A box of liquid 0.6 × 0.4 m at dx = 0.02 with extra walls.
    fn tank(walls: Vec<Wall>) -> Solver {
        let fluid = FluidParameters::water(0.02);
        let domain = Domain {
            min: Vec2::splat(-0.1),
            max: Vec2::new(0.7, 0.5),
            periodic: Periodic::default(),
        };
        let mut scene = Scene::empty("test", fluid, domain);
        scene.walls.push(Wall::rectangle(
            Vec2::ZERO,
            Vec2::new(0.6, 0.4),
            FluidSide::Inside,
        ));
        scene.walls.extend(walls);
        scene.fill_rectangle(Vec2::new(0.0, 0.0), Vec2::new(0.2, 0.2), Vec2::ZERO);
        Solver::new(scene).expect("valid scene")
    }

    #[test]
    fn a_septum_thinner_than_two_layers_is_counted_once() {
        // A plate 2 dx thick standing in the tank: each face's two layers
        // would reach through to the other face; the deeper ones are dropped.
        let dx = 0.02;
        let plate = Wall::polygon(
            vec![
                Vec2::new(0.4, 0.0),
                Vec2::new(0.4 + 2.0 * dx, 0.0),
                Vec2::new(0.4 + 2.0 * dx, 0.3),
                Vec2::new(0.4, 0.3),
            ],
            FluidSide::Outside,
        );
        let solver = tank(vec![plate]);
        let b = solver.boundaries();
        let plate_particles: Vec<Vec2> = b
            .positions()
            .iter()
            .zip(&b.anchors)
            .filter(|(_, a)| a.wall == 1)
            .map(|(x, _)| *x)
            .collect();
        for (i, x) in plate_particles.iter().enumerate() {
            for y in &plate_particles[i + 1..] {
                assert!(x.distance(*y) > 0.5 * dx, "{x} and {y} double the solid");
            }
        }
        // Inside the plate: one column at each face's first depth.
        let inside = plate_particles
            .iter()
            .filter(|x| x.x > 0.4 && x.x < 0.4 + 2.0 * dx && x.y > dx && x.y < 0.3 - dx)
            .count();
        let rows = ((0.3 - 2.0 * dx) / dx) as usize;
        assert!(
            inside.abs_diff(2 * rows) <= 4,
            "{inside} particles for {rows} rows"
        );
    }

    #[test]
    fn a_septum_of_any_thickness_is_laid_once() {
        // Two channels of a one-sided wall (the heart's valve plane with its
        // two stubs), split by a septum 2.86 dx thick: each face's layers
        // reach past the middle, and the two faces' layers nearest it stood
        // 0.14 dx apart before the twins were dropped (2 dx: exactly on top of
        // each other, which the shadow rule already handled).
        let dx = 0.02;
        for thickness in [2.0 * dx, 2.86 * dx, 3.3 * dx] {
            let (left, right) = (0.3 - 0.5 * thickness, 0.3 + 0.5 * thickness);
            let plane = Wall::one_sided(
                vec![
                    Vec2::new(0.02, 0.2),
                    Vec2::new(0.1, 0.2),
                    Vec2::new(0.1, 0.38),
                    Vec2::new(left, 0.38),
                    Vec2::new(left, 0.2),
                    Vec2::new(right, 0.2),
                    Vec2::new(right, 0.38),
                    Vec2::new(0.5, 0.38),
                    Vec2::new(0.5, 0.2),
                    Vec2::new(0.58, 0.2),
                ],
                FluidSide::Right,
            );
            let solver = tank(vec![plane]);
            let b = solver.boundaries();
            let septum: Vec<Vec2> = b
                .positions()
                .iter()
                .zip(&b.anchors)
                .filter(|(x, a)| a.wall == 1 && x.x > left && x.x < right && x.y > 0.25)
                .map(|(x, _)| *x)
                .collect();
            assert!(!septum.is_empty());
            for (i, x) in septum.iter().enumerate() {
                for y in &septum[i + 1..] {
                    assert!(
                        x.distance(*y) >= 0.5 * dx,
                        "thickness {thickness}: {x} and {y} double the solid"
                    );
                }
            }
            // Columns across the septum: as many as whole spacings fit, ±1.
            let row: Vec<f32> = septum
                .iter()
                .filter(|x| (x.y - septum[0].y).abs() < 0.25 * dx)
                .map(|x| x.x)
                .collect();
            let fit = (thickness / dx).round() as usize;
            assert!(
                row.len().abs_diff(fit) <= 1,
                "thickness {thickness}: {} columns {row:?}",
                row.len()
            );
        }
    }

    #[test]
    fn a_deforming_wall_keeps_its_volume_per_length() {
        let a = Vec2::new(0.1, 0.3);
        let mut solver = tank(vec![
            Wall::one_sided(vec![a, Vec2::new(0.3, 0.3)], FluidSide::Right)
                .with_motion(WallMotion::Kinematic),
        ]);
        let total = |s: &Solver| -> f32 {
            let b = s.boundaries();
            b.volumes()
                .iter()
                .zip(&b.anchors)
                .filter(|(_, x)| x.wall == 1)
                .map(|(v, _)| *v)
                .sum()
        };
        let before = total(&solver);
        solver
            .set_wall_state(1, &[a, Vec2::new(0.5, 0.3)], &[Vec2::ZERO; 2])
            .expect("same vertex count");
        let after = total(&solver);
        assert!((after / before - 2.0).abs() < 1e-4, "{before} → {after}");
    }

    /// A channel wall across the whole period continues the fluid's lattice:
    /// the first row next to it sits at ρ0, as every other row (sampled at the
    /// vertices, staggered by dx/2 against the fluid's columns, the row sat
    /// 0.095 % above ρ0 and DFSPH's density solve pushed on it every step).
    #[test]
    fn a_wall_across_a_period_continues_the_fluid_lattice() {
        let scene = crate::scene::couette(5e-5);
        let rho0 = scene.fluid.rest_density;
        let mut solver = Solver::new(scene).expect("valid scene");
        solver.evaluate().expect("finite densities");
        let worst = solver
            .particles()
            .densities()
            .iter()
            .map(|rho| (rho / rho0 - 1.0).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "largest |ρ/ρ0 − 1| = {worst}");
    }

    /// Both calibrations against an independent computation of the same sums
    /// (a short Python script, h/dx = 2 and 2.5, dx = 1, ρ0 = 1): γ = 0.264216
    /// and 0.307418, viscous factor 2.82175 and 3.44683.
    #[test]
    fn flat_wall_calibrations_match_an_independent_computation() {
        for (ratio, gamma, viscous) in [(2.0f32, 0.264_216, 2.821_75), (2.5, 0.307_418, 3.446_83)] {
            let fluid = crate::FluidParameters {
                rest_density: 1.0,
                support_ratio: ratio,
                density_kernel: crate::DensityKernel::Poly6,
                ..crate::FluidParameters::water(1.0)
            };
            let mass = fluid.particle_mass();
            let g = flat_wall_calibration(1.0, ratio, mass, 1.0);
            let v = flat_wall_viscous_calibration(1.0, ratio, mass, 1.0, g);
            assert!((g - gamma).abs() < 1e-5, "h/dx = {ratio}: γ = {g}");
            assert!(
                (v - viscous).abs() < 1e-4,
                "h/dx = {ratio}: viscous factor {v}"
            );
        }
    }
}
