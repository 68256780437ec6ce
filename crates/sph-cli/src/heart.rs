//! The heart scene in the runner: [`sph_heart::HeartSimulation`] driven beat
//! by beat, with its own outputs — `timeseries.csv`, `beats.csv`,
//! `activation.csv`, the PV loop, a Wiggers diagram and the activation map —
//! and the wall coloured by membrane potential in every frame.

use std::path::Path;

use glam::Vec2;
use serde::{Deserialize, Serialize};
use sph_heart::sph::{HeartSnapshot, HeartState};
use sph_heart::units::{to_ml, to_mmhg};
use sph_heart::{HeartError, HeartParameters, HeartSimulation, SphParameters};
use sph_render::{Range, Rect};
use sph_solver::{Simulation, StepStats};

use crate::checkpoint::{Checkpoint, SceneState};
use crate::config::{
    ColorBy, ColormapName, FluidSection, HeartScene, OutputSection, SceneFile, input_error,
};
use crate::output::{self, Panel};
use crate::render::{Frame, Renderer};
use crate::run::Scenario;

/// Top of the speed colour range of heart frames (m/s): the mitral and
/// aortic jets reach about 2 m/s.
const JET_SPEED: f32 = 2.0;

/// The heart as a [`Scenario`].
pub struct Heart {
    heart: HeartSimulation,
    beats: usize,
    /// The heart rate (bpm), for the progress fraction.
    rate: f64,
    /// The flow at the largest aortic outflow so far (peak ejection).
    peak: Option<Capture>,
    /// The flow at the largest mitral inflow so far (peak filling).
    filling: Option<Capture>,
    /// The flow at the last mitral closure (end-diastole).
    end_diastole: Option<Capture>,
    /// Whether the mitral valve was open after the last step.
    mitral_open: bool,
}

/// Particle fields at one instant, for the flow snapshots.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct FlowSnapshot {
    time: f64,
    /// The flow (m³/s) that chose this instant.
    flow: f64,
    positions: Vec<Vec2>,
    speed: Vec<f32>,
    vorticity: Vec<f32>,
    pressure_mmhg: Vec<f32>,
    walls: Vec<(Vec<Vec2>, bool)>,
}

/// A [`FlowSnapshot`] as the run takes it: everything but the vorticity,
/// which needs a neighbour search of its own, with the velocities and
/// densities it is computed from. While the flow rises the run takes one
/// every step and keeps only the last, so the vorticity is computed when the
/// snapshot is read ([`Heart::completed`]: a checkpoint, the summary, the
/// PNGs), from the same state, to the same bits.
#[derive(Clone, Debug, Default)]
struct Capture {
    /// The snapshot; its vorticity is empty while `pending` holds the state.
    snapshot: FlowSnapshot,
    /// The velocities and densities of the instant, until the vorticity is
    /// computed (`None` for a snapshot read back from a checkpoint).
    pending: Option<(Vec<Vec2>, Vec<f32>)>,
}

impl Capture {
    fn done(snapshot: FlowSnapshot) -> Self {
        Self {
            snapshot,
            pending: None,
        }
    }
}

impl Heart {
    /// Builds the coupled simulation (runs the 0-D warm-up beats first).
    pub fn new(scene: &HeartScene, file: &SceneFile) -> anyhow::Result<Self> {
        let sph = sph_parameters(scene, file)?;
        let parameters = heart_parameters(scene)?;
        let heart = HeartSimulation::new(parameters, sph).map_err(heart_error)?;
        Ok(Self {
            beats: scene.beats,
            rate: scene.rate,
            mitral_open: heart.model().valves_open().0,
            heart,
            peak: None,
            filling: None,
            end_diastole: None,
        })
    }

    /// The simulation of a checkpoint written by a run of the same scene,
    /// continued from there: the scene is rebuilt around the saved state, with
    /// no warm-up, fill, relaxation or replay.
    pub fn resume(
        scene: &HeartScene,
        file: &SceneFile,
        checkpoint: &Checkpoint,
    ) -> anyhow::Result<Self> {
        let sph = sph_parameters(scene, file)?;
        let (heart, flows) = resume_simulation(heart_parameters(scene)?, sph, checkpoint)?;
        Ok(Self {
            heart,
            beats: scene.beats,
            rate: scene.rate,
            peak: flows.peak.map(Capture::done),
            filling: flows.filling.map(Capture::done),
            end_diastole: flows.end_diastole.map(Capture::done),
            mitral_open: flows.mitral_open,
        })
    }
}

