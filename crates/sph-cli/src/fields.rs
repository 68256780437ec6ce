//! The scene-file fields of `[fluid]`, `[fluid.time_step]`, `[boundary]`,
//! `[run]` and `[output]` as one table of descriptors: dotted path, unit,
//! default and allowed range. [`check`] range-checks a loaded file from it
//! (config.rs calls it), and `sph fields` and README's field table print it,
//! so the documented ranges are the checked ones.
//!
//! The `[heart]` fields are listed after them, from the heart's own range
//! table (checked by sph-heart). Not covered: `[scene]` (each kind's
//! geometry, checked in config.rs), and a custom scene's `[domain]`, `[[wall]]`, `[[fluid_block]]`,
//! `[[inflow]]`, `[[outflow]]` (checked element by element in custom.rs;
//! docs/custom_scenes.md). The solver checks the fluid again when it is
//! built, with the same ranges; `fluid.sound_speed` must also be at least
//! 3 × the scene's expected speed, which only the built scene knows.

use sph_solver::{
    DensityKernel, DfsphParameters, EquationOfStateKind, FluidParameters, FluidScheme, Integrator,
    Preset, PressureForce, PressureKernel, WallModel, variant_names,
};

use crate::config::{
    Backend, ColorBy, ColormapName, DrawMode, OutputSection, ParticleData, RendererChoice,
    RunSection, SceneFile, input_error,
};

/// What a field's TOML value is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ty {
    /// A number read as f32 (ranges are compared at f32 precision).
    F32,
    /// A number read as f64.
    F64,
    /// A non-negative integer.
    Int,
    /// true or false.
    Bool,
    /// `[x, y]`.
    Pair,
    /// One of some names.
    Name,
}

/// The values a field takes.
#[derive(Clone, Copy, Debug)]
pub enum Allowed {
    /// `lo ≤ v ≤ hi` (`lo < v` when `open_lo`); `hi` may be infinite.
    Range {
        /// Lower bound.
        lo: f64,
        /// Whether `lo` itself is refused.
        open_lo: bool,
        /// Upper bound (inclusive; `f64::INFINITY` for none).
        hi: f64,
    },
    /// One of these names.
    Names(fn() -> &'static [&'static str]),
    /// Anything of its type (`text` says what).
    Any(&'static str),
}

/// One scene-file field.
pub struct Field {
    /// Dotted path, e.g. `fluid.time_step.courant`.
    pub path: &'static str,
    /// SI unit ("" for none).
    pub unit: &'static str,
    /// Its TOML type.
    pub ty: Ty,
    /// What is allowed.
    pub allowed: Allowed,
    /// The default, as text.
    pub default: fn() -> String,
    /// The value in a loaded file (numbers only; `None` when absent).
    pub value: fn(&SceneFile) -> Option<f64>,
}

const fn range(lo: f64, hi: f64) -> Allowed {
    Allowed::Range {
        lo,
        open_lo: false,
        hi,
    }
}

const POSITIVE: Allowed = Allowed::Range {
    lo: 0.0,
    open_lo: true,
    hi: f64::INFINITY,
};

const NON_NEGATIVE: Allowed = range(0.0, f64::INFINITY);

/// A DFSPH tolerance: above 0 and below 10 %.
const TOLERANCE: Allowed = Allowed::Range {
    lo: 0.0,
    open_lo: true,
    hi: 0.099,
};

fn none(_: &SceneFile) -> Option<f64> {
    None
}

/// A `[fluid]` default: the water preset's value as `resolved.toml` spells it.
fn water(key: &str) -> String {
    let table = crate::resolved::fluid_table(&FluidParameters::water(0.02));
    let value = match key.split_once('.') {
        Some((sub, k)) => table.get(sub).and_then(|t| t.get(k)).cloned(),
        None => table.get(key).cloned(),
    };
    value.map_or("-".into(), |v| v.to_string().trim_matches('"').to_string())
}

fn run_default(key: &str) -> String {
    toml::Value::try_from(RunSection::default())
        .ok()
        .and_then(|t| t.get(key).cloned())
        .map_or("-".into(), |v| v.to_string().trim_matches('"').to_string())
}

fn output_default(key: &str) -> String {
    toml::Value::try_from(OutputSection::default())
        .ok()
        .and_then(|t| t.get(key).cloned())
        .map_or("none (the scene's)".into(), |v| {
            v.to_string().trim_matches('"').to_string()
        })
}

