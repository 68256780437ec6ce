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

/// The coarsest validated heart (dx = 1.5 mm, one warm-up beat) for one whole beat,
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
            "fluid.dx=0.0015",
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

/// A heart scene may name its blood's scheme: `fluid.scheme = "dfsph"` runs
/// the blood under DFSPH (the confined solve, docs/heart.md §7), the
/// effective scene and the resolved parameters say so, and the summary
/// lists the SPH checks that failed (none here).
#[test]
fn the_heart_runs_its_blood_under_the_scheme_its_scene_names() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("heart_dfsph");
    let output = run(&[
        "run",
        "heart",
        "--set",
        "fluid.scheme=dfsph",
        "--set",
        "fluid.dx=0.0015",
        "--set",
        "heart.warmup_beats=1",
        "--end-time",
        "0.01",
        "--fps",
        "0",
        "--renderer",
        "cpu",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    for file in ["scene.toml", "resolved.toml"] {
        let text = fs::read_to_string(dir.join(file)).unwrap();
        assert!(text.contains("scheme = \"dfsph\""), "{file}: {text}");
    }
    assert!(dir.join("timeseries.csv").is_file());
    // The run judges itself by the SPH checks; 10 ms at 1.5 mm passes them.
    let summary = summary(&dir);
    assert_eq!(
        summary["heart_checks"]["failed"],
        serde_json::json!([]),
        "{summary}"
    );
}

/// Every scene under `scenes/examples/` passes `sph check` (parse, ranges,
/// the 0-D model check, and a build with warm-up, fill and relaxation),
/// coarse; the heart examples also run 50 ms of SPH blood, and their
/// effective scene keeps the physiology they set.
#[test]
fn the_example_hearts_parse_build_and_run() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/examples");
    let mut names: Vec<String> = Vec::new();
    for entry in fs::read_dir(root).expect("scenes/examples/") {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        // The heart examples only (tests/custom.rs runs the custom ones).
        if !(name.starts_with("heart_") && path.extension().is_some_and(|e| e == "toml")) {
            continue;
        }
        // The coarsest spacing the heart's blood is validated at.
        let coarse = ["--set", "fluid.dx=0.0015", "--set", "heart.warmup_beats=1"];
        let mut args = vec!["check", path.to_str().unwrap()];
        args.extend_from_slice(&coarse);
        let output = run(&args);
        assert!(output.status.success(), "{name}: {}", stderr(&output));
        let printed = String::from_utf8_lossy(&output.stdout);
        assert!(!printed.contains("warning"), "{name}: {printed}");
        // 2 mm is not: refused, naming the range that holds.
        let mut args = vec!["check", path.to_str().unwrap()];
        args.extend_from_slice(&["--set", "fluid.dx=0.002"]);
        let output = run(&args);
        assert_eq!(output.status.code(), Some(2), "{name}");
        assert!(
            stderr(&output).contains("allowed 0.0008 ≤ fluid.dx ≤ 0.0015 m"),
            "{name}: {}",
            stderr(&output)
        );
        let dir = tmp.path().join(&name);
        let mut args = vec![
            "run",
            path.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--end-time",
            "0.05",
            "--fps",
            "0",
            "--renderer",
            "cpu",
            "--quiet",
        ];
        args.extend_from_slice(&coarse);
        let output = run(&args);
        assert!(output.status.success(), "{name}: {}", stderr(&output));
        assert!(dir.join("timeseries.csv").is_file(), "{name}");
        let scene = fs::read_to_string(dir.join("scene.toml")).unwrap();
        match name.as_str() {
            "heart_tachycardia" => assert!(scene.contains("rate = 120"), "{scene}"),
            "heart_weak_ventricle" => assert!(scene.contains("emax = 1.15"), "{scene}"),
            _ => {}
        }
        names.push(name);
    }
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    assert!(
        names.contains(&"heart_tachycardia") && names.contains(&"heart_weak_ventricle"),
        "{names:?}"
    );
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
    // Other h/dx and c0 than the validated defaults run, with a warning.
    assert!(
        text.contains("validated at h/dx = 3 and c0 = 15 m/s"),
        "{text}"
    );
    // A low viscosity at a coarse spacing is outside what was measured.
    let output = run(&[
        "check",
        "heart",
        "--set",
        "fluid.dx=1.5e-3",
        "--set",
        "heart.blood.viscosity=1e-5",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.contains("below the default 2e-5"), "{text}");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    for entry in fs::read_dir(root).expect("scenes/") {
        let path = entry.unwrap().path();
        if path.is_dir() {
            continue; // scenes/examples/: tests/custom.rs and `the_example_hearts_parse_build_and_run`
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
            "`fluid.gamma` = 20 is out of range: allowed 1 ≤ fluid.gamma ≤ 10",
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
            "reads only `fluid.dx`, `fluid.support_ratio`, `fluid.sound_speed` and `fluid.scheme`",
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
        // The heart's physiology: each field by its dotted path, the value and
        // the range with its unit (docs/heart.md §11).
        (
            vec![
                "check".into(),
                "heart".into(),
                "--set".into(),
                "heart.circulation.emax=-1".into(),
            ],
            "`heart.circulation.emax` = -1 is out of range: allowed 1 ≤ heart.circulation.emax ≤ 3.5 mmHg/mL",
        ),
        (
            vec![
                "check".into(),
                "heart".into(),
                "--set".into(),
                "heart.rate=200".into(),
            ],
            "`heart.rate` = 200 is out of range: allowed 50 ≤ heart.rate ≤ 150 bpm",
        ),
        (
            vec![
                "check".into(),
                "heart".into(),
                "--set".into(),
                "heart.electro.tau2=5".into(),
            ],
            "`heart.electro.tau2` = 5 is out of range: allowed 15 ≤ heart.electro.tau2 ≤ 60 ms",
        ),
        (
            vec![
                "check".into(),
                "heart".into(),
                "--set".into(),
                "heart.geometry.diameter=70".into(),
            ],
            "`heart.geometry.diameter` = 70 is out of range: allowed 50 ≤ heart.geometry.diameter ≤ 60 mm",
        ),
        (
            vec![
                "check".into(),
                "heart".into(),
                "--set".into(),
                "heart.blood.viscosity=3.3e-6".into(),
            ],
            "`heart.blood.viscosity` = 0.0000033 is out of range: allowed 0.00001 ≤ heart.blood.viscosity ≤ 0.00004 m²/s",
        ),
        (
            vec![
                "check".into(),
                "heart".into(),
                "--set".into(),
                "heart.circulation.emaks=2".into(),
            ],
            "`heart.circulation.emaks` (set by --set): unknown field",
        ),
        (
            vec![
                "check".into(),
                "heart".into(),
                "--set".into(),
                "heart.circulation.p_la=14".into(),
            ],
            "resting filled volume",
        ),
        (
            vec![
                "check".into(),
                "heart".into(),
                "--set".into(),
                "heart.circulation.p_la=5".into(),
            ],
            "hinges come",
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

#[test]
fn help_names_the_scene_kinds_the_docs_the_outputs_and_the_exit_codes() {
    let output = run(&["--help"]);
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    for kind in [
        "dam_break",
        "hydrostatic_tank",
        "drop_into_pool",
        "sloshing",
        "piston",
        "poiseuille",
        "couette",
        "taylor_green",
        "heart",
        "custom",
    ] {
        assert!(text.contains(kind), "{kind}: {text}");
    }
    for needle in [
        "README.md, section \"Scene format\"",
        "docs/custom_scenes.md",
        "sph fields",
        "scene.toml",
        "frames/",
        "diagnostics.csv",
        "summary.json",
        "resolved.toml",
        "checkpoint.bin",
        "particles.pvd",
        "Exit codes: 0 done; 1",
        "2 bad input",
        "130 interrupted",
    ] {
        assert!(text.contains(needle), "{needle}: {text}");
    }
    // The documented codes are the real ones: 2 for a bad command line and a bad field.
    assert_eq!(run(&["run", "--no-such-flag"]).status.code(), Some(2));
    let output = run(&["check", "dam_break", "--set", "run.end_time=-1"]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
}

#[test]
fn scenes_show_prints_every_template_and_the_printed_dam_break_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let tmp = tempfile::tempdir().expect("temp dir");
    for (name, file) in [
        ("dam_break", "dam_break.toml"),
        ("hydrostatic_tank", "hydrostatic_tank.toml"),
        ("drop_into_pool", "drop_into_pool.toml"),
        ("sloshing", "sloshing.toml"),
        ("piston", "piston.toml"),
        ("poiseuille", "poiseuille.toml"),
        ("couette", "couette.toml"),
        ("taylor_green", "taylor_green.toml"),
        ("heart", "heart.toml"),
        ("colliding_columns", "examples/colliding_columns.toml"),
        ("cylinder_flow", "examples/cylinder_flow.toml"),
        ("sloshing_svg", "examples/sloshing_svg.toml"),
        ("wave_tank", "examples/wave_tank.toml"),
        ("beach.csv", "examples/beach.csv"),
        ("tank.svg", "examples/tank.svg"),
    ] {
        let output = run(&["scenes", "--show", name]);
        assert!(output.status.success(), "{name}: {}", stderr(&output));
        let expected = fs::read_to_string(root.join(file)).expect("scene file");
        assert_eq!(String::from_utf8_lossy(&output.stdout), expected, "{name}");
        // The printed examples parse and build where their data files lie beside them.
        let printed = tmp.path().join(Path::new(file).file_name().unwrap());
        fs::write(&printed, &output.stdout).unwrap();
    }
    for example in [
        "wave_tank.toml",
        "sloshing_svg.toml",
        "colliding_columns.toml",
    ] {
        let path = tmp.path().join(example);
        let output = run(&["check", path.to_str().unwrap(), "--set", "fluid.dx=0.05"]);
        assert!(output.status.success(), "{example}: {}", stderr(&output));
    }
    // `sph scenes --show dam_break > my.toml && sph run my.toml`.
    let output = run(&["scenes", "--show", "dam_break"]);
    let my = scene_file(
        tmp.path(),
        "my.toml",
        &String::from_utf8_lossy(&output.stdout),
    );
    let dir = tmp.path().join("out");
    let mut args = vec![
        "run",
        my.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--end-time",
        "0.05",
    ];
    args.extend_from_slice(TINY);
    let output = run(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(dir.join("summary.json").is_file());
    // An unknown name: exit 2 and the names.
    let output = run(&["scenes", "--show", "dam_brake"]);
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    for name in ["dam_break", "heart", "wave_tank", "beach.csv"] {
        assert!(message.contains(name), "{message}");
    }
    // The listing names the examples and --show.
    let text = String::from_utf8_lossy(&run(&["scenes"]).stdout).into_owned();
    assert!(
        text.contains("wave_tank") && text.contains("--show"),
        "{text}"
    );
}

#[test]
fn fields_lists_every_checked_field_with_its_range() {
    let output = run(&["fields"]);
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    for needle in [
        "fluid.support_ratio",
        "≥ 1.2, ≤ 5",
        "fluid.time_step.courant",
        "boundary.restitution",
        "run.end_time",
        "output.diagnostics_rate",
        "gauge[].kind",
        "scene.tank_width (dam_break)",
        "scene.fill (sloshing)",
        "≥ 0.01, ≤ 0.95",
        "heart.circulation.emax",
        "scene.expected_speed (custom)",
        "domain.periodic",
        "wall[].shape",
        "wall[].restitution",
        "wall[].radius (circle)",
        "wall[].motion.angular_velocity (rotate)",
        "fluid_block[].velocity",
        "inflow[].velocity",
        "outflow[].max",
    ] {
        assert!(text.contains(needle), "{needle}: {text}");
    }
    assert!(!text.contains("Not listed"), "{text}");
    // One kind's fields alone.
    let output = run(&["fields", "--kind", "heart"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.contains("heart.rate"), "{text}");
    // Its own rows only: the generic [fluid] table is not shown, but the
    // heart's own range of `fluid.dx` is.
    assert!(
        !text.contains("fluid.support_ratio") && !text.contains("scene."),
        "{text}"
    );
    assert!(
        text.contains("fluid.dx") && text.contains("the spacings the blood is validated at"),
        "{text}"
    );
    let output = run(&["fields", "--kind", "dam_brake"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("dam_break"), "{}", stderr(&output));
    // README's table is `sph fields --markdown`, byte for byte.
    let output = run(&["fields", "--markdown"]);
    let table = String::from_utf8_lossy(&output.stdout).into_owned();
    let readme = fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
        .expect("README.md");
    let start = "<!-- sph fields --markdown: start -->\n";
    let end = "<!-- sph fields --markdown: end -->";
    let inner = &readme[readme.find(start).expect("start marker") + start.len()
        ..readme.find(end).expect("end marker")];
    assert_eq!(
        inner, table,
        "README.md's field table is stale: paste `sph fields --markdown`"
    );
}

/// The default and the allowed values of the `sph fields` row whose field
/// is `name` (the rows are aligned under the header's columns).
fn field_row(text: &str, name: &str) -> Option<(String, String)> {
    // The header is ASCII: its byte offsets are the columns.
    let header = text.lines().next()?;
    let unit = header.find("unit")?;
    let default = header.find("default")?;
    let allowed = header.find("allowed")?;
    text.lines().find_map(|line| {
        let chars: Vec<char> = line.chars().collect();
        let cell = |from: usize, to: usize| {
            let to = to.min(chars.len());
            chars
                .get(from.min(to)..to)
                .map(|c| c.iter().collect::<String>().trim().to_string())
                .unwrap_or_default()
        };
        (cell(0, unit) == name).then(|| (cell(default, allowed), cell(allowed, chars.len())))
    })
}

/// Every `[scene]` key of each built-in kind's template (`sph scenes --show
/// KIND`) is listed by `sph fields --kind KIND`, and just past each bound
/// the listing shows, `sph check` refuses the value (exit 2) naming the
/// field and that bound.
#[test]
fn fields_lists_each_kinds_scene_keys_with_the_bounds_the_loader_refuses_past() {
    let mut refusals = 0;
    for kind in [
        "dam_break",
        "hydrostatic_tank",
        "drop_into_pool",
        "sloshing",
        "piston",
        "poiseuille",
        "couette",
        "taylor_green",
    ] {
        let template = run(&["scenes", "--show", kind]);
        let template: toml::Table = String::from_utf8_lossy(&template.stdout)
            .parse()
            .expect("a TOML template");
        let keys: Vec<&String> = template["scene"]
            .as_table()
            .expect("[scene]")
            .keys()
            .filter(|k| *k != "kind")
            .collect();
        assert!(!keys.is_empty(), "{kind}");
        let listing = run(&["fields", "--kind", kind]);
        assert!(listing.status.success(), "{}", stderr(&listing));
        let listing = String::from_utf8_lossy(&listing.stdout).into_owned();
        for key in keys {
            let name = format!("scene.{key} ({kind})");
            let (_, allowed) =
                field_row(&listing, &name).unwrap_or_else(|| panic!("{name} not in:\n{listing}"));
            // Each numeric bound: `> lo`, `≥ lo`, `≤ hi`.
            for part in allowed.split("; ").next().unwrap_or("").split(", ") {
                let Some((sign, number)) = part.split_once(' ') else {
                    continue;
                };
                let Ok(bound) = number.parse::<f64>() else {
                    continue;
                };
                let step = if bound.fract() == 0.0 {
                    1.0
                } else {
                    0.01 * bound.abs()
                };
                let (outside, named) = match sign {
                    ">" => (bound, format!("> {number}")),
                    "≥" => (bound - step, format!("{number} ≤")),
                    "≤" => (bound + step, format!("≤ {number}")),
                    _ => continue,
                };
                let set = format!("scene.{key}={outside}");
                let output = run(&["check", kind, "--set", &set]);
                let message = stderr(&output);
                assert_eq!(output.status.code(), Some(2), "{kind} {set}: {message}");
                assert!(
                    message.contains(&format!("`scene.{key}`"))
                        && (message.contains(&named) || message.contains(&format!("≥ {number}"))),
                    "{kind} {set}: `{message}` does not name `{part}`"
                );
                refusals += 1;
            }
        }
    }
    assert!(refusals >= 25, "{refusals}");
}

/// Every key the custom examples (and the built-in scenes' custom twins)
/// use is listed by `sph fields`, under its element's path (a motion's
/// under its law).
#[test]
fn fields_lists_every_key_the_custom_examples_use() {
    let listing = String::from_utf8_lossy(&run(&["fields"]).stdout).into_owned();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/examples");
    let mut files: Vec<PathBuf> = Vec::new();
    for dir in [root.clone(), root.join("twins")] {
        for entry in fs::read_dir(&dir).expect("examples") {
            let path = entry.expect("entry").path();
            if path.extension().is_some_and(|e| e == "toml") {
                files.push(path);
            }
        }
    }
    let mut checked = 0;
    for file in files {
        let table: toml::Table = fs::read_to_string(&file)
            .expect("readable")
            .parse()
            .expect("TOML");
        if table["scene"]["kind"].as_str() != Some("custom") {
            continue;
        }
        let mut names: Vec<String> = Vec::new();
        for (key, _) in table["scene"].as_table().expect("[scene]") {
            if key != "kind" {
                names.push(format!("scene.{key} (custom)"));
            }
        }
        if let Some(domain) = table.get("domain").and_then(|d| d.as_table()) {
            names.extend(domain.keys().map(|k| format!("domain.{k}")));
        }
        for element in ["wall", "fluid_block", "inflow", "outflow", "gauge"] {
            let Some(items) = table.get(element).and_then(|v| v.as_array()) else {
                continue;
            };
            for item in items {
                let item = item.as_table().expect("a table");
                for (key, value) in item {
                    names.push(format!("{element}[].{key}"));
                    if key == "motion" {
                        let motion = value.as_table().expect("an inline table");
                        let law = motion["law"].as_str().expect("a law");
                        names.push("wall[].motion.law".into());
                        for k in motion.keys().filter(|k| *k != "law") {
                            names.push(format!("wall[].motion.{k} ({law})"));
                        }
                    }
                }
            }
        }
        for name in names {
            let listed = listing.lines().any(|line| {
                line.strip_prefix(&name)
                    .is_some_and(|rest| rest.starts_with("  ") || rest.starts_with(" ("))
            });
            assert!(listed, "{}: {name} is not listed", file.display());
            checked += 1;
        }
    }
    assert!(checked >= 100, "{checked}");
}

#[test]
fn check_estimates_steps_wall_time_and_disk_and_warns() {
    let output = run(&["check", "dam_break", "--set", "fluid.dx=0.1"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = String::from_utf8_lossy(&output.stdout);
    // 1 × 2 m column at dx = 0.1: 10 × 20 particles; c0 = 62.64 m/s, h = 0.1 m:
    // dt = 0.4 × 0.1 / 62.64 = 6.39e-4 s, 3 s / dt = 4699 steps.
    assert!(text.contains("with 200 particles"), "{text}");
    assert!(text.contains("steps: about 4699 "), "{text}");
    assert!(text.contains("wall time: about "), "{text}");
    assert!(text.contains("timed probe steps took"), "{text}");
    assert!(text.contains("disk: about "), "{text}");
    assert!(!text.contains("warning"), "{text}");
    // A fixed step above the acoustic limit, and 5 particles across the column.
    let output = run(&[
        "check",
        "dam_break",
        "--set",
        "fluid.dx=0.2",
        "--set",
        "fluid.time_step.fixed=1e-2",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(
        text.contains("warning: `fluid.time_step.fixed` = 0.01 s is above the acoustic limit"),
        "{text}"
    );
    assert!(
        text.contains("warning: very low resolution: 5.0 particles across `scene.column_width`"),
        "{text}"
    );
    assert!(text.contains("steps: about 300 "), "{text}");
    // DFSPH steps at the flow's speed: the estimate takes the probe's step,
    // from rest the start-up limit √(η dx/g) = √(1e-3 × 0.1 m / 9.81 m/s²)
    // = 3.19e-3 s, five times the acoustic one, and a fixed step above the
    // acoustic limit is no warning there.
    let dfsph = |extra: &[&str]| {
        let mut args = vec![
            "check",
            "dam_break",
            "--set",
            "fluid.dx=0.1",
            "--set",
            "fluid.scheme=dfsph",
        ];
        args.extend_from_slice(extra);
        let output = run(&args);
        assert!(output.status.success(), "{}", stderr(&output));
        String::from_utf8_lossy(&output.stdout).into_owned()
    };
    let text = dfsph(&[]);
    assert!(
        text.contains("DFSPH's mean step over the timed probe"),
        "{text}"
    );
    assert!(text.contains("dt = 3.19"), "{text}");
    let text = dfsph(&["--set", "fluid.time_step.fixed=1e-3"]);
    assert!(!text.contains("above the acoustic limit"), "{text}");
}

/// Bytes of every file under `dir`.
fn disk_use(dir: &Path) -> u64 {
    fs::read_dir(dir)
        .expect("dir")
        .map(|e| {
            let path = e.unwrap().path();
            if path.is_dir() {
                disk_use(&path)
            } else {
                fs::metadata(&path).unwrap().len()
            }
        })
        .sum()
}

#[test]
fn checks_disk_estimate_is_within_a_factor_of_two_of_the_run() {
    let set = [
        "--set",
        "fluid.dx=0.05",
        "--set",
        "run.end_time=0.5",
        "--set",
        "output.renderer=cpu",
    ];
    let mut args = vec!["check", "dam_break"];
    args.extend_from_slice(&set);
    let output = run(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = String::from_utf8_lossy(&output.stdout).into_owned();
    let line = text
        .lines()
        .find(|l| l.contains("disk: about "))
        .expect("disk line");
    let words: Vec<&str> = line.split_whitespace().collect();
    let value: f64 = words[2].parse().expect("a number");
    let estimate = value
        * match words[3] {
            "KiB" => 1024.0,
            "MiB" => 1048576.0,
            "GiB" => 1073741824.0,
            other => panic!("{other}"),
        };
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("out");
    let mut args = vec![
        "run",
        "dam_break",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(&set);
    let output = run(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    let actual = disk_use(&dir) as f64;
    assert!(
        estimate > 0.5 * actual && estimate < 2.0 * actual,
        "estimate {estimate} B, actual {actual} B"
    );
}

/// Whether a GPU adapter exists. Without one a GPU test passes as a skip,
/// saying so, unless `SPH_RENDER_REQUIRE_GPU` is set (CI), where it fails.
fn gpu_available(test: &str) -> bool {
    match sph_gpu::GpuContext::new() {
        Ok(ctx) => {
            eprintln!("{test}: on {}", ctx.description());
            true
        }
        Err(e) => {
            assert!(
                std::env::var_os("SPH_RENDER_REQUIRE_GPU").is_none(),
                "{test}: no GPU adapter, and SPH_RENDER_REQUIRE_GPU requires one: {e}"
            );
            eprintln!("skipped {test}: {e}");
            false
        }
    }
}

#[test]
fn the_backend_takes_its_names_only_and_the_heart_refuses_the_gpu() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let t = tmp.path();
    let output = run(&["run", "dam_break", "--backend", "bogus", "--quiet"]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    let message = stderr(&output);
    assert!(message.contains("cpu, gpu, auto"), "{message}");
    let output = run(&["check", "dam_break", "--set", "run.backend=\"bogus\""]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    let message = stderr(&output);
    assert!(
        message.contains("`run.backend`") && message.contains("`cpu`, `gpu`, `auto`"),
        "{message}"
    );
    // The heart keeps its CPU solver: a clean refusal, before any work.
    let heart = scene_file(
        t,
        "heart_gpu.toml",
        "[scene]\nkind = \"heart\"\n\n[run]\nbackend = \"gpu\"\n",
    );
    let out = t.join("heart_out");
    for args in [
        vec![
            "run",
            heart.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
        vec!["check", heart.to_str().unwrap()],
        vec![
            "run",
            "heart",
            "--backend",
            "gpu",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
    ] {
        let output = run(&args);
        let message = stderr(&output);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {message}");
        assert!(
            message.contains("cannot run the heart") && message.contains("heart model"),
            "{args:?}: {message}"
        );
        assert!(!message.contains("panicked"), "{message}");
    }
    assert!(!out.exists(), "a refused run writes nothing");
    // `sph check` names the backend without building anything on a device.
    for (backend, expected) in [
        ("cpu", "backend: cpu"),
        ("gpu", "backend: gpu"),
        ("auto", "backend: auto"),
    ] {
        let output = run(&[
            "check",
            "dam_break",
            "--set",
            "fluid.dx=0.1",
            "--set",
            &format!("run.backend=\"{backend}\""),
        ]);
        assert!(output.status.success(), "{}", stderr(&output));
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(stdout.contains(expected), "{stdout}");
    }
    let fields = run(&["fields"]);
    let text = String::from_utf8_lossy(&fields.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("run.backend"))
        .unwrap_or_else(|| panic!("no run.backend in:\n{text}"));
    assert!(line.contains("\"cpu\" / \"gpu\" / \"auto\""), "{line}");
    let help = run(&["run", "--help"]);
    assert!(String::from_utf8_lossy(&help.stdout).contains("--backend <BACKEND>"));
}

#[test]
fn a_dam_break_on_the_gpu_backend_names_its_adapter_and_writes_the_wall_loads() {
    if !gpu_available("a_dam_break_on_the_gpu_backend") {
        return;
    }
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("gpu");
    let output = tiny_run(
        &dir,
        "0.05",
        &["--set", "fluid.dx=0.05", "--backend", "gpu"],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let s = summary(&dir);
    assert_eq!(s["backend"], "gpu");
    assert!(
        !s["adapter"].as_str().expect("an adapter").is_empty(),
        "{s}"
    );
    assert_eq!(s["escaped"], 0);
    assert_eq!(s["particles"]["final"], 800);
    // The GPU run's wall loads: its state through the CPU's load formulas.
    let forces = fs::read_to_string(dir.join("forces.csv")).unwrap();
    assert!(forces.lines().count() > 1, "{forces}");
    let resolved = fs::read_to_string(dir.join("resolved.toml")).unwrap();
    assert!(resolved.contains("backend = \"gpu\""), "{resolved}");

    // `auto`: the GPU on a hardware adapter, the CPU on a software one
    // (saying so); resolved.toml records which, never "auto".
    let auto = tmp.path().join("auto");
    let output = tiny_run(&auto, "0.02", &["--backend", "auto"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let s = summary(&auto);
    let resolved = fs::read_to_string(auto.join("resolved.toml")).unwrap();
    let used = s["backend"].as_str().unwrap().to_string();
    assert!(
        resolved.contains(&format!("backend = \"{used}\"")),
        "{resolved}"
    );
    if used == "cpu" {
        assert!(s["adapter"].is_null());
        let message = stderr(&output);
        assert!(
            message.contains("backend auto:") && message.contains("running on the CPU"),
            "{message}"
        );
    }

    // What the GPU backend lacks is refused by name, as bad input.
    let output = tiny_run(
        &tmp.path().join("dfsph"),
        "0.02",
        &["--set", "fluid.scheme=\"dfsph\"", "--backend", "gpu"],
    );
    let message = stderr(&output);
    assert_eq!(output.status.code(), Some(2), "{message}");
    assert!(
        message.contains("dfsph") && message.contains("--backend cpu"),
        "{message}"
    );
}

#[test]
fn a_resumed_gpu_run_ends_bit_identical_to_an_uninterrupted_gpu_run() {
    if !gpu_available("a_resumed_gpu_run") {
        return;
    }
    let tmp = tempfile::tempdir().expect("temp dir");
    let whole = tmp.path().join("whole");
    let split = tmp.path().join("split");
    let gpu = ["--set", "run.checkpoint_interval=0.04", "--backend", "gpu"];
    let output = tiny_run(&whole, "0.15", &gpu);
    assert!(output.status.success(), "{}", stderr(&output));
    let output = tiny_run(&split, "0.0712", &gpu);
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
    assert_eq!(b["backend"], "gpu", "the resumed run stays on the GPU");
    assert_eq!(a["adapter"], b["adapter"]);
    assert_eq!(a["state_checksum"], b["state_checksum"]);
    assert_eq!(a["steps"], b["steps"]);
    assert_eq!(a["simulated_time_s"], b["simulated_time_s"]);
    // (Not the mean: the resumed run reads the first rows back from the
    // CSV's digits, on the CPU as well.)
    assert_eq!(a["density_error"]["max"], b["density_error"]["max"]);
    for table in [
        "diagnostics.csv",
        "frames.csv",
        "scene.toml",
        "resolved.toml",
    ] {
        assert_eq!(
            fs::read_to_string(whole.join(table)).unwrap(),
            fs::read_to_string(split.join(table)).unwrap(),
            "{table}"
        );
    }
}
