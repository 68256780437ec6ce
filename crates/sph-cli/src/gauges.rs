//! `[[gauge]]` probes (any scene kind), sampled at every diagnostics row
//! (`output.diagnostics_rate`) into `gauges.csv` and drawn in `gauges.png`:
//!
//! - `kind = "level"`, `x`: the liquid height along the vertical line at
//!   `x`: the highest fluid particle within dx/2 of the line, plus dx/2
//!   (the top of its row); empty where no particle is near the line;
//! - `kind = "pressure"`, `x`, `y`: the pressure at the point, the SPH
//!   (Shepard-normalised, Wendland C2) interpolation of the particles'
//!   pressures within the support radius; empty where none is;
//! - `kind = "velocity"`, `x`, `y`: the velocity there, interpolated the same way.
//!
//! Each gauge has a `name` (default `gauge<k>`) that heads its columns.

use std::path::Path;

use glam::Vec2;
use serde::Deserialize;
use sph_solver::Simulation;
use toml::{Table, Value};

use crate::config::{Context, section};
use crate::forces::Row;
use crate::output::{self, Panel};

/// The file name in a run directory.
pub const FILE: &str = "gauges.csv";
/// The plot.
pub const PLOT: &str = "gauges.png";

/// What a gauge measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GaugeKind {
    /// Liquid height along a vertical line (m).
    Level,
    /// Pressure at a point (Pa).
    Pressure,
    /// Velocity at a point (m/s).
    Velocity,
}

const KINDS: [&str; 3] = ["level", "pressure", "velocity"];

/// The most gauges a scene may have.
pub const MAX_GAUGES: usize = 1000;

/// The longest gauge name.
pub const MAX_NAME: usize = 64;

fn kinds() -> &'static [&'static str] {
    &KINDS
}

/// The `[[gauge]]` fields for `sph fields`, from what [`parse`] checks.
pub(crate) fn listing() -> crate::fields::Section {
    use crate::fields::{Allowed, Row, Ty};
    crate::fields::Section {
        kind: None,
        title: format!(
            "`[[gauge]]`, any kind: at most {MAX_GAUGES}, each sampled at every diagnostics row into `gauges.csv`"
        ),
        rows: vec![
            Row::new(
                "gauge[].kind",
                "",
                Ty::Name,
                "(required)",
                Allowed::Names(kinds),
            )
            .note("a level along the vertical line at x, the pressure or velocity at (x, y)"),
            Row::said("gauge[].x", "m", Ty::F64, "(required)", "finite"),
            Row::said(
                "gauge[].y",
                "m",
                Ty::F64,
                "(required for pressure, velocity)",
                "finite; refused for level",
            ),
            Row::said(
                "gauge[].name",
                "",
                Ty::Text,
                "`gauge<k>` (k from 0 in file order)",
                format!("1 to {MAX_NAME} letters, digits, `_`, `-`; unique"),
            ),
        ],
    }
}

/// One `[[gauge]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Gauge {
    /// Column prefix.
    pub name: String,
    /// What it measures.
    pub kind: GaugeKind,
    /// Where: `x` (m) and, for a point gauge, `y` (m).
    pub x: f32,
    /// Height of a point gauge (m); unused by `level`.
    pub y: f32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
/// One `[[gauge]]` table as read.
pub(crate) struct Entry {
    kind: String,
    x: f32,
    y: Option<f32>,
    name: Option<String>,
}

