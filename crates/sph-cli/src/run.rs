//! The run loop shared by `sph run` and `sph resume`: steps the simulation,
//! writes frames, particle data, diagnostics and checkpoints on their
//! schedules, shows progress, stops cleanly on Ctrl-C, and writes the
//! summary, plots and animation at the end.

use std::fs;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use glam::Vec2;
use sph_render::{Range, Rect};
use sph_solver::{Domain, Scene, Simulation, StepStats};

use crate::checkpoint::{self, Checkpoint, Progress, SceneState};
use crate::config::{Backend, ColorBy, ParticleData, SceneFile, input_error};
use crate::output::{self, DiagnosticsRow, Panel, ParticleFrame};
use crate::render::{Frame, Renderer};
use crate::scenes;

/// A scene the loop can drive: the plain solver scenes and the heart. It
/// steps a [`Simulation`] (any backend; the loop and the writers read the
/// state only through that trait) and knows what the scene adds: how to
/// frame it, colour ranges, when it ends, its own outputs.
pub trait Scenario {
    /// The SPH state.
    fn simulation(&self) -> &dyn Simulation;
    /// One step.
    fn step(&mut self) -> anyhow::Result<StepStats>;
    /// Whether the run is complete at `end_time`.
    fn finished(&self, end_time: f64) -> bool {
        self.simulation().time() >= end_time
    }
    /// Fraction done, for the progress bar.
    fn fraction(&self, end_time: f64) -> f64 {
        (self.simulation().time() / end_time).clamp(0.0, 1.0)
    }
    /// The world rectangle a frame shows.
    fn world(&self) -> Rect;
    /// The domain particles must stay in (for the `escaped` count).
    fn domain(&self) -> (Vec2, Vec2);
    /// The fixed colour range of a scalar field, where the scene knows one.
    fn range(&self, field: ColorBy) -> Range;
    /// A scalar per vertex for each wall, where the scene colours its walls.
    fn wall_scalars(&self) -> Vec<Option<Vec<f32>>> {
        Vec::new()
    }
    /// Pushes the liquid near `center` (the viewer's drag); scenes that
    /// drive their own particles may ignore it.
    fn push(&mut self, _center: Vec2, _radius: f32, _delta_v: Vec2) {}
    /// Whether a checkpoint can capture the whole state.
    fn resumable(&self) -> bool {
        true
    }
    /// Puts the simulation into the state of a checkpoint taken from a run
    /// of the same scene.
    fn restore(&mut self, checkpoint: &Checkpoint) -> anyhow::Result<()>;
    /// The state the scene keeps beside the solver's, for a checkpoint.
    fn scene_state(&self) -> Option<SceneState> {
        None
    }
    /// Writes scene-specific outputs at the end.
    fn finish(&self, _dir: &Path) -> anyhow::Result<()> {
        Ok(())
    }
    /// Scene-specific summary fields.
    fn summary(&self) -> serde_json::Map<String, serde_json::Value> {
        serde_json::Map::new()
    }
    /// Each wall's restitution, friction and no-slip, as the solver got them
    /// (for `resolved.toml`; empty where the scene does not say).
    fn wall_contacts(&self) -> Vec<[f32; 3]> {
        Vec::new()
    }
    /// The backend the simulation runs on ([`Backend::Cpu`] or [`Backend::Gpu`]).
    fn backend(&self) -> Backend {
        Backend::Cpu
    }
    /// The GPU adapter's one-line description (`None` on the CPU).
    fn adapter(&self) -> Option<String> {
        None
    }
}

/// What a plain scene's frames and colours need besides its solver: the
/// domain, the expected flow speed and the rest density.
#[derive(Clone, Copy, Debug)]
pub struct SceneMeta {
    /// The domain (m).
    pub domain: Domain,
    /// The flow speed the scene expects (m/s; 0 if unknown).
    pub expected_speed: f32,
    /// Rest density (kg/m³).
    pub rest_density: f32,
}

impl SceneMeta {
    /// Of `scene`.
    pub fn of(scene: &Scene) -> Self {
        Self {
            domain: scene.domain,
            expected_speed: scene.expected_speed,
            rest_density: scene.fluid.rest_density,
        }
    }

    /// The domain with a margin of one particle spacing `spacing` (m).
    pub fn world(&self, spacing: f32) -> Rect {
        let margin = Vec2::splat(spacing);
        Rect::new(self.domain.min - margin, self.domain.max + margin)
    }

