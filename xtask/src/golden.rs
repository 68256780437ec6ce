//! `cargo xtask golden [--bless] [--require-gpu]`: the sph-render golden
//! images, both renderers, compared with `tests/golden/*.png` by FLIP.
//!
//! The comparison lives in `crates/sph-render/tests/golden.rs` (so xtask
//! keeps no dependencies); this runs it with the flags turned into the
//! environment variables that test reads. `--bless` rewrites the golden images
//! from the CPU renderer; without it a missing image fails. `--require-gpu`
//! (passed by `ci`) makes a missing GPU adapter a failure instead of a skip.

use crate::{cargo, step};

pub(crate) fn run(args: &[String]) -> Result<(), String> {
    let mut bless = false;
    let mut require_gpu = false;
    for arg in args {
        match arg.as_str() {
            "--bless" => bless = true,
            "--require-gpu" => require_gpu = true,
            other => {
                return Err(format!(
                    "golden: unknown argument `{other}` (expected --bless, --require-gpu)"
                ));
            }
        }
    }
    let mut test = cargo();
    // One thread: the CPU test (which blesses) runs before the GPU test reads.
    test.args([
        "test",
        "-p",
        "sph-render",
        "--test",
        "golden",
        "--",
        "--nocapture",
        "--test-threads",
        "1",
    ]);
    if bless {
        test.env("SPH_RENDER_BLESS", "1");
    }
    if require_gpu {
        test.env("SPH_RENDER_REQUIRE_GPU", "1");
    }
    let name = match (bless, require_gpu) {
        (true, _) => "golden images (bless)",
        (false, true) => "golden images (GPU required)",
        (false, false) => "golden images",
    };
    step(name, test)
}
