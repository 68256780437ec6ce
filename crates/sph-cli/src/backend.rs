//! `run.backend` / `--backend`: the solver a plain scene runs on. `cpu` is
//! [`sph_solver::Solver`]; `gpu` is [`sph_gpu::GpuSolver`] (every failure a
//! clean error: what the scene has that the GPU backend lacks is bad input,
//! exit code 2; no adapter or a failing device, exit code 1); `auto` is the
//! GPU only on a hardware adapter and a scene it supports, otherwise the CPU,
//! with one line on stderr saying why.
//!
//! The heart keeps its CPU solver (the heart model drives its walls): `gpu`
//! refuses it by name and `auto` runs it on the CPU.

use sph_gpu::{GpuContext, GpuError, GpuSolver};
use sph_solver::{Scene, Simulation, Solver};

use crate::config::{Backend, input_error};
use crate::scenes;

/// A solver on its backend.
pub struct Built {
    /// The simulation.
    pub simulation: Box<dyn Simulation>,
    /// The backend it runs on: [`Backend::Cpu`] or [`Backend::Gpu`].
    pub backend: Backend,
    /// The GPU adapter's one-line description (`None` on the CPU).
    pub adapter: Option<String>,
    /// Why `auto` chose the CPU (the line printed on stderr).
    pub fallback: Option<String>,
}

/// The CPU solver of `scene`; its errors are input errors.
fn cpu(scene: Scene) -> anyhow::Result<Solver> {
    Solver::new(scene)
        .map_err(|e| input_error(format!("invalid scene: {}", scenes::solver_message(&e))))
}

/// A [`GpuError`] as the runner reports it: the scene's own faults and what
/// the backend lacks are input errors (exit code 2), the device's are not (1).
pub fn gpu_error(error: GpuError) -> anyhow::Error {
    match error {
        GpuError::Solver(e) => {
            input_error(format!("invalid scene: {}", scenes::solver_message(&e)))
        }
        e @ GpuError::Unsupported { .. } => input_error(e.to_string()),
        e => anyhow::anyhow!("{e}"),
    }
}

/// The line `auto` prints when it runs on the CPU.
fn fallback_line(why: &str) -> String {
    format!("backend auto: {why}; running on the CPU")
}

/// The CPU fallback of `auto` with its solver already built.
fn on_cpu_solver(solver: Solver, line: String) -> Built {
    eprintln!("{line}");
    Built {
        simulation: Box::new(solver),
        backend: Backend::Cpu,
        adapter: None,
        fallback: Some(line),
    }
}

/// `sph check`'s word on the GPU backend for `scene`, without a device:
/// `None` if it can run it, else what it lacks.
///
/// # Errors
/// The scene's own errors.
pub fn gpu_lacks(scene: Scene) -> anyhow::Result<Option<String>> {
    Ok(match sph_gpu::check_supported(&cpu(scene)?) {
        Err(GpuError::Unsupported { what }) => Some(what),
        _ => None,
    })
}

/// Builds `scene` on `requested` (auto resolved). With `auto`, a CPU
/// fallback is printed on stderr (and returned in [`Built::fallback`]).
///
/// # Errors
/// The scene's errors (input errors) and, for `gpu`, every [`GpuError`]
/// ([`gpu_error`]).
pub fn build(scene: Scene, requested: Backend) -> anyhow::Result<Built> {
    let on_cpu = |scene: Scene, fallback: Option<String>| -> anyhow::Result<Built> {
        if let Some(line) = &fallback {
            eprintln!("{line}");
        }
        Ok(Built {
            simulation: Box::new(cpu(scene)?),
            backend: Backend::Cpu,
            adapter: None,
            fallback,
        })
    };
    let on_gpu = |gpu: GpuSolver| Built {
        adapter: Some(gpu.context().description()),
        simulation: Box::new(gpu),
        backend: Backend::Gpu,
        fallback: None,
    };
    match requested {
        Backend::Cpu => on_cpu(scene, None),
        Backend::Gpu => {
            let solver = cpu(scene)?;
            let ctx = GpuContext::new().map_err(gpu_error)?;
            Ok(on_gpu(
                GpuSolver::from_solver(solver, ctx).map_err(gpu_error)?,
            ))
        }
        Backend::Auto => {
            // What the GPU lacks is known without a device.
            let solver = cpu(scene.clone())?;
            if let Err(GpuError::Unsupported { what }) = sph_gpu::check_supported(&solver) {
                return Ok(on_cpu_solver(
                    solver,
                    fallback_line(&format!(
                        "the GPU backend cannot run this scene (it has {what})"
                    )),
                ));
            }
            let ctx = match GpuContext::new() {
                Ok(ctx) => ctx,
                Err(GpuError::NoAdapter { .. }) => {
                    return on_cpu(scene, Some(fallback_line("no GPU adapter found")));
                }
                Err(e) => return on_cpu(scene, Some(fallback_line(&e.to_string()))),
            };
            if ctx.is_software() {
                let why = format!("{} is a software rasteriser", ctx.info.name);
                return on_cpu(scene, Some(fallback_line(&why)));
            }
            // The CPU solver is consumed by the copy: keep the scene for a fallback.
            match GpuSolver::from_solver(solver, ctx) {
                Ok(gpu) => Ok(on_gpu(gpu)),
                Err(GpuError::Unsupported { what }) => on_cpu(
                    scene,
                    Some(fallback_line(&format!(
                        "the GPU backend cannot run this scene (it has {what})"
                    ))),
                ),
                Err(e) => on_cpu(scene, Some(fallback_line(&e.to_string()))),
            }
        }
    }
}

/// The heart on `requested`: the CPU, or an input error for `gpu` (printing
/// `auto`'s line for `auto`).
///
/// # Errors
/// `requested` is [`Backend::Gpu`].
pub fn heart(requested: Backend) -> anyhow::Result<()> {
    const WHY: &str =
        "the heart scene's walls are driven by the heart model, which the GPU backend does not do";
    match requested {
        Backend::Cpu => Ok(()),
        Backend::Gpu => Err(input_error(format!(
            "the GPU backend cannot run the heart: {WHY}; run it with --backend cpu (or auto)"
        ))),
        Backend::Auto => {
            eprintln!("{}", fallback_line(WHY));
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpu_errors_are_input_errors_only_for_the_scene() {
        let is_input = |e: &anyhow::Error| e.chain().any(|c| c.is::<crate::config::InputError>());
        let unsupported = gpu_error(GpuError::Unsupported {
            what: "fluid.scheme = \"dfsph\"".into(),
        });
        assert!(is_input(&unsupported));
        assert!(unsupported.to_string().contains("--backend cpu"));
        let device = gpu_error(GpuError::Device("lost".into()));
        assert!(!is_input(&device));
        assert!(device.to_string().contains("lost"));
        let none = gpu_error(GpuError::NoAdapter {
            backends: "VULKAN".into(),
        });
        assert!(!is_input(&none));
        assert!(none.to_string().contains("mesa-vulkan-drivers"));
        assert!(heart(Backend::Cpu).is_ok());
        assert!(heart(Backend::Auto).is_ok());
        let e = heart(Backend::Gpu).expect_err("refused");
        assert!(is_input(&e) && e.to_string().contains("heart model"), "{e}");
    }
}