    /// The colour range of `field`: speed up to the expected speed, density
    /// within 3 % of rest, vorticity symmetric, the rest automatic.
    pub fn range(&self, field: ColorBy) -> Range {
        match field {
            ColorBy::Speed if self.expected_speed > 0.0 => Range::Fixed {
                min: 0.0,
                max: self.expected_speed,
            },
            ColorBy::Density => Range::Fixed {
                min: 0.97 * self.rest_density,
                max: 1.03 * self.rest_density,
            },
            ColorBy::Vorticity => Range::Symmetric,
            ColorBy::Speed | ColorBy::Pressure | ColorBy::None => Range::Auto,
        }
    }
}

/// A plain solver scene.
pub struct Plain {
    simulation: Box<dyn Simulation>,
    backend: Backend,
    adapter: Option<String>,
    contacts: Vec<[f32; 3]>,
    meta: SceneMeta,
}

impl Plain {
    /// Builds the CPU solver for `scene` (its errors are input errors, named
    /// by their scene-file paths).
    pub fn new(scene: Scene) -> anyhow::Result<Self> {
        Self::on(scene, Backend::Cpu)
    }

    /// Builds the solver for `scene` on `backend` ([`crate::backend::build`]:
    /// `auto` resolved, saying so on stderr when it falls back to the CPU).
    pub fn on(scene: Scene, backend: Backend) -> anyhow::Result<Self> {
        let meta = SceneMeta::of(&scene);
        let contacts = scene
            .walls
            .iter()
            .map(|w| [w.restitution, w.friction, w.no_slip])
            .collect();
        let built = crate::backend::build(scene, backend)?;
        Ok(Self {
            simulation: built.simulation,
            backend: built.backend,
            adapter: built.adapter,
            contacts,
            meta,
        })
    }
}

impl Scenario for Plain {
    fn simulation(&self) -> &dyn Simulation {
        self.simulation.as_ref()
    }
    fn wall_contacts(&self) -> Vec<[f32; 3]> {
        self.contacts.clone()
    }
    fn backend(&self) -> Backend {
        self.backend
    }
    fn adapter(&self) -> Option<String> {
        self.adapter.clone()
    }
    fn step(&mut self) -> anyhow::Result<StepStats> {
        Ok(self.simulation.step()?)
    }
    fn push(&mut self, center: Vec2, radius: f32, delta_v: Vec2) {
        self.simulation.push_particles(center, radius, delta_v);
    }
    fn restore(&mut self, checkpoint: &Checkpoint) -> anyhow::Result<()> {
        self.simulation
            .restore(&checkpoint.snapshot)
            .map_err(|e| input_error(scenes::solver_message(&e)))
    }
    fn world(&self) -> Rect {
        self.meta
            .world(self.simulation.parameters().particle_spacing)
    }
    fn domain(&self) -> (Vec2, Vec2) {
        (self.meta.domain.min, self.meta.domain.max)
    }
    fn range(&self, field: ColorBy) -> Range {
        self.meta.range(field)
    }
}

/// Where and how the run writes, from the command line.
#[derive(Clone, Debug)]
pub struct Options {
    /// Output directory.
    pub out: PathBuf,
    /// No progress display.
    pub quiet: bool,
}

/// The effective scene text of a run directory.
pub const SCENE_FILE: &str = "scene.toml";
/// The checkpoint of a run directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// Prepares `dir` for a new run of `scene_text`: refuses a directory holding
/// a different run (or other files) unless `force`, clears the outputs of a
/// previous run, and writes the effective scene.
pub fn prepare_directory(dir: &Path, scene_text: &str, force: bool) -> anyhow::Result<()> {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(input_error(format!(
                "output directory {} is a file",
                dir.display()
            )));
        }
        let previous = fs::read_to_string(dir.join(SCENE_FILE)).ok();
        let empty = fs::read_dir(dir)
            .with_context(|| format!("cannot read {}", dir.display()))?
            .next()
            .is_none();
        let same = previous.as_deref() == Some(scene_text);
        if !empty && !same && !force {
            let what = if previous.is_some() {
                "a different run (its scene.toml differs)"
            } else {
                "files that are not an sph run"
            };
            return Err(input_error(format!(
                "output directory {} holds {what}; pass --force to overwrite it, or choose another --out",
                dir.display()
            )));
        }
        for sub in ["frames", "particles"] {
            let path = dir.join(sub);
            if path.is_dir() {
                fs::remove_dir_all(&path)
                    .with_context(|| format!("cannot clear {}", path.display()))?;
            }
        }
        for file in OUTPUT_FILES {
            let _ = fs::remove_file(dir.join(file));
        }
    }
    fs::create_dir_all(dir).map_err(|e| {
        input_error(format!(
            "cannot create output directory {}: {e}",
            dir.display()
        ))
    })?;
    output::atomic_write(&dir.join(SCENE_FILE), scene_text.as_bytes()).map_err(|e| {
        input_error(format!(
            "output directory {} is not writable: {e:#}",
            dir.display()
        ))
    })
}

