//! [`GpuSolver`]: the WCSPH step on a wgpu device. The particles live in
//! device buffers across steps; a step is one submission of the passes of
//! [`crate::passes`], and only its 48-byte report comes back (the particles
//! only when asked: frames, checkpoints, a failed check).

use std::cell::OnceCell;

use glam::Vec2;
use sph_solver::boundary::WallMotion;
use sph_solver::{
    Counters, FluidParameters, Particles, ParticlesView, Scene, Simulation, Solver, SolverError,
    SolverSnapshot, StepStats, TimeStepLimit, WallModel, WallOutline,
};
use wgpu::util::DeviceExt;

use crate::GpuError;
use crate::context::GpuContext;
use crate::layout::{self, ACCELERATION_BYTES, Params, StepRecord};
use crate::passes::{self, Pass};

/// Buffer bindings, as the shaders number them.
mod slot {
    pub(super) const PARAMS: usize = 0;
    pub(super) const STATE: usize = 1;
    pub(super) const STATE_TMP: usize = 2;
    pub(super) const IDS: usize = 3;
    pub(super) const IDS_TMP: usize = 4;
    pub(super) const KEYS: usize = 5;
    pub(super) const RANKS: usize = 6;
    pub(super) const CELLS: usize = 7;
    pub(super) const FLUID: usize = 8;
    pub(super) const FLAGS: usize = 9;
    pub(super) const ACCEL: usize = 10;
    pub(super) const WALLS: usize = 11;
    pub(super) const WALL_STATE: usize = 12;
    pub(super) const EDGES: usize = 13;
    pub(super) const COUNTS: usize = 14;
    pub(super) const BLOCK_SUMS: usize = 15;
    pub(super) const PERM: usize = 16;
    pub(super) const PARTIALS: usize = 17;
    pub(super) const RECORD: usize = 18;
    pub(super) const ERRORS: usize = 19;
    pub(super) const COUNT: usize = 20;
}

const RECORD_BYTES: u64 = std::mem::size_of::<StepRecord>() as u64;
const ERROR_BYTES: u64 = 32;
/// Most steps one submission runs ([`GpuSolver::advance`]).
pub const MAX_BATCH: u32 = 256;

/// What the passes computed at the current positions, read back
/// ([`GpuSolver::evaluate`]): the particles in the device's (cell) order,
/// the XSPH drift and transport shift, and the dummy-wall state in the CPU
/// solver's wall-particle order.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Positions, velocities, accelerations, densities, pressures, ids.
    pub particles: Particles,
    /// XSPH drift velocity per particle (zero when off).
    pub drift: Vec<Vec2>,
    /// Transport-velocity shift acceleration per particle (zero when off).
    pub shift: Vec<Vec2>,
    /// Whether each particle has a wall particle within h.
    pub near_wall: Vec<bool>,
    /// Dummy-particle pressures (Pa), in [`sph_solver::boundary::Boundaries`] order.
    pub wall_pressures: Vec<f32>,
    /// Dummy-particle densities (kg/m³), in the same order.
    pub wall_densities: Vec<f32>,
}

/// Dummy-wall pressures, densities and ghost velocities, one per wall particle.
type DummyState = (Vec<f32>, Vec<f32>, Vec<Vec2>);

/// The weakly compressible step on a wgpu device (see the crate docs).
#[derive(Debug)]
pub struct GpuSolver {
    host: Solver,
    ctx: GpuContext,
    params: Params,
    buffers: Vec<wgpu::Buffer>,
    errors_init: wgpu::Buffer,
    history: wgpu::Buffer,
    readback: wgpu::Buffer,
    passes: Vec<Pass>,
    finish: Pass,
    kick: Pass,
    /// Velocity Verlet (else symplectic Euler).
    verlet: bool,
    /// Whether the accelerations on the device belong to the positions
    /// there (Verlet's second evaluation), so a step need not evaluate first.
    accelerations_valid: bool,
    dummy_walls: bool,
    /// Whether some wall moves by a prescribed law (the host moves it, and
    /// its particles are uploaded, every step).
    moving_walls: bool,
    /// Sorted wall particle → its index in the CPU solver's order.
    wall_order: Vec<u32>,
    /// The order the wall state on the device was computed in (the last
    /// wall-pressure pass; moving walls are re-sorted after it).
    wall_state_order: Vec<u32>,
    time: f64,
    steps: u64,
    max_density_error: f32,
    warnings: Vec<String>,
    warned_fixed_step: bool,
    /// The particles read back since the last step (frames, outputs).
    cache: OnceCell<Particles>,
}

impl GpuSolver {
    /// Builds the scene on the CPU (every check of [`Solver::new`]) and
    /// copies it to a device of its own ([`GpuContext::new`]).
    ///
    /// # Errors
    /// The scene's own errors, what the GPU backend lacks
    /// ([`GpuError::Unsupported`]), or no usable device.
    pub fn new(scene: Scene) -> Result<Self, GpuError> {
        let host = Solver::new(scene)?;
        layout::check_supported(&host.backend_scene())?;
        Self::from_solver(host, GpuContext::new()?)
    }

