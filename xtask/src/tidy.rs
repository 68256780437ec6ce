//! House rules as ordinary tests ("tidy"): the layering of `ARCHITECTURE.md`, a
//! `//!` header on every source file, no placeholders, no citations of documents
//! outside the repository.

#[cfg(test)]
mod tests {
    use std::fs;
    use std::path::{Path, PathBuf};

    use crate::root;

    /// The allowed dependency edges (the layering of ARCHITECTURE.md; normal
    /// `[dependencies]` only; dev-dependencies are free). A crate missing here
    /// is a new crate: add it to this table and to ARCHITECTURE.md together.
    const ALLOWED: &[(&str, &[&str])] = &[
        ("sph-kernels", &[]),
        ("sph-spatial", &["glam", "rayon"]),
        (
            "sph-solver",
            &[
                "sph-kernels",
                "sph-spatial",
                "glam",
                "rayon",
                "serde",
                "thiserror",
            ],
        ),
        (
            "sph-render",
            &[
                "wgpu",
                "bytemuck",
                "glam",
                "image",
                "thiserror",
                "pollster",
                "rayon",
            ],
        ),
        (
            "sph-heart",
            &["sph-solver", "glam", "rayon", "serde", "thiserror"],
        ),
        (
            "sph-gpu",
            &[
                "sph-solver",
                "wgpu",
                "bytemuck",
                "glam",
                "thiserror",
                "pollster",
            ],
        ),
        (
            "sph-cli",
            &[
                "sph-solver",
                "sph-gpu",
                "sph-render",
                "sph-heart",
                "glam",
                "rayon",
                "image",
                "plotters",
                "clap",
                "serde",
                "serde_json",
                "serde_path_to_error",
                "toml",
                "indicatif",
                "anyhow",
                "ctrlc",
                "crc32fast",
                "postcard",
                "winit",
                "roxmltree",
                "svgtypes",
            ],
        ),
    ];

    /// The names listed in a manifest's `[dependencies]` table.
    fn dependencies(manifest: &str) -> Vec<String> {
        let mut names = Vec::new();
        let mut inside = false;
        for line in manifest.lines().map(str::trim) {
            if line.starts_with('[') {
                inside = line == "[dependencies]";
                continue;
            }
            if inside && !line.is_empty() && !line.starts_with('#') {
                let key = line.split(['=', '.']).next().unwrap_or("").trim();
                names.push(key.to_string());
            }
        }
        names
    }

    #[test]
    fn crates_depend_only_along_allowed_edges() {
        let crates = root().join("crates");
        let mut checked = 0;
        for entry in fs::read_dir(&crates).expect("crates/ is readable") {
            let dir = entry.expect("directory entry").path();
            let name = dir.file_name().unwrap().to_string_lossy().to_string();
            let manifest =
                fs::read_to_string(dir.join("Cargo.toml")).expect("every crate has a Cargo.toml");
            let allowed = ALLOWED
                .iter()
                .find(|(crate_name, _)| *crate_name == name)
                .unwrap_or_else(|| {
                    panic!("crate `{name}` is not in the layering table of xtask/src/tidy.rs")
                })
                .1;
            for dependency in dependencies(&manifest) {
                assert!(
                    allowed.contains(&dependency.as_str()),
                    "`{name}` depends on `{dependency}`, which the layering of ARCHITECTURE.md does not allow (allowed: {allowed:?})"
                );
            }
            checked += 1;
        }
        assert!(
            checked >= 2,
            "expected at least sph-kernels and sph-spatial, found {checked} crates"
        );
    }

    /// Every file under `dir` whose name ends in one of `endings`, skipping
    /// `target` and hidden directories (build outputs, not sources).
    fn files_ending_in(dir: &Path, endings: &[&str], out: &mut Vec<PathBuf>) {
        for entry in
            fs::read_dir(dir).unwrap_or_else(|e| panic!("{} is unreadable: {e}", dir.display()))
        {
            let path = entry.expect("directory entry").path();
            let name = path.file_name().unwrap().to_string_lossy();
            if path.is_dir() {
                if name != "target" && !name.starts_with('.') {
                    files_ending_in(&path, endings, out);
                }
            } else if endings.iter().any(|ending| name.ends_with(ending)) {
                out.push(path);
            }
        }
    }

    fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
        files_ending_in(dir, &[".rs"], out);
    }

    #[test]
    fn every_source_file_has_a_header_and_no_placeholders() {
        let root = root();
        let mut files = Vec::new();
        for top in ["crates", "xtask", "tests"] {
            if root.join(top).is_dir() {
                rust_files(&root.join(top), &mut files);
            }
        }
        assert!(
            files.len() > 5,
            "found only {} Rust files: is the walk broken?",
            files.len()
        );
        // Spelled in pieces so this file does not trip its own check.
        let banned = [
            concat!("todo", "!("),
            concat!("unimplemented", "!("),
            concat!("dbg", "!("),
            concat!("#[", "ignore"),
        ];
        for file in files {
            let text = fs::read_to_string(&file).expect("source file is readable");
            assert!(
                text.starts_with("//!"),
                "{} does not start with a `//!` header",
                file.display()
            );
            for pattern in banned {
                assert!(
                    !text.contains(pattern),
                    "{} contains `{pattern}`",
                    file.display()
                );
            }
        }
    }

    /// Files that still cite documents outside the repository, to be fixed by
    /// the core rebuild (others are rewriting them): remove an entry once its
    /// citations point at `docs/physics.md` or ARCHITECTURE.md.
    const CITES_OUTSIDE_DOCUMENTS: &[&str] = &[];

    /// A clone of the repository has only its own documents: sources and docs
    /// cite `docs/physics.md` and ARCHITECTURE.md, never the briefing documents
    /// beside the checkout; the heart cites `docs/heart.md`.
    #[test]
    fn no_citation_of_documents_outside_the_repository() {
        let root = root();
        let mut files = Vec::new();
        for top in ["crates", "xtask", "tests", "docs"] {
            if root.join(top).is_dir() {
                files_ending_in(&root.join(top), &[".rs", ".md", ".toml"], &mut files);
            }
        }
        for top in ["README.md", "ARCHITECTURE.md", "BENCHMARKS.md"] {
            if root.join(top).is_file() {
                files.push(root.join(top));
            }
        }
        assert!(
            files.len() > 5,
            "found only {} files: is the walk broken?",
            files.len()
        );
        // Spelled in pieces so this file does not trip its own check.
        let banned = [
            concat!("../", "shared/"),
            concat!("PHYSICS", ".md"),
            concat!("DESIGN", ".md"),
            concat!("HEART", ".md"),
        ];
        let mut offenders = Vec::new();
        for file in files {
            let relative = file
                .strip_prefix(&root)
                .expect("files lie under the root")
                .components()
                .map(|c| c.as_os_str().to_string_lossy())
                .collect::<Vec<_>>()
                .join("/");
            if CITES_OUTSIDE_DOCUMENTS.contains(&relative.as_str()) {
                continue;
            }
            let text = fs::read_to_string(&file).expect("file is readable");
            for (number, line) in text.lines().enumerate() {
                for pattern in banned {
                    if line.contains(pattern) {
                        offenders.push(format!("{relative}:{}: `{pattern}`", number + 1));
                    }
                }
            }
        }
        assert!(
            offenders.is_empty(),
            "cite docs/physics.md (with a § that exists) or ARCHITECTURE.md instead:\n{}",
            offenders.join("\n")
        );
    }
}