/// Files a run writes at the top of its directory (cleared before a new run).
const OUTPUT_FILES: &[&str] = &[
    CHECKPOINT_FILE,
    crate::resolved::FILE,
    "frames.csv",
    "diagnostics.csv",
    "diagnostics.png",
    crate::forces::FILE,
    crate::gauges::FILE,
    crate::gauges::PLOT,
    "summary.json",
    "animation.gif",
    "animation.mp4",
    "particles.pvd",
    "timeseries.csv",
    "beats.csv",
    "activation.csv",
    "pv_loop.png",
    "wiggers.png",
    "activation.png",
    "snapshot_speed.png",
    "snapshot_vorticity.png",
    "snapshot_pressure.png",
];

/// How a run ended.
pub enum Outcome {
    /// Reached the end time; the summary line.
    Completed(String),
    /// Stopped by Ctrl-C after writing a checkpoint.
    Interrupted(String),
}

/// Everything the loop keeps besides the simulation.
struct State {
    progress: Progress,
    diagnostics: Vec<DiagnosticsRow>,
    frames: Vec<FrameEntry>,
    /// `forces.csv`, sampled with the diagnostics.
    forces: Vec<crate::forces::Row>,
    /// `gauges.csv`, sampled with the diagnostics.
    gauges: Vec<crate::forces::Row>,
    /// The scene's gauges (the columns of `gauges.csv`).
    gauge_set: Vec<crate::gauges::Gauge>,
    /// The runner's own warnings (beside the solver's), for the summary.
    warnings: Vec<String>,
}

struct FrameEntry {
    frame: u64,
    time: f64,
    files: Vec<String>,
}

