//! `sph view`: the scene live in a window (winit + the wgpu renderer).
//!
//! Keys: `space` pause/run, `s` or `→` one step (while paused), `r` reset,
//! `c` next colour field, `m` points/surface, `q` or `Esc` quit. Drag with
//! the left mouse button to push the liquid.
//!
//! `--backend gpu` steps the scene with `sph-gpu` on the renderer's own
//! device and draws straight from the simulation's buffers: nothing is read
//! back per frame except for the vorticity colouring (computed on the CPU
//! from a readback) and a drag (which edits the velocities on the CPU).
//! `--backend auto` takes the GPU on a real (not software) adapter for the
//! scenes it can run, else the CPU. The heart is CPU-only.
//!
//! The window's title shows the frame rate and the ratio of simulated to
//! wall time over the last half second ([`RateMeter`]).
//!
//! The adapter is chosen for the window's surface
//! ([`GpuContext::for_window`]): the window first, then an adapter that can
//! present to it, GL alone as a second try, and an error naming what to
//! install when none can.
//!
//! The key handling, the rate meter, the title and the pointer-to-push
//! arithmetic are plain data ([`Controls`], [`RateMeter`], [`push_velocity`])
//! with tests, and so is a frame without the window ([`ViewSim`]: stepping
//! within a budget and drawing into any texture); the window and surface
//! plumbing around them needs a display and a GPU adapter (lavapipe does).

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use glam::Vec2;
use sph_gpu::GpuSolver;
use sph_render::{
    Camera, DeviceParticles, DeviceScalar, GpuContext, GpuOptions, GpuRenderer, Range, Rect, Scene,
    Style, Wall, wgpu,
};
use sph_solver::{Simulation, Solver};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use crate::config::{self, ColorBy, ColormapName, DrawMode, SceneFile, SceneKind, input_error};
use crate::run::{Scenario, SceneMeta, scalar_field};
use crate::scenes;

/// Where `sph view` simulates (`--backend`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Backend {
    /// The CPU solver.
    #[default]
    Cpu,
    /// `sph-gpu` on the window's device, drawn from its buffers.
    Gpu,
    /// The GPU on a real (not software) adapter for a scene it can run, else the CPU.
    Auto,
}

/// What a key does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Pause or run.
    TogglePause,
    /// One step (while paused).
    Step,
    /// Back to the initial state.
    Reset,
    /// Next colour field.
    NextField,
    /// Points ↔ surface.
    ToggleSurface,
    /// Close the window.
    Quit,
}

/// The action of a key, by its logical name (`" "`, `"s"`, `"ArrowRight"`, …).
pub fn action_for(key: &str) -> Option<Action> {
    match key {
        " " | "Space" => Some(Action::TogglePause),
        "s" | "S" | "ArrowRight" => Some(Action::Step),
        "r" | "R" => Some(Action::Reset),
        "c" | "C" => Some(Action::NextField),
        "m" | "M" => Some(Action::ToggleSurface),
        "q" | "Q" | "Escape" => Some(Action::Quit),
        _ => None,
    }
}

/// The viewer's state besides the simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct Controls {
    /// Stepping stopped.
    pub paused: bool,
    /// The colour field (`c` steps through [`ColorBy`] in order).
    pub field: ColorBy,
    /// Liquid-surface look instead of discs.
    pub surface: bool,
    /// Steps requested while paused.
    pub pending_steps: u32,
    /// A reset was asked for.
    pub reset: bool,
    /// The window should close.
    pub quit: bool,
}

impl Controls {
    /// Running, coloured by the scene's `output.color_by`.
    pub fn new(file: &SceneFile) -> Self {
        Self {
            paused: false,
            field: file.output.color_by,
            surface: file.output.mode == DrawMode::Surface,
            pending_steps: 0,
            reset: false,
            quit: false,
        }
    }

    /// Applies `action`.
    pub fn apply(&mut self, action: Action) {
        match action {
            Action::TogglePause => self.paused = !self.paused,
            Action::Step => {
                self.paused = true;
                self.pending_steps += 1;
            }
            Action::Reset => self.reset = true,
            Action::NextField => self.field = self.field.next(),
            Action::ToggleSurface => self.surface = !self.surface,
            Action::Quit => self.quit = true,
        }
    }

    /// The current colour field.
    pub fn field(&self) -> ColorBy {
        self.field
    }
}

/// The velocity change a drag gives the liquid under the pointer: half the
/// pointer's world speed, at most `limit` (m/s).
pub fn push_velocity(from: Vec2, to: Vec2, seconds: f32, limit: f32) -> Vec2 {
    if seconds <= 0.0 {
        return Vec2::ZERO;
    }
    (0.5 * (to - from) / seconds).clamp_length_max(limit)
}

/// The span the frame rate and the simulated-to-wall ratio are measured over.
pub const RATE_WINDOW: Duration = Duration::from_millis(500);

/// Wall time a frame may spend stepping.
const STEP_BUDGET: Duration = Duration::from_millis(12);

/// Most simulated time a frame may add (after a stall, the view does not
/// try to catch up more than this).
const MAX_FRAME_SECONDS: f64 = 0.1;