/// The heart's state in a checkpoint beyond the solver's
/// ([`Checkpoint::snapshot`]): the coupled run's [`HeartState`] and the
/// runner's flow snapshots for the PNGs written at the end.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeartCheckpoint {
    heart: HeartState,
    peak: Option<FlowSnapshot>,
    filling: Option<FlowSnapshot>,
    end_diastole: Option<FlowSnapshot>,
    mitral_open: bool,
}

/// The heart's [`HeartParameters`] from the scene's physiology (rate,
/// `[heart.circulation]`, `[heart.electro]`, `[heart.geometry]`; the ranges
/// were checked with the file), after the 0-D model check of
/// [`sph_heart::Physiology::check_model`].
fn heart_parameters(scene: &HeartScene) -> anyhow::Result<HeartParameters> {
    let physiology = scene.physiology();
    let parameters = physiology.parameters().map_err(heart_error)?;
    physiology
        .check_model()
        .map_err(|e| input_error(format!("invalid heart scene: {e}")))?;
    Ok(parameters)
}

/// The heart's [`SphParameters`] from the scene file (its `fluid.dx`,
/// `fluid.support_ratio`, `fluid.sound_speed` and `fluid.scheme`, checked
/// under their names).
fn sph_parameters(scene: &HeartScene, file: &SceneFile) -> anyhow::Result<SphParameters> {
    reject_unused_fluid_fields(&file.fluid)?;
    let defaults = SphParameters::default();
    let fluid = &file.fluid;
    // The heart's own ranges, under the names the user wrote.
    if let Some(ratio) = fluid.support_ratio {
        crate::config::within("fluid.support_ratio", ratio.into(), 1.5, 4.0)?;
    }
    if let Some(c0) = fluid.sound_speed {
        crate::config::positive("fluid.sound_speed", c0.into())?;
    }
    let sound_speed = fluid.sound_speed.map_or(defaults.sound_speed, f64::from);
    Ok(SphParameters {
        particle_spacing: fluid.dx.map_or(defaults.particle_spacing, f64::from),
        support_ratio: fluid.support_ratio.map(f64::from),
        sound_speed,
        // The time step's speed allowance keeps its ratio to c0 (1/10).
        expected_speed: defaults.expected_speed * sound_speed / defaults.sound_speed,
        warmup_beats: scene.warmup_beats,
        kinematic_viscosity: scene.blood.viscosity,
        scheme: fluid.scheme.unwrap_or(defaults.scheme),
        ..defaults
    })
}

/// A heart error as an input error of the scene.
fn heart_error(e: HeartError) -> anyhow::Error {
    input_error(match &e {
        HeartError::Solver(solver) => format!(
            "invalid heart scene: SPH solver: {}",
            crate::scenes::solver_message(solver)
        ),
        other => format!("invalid heart scene: {other}"),
    })
}

/// The coupled run and the runner's flow snapshots of `checkpoint`.
fn resume_simulation(
    heart: HeartParameters,
    sph: SphParameters,
    checkpoint: &Checkpoint,
) -> anyhow::Result<(HeartSimulation, HeartCheckpoint)> {
    let Some(SceneState::Heart(state)) = &checkpoint.scene_state else {
        return Err(input_error(
            "the checkpoint holds no heart state (it was not written by a heart run)",
        ));
    };
    let snapshot = HeartSnapshot {
        solver: checkpoint.snapshot.clone(),
        heart: state.heart.clone(),
    };
    let simulation = HeartSimulation::resume(heart, sph, &snapshot).map_err(heart_error)?;
    Ok((simulation, (**state).clone()))
}

