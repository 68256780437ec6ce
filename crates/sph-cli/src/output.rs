//! Output writers: every file is written to a temporary name beside its
//! destination and renamed into place, so a reader (or a crash) never sees
//! half a file.
//!
//! - particle data per frame: VTK XML PolyData (`.vtp`, binary or ASCII, and
//!   the walls, with a `.pvd` collection so ParaView opens the series; see
//!   [`crate::vtk`]; [`vtp`] here is the original ASCII writer) or CSV;
//! - the tables `frames.csv` and `diagnostics.csv`, and `summary.json`;
//! - PNG plots (plotters, with an embedded font so labels render anywhere).

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::Context as _;
use glam::Vec2;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// Writes `bytes` to `path` atomically (temporary file + rename).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let temporary = temporary_path(path);
    let result = (|| {
        let mut file = fs::File::create(&temporary)?;
        file.write_all(bytes)?;
        file.sync_data()?;
        fs::rename(&temporary, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&temporary);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// `dir/.name.tmp` for `dir/name`.
pub fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.tmp"))
}

/// The per-particle fields written for a frame.
pub struct ParticleFrame<'a> {
    /// Positions (m).
    pub positions: &'a [Vec2],
    /// Velocities (m/s).
    pub velocities: &'a [Vec2],
    /// Densities (kg/m³).
    pub densities: &'a [f32],
    /// Pressures (Pa).
    pub pressures: &'a [f32],
    /// Vorticity (1/s); written to VTK when it has one value per particle.
    pub vorticity: &'a [f32],
    /// Stable ids.
    pub ids: &'a [u32],
}

