//! `resolved.toml`: every parameter of a run with its defaults filled in, as
//! the solver got it, in the scene file's own names (a scene file itself:
//! `sph run DIR/resolved.toml` builds the same fluid and walls).
//!
//! `[fluid]` holds every field of the solver's fluid parameters (the preset
//! spelled out), `[run]` and `[output]` every field, `[scene]` (and
//! `[heart]`) the geometry with its defaults, `[boundary]` the walls'
//! contact law; a custom scene's walls each carry their own contact law, and
//! its `[domain]` the corners the solver got.

use sph_solver::{EquationOfState, FluidParameters, TimeStep, variant_name};
use toml::{Table, Value};

use crate::config::{SceneFile, SceneKind};
use crate::run::Scenario;

/// The file's name in a run directory.
pub const FILE: &str = "resolved.toml";

/// An f32 as the shortest decimal that reads back as it (0.02, not
/// 0.019999999552965164).
fn float(v: f32) -> Value {
    Value::Float(v.to_string().parse().unwrap_or(f64::from(v)))
}

fn name<T: serde::Serialize>(value: &T) -> Value {
    Value::String(variant_name(value).unwrap_or_default().to_string())
}

/// `[fluid]` with every field of `p`.
pub fn fluid_table(p: &FluidParameters) -> Table {
    let mut t = Table::new();
    t.insert("dx".into(), float(p.particle_spacing));
    t.insert("support_ratio".into(), float(p.support_ratio));
    t.insert("rest_density".into(), float(p.rest_density));
    t.insert("sound_speed".into(), float(p.sound_speed));
    t.insert("dynamic_viscosity".into(), float(p.dynamic_viscosity));
    t.insert(
        "gravity".into(),
        Value::Array(vec![float(p.gravity.x), float(p.gravity.y)]),
    );
    t.insert(
        "equation_of_state".into(),
        name(&p.equation_of_state.kind()),
    );
    if let EquationOfState::Tait { gamma } = p.equation_of_state {
        t.insert("gamma".into(), float(gamma));
    }
    t.insert(
        "clamp_negative_pressure".into(),
        Value::Boolean(p.clamp_negative_pressure),
    );
    t.insert("pressure_force".into(), name(&p.pressure_force));
    t.insert("pressure_kernel".into(), name(&p.pressure_kernel));
    t.insert("density_kernel".into(), name(&p.density_kernel));
    t.insert("wall_model".into(), name(&p.wall_model));
    t.insert("transport_pressure".into(), float(p.transport_pressure));
    t.insert("artificial_viscosity".into(), float(p.artificial_viscosity));
    t.insert("xsph".into(), float(p.xsph));
    t.insert("integrator".into(), name(&p.integrator));
    t.insert("max_density_ratio".into(), float(p.max_density_ratio));
    t.insert("scheme".into(), name(&p.scheme));
    let mut dfsph = Table::new();
    dfsph.insert("density_tolerance".into(), float(p.dfsph.density_tolerance));
    dfsph.insert(
        "divergence_tolerance".into(),
        float(p.dfsph.divergence_tolerance),
    );
    dfsph.insert(
        "min_iterations".into(),
        Value::Integer(i64::from(p.dfsph.min_iterations)),
    );
    dfsph.insert(
        "max_iterations".into(),
        Value::Integer(i64::from(p.dfsph.max_iterations)),
    );
    t.insert("dfsph".into(), Value::Table(dfsph));
    let mut step = Table::new();
    match p.time_step {
        TimeStep::Fixed(dt) => {
            step.insert("fixed".into(), float(dt));
        }
        TimeStep::Adaptive {
            courant,
            force,
            viscous,
            max,
        } => {
            step.insert("courant".into(), float(courant));
            step.insert("force".into(), float(force));
            step.insert("viscous".into(), float(viscous));
            step.insert("max".into(), float(max));
        }
    }
    t.insert("time_step".into(), Value::Table(step));
    t
}

fn contact_table(contact: [f32; 3], into: &mut Table) {
    into.insert("restitution".into(), float(contact[0]));
    into.insert("friction".into(), float(contact[1]));
    into.insert("no_slip".into(), float(contact[2]));
}

