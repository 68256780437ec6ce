//! A frame prepared for drawing: camera, resolved colour ranges, walls and
//! overlay in pixels, and the per-pixel formulas both renderers share.
//!
//! Everything that decides *what* a pixel becomes lives here, so the CPU
//! renderer and the shaders (which restate these formulas in WGSL) cannot
//! drift apart silently: the golden test compares the two.

use bytemuck::{Pod, Zeroable};
use glam::Vec2;

use crate::RenderError;
use crate::colormap::LUT_SIZE;
use crate::font;
use crate::scene::{ColorBarSource, Mode, Scene, Style};

/// Smallest disc radius drawn (pixels).
pub(crate) const MIN_POINT_RADIUS: f32 = 0.5;
/// Smallest splat kernel radius (pixels), so the surface stays smooth when zoomed out.
pub(crate) const MIN_KERNEL_RADIUS: f32 = 1.5;
/// Direction the rim light comes from, in pixel coordinates (y down): up and to the left.
pub(crate) const LIGHT: [f32; 2] = [-0.6, -0.8];

/// A wall segment in pixels (GPU instance layout).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct Segment {
    pub(crate) a: [f32; 2],
    pub(crate) b: [f32; 2],
    /// Colormap coordinates (0..1) at `a` and `b`.
    pub(crate) ta: f32,
    pub(crate) tb: f32,
    /// 1: colour through the wall colormap; 0: `color`.
    pub(crate) use_lut: u32,
    pub(crate) _pad: u32,
    pub(crate) color: [f32; 4],
}

/// An axis-aligned overlay rectangle on integer pixel edges (GPU instance layout).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct OverlayRect {
    pub(crate) min: [f32; 2],
    pub(crate) max: [f32; 2],
    /// Straight-alpha sRGB colour.
    pub(crate) color: [f32; 4],
    /// 0: solid `color`; 1: vertical ramp through the particle colormap; 2: the wall colormap.
    pub(crate) lut: u32,
    pub(crate) _pad: [u32; 3],
}

impl OverlayRect {
    fn solid(rect: [u32; 4], color: [f32; 4]) -> Self {
        Self {
            min: [rect[0] as f32, rect[1] as f32],
            max: [rect[2] as f32, rect[3] as f32],
            color,
            lut: 0,
            _pad: [0; 3],
        }
    }
}

/// Largest side the CPU renderer accepts (pixels).
pub(crate) const MAX_SIDE: u32 = 16384;

/// Everything about one frame, in pixels.
pub(crate) struct Frame {
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) mode: Mode,
    pub(crate) world_min: Vec2,
    pub(crate) world_max: Vec2,
    /// Pixel position of the world corner (min.x, max.y).
    pub(crate) offset: Vec2,
    /// Pixels per world unit.
    pub(crate) scale: f32,
    /// The world rectangle in pixels, `[x0, y0, x1, y1)`: the clip rectangle of
    /// particles, surface and walls.
    pub(crate) viewport: [u32; 4],
    pub(crate) point_radius: f32,
    pub(crate) kernel_radius: f32,
    pub(crate) kernel_amplitude: f32,
    pub(crate) threshold: f32,
    pub(crate) depth_pixels: f32,
    pub(crate) rim_pixels: f32,
    pub(crate) shallow: [f32; 4],
    pub(crate) deep: [f32; 4],
    pub(crate) highlight: [f32; 4],
    pub(crate) letterbox: [f32; 4],
    pub(crate) particle_color: [f32; 4],
    pub(crate) use_lut: bool,
    pub(crate) range_min: f32,
    pub(crate) range_inv_span: f32,
    pub(crate) particle_lut: [[f32; 4]; LUT_SIZE],
    pub(crate) wall_lut: [[f32; 4]; LUT_SIZE],
    pub(crate) wall_half_width: f32,
    pub(crate) segments: Vec<Segment>,
    /// Drawn before the particles (the world background).
    pub(crate) under: Vec<OverlayRect>,
    /// Drawn last (colour bar, labels).
    pub(crate) over: Vec<OverlayRect>,
}

fn check_style(
    field: &'static str,
    value: f32,
    ok: bool,
    allowed: &'static str,
) -> Result<(), RenderError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(RenderError::InvalidStyle {
            field,
            value,
            allowed,
        })
    }
}

