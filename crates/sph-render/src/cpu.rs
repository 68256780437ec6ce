//! The CPU reference renderer: the same picture as the GPU path, drawn with
//! rayon over horizontal bands of the image.
//!
//! It restates the GPU pipeline step by step: particles are binned into
//! bands in index order (so overlapping discs blend in the same order as the
//! GPU's instances), each blend is rounded to the 8-bit target precision, and
//! the density field is accumulated at half precision like the GPU's
//! `R16Float` texture. The output does not depend on the thread count.

use glam::Vec2;
use image::RgbaImage;
use rayon::prelude::*;

use crate::RenderError;
use crate::colormap::lookup;
use crate::frame::{
    F16_MIN_NORMAL, Frame, MAX_SIDE, OverlayRect, edge_coverage, floor_fast, round_to_f16_normal,
    shade_surface, splat_weight,
};
use crate::scene::{Mode, Scene, Style};

/// Rows per band: the unit of parallel work and of particle binning.
const BAND: usize = 16;

/// Draws a [`Scene`] into an [`RgbaImage`] on the CPU (rayon), pixel for
/// pixel the picture [`GpuRenderer`](crate::GpuRenderer) draws.
#[derive(Debug, Clone, Copy, Default)]
pub struct CpuRenderer {
    _private: (),
}

impl CpuRenderer {
    /// A renderer using rayon's global thread pool.
    pub fn new() -> Self {
        Self::default()
    }

    /// Renders `scene` in `style` at `width`×`height` pixels.
    ///
    /// # Errors
    /// [`RenderError::InvalidSize`] for a zero or too large side,
    /// [`RenderError::InvalidWorld`], [`RenderError::LengthMismatch`] and
    /// [`RenderError::InvalidStyle`] for bad input.
    pub fn render(
        &self,
        scene: &Scene<'_>,
        style: &Style,
        width: u32,
        height: u32,
    ) -> Result<RgbaImage, RenderError> {
        let frame = Frame::prepare(scene, style, width, height, MAX_SIDE)?;
        Ok(render_frame(&frame, scene))
    }
}

/// Particle indices per band, in index order (compressed rows).
struct Bins {
    offsets: Vec<u32>,
    indices: Vec<u32>,
}

impl Bins {
    fn band(&self, band: usize) -> &[u32] {
        &self.indices[self.offsets[band] as usize..self.offsets[band + 1] as usize]
    }
}

/// The inclusive pixel range whose centres lie within `extent` of `center`,
/// clipped to `[lo, hi)`; `None` if empty.
#[inline]
fn pixel_span(center: f32, extent: f32, lo: u32, hi: u32) -> Option<(usize, usize)> {
    let first = (-floor_fast(-(center - extent - 0.5))).max(lo as f32);
    let last = floor_fast(center + extent - 0.5).min(hi as f32 - 1.0);
    (first <= last).then_some((first as usize, last as usize))
}

fn bin(frame: &Frame, centers: &[Vec2], extent: f32, bands: usize) -> Bins {
    let [x0, y0, x1, y1] = frame.viewport;
    let spans: Vec<Option<(u32, u32)>> = centers
        .par_iter()
        .map(|c| {
            if !c.is_finite() {
                return None;
            }
            pixel_span(c.x, extent, x0, x1)?;
            let (first, last) = pixel_span(c.y, extent, y0, y1)?;
            Some(((first / BAND) as u32, (last / BAND) as u32))
        })
        .collect();
    let mut counts = vec![0u32; bands + 1];
    for &(b0, b1) in spans.iter().flatten() {
        for b in b0..=b1 {
            counts[b as usize + 1] += 1;
        }
    }
    for b in 0..bands {
        counts[b + 1] += counts[b];
    }
    let mut cursor = counts.clone();
    let mut indices = vec![0u32; counts[bands] as usize];
    for (i, span) in spans.iter().enumerate() {
        if let Some((b0, b1)) = *span {
            for b in b0..=b1 {
                indices[cursor[b as usize] as usize] = i as u32;
                cursor[b as usize] += 1;
            }
        }
    }
    Bins {
        offsets: counts,
        indices,
    }
}

/// A band of the image being composited, stored at the GPU target's 8 bits per channel.
struct Band<'a> {
    pixels: &'a mut [u8],
    width: usize,
    y0: usize,
    rows: usize,
}

impl Band<'_> {
    /// Premultiplied "over", then rounding to the target's 8 bits (the
    /// saturating cast clamps to [0, 255]).
    #[inline]
    fn blend(&mut self, x: usize, y: usize, src: [f32; 4]) {
        let i = 4 * ((y - self.y0) * self.width + x);
        let dst = &mut self.pixels[i..i + 4];
        let keep = (1.0 - src[3]) * (1.0 / 255.0);
        for c in 0..4 {
            dst[c] = (src[c] * 255.0 + f32::from(dst[c]) * 255.0 * keep + 0.5) as u8;
        }
    }

    /// The band's rows within `[lo, hi)`.
    fn rows_within(&self, lo: usize, hi: usize) -> (usize, usize) {
        (lo.max(self.y0), hi.min(self.y0 + self.rows))
    }
}