macro_rules! f32_field {
    ($path:literal, $unit:literal, $allowed:expr, $default:expr, |$f:ident| $get:expr) => {
        Field {
            path: $path,
            unit: $unit,
            ty: Ty::F32,
            allowed: $allowed,
            default: $default,
            value: |$f| $get.map(f64::from),
        }
    };
}

macro_rules! other {
    ($path:literal, $unit:literal, $ty:expr, $allowed:expr, $default:expr) => {
        Field {
            path: $path,
            unit: $unit,
            ty: $ty,
            allowed: $allowed,
            default: $default,
            value: none,
        }
    };
}

/// Every field of `[fluid]`, `[fluid.time_step]`, `[boundary]`, `[run]` and `[output]`.
pub static FIELDS: &[Field] = &[
    other!(
        "fluid.preset",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<Preset>),
        || "water".into()
    ),
    f32_field!("fluid.dx", "m", POSITIVE, || "the scene's".into(), |f| f
        .fluid
        .dx),
    f32_field!(
        "fluid.support_ratio",
        "",
        range(1.2, 5.0),
        || water("support_ratio"),
        |f| f.fluid.support_ratio
    ),
    f32_field!(
        "fluid.rest_density",
        "kg/m³",
        POSITIVE,
        || water("rest_density"),
        |f| f.fluid.rest_density
    ),
    f32_field!(
        "fluid.sound_speed",
        "m/s",
        POSITIVE,
        || "the scene's (10 × its expected speed)".into(),
        |f| f.fluid.sound_speed
    ),
    f32_field!(
        "fluid.dynamic_viscosity",
        "Pa·s",
        NON_NEGATIVE,
        || water("dynamic_viscosity"),
        |f| f.fluid.dynamic_viscosity
    ),
    other!(
        "fluid.gravity",
        "m/s²",
        Ty::Pair,
        Allowed::Any("[gx, gy], finite"),
        || water("gravity")
    ),
    other!(
        "fluid.equation_of_state",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<EquationOfStateKind>),
        || water("equation_of_state")
    ),
    f32_field!(
        "fluid.gamma",
        "",
        range(1.0, 10.0),
        || water("gamma"),
        |f| f.fluid.gamma
    ),
    other!(
        "fluid.clamp_negative_pressure",
        "",
        Ty::Bool,
        Allowed::Any("true/false"),
        || water("clamp_negative_pressure")
    ),
    other!(
        "fluid.pressure_force",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<PressureForce>),
        || water("pressure_force")
    ),
    other!(
        "fluid.pressure_kernel",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<PressureKernel>),
        || water("pressure_kernel")
    ),
    other!(
        "fluid.density_kernel",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<DensityKernel>),
        || water("density_kernel")
    ),
    other!(
        "fluid.wall_model",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<WallModel>),
        || water("wall_model")
    ),
    f32_field!(
        "fluid.transport_pressure",
        "Pa",
        range(0.0, 1e12),
        || water("transport_pressure"),
        |f| f.fluid.transport_pressure
    ),
    f32_field!(
        "fluid.artificial_viscosity",
        "",
        range(0.0, 1.0),
        || water("artificial_viscosity"),
        |f| f.fluid.artificial_viscosity
    ),
    f32_field!("fluid.xsph", "", range(0.0, 0.5), || water("xsph"), |f| f
        .fluid
        .xsph),
    other!(
        "fluid.integrator",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<Integrator>),
        || water("integrator")
    ),
    f32_field!(
        "fluid.max_density_ratio",
        "",
        range(1.01, 10.0),
        || water("max_density_ratio"),
        |f| f.fluid.max_density_ratio
    ),
    other!(
        "fluid.scheme",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<FluidScheme>),
        || "wcsph".into()
    ),
    f32_field!(
        "fluid.dfsph.density_tolerance",
        "",
        TOLERANCE,
        || DfsphParameters::default().density_tolerance.to_string(),
        |f| f.fluid.dfsph.density_tolerance
    ),
    f32_field!(
        "fluid.dfsph.divergence_tolerance",
        "",
        TOLERANCE,
        || DfsphParameters::default().divergence_tolerance.to_string(),
        |f| f.fluid.dfsph.divergence_tolerance
    ),
    Field {
        path: "fluid.dfsph.min_iterations",
        unit: "",
        ty: Ty::Int,
        allowed: range(0.0, 10000.0),
        default: || DfsphParameters::default().min_iterations.to_string(),
        value: |f| f.fluid.dfsph.min_iterations.map(f64::from),
    },
    Field {
        path: "fluid.dfsph.max_iterations",
        unit: "",
        ty: Ty::Int,
        allowed: range(1.0, 10000.0),
        default: || DfsphParameters::default().max_iterations.to_string(),
        value: |f| f.fluid.dfsph.max_iterations.map(f64::from),
    },
    f32_field!(
        "fluid.time_step.fixed",
        "s",
        POSITIVE,
        || "none (adaptive)".into(),
        |f| f.fluid.time_step.fixed
    ),
    f32_field!(
        "fluid.time_step.courant",
        "",
        range(1e-3, 1.0),
        || water("time_step.courant"),
        |f| f.fluid.time_step.courant
    ),
    f32_field!(
        "fluid.time_step.force",
        "",
        range(1e-3, 1.0),
        || water("time_step.force"),
        |f| f.fluid.time_step.force
    ),
    f32_field!(
        "fluid.time_step.viscous",
        "",
        range(1e-3, 1.0),
        || water("time_step.viscous"),
        |f| f.fluid.time_step.viscous
    ),
    f32_field!(
        "fluid.time_step.max",
        "s",
        POSITIVE,
        || "the scene's".into(),
        |f| f.fluid.time_step.max
    ),
    f32_field!(
        "boundary.restitution",
        "",
        range(0.0, 1.0),
        || "the scene's".into(),
        |f| f.boundary.restitution
    ),
    f32_field!(
        "boundary.friction",
        "",
        range(0.0, 1.0),
        || "the scene's".into(),
        |f| f.boundary.friction
    ),
    f32_field!(
        "boundary.no_slip",
        "",
        range(0.0, 1.0),
        || "the scene's".into(),
        |f| f.boundary.no_slip
    ),
    Field {
        path: "run.end_time",
        unit: "s",
        ty: Ty::F64,
        allowed: POSITIVE,
        default: || run_default("end_time"),
        value: |f| Some(f.run.end_time),
    },
    Field {
        path: "run.threads",
        unit: "",
        ty: Ty::Int,
        allowed: range(0.0, 1024.0),
        default: || run_default("threads"),
        value: |f| Some(f.run.threads as f64),
    },
    Field {
        path: "run.checkpoint_interval",
        unit: "s",
        ty: Ty::F64,
        allowed: range(0.0, 1e9),
        default: || run_default("checkpoint_interval"),
        value: |f| Some(f.run.checkpoint_interval),
    },
    other!(
        "run.backend",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<Backend>),
        || run_default("backend")
    ),
    Field {
        path: "output.fps",
        unit: "1/s",
        ty: Ty::F64,
        allowed: range(0.0, 1000.0),
        default: || output_default("fps"),
        value: |f| Some(f.output.fps),
    },
    Field {
        path: "output.width",
        unit: "px",
        ty: Ty::Int,
        allowed: range(16.0, 8192.0),
        default: || output_default("width"),
        value: |f| Some(f.output.width.into()),
    },
    Field {
        path: "output.height",
        unit: "px",
        ty: Ty::Int,
        allowed: range(16.0, 8192.0),
        default: || output_default("height"),
        value: |f| Some(f.output.height.into()),
    },
    other!(
        "output.mode",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<DrawMode>),
        || output_default("mode")
    ),
    other!(
        "output.color_by",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<ColorBy>),
        || output_default("color_by")
    ),
    other!(
        "output.colormap",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<ColormapName>),
        || output_default("colormap")
    ),
    other!(
        "output.color_range",
        "color_by's",
        Ty::Pair,
        Allowed::Any("[min, max], finite, min < max"),
        || output_default("color_range")
    ),
    other!(
        "output.frames",
        "",
        Ty::Bool,
        Allowed::Any("true/false"),
        || output_default("frames")
    ),
    other!(
        "output.animation",
        "",
        Ty::Bool,
        Allowed::Any("true/false"),
        || output_default("animation")
    ),
    other!(
        "output.particles",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<ParticleData>),
        || output_default("particles")
    ),
    other!(
        "output.vtk_encoding",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<crate::vtk::VtkEncoding>),
        || output_default("vtk_encoding")
    ),
    other!(
        "output.renderer",
        "",
        Ty::Name,
        Allowed::Names(variant_names::<RendererChoice>),
        || output_default("renderer")
    ),
    Field {
        path: "output.diagnostics_rate",
        unit: "1/s",
        ty: Ty::F64,
        allowed: range(0.0, 1e6),
        default: || output_default("diagnostics_rate"),
        value: |f| Some(f.output.diagnostics_rate),
    },
];