/// Where a frame's particle scalar comes from.
#[derive(Debug, Clone, Copy)]
pub(crate) enum ScalarSource<'a> {
    /// The scene's own slices ([`Scene::scalars`]).
    Scene,
    /// A device buffer: whether the particles have a scalar, and values
    /// whose range is the data's for [`crate::Range::resolve`] (its extent,
    /// `[lo, hi]`, or empty when it has no finite value).
    Device {
        /// The particles are coloured by a scalar.
        present: bool,
        /// The extent of the scalar.
        extent: &'a [f32],
    },
}

impl Frame {
    /// Validates the input and lays the frame out at `width`×`height`.
    pub(crate) fn prepare(
        scene: &Scene<'_>,
        style: &Style,
        width: u32,
        height: u32,
        max_side: u32,
    ) -> Result<Self, RenderError> {
        Self::prepare_with(scene, style, width, height, max_side, ScalarSource::Scene)
    }

    /// [`Frame::prepare`] with the particle scalar from `scalars` (the
    /// scene's positions and scalars are not looked at for a device source).
    pub(crate) fn prepare_with(
        scene: &Scene<'_>,
        style: &Style,
        width: u32,
        height: u32,
        max_side: u32,
        scalars: ScalarSource<'_>,
    ) -> Result<Self, RenderError> {
        if width == 0 || height == 0 || width > max_side || height > max_side {
            return Err(RenderError::InvalidSize {
                width,
                height,
                max: max_side,
            });
        }
        let world = scene.world;
        let size = world.size();
        if !(world.min.is_finite() && world.max.is_finite() && size.x > 0.0 && size.y > 0.0) {
            return Err(RenderError::InvalidWorld {
                min: world.min.to_array(),
                max: world.max.to_array(),
            });
        }
        if let ScalarSource::Scene = scalars
            && let Some(values) = scene.scalars
            && values.len() != scene.positions.len()
        {
            return Err(RenderError::LengthMismatch {
                what: "scalars",
                found: values.len(),
                expected: scene.positions.len(),
                per: "particle",
            });
        }
        for wall in scene.walls {
            if let Some(scalars) = wall.scalars
                && scalars.len() != wall.points.len()
            {
                return Err(RenderError::LengthMismatch {
                    what: "wall scalars",
                    found: scalars.len(),
                    expected: wall.points.len(),
                    per: "wall vertex",
                });
            }
        }
        check_style(
            "particle_radius",
            style.particle_radius,
            style.particle_radius >= 0.0,
            "finite and >= 0",
        )?;
        check_style(
            "wall_thickness",
            style.wall_thickness,
            style.wall_thickness >= 0.0,
            "finite and >= 0 pixels",
        )?;
        let surface = &style.surface;
        if style.mode == Mode::Surface {
            check_style(
                "surface.particle_spacing",
                surface.particle_spacing,
                surface.particle_spacing > 0.0,
                "finite and > 0",
            )?;
            check_style(
                "surface.kernel_radius",
                surface.kernel_radius,
                surface.kernel_radius > 0.0,
                "finite and > 0 spacings",
            )?;
            check_style(
                "surface.threshold",
                surface.threshold,
                surface.threshold > 0.0,
                "finite and > 0",
            )?;
            check_style(
                "surface.depth_pixels",
                surface.depth_pixels,
                surface.depth_pixels > 0.0,
                "finite and > 0",
            )?;
            check_style(
                "surface.rim_pixels",
                surface.rim_pixels,
                surface.rim_pixels > 0.0,
                "finite and > 0",
            )?;
        }

        let (has_scalars, range_values) = match scalars {
            ScalarSource::Scene => (scene.scalars.is_some(), scene.scalars.unwrap_or(&[])),
            ScalarSource::Device { present, extent } => (present, extent),
        };
        let (range_min, range_max) = style.range.resolve(range_values);
        let wall_values: Vec<f32> = scene
            .walls
            .iter()
            .filter_map(|w| w.scalars)
            .flatten()
            .copied()
            .collect();
        let (wall_min, wall_max) = style.wall_range.resolve(&wall_values);

        // Colour-bar panel at the right; the world is fitted into the rest.
        let text_scale = (height / 270).max(1);
        let pad = 4 * text_scale;
        let text = style.text_color.to_array();
        let mut over = Vec::new();
        let mut panel_width = 0;
        let bar = style.color_bar.and_then(|source| {
            let (lo, hi, lut, used) = match source {
                ColorBarSource::Particles => (range_min, range_max, 1, has_scalars),
                ColorBarSource::Walls => (wall_min, wall_max, 2, !wall_values.is_empty()),
            };
            used.then_some((lo, hi, lut))
        });
        let glyph = font::GLYPH_HEIGHT * text_scale;
        let label = style.color_bar_label.as_str();
        if let Some((lo, hi, lut)) = bar {
            let top_label = font::format_value(hi);
            let bottom_label = font::format_value(lo);
            let label_width = font::text_width(&top_label, text_scale)
                .max(font::text_width(&bottom_label, text_scale))
                .max(font::text_width(label, text_scale));
            let bar_width = 4 * text_scale + 4;
            let width_needed = label_width.max(bar_width) + 2 * pad;
            // The quantity (if any) on top, then the top value, the bar, the
            // bottom value.
            let quantity = if label.is_empty() { 0 } else { pad + glyph };
            let bar_top = 2 * pad + glyph + quantity;
            let bar_bottom = height.saturating_sub(2 * pad + glyph);
            if width_needed * 2 < width && bar_bottom > bar_top + 4 {
                panel_width = width_needed;
                let x0 = width - panel_width;
                let bar_x = x0 + (panel_width - bar_width) / 2;
                let border = (text_scale / 2).max(1);
                over.push(OverlayRect::solid(
                    [bar_x, bar_top, bar_x + bar_width, bar_bottom],
                    text,
                ));
                let mut ramp = OverlayRect::solid(
                    [
                        bar_x + border,
                        bar_top + border,
                        bar_x + bar_width - border,
                        bar_bottom - border,
                    ],
                    [1.0; 4],
                );
                ramp.lut = lut;
                over.push(ramp);
                let mut labels = vec![
                    (top_label.as_str(), pad + quantity),
                    (bottom_label.as_str(), bar_bottom + pad),
                ];
                if !label.is_empty() {
                    labels.push((label, pad));
                }
                for (label, y) in labels {
                    let x = x0 + (panel_width - font::text_width(label, text_scale)) / 2;
                    over.extend(
                        font::layout(label, x, y, text_scale)
                            .into_iter()
                            .map(|r| OverlayRect::solid(r, text)),
                    );
                }
            }
        }

        // Strips above and below the world rectangle for the time and the
        // length scale, so that no label lies on the geometry.
        let strip = glyph + 2 * pad;
        let time_label = scene
            .time
            .filter(|_| style.show_time)
            .map(|t| format!("t = {t:.3} s"));
        let header = if time_label.is_some() && height > 4 * strip {
            strip
        } else {
            0
        };
        let footer = if style.scale_bar.is_some() && height > 4 * strip {
            strip
        } else {
            0
        };
        let available = Vec2::new(
            (width - panel_width) as f32,
            (height - header - footer) as f32,
        );
        let scale = (available.x / size.x).min(available.y / size.y);
        let offset = (available - size * scale) * 0.5 + Vec2::new(0.0, header as f32);
        let viewport = [
            offset.x.round().max(0.0) as u32,
            offset.y.round().max(0.0) as u32,
            ((offset.x + size.x * scale).round() as u32).clamp(1, width - panel_width),
            ((offset.y + size.y * scale).round() as u32).clamp(1, height),
        ];
        let under = vec![OverlayRect::solid(viewport, style.background.to_array())];

        if let Some(label) = time_label
            && header > 0
        {
            over.extend(
                font::layout(
                    &label,
                    viewport[0] + pad,
                    viewport[1].saturating_sub(pad + glyph),
                    text_scale,
                )
                .into_iter()
                .map(|r| OverlayRect::solid(r, text)),
            );
        }
        if let Some(unit) = style.scale_bar
            && footer > 0
        {
            // The largest 1, 2 or 5 × 10ⁿ that is at most a quarter of the
            // world's width.
            let target = 0.25 * size.x;
            let decade = 10f32.powf(target.log10().floor());
            let length = [5.0, 2.0, 1.0]
                .into_iter()
                .map(|m| m * decade)
                .find(|&l| l <= target)
                .unwrap_or(decade);
            let pixels = (length * scale).round() as u32;
            let (x0, y0) = (viewport[0] + pad, viewport[3] + pad);
            let thickness = text_scale.max(2);
            if pixels >= 2 {
                over.push(OverlayRect::solid(
                    [
                        x0,
                        y0 + glyph / 2 - thickness / 2,
                        x0 + pixels,
                        y0 + glyph / 2 - thickness / 2 + thickness,
                    ],
                    text,
                ));
                let label = format!("{} {unit}", font::format_value(length));
                over.extend(
                    font::layout(&label, x0 + pixels + pad, y0, text_scale)
                        .into_iter()
                        .map(|r| OverlayRect::solid(r, text)),
                );
            }
        }

        let frame_to_pixels = |p: Vec2| {
            Vec2::new(
                offset.x + (p.x - world.min.x) * scale,
                offset.y + (world.max.y - p.y) * scale,
            )
        };
        let wall_inv_span = 1.0 / (wall_max - wall_min);
        let normalize_wall = |s: f32| {
            let t = (s - wall_min) * wall_inv_span;
            if t.is_finite() { t } else { 0.0 }
        };
        let mut segments = Vec::new();
        for wall in scene.walls {
            let n = wall.points.len();
            let count = if wall.closed && n > 2 {
                n
            } else {
                n.saturating_sub(1)
            };
            for i in 0..count {
                let j = (i + 1) % n;
                let (a, b) = (wall.points[i], wall.points[j]);
                if !(a.is_finite() && b.is_finite()) {
                    continue;
                }
                let (ta, tb) = wall
                    .scalars
                    .map_or((0.0, 0.0), |s| (normalize_wall(s[i]), normalize_wall(s[j])));
                segments.push(Segment {
                    a: frame_to_pixels(a).to_array(),
                    b: frame_to_pixels(b).to_array(),
                    ta,
                    tb,
                    use_lut: u32::from(wall.scalars.is_some()),
                    _pad: 0,
                    color: style.wall_color.to_array(),
                });
            }
        }

        let spacing = surface.particle_spacing * scale;
        let kernel_radius = (surface.kernel_radius * spacing).max(MIN_KERNEL_RADIUS);
        let kernel_amplitude =
            spacing * spacing / (std::f32::consts::PI * kernel_radius * kernel_radius / 4.0);
        Ok(Self {
            width,
            height,
            mode: style.mode,
            world_min: world.min,
            world_max: world.max,
            offset,
            scale,
            viewport,
            point_radius: (style.particle_radius * scale).max(MIN_POINT_RADIUS),
            kernel_radius,
            kernel_amplitude,
            threshold: surface.threshold,
            depth_pixels: surface.depth_pixels,
            rim_pixels: surface.rim_pixels,
            shallow: surface.shallow.to_array(),
            deep: surface.deep.to_array(),
            highlight: surface.highlight.to_array(),
            letterbox: style.letterbox.to_array(),
            particle_color: style.particle_color.to_array(),
            use_lut: has_scalars,
            range_min,
            range_inv_span: 1.0 / (range_max - range_min),
            particle_lut: style.colormap.table(),
            wall_lut: style.wall_colormap.table(),
            wall_half_width: 0.5 * style.wall_thickness,
            segments,
            under,
            over,
        })
    }