/// Runs `sim` from its current state to the end of `file.run`, writing into
/// `options.out`. `resumed` carries the checkpoint's progress (None for a new run).
pub fn drive(
    sim: &mut dyn Scenario,
    file: &SceneFile,
    scene_text: &str,
    options: &Options,
    resumed: Option<Progress>,
) -> anyhow::Result<Outcome> {
    let dir = &options.out;
    let out = &file.output;
    let run = &file.run;
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        // A second handler cannot be installed (a resumed run in the same
        // process, tests); the first one keeps working.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let mut renderer = if out.frames && out.fps > 0.0 {
        Some(Renderer::choose(out.renderer)?)
    } else {
        None
    };
    if out.frames && out.fps > 0.0 {
        fs::create_dir_all(dir.join("frames"))?;
    }
    if out.particles != ParticleData::None && out.fps > 0.0 {
        fs::create_dir_all(dir.join("particles"))?;
    }
    output::atomic_write(
        &dir.join(crate::resolved::FILE),
        crate::resolved::text(file, sim)?.as_bytes(),
    )?;
    let mut state = match resumed {
        Some(progress) => {
            let diagnostics = read_diagnostics(dir, progress.diagnostics_rows)?;
            let until = diagnostics.last().map_or(f64::NEG_INFINITY, |r| r.time);
            State {
                forces: crate::forces::read(dir, until),
                gauges: crate::forces::read_rows(&dir.join(crate::gauges::FILE), until),
                gauge_set: file.gauges.clone(),
                diagnostics,
                frames: read_frames(dir, progress.frames)?,
                progress,
                warnings: Vec::new(),
            }
        }
        None => State {
            progress: Progress {
                dt_min: f64::INFINITY,
                initial_mass: sim.simulation().total_mass(),
                ..Progress::default()
            },
            diagnostics: Vec::new(),
            frames: Vec::new(),
            forces: Vec::new(),
            gauges: Vec::new(),
            gauge_set: file.gauges.clone(),
            warnings: Vec::new(),
        },
    };
    let frame_interval = if out.fps > 0.0 {
        1.0 / out.fps
    } else {
        f64::INFINITY
    };
    let diagnostics_interval = if out.diagnostics_rate > 0.0 {
        1.0 / out.diagnostics_rate
    } else {
        f64::INFINITY
    };
    let bar = ProgressDisplay::new(options.quiet);
    if state.frames.is_empty() && out.fps > 0.0 && sim.simulation().step_count() == 0 {
        write_frame(sim, file, dir, renderer.as_mut(), &mut state)?;
        state.progress.next_frame = frame_interval;
    }
    let started = Instant::now();
    let wall_before = state.progress.wall_seconds;
    let mut last_stats: Option<StepStats> = None;
    let checkpoints = run.checkpoint_interval > 0.0 && sim.resumable();
    if state.progress.next_checkpoint == 0.0 && checkpoints {
        state.progress.next_checkpoint = run.checkpoint_interval;
    }
    while !sim.finished(run.end_time) {
        if interrupted.load(Ordering::SeqCst) {
            state.progress.wall_seconds = wall_before + started.elapsed().as_secs_f64();
            bar.finish();
            if !sim.resumable() {
                write_tables(dir, &state)?;
                return Ok(Outcome::Interrupted(format!(
                    "interrupted at t = {:.4} s; this scene cannot be resumed from a checkpoint yet, the tables so far are in {}",
                    sim.simulation().time(),
                    dir.display()
                )));
            }
            save_checkpoint(sim, dir, scene_text, &state)?;
            return Ok(Outcome::Interrupted(format!(
                "interrupted at t = {:.4} s (step {}); checkpoint written, continue with `sph resume {}`",
                sim.simulation().time(),
                sim.simulation().step_count(),
                dir.display()
            )));
        }
        let stats = sim.step().with_context(|| {
            format!(
                "the simulation failed at t = {:.5} s (step {}); smaller `fluid.time_step` limits, a smaller `fluid.dx` or a higher `fluid.sound_speed` may help",
                sim.simulation().time(),
                sim.simulation().step_count()
            )
        })?;
        let dt = f64::from(stats.dt);
        let p = &mut state.progress;
        p.dt_min = p.dt_min.min(dt);
        p.dt_max = p.dt_max.max(dt);
        p.dt_sum += dt;
        p.dt_count += 1;
        let time = sim.simulation().time();
        if time >= p.next_diagnostics {
            let row = diagnostics_row(sim, &stats);
            state.diagnostics.push(row);
            sample_forces(sim, &mut state);
            sample_gauges(sim, file, &mut state);
            while state.progress.next_diagnostics <= time {
                state.progress.next_diagnostics += diagnostics_interval;
            }
        }
        // `output.fps = 0`: no frames and no particle files at all.
        if out.fps > 0.0 && time >= state.progress.next_frame {
            write_frame(sim, file, dir, renderer.as_mut(), &mut state)?;
            while state.progress.next_frame <= time {
                state.progress.next_frame += frame_interval;
            }
        }
        if checkpoints && time >= state.progress.next_checkpoint {
            while state.progress.next_checkpoint <= time {
                state.progress.next_checkpoint += run.checkpoint_interval;
            }
            state.progress.wall_seconds = wall_before + started.elapsed().as_secs_f64();
            save_checkpoint(sim, dir, scene_text, &state)?;
        }
        bar.update(sim, run.end_time, started, wall_before);
        last_stats = Some(stats);
    }
    bar.finish();
    state.progress.wall_seconds = wall_before + started.elapsed().as_secs_f64();
    if sim.resumable() {
        save_checkpoint(sim, dir, scene_text, &state)?;
    }
    // A row for the final state, off the diagnostics schedule: it comes after
    // the checkpoint, which does not count it, so that a resumed (extended)
    // run writes exactly the rows an uninterrupted run would.
    if let Some(stats) = &last_stats
        && state
            .diagnostics
            .last()
            .is_none_or(|row| row.time < sim.simulation().time())
    {
        state.diagnostics.push(diagnostics_row(sim, stats));
        sample_forces(sim, &mut state);
        sample_gauges(sim, file, &mut state);
    }
    write_tables(dir, &state)?;
    sim.finish(dir)?;
    diagnostics_plot(dir, &state.diagnostics)?;
    crate::gauges::plot(dir, &file.gauges, &state.gauges)?;
    if out.animation && out.frames && !state.frames.is_empty() {
        animation(dir, &state, out.fps)?;
    }
    let summary = summary(sim, file, &state, renderer.as_ref());
    output::atomic_write(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    let p = &state.progress;
    let simulation = sim.simulation();
    let line = format!(
        "{}: {} particles, {} steps, {:.3} s simulated in {:.1} s wall, {:.3e} particle-steps/s, escaped {}",
        file.kind.title(),
        simulation.particles().len(),
        simulation.step_count(),
        simulation.time(),
        p.wall_seconds,
        particle_steps(&state.diagnostics, simulation) / p.wall_seconds.max(1e-9),
        escaped(sim)
    );
    Ok(Outcome::Completed(line))
}

/// Particle-steps taken (the mean particle count × steps).
fn particle_steps(rows: &[DiagnosticsRow], simulation: &dyn Simulation) -> f64 {
    let mean = if rows.is_empty() {
        simulation.particles().len() as f64
    } else {
        rows.iter().map(|r| r.particles as f64).sum::<f64>() / rows.len() as f64
    };
    mean * simulation.step_count() as f64
}

fn escaped(sim: &dyn Scenario) -> u64 {
    let (min, max) = sim.domain();
    sim.simulation().count_outside(min, max)
}

