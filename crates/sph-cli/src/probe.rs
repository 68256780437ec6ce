//! What `sph check` reports beyond validity: step count, a timed probe of a
//! few steps, the disk use of the outputs, and warnings (a fixed step above
//! the acoustic limit, too few particles across the fluid).

use std::time::{Duration, Instant};

use sph_solver::{FluidParameters, FluidScheme, TimeStep};

use crate::config::{ParticleData, SceneFile, SceneKind};
use crate::run::Scenario;

/// Steps the probe times (fewer if they take longer than [`PROBE_BUDGET`]).
pub const PROBE_STEPS: usize = 20;
/// Wall time the probe may take.
pub const PROBE_BUDGET: Duration = Duration::from_millis(1500);
/// Fewer particles than this across the smallest fluid dimension is warned about.
pub const MIN_PARTICLES_ACROSS: f64 = 10.0;

/// The acoustic (CFL) step limit at rest: `λ_c h / c0`, h = half the support
/// radius, as the solver's adaptive control computes it (λ_c from
/// `fluid.time_step.courant`, 0.4 for a fixed step), capped by `max`.
pub fn acoustic_step(p: &FluidParameters) -> f64 {
    let smoothing = 0.5 * f64::from(p.support_radius());
    let (courant, max) = match p.time_step {
        TimeStep::Adaptive { courant, max, .. } => (f64::from(courant), f64::from(max)),
        TimeStep::Fixed(_) => (0.4, f64::INFINITY),
    };
    (courant * smoothing / f64::from(p.sound_speed)).min(max)
}

/// Simulated SPH time of the run (s): the heart runs `beats` beats of
/// 60/rate s, capped by `run.end_time`.
pub fn simulated_time(file: &SceneFile) -> f64 {
    match &file.kind {
        SceneKind::Heart(h) => (h.beats as f64 * 60.0 / h.rate).min(file.run.end_time),
        _ => file.run.end_time,
    }
}

