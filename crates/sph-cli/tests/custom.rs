//! End-to-end runs of custom scenes (`kind = "custom"`): every example in
//! `scenes/examples/` runs (very coarse, briefly), a run reading an SVG
//! resumes, the rotating and table-driven wall laws run, and bad geometry
//! gets exit code 2 and a message naming the element and field.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn sph() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_sph"));
    command.env("NO_COLOR", "1");
    command
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/examples")
}

/// Cheap frames and a short end time.
const COARSE: &[&str] = &[
    "--set",
    "output.width=96",
    "--set",
    "output.height=64",
    "--fps",
    "40",
    "--renderer",
    "cpu",
    "--particles",
    "none",
    "--quiet",
];

fn coarse_run(scene: &Path, out: &Path, dx: &str, end_time: &str) -> Output {
    sph()
        .arg("run")
        .arg(scene)
        .arg("--out")
        .arg(out)
        .args(["--end-time", end_time, "--set", &format!("fluid.dx={dx}")])
        .args(COARSE)
        .output()
        .expect("sph starts")
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("valid JSON")
}

#[test]
fn every_example_runs() {
    let tmp = tempfile::tempdir().expect("temp dir");
    for (name, dx) in [
        ("wave_tank", "0.05"),
        ("cylinder_flow", "0.05"),
        ("colliding_columns", "0.06"),
        ("sloshing_svg", "0.04"),
    ] {
        let out = tmp.path().join(name);
        let scene = examples().join(format!("{name}.toml"));
        let output = coarse_run(&scene, &out, dx, "0.05");
        assert!(output.status.success(), "{name}: {}", stderr(&output));
        let s = summary(&out);
        assert_eq!(s["escaped"], 0, "{name}");
        let e = &s["density_error"];
        let (max, p99, mean) = (
            e["max"].as_f64().unwrap(),
            e["p99"].as_f64().unwrap(),
            e["mean"].as_f64().unwrap(),
        );
        assert!(
            max >= p99 && p99 >= 0.0 && mean <= max && max < 0.5,
            "{name}: {e}"
        );
        assert!(
            s["particles"]["initial"].as_u64().unwrap() > 50,
            "{name}: {s}"
        );
        assert!(s["particles"]["wall"].as_u64().unwrap() > 0, "{name}");
        if name == "cylinder_flow" {
            assert!(s["particles"]["created"].as_u64().unwrap() > 0, "{s}");
        }
        assert!(out.join("frames/frame_00001.png").exists(), "{name}");
    }
    let listed = sph().arg("scenes").output().expect("sph starts");
    assert!(String::from_utf8_lossy(&listed.stdout).contains("kind = \"custom\""));
    // The twins of the built-in scenes load and build too.
    for entry in fs::read_dir(examples().join("twins")).expect("twins/") {
        let path = entry.expect("entry").path();
        let output = sph().arg("check").arg(&path).output().expect("sph starts");
        assert!(
            output.status.success(),
            "{}: {}",
            path.display(),
            stderr(&output)
        );
    }
}

#[test]
fn a_custom_scene_with_files_resumes_from_its_run_directory() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scene = examples().join("sloshing_svg.toml");
    let (whole, split) = (tmp.path().join("whole"), tmp.path().join("split"));
    assert!(coarse_run(&scene, &whole, "0.05", "0.04").status.success());
    assert!(coarse_run(&scene, &split, "0.05", "0.02").status.success());
    // The run directory's scene names tank.svg by an absolute path, so the
    // resume finds it from anywhere.
    let effective = fs::read_to_string(split.join("scene.toml")).expect("scene.toml");
    assert!(effective.contains("tank.svg"), "{effective}");
    let output = sph()
        .current_dir(tmp.path())
        .args(["resume", "split", "--end-time", "0.04", "--quiet"])
        .output()
        .expect("sph starts");
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(
        summary(&whole)["state_checksum"],
        summary(&split)["state_checksum"]
    );
}

