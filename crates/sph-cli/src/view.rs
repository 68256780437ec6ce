//! `sph view`: the scene live in a window (winit + the wgpu renderer).
//!
//! The simulation runs on `run.backend` (`--backend`): on the GPU its
//! particles are read back each frame and drawn by the renderer's own
//! device (a second device, no buffer sharing). The title shows the frame
//! rate and simulated over wall time.
//!
//! Keys: `space` pause/run, `s` or `→` one step (while paused), `r` reset,
//! `c` next colour field, `m` points/surface, `q` or `Esc` quit. Drag with
//! the left mouse button to push the liquid.
//!
//! The key handling and the pointer-to-push arithmetic are plain data
//! ([`Controls`], [`push_velocity`]) with tests; the window and surface
//! plumbing around them needs a display and a GPU adapter (lavapipe does).

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use glam::Vec2;
use sph_render::{Camera, GpuContext, GpuRenderer, Scene, Style, Wall, wgpu};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use crate::config::{self, ColorBy, ColormapName, DrawMode, SceneFile};
use crate::run::{Scenario, scalar_field};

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

/// Simulated seconds per wall second over a window of `wall` seconds in
/// which the simulation advanced `simulated` seconds (0 after a reset, which
/// turns the clock back, or for an empty window).
pub fn simulated_per_wall(simulated: f64, wall: f64) -> f64 {
    if wall > 0.0 && simulated > 0.0 {
        simulated / wall
    } else {
        0.0
    }
}