/// A bound as text: `1e12` rather than `1000000000000`.
fn number(v: f64) -> String {
    if v.abs() >= 1e6 {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

impl Allowed {
    /// The allowed values as text, for `path`.
    pub fn describe(&self, path: &str) -> String {
        match *self {
            Self::Range { lo, open_lo, hi } => {
                let lo_sign = if open_lo { "<" } else { "≤" };
                let (lo, hi) = (number(lo), number(hi));
                if hi != "inf" {
                    format!("{lo} {lo_sign} {path} ≤ {hi}")
                } else {
                    let sign = if open_lo { ">" } else { "≥" };
                    format!("{path} {sign} {lo}")
                }
            }
            Self::Names(names) => names()
                .iter()
                .map(|n| format!("\"{n}\""))
                .collect::<Vec<_>>()
                .join(" / "),
            Self::Any(text) => text.to_string(),
        }
    }

    /// The allowed values as text without the path (`sph fields`, README).
    pub fn short(&self) -> String {
        match *self {
            Self::Range { lo, open_lo, hi } => {
                let (lo, hi_text) = (number(lo), number(hi));
                let lo = if open_lo {
                    format!("> {lo}")
                } else {
                    format!("≥ {lo}")
                };
                if hi.is_finite() {
                    format!("{lo}, ≤ {hi_text}")
                } else {
                    lo
                }
            }
            _ => self.describe(""),
        }
    }
}

/// The field at `path`.
pub fn field(path: &str) -> Option<&'static Field> {
    FIELDS.iter().find(|f| f.path == path)
}

/// Range-checks every numeric field of [`FIELDS`] that `file` sets.
pub fn check(file: &SceneFile) -> anyhow::Result<()> {
    for field in FIELDS {
        let (Allowed::Range { lo, open_lo, hi }, Some(value)) =
            (field.allowed, (field.value)(file))
        else {
            continue;
        };
        // f32 fields are compared at their own precision (1.01 as read).
        let (lo_c, hi_c) = if field.ty == Ty::F32 {
            (f64::from(lo as f32), f64::from(hi as f32))
        } else {
            (lo, hi)
        };
        let ok = value.is_finite()
            && if open_lo { value > lo_c } else { value >= lo_c }
            && value <= hi_c;
        if !ok {
            let path = field.path;
            return Err(input_error(format!(
                "`{path}` = {value} is out of range: allowed {}",
                field.allowed.describe(path)
            )));
        }
    }
    Ok(())
}

/// The `[heart]` fields (a heart scene's): `beats`, `warmup_beats`, the
/// physiology from the heart's own range table ([`sph_heart::Physiology::ranges`],
/// the ranges it checks) and the blood's viscosity.
fn heart_rows() -> Vec<[String; 4]> {
    let heart = crate::config::HeartScene::default();
    let (beats_lo, beats_hi) = crate::config::HEART_BEATS_RANGE;
    let (warm_lo, warm_hi) = crate::config::HEART_WARMUP_RANGE;
    let mut rows = vec![
        [
            "heart.beats".into(),
            String::new(),
            heart.beats.to_string(),
            format!("≥ {beats_lo}, ≤ {beats_hi} (beats with SPH blood)"),
        ],
        [
            "heart.warmup_beats".into(),
            String::new(),
            heart.warmup_beats.to_string(),
            format!("≥ {warm_lo}, ≤ {warm_hi} (beats of the 0-D model first)"),
        ],
    ];
    rows.extend(
        sph_heart::Physiology::default()
            .ranges()
            .into_iter()
            .map(|b| {
                [
                    format!("heart.{}", b.path),
                    b.unit.to_string(),
                    format!("{}", b.value),
                    format!("≥ {}, ≤ {}", b.lo, b.hi),
                ]
            }),
    );
    let (lo, hi) = crate::config::HEART_VISCOSITY_RANGE;
    rows.push([
        "heart.blood.viscosity".into(),
        "m²/s".into(),
        format!("{}", crate::config::HeartBlood::default().viscosity),
        format!("≥ {lo}, ≤ {hi}"),
    ]);
    rows
}

/// The table as aligned text (`sph fields`): every field of the table, then
/// a heart scene's `[heart]` fields.
pub fn text() -> String {
    let rows: Vec<[String; 4]> = FIELDS
        .iter()
        .map(|f| {
            [
                f.path.to_string(),
                f.unit.to_string(),
                (f.default)(),
                f.allowed.short(),
            ]
        })
        .chain(heart_rows())
        .collect();
    let header = ["field", "unit", "default", "allowed"].map(String::from);
    let mut widths = [0; 3];
    for row in std::iter::once(&header).chain(&rows) {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut out = String::new();
    for row in std::iter::once(&header).chain(&rows) {
        let mut line = String::new();
        for (k, cell) in row.iter().enumerate() {
            line.push_str(cell);
            if k < 3 {
                let pad = widths[k] + 2 - cell.chars().count();
                line.push_str(&" ".repeat(pad));
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// The table as Markdown (README's "Scene fields" table).
pub fn markdown() -> String {
    let mut out = String::from("| field | unit | default | allowed |\n|---|---|---|---|\n");
    for f in FIELDS {
        out.push_str(&format!(
            "| `{}` | {} | {} | {} |\n",
            f.path,
            f.unit,
            (f.default)(),
            f.allowed.short()
        ));
    }
    for [path, unit, default, allowed] in heart_rows() {
        out.push_str(&format!("| `{path}` | {unit} | {default} | {allowed} |\n"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = "[scene]\nkind = \"dam_break\"\n";

    fn load(set: &str) -> anyhow::Result<SceneFile> {
        crate::config::load(BASE, "t.toml", &[set.to_string()])
    }

    fn literal(ty: Ty, v: f64) -> String {
        match ty {
            Ty::Int => format!("{}", v as i64),
            _ => format!("{v:e}"),
        }
    }

    #[test]
    fn every_range_accepts_its_bounds_and_refuses_just_outside_naming_the_field() {
        let mut checked = 0;
        for f in FIELDS {
            let Allowed::Range { lo, open_lo, hi } = f.allowed else {
                continue;
            };
            // Just inside / just outside each finite bound.
            let step = |b: f64| match f.ty {
                Ty::Int => 1.0,
                _ => (b.abs() * 1e-3).max(1e-6),
            };
            let inside_lo = if open_lo { lo + step(lo) } else { lo };
            let outside_lo = if open_lo { lo } else { lo - step(lo) };
            let mut accepted = vec![inside_lo];
            let mut refused = vec![outside_lo];
            if hi.is_finite() {
                accepted.push(hi);
                refused.push(hi + step(hi));
            }
            for v in accepted {
                let set = format!("{}={}", f.path, literal(f.ty, v));
                if let Err(e) = load(&set) {
                    panic!("{set} refused: {e}");
                }
            }
            for v in refused {
                let set = format!("{}={}", f.path, literal(f.ty, v));
                let e = load(&set).err().unwrap_or_else(|| panic!("{set} accepted"));
                let e = format!("{e:#}");
                assert!(e.contains(&format!("`{}`", f.path)), "{set}: {e}");
            }
            checked += 1;
        }
        assert!(checked >= 20, "{checked}");
    }

    #[test]
    fn the_table_has_every_field_of_its_sections() {
        let mut paths: Vec<String> = Vec::new();
        let fluid = crate::resolved::fluid_table(&FluidParameters::water(0.02));
        for (k, v) in &fluid {
            match v {
                toml::Value::Table(t) => paths.extend(t.keys().map(|s| format!("fluid.{k}.{s}"))),
                _ => paths.push(format!("fluid.{k}")),
            }
        }
        paths.push("fluid.preset".into());
        paths.push("fluid.time_step.fixed".into());
        for key in ["restitution", "friction", "no_slip"] {
            paths.push(format!("boundary.{key}"));
        }
        for (section, value) in [
            ("run", toml::Value::try_from(RunSection::default()).unwrap()),
            (
                "output",
                toml::Value::try_from(OutputSection::default()).unwrap(),
            ),
        ] {
            let toml::Value::Table(t) = value else {
                panic!("a table")
            };
            paths.extend(t.keys().map(|k| format!("{section}.{k}")));
        }
        paths.push("output.color_range".into());
        for path in &paths {
            assert!(field(path).is_some(), "{path} is not in FIELDS");
            // Each path is a field the loader knows.
        }
        for f in FIELDS {
            assert!(
                paths.iter().any(|p| p == f.path),
                "{} is not a field",
                f.path
            );
        }
    }

    #[test]
    fn readme_field_table_is_up_to_date() {
        let readme = include_str!("../../../README.md");
        let table = markdown();
        assert!(
            readme.contains(&table),
            "README.md's field table differs from `sph fields --markdown`; paste this between its markers:\n{table}"
        );
    }
}