/// The resolved scene of `file` as run by `sim`, as TOML text.
pub fn text(file: &SceneFile, sim: &dyn Scenario) -> anyhow::Result<String> {
    let mut out = Table::new();
    let contacts = sim.wall_contacts();
    let scene = match &file.kind {
        SceneKind::DamBreak(s) => Value::try_from(s)?,
        SceneKind::HydrostaticTank(s) => Value::try_from(s)?,
        SceneKind::DropIntoPool(s) => Value::try_from(s)?,
        SceneKind::Sloshing(s) => Value::try_from(s)?,
        SceneKind::Piston(s) => Value::try_from(s)?,
        SceneKind::Poiseuille(s) => Value::try_from(s)?,
        SceneKind::Couette(s) => Value::try_from(s)?,
        SceneKind::TaylorGreen(s) => Value::try_from(s)?,
        SceneKind::Heart(h) => {
            out.insert("heart".into(), Value::try_from(h)?);
            Value::Table(Table::new())
        }
        SceneKind::Custom(custom) => {
            let mut scene = match file.table.get("scene") {
                Some(Value::Table(t)) => t.clone(),
                _ => Table::new(),
            };
            scene.insert("name".into(), Value::String(custom.name.clone()));
            scene.remove("kind");
            for key in crate::custom::SECTIONS {
                if let Some(value) = file.table.get(key) {
                    out.insert(key.into(), value.clone());
                }
            }
            let (min, max) = sim.domain();
            let domain = out
                .entry("domain")
                .or_insert_with(|| Value::Table(Table::new()));
            if let Value::Table(domain) = domain {
                domain.insert("min".into(), Value::Array(vec![float(min.x), float(min.y)]));
                domain.insert("max".into(), Value::Array(vec![float(max.x), float(max.y)]));
            }
            if let Some(Value::Array(walls)) = out.get_mut("wall") {
                for (wall, contact) in walls.iter_mut().zip(&contacts) {
                    if let Value::Table(wall) = wall {
                        contact_table(*contact, wall);
                    }
                }
            }
            Value::Table(scene)
        }
    };
    let Value::Table(mut scene) = scene else {
        anyhow::bail!("a scene section is a table");
    };
    scene.insert("kind".into(), Value::String(file.kind.name().into()));
    out.insert("scene".into(), Value::Table(scene));
    out.insert(
        "fluid".into(),
        Value::Table(fluid_table(sim.simulation().parameters())),
    );
    let mut boundary = Table::new();
    let b = &file.boundary;
    if matches!(file.kind, SceneKind::Custom(_)) {
        for (key, value) in [
            ("restitution", b.restitution),
            ("friction", b.friction),
            ("no_slip", b.no_slip),
        ] {
            if let Some(v) = value {
                boundary.insert(key.into(), float(v));
            }
        }
    } else if let Some(first) = contacts.first()
        && contacts.iter().all(|c| c == first)
    {
        contact_table(*first, &mut boundary);
    }
    if !boundary.is_empty() {
        out.insert("boundary".into(), Value::Table(boundary));
    }
    // The backend the run got (`auto` resolved).
    let run = crate::config::RunSection {
        backend: sim.backend(),
        ..file.run.clone()
    };
    out.insert("run".into(), Value::try_from(&run)?);
    out.insert("output".into(), Value::try_from(&file.output)?);
    if let Some(gauges) = file.table.get("gauge") {
        out.insert("gauge".into(), gauges.clone());
    }
    Ok(format!(
        "# Every parameter of this run as the solver got it, defaults filled in, written by sph {}.\n{}",
        env!("CARGO_PKG_VERSION"),
        toml::to_string(&out)?
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::load;
    use crate::scenes;

    /// Resolved, then loaded again: the same fluid, walls and particles.
    #[test]
    fn a_resolved_scene_builds_the_same_solver_input() {
        for (name, overrides) in [
            ("dam_break", vec!["fluid.dx=0.1".to_string()]),
            (
                "sloshing",
                vec![
                    "fluid.dx=0.05".into(),
                    "fluid.preset=paper".into(),
                    "fluid.wall_model=dummy".into(),
                ],
            ),
            ("couette", vec!["fluid.time_step.fixed=1e-4".into()]),
        ] {
            let toml = scenes::built_in(name).expect("built in").toml;
            let file = load(toml, name, &overrides).expect("valid");
            let scene = scenes::build(&file).expect("builds");
            let plain = crate::run::Plain::new(scene.clone()).expect("valid");
            let resolved = text(&file, &plain).expect("resolves");
            let again = load(&resolved, "resolved.toml", &[]).unwrap_or_else(|e| panic!("{e}"));
            let rebuilt = scenes::build(&again).expect("builds");
            assert_eq!(scene.fluid, rebuilt.fluid, "{name}:\n{resolved}");
            assert_eq!(scene.walls, rebuilt.walls, "{name}");
            assert_eq!(scene.positions, rebuilt.positions, "{name}");
            assert_eq!(file.run, again.run);
            assert_eq!(file.output, again.output);
        }
        let path = format!(
            "{}/../../scenes/examples/wave_tank.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let file = load(
            &std::fs::read_to_string(&path).expect("example"),
            &path,
            &[],
        )
        .expect("valid");
        let scene = scenes::build(&file).expect("builds");
        let plain = crate::run::Plain::new(scene.clone()).expect("valid");
        let resolved = text(&file, &plain).expect("resolves");
        assert!(resolved.contains("beach.csv"), "{resolved}");
        let again = load(&resolved, "resolved.toml", &[]).unwrap_or_else(|e| panic!("{e}"));
        let rebuilt = scenes::build(&again).expect("builds");
        assert_eq!(scene.fluid, rebuilt.fluid);
        assert_eq!(scene.walls, rebuilt.walls);
        assert_eq!(scene.domain, rebuilt.domain);
        assert_eq!(scene.positions, rebuilt.positions);
    }
}
