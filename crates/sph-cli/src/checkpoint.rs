//! The checkpoint file: a versioned binary format with a header and a
//! checksum, holding the solver's [`SolverSnapshot`] and the runner's own
//! progress, so that `sph resume` continues bit for bit.
//!
//! Layout (little-endian):
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `SPH2DCKP` |
//! | 4 | format version (`u32`, [`FORMAT_VERSION`]) |
//! | 8 | payload length (`u64`) |
//! | 4 | CRC-32 of the payload |
//! | … | payload: program version, scene checksum, [`Progress`], snapshot |
//!
//! Every array is a `u64` length followed by its elements.

use glam::Vec2;
use sph_solver::{Counters, Hold, InflowSnapshot, SolverSnapshot, WallSnapshot};

use crate::config::input_error;

const MAGIC: &[u8; 8] = b"SPH2DCKP";
/// The format version; a file of another version is refused.
pub const FORMAT_VERSION: u32 = 2;
const HEADER: usize = 8 + 4 + 8 + 4;

/// The runner's progress at the checkpoint.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Progress {
    /// Frames written so far.
    pub frames: u64,
    /// Simulated time of the next frame (s).
    pub next_frame: f64,
    /// Rows in `diagnostics.csv`.
    pub diagnostics_rows: u64,
    /// Simulated time of the next diagnostics row (s).
    pub next_diagnostics: f64,
    /// Simulated time of the next checkpoint (s).
    pub next_checkpoint: f64,
    /// Wall-clock seconds spent stepping so far.
    pub wall_seconds: f64,
    /// Smallest step so far (s).
    pub dt_min: f64,
    /// Largest step so far (s).
    pub dt_max: f64,
    /// Steps taken by this runner (for the mean step).
    pub dt_count: u64,
    /// Sum of the steps (s).
    pub dt_sum: f64,
    /// Total mass at the start (kg/m).
    pub initial_mass: f64,
}

/// A decoded checkpoint.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The `sph` version that wrote it.
    pub program_version: String,
    /// CRC-32 of the effective scene file it belongs to.
    pub scene_checksum: u32,
    /// The runner's progress.
    pub progress: Progress,
    /// The solver state.
    pub snapshot: SolverSnapshot,
}

/// CRC-32 of a scene text.
pub fn scene_checksum(text: &str) -> u32 {
    crc32fast::hash(text.as_bytes())
}

struct Writer(Vec<u8>);