/// Appends the walls' loads now to `forces.csv`'s rows.
fn sample_forces(sim: &dyn Scenario, state: &mut State) {
    let simulation = sim.simulation();
    let rows = crate::forces::rows(simulation.time(), &simulation.wall_loads());
    state.forces.extend(rows);
}

/// Appends the gauges' readings now to `gauges.csv`'s rows.
fn sample_gauges(sim: &dyn Scenario, file: &SceneFile, state: &mut State) {
    if !file.gauges.is_empty() {
        let row = crate::gauges::row(sim.simulation(), &file.gauges);
        state.gauges.push(row);
    }
}

fn diagnostics_row(sim: &dyn Scenario, stats: &StepStats) -> DiagnosticsRow {
    DiagnosticsRow {
        time: sim.simulation().time(),
        dt: f64::from(stats.dt),
        limit: stats.limit.name().into(),
        kinetic: stats.kinetic_energy,
        potential: stats.potential_energy,
        max_density_error: f64::from(stats.max_density_error),
        particles: stats.particle_count,
        created: stats.created,
        removed: stats.removed,
        escaped: escaped(sim),
        divergence_iterations: stats.divergence_iterations,
        divergence_error: f64::from(stats.divergence_error),
        density_iterations: stats.density_iterations,
        density_error: f64::from(stats.density_error),
    }
}

fn write_frame(
    sim: &dyn Scenario,
    file: &SceneFile,
    dir: &Path,
    renderer: Option<&mut Renderer>,
    state: &mut State,
) -> anyhow::Result<()> {
    let out = &file.output;
    let simulation = sim.simulation();
    let particles = simulation.particles();
    let index = state.frames.len() as u64;
    let mut files = Vec::new();
    if let Some(renderer) = renderer {
        let scalars = scalar_field(simulation, out.color_by);
        let frame = Frame {
            world: sim.world(),
            positions: particles.positions,
            scalars: scalars.as_deref(),
            range: out.color_range.map_or_else(
                || sim.range(out.color_by),
                |[min, max]| Range::Fixed { min, max },
            ),
            quantity: out.color_by.quantity(),
            walls: wall_outlines(simulation),
            wall_scalars: sim.wall_scalars(),
            time: simulation.time(),
            spacing: simulation.parameters().particle_spacing,
        };
        let image = renderer.draw(&frame, out)?;
        let name = format!("frames/frame_{index:05}.png");
        let mut png = Vec::new();
        image.write_to(
            &mut std::io::Cursor::new(&mut png),
            sph_render::image::ImageFormat::Png,
        )?;
        output::atomic_write(&dir.join(&name), &png)?;
        files.push(name);
    }
    let vorticity = if out.particles == ParticleData::Vtk {
        simulation.vorticity()
    } else {
        Vec::new()
    };
    let data = ParticleFrame {
        positions: particles.positions,
        velocities: particles.velocities,
        densities: particles.densities,
        pressures: particles.pressures,
        vorticity: &vorticity,
        ids: particles.ids,
    };
    match out.particles {
        ParticleData::Vtk => {
            let name = format!("particles/particles_{index:05}.vtp");
            output::atomic_write(
                &dir.join(&name),
                &crate::vtk::particles(&data, simulation.time(), out.vtk_encoding),
            )?;
            files.push(name);
            let outlines = wall_outlines(simulation);
            if !outlines.is_empty() {
                let name = format!("particles/walls_{index:05}.vtp");
                output::atomic_write(
                    &dir.join(&name),
                    &crate::vtk::walls(&outlines, simulation.time(), out.vtk_encoding),
                )?;
                files.push(name);
            }
        }
        ParticleData::Csv => {
            let name = format!("particles/particles_{index:05}.csv");
            output::atomic_write(&dir.join(&name), output::particle_csv(&data).as_bytes())?;
            files.push(name);
        }
        ParticleData::None => {}
    }
    state.frames.push(FrameEntry {
        frame: index,
        time: simulation.time(),
        files,
    });
    Ok(())
}

/// The per-particle values of `field` (`None` for one colour).
pub fn scalar_field(simulation: &dyn Simulation, field: ColorBy) -> Option<Vec<f32>> {
    let particles = simulation.particles();
    match field {
        ColorBy::Speed => Some(particles.velocities.iter().map(|v| v.length()).collect()),
        ColorBy::Density => Some(particles.densities.to_vec()),
        ColorBy::Pressure => Some(particles.pressures.to_vec()),
        ColorBy::Vorticity => Some(simulation.vorticity()),
        ColorBy::None => None,
    }
}

/// Every wall's vertices now and whether it is closed, for a [`Frame`].
pub fn wall_outlines(simulation: &dyn Simulation) -> Vec<(Vec<Vec2>, bool)> {
    simulation
        .walls()
        .iter()
        .map(|w| (w.vertices.to_vec(), w.closed))
        .collect()
}