/// The particle fields of `heart` now, the vorticity left pending, written
/// over the capture in `slot` (its buffers reused).
fn capture(heart: &HeartSimulation, flow: f64, slot: &mut Option<Capture>) {
    let solver = heart.solver();
    let particles = solver.particles();
    let c = slot.get_or_insert_with(Capture::default);
    let s = &mut c.snapshot;
    s.time = solver.time();
    s.flow = flow;
    s.positions.clear();
    s.positions.extend_from_slice(particles.positions());
    s.speed.clear();
    s.speed
        .extend(particles.velocities().iter().map(|v| v.length()));
    s.vorticity.clear();
    s.pressure_mmhg.clear();
    s.pressure_mmhg.extend(
        heart
            .reported_pressures()
            .iter()
            .map(|p| to_mmhg(*p) as f32),
    );
    let walls = solver.boundaries().walls();
    s.walls.resize_with(walls.len(), Default::default);
    for (out, wall) in s.walls.iter_mut().zip(walls) {
        out.0.clear();
        out.0.extend_from_slice(wall.vertices());
        out.1 = wall.is_closed();
    }
    let (velocities, densities) = c.pending.get_or_insert_with(Default::default);
    velocities.clear();
    velocities.extend_from_slice(particles.velocities());
    densities.clear();
    densities.extend_from_slice(particles.densities());
}

/// Whether `flow` (> 0) beats the capture in `slot`: the peak so far.
fn is_peak(slot: &Option<Capture>, flow: f64) -> bool {
    flow > 0.0 && slot.as_ref().is_none_or(|p| flow > p.snapshot.flow)
}

impl Heart {
    /// The SPH checks of docs/heart.md §7 on the run so far, as the
    /// validation judges them (the density target is its scheme's).
    fn sph_checks(&self) -> Vec<sph_heart::validation::Check> {
        let s = &self.heart;
        let elapsed = s.model().time() - s.start_time();
        sph_heart::sph::checks_of(s, s.sph_parameters().start_offset, elapsed)
    }

    /// The whole snapshot of `capture`: its pending vorticity computed, as
    /// [`Solver::vorticity`](sph_solver::Solver::vorticity) computed it at
    /// the instant of the capture.
    fn completed(&self, capture: &Capture) -> FlowSnapshot {
        let mut snapshot = capture.snapshot.clone();
        if let Some((velocities, densities)) = &capture.pending {
            snapshot.vorticity =
                self.heart
                    .solver()
                    .vorticity_of(&snapshot.positions, velocities, densities);
        }
        snapshot
    }

    /// `snapshot_{speed,vorticity,pressure}.png` at peak ejection, and the
    /// same as `snapshot_filling_*.png` (peak mitral inflow) and
    /// `snapshot_end_diastole_*.png` (the last mitral closure), where the run
    /// reached those instants.
    fn write_snapshots(&self, dir: &Path) -> anyhow::Result<()> {
        let mut renderer = Renderer::Cpu(sph_render::CpuRenderer::new());
        for (prefix, snapshot) in [
            ("snapshot_", &self.peak),
            ("snapshot_filling_", &self.filling),
            ("snapshot_end_diastole_", &self.end_diastole),
        ] {
            if let Some(capture) = snapshot {
                self.write_snapshot(&mut renderer, dir, prefix, &self.completed(capture))?;
            }
        }
        Ok(())
    }

    fn write_snapshot(
        &self,
        renderer: &mut Renderer,
        dir: &Path,
        prefix: &str,
        peak: &FlowSnapshot,
    ) -> anyhow::Result<()> {
        for (name, scalars, range, colormap, quantity) in [
            (
                "speed",
                &peak.speed,
                Range::Fixed {
                    min: 0.0,
                    max: JET_SPEED,
                },
                ColormapName::Viridis,
                "speed m/s",
            ),
            (
                "vorticity",
                &peak.vorticity,
                Range::Symmetric,
                ColormapName::Coolwarm,
                "vorticity 1/s",
            ),
            (
                "pressure",
                &peak.pressure_mmhg,
                Range::Auto,
                ColormapName::Plasma,
                "pressure mmHg",
            ),
        ] {
            let frame = Frame {
                world: self.world(),
                positions: &peak.positions,
                scalars: Some(scalars),
                range,
                quantity,
                walls: peak.walls.clone(),
                wall_scalars: Vec::new(),
                time: peak.time,
                spacing: self.heart.solver().parameters().particle_spacing,
            };
            let style = OutputSection {
                width: 600,
                height: 800,
                colormap,
                ..OutputSection::default()
            };
            let image = renderer.draw(&frame, &style)?;
            let mut png = Vec::new();
            image.write_to(
                &mut std::io::Cursor::new(&mut png),
                sph_render::image::ImageFormat::Png,
            )?;
            let file = format!("{prefix}{name}.png");
            output::atomic_write(&dir.join(&file), &png)?;
        }
        Ok(())
    }
}

