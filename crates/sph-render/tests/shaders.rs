//! Every `shaders/*.wgsl` pipeline file (render or compute), prefixed with
//! `common.wgsl` (and the `device_*` passes with `device_common.wgsl`)
//! exactly as the renderer does, parses and validates with
//! naga (the WGSL front end wgpu uses), so a broken shader fails CI before
//! any GPU sees it. An unreadable or empty folder fails too.

use std::path::Path;

#[test]
fn every_shader_parses_and_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shaders");
    let entries =
        std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{} is unreadable: {e}", dir.display()));
    let common = std::fs::read_to_string(dir.join("common.wgsl"))
        .unwrap_or_else(|e| panic!("shaders/common.wgsl is unreadable: {e}"));
    let device_common = std::fs::read_to_string(dir.join("device_common.wgsl"))
        .unwrap_or_else(|e| panic!("shaders/device_common.wgsl is unreadable: {e}"));
    let mut checked = Vec::new();
    for entry in entries {
        let path = entry.expect("directory entry").path();
        if path.extension().is_none_or(|e| e != "wgsl")
            || path.ends_with("common.wgsl")
            || path.ends_with("device_common.wgsl")
        {
            continue;
        }
        let name = path.file_name().expect("file name").to_string_lossy();
        let prelude = if name.starts_with("device_") {
            common.clone() + &device_common
        } else {
            common.clone()
        };
        let source = prelude
            + &std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{} is unreadable: {e}", path.display()));
        let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| {
            panic!(
                "{}",
                e.emit_to_string_with_path(&source, &path.display().to_string())
            )
        });
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        );
        if let Err(e) = validator.validate(&module) {
            panic!(
                "{}",
                e.emit_to_string_with_path(&source, &path.display().to_string())
            );
        }
        // Render pipelines have `vs_main` and `fs_main`; compute passes `cs_main`.
        let compute = module
            .entry_points
            .iter()
            .any(|e| e.stage == naga::ShaderStage::Compute);
        let entry_points: &[&str] = if compute {
            &["cs_main"]
        } else {
            &["vs_main", "fs_main"]
        };
        for &entry_point in entry_points {
            assert!(
                module.entry_points.iter().any(|e| e.name == entry_point),
                "{} has no `{entry_point}`",
                path.display()
            );
        }
        checked.push(
            path.file_name()
                .expect("file name")
                .to_string_lossy()
                .into_owned(),
        );
    }
    checked.sort();
    // The renderer include_str!s exactly these; a missing one fails here by name.
    for expected in [
        "device_range.wgsl",
        "device_unpack.wgsl",
        "overlay.wgsl",
        "particles.wgsl",
        "surface_shade.wgsl",
        "surface_splat.wgsl",
        "walls.wgsl",
    ] {
        assert!(
            checked.iter().any(|c| c == expected),
            "shaders/{expected} is missing (found {checked:?})"
        );
    }
}
