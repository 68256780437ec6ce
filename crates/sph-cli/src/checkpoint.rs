//! The checkpoint file: a versioned binary format with a header and a
//! checksum, holding the solver's [`SolverSnapshot`] and the runner's own
//! progress, so that `sph resume` continues bit for bit.
//!
//! Layout (header little-endian):
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `SPH2DCKP` |
//! | 4 | format version (`u32`, [`FORMAT_VERSION`]) |
//! | 8 | payload length (`u64`) |
//! | 4 | CRC-32 of the payload |
//! | … | payload: the [`Checkpoint`] in postcard's format |
//!
//! The payload is the serde encoding of [`Checkpoint`] (program version,
//! scene checksum, [`Progress`], snapshot, scene state) by [postcard](https://postcard.jamesmunns.com/wire-format)
//! 1.x: integers as varints, floats as their little-endian IEEE bits (so the
//! state comes back exactly), sequences and strings as a varint length and
//! their elements, fields in declaration order. Any change to those types
//! changes the format: bump [`FORMAT_VERSION`] with it.
//!
//! Versions: 1–2 were hand-written field by field; 3 is postcard; 4 adds
//! the scene's own state ([`SceneState`]: the heart's model, cable, valves,
//! Windkessel, beat under way and running figures), so that a heart resumes
//! without replaying from t = 0; 5 adds the FHN time unit to the heart's
//! electrophysiology parameters (the heart rate of the scene); 6 adds the DFSPH warm-start stiffnesses
//! to the particles; 7 adds the pressure scheme to the heart's SPH settings.
//! A file of an older version is refused like any other version.

use serde::{Deserialize, Serialize};
use sph_solver::SolverSnapshot;

use crate::config::input_error;

const MAGIC: &[u8; 8] = b"SPH2DCKP";
/// The format version; a file of another version is refused.
pub const FORMAT_VERSION: u32 = 8;
const HEADER: usize = 8 + 4 + 8 + 4;

/// The runner's progress at the checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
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

/// A decoded checkpoint: the payload of the file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The `sph` version that wrote it.
    pub program_version: String,
    /// CRC-32 of the effective scene file it belongs to.
    pub scene_checksum: u32,
    /// The runner's progress.
    pub progress: Progress,
    /// The solver state.
    pub snapshot: SolverSnapshot,
    /// The state a scene keeps beside the solver's (None for the plain scenes).
    pub scene_state: Option<SceneState>,
}

/// A scene's own evolving state, beside the solver's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SceneState {
    /// The heart: the coupled run's model and figures, the flow snapshots.
    Heart(Box<crate::heart::HeartCheckpoint>),
}

/// CRC-32 of a scene text.
pub fn scene_checksum(text: &str) -> u32 {
    crc32fast::hash(text.as_bytes())
}

/// Encodes a checkpoint.
pub fn encode(checkpoint: &Checkpoint) -> Vec<u8> {
    // postcard fails only on what it cannot represent (sequences of unknown
    // length, `serialize_*` errors of custom impls); these types have none.
    let payload = postcard::to_stdvec(checkpoint).expect("a checkpoint is plain data");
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
        let writer = if version < FORMAT_VERSION {
            "an older"
        } else {
            "a newer"
        };
        return Err(bad(format!(
            "it is checkpoint format version {version}, written by {writer} sph; this sph reads only format version {FORMAT_VERSION} (run the scene again, or resume it with the sph that wrote it)"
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
    match postcard::take_from_bytes::<Checkpoint>(payload) {
        Ok((checkpoint, [])) => Ok(checkpoint),
        Ok((_, rest)) => Err(bad(format!(
            "{} bytes are left over after the state",
            rest.len()
        ))),
        Err(e) => Err(bad(format!("the payload does not decode: {e}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_solver::scene::piston;
    use sph_solver::{Hold, Solver, Vec2};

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
            scene_state: None,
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
        assert!(
            e.contains("format version 9") && e.contains("a newer sph"),
            "{e}"
        );
        let mut older = bytes.clone();
        older[8..12].copy_from_slice(&2u32.to_le_bytes());
        let e = decode(&older, "c").expect_err("version").to_string();
        assert!(
            e.contains("format version 2, written by an older sph")
                && e.contains(&format!("reads only format version {FORMAT_VERSION}")),
            "{e}"
        );
        // A version-3 file (before the heart's own state was saved) is refused too.
        let mut unsaved = bytes.clone();
        unsaved[8..12].copy_from_slice(&3u32.to_le_bytes());
        let e = decode(&unsaved, "c").expect_err("version").to_string();
        assert!(
            e.contains("format version 3, written by an older sph"),
            "{e}"
        );
        let e = decode(b"hello world, this is not a checkpoint", "c")
            .expect_err("foreign")
            .to_string();
        assert!(e.contains("header"), "{e}");
    }

    /// A payload that passes the checksum but is not a checkpoint (a
    /// damaged writer, not a damaged disk) is refused, not a panic.
    #[test]
    fn a_payload_of_the_wrong_shape_is_refused() {
        let wrap = |payload: &[u8]| {
            let mut out = Vec::new();
            out.extend_from_slice(MAGIC);
            out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
            out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
            out.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
            out.extend_from_slice(payload);
            out
        };
        let e = decode(&wrap(&[3, b'a', b'b']), "c")
            .expect_err("short")
            .to_string();
        assert!(e.contains("does not decode"), "{e}");
        let mut payload = postcard::to_stdvec(&sample()).expect("encodes");
        payload.extend_from_slice(&[0, 0]);
        let e = decode(&wrap(&payload), "c").expect_err("long").to_string();
        assert!(e.contains("2 bytes are left over"), "{e}");
    }

    /// Floats come back by their bits, NaN payloads and signed zeros included.
    #[test]
    fn floats_round_trip_bit_for_bit() {
        let mut checkpoint = sample();
        checkpoint.snapshot.max_density_error = f32::from_bits(0x7fc0_1234);
        checkpoint.snapshot.time = -0.0;
        checkpoint.progress.dt_min = f64::INFINITY;
        let back = decode(&encode(&checkpoint), "c").expect("decodes");
        assert_eq!(back.snapshot.max_density_error.to_bits(), 0x7fc0_1234);
        assert_eq!(back.snapshot.time.to_bits(), (-0.0f64).to_bits());
        assert_eq!(back.progress.dt_min, f64::INFINITY);
        // The particles' own floats come back by their bits too.
        assert_eq!(back.snapshot.particles, checkpoint.snapshot.particles);
    }
}
