//! What to draw ([`Scene`]: plain slices, no solver types) and how it should
//! look ([`Style`]).

use glam::Vec2;

use crate::colormap::{Colormap, Range};

/// An axis-aligned rectangle in world units (y up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Lower-left corner.
    pub min: Vec2,
    /// Upper-right corner.
    pub max: Vec2,
}

impl Rect {
    /// The rectangle spanned by two corners.
    pub fn new(min: Vec2, max: Vec2) -> Self {
        Self { min, max }
    }

    /// Width and height.
    pub fn size(&self) -> Vec2 {
        self.max - self.min
    }
}

/// A wall drawn as a polyline with thickness, optionally coloured vertex by
/// vertex through [`Style::wall_colormap`] (e.g. a heart wall by membrane
/// potential).
#[derive(Debug, Clone, Copy)]
pub struct Wall<'a> {
    /// Vertices (world units).
    pub points: &'a [Vec2],
    /// One scalar per vertex, interpolated along each segment; `None` draws
    /// the wall in [`Style::wall_color`].
    pub scalars: Option<&'a [f32]>,
    /// Joins the last vertex back to the first.
    pub closed: bool,
}

impl<'a> Wall<'a> {
    /// An open polyline in the plain wall colour.
    pub fn polyline(points: &'a [Vec2]) -> Self {
        Self {
            points,
            scalars: None,
            closed: false,
        }
    }

    /// A closed polygon in the plain wall colour.
    pub fn polygon(points: &'a [Vec2]) -> Self {
        Self {
            points,
            scalars: None,
            closed: true,
        }
    }

    /// The same wall coloured by one scalar per vertex.
    pub fn with_scalars(self, scalars: &'a [f32]) -> Self {
        Self {
            scalars: Some(scalars),
            ..self
        }
    }
}

/// One frame's input: the particles, their scalar, the walls and the world
/// rectangle the camera fits into the image.
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    /// The world-space region shown, fitted into the image with its aspect
    /// ratio kept (letterboxed).
    pub world: Rect,
    /// Particle positions (world units). Non-finite positions are not drawn.
    pub positions: &'a [Vec2],
    /// One scalar per particle, coloured through [`Style::colormap`]; `None`
    /// draws every particle in [`Style::particle_color`].
    pub scalars: Option<&'a [f32]>,
    /// Walls, drawn over the fluid.
    pub walls: &'a [Wall<'a>],
    /// Simulation time (s), printed as `t = … s` when [`Style::show_time`].
    pub time: Option<f64>,
}

impl<'a> Scene<'a> {
    /// Particles in a world rectangle, no scalar, no walls, no time.
    pub fn new(world: Rect, positions: &'a [Vec2]) -> Self {
        Self {
            world,
            positions,
            scalars: None,
            walls: &[],
            time: None,
        }
    }

    /// Colours the particles by `scalars` (one per particle).
    pub fn with_scalars(self, scalars: &'a [f32]) -> Self {
        Self {
            scalars: Some(scalars),
            ..self
        }
    }

    /// Adds walls.
    pub fn with_walls(self, walls: &'a [Wall<'a>]) -> Self {
        Self { walls, ..self }
    }

    /// Sets the time label.
    pub fn with_time(self, time: f64) -> Self {
        Self {
            time: Some(time),
            ..self
        }
    }
}

/// An sRGB colour with straight (not premultiplied) alpha, each channel in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Color {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Opacity.
    pub a: f32,
}

impl Color {
    /// An opaque colour from 8-bit sRGB channels.
    pub const fn rgb8(r: u8, g: u8, b: u8) -> Self {
        Self {
            r: r as f32 / 255.0,
            g: g as f32 / 255.0,
            b: b as f32 / 255.0,
            a: 1.0,
        }
    }

    /// The same colour with opacity `a`.
    pub const fn with_alpha(self, a: f32) -> Self {
        Self { a, ..self }
    }

    pub(crate) fn to_array(self) -> [f32; 4] {
        [self.r, self.g, self.b, self.a]
    }
}

/// How the particles are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Each particle a disc coloured by its scalar.
    #[default]
    Points,
    /// A liquid: a smooth kernel splatted per particle into a density field,
    /// thresholded with an antialiased edge and shaded as water.
    Surface,
}