impl Writer {
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn bool(&mut self, v: bool) {
        self.0.push(u8::from(v));
    }
    fn len(&mut self, n: usize) {
        self.u64(n as u64);
    }
    fn vec2s(&mut self, v: &[Vec2]) {
        self.len(v.len());
        for x in v {
            self.f32(x.x);
            self.f32(x.y);
        }
    }
    fn f32s(&mut self, v: &[f32]) {
        self.len(v.len());
        for &x in v {
            self.f32(x);
        }
    }
    fn u32s(&mut self, v: &[u32]) {
        self.len(v.len());
        for &x in v {
            self.u32(x);
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

type Read<T> = Result<T, String>;

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Read<&[u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| "the payload ends early".to_string())?;
        let slice = &self.bytes[self.at..end];
        self.at = end;
        Ok(slice)
    }
    fn array<const N: usize>(&mut self) -> Read<[u8; N]> {
        let mut out = [0; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }
    fn u32(&mut self) -> Read<u32> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    fn u64(&mut self) -> Read<u64> {
        Ok(u64::from_le_bytes(self.array()?))
    }
    fn f32(&mut self) -> Read<f32> {
        Ok(f32::from_le_bytes(self.array()?))
    }
    fn f64(&mut self) -> Read<f64> {
        Ok(f64::from_le_bytes(self.array()?))
    }
    fn bool(&mut self) -> Read<bool> {
        match self.take(1)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            other => Err(format!("a flag byte is {other}")),
        }
    }
    /// A length, checked against the bytes left (`element` bytes each).
    fn len(&mut self, element: usize) -> Read<usize> {
        let n = self.u64()?;
        let left = (self.bytes.len() - self.at) as u64;
        if n.saturating_mul(element as u64) > left {
            return Err(format!("an array of {n} elements does not fit in the file"));
        }
        Ok(n as usize)
    }
    fn vec2s(&mut self) -> Read<Vec<Vec2>> {
        let n = self.len(8)?;
        (0..n)
            .map(|_| Ok(Vec2::new(self.f32()?, self.f32()?)))
            .collect()
    }
    fn f32s(&mut self) -> Read<Vec<f32>> {
        let n = self.len(4)?;
        (0..n).map(|_| self.f32()).collect()
    }
    fn u32s(&mut self) -> Read<Vec<u32>> {
        let n = self.len(4)?;
        (0..n).map(|_| self.u32()).collect()
    }
}

/// Encodes a checkpoint.
pub fn encode(checkpoint: &Checkpoint) -> Vec<u8> {
    let mut w = Writer(Vec::new());
    let version = checkpoint.program_version.as_bytes();
    w.len(version.len());
    w.0.extend_from_slice(version);
    w.u32(checkpoint.scene_checksum);
    let p = &checkpoint.progress;
    w.u64(p.frames);
    w.f64(p.next_frame);
    w.u64(p.diagnostics_rows);
    w.f64(p.next_diagnostics);
    w.f64(p.next_checkpoint);
    w.f64(p.wall_seconds);
    w.f64(p.dt_min);
    w.f64(p.dt_max);
    w.u64(p.dt_count);
    w.f64(p.dt_sum);
    w.f64(p.initial_mass);
    let s = &checkpoint.snapshot;
    w.f64(s.time);
    w.u64(s.steps);
    w.u32(s.next_id);
    w.u64(s.counters.created);
    w.u64(s.counters.removed);
    w.bool(s.accelerations_valid);
    w.f32(s.max_density_error);
    w.bool(s.warned_fixed_step);
    w.vec2s(&s.positions);
    w.vec2s(&s.velocities);
    w.vec2s(&s.accelerations);
    w.f32s(&s.densities);
    w.f32s(&s.pressures);
    w.u32s(&s.ids);
    w.vec2s(&s.drift);
    w.vec2s(&s.shift);
    w.len(s.walls.len());
    for wall in &s.walls {
        w.vec2s(&wall.vertices);
        w.vec2s(&wall.velocities);
        w.vec2s(&wall.accelerations);
        w.bool(wall.state_time.is_some());
        w.f64(wall.state_time.unwrap_or(0.0));
    }
    w.len(s.outflows_open.len());
    for &open in &s.outflows_open {
        w.bool(open);
    }
    w.len(s.inflows.len());
    for inflow in &s.inflows {
        w.bool(inflow.open);
        w.f32(inflow.travelled);
        w.f32(inflow.velocity.x);
        w.f32(inflow.velocity.y);
    }
    w.len(s.holds.len());
    for hold in &s.holds {
        for v in [hold.min, hold.max, hold.velocity] {
            w.f32(v.x);
            w.f32(v.y);
        }
        w.bool(hold.active);
        w.bool(hold.impermeable);
    }
    let payload = w.0;
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
}

/// Decodes a checkpoint; `source` names the file in messages. A foreign
/// file, another format version, a wrong length or checksum are input errors.
pub fn decode(bytes: &[u8], source: &str) -> anyhow::Result<Checkpoint> {
    let bad = |why: String| input_error(format!("{source}: not a usable checkpoint: {why}"));
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(bad("it does not start with the SPH2DCKP header".into()));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(bad(format!(
            "format version {version}, this sph reads version {FORMAT_VERSION}"
        )));
    }
    let length = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let checksum = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes"));
    let payload = &bytes[HEADER..];
    if payload.len() as u64 != length {
        return Err(bad(format!(
            "the header announces {length} payload bytes, the file has {} (truncated?)",
            payload.len()
        )));
    }
    if crc32fast::hash(payload) != checksum {
        return Err(bad(
            "the checksum does not match (the file is corrupted)".into()
        ));
    }
    decode_payload(payload).map_err(bad)
}

