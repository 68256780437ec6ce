//! `forces.csv`: the force and torque the fluid exerts on each wall, one row
//! per wall at every diagnostics sample (`output.diagnostics_rate`), from
//! [`sph_solver::Simulation::wall_loads`]. Forces are per metre of depth
//! (N/m), pressure and viscous parts (artificial viscosity included in the
//! viscous part) and their sum; the torque (N·m/m, counter-clockwise
//! positive) is about the mean of the wall's vertices at that time, written
//! in the row.

use std::path::Path;

use sph_solver::WallLoad;

/// The header of `forces.csv`.
pub const HEADER: &str = "time_s,wall,fx_n_per_m,fy_n_per_m,pressure_fx_n_per_m,pressure_fy_n_per_m,viscous_fx_n_per_m,viscous_fy_n_per_m,torque_n_m_per_m,about_x_m,about_y_m";

/// The file name in a run directory.
pub const FILE: &str = "forces.csv";

/// One row: its time (for resuming) and its CSV line (no newline).
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Simulated time (s).
    pub time: f64,
    /// The line.
    pub line: String,
}

/// The rows of one sample at `time`, one per wall.
pub fn rows(time: f64, loads: &[WallLoad]) -> Vec<Row> {
    loads
        .iter()
        .enumerate()
        .map(|(k, l)| {
            let f = l.force();
            Row {
                time,
                line: format!(
                    "{time:.9},{k},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6},{:.6}",
                    f.x,
                    f.y,
                    l.pressure.x,
                    l.pressure.y,
                    l.viscous.x,
                    l.viscous.y,
                    l.torque,
                    l.about.x,
                    l.about.y
                ),
            }
        })
        .collect()
}

/// The whole file.
pub fn text(rows: &[Row]) -> String {
    let mut s = String::with_capacity(rows.len() * 120 + HEADER.len() + 1);
    s.push_str(HEADER);
    s.push('\n');
    for r in rows {
        s.push_str(&r.line);
        s.push('\n');
    }
    s
}

/// The rows of `dir/forces.csv` up to and including `until` (s), for a
/// resumed run; none if the file is missing or unreadable (a checkpoint of
/// a run without it).
pub fn read(dir: &Path, until: f64) -> Vec<Row> {
    read_rows(&dir.join(FILE), until)
}

/// The rows of a table whose first column is the time, up to and including
/// `until` (s); none if the file is missing or unreadable.
pub fn read_rows(path: &Path, until: f64) -> Vec<Row> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    text.lines()
        .skip(1)
        .map_while(|line| {
            let time: f64 = line.split(',').next()?.parse().ok()?;
            (time <= until).then(|| Row {
                time,
                line: line.to_string(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_solver::Vec2;

    #[test]
    fn rows_name_each_wall_and_read_back_up_to_a_time() {
        let load = WallLoad {
            pressure: Vec2::new(1.0, -2.0),
            viscous: Vec2::new(0.5, 0.25),
            torque: 3.0,
            about: Vec2::new(0.1, 0.2),
        };
        let mut all = rows(0.5, &[load, WallLoad::default()]);
        all.extend(rows(1.0, &[load, WallLoad::default()]));
        assert_eq!(all.len(), 4);
        assert!(
            all[0]
                .line
                .starts_with("0.500000000,0,1.500000e0,-1.750000e0,")
        );
        assert!(all[1].line.starts_with("0.500000000,1,"));
        let dir = tempfile::tempdir().expect("temp dir");
        crate::output::atomic_write(&dir.path().join(FILE), text(&all).as_bytes()).expect("write");
        assert_eq!(read(dir.path(), 0.75), all[..2].to_vec());
        assert_eq!(read(dir.path(), 1.0), all);
        assert!(read(&dir.path().join("none"), 1.0).is_empty());
    }
}