    /// World position to pixel position (y down), the formula of the particle shaders.
    #[inline]
    pub(crate) fn to_pixels(&self, p: Vec2) -> Vec2 {
        Vec2::new(
            self.offset.x + (p.x - self.world_min.x) * self.scale,
            self.offset.y + (self.world_max.y - p.y) * self.scale,
        )
    }

    /// A particle scalar made safe for the colormap: non-finite values draw as the range minimum.
    #[inline]
    pub(crate) fn sanitize(&self, scalar: f32) -> f32 {
        if scalar.is_finite() {
            scalar
        } else {
            self.range_min
        }
    }
}

/// Coverage of a pixel whose centre is `distance` pixels from a disc (or
/// thick line) edge at `radius`: a one-pixel linear ramp centred on the edge.
#[inline]
pub(crate) fn edge_coverage(radius: f32, distance: f32) -> f32 {
    (radius - distance + 0.5).clamp(0.0, 1.0)
}

/// The splat kernel `A (1 − q²)³` at squared distance `d2` (pixels²), with
/// `q² = d2 · inverse_radius2`; zero beyond the radius.
#[inline]
pub(crate) fn splat_weight(d2: f32, inverse_radius2: f32, amplitude: f32) -> f32 {
    let s = (1.0 - d2 * inverse_radius2).max(0.0);
    amplitude * s * s * s
}