/// The frame rate and the ratio of simulated to wall time, each over the
/// last [`RATE_WINDOW`] (at least) of frames.
#[derive(Clone, Debug, PartialEq)]
pub struct RateMeter {
    since: Instant,
    sim_since: f64,
    frames: u32,
    /// Frames per second over the last window (0 before the first ends).
    pub fps: f64,
    /// Simulated seconds per wall second over the last window.
    pub ratio: f64,
}

impl RateMeter {
    /// A meter whose first window starts at `now`, the simulation at `sim_time`.
    pub fn new(now: Instant, sim_time: f64) -> Self {
        Self {
            since: now,
            sim_since: sim_time,
            frames: 0,
            fps: 0.0,
            ratio: 0.0,
        }
    }

    /// Counts a frame shown at `now` with the simulation at `sim_time`; at
    /// the end of a window, updates the rates.
    pub fn frame(&mut self, now: Instant, sim_time: f64) {
        self.frames += 1;
        let wall = now.saturating_duration_since(self.since);
        if wall >= RATE_WINDOW {
            let seconds = wall.as_secs_f64();
            self.fps = f64::from(self.frames) / seconds;
            self.ratio = ((sim_time - self.sim_since) / seconds).max(0.0);
            self.since = now;
            self.sim_since = sim_time;
            self.frames = 0;
        }
    }

    /// Starts a new window at `now` (after a reset, whose simulated time
    /// jumps back), keeping the rates shown until it ends.
    pub fn restart(&mut self, now: Instant, sim_time: f64) {
        self.since = now;
        self.sim_since = sim_time;
        self.frames = 0;
    }
}

/// The ratio of simulated to wall time with two significant digits:
/// `0.051× real time`, `1.0× real time`, `12× real time`.
pub fn real_time(ratio: f64) -> String {
    let digits = if ratio > 0.0 && ratio.is_finite() {
        (1 - ratio.log10().floor() as i64).clamp(0, 4) as usize
    } else {
        0
    };
    format!("{ratio:.digits$}× real time")
}

/// The window's title: scene, where it is simulated, time, frame rate, the
/// ratio to real time, state and the keys.
pub fn title(scene: &str, sim: &str, time: f64, meter: &RateMeter, controls: &Controls) -> String {
    let field = controls.field();
    let readback = if sim.starts_with("GPU") && field == ColorBy::Vorticity {
        " (read back)"
    } else {
        ""
    };
    format!(
        "sph view — {scene} — {sim} — t = {time:.3} s — {:.0} fps — {} — {} — [space] {} [s] step [r] reset [c] {}{readback} [m] {} [drag] push [q] quit",
        meter.fps,
        real_time(meter.ratio),
        if controls.paused { "paused" } else { "running" },
        if controls.paused { "run" } else { "pause" },
        config::name(&field),
        config::name(if controls.surface {
            &DrawMode::Points
        } else {
            &DrawMode::Surface
        }),
    )
}

/// The format to draw into a window with: the window's own first choice
/// among those the renderer draws (8-bit RGBA or BGRA, unorm or sRGB).
pub fn pick_format(formats: &[wgpu::TextureFormat]) -> Option<wgpu::TextureFormat> {
    use wgpu::TextureFormat as F;
    formats.iter().copied().find(|f| {
        matches!(
            f,
            F::Bgra8UnormSrgb | F::Rgba8UnormSrgb | F::Bgra8Unorm | F::Rgba8Unorm
        )
    })
}

/// The CPU solver of a plain scene, for `sph-gpu` to copy (its errors as
/// `Plain::new`'s: input errors named by their scene-file paths).
fn plain_solver(file: &SceneFile) -> anyhow::Result<(Solver, SceneMeta)> {
    let scene = scenes::build(file)?;
    let meta = SceneMeta::of(&scene);
    let solver = Solver::new(scene)
        .map_err(|e| input_error(format!("invalid scene: {}", scenes::solver_message(&e))))?;
    Ok((solver, meta))
}

/// `sph-gpu` stepping a plain scene on the renderer's device.
pub struct GpuSim {
    gpu: GpuSolver,
    meta: SceneMeta,
    /// Wall seconds per step, from the last batches.
    seconds_per_step: Option<f64>,
    /// The last step's dt (s).
    dt: f64,
}

/// A target texture to draw a frame into (a window's surface texture).
#[derive(Clone, Copy, Debug)]
pub struct Target<'a> {
    /// The texture's view.
    pub view: &'a wgpu::TextureView,
    /// Its format (8-bit RGBA or BGRA, unorm or sRGB).
    pub format: wgpu::TextureFormat,
    /// Width (pixels).
    pub width: u32,
    /// Height (pixels).
    pub height: u32,
}

/// The simulation a view steps and draws: a CPU scenario (drawn from its
/// particles, read each frame), or `sph-gpu` on the renderer's device
/// (drawn from its buffers).
pub enum ViewSim {
    /// Any scenario, on the CPU.
    Cpu(Box<dyn Scenario>),
    /// A plain scene on the GPU.
    Gpu(Box<GpuSim>),
}

