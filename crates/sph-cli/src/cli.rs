//! The command line: clap definitions and the `run`, `resume`, `scenes` and
//! `check` commands.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

use crate::config::{self, InputError, SceneFile, input_error};
use crate::run::{Options, Outcome, Scenario};
use crate::{checkpoint, heart, output, run, scenes};

/// Runs 2D SPH liquid scenes (Müller et al. 2003, corrected) and writes
/// pictures, animations and ParaView data.
#[derive(Parser, Debug)]
#[command(name = "sph", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scene (a TOML file or a built-in name; default: dam_break).
    Run(RunArgs),
    /// Continue an interrupted or finished run from its checkpoint.
    Resume {
        /// The run's output directory.
        dir: PathBuf,
        /// A new end time (s), to extend a finished run.
        #[arg(long)]
        end_time: Option<f64>,
        /// A new number of beats (heart), to extend a finished run.
        #[arg(long)]
        beats: Option<usize>,
        /// No progress display.
        #[arg(long, short)]
        quiet: bool,
        /// Worker threads (results do not depend on it).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Show a scene live in a window: [space] pause, [s] step, [r] reset, [c] colour field, [m] surface, drag to push.
    View {
        /// A TOML file or a built-in scene name (default: dam_break).
        scene: Option<String>,
        /// Override a field by its dotted path, e.g. `fluid.dx=0.01`.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Where the SPH step runs; same as `--set run.backend=…`.
        #[arg(long, value_parser = names::<config::Backend>())]
        backend: Option<String>,
    },
    /// List the built-in scenes and examples, or print one as a commented template.
    Scenes {
        /// Print this scene's file (a built-in or an example name), e.g.
        /// `sph scenes --show dam_break > my.toml && sph run my.toml`.
        #[arg(long, value_name = "NAME")]
        show: Option<String>,
    },
    /// Print every scene-file field: unit, default, allowed range ([fluid], [boundary], [run], [output], [[gauge]], each kind's [scene], [heart], a custom scene's elements).
    Fields {
        /// As the Markdown tables of README.md.
        #[arg(long)]
        markdown: bool,
        /// Only this scene kind's fields ([scene]; the heart's [heart]; a custom scene's elements).
        #[arg(long, value_name = "KIND", value_parser = names::<config::Kind>())]
        kind: Option<String>,
    },
    /// Check a scene file (and overrides) without running it.
    Check {
        /// A TOML file or a built-in scene name.
        scene: String,
        /// Override a field by its dotted path, e.g. `fluid.dx=0.01`.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
}

#[derive(clap::Args, Debug, Default)]
struct RunArgs {
    /// A TOML scene file or a built-in scene name (`sph scenes`).
    scene: Option<String>,
    /// Output directory (default: out/<scene name>).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Override a field by its dotted path, e.g. `--set fluid.dx=0.01 --set scene.column_width=0.5`.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Simulated end time (s); same as `--set run.end_time=S`.
    #[arg(long, value_name = "S")]
    end_time: Option<f64>,
    /// Frames per simulated second; same as `--set output.fps=N`.
    #[arg(long, value_name = "N")]
    fps: Option<f64>,
    /// Frame renderer; same as `--set output.renderer=…`.
    #[arg(long, value_parser = names::<config::RendererChoice>())]
    renderer: Option<String>,
    /// Per-frame particle data; same as `--set output.particles=…`.
    #[arg(long, value_parser = names::<config::ParticleData>())]
    particles: Option<String>,
    /// Where the SPH step runs (auto: a hardware GPU when the scene allows
    /// it, else the CPU); same as `--set run.backend=…`.
    #[arg(long, value_parser = names::<config::Backend>())]
    backend: Option<String>,
    /// Worker threads (0 = one per core; results do not depend on it).
    #[arg(long)]
    threads: Option<usize>,
    /// Overwrite an output directory that holds a different run.
    #[arg(long)]
    force: bool,
    /// No progress display.
    #[arg(long, short)]
    quiet: bool,
}

/// The names of a scene-file enum as clap's possible values (the serde
/// names, so `--renderer` takes what `output.renderer` takes).
fn names<T: serde::de::DeserializeOwned>() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(sph_solver::variant_names::<T>().iter().copied())
}