    /// Copies a solver built on the CPU (at its current state) to the device
    /// of `ctx`.
    ///
    /// # Errors
    /// What the GPU backend lacks ([`GpuError::Unsupported`]) or a pipeline
    /// the device refuses.
    pub fn from_solver(host: Solver, ctx: GpuContext) -> Result<Self, GpuError> {
        let scene = host.backend_scene();
        layout::check_supported(&scene)?;
        let device = &ctx.device;
        let n = host.particles().len();
        let mut params = layout::params(&scene);
        let (edges, edge_base) = layout::edges(&scene);
        let (mut walls, wall_starts, wall_order) =
            layout::wall_particles(&scene, &params, &edge_base);
        let n_wall = walls.len();
        let mut edges = edges;
        // Bound buffers hold at least one record (their loops never reach it).
        if walls.is_empty() {
            walls.push(layout::WallParticle::default());
        }
        if edges.is_empty() {
            edges.push(layout::Edge::default());
        }
        params.n = n as u32;
        params.n_wall = n_wall as u32;
        params.n_groups = (n as u32).div_ceil(256);
        let n_cells = params.n_cells as usize;
        let storage = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_DST
            | wgpu::BufferUsages::COPY_SRC;
        let sized = |label: &str, bytes: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes.max(ACCELERATION_BYTES).next_multiple_of(16),
                usage: storage,
                mapped_at_creation: false,
            })
        };
        let with = |label: &str, bytes: &[u8]| {
            let mut data = bytes.to_vec();
            data.resize(data.len().max(16).next_multiple_of(16), 0);
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: &data,
                usage: storage,
            })
        };
        let n64 = n as u64;
        let mut cells = vec![0u32; 2 * (n_cells + 1)];
        cells[n_cells + 1..].copy_from_slice(&wall_starts);
        let mut buffers = Vec::with_capacity(slot::COUNT);
        for k in 0..slot::COUNT {
            buffers.push(match k {
                slot::PARAMS => device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("params"),
                    contents: bytemuck::bytes_of(&params),
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                }),
                slot::STATE => sized("state", 16 * n64),
                slot::STATE_TMP => sized("state scratch", 16 * n64),
                slot::IDS => sized("ids", 4 * n64),
                slot::IDS_TMP => sized("ids scratch", 4 * n64),
                slot::KEYS => sized("cell keys", 4 * n64),
                slot::RANKS => sized("ranks", 4 * n64),
                slot::CELLS => with("cell starts", bytemuck::cast_slice(&cells)),
                slot::FLUID => sized("density and pressure", 16 * n64),
                slot::FLAGS => sized("near-wall flags", 4 * n64),
                slot::ACCEL => sized("accelerations", ACCELERATION_BYTES * n64),
                slot::WALLS => with("wall particles", bytemuck::cast_slice(&walls)),
                slot::WALL_STATE => sized("wall state", 16 * walls.len() as u64),
                slot::EDGES => with("wall edges", bytemuck::cast_slice(&edges)),
                slot::COUNTS => sized("cell counts", 4 * n_cells as u64),
                slot::BLOCK_SUMS => sized("block sums", 4 * u64::from(params.n_blocks)),
                slot::PERM => sized("permutation", 4 * n64),
                slot::PARTIALS => sized("workgroup partials", 16 * u64::from(params.n_groups)),
                slot::RECORD => sized("step record", RECORD_BYTES),
                _ => sized("errors", ERROR_BYTES),
            });
        }
        let errors_init = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("no errors"),
            contents: bytemuck::cast_slice(&[u32::MAX, u32::MAX, u32::MAX, u32::MAX, 0, 0, 0, 0]),
            usage: wgpu::BufferUsages::COPY_SRC,
        });
        let history = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("step records"),
            size: RECORD_BYTES * u64::from(MAX_BATCH),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("step records readback"),
            size: RECORD_BYTES * u64::from(MAX_BATCH) + ERROR_BYTES,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let constants = layout::pipeline_constants(&scene);
        let refs: Vec<&wgpu::Buffer> = buffers.iter().collect();
        let groups = |items: u32| items.div_ceil(256);
        let mut built = Vec::new();
        for (name, source) in passes::SOURCES {
            let count = match name {
                "scan_blocks" => params.n_blocks,
                "scan_totals" | "step_size" => 1,
                "scan_add" => groups(params.n_cells + 1),
                "cell_sort" => groups(params.n_cells),
                "wall_pressure" => groups(params.n_wall),
                _ => groups(params.n),
            };
            built.push(passes::build(
                device, name, source, &constants, &refs, count,
            )?);
        }
        let finish = passes::build(
            device,
            passes::FINISH.0,
            passes::FINISH.1,
            &constants,
            &refs,
            1,
        )?;
        let kick = passes::build(
            device,
            passes::KICK.0,
            passes::KICK.1,
            &constants,
            &refs,
            groups(params.n),
        )?;
        let verlet = scene.parameters.integrator == sph_solver::Integrator::VelocityVerlet;
        let dummy_walls = scene.parameters.wall_model == WallModel::Dummy && n_wall > 0;
        let moving_walls = scene
            .boundaries
            .walls()
            .iter()
            .any(|w| !matches!(w.motion, WallMotion::Static | WallMotion::Slide { .. }));
        let mut solver = Self {
            time: host.time(),
            steps: host.step_count(),
            max_density_error: 0.0,
            warnings: host.warnings().to_vec(),
            warned_fixed_step: false,
            host,
            ctx,
            params,
            buffers,
            errors_init,
            history,
            readback,
            passes: built,
            finish,
            kick,
            verlet,
            accelerations_valid: false,
            dummy_walls,
            moving_walls,
            wall_state_order: wall_order.clone(),
            wall_order,
            cache: OnceCell::new(),
        };
        solver.upload_particles();
        Ok(solver)
    }

    /// The device and adapter it runs on.
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// The CPU solver the scene was built with (its walls, parameters and
    /// warnings; its particles are those of the last [`Simulation::restore`]
    /// or of the start, not the device's).
    pub fn host(&self) -> &Solver {
        &self.host
    }

    /// The device buffer of the particles' positions and velocities, one
    /// `[x, y, vx, vy]` (4 × f32) per particle in the device's order, for a
    /// renderer on the same device.
    pub fn state_buffer(&self) -> &wgpu::Buffer {
        &self.buffers[slot::STATE]
    }

    /// The device buffer of densities and pressures, one `[ρ, p, _, _]`
    /// (4 × f32) per particle in the order of [`GpuSolver::state_buffer`].
    pub fn fluid_buffer(&self) -> &wgpu::Buffer {
        &self.buffers[slot::FLUID]
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.params.n as usize
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.params.n == 0
    }

    fn upload_particles(&mut self) {
        let p = self.host.particles();
        let state: Vec<[f32; 4]> = p
            .positions()
            .iter()
            .zip(p.velocities())
            .map(|(x, v)| [x.x, x.y, v.x, v.y])
            .collect();
        let q = &self.ctx.queue;
        q.write_buffer(&self.buffers[slot::STATE], 0, bytemuck::cast_slice(&state));
        q.write_buffer(&self.buffers[slot::IDS], 0, bytemuck::cast_slice(p.ids()));
        self.cache = OnceCell::new();
    }

    /// Records the passes from `first` to `last` (names, inclusive) into
    /// `encoder`, each in a compute pass of its own (with timestamps at
    /// `2k`, `2k + 1` of `queries` for the k-th pass when given).
    fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        range: std::ops::Range<usize>,
        queries: Option<&wgpu::QuerySet>,
    ) {
        for k in range {
            let pass = &self.passes[k];
            if pass.name == "wall_pressure" && !self.dummy_walls {
                continue;
            }
            if pass.name == "grid_count" {
                encoder.clear_buffer(&self.buffers[slot::COUNTS], 0, None);
            }
            self.dispatch(encoder, pass, queries.map(|q| (q, 2 * k as u32)));
            if pass.name == "reorder" {
                let n = u64::from(self.params.n);
                if n > 0 {
                    encoder.copy_buffer_to_buffer(
                        &self.buffers[slot::STATE_TMP],
                        0,
                        &self.buffers[slot::STATE],
                        0,
                        16 * n,
                    );
                    encoder.copy_buffer_to_buffer(
                        &self.buffers[slot::IDS_TMP],
                        0,
                        &self.buffers[slot::IDS],
                        0,
                        4 * n,
                    );
                }
            }
        }
    }

    fn dispatch(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        pass: &Pass,
        timestamps: Option<(&wgpu::QuerySet, u32)>,
    ) {
        let mut compute = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(pass.name),
            timestamp_writes: timestamps.map(|(query_set, k)| wgpu::ComputePassTimestampWrites {
                query_set,
                beginning_of_pass_write_index: Some(k),
                end_of_pass_write_index: Some(k + 1),
            }),
        });
        compute.set_pipeline(&pass.pipeline);
        compute.set_bind_group(0, &pass.bind_group, &[]);
        if pass.groups > 0 {
            compute.dispatch_workgroups(pass.groups, 1, 1);
        }
    }

    /// Index of the first pass after the forces (the step's own passes).
    fn split(&self) -> usize {
        self.passes
            .iter()
            .position(|p| p.name == "reduce_step")
            .unwrap_or(self.passes.len())
    }

    /// Records one whole step, its report copied to record `k` of the
    /// history; `evaluate` first (unless Verlet's accelerations are valid).
    fn record_step(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        k: u32,
        evaluate: bool,
        queries: Option<&wgpu::QuerySet>,
    ) {
        let split = self.split();
        if evaluate {
            self.record(encoder, 0..split, queries);
        }
        self.record(encoder, split..self.passes.len(), queries);
        self.record_after_integration(encoder, queries);
        encoder.copy_buffer_to_buffer(
            &self.buffers[slot::RECORD],
            0,
            &self.history,
            u64::from(k) * RECORD_BYTES,
            RECORD_BYTES,
        );
    }

    /// What follows the integration: under Verlet the forces at the new
    /// positions and the second kick; the report.
    fn record_after_integration(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        queries: Option<&wgpu::QuerySet>,
    ) {
        let count = self.passes.len() as u32;
        if self.verlet {
            // (Timestamps: the second evaluation's overwrite the first's.)
            self.record(encoder, 0..self.split(), queries);
            self.dispatch(encoder, &self.kick, queries.map(|q| (q, 2 * count + 2)));
        }
        self.dispatch(encoder, &self.finish, queries.map(|q| (q, 2 * count)));
    }

    /// Runs `count` steps (at most [`MAX_BATCH`]) in one submission and
    /// reads their reports back once; returns the last step's stats. The
    /// checks of every step (densities, finite state, displacement, domain)
    /// still run on the device; a failure is reported after the batch, at
    /// the step count the batch ends with.
    ///
    /// # Errors
    /// The first failed check, naming the particle.
    pub fn advance(&mut self, count: u32) -> Result<StepStats, SolverError> {
        let count = count.clamp(1, MAX_BATCH);
        if self.moving_walls {
            let mut last = self.step_moving_walls()?;
            for _ in 1..count {
                last = self.step_moving_walls()?;
            }
            return Ok(last);
        }
        let mut encoder = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("steps"),
            });
        // The failure flags accumulate over the batch: reset once, before it.
        encoder.copy_buffer_to_buffer(
            &self.errors_init,
            0,
            &self.buffers[slot::ERRORS],
            0,
            ERROR_BYTES,
        );
        let mut valid = self.accelerations_valid;
        for k in 0..count {
            self.record_step(&mut encoder, k, !(self.verlet && valid), None);
            valid = self.verlet;
        }
        self.accelerations_valid = valid;
        // Only this batch's records come back, the failure flags after them.
        let records_bytes = u64::from(count) * RECORD_BYTES;
        encoder.copy_buffer_to_buffer(&self.history, 0, &self.readback, 0, records_bytes);
        encoder.copy_buffer_to_buffer(
            &self.buffers[slot::ERRORS],
            0,
            &self.readback,
            records_bytes,
            ERROR_BYTES,
        );
        let bytes = records_bytes + ERROR_BYTES;
        self.ctx.queue.submit([encoder.finish()]);
        let data = read(&self.ctx.device, &self.readback, bytes).map_err(device_error)?;
        let records: Vec<StepRecord> = data[..records_bytes as usize]
            .chunks_exact(RECORD_BYTES as usize)
            .map(bytemuck::pod_read_unaligned)
            .collect();
        let errors: [u32; 8] = bytemuck::pod_read_unaligned(&data[records_bytes as usize..]);
        self.cache = OnceCell::new();
        let mut last = None;
        for record in &records {
            self.time += f64::from(record.dt);
            self.steps += 1;
            self.max_density_error = (record.max_density / self.params.rest_density - 1.0).max(0.0);
            last = Some(self.stats(record));
        }
        self.check(errors)?;
        Ok(last.expect("at least one step"))
    }

    /// One step with walls that move by a prescribed law: the passes up to
    /// the time step, its `dt` read back, the host's walls moved to the end
    /// of the step (as the CPU solver moves them before integrating) and
    /// uploaded, then the integration and the report.
    fn step_moving_walls(&mut self) -> Result<StepStats, SolverError> {
        let device = self.ctx.device.clone();
        let to_step = self.split() + 2;
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(
            &self.errors_init,
            0,
            &self.buffers[slot::ERRORS],
            0,
            ERROR_BYTES,
        );
        let from = if self.verlet && self.accelerations_valid {
            self.split()
        } else {
            0
        };
        self.record(&mut encoder, from..to_step, None);
        let record = self.submit_and_read_record(encoder)?;
        let dt = record.0.dt;
        let end_time = self.time + f64::from(dt);
        self.host.advance_walls(end_time, dt)?;
        self.upload_walls();
        let mut encoder = device.create_command_encoder(&Default::default());
        self.record(&mut encoder, to_step..self.passes.len(), None);
        self.record_after_integration(&mut encoder, None);
        let (record, errors) = self.submit_and_read_record(encoder)?;
        self.cache = OnceCell::new();
        self.accelerations_valid = self.verlet;
        self.time = end_time;
        self.steps += 1;
        self.max_density_error = (record.max_density / self.params.rest_density - 1.0).max(0.0);
        let stats = self.stats(&record);
        self.check(errors)?;
        Ok(stats)
    }

    /// Copies the step record and the failure flags out, submits `encoder`
    /// and reads them.
    fn submit_and_read_record(
        &self,
        mut encoder: wgpu::CommandEncoder,
    ) -> Result<(StepRecord, [u32; 8]), SolverError> {
        encoder.copy_buffer_to_buffer(
            &self.buffers[slot::RECORD],
            0,
            &self.readback,
            0,
            RECORD_BYTES,
        );
        encoder.copy_buffer_to_buffer(
            &self.buffers[slot::ERRORS],
            0,
            &self.readback,
            RECORD_BYTES,
            ERROR_BYTES,
        );
        let bytes = RECORD_BYTES + ERROR_BYTES;
        self.ctx.queue.submit([encoder.finish()]);
        let data = read(&self.ctx.device, &self.readback, bytes).map_err(device_error)?;
        Ok((
            bytemuck::pod_read_unaligned(&data[..RECORD_BYTES as usize]),
            bytemuck::pod_read_unaligned(&data[RECORD_BYTES as usize..]),
        ))
    }

    /// Uploads the host's walls as they stand: particles sorted into the
    /// cells of their current positions, the cell starts, the edges.
    fn upload_walls(&mut self) {
        let scene = self.host.backend_scene();
        let (edges, base) = layout::edges(&scene);
        let (walls, starts, order) = layout::wall_particles(&scene, &self.params, &base);
        let q = &self.ctx.queue;
        if !walls.is_empty() {
            q.write_buffer(&self.buffers[slot::WALLS], 0, bytemuck::cast_slice(&walls));
        }
        if !edges.is_empty() {
            q.write_buffer(&self.buffers[slot::EDGES], 0, bytemuck::cast_slice(&edges));
        }
        q.write_buffer(
            &self.buffers[slot::CELLS],
            4 * u64::from(self.params.wall_cells),
            bytemuck::cast_slice(&starts),
        );
        self.wall_state_order = std::mem::replace(&mut self.wall_order, order);
    }

    fn stats(&mut self, r: &StepRecord) -> StepStats {
        let p = self.host.parameters();
        let binding = match r.limit {
            0 => TimeStepLimit::SoundSpeed,
            1 => TimeStepLimit::Force,
            2 => TimeStepLimit::Viscosity,
            _ => TimeStepLimit::Maximum,
        };
        let fixed = matches!(p.time_step, sph_solver::TimeStep::Fixed(_));
        let (limit, exceeds) = if fixed {
            (
                TimeStepLimit::Fixed,
                (r.dt > r.adaptive_dt).then_some(binding),
            )
        } else {
            (binding, None)
        };
        if let Some(exceeded) = exceeds
            && !self.warned_fixed_step
        {
            self.warned_fixed_step = true;
            self.warnings.push(format!(
                "step {}: fluid.time_step.fixed = {} s is above the adaptive {} limit; the run may blow up",
                self.steps - 1,
                r.dt,
                exceeded.name()
            ));
        }
        let m = f64::from(self.host.particle_mass());
        StepStats {
            step: self.steps,
            time: self.time,
            dt: r.dt,
            limit,
            fixed_step_exceeds: exceeds,
            max_speed: r.max_speed,
            max_density_error: self.max_density_error,
            kinetic_energy: 0.5 * m * f64::from(r.kinetic),
            potential_energy: m * f64::from(r.potential),
            particle_count: self.params.n as usize,
            created: 0,
            removed: 0,
            contacts: r.contacts as usize,
            divergence_iterations: 0,
            divergence_error: 0.0,
            density_iterations: 0,
            density_error: 0.0,
        }
    }

    /// Turns the device's failure flags into the CPU solver's errors.
    fn check(&mut self, errors: [u32; 8]) -> Result<(), SolverError> {
        if errors[..4].iter().all(|&e| e == u32::MAX) {
            return Ok(());
        }
        let particles = self.read_particles().map_err(device_error)?;
        let at = |i: u32| {
            let i = (i as usize).min(particles.len().saturating_sub(1));
            (
                particles.ids().get(i).copied().unwrap_or(0),
                particles.positions().get(i).copied().unwrap_or(Vec2::NAN),
                i,
            )
        };
        let step = self.steps.saturating_sub(1);
        let p = self.host.parameters();
        if errors[0] != u32::MAX {
            let (particle, position, i) = at(errors[0]);
            let d = particles.densities().get(i).copied().unwrap_or(f32::NAN);
            return Err(if d.is_finite() {
                SolverError::DensityOutOfBounds {
                    step,
                    particle,
                    position,
                    ratio: d / p.rest_density,
                    max: p.max_density_ratio,
                }
            } else {
                SolverError::NonFinite {
                    step,
                    particle,
                    quantity: "density",
                    position,
                }
            });
        }
        if errors[1] != u32::MAX {
            let (particle, position, _) = at(errors[1]);
            let quantity = if position.is_finite() {
                "velocity"
            } else {
                "position"
            };
            return Err(SolverError::NonFinite {
                step,
                particle,
                quantity,
                position,
            });
        }
        if errors[2] != u32::MAX {
            let (particle, _, _) = at(errors[2]);
            return Err(SolverError::StepTooLarge {
                step,
                particle,
                distance: f32::from_bits(errors[4]),
                limit: self.params.move_limit,
            });
        }
        let (particle, position, _) = at(errors[3]);
        let scene = self.host.backend_scene();
        Err(SolverError::Escaped {
            step,
            particle,
            position,
            min: scene.domain_min,
            max: scene.domain_max,
        })
    }

    /// Sorts the particles and computes densities, pressures, the wall
    /// state and the forces at the current positions, without advancing,
    /// and reads them back (the CPU's [`Solver::evaluate`] is the reference).
    ///
    /// # Errors
    /// A device failure.
    pub fn evaluate(&mut self) -> Result<Evaluation, GpuError> {
        let mut encoder = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("evaluate"),
            });
        self.record(&mut encoder, 0..self.split(), None);
        self.ctx.queue.submit([encoder.finish()]);
        self.cache = OnceCell::new();
        // Its wall-pressure pass ran in the walls' current order.
        self.wall_state_order.clone_from(&self.wall_order);
        self.read_evaluation()
    }

    /// The passes of a step, in order (the names [`GpuSolver::run_passes`] takes).
    pub fn pass_names(&self) -> Vec<&'static str> {
        self.passes.iter().map(|p| p.name).collect()
    }

    /// Runs the named passes alone, in the order given, on the buffers as
    /// they stand, and reads the results back: one pass compared with the
    /// CPU's on the same input (set by [`GpuSolver::set_fluid_state`] and
    /// [`GpuSolver::set_wall_state`]). Passes after `forces` advance nothing
    /// the host counts; use [`Simulation::step`] to step.
    ///
    /// # Errors
    /// An unknown pass name, or a device failure.
    pub fn run_passes(&mut self, names: &[&str]) -> Result<Evaluation, GpuError> {
        let mut encoder = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("passes"),
            });
        for name in names {
            let k = self
                .passes
                .iter()
                .position(|p| p.name == *name)
                .ok_or_else(|| GpuError::Device(format!("no pass named `{name}`")))?;
            self.record(&mut encoder, k..k + 1, None);
        }
        self.ctx.queue.submit([encoder.finish()]);
        self.cache = OnceCell::new();
        // Its wall-pressure pass ran in the walls' current order.
        self.wall_state_order.clone_from(&self.wall_order);
        self.read_evaluation()
    }

    /// Overwrites the densities, pressures and near-wall flags, one per
    /// particle in the device's current order (that of the last sort).
    ///
    /// # Errors
    /// Slices of the wrong length.
    pub fn set_fluid_state(
        &mut self,
        densities: &[f32],
        pressures: &[f32],
        near_wall: &[bool],
    ) -> Result<(), GpuError> {
        let n = self.params.n as usize;
        if densities.len() != n || pressures.len() != n || near_wall.len() != n {
            return Err(GpuError::Device(format!(
                "fluid state for {} particles, the device has {n}",
                densities.len()
            )));
        }
        let muller = self.host.parameters().pressure_force == sph_solver::PressureForce::Muller2003;
        let fluid: Vec<[f32; 4]> = densities
            .iter()
            .zip(pressures)
            .map(|(&rho, &p)| {
                let inv = 1.0 / rho;
                let term = if muller { p } else { p * inv * inv };
                [rho, p, term, inv]
            })
            .collect();
        let flags: Vec<u32> = near_wall.iter().map(|&b| u32::from(b)).collect();
        let q = &self.ctx.queue;
        q.write_buffer(&self.buffers[slot::FLUID], 0, bytemuck::cast_slice(&fluid));
        q.write_buffer(&self.buffers[slot::FLAGS], 0, bytemuck::cast_slice(&flags));
        Ok(())
    }

    /// Overwrites the dummy walls' pressures, densities and ghost
    /// velocities, one per wall particle in the CPU solver's order.
    ///
    /// # Errors
    /// Slices of the wrong length.
    pub fn set_wall_state(
        &mut self,
        pressures: &[f32],
        densities: &[f32],
        ghosts: &[Vec2],
    ) -> Result<(), GpuError> {
        let n = self.wall_order.len();
        if pressures.len() != n || densities.len() != n || ghosts.len() != n {
            return Err(GpuError::Device(format!(
                "wall state for {} particles, the device has {n}",
                pressures.len()
            )));
        }
        let state: Vec<[f32; 4]> = self
            .wall_order
            .iter()
            .map(|&k| {
                let k = k as usize;
                [pressures[k], densities[k], ghosts[k].x, ghosts[k].y]
            })
            .collect();
        if !state.is_empty() {
            self.ctx.queue.write_buffer(
                &self.buffers[slot::WALL_STATE],
                0,
                bytemuck::cast_slice(&state),
            );
        }
        Ok(())
    }

    fn read_evaluation(&self) -> Result<Evaluation, GpuError> {
        let (particles, accel) = self.read_state()?;
        let n = particles.len();
        let flags = self.read_buffer(slot::FLAGS, 4 * n as u64)?;
        let flags: &[u32] = bytemuck::cast_slice(&flags);
        let n_wall = self.params.n_wall as usize;
        let (wall_pressures, wall_densities) = if self.dummy_walls {
            let (p, rho, _) = self.read_wall_state()?;
            (p, rho)
        } else {
            (vec![0.0; n_wall], vec![self.params.rest_density; n_wall])
        };
        Ok(Evaluation {
            particles,
            drift: accel.iter().map(|a| Vec2::new(a[2], a[3])).collect(),
            shift: accel.iter().map(|a| Vec2::new(a[4], a[5])).collect(),
            near_wall: flags.iter().map(|&f| f != 0).collect(),
            wall_pressures,
            wall_densities,
        })
    }

    /// Mean device time of each pass over `steps` steps (ms), from
    /// timestamp queries; `None` where the adapter has none.
    ///
    /// # Errors
    /// A device failure.
    pub fn pass_timings(
        &mut self,
        steps: u32,
    ) -> Result<Option<Vec<(&'static str, f64)>>, GpuError> {
        if !self.ctx.timestamps {
            return Ok(None);
        }
        let count = 2 * (self.passes.len() as u32 + 2);
        let device = &self.ctx.device;
        let queries = device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("pass timings"),
            ty: wgpu::QueryType::Timestamp,
            count,
        });
        let bytes = 8 * u64::from(count);
        let resolve = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("timestamps"),
            size: bytes,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("timestamps readback"),
            size: bytes,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let period = f64::from(self.ctx.queue.get_timestamp_period());
        let mut totals = vec![0.0f64; self.passes.len() + 2];
        for _ in 0..steps.max(1) {
            let mut encoder = device.create_command_encoder(&Default::default());
            self.record_step(&mut encoder, 0, true, Some(&queries));
            encoder.resolve_query_set(&queries, 0..count, &resolve, 0);
            encoder.copy_buffer_to_buffer(&resolve, 0, &staging, 0, bytes);
            self.ctx.queue.submit([encoder.finish()]);
            let data = read(device, &staging, bytes)?;
            let ticks: &[u64] = bytemuck::cast_slice(&data);
            for (k, total) in totals.iter_mut().enumerate() {
                let (a, b) = (ticks[2 * k], ticks[2 * k + 1]);
                *total += b.saturating_sub(a) as f64 * period * 1e-6;
            }
            self.steps += 1;
        }
        // The timing steps advanced the particles: keep the clock honest
        // by reading the last report.
        let data = read_copy(
            device,
            &self.ctx.queue,
            &self.buffers[slot::RECORD],
            RECORD_BYTES,
        )?;
        let record: StepRecord = bytemuck::pod_read_unaligned(&data);
        self.time += f64::from(record.dt) * f64::from(steps.max(1));
        self.accelerations_valid = self.verlet;
        self.cache = OnceCell::new();
        let names = self
            .passes
            .iter()
            .map(|p| p.name)
            .chain([self.finish.name, self.kick.name]);
        Ok(Some(
            names
                .zip(totals)
                .filter(|(name, _)| {
                    (*name != "wall_pressure" || self.dummy_walls)
                        && (*name != "kick" || self.verlet)
                })
                .map(|(name, t)| (name, t / f64::from(steps.max(1))))
                .collect(),
        ))
    }

    fn read_buffer(&self, k: usize, bytes: u64) -> Result<Vec<u8>, GpuError> {
        if bytes == 0 {
            return Ok(Vec::new());
        }
        read_copy(&self.ctx.device, &self.ctx.queue, &self.buffers[k], bytes)
    }

    fn read_particles(&self) -> Result<Particles, GpuError> {
        Ok(self.read_state()?.0)
    }

    /// The particles and the whole force output (acceleration, XSPH drift,
    /// transport shift), each buffer read once.
    fn read_state(&self) -> Result<(Particles, Vec<[f32; 8]>), GpuError> {
        let n = self.params.n as usize;
        let state = self.read_buffer(slot::STATE, 16 * n as u64)?;
        let state: &[[f32; 4]] = bytemuck::cast_slice(&state);
        let ids = self.read_buffer(slot::IDS, 4 * n as u64)?;
        let fluid = self.read_buffer(slot::FLUID, 16 * n as u64)?;
        let fluid: &[[f32; 4]] = bytemuck::cast_slice(&fluid);
        let accel = self.read_buffer(slot::ACCEL, ACCELERATION_BYTES * n as u64)?;
        let accel: Vec<[f32; 8]> = bytemuck::cast_slice(&accel).to_vec();
        let particles = Particles::from_fields(
            state.iter().map(|s| Vec2::new(s[0], s[1])).collect(),
            state.iter().map(|s| Vec2::new(s[2], s[3])).collect(),
            accel.iter().map(|a| Vec2::new(a[0], a[1])).collect(),
            fluid.iter().map(|f| f[0]).collect(),
            fluid.iter().map(|f| f[1]).collect(),
            bytemuck::cast_slice(&ids).to_vec(),
        )
        .ok_or_else(|| GpuError::Device("read-back particle fields of different lengths".into()))?;
        Ok((particles, accel))
    }

    /// The dummy walls' pressures, densities and ghost velocities of the
    /// last wall-pressure pass, in the CPU solver's wall-particle order.
    fn read_wall_state(&self) -> Result<DummyState, GpuError> {
        let n = self.params.n_wall as usize;
        let bytes = self.read_buffer(slot::WALL_STATE, 16 * n as u64)?;
        let state: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
        let (mut p, mut rho, mut ghost) = (vec![0.0; n], vec![0.0; n], vec![Vec2::ZERO; n]);
        for (s, &k) in state.iter().zip(&self.wall_state_order) {
            let k = k as usize;
            (p[k], rho[k], ghost[k]) = (s[0], s[1], Vec2::new(s[2], s[3]));
        }
        Ok((p, rho, ghost))
    }

    fn cached(&self) -> &Particles {
        self.cache.get_or_init(|| {
            // A device lost between steps: the next step reports it.
            self.read_particles().unwrap_or_default()
        })
    }
}