/// WGSL's `smoothstep`.
#[inline]
pub(crate) fn smoothstep(low: f32, high: f32, x: f32) -> f32 {
    let t = ((x - low) / (high - low)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[inline]
fn mix(a: [f32; 4], b: [f32; 4], t: f32) -> [f32; 4] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
        a[3] + (b[3] - a[3]) * t,
    ]
}

/// The liquid shading of `surface_shade.wgsl`: from the field value and its
/// central-difference gradient to a premultiplied colour, `None` outside.
#[inline]
pub(crate) fn shade_surface(frame: &Frame, f: f32, gx: f32, gy: f32) -> Option<[f32; 4]> {
    let g = (gx * gx + gy * gy).sqrt().max(1e-6);
    let distance = (f - frame.threshold) / g;
    let coverage = (distance + 0.5).clamp(0.0, 1.0);
    if coverage <= 0.0 {
        return None;
    }
    let depth = smoothstep(0.0, frame.depth_pixels, distance);
    let base = mix(frame.shallow, frame.deep, depth);
    let light = ((-gx / g) * LIGHT[0] + (-gy / g) * LIGHT[1]).max(0.0);
    let rim = 1.0 - smoothstep(0.0, frame.rim_pixels, distance);
    let c = mix(base, frame.highlight, rim * (0.35 + 0.65 * light));
    let a = coverage * c[3];
    Some([c[0] * a, c[1] * a, c[2] * a, a])
}