/// Reads the `[[gauge]]` tables of `table`, naming a bad field by its
/// dotted path (`gauge[1].x`).
pub(crate) fn parse(table: &Table, context: &Context<'_>) -> anyhow::Result<Vec<Gauge>> {
    let items = match table.get("gauge") {
        None => return Ok(Vec::new()),
        Some(Value::Array(items)) => items,
        Some(other) => {
            return Err(context.error(
                "gauge",
                format!(
                    "expected an array of tables (`[[gauge]]`), found {}",
                    other.type_str()
                ),
            ));
        }
    };
    if items.len() > MAX_GAUGES {
        return Err(context.error(
            "gauge",
            format!("{} gauges: allowed at most {MAX_GAUGES}", items.len()),
        ));
    }
    let mut gauges: Vec<Gauge> = Vec::new();
    for (k, item) in items.iter().enumerate() {
        let path = format!("gauge[{k}]");
        let entry: Entry = section(Some(item), &path, context)?;
        let kind = match entry.kind.as_str() {
            "level" => GaugeKind::Level,
            "pressure" => GaugeKind::Pressure,
            "velocity" => GaugeKind::Velocity,
            other => {
                return Err(context.error(
                    &format!("{path}.kind"),
                    format!(
                        "unknown kind `{other}`, expected one of {}",
                        KINDS.join(", ")
                    ),
                ));
            }
        };
        if !entry.x.is_finite() {
            return Err(context.error(
                &format!("{path}.x"),
                format!("{} is not finite: allowed a finite number (m)", entry.x),
            ));
        }
        let y = match (kind, entry.y) {
            (GaugeKind::Level, None) => 0.0,
            (GaugeKind::Level, Some(_)) => {
                return Err(context.error(
                    &format!("{path}.y"),
                    "a `level` gauge measures along the vertical line at `x` and takes no `y`",
                ));
            }
            (_, None) => {
                return Err(context.error(
                    &format!("{path}.y"),
                    format!("missing: a `{}` gauge needs a point [x, y]", entry.kind),
                ));
            }
            (_, Some(y)) if !y.is_finite() => {
                return Err(context.error(
                    &format!("{path}.y"),
                    format!("{y} is not finite: allowed a finite number (m)"),
                ));
            }
            (_, Some(y)) => y,
        };
        let name = entry.name.unwrap_or_else(|| format!("gauge{k}"));
        if name.is_empty()
            || name.len() > MAX_NAME
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(context.error(
                &format!("{path}.name"),
                format!("`{name}`: allowed 1 to {MAX_NAME} letters, digits, `_` or `-`"),
            ));
        }
        if gauges.iter().any(|g| g.name == name) {
            return Err(context.error(
                &format!("{path}.name"),
                format!("`{name}` names an earlier gauge too: allowed a name of its own"),
            ));
        }
        gauges.push(Gauge {
            name,
            kind,
            x: entry.x,
            y,
        });
    }
    Ok(gauges)
}

/// The header of `gauges.csv` for `gauges`.
pub fn header(gauges: &[Gauge]) -> String {
    let mut s = String::from("time_s");
    for g in gauges {
        match g.kind {
            GaugeKind::Level => s.push_str(&format!(",{}_level_m", g.name)),
            GaugeKind::Pressure => s.push_str(&format!(",{}_pressure_pa", g.name)),
            GaugeKind::Velocity => s.push_str(&format!(",{0}_vx_m_per_s,{0}_vy_m_per_s", g.name)),
        }
    }
    s
}

/// The liquid height at `x`: the highest particle within dx/2 of the line plus dx/2.
pub fn level(simulation: &dyn Simulation, x: f32) -> Option<f32> {
    let dx = simulation.parameters().particle_spacing;
    simulation
        .particles()
        .positions
        .iter()
        .filter(|p| (p.x - x).abs() <= 0.5 * dx && p.y.is_finite())
        .map(|p| p.y)
        .fold(None, |top: Option<f32>, y| {
            Some(top.map_or(y, |t| t.max(y)))
        })
        .map(|top| top + 0.5 * dx)
}

