//! `sph`: runs 2D SPH scenes from TOML files (see the README and `sph --help`).

fn main() -> std::process::ExitCode {
    sph_cli::cli::main()
}