/// Smallest positive normal half-precision value (2⁻¹⁴). Splat weights below
/// it are dropped by both renderers, so neither depends on how a GPU treats
/// half-precision subnormals.
pub(crate) const F16_MIN_NORMAL: f32 = 6.103_515_6e-5;

/// Rounds a value in the normal half-precision range (zero allowed) to the
/// nearest half (ties to even): the storage precision of the GPU's `R16Float`
/// density field, which the CPU renderer imitates so that both threshold the
/// same field. Branch-free so that the splat loop vectorises.
#[inline]
pub(crate) fn round_to_f16_normal(x: f32) -> f32 {
    let bits = x.to_bits();
    let lsb = (bits >> 13) & 1;
    f32::from_bits((bits + 0x0FFF + lsb) & !0x1FFF)
}

/// `x.floor()` without a libm call (baseline x86-64 has no rounding
/// instruction); exact for |x| < 2³¹, saturating beyond (callers clamp).
#[inline]
pub(crate) fn floor_fast(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x { t - 1.0 } else { t }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_rounding_matches_known_values() {
        assert_eq!(round_to_f16_normal(0.0), 0.0);
        assert_eq!(round_to_f16_normal(1.0), 1.0);
        // 1 + 2^-11 is a tie between 1 and 1 + 2^-10: ties to even gives 1.
        assert_eq!(round_to_f16_normal(1.0 + 1.0 / 2048.0), 1.0);
        assert_eq!(round_to_f16_normal(1.0 + 3.0 / 2048.0), 1.0 + 2.0 / 1024.0);
        assert_eq!(round_to_f16_normal(0.1), 0.099_975_586);
        assert_eq!(round_to_f16_normal(F16_MIN_NORMAL), F16_MIN_NORMAL);
        assert_eq!(round_to_f16_normal(65504.0), 65504.0);
    }

    #[test]
    fn fast_floor_is_floor() {
        for x in [-2.5f32, -2.0, -0.1, 0.0, 0.1, 0.99, 1.0, 1e6 + 0.5] {
            assert_eq!(floor_fast(x), x.floor(), "{x}");
        }
    }

    #[test]
    fn edge_ramp_is_one_pixel_wide() {
        assert_eq!(edge_coverage(2.0, 1.0), 1.0);
        assert_eq!(edge_coverage(2.0, 2.0), 0.5);
        assert_eq!(edge_coverage(2.0, 2.6), 0.0);
    }
}

/// Where a frame puts the world: the letterbox fit that every renderer uses,
/// for mapping pointer positions back into the world (a viewer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    world_min: Vec2,
    world_max: Vec2,
    offset: Vec2,
    scale: f32,
}

impl Camera {
    /// The camera of `scene` drawn with `style` into `width × height` pixels
    /// (the colour-bar panel, if any, is taken off the right first).
    ///
    /// # Errors
    /// As for [`CpuRenderer::render`](crate::CpuRenderer::render).
    pub fn new(
        scene: &crate::Scene<'_>,
        style: &crate::Style,
        width: u32,
        height: u32,
    ) -> Result<Self, crate::RenderError> {
        let frame = Frame::prepare(scene, style, width, height, MAX_SIDE)?;
        Ok(Self::of(&frame))
    }