fn device_error(e: GpuError) -> SolverError {
    SolverError::Backend {
        reason: e.to_string(),
    }
}

/// Copies `bytes` of `buffer` to a mappable buffer and reads them.
fn read_copy(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &wgpu::Buffer,
    bytes: u64,
) -> Result<Vec<u8>, GpuError> {
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: bytes.next_multiple_of(4),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, bytes.next_multiple_of(4));
    queue.submit([encoder.finish()]);
    read(device, &staging, bytes)
}

/// Maps `buffer` (MAP_READ), waits, and copies out its first `bytes`.
fn read(device: &wgpu::Device, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>, GpuError> {
    let slice = buffer.slice(..bytes.next_multiple_of(4));
    let (sender, receiver) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |result| {
        let _ = sender.send(result);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| GpuError::Device(e.to_string()))?;
    receiver
        .recv()
        .map_err(|e| GpuError::Device(e.to_string()))?
        .map_err(|e| GpuError::Device(e.to_string()))?;
    let data = slice
        .get_mapped_range()
        .map_err(|e| GpuError::Device(e.to_string()))?[..bytes as usize]
        .to_vec();
    buffer.unmap();
    Ok(data)
}

impl Simulation for GpuSolver {
    fn step(&mut self) -> Result<StepStats, SolverError> {
        self.advance(1)
    }
    fn time(&self) -> f64 {
        self.time
    }
    fn step_count(&self) -> u64 {
        self.steps
    }
    fn parameters(&self) -> &FluidParameters {
        self.host.parameters()
    }
    fn particle_mass(&self) -> f32 {
        self.host.particle_mass()
    }
    fn total_mass(&self) -> f64 {
        f64::from(self.host.particle_mass()) * f64::from(self.params.n)
    }
    fn particles(&self) -> ParticlesView<'_> {
        self.cached().into()
    }
    fn vorticity(&self) -> Vec<f32> {
        let p = self.cached();
        self.host
            .vorticity_of(p.positions(), p.velocities(), p.densities())
    }
    fn walls(&self) -> Vec<WallOutline<'_>> {
        Simulation::walls(&self.host)
    }
    fn wall_particle_count(&self) -> usize {
        self.params.n_wall as usize
    }
    fn count_outside(&self, min: Vec2, max: Vec2) -> u64 {
        let scene = self.host.backend_scene();
        if min == scene.domain_min && max == scene.domain_max {
            // Every step checks its particles against this domain on the
            // device (a particle outside it, or not finite, fails the step):
            // no readback.
            return 0;
        }
        let p = self.cached();
        p.positions()
            .iter()
            .filter(|x| x.cmplt(min).any() || x.cmpgt(max).any() || !x.is_finite())
            .count() as u64
    }
    fn wall_loads(&self) -> Vec<sph_solver::WallLoad> {
        let particles = self.cached();
        if !self.dummy_walls {
            return self.host.wall_loads_of(particles, None);
        }
        match self.read_wall_state() {
            Ok((p, rho, ghost)) => self.host.wall_loads_of(particles, Some((&p, &rho, &ghost))),
            Err(_) => Vec::new(),
        }
    }
    fn counters(&self) -> Counters {
        Counters::default()
    }
    fn warnings(&self) -> &[String] {
        &self.warnings
    }
    fn snapshot(&self) -> SolverSnapshot {
        let mut s = self.host.snapshot();
        s.particles = self.cached().clone();
        s.time = self.time;
        s.steps = self.steps;
        s.max_density_error = self.max_density_error;
        s.warned_fixed_step = self.warned_fixed_step;
        s.accelerations_valid = self.accelerations_valid;
        let p = self.host.parameters();
        let n = self.params.n as usize;
        (s.drift, s.shift) = if p.xsph > 0.0 || p.transport_pressure > 0.0 {
            match self.read_buffer(slot::ACCEL, ACCELERATION_BYTES * n as u64) {
                Ok(bytes) => {
                    let a: &[[f32; 8]] = bytemuck::cast_slice(&bytes);
                    (
                        a.iter().map(|a| Vec2::new(a[2], a[3])).collect(),
                        a.iter().map(|a| Vec2::new(a[4], a[5])).collect(),
                    )
                }
                Err(_) => (Vec::new(), Vec::new()),
            }
        } else {
            (Vec::new(), Vec::new())
        };
        s
    }
    fn restore(&mut self, snapshot: &SolverSnapshot) -> Result<(), SolverError> {
        if snapshot.particles.len() != self.params.n as usize {
            return Err(SolverError::Backend {
                reason: format!(
                    "the snapshot has {} particles, this GPU run {}",
                    snapshot.particles.len(),
                    self.params.n
                ),
            });
        }
        self.host.restore(snapshot)?;
        self.time = snapshot.time;
        self.steps = snapshot.steps;
        self.max_density_error = snapshot.max_density_error;
        self.warned_fixed_step = snapshot.warned_fixed_step;
        self.upload_particles();
        self.upload_walls();
        // Verlet's accelerations (and advection corrections) of the last
        // evaluation, which the next step reuses.
        self.accelerations_valid = self.verlet && snapshot.accelerations_valid;
        if self.accelerations_valid {
            let p = &snapshot.particles;
            let accel: Vec<[f32; 8]> = (0..p.len())
                .map(|i| {
                    let a = p.accelerations()[i];
                    let d = snapshot.drift.get(i).copied().unwrap_or(Vec2::ZERO);
                    let s = snapshot.shift.get(i).copied().unwrap_or(Vec2::ZERO);
                    [a.x, a.y, d.x, d.y, s.x, s.y, 0.0, 0.0]
                })
                .collect();
            self.ctx.queue.write_buffer(
                &self.buffers[slot::ACCEL],
                0,
                bytemuck::cast_slice(&accel),
            );
        }
        Ok(())
    }
    fn push_particles(&mut self, center: Vec2, radius: f32, delta_v: Vec2) -> usize {
        if !(center.is_finite() && delta_v.is_finite() && radius.is_finite() && radius > 0.0) {
            return 0;
        }
        let p = self.cached();
        let mut pushed = 0;
        let state: Vec<[f32; 4]> = p
            .positions()
            .iter()
            .zip(p.velocities())
            .map(|(x, v)| {
                let r = x.distance(center);
                let v = if r < radius {
                    pushed += 1;
                    let w = 1.0 - r / radius;
                    *v + delta_v * (w * w)
                } else {
                    *v
                };
                [x.x, x.y, v.x, v.y]
            })
            .collect();
        self.ctx
            .queue
            .write_buffer(&self.buffers[slot::STATE], 0, bytemuck::cast_slice(&state));
        self.cache = OnceCell::new();
        pushed
    }
}