/// `print!` to standard output, ending the command quietly (exit 0) when the
/// reader has gone (`sph fields | head`), where `print!` would panic.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if write!(std::io::stdout(), $($arg)*).is_err() {
            return Ok(ExitCode::SUCCESS);
        }
    }};
}

/// [`out!`] with a newline.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout(), $($arg)*).is_err() {
            return Ok(ExitCode::SUCCESS);
        }
    }};
}

/// Parses the command line, runs the command and returns the exit code.
pub fn main() -> ExitCode {
    let matches = Cli::command().after_help(after_help()).get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    match dispatch(cli.command) {
        Ok(code) => code,
        Err(error) => {
            // Each cause once: some errors already include their source's text.
            let mut message = String::new();
            for cause in error.chain() {
                let text = cause.to_string();
                if !message.contains(&text) {
                    if !message.is_empty() {
                        message.push_str(": ");
                    }
                    message.push_str(&text);
                }
            }
            eprintln!("error: {message}");
            if error.chain().any(|e| e.is::<InputError>()) {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

fn dispatch(command: Option<Command>) -> anyhow::Result<ExitCode> {
    match command.unwrap_or(Command::Run(RunArgs::default())) {
        Command::Run(args) => run_command(args),
        Command::Resume {
            dir,
            end_time,
            beats,
            quiet,
            threads,
        } => resume_command(&dir, end_time, beats, quiet, threads),
        Command::View {
            scene,
            mut set,
            backend,
        } => {
            let scene = scene.unwrap_or_else(|| "dam_break".into());
            let (text, source) = read_scene(&scene)?;
            if let Some(b) = backend {
                set.push(format!("run.backend=\"{b}\""));
            }
            let file = config::load(&text, &source, &set)?;
            scenes::check_memory(&file)?;
            set_threads(file.run.threads)?;
            let for_build = file.clone();
            // `run.backend` (or `--backend`) picks where the view simulates;
            // the view decides `auto` itself (the GPU on the window's device).
            let backend = match file.run.backend {
                config::Backend::Cpu => crate::view::Backend::Cpu,
                config::Backend::Gpu => crate::view::Backend::Gpu,
                config::Backend::Auto => crate::view::Backend::Auto,
            };
            crate::view::view(file, backend, move || scenario(&for_build))?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Scenes { show: Some(name) } => {
            let text = template(&name).ok_or_else(|| {
                input_error(format!(
                    "no scene `{name}`; the names are: {}",
                    template_names().join(", ")
                ))
            })?;
            out!("{text}");
            Ok(ExitCode::SUCCESS)
        }
        Command::Scenes { show: None } => {
            outln!("Built-in scenes (`sph run NAME`; the files are in scenes/):");
            for b in scenes::BUILT_IN {
                outln!("  {:<18} {}", b.name, b.summary);
            }
            outln!(
                "Your own: a scene file with `kind = \"custom\"` (docs/custom_scenes.md; examples in scenes/examples/):"
            );
            for e in EXAMPLES {
                outln!("  {:<18} {}", e.name, e.summary);
            }
            outln!(
                "`sph scenes --show NAME > my.toml` prints any of them as a commented template (the examples' data files too: {})",
                EXAMPLE_DATA
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Fields { markdown, kind } => {
            let kind = match kind {
                None => None,
                Some(name) => Some(
                    <config::Kind as serde::Deserialize>::deserialize(toml::Value::String(
                        name.clone(),
                    ))
                    .map_err(|_| {
                        input_error(format!(
                            "no scene kind `{name}`; the kinds are: {}",
                            config::kinds().join(", ")
                        ))
                    })?,
                ),
            };
            if markdown {
                out!("{}", crate::fields::markdown(kind));
            } else {
                out!("{}", crate::fields::text(kind));
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Check { scene, set } => {
            let (text, source) = read_scene(&scene)?;
            let file = config::load(&text, &source, &set)?;
            scenes::check_memory(&file)?;
            // The check builds on the CPU only (no device): it names the
            // backend asked for, and refuses the heart on the GPU as a run would.
            if matches!(file.kind, config::SceneKind::Heart(_))
                && file.run.backend == config::Backend::Gpu
            {
                crate::backend::heart(file.run.backend)?;
            }
            let mut sim = scenario_on(&file, config::Backend::Cpu)?;
            let particles = sim.simulation().particles().len();
            let fluid = *sim.simulation().parameters();
            // The heart runs for its beats (`run.end_time` only caps its SPH time).
            let until = match &file.kind {
                config::SceneKind::Heart(h) => format!(
                    "for {} beat{} with SPH blood after {} beats of the 0-D model (at most {} s of SPH time, `run.end_time`)",
                    h.beats,
                    if h.beats == 1 { "" } else { "s" },
                    h.warmup_beats,
                    file.run.end_time
                ),
                _ => format!("to t = {} s", file.run.end_time),
            };
            outln!(
                "{source}: ok — {} with {particles} particles (dx = {} m, h/dx = {}, c0 = {} m/s), {until}",
                file.kind.title(),
                fluid.particle_spacing,
                fluid.support_ratio,
                fluid.sound_speed,
            );
            let scheme = sph_solver::variant_name(&fluid.scheme).unwrap_or_default();
            if fluid.scheme == sph_solver::FluidScheme::Dfsph {
                let d = fluid.dfsph;
                outln!(
                    "  scheme: {scheme} (density tolerance {}, divergence tolerance {} a step, {}–{} iterations)",
                    d.density_tolerance,
                    d.divergence_tolerance,
                    d.min_iterations,
                    d.max_iterations
                );
            } else {
                outln!("  scheme: {scheme}");
            }
            let lacks = match (&file.kind, file.run.backend) {
                (config::SceneKind::Heart(_), _) | (_, config::Backend::Cpu) => None,
                _ => crate::backend::gpu_lacks(scenes::build(&file)?)?,
            };
            if let (Some(what), config::Backend::Gpu) = (&lacks, file.run.backend) {
                return Err(config::input_error(format!(
                    "{source}: the GPU backend cannot run this scene: it has {what}; run it with --backend cpu"
                )));
            }
            outln!("  backend: {}", backend_line(&file, lacks.as_deref()));
            let (walls, cells) = scenes::estimated_walls_and_cells(&file);
            if walls > 0.0 {
                outln!(
                    "  memory: about {:.0} MiB (fluid, plus about {walls:.0} wall particles and a grid of {cells:.0} cells)",
                    scenes::estimated_bytes(&file) / 1048576.0
                );
            }
            for line in crate::probe::report(&file, sim.as_mut()) {
                outln!("{line}");
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `sph check`'s backend line: the one asked for, and what deciding it
/// takes (without a device: the check builds nothing on the GPU).
fn backend_line(file: &SceneFile, gpu_lacks: Option<&str>) -> String {
    let heart = matches!(file.kind, config::SceneKind::Heart(_));
    if let (Some(what), config::Backend::Auto) = (gpu_lacks, file.run.backend) {
        return format!("auto: the CPU (the GPU backend cannot run this scene: it has {what})");
    }
    match file.run.backend {
        config::Backend::Cpu => "cpu".into(),
        config::Backend::Auto if heart => {
            "auto: the CPU (the heart model drives the heart's walls; the GPU backend does not)"
                .into()
        }
        config::Backend::Auto => "auto: the GPU if `sph run` finds a hardware adapter and the GPU backend supports the scene, else the CPU (the estimates below are the CPU's)".into(),
        config::Backend::Gpu => "gpu: the GPU backend supports the scene (`sph run` needs an adapter; the estimates below are the CPU's)".into(),
    }
}

/// The backend a run directory's run used: `run.backend` of its
/// `resolved.toml` (`cpu` or `gpu`), else `fallback` (a directory without one).
fn recorded_backend(dir: &Path, fallback: config::Backend) -> config::Backend {
    fs::read_to_string(dir.join(crate::resolved::FILE))
        .ok()
        .and_then(|text| text.parse::<toml::Table>().ok())
        .and_then(|t| t.get("run")?.get("backend")?.clone().try_into().ok())
        .filter(|b| *b != config::Backend::Auto)
        .unwrap_or(fallback)
}

/// The text of a scene argument: a built-in name or a file path.
fn read_scene(scene: &str) -> anyhow::Result<(String, String)> {
    let path = Path::new(scene);
    if !path.is_file()
        && let Some(b) = scenes::built_in(scene)
    {
        return Ok((b.toml.to_string(), format!("{scene} (built-in)")));
    }
    let text = fs::read_to_string(path).map_err(|e| {
        input_error(format!(
            "cannot read scene file {scene}: {e} (built-in scenes: {})",
            scenes::BUILT_IN
                .iter()
                .map(|b| b.name)
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })?;
    Ok((text, scene.to_string()))
}

/// The scene of `file` on `run.backend` (`auto` resolved, saying why on
/// stderr when it falls back to the CPU).
fn scenario(file: &SceneFile) -> anyhow::Result<Box<dyn Scenario>> {
    scenario_on(file, file.run.backend)
}

fn scenario_on(file: &SceneFile, backend: config::Backend) -> anyhow::Result<Box<dyn Scenario>> {
    Ok(match &file.kind {
        config::SceneKind::Heart(heart) => {
            crate::backend::heart(backend)?;
            Box::new(heart::Heart::new(heart, file)?)
        }
        _ => Box::new(run::Plain::on(scenes::build(file)?, backend)?),
    })
}

/// The scene of `file` in the state of `checkpoint`. The heart is rebuilt
/// around its saved state (no warm-up, fill or relaxation); a plain scene
/// is built and restored.
fn resumed_scenario(
    file: &SceneFile,
    checkpoint: &checkpoint::Checkpoint,
) -> anyhow::Result<Box<dyn Scenario>> {
    Ok(match &file.kind {
        config::SceneKind::Heart(heart) => Box::new(heart::Heart::resume(heart, file, checkpoint)?),
        _ => {
            let mut sim = scenario(file)?;
            sim.restore(checkpoint)?;
            sim
        }
    })
}

fn set_threads(threads: usize) -> anyhow::Result<()> {
    if threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()
            .map_err(|e| anyhow::anyhow!("cannot start {threads} threads: {e}"))?;
    }
    Ok(())
}

/// Runs `f` on a thread of rayon's global pool and waits for it.
///
/// A run calls the solver's parallel passes a few dozen times a step; called
/// from a thread outside the pool, each call hands its work to the pool and
/// puts the caller to sleep until it is done (a futex wait and wake per
/// call, and a third thread competing for the cores). From a thread of the
/// pool, the calls split their work with the other workers directly. The
/// results are the same bits either way (the passes do not depend on the
/// thread that runs them).
fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| f())
}

fn run_command(args: RunArgs) -> anyhow::Result<ExitCode> {
    let scene = args.scene.as_deref().unwrap_or("dam_break");
    let (text, source) = read_scene(scene)?;
    let mut overrides = args.set.clone();
    if let Some(t) = args.end_time {
        overrides.push(format!("run.end_time={t}"));
    }
    if let Some(fps) = args.fps {
        overrides.push(format!("output.fps={fps}"));
    }
    if let Some(r) = &args.renderer {
        overrides.push(format!("output.renderer=\"{r}\""));
    }
    if let Some(p) = &args.particles {
        overrides.push(format!("output.particles=\"{p}\""));
    }
    if let Some(n) = args.threads {
        overrides.push(format!("run.threads={n}"));
    }
    if let Some(b) = &args.backend {
        overrides.push(format!("run.backend=\"{b}\""));
    }
    let file = config::load(&text, &source, &overrides)?;
    scenes::check_memory(&file)?;
    set_threads(file.run.threads)?;
    on_pool(move || run_scene(args, file))
}

/// Builds and drives the scene of `file` (after its thread count is set).
fn run_scene(args: RunArgs, file: SceneFile) -> anyhow::Result<ExitCode> {
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(file.kind.title()));
    let effective = effective_text(&file)?;
    let mut sim = scenario(&file)?;
    run::prepare_directory(&out, &effective, args.force)?;
    let options = Options {
        out: out.clone(),
        quiet: args.quiet,
    };
    finish(
        run::drive(sim.as_mut(), &file, &effective, &options, None)?,
        &out,
    )
}

/// The effective scene as TOML (file + overrides), with a header line.
fn effective_text(file: &SceneFile) -> anyhow::Result<String> {
    Ok(format!(
        "# The effective scene of this run (file + --set overrides), written by sph {}.\n{}",
        env!("CARGO_PKG_VERSION"),
        toml::to_string(&file.table)?
    ))
}

fn resume_command(
    dir: &Path,
    end_time: Option<f64>,
    beats: Option<usize>,
    quiet: bool,
    threads: Option<usize>,
) -> anyhow::Result<ExitCode> {
    let scene_path = dir.join(run::SCENE_FILE);
    let text = fs::read_to_string(&scene_path).map_err(|e| {
        input_error(format!(
            "{} is not a run directory: cannot read {}: {e}",
            dir.display(),
            scene_path.display()
        ))
    })?;
    let checkpoint_path = dir.join(run::CHECKPOINT_FILE);
    let bytes = fs::read(&checkpoint_path).map_err(|e| {
        input_error(format!(
            "cannot read checkpoint {}: {e}",
            checkpoint_path.display()
        ))
    })?;
    let checkpoint = checkpoint::decode(&bytes, &checkpoint_path.display().to_string())?;
    if checkpoint.scene_checksum != checkpoint::scene_checksum(&text) {
        return Err(input_error(format!(
            "{} belongs to another scene than {} (the scene file was edited after the run started)",
            checkpoint_path.display(),
            scene_path.display()
        )));
    }
    let mut overrides = Vec::new();
    if let Some(t) = end_time {
        overrides.push(format!("run.end_time={t}"));
    }
    if let Some(n) = beats {
        overrides.push(format!("heart.beats={n}"));
    }
    if let Some(n) = threads {
        overrides.push(format!("run.threads={n}"));
    }
    let mut file = config::load(&text, &scene_path.display().to_string(), &overrides)?;
    // The backend the run used, not `auto` again: a GPU checkpoint goes on on the GPU.
    file.run.backend = recorded_backend(dir, file.run.backend);
    if beats.is_some() && !matches!(file.kind, config::SceneKind::Heart(_)) {
        return Err(input_error("--beats is for the heart scene"));
    }
    set_threads(file.run.threads)?;
    on_pool(move || resume_scene(dir, text, file, checkpoint, overrides, quiet))
}

/// Resumes and drives the run in `dir` (after its thread count is set).
fn resume_scene(
    dir: &Path,
    text: String,
    file: SceneFile,
    checkpoint: checkpoint::Checkpoint,
    overrides: Vec<String>,
    quiet: bool,
) -> anyhow::Result<ExitCode> {
    let mut sim = resumed_scenario(&file, &checkpoint)?;
    // An extended end time changes the effective scene: keep the run
    // directory's scene.toml and checkpoint in step.
    let effective = if overrides.is_empty() {
        text
    } else {
        let extended = effective_text(&file)?;
        output::atomic_write(&dir.join(run::SCENE_FILE), extended.as_bytes())?;
        extended
    };
    let options = Options {
        out: dir.to_path_buf(),
        quiet,
    };
    finish(
        run::drive(
            sim.as_mut(),
            &file,
            &effective,
            &options,
            Some(checkpoint.progress),
        )?,
        dir,
    )
}

fn finish(outcome: Outcome, out: &Path) -> anyhow::Result<ExitCode> {
    match outcome {
        Outcome::Completed(line) => {
            outln!("Wrote {}:", out.display());
            for &(name, what) in OUTPUTS {
                let probe = name.replace('*', "speed");
                if out.join(probe).exists() {
                    outln!("  {:<27} {what}", name);
                }
            }
            outln!("{line}");
            Ok(ExitCode::SUCCESS)
        }
        Outcome::Interrupted(line) => {
            eprintln!("{line}");
            Ok(ExitCode::from(130))
        }
    }
}

/// The files a run directory can hold, and what each is (listed after a run
/// and in `sph --help`).
const OUTPUTS: &[(&str, &str)] = &[
    ("frames/", "PNG frames"),
    ("animation.gif", "animation"),
    ("animation.mp4", "animation (ffmpeg)"),
    ("particles.pvd", "ParaView collection of particles/*.vtp"),
    ("particles/", "particle data per frame"),
    ("frames.csv", "frame index"),
    ("diagnostics.csv", "energies, dt, density error, counts"),
    ("diagnostics.png", "diagnostics plot"),
    ("timeseries.csv", "heart time series"),
    ("beats.csv", "per-beat figures"),
    ("activation.csv", "activation map along the wall"),
    ("pv_loop.png", "pressure-volume loop"),
    ("wiggers.png", "Wiggers diagram"),
    ("activation.png", "activation map"),
    ("snapshot_speed.png", "flow at peak ejection: speed"),
    ("snapshot_vorticity.png", "flow at peak ejection: vorticity"),
    (
        "snapshot_pressure.png",
        "flow at peak ejection: pressure (mmHg)",
    ),
    (
        "snapshot_filling_*.png",
        "the same at peak filling (largest mitral inflow)",
    ),
    (
        "snapshot_end_diastole_*.png",
        "the same at end-diastole (mitral closure)",
    ),
    ("resolved.toml", "every parameter as the solver got it"),
    ("summary.json", "summary"),
    ("checkpoint.bin", "checkpoint (`sph resume`)"),
];

/// An example scene of scenes/examples/, embedded for `sph scenes --show`.
struct Example {
    name: &'static str,
    summary: &'static str,
    toml: &'static str,
}

const EXAMPLES: &[Example] = &[
    Example {
        name: "colliding_columns",
        summary: "two water columns thrown at each other",
        toml: include_str!("../../../scenes/examples/colliding_columns.toml"),
    },
    Example {
        name: "cylinder_flow",
        summary: "flow past a cylinder, inflow to outflow",
        toml: include_str!("../../../scenes/examples/cylinder_flow.toml"),
    },
    Example {
        name: "sloshing_svg",
        summary: "sloshing in an SVG-drawn tank (needs tank.svg beside it)",
        toml: include_str!("../../../scenes/examples/sloshing_svg.toml"),
    },
    Example {
        name: "wave_tank",
        summary: "a paddle makes waves that run up a beach (needs beach.csv beside it)",
        toml: include_str!("../../../scenes/examples/wave_tank.toml"),
    },
];

/// The data files the examples read, by file name.
const EXAMPLE_DATA: &[(&str, &str)] = &[
    (
        "beach.csv",
        include_str!("../../../scenes/examples/beach.csv"),
    ),
    (
        "tank.svg",
        include_str!("../../../scenes/examples/tank.svg"),
    ),
];

/// The text `sph scenes --show NAME` prints.
fn template(name: &str) -> Option<&'static str> {
    scenes::built_in(name)
        .map(|b| b.toml)
        .or_else(|| EXAMPLES.iter().find(|e| e.name == name).map(|e| e.toml))
        .or_else(|| {
            EXAMPLE_DATA
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, t)| *t)
        })
}

/// Every name `sph scenes --show` takes.
fn template_names() -> Vec<&'static str> {
    scenes::BUILT_IN
        .iter()
        .map(|b| b.name)
        .chain(EXAMPLES.iter().map(|e| e.name))
        .chain(EXAMPLE_DATA.iter().map(|(n, _)| *n))
        .collect()
}

/// `sph --help`'s closing text: scene kinds, where the format is documented,
/// the outputs and the exit codes.
fn after_help() -> String {
    let mut text = String::from("Scene kinds (`[scene] kind`): ");
    text.push_str(&config::kinds().join(", "));
    text.push_str(
        ".\n  Each built-in kind is a commented file in scenes/ (`sph scenes --show NAME`); `custom` builds a scene element by element.\n",
    );
    text.push_str(
        "Scene format: README.md, section \"Scene format\" (and \"Your own scene\"); docs/custom_scenes.md for `kind = \"custom\"`; `sph fields` lists every field (each kind's [scene], a custom scene's elements too) with unit, default and range.\n",
    );
    text.push_str("\nA run writes into its directory (default out/<scene>/):\n");
    text.push_str(&format!(
        "  {:<27} the effective scene (file + --set), for `sph resume`\n",
        run::SCENE_FILE
    ));
    for (name, what) in OUTPUTS {
        text.push_str(&format!("  {name:<27} {what}\n"));
    }
    text.push_str(
        "\nExit codes: 0 done; 1 the simulation or an output failed (e.g. a blow-up, naming the step); 2 bad input (command line, scene file, parameter, file, output directory or checkpoint: the message names it); 130 interrupted by Ctrl-C (a checkpoint was written: `sph resume DIR`).",
    );
    text
}