    /// The camera of a prepared frame.
    pub(crate) fn of(frame: &Frame) -> Self {
        Self {
            world_min: frame.world_min,
            world_max: frame.world_max,
            offset: frame.offset,
            scale: frame.scale,
        }
    }

    /// Pixels per world unit.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The pixel (x right, y down) of world point `p`.
    pub fn to_pixel(&self, p: Vec2) -> Vec2 {
        Vec2::new(
            self.offset.x + (p.x - self.world_min.x) * self.scale,
            self.offset.y + (self.world_max.y - p.y) * self.scale,
        )
    }

    /// The world point under pixel `q` (the inverse of [`Camera::to_pixel`]).
    pub fn to_world(&self, q: Vec2) -> Vec2 {
        Vec2::new(
            self.world_min.x + (q.x - self.offset.x) / self.scale,
            self.world_max.y - (q.y - self.offset.y) / self.scale,
        )
    }
}

#[cfg(test)]
mod camera_tests {
    use super::*;
    use crate::{Rect, Scene, Style};

    #[test]
    fn camera_round_trips_and_matches_the_letterbox() {
        let positions = [Vec2::new(0.5, 0.5)];
        let scene = Scene::new(Rect::new(Vec2::ZERO, Vec2::new(2.0, 1.0)), &positions);
        let mut style = Style::points(0.01);
        style.color_bar = None;
        style.scale_bar = None;
        let camera = Camera::new(&scene, &style, 400, 400).expect("valid");
        // 2 × 1 world into 400 × 400: 200 px per unit, centred vertically.
        assert_eq!(camera.scale(), 200.0);
        assert_eq!(camera.to_pixel(Vec2::new(0.0, 1.0)), Vec2::new(0.0, 100.0));
        let p = Vec2::new(1.3, 0.2);
        assert!((camera.to_world(camera.to_pixel(p)) - p).length() < 1e-5);
    }

    /// The time, the length scale and the colour bar with its quantity lie
    /// outside the world rectangle, at any image shape: no label is drawn
    /// over the geometry. The scale bar's length is 1, 2 or 5 × 10ⁿ.
    #[test]
    fn labels_and_scales_stay_off_the_geometry() {
        let positions = [Vec2::new(0.5, 0.5), Vec2::new(1.5, 0.7)];
        let scalars = [0.0, 3.0];
        for (world, width, height) in [
            (Vec2::new(4.0, 3.0), 960, 540),
            (Vec2::new(4.0, 3.0), 400, 400),
            (Vec2::new(1.0, 2.0), 600, 800),
            (Vec2::new(0.03, 0.01), 300, 900),
        ] {
            let scene = Scene::new(Rect::new(Vec2::ZERO, world), &positions)
                .with_scalars(&scalars)
                .with_time(1.25);
            let mut style = Style::points(0.01);
            style.color_bar_label = "speed m/s".into();
            let frame = Frame::prepare(&scene, &style, width, height, MAX_SIDE).expect("valid");
            let v = frame.viewport;
            assert!(frame.over.len() > 10, "labels drawn");
            for r in &frame.over {
                let overlaps = r.min[0] < v[2] as f32
                    && r.max[0] > v[0] as f32
                    && r.min[1] < v[3] as f32
                    && r.max[1] > v[1] as f32;
                assert!(
                    !overlaps,
                    "{world} at {width}x{height}: {:?} over {v:?}",
                    r.min
                );
                assert!(r.max[0] <= width as f32 && r.max[1] <= height as f32);
            }
            // The scale bar: the widest solid rectangle below the viewport.
            let bar = frame
                .over
                .iter()
                .filter(|r| r.min[1] >= v[3] as f32)
                .map(|r| r.max[0] - r.min[0])
                .fold(0.0, f32::max);
            let length = bar / frame.scale;
            let mantissa = length / 10f32.powf(length.log10().floor());
            assert!(
                [1.0f32, 2.0, 5.0]
                    .iter()
                    .any(|m| (m - mantissa).abs() < 0.05),
                "{world}: scale bar of {length}"
            );
            assert!(length <= 0.25 * world.x * 1.01);
        }
    }
}