impl ViewSim {
    /// The plain scene of `file` on the GPU of `context` (the renderer's).
    ///
    /// # Errors
    /// The scene's own errors, and what the GPU backend cannot run
    /// ([`sph_gpu::GpuError::Unsupported`]).
    pub fn gpu(file: &SceneFile, context: &GpuContext) -> anyhow::Result<Self> {
        let (solver, meta) = plain_solver(file)?;
        Ok(Self::from_solver(solver, meta, context)?)
    }

    fn from_solver(
        solver: Solver,
        meta: SceneMeta,
        context: &GpuContext,
    ) -> Result<Self, sph_gpu::GpuError> {
        let ctx = sph_gpu::GpuContext::from_device(
            context.device.clone(),
            context.queue.clone(),
            context.adapter.get_info(),
            false,
        );
        Ok(Self::Gpu(Box::new(GpuSim {
            gpu: GpuSolver::from_solver(solver, ctx)?,
            meta,
            seconds_per_step: None,
            dt: 0.0,
        })))
    }

    /// The simulation (on the GPU, reading its particles reads them back).
    pub fn simulation(&self) -> &dyn Simulation {
        match self {
            Self::Cpu(s) => s.simulation(),
            Self::Gpu(g) => &g.gpu,
        }
    }

    /// Where it is simulated: `CPU sim` or `GPU sim on <adapter>`.
    pub fn label(&self) -> String {
        match self {
            Self::Cpu(_) => "CPU sim".into(),
            Self::Gpu(g) => format!("GPU sim on {}", g.gpu.context().info.name),
        }
    }

    /// The world rectangle a frame shows.
    pub fn world(&self) -> Rect {
        match self {
            Self::Cpu(s) => s.world(),
            Self::Gpu(g) => g.meta.world(g.gpu.parameters().particle_spacing),
        }
    }

    /// The colour range of `field`.
    pub fn range(&self, field: ColorBy) -> Range {
        match self {
            Self::Cpu(s) => s.range(field),
            Self::Gpu(g) => g.meta.range(field),
        }
    }

    /// Pushes the liquid near `center` (on the GPU: a readback and an upload).
    pub fn push(&mut self, center: Vec2, radius: f32, delta_v: Vec2) {
        match self {
            Self::Cpu(s) => s.push(center, radius, delta_v),
            Self::Gpu(g) => {
                g.gpu.push_particles(center, radius, delta_v);
            }
        }
    }

    fn finished(&self, end_time: f64) -> bool {
        match self {
            Self::Cpu(s) => s.finished(end_time),
            Self::Gpu(g) => g.gpu.time() >= end_time,
        }
    }

    /// Steps as `controls` say: the pending single steps while paused, else
    /// for at most `sim_seconds` of simulated and `budget` of wall time (one
    /// step at least), pausing at `end_time`. On the GPU, in batches
    /// ([`GpuSolver::advance`]) sized from the last batches' cost to fit
    /// the budget.
    ///
    /// # Errors
    /// A failed step.
    pub fn advance(
        &mut self,
        controls: &mut Controls,
        end_time: f64,
        sim_seconds: f64,
        budget: Duration,
    ) -> anyhow::Result<()> {
        let start = Instant::now();
        if controls.paused {
            let steps = std::mem::take(&mut controls.pending_steps);
            match self {
                Self::Cpu(s) => {
                    for _ in 0..steps {
                        s.step()?;
                    }
                }
                Self::Gpu(g) => {
                    let mut left = steps;
                    while left > 0 {
                        let k = left.min(sph_gpu::MAX_BATCH);
                        g.gpu.advance(k)?;
                        left -= k;
                    }
                }
            }
            return Ok(());
        }
        let target = self.simulation().time() + sim_seconds;
        loop {
            if self.finished(end_time) {
                controls.paused = true;
                break;
            }
            let time = self.simulation().time();
            let elapsed = start.elapsed();
            if time >= target || elapsed >= budget {
                break;
            }
            match self {
                Self::Cpu(s) => {
                    s.step()?;
                }
                Self::Gpu(g) => {
                    let left = (budget - elapsed).as_secs_f64();
                    let by_wall = g.seconds_per_step.map_or(1.0, |s| (left / s).floor());
                    let by_sim = if g.dt > 0.0 {
                        ((target.min(end_time) - time) / g.dt).ceil()
                    } else {
                        1.0
                    };
                    let k = by_wall
                        .min(by_sim)
                        .clamp(1.0, f64::from(sph_gpu::MAX_BATCH))
                        as u32;
                    let batch = Instant::now();
                    let stats = g.gpu.advance(k)?;
                    let per_step = batch.elapsed().as_secs_f64() / f64::from(k);
                    g.seconds_per_step = Some(match g.seconds_per_step {
                        Some(old) => 0.5 * (old + per_step),
                        None => per_step,
                    });
                    g.dt = f64::from(stats.dt);
                }
            }
        }
        Ok(())
    }