/// One frame as VTK XML PolyData (ASCII): points with vertex cells, and
/// point data `velocity` (3 components), `density`, `pressure`, `speed`,
/// `vorticity` (when given) and `id`.
pub fn vtp(frame: &ParticleFrame<'_>, time: f64) -> String {
    let n = frame.positions.len();
    let mut s = String::with_capacity(n * 120 + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    s.push_str("  <PolyData>\n");
    let _ = writeln!(s, "    <FieldData>");
    let _ = writeln!(
        s,
        "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{time}</DataArray>"
    );
    let _ = writeln!(s, "    </FieldData>");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    s.push_str("      <PointData Scalars=\"density\" Vectors=\"velocity\">\n");
    array(&mut s, "Float32", "velocity", 3, |s| {
        for v in frame.velocities {
            let _ = write!(s, "{} {} 0 ", v.x, v.y);
        }
    });
    array(&mut s, "Float32", "density", 1, |s| {
        for d in frame.densities {
            let _ = write!(s, "{d} ");
        }
    });
    array(&mut s, "Float32", "pressure", 1, |s| {
        for p in frame.pressures {
            let _ = write!(s, "{p} ");
        }
    });
    array(&mut s, "Float32", "speed", 1, |s| {
        for v in frame.velocities {
            let _ = write!(s, "{} ", v.length());
        }
    });
    if frame.vorticity.len() == n {
        array(&mut s, "Float32", "vorticity", 1, |s| {
            for w in frame.vorticity {
                let _ = write!(s, "{w} ");
            }
        });
    }
    array(&mut s, "UInt32", "id", 1, |s| {
        for id in frame.ids {
            let _ = write!(s, "{id} ");
        }
    });
    s.push_str("      </PointData>\n      <Points>\n");
    array(&mut s, "Float32", "position", 3, |s| {
        for x in frame.positions {
            let _ = write!(s, "{} {} 0 ", x.x, x.y);
        }
    });
    s.push_str("      </Points>\n      <Verts>\n");
    array(&mut s, "Int64", "connectivity", 1, |s| {
        for k in 0..n {
            let _ = write!(s, "{k} ");
        }
    });
    array(&mut s, "Int64", "offsets", 1, |s| {
        for k in 1..=n {
            let _ = write!(s, "{k} ");
        }
    });
    s.push_str("      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    s
}

fn array(s: &mut String, kind: &str, name: &str, components: u32, body: impl FnOnce(&mut String)) {
    let _ = write!(
        s,
        "        <DataArray type=\"{kind}\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"ascii\">"
    );
    body(s);
    s.push_str("</DataArray>\n");
}

/// A ParaView collection of `(time, relative file name)` pairs.
pub fn pvd(entries: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (time, file) in entries {
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{time}\" group=\"\" part=\"0\" file=\"{file}\"/>"
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

/// One frame as CSV: `x,y,vx,vy,density,pressure`.
pub fn particle_csv(frame: &ParticleFrame<'_>) -> String {
    let mut s = String::with_capacity(frame.positions.len() * 64 + 64);
    s.push_str("x,y,vx,vy,density,pressure\n");
    for k in 0..frame.positions.len() {
        let (x, v) = (frame.positions[k], frame.velocities[k]);
        let _ = writeln!(
            s,
            "{},{},{},{},{},{}",
            x.x, x.y, v.x, v.y, frame.densities[k], frame.pressures[k]
        );
    }
    s
}

/// One row of `diagnostics.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct DiagnosticsRow {
    /// Simulated time (s).
    pub time: f64,
    /// The last step (s).
    pub dt: f64,
    /// Which limit set it.
    pub limit: String,
    /// Kinetic energy (J per metre of depth).
    pub kinetic: f64,
    /// Potential energy relative to y = 0 (J/m).
    pub potential: f64,
    /// Largest |ρ/ρ0 − 1|.
    pub max_density_error: f64,
    /// Fluid particles.
    pub particles: usize,
    /// Created by inflows so far.
    pub created: u64,
    /// Removed by outflows so far.
    pub removed: u64,
    /// Particles outside the domain with no opening to account for them.
    pub escaped: u64,
    /// DFSPH: iterations of the step's divergence solve (0 under WCSPH).
    pub divergence_iterations: u32,
    /// DFSPH: mean compression rate times the step the divergence solve reached.
    pub divergence_error: f64,
    /// DFSPH: iterations of the step's density solve (0 under WCSPH).
    pub density_iterations: u32,
    /// DFSPH: mean predicted compression the density solve reached.
    pub density_error: f64,
}

/// The header of `diagnostics.csv`.
pub const DIAGNOSTICS_HEADER: &str = "time_s,dt_s,dt_limit,kinetic_energy_j_per_m,potential_energy_j_per_m,max_density_error,particles,created,removed,escaped,divergence_iterations,divergence_error,density_iterations,density_error";

impl DiagnosticsRow {
    /// The CSV line (no newline).
    pub fn csv(&self) -> String {
        format!(
            "{:.9},{:.6e},{},{:.9e},{:.9e},{:.6e},{},{},{},{},{},{:.6e},{},{:.6e}",
            self.time,
            self.dt,
            self.limit,
            self.kinetic,
            self.potential,
            self.max_density_error,
            self.particles,
            self.created,
            self.removed,
            self.escaped,
            self.divergence_iterations,
            self.divergence_error,
            self.density_iterations,
            self.density_error
        )
    }

    /// Parses a line written by [`DiagnosticsRow::csv`].
    pub fn parse(line: &str) -> Option<Self> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 14 {
            return None;
        }
        Some(Self {
            time: f[0].parse().ok()?,
            dt: f[1].parse().ok()?,
            limit: f[2].to_string(),
            kinetic: f[3].parse().ok()?,
            potential: f[4].parse().ok()?,
            max_density_error: f[5].parse().ok()?,
            particles: f[6].parse().ok()?,
            created: f[7].parse().ok()?,
            removed: f[8].parse().ok()?,
            escaped: f[9].parse().ok()?,
            divergence_iterations: f[10].parse().ok()?,
            divergence_error: f[11].parse().ok()?,
            density_iterations: f[12].parse().ok()?,
            density_error: f[13].parse().ok()?,
        })
    }
}

/// One line plot panel: a title, axis labels and named series.
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// `(legend, points)`.
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSansMono.ttf");
static REGISTER: Once = Once::new();

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// Draws `panels` stacked vertically (each `width × panel_height`) into a PNG at `path`.
pub fn plot_png(
    path: &Path,
    panels: &[Panel],
    width: u32,
    panel_height: u32,
) -> anyhow::Result<()> {
    REGISTER.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
    let height = panel_height * panels.len().max(1) as u32;
    let mut buffer = vec![0u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (panel, area) in panels.iter().zip(areas) {
            draw_panel(&area, panel)?;
        }
        root.present().map_err(plot_error)?;
    }
    let image = image::RgbImage::from_raw(width, height, buffer)
        .ok_or_else(|| anyhow::anyhow!("plot buffer has the wrong size"))?;
    let mut png = Vec::new();
    image.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    atomic_write(path, &png)
}

fn plot_error(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("plot: {e}")
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    panel: &Panel,
) -> anyhow::Result<()> {
    let finite = || {
        panel
            .series
            .iter()
            .flat_map(|(_, p)| p.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
    };
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in finite() {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 >= x1 {
        (x0, x1) = (if x0 == f64::MAX { 0.0 } else { x0 }, x0.max(0.0) + 1.0);
    }
    if y0 >= y1 {
        let base = if y0 == f64::MAX { 0.0 } else { y0 };
        (y0, y1) = (base - 0.5, base + 0.5);
    }
    let pad = 0.05 * (y1 - y0);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style(("sans-serif", 13))
        .y_label_formatter(&|v| axis_label(*v))
        .draw()
        .map_err(plot_error)?;
    for (k, (label, points)) in panel.series.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                points
                    .iter()
                    .copied()
                    .filter(|p| p.0.is_finite() && p.1.is_finite()),
                color.stroke_width(2),
            ))
            .map_err(plot_error)?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    if panel.series.len() > 1 {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(plot_error)?;
    }
    Ok(())
}

/// A tick label: plain for moderate magnitudes, scientific otherwise.
fn axis_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-2..1e4).contains(&a) {
        format!("{v:.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{v:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagnostics_rows_round_trip_through_csv() {
        let row = DiagnosticsRow {
            time: 0.125,
            dt: 1.5e-4,
            limit: "sound_speed".into(),
            kinetic: 12.5,
            potential: -3.25,
            max_density_error: 0.0123,
            particles: 500,
            created: 3,
            removed: 1,
            escaped: 0,
            divergence_iterations: 7,
            divergence_error: 8.5e-4,
            density_iterations: 3,
            density_error: 4.25e-4,
        };
        let parsed = DiagnosticsRow::parse(&row.csv()).expect("parses");
        assert_eq!(parsed.density_iterations, 3);
        assert!((parsed.density_error - 4.25e-4).abs() < 1e-12);
        assert_eq!(parsed.limit, row.limit);
        assert_eq!(parsed.particles, 500);
        assert!((parsed.kinetic - 12.5).abs() < 1e-9);
    }

    #[test]
    fn atomic_write_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("a.txt");
        atomic_write(&path, b"one").expect("write");
        atomic_write(&path, b"two").expect("overwrite");
        assert_eq!(fs::read(&path).expect("read"), b"two");
        assert!(!temporary_path(&path).exists());
    }
}