#[test]
fn rotating_and_table_driven_walls_run() {
    let tmp = tempfile::tempdir().expect("temp dir");
    fs::write(
        tmp.path().join("gate.csv"),
        "t, x, y\n0, 0, 0\n0.02, 0, 0.05\n1, 0, 0.05\n",
    )
    .unwrap();
    let scene = tmp.path().join("mixer.toml");
    fs::write(
        &scene,
        r#"[scene]
kind = "custom"
name = "mixer"

[[wall]]
shape = "box"
min = [0, 0]
max = [2, 1]

[[wall]]                  # a paddle turning about the tank's middle
shape = "polyline"
points = [[0.8, 0.5], [1.2, 0.5]]
motion = { law = "rotate", center = [1.0, 0.5], angular_velocity = 3.0 }

[[wall]]                  # a gate lifted by a table of offsets
shape = "polyline"
points = [[1.7, 0], [1.7, 0.3]]
motion = { law = "table", file = "gate.csv" }

[[fluid_block]]
shape = "polygon"
points = [[0, 0], [1.6, 0], [1.6, 0.4], [0, 0.4]]
velocity = ["0.1 * sin(pi * x)", 0]
"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    let output = coarse_run(&scene, &out, "0.05", "0.05");
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(summary(&out)["escaped"], 0);
}

#[test]
fn bad_geometry_gets_exit_code_2_and_names_the_element() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let t = tmp.path();
    let head = "[scene]\nkind = \"custom\"\n";
    let tank = "[[wall]]\nshape = \"box\"\nmin = [0, 0]\nmax = [1, 1]\n";
    let water = "[[fluid_block]]\nshape = \"box\"\nmin = [0, 0]\nmax = [0.5, 0.5]\n";
    fs::write(t.join("broken.svg"), "<svg><path d=").unwrap();
    fs::write(
        t.join("nopath.svg"),
        "<svg xmlns=\"http://www.w3.org/2000/svg\"/>",
    )
    .unwrap();
    fs::write(t.join("bad.csv"), "x,y\n0,0\n1,banana\n").unwrap();
    let cases: &[(&str, String, &[&str])] = &[
        (
            "two_points",
            format!("{head}[[wall]]\nshape = \"polygon\"\npoints = [[0, 0], [1, 0]]\n{water}"),
            &["`wall[0].points` (line 5)", "at least 3"],
        ),
        (
            "bow_tie",
            format!(
                "{head}{tank}[[wall]]\nshape = \"polygon\"\npoints = [[0.6, 0.6], [0.9, 0.9], [0.9, 0.6], [0.6, 0.9]]\nsolid = \"inside\"\n{water}"
            ),
            &["`wall[1].points`", "crosses itself"],
        ),
        (
            "rock_on_the_floor",
            format!(
                "{head}{tank}[[wall]]\nshape = \"polygon\"\npoints = [[0.6, 0], [0.9, 0], [0.75, 0.2]]\nsolid = \"inside\"\n{water}"
            ),
            &[
                "`wall[1].points`",
                "lies on edge 0 of wall[0]",
                "same solid twice",
            ],
        ),
        (
            "not_finite",
            format!(
                "{head}[[wall]]\nshape = \"polygon\"\npoints = [[0, 0], [nan, 1], [1, 0]]\n{water}"
            ),
            &["`wall[0].points`", "point 1", "not finite"],
        ),
        (
            "outside_domain",
            format!(
                "{head}[domain]\nmin = [-0.1, -0.1]\nmax = [1.1, 1.1]\n{tank}[[fluid_block]]\nshape = \"box\"\nmin = [0.5, 0.5]\nmax = [1.5, 0.9]\n"
            ),
            &["`fluid_block[0]` (line 10)", "outside the domain"],
        ),
        (
            "overlap",
            format!(
                "{head}{tank}[[wall]]\nshape = \"circle\"\ncenter = [0.25, 0.25]\nradius = 0.1\nsolid = \"inside\"\n{water}"
            ),
            &[
                "`fluid_block[0]`",
                "overlaps the solid side of wall[1]",
                "clip",
            ],
        ),
        (
            "missing_svg",
            format!("{head}[[wall]]\nshape = \"polygon\"\nfile = \"nowhere.svg\"\n{water}"),
            &["`wall[0].file`", "cannot read", "nowhere.svg"],
        ),
        (
            "broken_svg",
            format!("{head}[[wall]]\nshape = \"polygon\"\nfile = \"broken.svg\"\n{water}"),
            &["`wall[0].file`", "not valid SVG"],
        ),
        (
            "no_path_svg",
            format!("{head}[[wall]]\nshape = \"polygon\"\nfile = \"nopath.svg\"\n{water}"),
            &["`wall[0].file`", "no <path>"],
        ),
        (
            "bad_csv",
            format!("{head}[[wall]]\nshape = \"polyline\"\nfile = \"bad.csv\"\n{water}"),
            &["`wall[0].file`", "line 3", "banana"],
        ),
        (
            "inflow_on_wall",
            format!(
                "{head}{tank}[[inflow]]\nstart = [0, 0.2]\nend = [0, 0.8]\nvelocity = [1, 0]\n"
            ),
            &[
                "`inflow[0].start` (line 8)",
                "lies on or crosses wall[0]",
                "opening",
            ],
        ),
        (
            "inflow_along",
            format!(
                "{head}{tank}[[inflow]]\nstart = [0.2, 0.5]\nend = [0.8, 0.5]\nvelocity = [0.5, 0]\n"
            ),
            &["`inflow[0].velocity`", "does not cross"],
        ),
        (
            "unknown_field",
            format!(
                "{head}[[wall]]\nshape = \"box\"\nmin = [0, 0]\nmax = [1, 1]\ncolour = 1\n{water}"
            ),
            &["`wall[0].colour` (line 7)", "unknown field"],
        ),
        (
            "unknown_law",
            format!(
                "{head}[[wall]]\nshape = \"box\"\nmin = [0, 0]\nmax = [1, 1]\nmotion = {{ law = \"spin\" }}\n{water}"
            ),
            &["`wall[0].motion", "unknown variant `spin`", "rotate"],
        ),
        (
            "no_law",
            format!("{head}{tank}motion = {{ velocity = [1, 0] }}\n{water}"),
            &["`wall[0].motion` (line 7)", "missing `law`", "`slide`"],
        ),
        (
            "law_not_a_name",
            format!("{head}{tank}motion = {{ law = 3 }}\n{water}"),
            &[
                "`wall[0].motion.law` (line 7)",
                "expected a string",
                "`rotate`",
            ],
        ),
        (
            "field_of_another_law",
            format!(
                "{head}{tank}motion = {{ law = \"slide\", velocity = [1, 0], center = [0, 0] }}\n{water}"
            ),
            &[
                "`wall[0].motion.center` (line 7)",
                "unknown field",
                "`velocity`",
            ],
        ),
        (
            "frequency",
            format!(
                "{head}{tank}motion = {{ law = \"oscillate\", amplitude = [0.1, 0], frequency = -1 }}\n{water}"
            ),
            &["`wall[0].motion.frequency`", "-1", "≥ 0 Hz"],
        ),
        (
            "curve_segments",
            format!(
                "{head}[[wall]]\nshape = \"polygon\"\npoints = [[0, 0], [1, 0], [1, 1]]\ncurve_segments = 5000\n{water}"
            ),
            &["`wall[0].curve_segments` (line 6)", "5000", "≤ 1000"],
        ),
        (
            "scale",
            format!(
                "{head}{tank}{water}[[fluid_block]]\nshape = \"polygon\"\npoints = [[0, 0], [1, 0], [1, 1]]\nscale = 0\n"
            ),
            &["`fluid_block[1].scale`", "> 0"],
        ),
        (
            "bad_table",
            format!(
                "{head}{tank}[[wall]]\nshape = \"polyline\"\npoints = [[0.8, 0], [0.8, 0.3]]\nmotion = {{ law = \"table\", times = [0, 1, 1], offsets = [[0, 0], [0, 0.1], [0, 0.2]] }}\n{water}"
            ),
            &["`wall[1].motion.times`", "strictly increasing"],
        ),
        (
            "restitution",
            format!("{head}{tank}restitution = 1.5\n{water}"),
            &["`wall[0].restitution`", "1.5", "≤ 1"],
        ),
        (
            "side",
            format!("{head}{tank}solid = \"left\"\n{water}"),
            &["`wall[0].solid`", "container"],
        ),
        (
            "expression",
            format!("{head}{tank}{water}velocity = [\"2 * z\", 0]\n"),
            &["`fluid_block[0].velocity[0]`", "unknown name `z`"],
        ),
        (
            "max_edge",
            format!(
                "{head}[[wall]]\nshape = \"circle\"\ncenter = [0.5, 0.5]\nradius = 0.5\nmax_edge = 1e-9\n{water}"
            ),
            &["`wall[0].max_edge`", "edges"],
        ),
        (
            "deep_expression",
            format!(
                "{head}{tank}{water}velocity = [\"{}x{}\", 0]\n",
                "(".repeat(5000),
                ")".repeat(5000)
            ),
            &["`fluid_block[0].velocity[0]`", "nested deeper"],
        ),
        (
            "huge_domain",
            format!("{head}[domain]\nmin = [-1e6, -1e6]\nmax = [1e6, 1e6]\n{tank}{water}"),
            &["the domain", "neighbour grid", "GiB"],
        ),
        (
            "huge_block",
            format!("{head}[[fluid_block]]\nshape = \"box\"\nmin = [0, 0]\nmax = [1e5, 1e5]\n"),
            &["`fluid.dx`", "particles", "GiB"],
        ),
        (
            "no_fluid",
            format!("{head}{tank}"),
            &["`fluid_block`", "at least one"],
        ),
        (
            "wall_elsewhere",
            format!("[scene]\nkind = \"dam_break\"\n{tank}"),
            &["`wall`", "`kind = \"custom\"` scenes only"],
        ),
        (
            "periodic",
            format!("{head}[domain]\nperiodic = [\"x\"]\n{tank}{water}"),
            &["`domain.periodic`", "min"],
        ),
    ];
    for (name, text, expected) in cases {
        let path = t.join(format!("{name}.toml"));
        fs::write(&path, text).unwrap();
        let output = sph().arg("check").arg(&path).output().expect("sph starts");
        let message = stderr(&output);
        assert_eq!(
            output.status.code(),
            Some(2),
            "{name} should exit with 2:\n{message}"
        );
        for e in *expected {
            assert!(message.contains(e), "{name}: expected `{e}` in:\n{message}");
        }
        assert!(!message.contains("panicked"), "{name} panicked:\n{message}");
    }
}