    /// Draws a frame into `target` and returns its camera. On the GPU the
    /// particles are drawn from the solver's buffers, except for the
    /// vorticity colouring, which is computed on the CPU from a readback.
    ///
    /// # Errors
    /// What the renderer refuses (a format, a size).
    pub fn draw(
        &self,
        renderer: &mut GpuRenderer,
        target: Target<'_>,
        controls: &Controls,
        file: &SceneFile,
    ) -> anyhow::Result<Camera> {
        let simulation = self.simulation();
        let outlines = simulation.walls();
        let walls: Vec<Wall<'_>> = outlines
            .iter()
            .map(|w| {
                if w.closed {
                    Wall::polygon(w.vertices)
                } else {
                    Wall::polyline(w.vertices)
                }
            })
            .collect();
        let field = controls.field();
        let spacing = simulation.parameters().particle_spacing;
        let Target {
            view,
            format,
            width,
            height,
        } = target;
        let device = match (self, field) {
            (Self::Gpu(g), ColorBy::Speed) => Some((g, Some(DeviceScalar::Speed))),
            (Self::Gpu(g), ColorBy::Density) => Some((g, Some(DeviceScalar::Density))),
            (Self::Gpu(g), ColorBy::Pressure) => Some((g, Some(DeviceScalar::Pressure))),
            (Self::Gpu(g), ColorBy::None) => Some((g, None)),
            (Self::Gpu(_), ColorBy::Vorticity) | (Self::Cpu(_), _) => None,
        };
        if let Some((g, scalar)) = device {
            let scene = Scene::new(self.world(), &[])
                .with_walls(&walls)
                .with_time(simulation.time());
            let style = self.style(controls, file, spacing, scalar.is_some());
            let particles = DeviceParticles {
                state: g.gpu.state_buffer(),
                fluid: Some(g.gpu.fluid_buffer()),
                count: g.gpu.len() as u32,
                scalar,
            };
            return Ok(renderer.render_to_view_from_device(
                view, format, width, height, &scene, &particles, &style,
            )?);
        }
        // From slices: the CPU's particles, or the GPU's read back.
        let particles = simulation.particles();
        let scalars = scalar_field(simulation, field);
        let mut scene = Scene::new(self.world(), particles.positions)
            .with_walls(&walls)
            .with_time(simulation.time());
        if let Some(s) = &scalars {
            scene = scene.with_scalars(s);
        }
        let style = self.style(controls, file, spacing, scalars.is_some());
        let camera = Camera::new(&scene, &style, width, height)?;
        renderer.render_to_view(view, format, width, height, &scene, &style)?;
        Ok(camera)
    }

    fn style(&self, controls: &Controls, file: &SceneFile, spacing: f32, scalars: bool) -> Style {
        let field = controls.field();
        let mut style = if controls.surface {
            Style::surface(spacing)
        } else {
            Style::points(0.5 * spacing)
        };
        style.colormap = if field == ColorBy::Vorticity {
            ColormapName::Coolwarm
        } else {
            file.output.colormap
        }
        .colormap();
        style.range = self.range(field);
        style.color_bar_label = field.quantity().to_string();
        if !scalars {
            style.color_bar = None;
        }
        style
    }
}

/// The simulation of `--backend gpu` on `context` (the renderer's), or of
/// `--backend auto` where the adapter is real and the scene one the GPU
/// runs; else (auto only) the CPU's, from `build`.
///
/// # Errors
/// With `--backend gpu`: what the GPU backend cannot run, a device error.
fn on_device(
    backend: Backend,
    solver: Solver,
    meta: SceneMeta,
    context: &GpuContext,
    build: &Builder,
) -> anyhow::Result<ViewSim> {
    let info = context.adapter.get_info();
    if backend == Backend::Auto && sph_gpu::is_software(&info) {
        eprintln!(
            "sph view: --backend auto: {} is a software adapter, so the CPU simulates",
            info.name
        );
        return Ok(ViewSim::Cpu(build()?));
    }
    match ViewSim::from_solver(solver, meta, context) {
        Ok(sim) => Ok(sim),
        Err(e @ sph_gpu::GpuError::Unsupported { .. }) if backend == Backend::Auto => {
            eprintln!("sph view: --backend auto: {e}; the CPU simulates");
            Ok(ViewSim::Cpu(build()?))
        }
        Err(e) => Err(anyhow::Error::new(e).context("`sph view --backend gpu`")),
    }
}

/// The simulation before the window opens: a CPU scenario, or the CPU
/// solver `sph-gpu` will copy once the window's device is known.
enum Prepared {
    Cpu(Box<dyn Scenario>),
    Plain(Box<Solver>, SceneMeta),
}