fn decode_payload(payload: &[u8]) -> Read<Checkpoint> {
    let mut r = Reader {
        bytes: payload,
        at: 0,
    };
    let n = r.len(1)?;
    let program_version = String::from_utf8(r.take(n)?.to_vec())
        .map_err(|_| "the program version is not UTF-8".to_string())?;
    let scene_checksum = r.u32()?;
    let progress = Progress {
        frames: r.u64()?,
        next_frame: r.f64()?,
        diagnostics_rows: r.u64()?,
        next_diagnostics: r.f64()?,
        next_checkpoint: r.f64()?,
        wall_seconds: r.f64()?,
        dt_min: r.f64()?,
        dt_max: r.f64()?,
        dt_count: r.u64()?,
        dt_sum: r.f64()?,
        initial_mass: r.f64()?,
    };
    let time = r.f64()?;
    let steps = r.u64()?;
    let next_id = r.u32()?;
    let counters = Counters {
        created: r.u64()?,
        removed: r.u64()?,
    };
    let accelerations_valid = r.bool()?;
    let max_density_error = r.f32()?;
    let warned_fixed_step = r.bool()?;
    let positions = r.vec2s()?;
    let velocities = r.vec2s()?;
    let accelerations = r.vec2s()?;
    let densities = r.f32s()?;
    let pressures = r.f32s()?;
    let ids = r.u32s()?;
    let drift = r.vec2s()?;
    let shift = r.vec2s()?;
    let walls = (0..r.len(33)?)
        .map(|_| {
            let vertices = r.vec2s()?;
            let velocities = r.vec2s()?;
            let accelerations = r.vec2s()?;
            let has_time = r.bool()?;
            let time = r.f64()?;
            Ok(WallSnapshot {
                vertices,
                velocities,
                accelerations,
                state_time: has_time.then_some(time),
            })
        })
        .collect::<Read<Vec<_>>>()?;
    let outflows_open = (0..r.len(1)?).map(|_| r.bool()).collect::<Read<Vec<_>>>()?;
    let inflows = (0..r.len(13)?)
        .map(|_| {
            Ok(InflowSnapshot {
                open: r.bool()?,
                travelled: r.f32()?,
                velocity: Vec2::new(r.f32()?, r.f32()?),
            })
        })
        .collect::<Read<Vec<_>>>()?;
    let holds = (0..r.len(26)?)
        .map(|_| {
            let mut v = [Vec2::ZERO; 3];
            for x in &mut v {
                *x = Vec2::new(r.f32()?, r.f32()?);
            }
            Ok(Hold {
                min: v[0],
                max: v[1],
                velocity: v[2],
                active: r.bool()?,
                impermeable: r.bool()?,
            })
        })
        .collect::<Read<Vec<_>>>()?;
    if r.at != payload.len() {
        return Err(format!(
            "{} bytes are left over after the state",
            payload.len() - r.at
        ));
    }
    Ok(Checkpoint {
        program_version,
        scene_checksum,
        progress,
        snapshot: SolverSnapshot {
            time,
            steps,
            next_id,
            counters,
            accelerations_valid,
            max_density_error,
            warned_fixed_step,
            positions,
            velocities,
            accelerations,
            densities,
            pressures,
            ids,
            drift,
            shift,
            walls,
            outflows_open,
            inflows,
            holds,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_solver::Solver;
    use sph_solver::scene::piston;

    fn sample() -> Checkpoint {
        let mut scene = piston(1.0, 0.2, 0.6, 0.5, 0.2, 0.05);
        let mut hold = Hold::still(Vec2::new(0.6, 0.0), Vec2::new(0.7, 0.1));
        hold.velocity = Vec2::new(0.0, 0.25);
        scene.holds.push(hold);
        let mut solver = Solver::new(scene).expect("valid");
        for _ in 0..5 {
            solver.step().expect("step");
        }
        solver.holds_mut()[0].active = false;
        Checkpoint {
            program_version: "0.1.0".into(),
            scene_checksum: 7,
            progress: Progress {
                frames: 3,
                next_frame: 0.1,
                dt_min: 1e-4,
                ..Progress::default()
            },
            snapshot: solver.snapshot(),
        }
    }

    #[test]
    fn a_checkpoint_round_trips_exactly() {
        let checkpoint = sample();
        let bytes = encode(&checkpoint);
        assert_eq!(decode(&bytes, "c").expect("decodes"), checkpoint);
    }

    #[test]
    fn corrupted_truncated_and_foreign_files_are_refused() {
        let bytes = encode(&sample());
        let mut flipped = bytes.clone();
        let last = flipped.len() - 1;
        flipped[last] ^= 0x40;
        let e = decode(&flipped, "c").expect_err("corrupted").to_string();
        assert!(e.contains("checksum"), "{e}");
        let e = decode(&bytes[..bytes.len() - 10], "c")
            .expect_err("truncated")
            .to_string();
        assert!(e.contains("truncated"), "{e}");
        let mut other = bytes.clone();
        other[8] = 9;
        let e = decode(&other, "c").expect_err("version").to_string();
        assert!(e.contains("format version 9"), "{e}");
        let e = decode(b"hello world, this is not a checkpoint", "c")
            .expect_err("foreign")
            .to_string();
        assert!(e.contains("header"), "{e}");
    }
}