fn premultiply(c: [f32; 4], coverage: f32) -> [f32; 4] {
    let a = c[3] * coverage;
    [c[0] * a, c[1] * a, c[2] * a, a]
}

fn draw_rects(frame: &Frame, band: &mut Band<'_>, rects: &[OverlayRect]) {
    for rect in rects {
        let (top, bottom) = band.rows_within(rect.min[1] as usize, rect.max[1] as usize);
        // Labels and the colour bar may reach past a very small image: clip.
        let right = (rect.max[0] as usize).min(band.width);
        let left = (rect.min[0] as usize).min(right);
        let height = rect.max[1] - rect.min[1];
        for y in top..bottom {
            let color = match rect.lut {
                0 => rect.color,
                lut => {
                    let t = (rect.max[1] - (y as f32 + 0.5)) / height;
                    let table = if lut == 1 {
                        &frame.particle_lut
                    } else {
                        &frame.wall_lut
                    };
                    lookup(table, t)
                }
            };
            let src = premultiply(color, 1.0);
            if src[3] >= 1.0 {
                // Opaque: the blend reduces to storing the source.
                let bytes = src.map(|v| (v * 255.0 + 0.5) as u8);
                let row = &mut band.pixels[4 * ((y - band.y0) * band.width + left)
                    ..4 * ((y - band.y0) * band.width + right)];
                for pixel in row.chunks_exact_mut(4) {
                    pixel.copy_from_slice(&bytes);
                }
            } else {
                for x in left..right {
                    band.blend(x, y, src);
                }
            }
        }
    }
}

fn draw_discs(
    frame: &Frame,
    scene: &Scene<'_>,
    centers: &[Vec2],
    indices: &[u32],
    band: &mut Band<'_>,
) {
    let [vx0, vy0, vx1, vy1] = frame.viewport;
    let (top, bottom) = band.rows_within(vy0 as usize, vy1 as usize);
    if top >= bottom {
        return;
    }
    let radius = frame.point_radius;
    let extent = radius + 0.5;
    for &i in indices {
        let i = i as usize;
        let c = centers[i];
        let color = match scene.scalars {
            Some(s) if frame.use_lut => lookup(
                &frame.particle_lut,
                (frame.sanitize(s[i]) - frame.range_min) * frame.range_inv_span,
            ),
            _ => frame.particle_color,
        };
        let (Some((x0, x1)), Some((y0, y1))) = (
            pixel_span(c.x, extent, vx0, vx1),
            pixel_span(c.y, extent, top as u32, bottom as u32),
        ) else {
            continue;
        };
        for y in y0..=y1 {
            let dy = y as f32 + 0.5 - c.y;
            for x in x0..=x1 {
                let dx = x as f32 + 0.5 - c.x;
                let d2 = dx * dx + dy * dy;
                if d2 >= extent * extent {
                    continue;
                }
                let coverage = edge_coverage(radius, d2.sqrt());
                if coverage > 0.0 {
                    band.blend(x, y, premultiply(color, coverage));
                }
            }
        }
    }
}

fn draw_walls(frame: &Frame, band: &mut Band<'_>) {
    let [vx0, vy0, vx1, vy1] = frame.viewport;
    let (top, bottom) = band.rows_within(vy0 as usize, vy1 as usize);
    if top >= bottom {
        return;
    }
    let half = frame.wall_half_width;
    let extent = half + 1.0;
    for segment in &frame.segments {
        let a = Vec2::from(segment.a);
        let b = Vec2::from(segment.b);
        let (lo, hi) = (a.min(b), a.max(b));
        let (Some((x0, x1)), Some((y0, y1))) = (
            pixel_span((lo.x + hi.x) * 0.5, (hi.x - lo.x) * 0.5 + extent, vx0, vx1),
            pixel_span(
                (lo.y + hi.y) * 0.5,
                (hi.y - lo.y) * 0.5 + extent,
                top as u32,
                bottom as u32,
            ),
        ) else {
            continue;
        };
        let ba = b - a;
        let length2 = ba.dot(ba);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let pa = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) - a;
                let h = if length2 > 1e-12 {
                    (pa.dot(ba) / length2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let coverage = edge_coverage(half, (pa - ba * h).length());
                if coverage <= 0.0 {
                    continue;
                }
                let color = if segment.use_lut == 1 {
                    lookup(&frame.wall_lut, segment.ta + (segment.tb - segment.ta) * h)
                } else {
                    segment.color
                };
                band.blend(x, y, premultiply(color, coverage));
            }
        }
    }
}