/// The smallest extent of the liquid (m) and what it is: the scene's own
/// geometry for the built-in kinds, else the particles' bounding box.
pub fn smallest_fluid_dimension(file: &SceneFile, sim: &dyn Scenario) -> (f64, String) {
    let f = |v: f32| f64::from(v);
    let named = |pairs: &[(&str, f64)]| {
        let (name, value) = pairs
            .iter()
            .copied()
            .fold(("", f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        (value, format!("`scene.{name}`"))
    };
    match &file.kind {
        SceneKind::DamBreak(s) => named(&[
            ("column_width", f(s.column_width)),
            ("column_height", f(s.column_height)),
        ]),
        SceneKind::HydrostaticTank(s) => named(&[("width", f(s.width)), ("depth", f(s.depth))]),
        SceneKind::DropIntoPool(s) => {
            let (v, _) = named(&[("depth", f(s.depth))]);
            if 2.0 * f(s.radius) < v {
                (2.0 * f(s.radius), "the drop's diameter".into())
            } else {
                (v, "`scene.depth`".into())
            }
        }
        SceneKind::Sloshing(s) => (
            2.0 * f(s.radius) * f(s.fill),
            "the water depth (2 × `scene.radius` × `scene.fill`)".into(),
        ),
        SceneKind::Piston(s) => {
            named(&[("height", f(s.height)), ("water_length", f(s.water_length))])
        }
        SceneKind::Poiseuille(s) => named(&[("width", f(s.width))]),
        SceneKind::Couette(s) => named(&[("width", f(s.width))]),
        SceneKind::TaylorGreen(_) => (1.0, "the unit square".into()),
        SceneKind::Heart(_) | SceneKind::Custom(_) => {
            let positions = sim.simulation().particles().positions;
            let (mut lo, mut hi) = (glam::Vec2::splat(f32::MAX), glam::Vec2::splat(f32::MIN));
            for p in positions {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
            if positions.is_empty() {
                return (0.0, "the liquid (no particles)".into());
            }
            let dx = f64::from(sim.simulation().parameters().particle_spacing);
            // Particles sit dx/2 inside the liquid's edges.
            let extent = (hi - lo).min_element();
            (
                f64::from(extent) + dx,
                "the liquid's bounding box (its smaller side)".into(),
            )
        }
    }
}

/// The timed probe: steps taken and the mean wall time per step.
pub struct Probe {
    /// Steps taken.
    pub steps: usize,
    /// Wall time per step.
    pub per_step: Duration,
    /// Mean step the solver took (s).
    pub mean_dt: f64,
}

/// Steps `sim` [`PROBE_STEPS`] times (or until [`PROBE_BUDGET`] is spent), timing it.
pub fn probe(sim: &mut dyn Scenario) -> anyhow::Result<Probe> {
    let start = Instant::now();
    let t0 = sim.simulation().time();
    let mut steps = 0;
    while steps < PROBE_STEPS && (steps == 0 || start.elapsed() < PROBE_BUDGET) {
        sim.step()?;
        steps += 1;
    }
    let elapsed = start.elapsed();
    Ok(Probe {
        steps,
        per_step: elapsed / steps.max(1) as u32,
        mean_dt: (sim.simulation().time() - t0) / steps.max(1) as f64,
    })
}

// Measured on a dam break (800 particles, 16 frames of 960 × 540 px, sph
// 0.1): 96 B per particle per .vtp frame, 0.17 B per PNG pixel, 0.1 B per
// GIF pixel, 88 B per diagnostics row, 34 B per particle of checkpoint,
// 420 kB of diagnostics.png.

/// Bytes per particle of a VTK `.vtp` frame (ASCII).
const VTP_BYTES_PER_PARTICLE: f64 = 100.0;
/// Bytes per particle of a CSV frame (6 numbers).
const CSV_BYTES_PER_PARTICLE: f64 = 70.0;
/// Bytes per pixel of a PNG frame (mostly flat background).
const PNG_BYTES_PER_PIXEL: f64 = 0.17;
/// Bytes per pixel of a GIF frame (640 px wide).
const GIF_BYTES_PER_PIXEL: f64 = 0.1;
/// Bytes per diagnostics row.
const DIAGNOSTICS_ROW_BYTES: f64 = 90.0;
/// Bytes per particle of the checkpoint.
const CHECKPOINT_BYTES_PER_PARTICLE: f64 = 40.0;
/// The plots (diagnostics.png; the heart's a few more).
const PLOT_BYTES: f64 = 500e3;

/// Estimated disk use of a run's outputs (bytes), and the number of frames.
pub fn disk_estimate(file: &SceneFile, particles: usize) -> (f64, u64) {
    let out = &file.output;
    let time = simulated_time(file);
    let frames = if out.fps > 0.0 {
        (time * out.fps).floor() as u64 + 1
    } else {
        0
    };
    let n = particles as f64;
    let mut bytes = 0.0;
    let per_frame_particles = match out.particles {
        ParticleData::Vtk => VTP_BYTES_PER_PARTICLE,
        ParticleData::Csv => CSV_BYTES_PER_PARTICLE,
        ParticleData::None => 0.0,
    };
    bytes += frames as f64 * n * per_frame_particles;
    let pixels = f64::from(out.width) * f64::from(out.height);
    if out.frames {
        bytes += frames as f64 * pixels * PNG_BYTES_PER_PIXEL;
    }
    if out.animation {
        let gif_pixels = 640.0 * 640.0 * f64::from(out.height) / f64::from(out.width.max(1));
        bytes += frames as f64 * gif_pixels * GIF_BYTES_PER_PIXEL;
    }
    bytes += time * out.diagnostics_rate * DIAGNOSTICS_ROW_BYTES;
    bytes += n * CHECKPOINT_BYTES_PER_PARTICLE + PLOT_BYTES;
    (bytes, frames)
}

/// "12.3 MiB" and the like.
pub fn human_bytes(bytes: f64) -> String {
    if bytes >= 1024.0 * 1048576.0 {
        format!("{:.1} GiB", bytes / (1024.0 * 1048576.0))
    } else if bytes >= 1048576.0 {
        format!("{:.1} MiB", bytes / 1048576.0)
    } else {
        format!("{:.0} KiB", (bytes / 1024.0).max(1.0))
    }
}

/// "1 min 23 s" and the like.
pub fn human_duration(seconds: f64) -> String {
    if seconds < 1.0 {
        format!("{:.0} ms", seconds * 1e3)
    } else if seconds < 120.0 {
        format!("{seconds:.0} s")
    } else if seconds < 7200.0 {
        format!("{:.0} min", seconds / 60.0)
    } else {
        format!("{:.1} h", seconds / 3600.0)
    }
}

/// The lines `sph check` prints after its first: estimates and warnings.
pub fn report(file: &SceneFile, sim: &mut dyn Scenario) -> Vec<String> {
    let mut lines = Vec::new();
    let p = *sim.simulation().parameters();
    let particles = sim.simulation().particles().len();
    let time = simulated_time(file);
    let acoustic = acoustic_step(&p);
    let dfsph = p.scheme == FluidScheme::Dfsph;
    let probed = probe(sim);
    let (dt, how) = match (p.time_step, &probed) {
        (TimeStep::Fixed(dt), _) => (f64::from(dt), "the fixed step `fluid.time_step.fixed`"),
        // DFSPH steps at the flow's speed, not the sound speed's: the probe's
        // steps say what it takes.
        (TimeStep::Adaptive { .. }, Ok(probe)) if dfsph && probe.mean_dt > 0.0 => (
            probe.mean_dt,
            "DFSPH's mean step over the timed probe (the particle-speed limit λ_c·dx/v and, from rest, the start-up limit √(η·dx/g)); a faster flow shortens it",
        ),
        (TimeStep::Adaptive { .. }, _) => (
            acoustic,
            "the acoustic limit λ_c·h/c0 at rest; the flow's speed and forces can shorten the adaptive step",
        ),
    };
    // Slack for f32 steps (0.01 is 0.0099999998).
    let steps = (time / dt * (1.0 - 1e-6)).ceil();
    lines.push(format!(
        "  steps: about {steps:.0} ({time} s of simulated time / dt = {dt:.3e} s, {how})"
    ));
    match probed {
        Ok(probe) => {
            let per_step = probe.per_step.as_secs_f64();
            lines.push(format!(
                "  wall time: about {} ({} timed probe steps took {:.2} ms each in this build, mean dt {:.3e} s; frames and outputs not included)",
                human_duration(steps * per_step),
                probe.steps,
                per_step * 1e3,
                probe.mean_dt
            ));
        }
        Err(e) => lines.push(format!(
            "warning: the timed probe of {PROBE_STEPS} steps failed: {e:#}"
        )),
    }
    let (bytes, frames) = disk_estimate(file, particles);
    lines.push(format!(
        "  disk: about {} ({frames} frames of {} × {} px, particle data `{}`, diagnostics, plots, checkpoint)",
        human_bytes(bytes),
        file.output.width,
        file.output.height,
        crate::config::name(&file.output.particles)
    ));
    // DFSPH has no sound speed to outrun.
    if let TimeStep::Fixed(fixed) = p.time_step
        && f64::from(fixed) > acoustic
        && !dfsph
    {
        lines.push(format!(
            "warning: `fluid.time_step.fixed` = {fixed} s is above the acoustic limit {acoustic:.3e} s (λ_c = 0.4, h = {} m, c0 = {} m/s): the run is likely to blow up",
            0.5 * p.support_radius(),
            p.sound_speed
        ));
    }
    if let SceneKind::Heart(heart) = &file.kind {
        // The spacing is refused outside its validated range when the scene
        // loads; other h/dx and c0 than the defaults are the user's choice.
        let defaults = sph_heart::sph::SphParameters {
            particle_spacing: f64::from(p.particle_spacing),
            ..Default::default()
        };
        let (ratio, c0) = (defaults.support_ratio(), defaults.sound_speed);
        if (f64::from(p.support_ratio) - ratio).abs() > 1e-6
            || (f64::from(p.sound_speed) - c0).abs() > 1e-6
        {
            lines.push(format!(
                "warning: the heart's SPH blood is validated at h/dx = {ratio} and c0 = {c0} m/s (largest density error under 3 % over a beat, docs/heart.md §7); this run uses h/dx = {} and c0 = {} m/s",
                p.support_ratio, p.sound_speed
            ));
        }
        // The spacing range is measured at the default viscosity; at the
        // range's lower end the coarsest spacings are noisier.
        let (nu, default_nu) = (heart.blood.viscosity, defaults.kinematic_viscosity);
        if nu < default_nu * (1.0 - 1e-6) && f64::from(p.particle_spacing) > 1.2e-3 * (1.0 + 1e-6) {
            lines.push(format!(
                "warning: `heart.blood.viscosity` = {nu} m²/s below the default {default_nu:e} at dx = {} m: 1e-5 at 1.5 mm reached a largest density error of 3.35 % (target 3 %; 2.6 % at 1.2 mm, docs/heart.md §11)",
                p.particle_spacing
            ));
        }
    }
    let (extent, what) = smallest_fluid_dimension(file, sim);
    let across = extent / f64::from(p.particle_spacing);
    // 1 m / 0.1 m in f32 is 9.99999…: compare with a little slack.
    if across < MIN_PARTICLES_ACROSS - 1e-3 {
        lines.push(format!(
            "warning: very low resolution: {across:.1} particles across {what} ({extent} m at dx = {} m); at least {MIN_PARTICLES_ACROSS} are needed for a meaningful flow",
            p.particle_spacing
        ));
    }
    lines
}