/// Opens the window and runs until it is closed.
pub fn view(
    file: SceneFile,
    build: impl Fn() -> anyhow::Result<Box<dyn Scenario>> + 'static,
) -> anyhow::Result<()> {
    let context = GpuContext::new().context(
        "`sph view` draws with wgpu and found no adapter (on Linux without a GPU: apt-get install mesa-vulkan-drivers)",
    )?;
    let event_loop = EventLoop::new().context(
        "`sph view` needs a display (DISPLAY is not set or the X server is not reachable)",
    )?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let sim = build()?;
    let mut app = App {
        controls: Controls::new(&file),
        file,
        build: Box::new(build),
        sim,
        context,
        window: None,
        error: None,
        pointer: None,
        dragging: false,
        last_frame: Instant::now(),
        camera: None,
        frames: 0,
        fps_since: Instant::now(),
        fps: 0.0,
        simulated_since: 0.0,
        speed: 0.0,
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
    renderer: GpuRenderer,
}

type Builder = dyn Fn() -> anyhow::Result<Box<dyn Scenario>>;

struct App {
    file: SceneFile,
    build: Box<Builder>,
    sim: Box<dyn Scenario>,
    controls: Controls,
    context: GpuContext,
    window: Option<WindowState>,
    error: Option<anyhow::Error>,
    pointer: Option<Vec2>,
    dragging: bool,
    last_frame: Instant,
    camera: Option<Camera>,
    frames: u32,
    fps_since: Instant,
    fps: f32,
    /// Simulated time at `fps_since` (s).
    simulated_since: f64,
    /// Simulated over wall time in the last measurement window.
    speed: f64,
}

impl App {
    fn open(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<()> {
        let attributes = Window::default_attributes()
            .with_title("sph view")
            .with_inner_size(winit::dpi::LogicalSize::new(1280.0, 720.0));
        let window = Arc::new(event_loop.create_window(attributes)?);
        let surface = self.context.instance.create_surface(window.clone())?;
        let size = window.inner_size();
        let config = surface
            .get_default_config(&self.context.adapter, size.width.max(1), size.height.max(1))
            .context("the GPU adapter cannot present to this window")?;
        surface.configure(&self.context.device, &config);
        self.window = Some(WindowState {
            window,
            surface,
            config,
            renderer: GpuRenderer::new(&self.context),
        });
        Ok(())
    }

    /// Steps for at most ~12 ms of wall time per frame (real time at most).
    fn advance(&mut self) -> anyhow::Result<()> {
        if self.controls.reset {
            self.controls.reset = false;
            self.sim = (self.build)()?;
            self.simulated_since = self.sim.simulation().time();
        }
        let budget = Duration::from_millis(12);
        let start = Instant::now();
        if self.controls.paused {
            while self.controls.pending_steps > 0 {
                self.controls.pending_steps -= 1;
                self.sim.step()?;
            }
            return Ok(());
        }
        let target = self.sim.simulation().time() + 1.0 / 60.0;
        while self.sim.simulation().time() < target && start.elapsed() < budget {
            if self.sim.finished(self.file.run.end_time) {
                self.controls.paused = true;
                break;
            }
            self.sim.step()?;
        }
        Ok(())
    }

    fn draw(&mut self) -> anyhow::Result<()> {
        let Some(state) = &mut self.window else {
            return Ok(());
        };
        let simulation = self.sim.simulation();
        let particles = simulation.particles();
        let field = self.controls.field();
        let scalars = scalar_field(simulation, field);
        let walls: Vec<Wall<'_>> = simulation
            .walls()
            .iter()
            .map(|w| {
                if w.closed {
                    Wall::polygon(w.vertices)
                } else {
                    Wall::polyline(w.vertices)
                }
            })
            .collect();
        let mut scene = Scene::new(self.sim.world(), particles.positions)
            .with_walls(&walls)
            .with_time(simulation.time());
        if let Some(s) = &scalars {
            scene = scene.with_scalars(s);
        }
        let spacing = simulation.parameters().particle_spacing;
        let mut style = if self.controls.surface {
            Style::surface(spacing)
        } else {
            Style::points(0.5 * spacing)
        };
        style.colormap = if field == ColorBy::Vorticity {
            ColormapName::Coolwarm
        } else {
            self.file.output.colormap
        }
        .colormap();
        style.range = self.sim.range(field);
        style.color_bar_label = field.quantity().to_string();
        if scalars.is_none() {
            style.color_bar = None;
        }
        let (width, height) = (state.config.width, state.config.height);
        self.camera = Camera::new(&scene, &style, width, height).ok();
        let texture = match state.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                state.surface.configure(&self.context.device, &state.config);
                return Ok(());
            }
            _ => return Ok(()),
        };
        let view = texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        state
            .renderer
            .render_to_view(&view, state.config.format, width, height, &scene, &style)?;
        state.window.pre_present_notify();
        self.context.queue.present(texture);
        self.frames += 1;
        let since = self.fps_since.elapsed().as_secs_f32();
        if since > 0.5 {
            self.fps = self.frames as f32 / since;
            self.speed =
                simulated_per_wall(simulation.time() - self.simulated_since, f64::from(since));
            self.frames = 0;
            self.fps_since = Instant::now();
            self.simulated_since = simulation.time();
        }
        state.window.set_title(&format!(
            "sph view — {} on the {} — t = {:.3} s — {} — {:.0} fps, {:.3}× real time — [space] {} [s] step [r] reset [c] {} [m] {} [drag] push [q] quit",
            self.file.kind.title(),
            config::name(&self.sim.backend()).to_uppercase(),
            simulation.time(),
            if self.controls.paused { "paused" } else { "running" },
            self.fps,
            self.speed,
            if self.controls.paused { "run" } else { "pause" },
            config::name(&field),
            config::name(if self.controls.surface { &DrawMode::Points } else { &DrawMode::Surface }),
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
                    state.surface.configure(&self.context.device, &state.config);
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
                    && let (Some(before), Some(camera)) = (self.pointer, self.camera)
                {
                    let (a, b) = (camera.to_world(before), camera.to_world(now));
                    let seconds = self.last_frame.elapsed().as_secs_f32().max(1.0 / 240.0);
                    let world = self.sim.world();
                    let radius = 0.08 * world.size().max_element();
                    let limit = 2.0 * self.sim.range(ColorBy::Speed).resolve(&[]).1.max(1.0);
                    self.sim
                        .push(b, radius, push_velocity(a, b, seconds, limit));
                }
                self.pointer = Some(now);
                self.last_frame = Instant::now();
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.advance().and_then(|()| self.draw()) {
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
    fn a_drag_pushes_with_half_the_pointer_speed_up_to_a_limit() {
        let v = push_velocity(Vec2::ZERO, Vec2::new(0.1, 0.0), 0.1, 10.0);
        assert!((v - Vec2::new(0.5, 0.0)).length() < 1e-6);
        let fast = push_velocity(Vec2::ZERO, Vec2::new(10.0, 0.0), 0.01, 3.0);
        assert!((fast.length() - 3.0).abs() < 1e-5);
        assert_eq!(push_velocity(Vec2::ZERO, Vec2::ONE, 0.0, 3.0), Vec2::ZERO);
    }

    #[test]
    fn the_speed_is_simulated_over_wall_time_and_never_negative() {
        assert!((simulated_per_wall(0.05, 0.5) - 0.1).abs() < 1e-12);
        assert_eq!(simulated_per_wall(-1.0, 0.5), 0.0, "after a reset");
        assert_eq!(simulated_per_wall(0.1, 0.0), 0.0);
    }
}