/// Writes frames.csv, diagnostics.csv and particles.pvd.
fn write_tables(dir: &Path, state: &State) -> anyhow::Result<()> {
    let mut diagnostics = String::from(output::DIAGNOSTICS_HEADER);
    diagnostics.push('\n');
    for row in &state.diagnostics {
        diagnostics.push_str(&row.csv());
        diagnostics.push('\n');
    }
    output::atomic_write(&dir.join("diagnostics.csv"), diagnostics.as_bytes())?;
    if !state.forces.is_empty() {
        output::atomic_write(
            &dir.join(crate::forces::FILE),
            crate::forces::text(&state.forces).as_bytes(),
        )?;
    }
    if !state.gauge_set.is_empty() {
        output::atomic_write(
            &dir.join(crate::gauges::FILE),
            crate::gauges::text(&state.gauge_set, &state.gauges).as_bytes(),
        )?;
    }
    let mut frames = String::from("frame,time_s,files\n");
    let mut pvd = Vec::new();
    for f in &state.frames {
        frames.push_str(&format!(
            "{},{:.9},{}\n",
            f.frame,
            f.time,
            f.files.join(" ")
        ));
        for vtp in f.files.iter().filter(|n| n.ends_with(".vtp")) {
            let part = u32::from(vtp.starts_with("particles/walls_"));
            pvd.push((f.time, part, vtp.clone()));
        }
    }
    output::atomic_write(&dir.join("frames.csv"), frames.as_bytes())?;
    if !pvd.is_empty() {
        output::atomic_write(&dir.join("particles.pvd"), crate::vtk::pvd(&pvd).as_bytes())?;
    }
    Ok(())
}

fn save_checkpoint(
    sim: &dyn Scenario,
    dir: &Path,
    scene_text: &str,
    state: &State,
) -> anyhow::Result<()> {
    let mut progress = state.progress.clone();
    progress.diagnostics_rows = state.diagnostics.len() as u64;
    progress.frames = state.frames.len() as u64;
    // Tables first: a checkpoint never points past what is on disk.
    write_tables(dir, state)?;
    let checkpoint = Checkpoint {
        program_version: env!("CARGO_PKG_VERSION").into(),
        scene_checksum: checkpoint::scene_checksum(scene_text),
        progress,
        snapshot: sim.simulation().snapshot(),
        scene_state: sim.scene_state(),
    };
    output::atomic_write(&dir.join(CHECKPOINT_FILE), &checkpoint::encode(&checkpoint))
}

fn read_diagnostics(dir: &Path, rows: u64) -> anyhow::Result<Vec<DiagnosticsRow>> {
    let path = dir.join("diagnostics.csv");
    let text = fs::read_to_string(&path)
        .map_err(|e| input_error(format!("cannot read {}: {e}", path.display())))?;
    let parsed: Option<Vec<_>> = text
        .lines()
        .skip(1)
        .take(rows as usize)
        .map(DiagnosticsRow::parse)
        .collect();
    match parsed {
        Some(rows_read) if rows_read.len() as u64 == rows => Ok(rows_read),
        _ => Err(input_error(format!(
            "{} does not hold the {rows} rows the checkpoint expects",
            path.display()
        ))),
    }
}

fn read_frames(dir: &Path, frames: u64) -> anyhow::Result<Vec<FrameEntry>> {
    let path = dir.join("frames.csv");
    let text = fs::read_to_string(&path)
        .map_err(|e| input_error(format!("cannot read {}: {e}", path.display())))?;
    let mut entries = Vec::new();
    for line in text.lines().skip(1).take(frames as usize) {
        let mut fields = line.splitn(3, ',');
        let (Some(frame), Some(time), files) = (fields.next(), fields.next(), fields.next()) else {
            break;
        };
        let (Ok(frame), Ok(time)) = (frame.parse(), time.parse()) else {
            break;
        };
        entries.push(FrameEntry {
            frame,
            time,
            files: files
                .unwrap_or("")
                .split_whitespace()
                .map(String::from)
                .collect(),
        });
    }
    if entries.len() as u64 != frames {
        return Err(input_error(format!(
            "{} does not hold the {frames} frames the checkpoint expects",
            path.display()
        )));
    }
    Ok(entries)
}