/// The liquid-surface look ([`Mode::Surface`]).
///
/// Field: `F(x) = A Σ_i w(|x − x_i| / R)` with `w(q) = (1 − q²)³` for `q < 1`
/// (the poly6 shape), `R` the kernel radius and `A = s² / (π R² / 4)` so that a
/// lattice of spacing `s` gives `F ≈ 1` inside the liquid. The liquid is where
/// `F > threshold`; the edge is antialiased over one pixel using the signed
/// distance estimate `(F − threshold) / |∇F|`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceStyle {
    /// Particle spacing s (world units), sets the normalisation A.
    pub particle_spacing: f32,
    /// Kernel radius R as a multiple of the spacing (default 3; at least 1.5
    /// pixels are used whatever the zoom).
    pub kernel_radius: f32,
    /// Iso-level of the surface, in units of the bulk field value (default 0.5).
    pub threshold: f32,
    /// Colour of the liquid near its surface.
    pub shallow: Color,
    /// Colour deep inside the liquid.
    pub deep: Color,
    /// Colour of the lit rim along the surface.
    pub highlight: Color,
    /// Distance from the surface (pixels) over which shallow turns to deep.
    pub depth_pixels: f32,
    /// Width of the rim highlight (pixels).
    pub rim_pixels: f32,
}

impl SurfaceStyle {
    /// Water for particles at `particle_spacing`.
    pub fn water(particle_spacing: f32) -> Self {
        Self {
            particle_spacing,
            kernel_radius: 3.0,
            threshold: 0.5,
            shallow: Color::rgb8(72, 170, 230),
            deep: Color::rgb8(12, 52, 120),
            highlight: Color::rgb8(225, 245, 255),
            depth_pixels: 24.0,
            rim_pixels: 2.5,
        }
    }
}

/// Which mapping the colour bar explains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorBarSource {
    /// The particle scalar ([`Style::colormap`], [`Style::range`]).
    Particles,
    /// The wall scalar ([`Style::wall_colormap`], [`Style::wall_range`]).
    Walls,
}

/// The look of a frame. Start from [`Style::points`] or [`Style::surface`].
#[derive(Debug, Clone, PartialEq)]
pub struct Style {
    /// Discs or liquid surface.
    pub mode: Mode,
    /// Colour of the world rectangle.
    pub background: Color,
    /// Colour of the image outside the world rectangle (letterbox, colour-bar panel).
    pub letterbox: Color,
    /// Disc radius (world units); never drawn smaller than 0.5 pixels.
    pub particle_radius: f32,
    /// Disc colour when the scene has no particle scalar.
    pub particle_color: Color,
    /// Colormap of the particle scalar.
    pub colormap: Colormap,
    /// Range of the particle scalar.
    pub range: Range,
    /// Liquid look for [`Mode::Surface`].
    pub surface: SurfaceStyle,
    /// Wall thickness (pixels).
    pub wall_thickness: f32,
    /// Colour of walls without scalars.
    pub wall_color: Color,
    /// Colormap of the wall scalar.
    pub wall_colormap: Colormap,
    /// Range of the wall scalar (over all walls).
    pub wall_range: Range,
    /// Draws a colour bar with its range at the right, if set.
    pub color_bar: Option<ColorBarSource>,
    /// The colour bar's quantity and unit, written above it (e.g.
    /// `speed m/s`); empty for none.
    pub color_bar_label: String,
    /// Draws a length scale (a bar of 1, 2 or 5 × 10ⁿ world units with its
    /// length, `unit` after the number) below the world rectangle.
    pub scale_bar: Option<&'static str>,
    /// Prints `t = … s` above the world rectangle, at its left, when the
    /// scene has a time.
    pub show_time: bool,
    /// Colour of the labels.
    pub text_color: Color,
}

impl Style {
    /// Discs of `particle_radius` (world units) coloured by viridis with an
    /// automatic range, with colour bar and time label.
    pub fn points(particle_radius: f32) -> Self {
        Self {
            mode: Mode::Points,
            background: Color::rgb8(24, 26, 33),
            letterbox: Color::rgb8(10, 11, 14),
            particle_radius,
            particle_color: Color::rgb8(90, 170, 235),
            colormap: Colormap::Viridis,
            range: Range::Auto,
            surface: SurfaceStyle::water(2.0 * particle_radius),
            wall_thickness: 3.0,
            wall_color: Color::rgb8(200, 200, 210),
            wall_colormap: Colormap::Plasma,
            wall_range: Range::Auto,
            color_bar: Some(ColorBarSource::Particles),
            color_bar_label: String::new(),
            scale_bar: Some("m"),
            show_time: true,
            text_color: Color::rgb8(230, 230, 235),
        }
    }

    /// A liquid surface for particles at `particle_spacing` (world units),
    /// with the time label and no colour bar.
    pub fn surface(particle_spacing: f32) -> Self {
        Self {
            mode: Mode::Surface,
            surface: SurfaceStyle::water(particle_spacing),
            color_bar: None,
            ..Self::points(0.5 * particle_spacing)
        }
    }
}