/// The heart takes its blood properties from docs/heart.md; only `fluid.dx`,
/// `fluid.support_ratio`, `fluid.sound_speed` and `fluid.scheme` are read.
fn reject_unused_fluid_fields(fluid: &FluidSection) -> anyhow::Result<()> {
    let unused = FluidSection {
        dx: None,
        support_ratio: None,
        sound_speed: None,
        scheme: None,
        ..fluid.clone()
    };
    if unused != FluidSection::default() {
        return Err(input_error(
            "the heart scene reads only `fluid.dx`, `fluid.support_ratio`, `fluid.sound_speed` and `fluid.scheme` (`wcsph`, the default, or `dfsph`) from [fluid] (blood: ρ0 = 1060 kg/m³, its viscosity is `heart.blood.viscosity`, default ν = 2e-5 m²/s; defaults dx = 1e-3 m, h/dx = 3 (at most 3 mm, at least 2 dx), c0 = 15 m/s, see docs/validation.md); remove the other [fluid] fields",
        ));
    }
    Ok(())
}

/// The heart drives its walls, valve holds and inflows itself, so it keeps
/// the concrete CPU [`Solver`](sph_solver::Solver) (through
/// [`HeartSimulation::solver`]); the run loop sees it as a [`Simulation`].
impl Scenario for Heart {
    fn simulation(&self) -> &dyn Simulation {
        self.heart.solver()
    }

    fn step(&mut self) -> anyhow::Result<StepStats> {
        let stats = self.heart.step()?;
        let (mitral_flow, aortic_flow) = self.heart.model().last_flows();
        if is_peak(&self.peak, aortic_flow) {
            capture(&self.heart, aortic_flow, &mut self.peak);
        }
        if is_peak(&self.filling, mitral_flow) {
            capture(&self.heart, mitral_flow, &mut self.filling);
        }
        let mitral_open = self.heart.model().valves_open().0;
        if self.mitral_open && !mitral_open {
            capture(&self.heart, 0.0, &mut self.end_diastole);
        }
        self.mitral_open = mitral_open;
        Ok(stats)
    }

    /// After `heart.beats` beats, or at `run.end_time` of SPH time if that comes first.
    fn finished(&self, end_time: f64) -> bool {
        self.heart.beats().len() >= self.beats || self.heart.solver().time() >= end_time
    }

    fn fraction(&self, _end_time: f64) -> f64 {
        let period = 60.0 / self.rate;
        let elapsed = self.heart.model().time() - self.heart.start_time();
        (elapsed / (period * self.beats as f64)).clamp(0.0, 0.999)
    }

    fn world(&self) -> Rect {
        let polygon = self.heart.container_polygon();
        let (mut min, mut max) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
        for p in &polygon {
            min = min.min(p.as_vec2());
            max = max.max(p.as_vec2());
        }
        let margin = 0.08 * (max - min).max_element();
        Rect::new(min - margin, max + margin)
    }

    fn domain(&self) -> (Vec2, Vec2) {
        (Vec2::splat(-1.0), Vec2::splat(1.0))
    }

    fn range(&self, field: ColorBy) -> Range {
        match field {
            ColorBy::Speed => Range::Fixed {
                min: 0.0,
                max: JET_SPEED,
            },
            ColorBy::Density | ColorBy::Pressure | ColorBy::Vorticity | ColorBy::None => {
                Range::Auto
            }
        }
    }