fn diagnostics_plot(dir: &Path, rows: &[DiagnosticsRow]) -> anyhow::Result<()> {
    let series = |f: fn(&DiagnosticsRow) -> f64| rows.iter().map(|r| (r.time, f(r))).collect();
    let e0 = rows.first().map_or(0.0, |r| r.kinetic + r.potential);
    let panels = [
        Panel {
            title: "Energy (J per metre of depth)".into(),
            x_label: "t (s)".into(),
            y_label: "E - E(first row)".into(),
            series: vec![
                ("kinetic".into(), series(|r| r.kinetic)),
                (
                    "potential".into(),
                    rows.iter()
                        .map(|r| (r.time, r.potential - rows[0].potential))
                        .collect(),
                ),
                (
                    "total".into(),
                    rows.iter()
                        .map(|r| (r.time, r.kinetic + r.potential - e0))
                        .collect(),
                ),
            ],
        },
        Panel {
            title: "Largest density error |rho/rho0 - 1|".into(),
            x_label: "t (s)".into(),
            y_label: "max error".into(),
            series: vec![("max density error".into(), series(|r| r.max_density_error))],
        },
        Panel {
            title: "Time step".into(),
            x_label: "t (s)".into(),
            y_label: "dt (s)".into(),
            series: vec![("dt".into(), series(|r| r.dt))],
        },
    ];
    output::plot_png(&dir.join("diagnostics.png"), &panels, 900, 300)
}

/// animation.gif from the PNG frames (and animation.mp4 through ffmpeg when it is on PATH).
fn animation(dir: &Path, state: &State, fps: f64) -> anyhow::Result<()> {
    use sph_render::image::codecs::gif::{GifEncoder, Repeat};
    use sph_render::image::{self, Delay, imageops};
    let pngs: Vec<&String> = state
        .frames
        .iter()
        .filter_map(|f| f.files.iter().find(|n| n.ends_with(".png")))
        .collect();
    if pngs.is_empty() {
        return Ok(());
    }
    let path = dir.join("animation.gif");
    let temporary = output::temporary_path(&path);
    {
        let file = fs::File::create(&temporary)
            .with_context(|| format!("cannot write {}", temporary.display()))?;
        let mut encoder = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 30);
        encoder.set_repeat(Repeat::Infinite)?;
        let delay = Delay::from_saturating_duration(Duration::from_secs_f64(1.0 / fps.max(1.0)));
        for name in &pngs {
            let frame = image::open(dir.join(name))
                .with_context(|| format!("cannot read frame {name}"))?
                .to_rgba8();
            let width = frame.width().min(640);
            let height = frame.height() * width / frame.width();
            let small = imageops::resize(&frame, width, height, imageops::FilterType::Triangle);
            encoder.encode_frame(image::Frame::from_parts(small, 0, 0, delay))?;
        }
    }
    fs::rename(&temporary, &path)?;
    // Without ffmpeg there is no MP4, and that is fine.
    let _ = mp4(dir, fps);
    Ok(())
}

/// Encodes frames/frame_%05d.png into animation.mp4 if ffmpeg runs; Ok(false) if it is not there.
fn mp4(dir: &Path, fps: f64) -> std::io::Result<bool> {
    let temporary = dir.join(".animation.tmp.mp4");
    let status = std::process::Command::new("ffmpeg")
        .args(["-y", "-loglevel", "error", "-framerate"])
        .arg(format!("{fps}"))
        .arg("-i")
        .arg(dir.join("frames").join("frame_%05d.png"))
        .args([
            "-vf",
            "scale=trunc(iw/2)*2:trunc(ih/2)*2",
            "-pix_fmt",
            "yuv420p",
        ])
        .arg(&temporary)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status();
    match status {
        Ok(s) if s.success() => {
            fs::rename(&temporary, dir.join("animation.mp4"))?;
            Ok(true)
        }
        _ => {
            let _ = fs::remove_file(&temporary);
            Ok(false)
        }
    }
}