/// The Shepard-normalised interpolation at `point` of `(pressure, velocity)`.
pub fn interpolate(simulation: &dyn Simulation, point: Vec2) -> Option<(f32, Vec2)> {
    let h = simulation.parameters().support_radius();
    let particles = simulation.particles();
    let (mut weight, mut pressure, mut velocity) = (0.0f64, 0.0f64, [0.0f64; 2]);
    for k in 0..particles.positions.len() {
        let r = (particles.positions[k] - point).length() / h;
        let density = particles.densities[k];
        let in_reach = r < 1.0 && density > 0.0;
        if !in_reach {
            continue;
        }
        // Wendland C2 (2D) up to its constant, times the particle volume m/ρ.
        let w = f64::from((1.0 - r).powi(4) * (1.0 + 4.0 * r) / density);
        weight += w;
        pressure += w * f64::from(particles.pressures[k]);
        velocity[0] += w * f64::from(particles.velocities[k].x);
        velocity[1] += w * f64::from(particles.velocities[k].y);
    }
    (weight > 0.0).then(|| {
        (
            (pressure / weight) as f32,
            Vec2::new((velocity[0] / weight) as f32, (velocity[1] / weight) as f32),
        )
    })
}

/// One row of `gauges.csv` now.
pub fn row(simulation: &dyn Simulation, gauges: &[Gauge]) -> Row {
    let time = simulation.time();
    let mut line = format!("{time:.9}");
    let value = |v: Option<f32>| v.map_or(String::new(), |v| format!("{v:.6e}"));
    for g in gauges {
        match g.kind {
            GaugeKind::Level => {
                line.push(',');
                line.push_str(&value(level(simulation, g.x)));
            }
            GaugeKind::Pressure => {
                let at = interpolate(simulation, Vec2::new(g.x, g.y));
                line.push(',');
                line.push_str(&value(at.map(|a| a.0)));
            }
            GaugeKind::Velocity => {
                let at = interpolate(simulation, Vec2::new(g.x, g.y));
                line.push(',');
                line.push_str(&value(at.map(|a| a.1.x)));
                line.push(',');
                line.push_str(&value(at.map(|a| a.1.y)));
            }
        }
    }
    Row { time, line }
}

/// The whole `gauges.csv`.
pub fn text(gauges: &[Gauge], rows: &[Row]) -> String {
    let mut s = header(gauges);
    s.push('\n');
    for r in rows {
        s.push_str(&r.line);
        s.push('\n');
    }
    s
}