    /// The whole heart comes back from the checkpoint ([`HeartCheckpoint`]):
    /// nothing is replayed.
    fn restore(&mut self, checkpoint: &Checkpoint) -> anyhow::Result<()> {
        let heart = *self.heart.model().parameters();
        let sph = *self.heart.sph_parameters();
        let (simulation, flows) = resume_simulation(heart, sph, checkpoint)?;
        self.heart = simulation;
        self.peak = flows.peak.map(Capture::done);
        self.filling = flows.filling.map(Capture::done);
        self.end_diastole = flows.end_diastole.map(Capture::done);
        self.mitral_open = flows.mitral_open;
        Ok(())
    }

    fn scene_state(&self) -> Option<SceneState> {
        Some(SceneState::Heart(Box::new(HeartCheckpoint {
            heart: self.heart.state(),
            peak: self.peak.as_ref().map(|c| self.completed(c)),
            filling: self.filling.as_ref().map(|c| self.completed(c)),
            end_diastole: self.end_diastole.as_ref().map(|c| self.completed(c)),
            mitral_open: self.mitral_open,
        })))
    }

    fn wall_scalars(&self) -> Vec<Option<Vec<f32>>> {
        let v = self.heart.model().electro().cable().v();
        let walls = self.heart.solver().boundaries().walls().len();
        let mut scalars = vec![None; walls];
        if let (Some(first), Some(last)) = (v.first(), v.last()) {
            let mut wall: Vec<f32> = Vec::with_capacity(v.len() + 2);
            wall.push(*first as f32);
            wall.extend(v.iter().map(|x| *x as f32));
            wall.push(*last as f32);
            let ventricle = self.heart.handles().ventricle;
            let vertices = self.heart.solver().boundaries().walls()[ventricle]
                .vertices()
                .len();
            if wall.len() == vertices {
                scalars[ventricle] = Some(wall);
            }
        }
        scalars
    }

