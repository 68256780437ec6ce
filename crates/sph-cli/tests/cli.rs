//! End-to-end runs of the `sph` binary: tiny scenes with every output, VTK
//! files read back, checkpoint/resume bit-identity (also after Ctrl-C), and
//! the table of bad inputs that must give exit code 2 and a clear message.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn sph() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_sph"));
    command.env("NO_COLOR", "1");
    command
}

fn run(args: &[&str]) -> Output {
    sph().args(args).output().expect("sph starts")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A small dam break: 200 particles, cheap frames.
const TINY: &[&str] = &[
    "--set",
    "fluid.dx=0.1",
    "--set",
    "output.width=96",
    "--set",
    "output.height=64",
    "--fps",
    "40",
    "--renderer",
    "cpu",
    "--quiet",
];

fn tiny_run(dir: &Path, end_time: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        "dam_break",
        "--out",
        dir.to_str().unwrap(),
        "--end-time",
        end_time,
    ];
    args.extend_from_slice(TINY);
    args.extend_from_slice(extra);
    run(&args)
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("valid JSON")
}

#[test]
fn a_tiny_dam_break_writes_every_output() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("out");
    let output = tiny_run(&dir, "0.1", &[]);
    assert!(output.status.success(), "{}", stderr(&output));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("escaped 0"), "{stdout}");
    for file in [
        "scene.toml",
        "frames.csv",
        "diagnostics.csv",
        "diagnostics.png",
        "summary.json",
        "animation.gif",
        "particles.pvd",
        "checkpoint.bin",
        "frames/frame_00000.png",
        "particles/particles_00000.vtp",
    ] {
        assert!(dir.join(file).is_file(), "{file} missing");
    }
    // No temporary files are left behind.
    let leftovers: Vec<_> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let s = summary(&dir);
    assert_eq!(s["escaped"], 0);
    assert_eq!(s["particles"]["final"], 200);
    assert_eq!(s["mass_drift"], 0.0);
    assert!(s["particle_steps_per_second"].as_f64().unwrap() > 0.0);
    let frames = fs::read_to_string(dir.join("frames.csv")).unwrap();
    // Frames at t = 0 and the first steps past 0.025, 0.05, 0.075 and 0.1.
    assert_eq!(frames.lines().count(), 1 + 5, "{frames}");
    let diagnostics = fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    assert!(diagnostics.starts_with("time_s,dt_s,dt_limit,kinetic_energy"));
    assert!(diagnostics.lines().count() > 10);
}