/// `gauges.png`: one panel per gauge against time.
pub fn plot(dir: &Path, gauges: &[Gauge], rows: &[Row]) -> anyhow::Result<()> {
    if gauges.is_empty() || rows.is_empty() {
        return Ok(());
    }
    let column = |c: usize| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| {
                let v: f64 = r.line.split(',').nth(c)?.parse().ok()?;
                Some((r.time, v))
            })
            .collect()
    };
    let mut panels = Vec::new();
    let mut c = 1;
    for g in gauges {
        let (title, unit, series) = match g.kind {
            GaugeKind::Level => (
                format!("{}: liquid level at x = {} m", g.name, g.x),
                "level (m)",
                vec![("level".to_string(), column(c))],
            ),
            GaugeKind::Pressure => (
                format!("{}: pressure at ({}, {}) m", g.name, g.x, g.y),
                "p (Pa)",
                vec![("pressure".to_string(), column(c))],
            ),
            GaugeKind::Velocity => (
                format!("{}: velocity at ({}, {}) m", g.name, g.x, g.y),
                "v (m/s)",
                vec![
                    ("vx".to_string(), column(c)),
                    ("vy".to_string(), column(c + 1)),
                ],
            ),
        };
        c += if g.kind == GaugeKind::Velocity { 2 } else { 1 };
        panels.push(Panel {
            title,
            x_label: "t (s)".into(),
            y_label: unit.into(),
            series,
        });
    }
    output::plot_png(&dir.join(PLOT), &panels, 900, 260)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_solver::Solver;
    use sph_solver::scene::hydrostatic_tank;

    fn load_error(gauges: &str) -> String {
        let text = format!("{gauges}[scene]\nkind = \"hydrostatic_tank\"\n");
        match crate::config::load(&text, "t.toml", &[]) {
            Ok(_) => panic!("accepted {gauges}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn bad_gauges_are_named_by_their_dotted_path() {
        let ok = "[[gauge]]\nkind = \"level\"\nx = 0.1\n";
        let e = load_error(&format!(
            "{ok}[[gauge]]\nkind = \"pressure\"\nx = nan\ny = 0.1\n"
        ));
        assert!(
            e.contains("`gauge[1].x`") && e.contains("NaN is not finite"),
            "{e}"
        );
        let e = load_error("[[gauge]]\nkind = \"depth\"\nx = 0.1\n");
        assert!(
            e.contains("`gauge[0].kind`") && e.contains("level, pressure, velocity"),
            "{e}"
        );
        let e = load_error("[[gauge]]\nkind = \"velocity\"\nx = 0.1\n");
        assert!(e.contains("`gauge[0].y`") && e.contains("missing"), "{e}");
        let e = load_error("[[gauge]]\nkind = \"level\"\nx = 0.1\nz = 2\n");
        assert!(e.contains("`gauge[0].z`"), "{e}");
        let named = "[[gauge]]\nname = \"a\"\nkind = \"level\"\nx = 0.1\n";
        let e = load_error(&format!("{named}{named}"));
        assert!(e.contains("`gauge[1].name`"), "{e}");
        let e = load_error("gauge = 3\n");
        assert!(
            e.contains("`gauge`") && e.contains("array of tables"),
            "{e}"
        );
        let file = crate::config::load(
            &format!("[scene]\nkind = \"dam_break\"\n{ok}[[gauge]]\nname = \"p\"\nkind = \"pressure\"\nx = 0.2\ny = 0.1\n"),
            "t.toml",
            &[],
        )
        .expect("loads");
        assert_eq!(file.gauges.len(), 2);
        assert_eq!(header(&file.gauges), "time_s,gauge0_level_m,p_pressure_pa");
    }

    /// A pressure gauge in the settled tank reads ρ0 g (H − y), H from a
    /// level gauge, within the hydrostatic validation tolerance (5 % of
    /// ρ0 g H, docs/validation.md), in the validation's quick tank (0.5 m
    /// wide and deep, dx = 0.025 m, settled 6 s, averaged over 0.5 s).
    #[test]
    fn a_pressure_gauge_in_a_settled_tank_reads_the_hydrostatic_head() {
        let mut solver = Solver::new(hydrostatic_tank(0.5, 0.5, 0.025)).unwrap();
        solver.run_until(6.0).unwrap();
        let gauges = [
            Gauge {
                name: "level".into(),
                kind: GaugeKind::Level,
                x: 0.25,
                y: 0.0,
            },
            Gauge {
                name: "p".into(),
                kind: GaugeKind::Pressure,
                x: 0.25,
                y: 0.2,
            },
        ];
        let (mut level_sum, mut p_sum, mut n) = (0.0f64, 0.0f64, 0usize);
        while solver.time() < 6.5 {
            solver.step().unwrap();
            let r = row(&solver, &gauges);
            let f: Vec<f64> = r.line.split(',').map(|v| v.parse().unwrap()).collect();
            level_sum += f[1];
            p_sum += f[2];
            n += 1;
        }
        let (level, p) = (level_sum / n as f64, p_sum / n as f64);
        let rho_g =
            f64::from(solver.parameters().rest_density) * f64::from(-solver.parameters().gravity.y);
        let expected = rho_g * (level - 0.2);
        eprintln!("level {level} m, p {p} Pa, ρ0 g (H − y) {expected} Pa");
        assert!((level - 0.5).abs() < 0.025, "level {level} m");
        assert!(
            (p - expected).abs() < 0.05 * rho_g * level,
            "p = {p} Pa against ρ0 g (H − y) = {expected} Pa (H = {level} m)"
        );
    }
}