    fn finish(&self, dir: &Path) -> anyhow::Result<()> {
        let s = &self.heart;
        for check in self.sph_checks().iter().filter(|c| !c.passed) {
            eprintln!(
                "warning: the heart's check failed: {} = {} (allowed {}; {}, docs/heart.md §7)",
                check.name,
                check.value,
                check.reference,
                s.solver().scheme_name()
            );
        }
        output::atomic_write(&dir.join("timeseries.csv"), s.timeseries_csv().as_bytes())?;
        output::atomic_write(&dir.join("beats.csv"), s.beats_csv().as_bytes())?;
        output::atomic_write(
            &dir.join("activation.csv"),
            s.model().activation_map_csv().as_bytes(),
        )?;
        let samples = s.samples();
        let (mmhg, ml) = (to_mmhg, to_ml);
        output::plot_png(
            &dir.join("pv_loop.png"),
            &[Panel {
                title: "Pressure-volume loop (SPH beats)".into(),
                x_label: "LV volume (mL)".into(),
                y_label: "LV pressure (mmHg)".into(),
                series: vec![(
                    "P_LV(V)".into(),
                    samples
                        .iter()
                        .map(|x| (ml(x.volume), mmhg(x.p_lv)))
                        .collect(),
                )],
            }],
            700,
            600,
        )?;
        let t = |x: &sph_heart::SphSample| x.time;
        output::plot_png(
            &dir.join("wiggers.png"),
            &[
                Panel {
                    title: "Wiggers diagram: pressures".into(),
                    x_label: "t (s)".into(),
                    y_label: "mmHg".into(),
                    series: vec![
                        (
                            "left ventricle".into(),
                            samples.iter().map(|x| (t(x), mmhg(x.p_lv))).collect(),
                        ),
                        (
                            "aorta".into(),
                            samples.iter().map(|x| (t(x), mmhg(x.p_ao))).collect(),
                        ),
                    ],
                },
                Panel {
                    title: "LV volume (0-D model)".into(),
                    x_label: "t (s)".into(),
                    y_label: "mL".into(),
                    series: vec![(
                        "volume".into(),
                        samples.iter().map(|x| (t(x), ml(x.volume))).collect(),
                    )],
                },
                Panel {
                    title: "Cavity area: prescribed wall against SPH blood".into(),
                    x_label: "t (s)".into(),
                    y_label: "cm2".into(),
                    series: vec![
                        (
                            "wall (area-length rule)".into(),
                            samples.iter().map(|x| (t(x), x.area * 1e4)).collect(),
                        ),
                        (
                            "SPH blood (particles x dx^2 - fill offset)".into(),
                            samples
                                .iter()
                                .map(|x| (t(x), (x.sph_area - s.fill_offset()) * 1e4))
                                .collect(),
                        ),
                    ],
                },
                Panel {
                    title: "Valve flows".into(),
                    x_label: "t (s)".into(),
                    y_label: "mL/s".into(),
                    series: vec![
                        (
                            "mitral".into(),
                            samples.iter().map(|x| (t(x), ml(x.flows.0))).collect(),
                        ),
                        (
                            "aortic".into(),
                            samples.iter().map(|x| (t(x), ml(x.flows.1))).collect(),
                        ),
                    ],
                },
                Panel {
                    title: "Excitation".into(),
                    x_label: "t (s)".into(),
                    y_label: "v_SA, e".into(),
                    series: vec![
                        (
                            "SA potential v".into(),
                            samples.iter().map(|x| (t(x), x.v_sa)).collect(),
                        ),
                        (
                            "mean activation e".into(),
                            samples.iter().map(|x| (t(x), x.activation)).collect(),
                        ),
                    ],
                },
            ],
            900,
            220,
        )?;
        let model = s.model();
        self.write_snapshots(dir)?;
        if let Some(beat) = model.beats().last() {
            let geometry = model.geometry();
            let arc = |k: usize| geometry.node_arc(k) * 100.0;
            output::plot_png(
                &dir.join("activation.png"),
                &[Panel {
                    title: format!("Activation map along the wall (beat {})", beat.index),
                    x_label: "arc length from the left hinge (cm)".into(),
                    y_label: "ms".into(),
                    series: vec![
                        (
                            "activation time".into(),
                            beat.activation_ms
                                .iter()
                                .enumerate()
                                .map(|(k, t)| (arc(k), *t))
                                .collect(),
                        ),
                        (
                            "action potential duration".into(),
                            beat.apd_ms
                                .iter()
                                .enumerate()
                                .map(|(k, t)| (arc(k), *t))
                                .collect(),
                        ),
                    ],
                }],
                900,
                500,
            )?;
        }
        Ok(())
    }

    fn summary(&self) -> serde_json::Map<String, serde_json::Value> {
        let s = &self.heart;
        let beats: Vec<serde_json::Value> = s
            .beats()
            .iter()
            .map(|b| {
                serde_json::json!({
                    "beat": b.index,
                    "hr_bpm": b.hr_bpm,
                    "edv_ml": b.edv_ml,
                    "esv_ml": b.esv_ml,
                    "sv_ml": b.sv_ml,
                    "ef": b.ef,
                    "plv_max_mmhg": b.plv_max_mmhg,
                    "pao_sys_mmhg": b.pao_sys_mmhg,
                    "pao_dia_mmhg": b.pao_dia_mmhg,
                })
            })
            .collect();
        let mut map = serde_json::Map::new();
        map.insert("beats".into(), beats.into());
        map.insert(
            "heart_checks".into(),
            serde_json::json!({
                "bookkeeping_exact": s.bookkeeping_exact(),
                "worst_leak": s.worst_leak(),
                "worst_area_tracking": s.worst_area_tracking(),
                "max_density_error": s.max_density_error(),
                "failed": self
                    .sph_checks()
                    .iter()
                    .filter(|c| !c.passed)
                    .map(|c| c.name.clone())
                    .collect::<Vec<_>>(),
                "density_error_p99": s.density_error_quantile(0.99),
                "steps_with_density_error_at_least_3_percent": s
                    .step_density_errors()
                    .iter()
                    .filter(|e| **e >= 0.03)
                    .count(),
                "closed_port_crossings": s.closed_port_crossings(),
                "min_hinge_clearance_m": s.min_hinge_clearance(),
            }),
        );
        map
    }
}