/// The density field at half precision, accumulated in particle order.
fn splat_field(frame: &Frame, centers: &[Vec2], bins: &Bins) -> Vec<f32> {
    let width = frame.width as usize;
    let [vx0, vy0, vx1, vy1] = frame.viewport;
    let radius = frame.kernel_radius;
    let inverse_radius2 = 1.0 / (radius * radius);
    let amplitude = frame.kernel_amplitude;
    let mut field = vec![0.0f32; width * frame.height as usize];
    field
        .par_chunks_mut(BAND * width)
        .enumerate()
        .for_each(|(band, rows)| {
            let y_first = band * BAND;
            let y_end = y_first + rows.len() / width;
            let top = y_first.max(vy0 as usize) as u32;
            let bottom = y_end.min(vy1 as usize) as u32;
            if top >= bottom {
                return;
            }
            for &i in bins.band(band) {
                let c = centers[i as usize];
                let Some((y0, y1)) = pixel_span(c.y, radius, top, bottom) else {
                    continue;
                };
                for y in y0..=y1 {
                    let dy = y as f32 + 0.5 - c.y;
                    // Only the chord of this row inside the kernel (plus a
                    // pixel of slack; the weight test below is exact).
                    let chord = (radius * radius - dy * dy).max(0.0).sqrt() + 0.5;
                    let Some((x0, x1)) = pixel_span(c.x, chord, vx0, vx1) else {
                        continue;
                    };
                    let row = &mut rows[(y - y_first) * width..][x0..=x1];
                    let dy2 = dy * dy;
                    let x_start = x0 as f32 + 0.5 - c.x;
                    // Branch-free so that it vectorises; weights below the
                    // smallest normal half are dropped, as the splat shader does.
                    for (k, value) in row.iter_mut().enumerate() {
                        let dx = x_start + k as f32;
                        let w = splat_weight(dx * dx + dy2, inverse_radius2, amplitude);
                        let sum = round_to_f16_normal(*value + round_to_f16_normal(w));
                        *value = if w >= F16_MIN_NORMAL { sum } else { *value };
                    }
                }
            }
        });
    field
}

fn draw_surface(frame: &Frame, field: &[f32], band: &mut Band<'_>) {
    let [vx0, vy0, vx1, vy1] = frame.viewport;
    let (top, bottom) = band.rows_within(vy0 as usize, vy1 as usize);
    let (w, h) = (frame.width as usize, frame.height as usize);
    let at = |x: usize, y: usize| field[y * w + x];
    for y in top..bottom {
        let (up, down) = (y.saturating_sub(1), (y + 1).min(h - 1));
        for x in vx0 as usize..vx1 as usize {
            let (left, right) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let f = at(x, y);
            let (l, r, u, d) = (at(left, y), at(right, y), at(x, up), at(x, down));
            if f == 0.0 && l == 0.0 && r == 0.0 && u == 0.0 && d == 0.0 {
                continue; // an empty neighbourhood is outside the liquid
            }
            let gx = (r - l) * 0.5;
            let gy = (d - u) * 0.5;
            if let Some(src) = shade_surface(frame, f, gx, gy) {
                band.blend(x, y, src);
            }
        }
    }
}

fn render_frame(frame: &Frame, scene: &Scene<'_>) -> RgbaImage {
    let (width, height) = (frame.width as usize, frame.height as usize);
    let bands = height.div_ceil(BAND);
    let centers: Vec<Vec2> = scene
        .positions
        .par_iter()
        .map(|&p| frame.to_pixels(p))
        .collect();
    let extent = match frame.mode {
        Mode::Points => frame.point_radius + 0.5,
        Mode::Surface => frame.kernel_radius,
    };
    let bins = bin(frame, &centers, extent, bands);
    let field = (frame.mode == Mode::Surface).then(|| splat_field(frame, &centers, &bins));
    let clear = frame.letterbox.map(|v| (v * 255.0 + 0.5) as u8);

    let mut bytes = vec![0u8; width * height * 4];
    bytes
        .par_chunks_mut(BAND * width * 4)
        .enumerate()
        .for_each(|(index, out)| {
            let rows = out.len() / (width * 4);
            for pixel in out.chunks_exact_mut(4) {
                pixel.copy_from_slice(&clear);
            }
            let mut band = Band {
                pixels: out,
                width,
                y0: index * BAND,
                rows,
            };
            draw_rects(frame, &mut band, &frame.under);
            match &field {
                None => draw_discs(frame, scene, &centers, bins.band(index), &mut band),
                Some(field) => draw_surface(frame, field, &mut band),
            }
            draw_walls(frame, &mut band);
            draw_rects(frame, &mut band, &frame.over);
        });
    RgbaImage::from_raw(frame.width, frame.height, bytes)
        .expect("the buffer holds exactly width × height RGBA pixels")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Rect, Scene, Style};

    #[test]
    fn tiny_images_with_labels_and_colour_bar_do_not_panic() {
        let positions = [Vec2::new(0.5, 0.5), Vec2::new(0.2, 0.7)];
        let scalars = [0.0, 1.0];
        let scene = Scene::new(Rect::new(Vec2::ZERO, Vec2::ONE), &positions)
            .with_scalars(&scalars)
            .with_time(12.345);
        for (w, h) in [(1, 1), (16, 16), (64, 96), (96, 64), (7, 300)] {
            for style in [Style::points(0.05), Style::surface(0.1)] {
                let image = CpuRenderer::new()
                    .render(&scene, &style, w, h)
                    .expect("renders");
                assert_eq!(image.dimensions(), (w, h));
            }
        }
    }
}