#[test]
fn vtk_files_parse_and_hold_every_particle() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("out");
    let output = tiny_run(&dir, "0.05", &["--set", "output.vtk_encoding=ascii"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let pvd = fs::read_to_string(dir.join("particles.pvd")).unwrap();
    let collection = roxmltree::Document::parse(&pvd).expect("pvd is XML");
    let datasets: Vec<_> = collection
        .descendants()
        .filter(|n| n.has_tag_name("DataSet"))
        .collect();
    assert!(datasets.len() >= 4);
    let mut ascii_positions = Vec::new();
    for dataset in datasets {
        let file = dataset.attribute("file").expect("file attribute");
        let text = fs::read_to_string(dir.join(file)).expect("listed file exists");
        let doc = roxmltree::Document::parse(&text).expect("vtp is XML");
        let piece = doc
            .descendants()
            .find(|n| n.has_tag_name("Piece"))
            .expect("a Piece");
        let n: usize = piece.attribute("NumberOfPoints").unwrap().parse().unwrap();
        if dataset.attribute("part") == Some("1") {
            // The walls: the dam break's tank as one closed polyline.
            assert!(file.contains("walls_"), "{file}");
            assert_eq!(piece.attribute("NumberOfLines"), Some("1"));
            assert!(n >= 3);
            continue;
        }
        assert_eq!(n, 200);
        for (name, components) in [
            ("position", 3),
            ("velocity", 3),
            ("density", 1),
            ("pressure", 1),
            ("vorticity", 1),
        ] {
            let array = doc
                .descendants()
                .find(|d| d.has_tag_name("DataArray") && d.attribute("Name") == Some(name))
                .unwrap_or_else(|| panic!("{name} array"));
            let values: Vec<f64> = array
                .text()
                .unwrap_or("")
                .split_whitespace()
                .map(|v| v.parse().expect("a number"))
                .collect();
            assert_eq!(values.len(), n * components, "{name}");
            assert!(values.iter().all(|v| v.is_finite()));
            if name == "density" {
                // Free-surface particles miss neighbours: down to about ρ0/2.
                assert!(values.iter().all(|&d| (300.0..1500.0).contains(&d)));
            }
            if name == "position" {
                let exact: Vec<f32> = array
                    .text()
                    .unwrap_or("")
                    .split_whitespace()
                    .map(|v| v.parse().expect("an f32"))
                    .collect();
                ascii_positions.push(exact);
            }
        }
    }
    // The default binary encoding: the same run, the same positions to the bit.
    let binary = tmp.path().join("binary");
    let output = tiny_run(&binary, "0.05", &[]);
    assert!(output.status.success(), "{}", stderr(&output));
    for (k, ascii) in ascii_positions.iter().enumerate() {
        let bytes = fs::read(binary.join(format!("particles/particles_{k:05}.vtp"))).unwrap();
        assert!(
            bytes
                .windows(29)
                .any(|w| w == b"<AppendedData encoding=\"raw\">")
        );
        let arrays = sph_cli::vtk::read_arrays(&bytes).expect("binary vtp parses");
        let Some((_, sph_cli::vtk::Values::F32(positions))) =
            arrays.iter().find(|(name, _)| name == "position")
        else {
            panic!("no Float32 position array");
        };
        assert_eq!(positions, ascii, "frame {k}");
    }
}

#[test]
fn csv_particles_have_the_documented_columns() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("out");
    let output = tiny_run(&dir, "0.03", &["--particles", "csv"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = fs::read_to_string(dir.join("particles/particles_00000.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,vx,vy,density,pressure"));
    assert_eq!(lines.count(), 200);
    assert!(!dir.join("particles.pvd").exists());
}

#[test]
fn a_resumed_run_ends_bit_identical_to_an_uninterrupted_one() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let whole = tmp.path().join("whole");
    let split = tmp.path().join("split");
    let output = tiny_run(&whole, "0.15", &["--set", "run.checkpoint_interval=0.04"]);
    assert!(output.status.success(), "{}", stderr(&output));
    // 0.0712 s is off the diagnostics schedule (every 5 ms): the split run's
    // extra final row must not survive the resume.
    let output = tiny_run(&split, "0.0712", &["--set", "run.checkpoint_interval=0.04"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let output = run(&[
        "resume",
        split.to_str().unwrap(),
        "--end-time",
        "0.15",
        "--quiet",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let (a, b) = (summary(&whole), summary(&split));
    assert_eq!(a["state_checksum"], b["state_checksum"]);
    assert_eq!(a["steps"], b["steps"]);
    assert_eq!(a["simulated_time_s"], b["simulated_time_s"]);
    for table in ["diagnostics.csv", "forces.csv", "frames.csv", "scene.toml"] {
        assert_eq!(
            fs::read_to_string(whole.join(table)).unwrap(),
            fs::read_to_string(split.join(table)).unwrap(),
            "{table}"
        );
    }
    assert_eq!(
        fs::read(whole.join("checkpoint.bin")).unwrap().len(),
        fs::read(split.join("checkpoint.bin")).unwrap().len()
    );
}

#[test]
fn ctrl_c_writes_a_checkpoint_and_resume_finishes_the_same_run() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let whole = tmp.path().join("whole");
    let cut = tmp.path().join("cut");
    let long = [
        "--set",
        "fluid.dx=0.05",
        "--set",
        "output.particles=\"none\"",
    ];
    let output = tiny_run(&whole, "1.5", &long);
    assert!(output.status.success(), "{}", stderr(&output));

    let mut args = vec![
        "run",
        "dam_break",
        "--out",
        cut.to_str().unwrap(),
        "--end-time",
        "1.5",
    ];
    args.extend_from_slice(TINY);
    args.extend_from_slice(&long);
    let mut child = sph().args(&args).spawn().expect("sph starts");
    let started = Instant::now();
    while !cut.join("frames/frame_00002.png").exists() {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no frames after a minute"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(killed.success());
    let status = child.wait().expect("sph exits");
    assert_eq!(status.code(), Some(130), "Ctrl-C exits with 130");
    assert!(cut.join("checkpoint.bin").is_file());
    assert!(!cut.join("summary.json").exists(), "the run did not end");

    let output = run(&["resume", cut.to_str().unwrap(), "--quiet"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let (a, b) = (summary(&whole), summary(&cut));
    assert_eq!(a["state_checksum"], b["state_checksum"]);
    assert_eq!(a["steps"], b["steps"]);
    assert_eq!(
        fs::read_to_string(whole.join("diagnostics.csv")).unwrap(),
        fs::read_to_string(cut.join("diagnostics.csv")).unwrap()
    );
}

/// The coarsest heart (dx = 2 mm, one warm-up beat) for one whole beat,
/// interrupted by Ctrl-C mid-beat and resumed from its checkpoint: the
/// model, cable, valves, Windkessel and the beat under way come back from
/// the file (nothing is replayed), and the run ends as the uninterrupted one.
#[test]
fn the_heart_interrupted_mid_beat_resumes_from_its_checkpoint_bit_identical() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (whole, cut) = (tmp.path().join("whole"), tmp.path().join("cut"));
    let args = |dir: &Path| -> Vec<String> {
        [
            "run",
            "heart",
            "--out",
            dir.to_str().unwrap(),
            "--end-time",
            "5",
            "--set",
            "fluid.dx=0.002",
            "--set",
            "heart.warmup_beats=1",
            "--fps",
            "20",
            "--renderer",
            "cpu",
            "--set",
            "output.width=64",
            "--set",
            "output.height=96",
            "--quiet",
        ]
        .map(String::from)
        .to_vec()
    };
    let output = sph().args(args(&whole)).output().expect("sph starts");
    assert!(output.status.success(), "{}", stderr(&output));

    let mut child = sph().args(args(&cut)).spawn().expect("sph starts");
    let started = Instant::now();
    // Frame 8 is t = 0.4 s, half-way through the 0.8 s beat.
    while !cut.join("frames/frame_00008.png").exists() {
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "no frame 8 after five minutes"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(killed.success());
    let status = child.wait().expect("sph exits");
    assert_eq!(status.code(), Some(130), "Ctrl-C exits with 130");
    assert!(!cut.join("summary.json").exists(), "the run did not end");

    let output = run(&["resume", cut.to_str().unwrap(), "--quiet"]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(!stderr(&output).contains("replay"), "{}", stderr(&output));
    let (a, b) = (summary(&whole), summary(&cut));
    assert_eq!(a["state_checksum"], b["state_checksum"]);
    assert_eq!(a["steps"], b["steps"]);
    assert_eq!(a["beats"], b["beats"]);
    let beats = fs::read_to_string(whole.join("beats.csv")).unwrap();
    assert_eq!(beats.lines().count(), 2, "one beat: {beats}");
    for table in [
        "timeseries.csv",
        "beats.csv",
        "activation.csv",
        "diagnostics.csv",
        "frames.csv",
    ] {
        assert_eq!(
            fs::read_to_string(whole.join(table)).unwrap(),
            fs::read_to_string(cut.join(table)).unwrap(),
            "{table}"
        );
    }
    // The flow snapshots taken before the cut (the first mitral closure,
    // peak ejection) travel in the checkpoint too.
    for image in [
        "snapshot_speed.png",
        "snapshot_filling_vorticity.png",
        "snapshot_end_diastole_pressure.png",
    ] {
        assert_eq!(
            fs::read(whole.join(image)).unwrap(),
            fs::read(cut.join(image)).unwrap(),
            "{image}"
        );
    }
}

#[test]
fn a_directory_holding_another_run_is_not_overwritten_without_force() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("out");
    assert!(tiny_run(&dir, "0.02", &[]).status.success());
    // The same run again may overwrite.
    assert!(tiny_run(&dir, "0.02", &[]).status.success());
    let output = tiny_run(&dir, "0.03", &[]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("different run"),
        "{}",
        stderr(&output)
    );
    let output = tiny_run(&dir, "0.03", &["--force"]);
    assert!(output.status.success(), "{}", stderr(&output));
}

#[test]
fn the_commands_help_and_list() {
    let output = run(&["scenes"]);
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    for name in ["dam_break", "heart", "taylor_green", "sloshing"] {
        assert!(text.contains(name), "{text}");
    }
    for args in [
        &["--help"][..],
        &["run", "--help"],
        &["resume", "--help"],
        &["check", "--help"],
    ] {
        let output = run(args);
        assert!(output.status.success(), "{args:?}");
        assert!(String::from_utf8_lossy(&output.stdout).contains("Usage"));
    }
    let output = run(&["check", "scenes_that_do_not_exist.toml"]);
    assert_eq!(output.status.code(), Some(2));
    // The heart reads these three of [fluid]; check names the method it built.
    let output = run(&[
        "check",
        "heart",
        "--set",
        "fluid.sound_speed=17",
        "--set",
        "fluid.support_ratio=2.5",
        "--set",
        "fluid.dx=1.5e-3",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(
        text.contains("(dx = 0.0015 m, h/dx = 2.5, c0 = 17 m/s)"),
        "{text}"
    );
    // The heart runs for its beats: check says so, not the end time that caps it.
    assert!(
        text.contains("for 1 beat with SPH blood after 5 beats of the 0-D model"),
        "{text}"
    );
    assert!(!text.contains("to t = 100"), "{text}");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    for entry in fs::read_dir(root).expect("scenes/") {
        let path = entry.unwrap().path();
        if path.is_dir() {
            continue; // scenes/examples/: tests/custom.rs runs them
        }
        let output = run(&["check", path.to_str().unwrap()]);
        assert!(
            output.status.success(),
            "{}: {}",
            path.display(),
            stderr(&output)
        );
    }
}

/// A scene file in a temporary directory.
fn scene_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    fs::write(&path, text).unwrap();
    path
}

#[test]
fn bad_input_gets_exit_code_2_and_a_message_naming_the_problem() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let t = tmp.path();
    let dam = "[scene]\nkind = \"dam_break\"\n";
    let file = |name: &str, text: &str| scene_file(t, name, text).to_string_lossy().into_owned();
    let blocker = t.join("a_file");
    fs::write(&blocker, "x").unwrap();
    let unwritable = blocker.join("out").to_string_lossy().into_owned();

    // A checkpoint to damage.
    let good = t.join("good");
    assert!(tiny_run(&good, "0.02", &[]).status.success());
    let checkpoint = fs::read(good.join("checkpoint.bin")).unwrap();
    let damaged = |name: &str, edit: &dyn Fn(&mut Vec<u8>)| {
        let dir = t.join(name);
        fs::create_dir_all(&dir).unwrap();
        fs::copy(good.join("scene.toml"), dir.join("scene.toml")).unwrap();
        fs::copy(good.join("frames.csv"), dir.join("frames.csv")).unwrap();
        fs::copy(good.join("diagnostics.csv"), dir.join("diagnostics.csv")).unwrap();
        let mut bytes = checkpoint.clone();
        edit(&mut bytes);
        fs::write(dir.join("checkpoint.bin"), bytes).unwrap();
        dir.to_string_lossy().into_owned()
    };
    let corrupted = damaged("corrupted", &|b| {
        let k = b.len() / 2;
        b[k] ^= 0xff;
    });
    let truncated = damaged("truncated", &|b| b.truncate(b.len() - 100));
    let versioned = damaged("versioned", &|b| b[8] = 99);
    let edited = damaged("edited", &|_| {});
    fs::write(
        Path::new(&edited).join("scene.toml"),
        format!("{dam}[fluid]\ndx = 0.2\n"),
    )
    .unwrap();

    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["check".into(), file("syntax.toml", "[scene\nkind = 1")],
            "line 1",
        ),
        // A tank a million metres wide: refused at once, naming the field
        // (it used to fill 4.7 GB under `sph check` and never start).
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "scene.tank_width=1e6".into(),
            ],
            "`scene.tank_width` and `scene.tank_height` = 1000000 m",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "scene.tank_width=1e30".into(),
            ],
            "wall particles and a neighbour grid",
        ),
        (
            vec![
                "check".into(),
                file("unknown.toml", &format!("{dam}[fluid]\ndxx = 0.1\n")),
            ],
            "`fluid.dxx` (line 4): unknown field",
        ),
        (
            vec!["check".into(), file("noscene.toml", "[fluid]\ndx = 0.1\n")],
            "missing `[scene]`",
        ),
        (
            vec![
                "check".into(),
                file("nokind.toml", "[scene]\nwidth = 1.0\n"),
            ],
            "missing field `kind`",
        ),
        (
            vec![
                "check".into(),
                file("kind.toml", "[scene]\nkind = \"dam\"\n"),
            ],
            "unknown scene `dam`",
        ),
        (
            vec![
                "check".into(),
                file("type.toml", &format!("{dam}[fluid]\ndx = \"fine\"\n")),
            ],
            "`fluid.dx` (line 4): invalid type",
        ),
        (
            vec![
                "check".into(),
                file("section.toml", &format!("{dam}[fluids]\ndx = 0.1\n")),
            ],
            "`fluids` (line 3): unknown section",
        ),
        (
            vec![
                "check".into(),
                file(
                    "gravity.toml",
                    &format!("{dam}[fluid]\ngravity = \"down\"\n"),
                ),
            ],
            "`fluid.gravity`",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "fluid.dx=0".into(),
            ],
            "`fluid.dx` = 0",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "fluid.dx=-0.1".into(),
            ],
            "`fluid.dx` = -0.1",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "fluid.support_ratio=9".into(),
            ],
            "fluid.support_ratio",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "boundary.restitution=1.5".into(),
            ],
            "boundary.restitution",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "boundary.restitution=-0.2".into(),
            ],
            "boundary.restitution",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "scene.column_width=5".into(),
            ],
            "outside the walls",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "scene.column_width=0.001".into(),
            ],
            "no fluid particles",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "fluid.dx=1e-6".into(),
            ],
            "GiB",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "fluid.sound_speed=-3".into(),
            ],
            "fluid.sound_speed",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "fluid.time_step.fixed=0".into(),
            ],
            "fluid.time_step.fixed",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "fluid.integrator=euler".into(),
            ],
            "`fluid.integrator` (set by --set): unknown variant `euler`, expected `symplectic_euler` or `velocity_verlet`",
        ),
        (
            vec![
                "check".into(),
                file(
                    "kernel.toml",
                    &format!("{dam}[fluid]\ndensity_kernel = \"cubic\"\n"),
                ),
            ],
            "`fluid.density_kernel` (line 4): unknown variant `cubic`",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "fluid.gamma=20".into(),
            ],
            "invalid parameter `fluid.gamma` = 20: allowed a number in [1, 10]",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "output.renderer=metal".into(),
            ],
            "`output.renderer` (set by --set): unknown variant `metal`, expected one of `auto`, `gpu`, `cpu`",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "output.fps=-1".into(),
            ],
            "output.fps",
        ),
        (
            vec![
                "check".into(),
                "dam_break".into(),
                "--set".into(),
                "fluid.dx".into(),
            ],
            "expected `path=value`",
        ),
        (
            vec![
                "check".into(),
                "heart".into(),
                "--set".into(),
                "fluid.support_ratio=4.5".into(),
            ],
            "`fluid.support_ratio` = 4.5 is out of range: allowed 1.5",
        ),
        (
            vec![
                "check".into(),
                "heart".into(),
                "--set".into(),
                "fluid.rest_density=1000".into(),
            ],
            "reads only `fluid.dx`, `fluid.support_ratio` and `fluid.sound_speed`",
        ),
        (
            vec![
                "check".into(),
                "drop_into_pool".into(),
                "--set".into(),
                "scene.height=0.2".into(),
            ],
            "must lie above the pool",
        ),
        (
            vec![
                "check".into(),
                t.join("missing.toml").to_string_lossy().into_owned(),
            ],
            "cannot read scene file",
        ),
        (
            vec![
                "run".into(),
                "dam_break".into(),
                "--quiet".into(),
                "--out".into(),
                unwritable,
            ],
            "cannot create output directory",
        ),
        (vec!["resume".into(), corrupted], "checksum does not match"),
        (vec!["resume".into(), truncated], "truncated"),
        (vec!["resume".into(), versioned], "format version 99"),
        (vec!["resume".into(), edited], "belongs to another scene"),
        (
            vec!["resume".into(), t.to_string_lossy().into_owned()],
            "not a run directory",
        ),
    ];
    assert!(cases.len() >= 20);
    for (args, expected) in &cases {
        let output = sph().args(args).output().expect("sph starts");
        let message = stderr(&output);
        assert_eq!(
            output.status.code(),
            Some(2),
            "{args:?} should exit with 2:\n{message}"
        );
        assert!(
            message.contains(expected),
            "{args:?}: expected `{expected}` in:\n{message}"
        );
        assert!(
            !message.contains("panicked"),
            "{args:?} panicked:\n{message}"
        );
    }
}