/// Opens the window and runs until it is closed. `build` makes the CPU
/// scenario (at the start with `--backend cpu`, and at each reset).
///
/// # Errors
/// The scene's errors (before any window opens), `--backend gpu` with the
/// heart, no display, no adapter that can present, what the GPU backend
/// cannot run (with `--backend gpu`), a failed step.
pub fn view(
    file: SceneFile,
    backend: Backend,
    build: impl Fn() -> anyhow::Result<Box<dyn Scenario>> + 'static,
) -> anyhow::Result<()> {
    let heart = matches!(file.kind, SceneKind::Heart(_));
    let prepared = match backend {
        Backend::Gpu if heart => {
            return Err(input_error(
                "`sph view --backend gpu`: the heart runs on the CPU only; view it with --backend cpu (the default)",
            ));
        }
        Backend::Cpu => Prepared::Cpu(build()?),
        Backend::Auto if heart => Prepared::Cpu(build()?),
        Backend::Gpu | Backend::Auto => {
            let (solver, meta) = plain_solver(&file)?;
            Prepared::Plain(Box::new(solver), meta)
        }
    };
    let event_loop = EventLoop::new().context(
        "`sph view` needs a display (DISPLAY is not set or the X server is not reachable)",
    )?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let now = Instant::now();
    let mut app = App {
        controls: Controls::new(&file),
        file,
        backend,
        build: Box::new(build),
        prepared: Some(prepared),
        sim: None,
        window: None,
        error: None,
        pointer: None,
        dragging: false,
        last_pointer: now,
        last_frame: now,
        camera: None,
        meter: RateMeter::new(now, 0.0),
    };
    event_loop.run_app(&mut app)?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct WindowState {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    context: GpuContext,
    renderer: GpuRenderer,
}

type Builder = dyn Fn() -> anyhow::Result<Box<dyn Scenario>>;

struct App {
    file: SceneFile,
    backend: Backend,
    build: Box<Builder>,
    prepared: Option<Prepared>,
    sim: Option<ViewSim>,
    controls: Controls,
    window: Option<WindowState>,
    error: Option<anyhow::Error>,
    pointer: Option<Vec2>,
    dragging: bool,
    last_pointer: Instant,
    last_frame: Instant,
    camera: Option<Camera>,
    meter: RateMeter,
}

impl App {
    fn open(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<()> {
        let attributes = Window::default_attributes()
            .with_title("sph view")
            .with_inner_size(winit::dpi::LogicalSize::new(1280.0, 720.0));
        let window = Arc::new(event_loop.create_window(attributes)?);
        // The surface first, then an adapter that can present to it.
        let (context, surface) = GpuContext::for_window(
            &GpuOptions::default(),
            event_loop.owned_display_handle(),
            window.clone(),
        )
        .context("`sph view` cannot draw into its window")?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&context.adapter, size.width.max(1), size.height.max(1))
            .context("the GPU adapter cannot present to this window")?;
        let formats = surface.get_capabilities(&context.adapter).formats;
        config.format = pick_format(&formats).with_context(|| {
            format!("the window offers no 8-bit RGBA or BGRA format (it offers {formats:?})")
        })?;
        surface.configure(&context.device, &config);
        let renderer = GpuRenderer::new(&context);
        let sim = match self.prepared.take().expect("prepared before the window") {
            Prepared::Cpu(scenario) => ViewSim::Cpu(scenario),
            Prepared::Plain(solver, meta) => {
                on_device(self.backend, *solver, meta, &context, &*self.build)?
            }
        };
        eprintln!(
            "sph view: drawing with {}; {}",
            context.adapter_description(),
            sim.label()
        );
        self.meter = RateMeter::new(Instant::now(), sim.simulation().time());
        self.sim = Some(sim);
        self.window = Some(WindowState {
            window,
            surface,
            config,
            context,
            renderer,
        });
        Ok(())
    }

    fn reset(&mut self) -> anyhow::Result<()> {
        self.controls.reset = false;
        let sim = match (&self.sim, &self.window) {
            (Some(ViewSim::Gpu(_)), Some(state)) => ViewSim::gpu(&self.file, &state.context)?,
            _ => ViewSim::Cpu((self.build)()?),
        };
        self.meter.restart(Instant::now(), sim.simulation().time());
        self.sim = Some(sim);
        Ok(())
    }

    fn redraw(&mut self) -> anyhow::Result<()> {
        if self.controls.reset {
            self.reset()?;
        }
        let (Some(sim), Some(state)) = (&mut self.sim, &mut self.window) else {
            return Ok(());
        };
        // Real time at most: the simulated time of a frame is the wall
        // time since the last one.
        let now = Instant::now();
        let sim_seconds = now
            .duration_since(self.last_frame)
            .as_secs_f64()
            .min(MAX_FRAME_SECONDS);
        self.last_frame = now;
        sim.advance(
            &mut self.controls,
            self.file.run.end_time,
            sim_seconds,
            STEP_BUDGET,
        )?;
        let texture = match state.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                state
                    .surface
                    .configure(&state.context.device, &state.config);
                return Ok(());
            }
            _ => return Ok(()),
        };
        let view = texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        let target = Target {
            view: &view,
            format: state.config.format,
            width: state.config.width,
            height: state.config.height,
        };
        self.camera = Some(sim.draw(&mut state.renderer, target, &self.controls, &self.file)?);
        state.window.pre_present_notify();
        state.context.queue.present(texture);
        let time = sim.simulation().time();
        self.meter.frame(Instant::now(), time);
        state.window.set_title(&title(
            self.file.kind.title(),
            &sim.label(),
            time,
            &self.meter,
            &self.controls,
        ));
        Ok(())
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, error: anyhow::Error) {
        self.error = Some(error);
        event_loop.exit();
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_none()
            && let Err(e) = self.open(event_loop)
        {
            self.fail(event_loop, e);
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Some(state) = &mut self.window {
                    state.config.width = size.width.max(1);
                    state.config.height = size.height.max(1);
                    state
                        .surface
                        .configure(&state.context.device, &state.config);
                }
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                let name = match &event.logical_key {
                    Key::Character(c) => c.to_string(),
                    Key::Named(NamedKey::Space) => " ".into(),
                    Key::Named(named) => format!("{named:?}"),
                    _ => String::new(),
                };
                if let Some(action) = action_for(&name) {
                    self.controls.apply(action);
                }
                if self.controls.quit {
                    event_loop.exit();
                }
            }
            WindowEvent::MouseInput {
                state,
                button: MouseButton::Left,
                ..
            } => self.dragging = state == ElementState::Pressed,
            WindowEvent::CursorMoved { position, .. } => {
                let now = Vec2::new(position.x as f32, position.y as f32);
                if self.dragging
                    && let (Some(before), Some(camera), Some(sim)) =
                        (self.pointer, self.camera, &mut self.sim)
                {
                    let (a, b) = (camera.to_world(before), camera.to_world(now));
                    let seconds = self.last_pointer.elapsed().as_secs_f32().max(1.0 / 240.0);
                    let radius = 0.08 * sim.world().size().max_element();
                    let limit = 2.0 * sim.range(ColorBy::Speed).resolve(&[]).1.max(1.0);
                    sim.push(b, radius, push_velocity(a, b, seconds, limit));
                }
                self.pointer = Some(now);
                self.last_pointer = Instant::now();
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw() {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(state) = &self.window {
            state.window.request_redraw();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::load;

    #[test]
    fn keys_drive_the_controls() {
        let file = load("[scene]\nkind = \"dam_break\"\n", "t", &[]).expect("valid");
        let mut c = Controls::new(&file);
        assert_eq!(c.field(), ColorBy::Speed);
        assert!(!c.paused && !c.surface);
        for key in [" ", "c", "c", "m", "s", "ArrowRight"] {
            c.apply(action_for(key).expect("bound"));
        }
        assert!(c.paused, "a step pauses");
        assert_eq!(c.pending_steps, 2);
        assert_eq!(c.field(), ColorBy::Pressure);
        assert!(c.surface);
        c.apply(action_for("r").unwrap());
        assert!(c.reset);
        for _ in 0..sph_solver::variant_names::<ColorBy>().len() {
            c.apply(Action::NextField);
        }
        assert_eq!(c.field(), ColorBy::Pressure, "the fields cycle");
        assert_eq!(action_for("x"), None);
        c.apply(action_for("Escape").unwrap());
        assert!(c.quit);
    }

    #[test]
    fn the_meter_reports_frames_and_simulated_time_per_wall_second() {
        let t0 = Instant::now();
        let mut meter = RateMeter::new(t0, 1.0);
        // 20 frames 25 ms apart, 1 ms of simulated time each: 0.04× real time.
        for k in 1..=19 {
            meter.frame(t0 + Duration::from_millis(25 * k), 1.0 + 0.001 * k as f64);
        }
        assert_eq!(meter.fps, 0.0, "nothing before half a second");
        meter.frame(t0 + Duration::from_millis(500), 1.02);
        assert!((meter.fps - 40.0).abs() < 1e-9, "{}", meter.fps);
        assert!((meter.ratio - 0.04).abs() < 1e-9, "{}", meter.ratio);
        // The next window: paused (no simulated time), 10 frames.
        let t1 = t0 + Duration::from_millis(500);
        for k in 1..=10 {
            meter.frame(t1 + Duration::from_millis(60 * k), 1.02);
        }
        assert!((meter.fps - 10.0 / 0.6).abs() < 1e-9);
        assert_eq!(meter.ratio, 0.0);
        // A reset takes the time back: no negative ratio.
        let t2 = t1 + Duration::from_millis(600);
        meter.restart(t2, 0.0);
        meter.frame(t2 + Duration::from_millis(500), 0.25);
        assert!((meter.ratio - 0.5).abs() < 1e-9);
    }

    #[test]
    fn real_time_has_two_significant_digits() {
        assert_eq!(real_time(0.0512), "0.051× real time");
        assert_eq!(real_time(0.5), "0.50× real time");
        assert_eq!(real_time(1.0), "1.0× real time");
        assert_eq!(real_time(12.3), "12× real time");
        assert_eq!(real_time(0.00004), "0.0000× real time");
        assert_eq!(real_time(0.0), "0× real time");
    }

    #[test]
    fn the_title_shows_the_rates_and_where_it_simulates() {
        let file = load("[scene]\nkind = \"dam_break\"\n", "t", &[]).expect("valid");
        let mut controls = Controls::new(&file);
        let t0 = Instant::now();
        let mut meter = RateMeter::new(t0, 0.0);
        meter.frame(t0 + Duration::from_secs(1), 0.05);
        let text = title("dam_break", "GPU sim on llvmpipe", 0.05, &meter, &controls);
        assert!(text.contains("GPU sim on llvmpipe"), "{text}");
        assert!(text.contains("t = 0.050 s"), "{text}");
        assert!(text.contains("1 fps"), "{text}");
        assert!(text.contains("0.050× real time"), "{text}");
        assert!(!text.contains("read back"), "{text}");
        controls.field = ColorBy::Vorticity;
        let text = title("dam_break", "GPU sim on llvmpipe", 0.05, &meter, &controls);
        assert!(text.contains("[c] vorticity (read back)"), "{text}");
        let text = title("dam_break", "CPU sim", 0.05, &meter, &controls);
        assert!(!text.contains("read back"), "{text}");
    }

    #[test]
    fn the_window_format_is_one_the_renderer_draws() {
        use wgpu::TextureFormat as F;
        assert_eq!(
            pick_format(&[F::Rgb10a2Unorm, F::Bgra8UnormSrgb, F::Bgra8Unorm]),
            Some(F::Bgra8UnormSrgb)
        );
        assert_eq!(pick_format(&[F::Rgba8Unorm]), Some(F::Rgba8Unorm));
        assert_eq!(pick_format(&[F::Rgba16Float]), None);
    }

    /// The GPU view frames and colours a scene as `run::Plain` does.
    #[test]
    fn the_gpu_view_frames_and_colours_as_the_plain_scene() {
        for scene in ["dam_break", "drop_into_pool", "sloshing"] {
            let file = load(&format!("[scene]\nkind = \"{scene}\"\n"), "t", &[]).expect("valid");
            let plain =
                crate::run::Plain::new(scenes::build(&file).expect("builds")).expect("valid");
            let (solver, meta) = plain_solver(&file).expect("valid");
            let spacing = solver.parameters().particle_spacing;
            assert_eq!(meta.world(spacing), plain.world(), "{scene}");
            for field in sph_solver::variant_names::<ColorBy>() {
                let field: ColorBy =
                    serde_json::from_value(serde_json::Value::String((*field).into()))
                        .expect("a field");
                assert_eq!(meta.range(field), plain.range(field), "{scene} {field:?}");
            }
        }
    }

    #[test]
    fn the_heart_is_refused_on_the_gpu_before_any_window() {
        let heart = scenes::built_in("heart").expect("a built-in heart");
        let file = load(heart.toml, "heart", &[]).expect("valid");
        let error =
            view(file, Backend::Gpu, || unreachable!("nothing is built")).expect_err("refused");
        assert!(
            error.to_string().contains("the heart runs on the CPU only"),
            "{error}"
        );
    }

    /// A headless adapter (lavapipe here), or `None` after a loud skip.
    fn adapter(what: &str) -> Option<GpuContext> {
        match GpuContext::new() {
            Ok(context) => Some(context),
            Err(e) => {
                use std::io::Write as _;
                let _ = writeln!(std::io::stderr(), "SKIPPED: {what}: {e}");
                None
            }
        }
    }

    /// An offscreen window-like target.
    fn target_texture(context: &GpuContext, width: u32, height: u32) -> wgpu::Texture {
        context.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("window-like target"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Bgra8UnormSrgb,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        })
    }

    fn read_back(context: &GpuContext, texture: &wgpu::Texture) -> sph_render::image::RgbaImage {
        sph_render::read_texture(&context.device, &context.queue, texture).expect("reads back")
    }

    fn draw(
        sim: &ViewSim,
        renderer: &mut GpuRenderer,
        texture: &wgpu::Texture,
        controls: &Controls,
        file: &SceneFile,
    ) -> Camera {
        let view = texture.create_view(&Default::default());
        sim.draw(
            renderer,
            Target {
                view: &view,
                format: texture.format(),
                width: texture.width(),
                height: texture.height(),
            },
            controls,
            file,
        )
        .expect("draws")
    }

    /// Without a window: the GPU view draws from the solver's buffers the
    /// picture the CPU view draws of the same particles (at the start, in
    /// the same order), steps in batches within its budget, and draws every
    /// field (vorticity from a readback) and the surface.
    #[test]
    fn the_gpu_view_steps_and_draws_from_the_device_buffers() {
        let Some(context) = adapter("the GPU view without a window") else {
            return;
        };
        let file = load(
            "[scene]\nkind = \"dam_break\"\n",
            "t",
            &["fluid.dx=0.05".into()],
        )
        .expect("valid");
        let texture = target_texture(&context, 480, 270);
        let mut renderer = GpuRenderer::new(&context);
        let mut controls = Controls::new(&file);
        let cpu = ViewSim::Cpu(Box::new(
            crate::run::Plain::new(scenes::build(&file).expect("builds")).expect("valid"),
        ));
        let cpu_camera = draw(&cpu, &mut renderer, &texture, &controls, &file);
        let cpu_image = read_back(&context, &texture);
        let build: Box<Builder> = Box::new(|| unreachable!("the GPU takes it"));
        let (solver, meta) = plain_solver(&file).expect("valid");
        let mut gpu = on_device(Backend::Gpu, solver, meta, &context, &*build).expect("on the GPU");
        assert!(gpu.label().starts_with("GPU sim on "), "{}", gpu.label());
        let gpu_camera = draw(&gpu, &mut renderer, &texture, &controls, &file);
        assert_eq!(gpu_camera, cpu_camera);
        assert!(
            read_back(&context, &texture) == cpu_image,
            "the same particles draw the same picture"
        );

        let start = gpu.simulation().time();
        gpu.advance(&mut controls, 10.0, 0.01, Duration::from_millis(200))
            .expect("steps");
        let steps = gpu.simulation().step_count();
        assert!(gpu.simulation().time() > start && steps >= 1);
        assert!(
            gpu.simulation().time() < start + 0.01 + 0.002,
            "about the simulated time asked"
        );
        // Paused: exactly the pending steps, in one batch.
        controls.apply(Action::Step);
        controls.apply(Action::Step);
        gpu.advance(&mut controls, 10.0, 1.0, Duration::from_secs(1))
            .expect("steps");
        assert_eq!(gpu.simulation().step_count(), steps + 2);
        assert_eq!(controls.pending_steps, 0);
        // Every field and the surface draw.
        for _ in 0..5 {
            controls.apply(Action::NextField);
            draw(&gpu, &mut renderer, &texture, &controls, &file);
        }
        controls.apply(Action::ToggleSurface);
        draw(&gpu, &mut renderer, &texture, &controls, &file);
        // The end time pauses it.
        controls.paused = false;
        let end = gpu.simulation().time();
        gpu.advance(&mut controls, end, 1.0, Duration::from_secs(1))
            .expect("steps");
        assert!(controls.paused);
    }

    /// `--backend auto` simulates on the CPU on a software adapter.
    #[test]
    fn auto_keeps_the_cpu_on_a_software_adapter() {
        let Some(context) = adapter("--backend auto") else {
            return;
        };
        let file = load(
            "[scene]\nkind = \"dam_break\"\n",
            "t",
            &["fluid.dx=0.1".into()],
        )
        .expect("valid");
        let (solver, meta) = plain_solver(&file).expect("valid");
        let for_build = file.clone();
        let build: Box<Builder> = Box::new(move || {
            Ok(Box::new(crate::run::Plain::new(scenes::build(&for_build)?)?) as Box<dyn Scenario>)
        });
        let sim = on_device(Backend::Auto, solver, meta, &context, &*build).expect("a simulation");
        let software = sph_gpu::is_software(&context.adapter.get_info());
        assert_eq!(matches!(sim, ViewSim::Cpu(_)), software, "{}", sim.label());
    }

    /// A measurement, run only when asked: `SPH_VIEW_RATES=1 cargo test -p
    /// sph-cli --lib view_rates -- --nocapture` prints what the title would
    /// show, without a window (frames into a texture of the window's default
    /// size, each waited for as a present would), CPU and GPU simulation,
    /// dam break at `SPH_VIEW_DX` (default 0.03) for `SPH_VIEW_SECONDS`
    /// (default 4) each.
    #[test]
    fn view_rates() {
        if std::env::var_os("SPH_VIEW_RATES").is_none_or(|v| v.is_empty() || v == "0") {
            return;
        }
        let Some(context) = adapter("view rates") else {
            return;
        };
        let dx = std::env::var("SPH_VIEW_DX").unwrap_or_else(|_| "0.03".into());
        let seconds: f64 = std::env::var("SPH_VIEW_SECONDS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(4.0);
        println!("adapter: {}", context.adapter_description());
        let file = load(
            "[scene]\nkind = \"dam_break\"\n",
            "t",
            &[format!("fluid.dx={dx}")],
        )
        .expect("valid");
        let texture = target_texture(&context, 1280, 720);
        let mut renderer = GpuRenderer::new(&context);
        for backend in [Backend::Cpu, Backend::Gpu] {
            let mut sim = match backend {
                Backend::Cpu => ViewSim::Cpu(Box::new(
                    crate::run::Plain::new(scenes::build(&file).expect("builds")).expect("valid"),
                )),
                _ => ViewSim::gpu(&file, &context).expect("on the GPU"),
            };
            let mut controls = Controls::new(&file);
            let start = Instant::now();
            let mut meter = RateMeter::new(start, 0.0);
            let mut last = start;
            let mut frames = 0;
            while start.elapsed().as_secs_f64() < seconds {
                let now = Instant::now();
                let sim_seconds = now
                    .duration_since(last)
                    .as_secs_f64()
                    .min(MAX_FRAME_SECONDS);
                last = now;
                sim.advance(&mut controls, 100.0, sim_seconds, STEP_BUDGET)
                    .expect("steps");
                draw(&sim, &mut renderer, &texture, &controls, &file);
                // As a present would: wait for the frame.
                context
                    .device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .expect("polls");
                frames += 1;
                meter.frame(Instant::now(), sim.simulation().time());
            }
            let wall = start.elapsed().as_secs_f64();
            let time = sim.simulation().time();
            println!(
                "dx = {dx}, {} particles, {}: {frames} frames in {wall:.1} s ({:.1} fps), t = {time:.4} s, {} overall; last half second: {:.1} fps, {}; {} steps",
                sim.simulation().particles().positions.len(),
                sim.label(),
                f64::from(frames) / wall,
                real_time(time / wall),
                meter.fps,
                real_time(meter.ratio),
                sim.simulation().step_count(),
            );
        }
    }

    #[test]
    fn a_drag_pushes_with_half_the_pointer_speed_up_to_a_limit() {
        let v = push_velocity(Vec2::ZERO, Vec2::new(0.1, 0.0), 0.1, 10.0);
        assert!((v - Vec2::new(0.5, 0.0)).length() < 1e-6);
        let fast = push_velocity(Vec2::ZERO, Vec2::new(10.0, 0.0), 0.01, 3.0);
        assert!((fast.length() - 3.0).abs() < 1e-5);
        assert_eq!(push_velocity(Vec2::ZERO, Vec2::ONE, 0.0, 3.0), Vec2::ZERO);
    }
}