fn summary(
    sim: &dyn Scenario,
    file: &SceneFile,
    state: &State,
    renderer: Option<&Renderer>,
) -> serde_json::Value {
    let simulation = sim.simulation();
    let p = &state.progress;
    let counters = simulation.counters();
    let mass = simulation.total_mass();
    let state_checksum = crc32fast::hash(&checkpoint::encode(&Checkpoint {
        program_version: String::new(),
        scene_checksum: 0,
        progress: Progress::default(),
        snapshot: simulation.snapshot(),
        scene_state: sim.scene_state(),
    }));
    let mut map = serde_json::json!({
        "scene": file.kind.title(),
        "particles": {
            "initial": simulation.particles().len() as u64 + counters.removed - counters.created,
            "final": simulation.particles().len(),
            "created": counters.created,
            "removed": counters.removed,
            "wall": simulation.wall_particle_count(),
        },
        "steps": simulation.step_count(),
        "simulated_time_s": simulation.time(),
        "wall_time_s": p.wall_seconds,
        "particle_steps_per_second": particle_steps(&state.diagnostics, simulation) / p.wall_seconds.max(1e-9),
        "dt_s": {
            "min": if p.dt_min.is_finite() { p.dt_min } else { 0.0 },
            "max": p.dt_max,
            "mean": if p.dt_count > 0 { p.dt_sum / p.dt_count as f64 } else { 0.0 },
        },
        "escaped": escaped(sim),
        "density_error": density_error_statistics(&state.diagnostics),
        // Relative to the initial mass plus what the openings added and removed.
        "mass_drift": if p.initial_mass > 0.0 {
            let exchanged = f64::from(simulation.particle_mass()) * (counters.created as f64 - counters.removed as f64);
            (mass - p.initial_mass - exchanged) / p.initial_mass
        } else { 0.0 },
        "frames": state.frames.len(),
        "renderer": renderer.map_or("none".to_string(), Renderer::describe),
        "threads": rayon::current_num_threads(),
        "backend": crate::config::name(&sim.backend()),
        "adapter": sim.adapter(),
        "warnings": simulation.warnings().iter().chain(&state.warnings).collect::<Vec<_>>(),
        "state_checksum": format!("{state_checksum:08x}"),
    });
    if let serde_json::Value::Object(m) = &mut map {
        m.extend(sim.summary());
    }
    map
}

/// The largest density error |ρ/ρ0 − 1| of the diagnostics rows: its
/// maximum, mean and 99th percentile (nearest rank) over the rows.
fn density_error_statistics(rows: &[DiagnosticsRow]) -> serde_json::Value {
    let mut errors: Vec<f64> = rows.iter().map(|r| r.max_density_error).collect();
    if errors.is_empty() {
        return serde_json::json!({ "max": 0.0, "mean": 0.0, "p99": 0.0, "rows": 0 });
    }
    errors.sort_by(f64::total_cmp);
    let n = errors.len();
    let rank = ((0.99 * n as f64).ceil() as usize).clamp(1, n);
    serde_json::json!({
        "max": errors[n - 1],
        "mean": errors.iter().sum::<f64>() / n as f64,
        "p99": errors[rank - 1],
        "rows": n,
    })
}

/// A progress bar on a terminal, a plain line every few seconds otherwise.
struct ProgressDisplay {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
    last: std::cell::Cell<Instant>,
}

impl ProgressDisplay {
    fn new(quiet: bool) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = (!quiet && terminal).then(|| {
            let bar = indicatif::ProgressBar::new(1000);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] [{bar:40.cyan/blue}] {percent:>3}% {msg} (ETA {eta})",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            bar
        });
        Self {
            bar,
            plain: !quiet && !terminal,
            last: std::cell::Cell::new(Instant::now()),
        }
    }

    fn update(&self, sim: &dyn Scenario, end_time: f64, started: Instant, before: f64) {
        let now = Instant::now();
        let interval = if self.bar.is_some() {
            Duration::from_millis(100)
        } else {
            Duration::from_secs(5)
        };
        if now.duration_since(self.last.get()) < interval || !(self.plain || self.bar.is_some()) {
            return;
        }
        self.last.set(now);
        let simulation = sim.simulation();
        let elapsed = before + started.elapsed().as_secs_f64();
        let rate = simulation.step_count() as f64 / elapsed.max(1e-9);
        let message = format!(
            "t = {:.3} s, {} steps, {:.0} steps/s",
            simulation.time(),
            simulation.step_count(),
            rate
        );
        let fraction = sim.fraction(end_time);
        if let Some(bar) = &self.bar {
            bar.set_position((fraction * 1000.0) as u64);
            bar.set_message(message);
        } else {
            let eta = if fraction > 0.0 {
                started.elapsed().as_secs_f64() * (1.0 - fraction) / fraction
            } else {
                0.0
            };
            eprintln!("{:5.1}% {message}, ETA {eta:.0} s", fraction * 100.0);
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn density_error_statistics_are_max_mean_and_the_99th_percentile() {
        let rows: Vec<DiagnosticsRow> = (1..=200)
            .map(|k| DiagnosticsRow {
                time: 0.0,
                dt: 0.0,
                limit: String::new(),
                kinetic: 0.0,
                potential: 0.0,
                max_density_error: f64::from(k) / 1000.0,
                particles: 0,
                created: 0,
                removed: 0,
                escaped: 0,
                divergence_iterations: 0,
                divergence_error: 0.0,
                density_iterations: 0,
                density_error: 0.0,
            })
            .collect();
        let s = density_error_statistics(&rows);
        assert_eq!(s["max"], 0.2);
        assert_eq!(s["p99"], 0.198);
        assert!((s["mean"].as_f64().unwrap() - 0.1005).abs() < 1e-12);
        assert_eq!(density_error_statistics(&[])["max"], 0.0);
    }
}
