//! Every scene-file field, listed from the tables its checks use: `sph
//! fields` and README's field table print [`sections`], so the documented
//! ranges are the checked ones.
//!
//! - `[fluid]`, `[fluid.time_step]`, `[fluid.dfsph]`, `[boundary]`, `[run]`
//!   and `[output]`: [`FIELDS`], one table of descriptors (dotted path,
//!   unit, default, allowed range); [`check`] range-checks a loaded file
//!   from it (config.rs calls it). The solver checks the fluid again when it
//!   is built, with the same ranges; `fluid.sound_speed` must also be at
//!   least 3 × the scene's expected speed, which only the built scene knows.
//! - `[[gauge]]` (any kind): `gauges::listing`, from the constants
//!   its reader checks with.
//! - `[scene]` of each built-in kind: the kind's `fields()` table
//!   ([`crate::config::SceneField`]), which the loader checks, listed for the
//!   default scene (its values are the defaults), with the kind's rule
//!   across its fields.
//! - `[heart]`: the heart's own range table (checked by sph-heart) and the
//!   ranges of config.rs.
//! - A custom scene's `[scene]`, `[domain]`, `[[wall]]` (and its `motion`),
//!   `[[fluid_block]]`, `[[inflow]]`, `[[outflow]]`:
//!   `custom::listing`, from the constants its element-by-element
//!   checks use (docs/custom_scenes.md).

use sph_solver::{
    DensityKernel, DfsphParameters, EquationOfStateKind, FluidParameters, FluidScheme, Integrator,
    Preset, PressureForce, PressureKernel, WallModel, variant_names,
};

use crate::config::{
    Backend, ColorBy, ColormapName, DrawMode, Kind, OutputSection, ParticleData, RendererChoice,
    RunSection, SceneFile, SceneValue, input_error,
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
    /// A string (a name of one's own, a file).
    Text,
    /// A list (`[[x, y], …]`, `["x"]`).
    List,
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

/// `lo ≤ v ≤ hi`.
pub(crate) const fn range(lo: f64, hi: f64) -> Allowed {
    Allowed::Range {
        lo,
        open_lo: false,
        hi,
    }
}

/// `v > 0`.
pub(crate) const POSITIVE: Allowed = Allowed::Range {
    lo: 0.0,
    open_lo: true,
    hi: f64::INFINITY,
};

/// `v ≥ 0`.
pub(crate) const NON_NEGATIVE: Allowed = range(0.0, f64::INFINITY);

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

    /// Whether a number `value` (a `ty`) is allowed: finite and in the
    /// range (f32 fields compared at f32 precision: 1.01 as read). Names
    /// and free values admit every number (serde checked them).
    pub fn admits(&self, ty: Ty, value: f64) -> bool {
        let Self::Range { lo, open_lo, hi } = *self else {
            return true;
        };
        let (lo, hi) = if ty == Ty::F32 {
            (f64::from(lo as f32), f64::from(hi as f32))
        } else {
            (lo, hi)
        };
        value.is_finite() && if open_lo { value > lo } else { value >= lo } && value <= hi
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
        if let Some(value) = (field.value)(file) {
            check_number(field.path, field.ty, field.allowed, field.unit, value)?;
        }
    }
    Ok(())
}

/// An error unless `allowed` admits `value` (a `ty`), naming `path`, the
/// value and what is allowed (in `unit`).
pub fn check_number(
    path: &str,
    ty: Ty,
    allowed: Allowed,
    unit: &str,
    value: f64,
) -> anyhow::Result<()> {
    if allowed.admits(ty, value) {
        return Ok(());
    }
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    Err(input_error(format!(
        "`{path}` = {} is out of range: allowed {}{unit}",
        shown(ty, value),
        allowed.describe(path)
    )))
}

/// One row of `sph fields`: a field, the kind, shape or law it belongs to,
/// its unit, default and what is allowed.
#[derive(Clone, Debug)]
pub struct Row {
    /// Dotted path; `[]` for each table of an array (`wall[].radius`).
    pub path: String,
    /// What it belongs to ("" for none): a scene kind (`dam_break`), a
    /// wall's shape (`circle`), a motion's law (`rotate`).
    pub of: String,
    /// SI unit ("" for none).
    pub unit: String,
    /// Its TOML type.
    pub ty: Ty,
    /// The default, as text.
    pub default: String,
    /// What is allowed (checked where it is a range).
    pub allowed: Allowed,
    /// What else is allowed or needed, after [`Self::allowed`] ("" for nothing).
    pub note: String,
}

impl Row {
    /// A row of `path`.
    pub fn new(
        path: impl Into<String>,
        unit: &str,
        ty: Ty,
        default: impl Into<String>,
        allowed: Allowed,
    ) -> Self {
        Self {
            path: path.into(),
            of: String::new(),
            unit: unit.into(),
            ty,
            default: default.into(),
            allowed,
            note: String::new(),
        }
    }

    /// A row whose allowed values are only said (`note`), not a range or names.
    pub fn said(
        path: impl Into<String>,
        unit: &str,
        ty: Ty,
        default: impl Into<String>,
        note: impl Into<String>,
    ) -> Self {
        Self::new(path, unit, ty, default, Allowed::Any("")).note(note)
    }

    /// The row, belonging to `of`.
    pub fn of(mut self, of: impl Into<String>) -> Self {
        self.of = of.into();
        self
    }

    /// The row with `note` after what is allowed.
    pub fn note(mut self, note: impl Into<String>) -> Self {
        self.note = note.into();
        self
    }

    /// The allowed values as the table shows them.
    pub fn allowed_text(&self) -> String {
        let short = self.allowed.short();
        match (short.is_empty(), self.note.is_empty()) {
            (_, true) => short,
            (true, false) => self.note.clone(),
            (false, false) => format!("{short}; {}", self.note),
        }
    }

    fn cells(&self, code: bool) -> [String; 4] {
        let path = if code {
            format!("`{}`", self.path)
        } else {
            self.path.clone()
        };
        let name = if self.of.is_empty() {
            path
        } else {
            format!("{path} ({})", self.of)
        };
        [
            name,
            self.unit.clone(),
            self.default.clone(),
            self.allowed_text(),
        ]
    }
}

/// A group of rows under a heading.
#[derive(Clone, Debug)]
pub struct Section {
    /// The scene kind whose fields these are (`None`: every kind's).
    pub kind: Option<Kind>,
    /// The heading (Markdown: code in backticks).
    pub title: String,
    /// The fields.
    pub rows: Vec<Row>,
}

/// The `[heart]` fields (a heart scene's): `beats`, `warmup_beats`, the
/// physiology from the heart's own range table ([`sph_heart::Physiology::ranges`],
/// the ranges it checks) and the blood's viscosity.
fn heart_rows() -> Vec<Row> {
    let heart = crate::config::HeartScene::default();
    let (beats_lo, beats_hi) = crate::config::HEART_BEATS_RANGE;
    let (warm_lo, warm_hi) = crate::config::HEART_WARMUP_RANGE;
    let mut rows = vec![
        Row::new(
            "heart.beats",
            "",
            Ty::Int,
            heart.beats.to_string(),
            range(beats_lo, beats_hi),
        )
        .note("beats with SPH blood"),
        Row::new(
            "heart.warmup_beats",
            "",
            Ty::Int,
            heart.warmup_beats.to_string(),
            range(warm_lo, warm_hi),
        )
        .note("beats of the 0-D model first"),
    ];
    rows.extend(
        sph_heart::Physiology::default()
            .ranges()
            .into_iter()
            .map(|b| {
                Row::new(
                    format!("heart.{}", b.path),
                    b.unit,
                    Ty::F64,
                    format!("{}", b.value),
                    range(b.lo, b.hi),
                )
            }),
    );
    let (lo, hi) = crate::config::HEART_VISCOSITY_RANGE;
    rows.push(Row::new(
        "heart.blood.viscosity",
        "m²/s",
        Ty::F64,
        format!("{}", crate::config::HeartBlood::default().viscosity),
        range(lo, hi),
    ));
    let sph = sph_heart::sph::SphParameters::default();
    let (dx_lo, dx_hi) = sph_heart::sph::SphParameters::VALIDATED_SPACING;
    rows.push(
        Row::new(
            "fluid.dx",
            "m",
            Ty::F32,
            format!("{}", sph.particle_spacing),
            range(dx_lo, dx_hi),
        )
        .note("the spacings the blood is validated at"),
    );
    rows
}

/// A number of a field of type `ty` as the table shows it (an f32 at its
/// own precision: 0.45, not 0.44999998807907104).
fn shown(ty: Ty, value: f64) -> String {
    match ty {
        Ty::F32 => format!("{}", value as f32),
        _ => format!("{value}"),
    }
}

/// The `[scene]` rows of a built-in kind: its table of fields, for the
/// default scene.
fn scene_rows(kind: Kind, scene: &crate::config::SceneKind) -> Vec<Row> {
    let name = crate::config::name(&kind);
    scene
        .fields()
        .into_iter()
        .map(|f| {
            let default = match f.value {
                SceneValue::Number(v) => shown(f.ty, v),
                SceneValue::Name(n) => n.to_string(),
            };
            Row::new(format!("scene.{}", f.key), f.unit, f.ty, default, f.allowed).of(name)
        })
        .collect()
}

/// Every section of `sph fields`, in order: the fields of every scene, the
/// gauges, each built-in kind's `[scene]` (the heart's `[heart]`), and a
/// custom scene's tables.
pub fn sections() -> Vec<Section> {
    let mut sections = vec![
        Section {
            kind: None,
            title: "Every scene: `[fluid]`, `[fluid.time_step]`, `[fluid.dfsph]`, `[boundary]`, `[run]`, `[output]`".into(),
            rows: FIELDS
                .iter()
                .map(|f| Row::new(f.path, f.unit, f.ty, (f.default)(), f.allowed))
                .collect(),
        },
        crate::gauges::listing(),
    ];
    for kind in Kind::all() {
        let name = crate::config::name(&kind);
        let Some(scene) = kind.default_scene() else {
            sections.extend(crate::custom::listing());
            continue;
        };
        if kind == Kind::Heart {
            sections.push(Section {
                kind: Some(kind),
                title: "`[heart]` of `kind = \"heart\"` (its `[scene]` takes only `kind`; docs/heart.md §11)".into(),
                rows: heart_rows(),
            });
            continue;
        }
        let rule = scene
            .rule()
            .map_or(String::new(), |rule| format!("; also {rule}"));
        sections.push(Section {
            kind: Some(kind),
            title: format!("`[scene]` of `kind = \"{name}\"` (`sph scenes --show {name}`){rule}"),
            rows: scene_rows(kind, &scene),
        });
    }
    sections
}

/// The sections of `kind` (every section for `None`).
fn of_kind(kind: Option<Kind>) -> Vec<Section> {
    sections()
        .into_iter()
        .filter(|s| kind.is_none() || s.kind == kind)
        .collect()
}

/// The table as aligned text (`sph fields`; `kind`: that kind's sections
/// only): one header, each section under its heading.
pub fn text(kind: Option<Kind>) -> String {
    let sections = of_kind(kind);
    let header = ["field", "unit", "default", "allowed"].map(String::from);
    let rows: Vec<Vec<[String; 4]>> = sections
        .iter()
        .map(|s| s.rows.iter().map(|r| r.cells(false)).collect())
        .collect();
    let mut widths = [0; 3];
    for row in std::iter::once(&header).chain(rows.iter().flatten()) {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let line = |row: &[String; 4]| {
        let mut line = String::new();
        for (k, cell) in row.iter().enumerate() {
            line.push_str(cell);
            if k < 3 {
                let pad = widths[k] + 2 - cell.chars().count();
                line.push_str(&" ".repeat(pad));
            }
        }
        format!("{}\n", line.trim_end())
    };
    let mut out = line(&header);
    for (section, rows) in sections.iter().zip(&rows) {
        out.push_str(&format!("\n{}:\n", section.title));
        for row in rows {
            out.push_str(&line(row));
        }
    }
    out
}

/// The table as Markdown (README's "Scene fields"; `kind`: that kind's
/// sections only): a table under a bold heading per section.
pub fn markdown(kind: Option<Kind>) -> String {
    let mut out = String::new();
    for (k, section) in of_kind(kind).iter().enumerate() {
        if k > 0 {
            out.push('\n');
        }
        out.push_str(&format!(
            "**{}**\n\n| field | unit | default | allowed |\n|---|---|---|---|\n",
            section.title
        ));
        for row in &section.rows {
            let [path, unit, default, allowed] = row.cells(true);
            out.push_str(&format!("| {path} | {unit} | {default} | {allowed} |\n"));
        }
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::config::SceneKind;

    const BASE: &str = "[scene]\nkind = \"dam_break\"\n";

    fn literal(ty: Ty, v: f64) -> String {
        match ty {
            Ty::Int => format!("{}", v as i64),
            _ => format!("{v:e}"),
        }
    }

    /// The struct field names serde's derived `Deserialize` of `T` accepts
    /// (empty for anything but a struct): what the loader takes.
    pub(crate) fn field_names<T: serde::de::DeserializeOwned>() -> &'static [&'static str] {
        use serde::de::{self, Visitor};
        #[derive(Debug)]
        struct Stop;
        impl std::fmt::Display for Stop {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("field names only")
            }
        }
        impl std::error::Error for Stop {}
        impl de::Error for Stop {
            fn custom<T: std::fmt::Display>(_: T) -> Self {
                Stop
            }
        }
        struct Introspect<'a>(&'a mut &'static [&'static str]);
        impl<'de> de::Deserializer<'de> for Introspect<'_> {
            type Error = Stop;
            fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
                Err(Stop)
            }
            fn deserialize_struct<V: Visitor<'de>>(
                self,
                _: &'static str,
                fields: &'static [&'static str],
                _: V,
            ) -> Result<V::Value, Stop> {
                *self.0 = fields;
                Err(Stop)
            }
            serde::forward_to_deserialize_any! {
                bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
                bytes byte_buf option unit unit_struct newtype_struct seq tuple
                tuple_struct map enum identifier ignored_any
            }
        }
        let mut names: &'static [&'static str] = &[];
        let _ = T::deserialize(Introspect(&mut names));
        names
    }

    /// The `[scene]` table of a built-in kind's scene, as the loader reads it.
    fn scene_table(scene: &SceneKind) -> toml::Table {
        let value = match scene {
            SceneKind::DamBreak(s) => toml::Value::try_from(s),
            SceneKind::HydrostaticTank(s) => toml::Value::try_from(s),
            SceneKind::DropIntoPool(s) => toml::Value::try_from(s),
            SceneKind::Sloshing(s) => toml::Value::try_from(s),
            SceneKind::Piston(s) => toml::Value::try_from(s),
            SceneKind::Poiseuille(s) => toml::Value::try_from(s),
            SceneKind::Couette(s) => toml::Value::try_from(s),
            SceneKind::TaylorGreen(s) => toml::Value::try_from(s),
            // `[scene]` takes only `kind` (its fields are `[heart]`'s).
            SceneKind::Heart(_) => Ok(toml::Value::Table(toml::Table::new())),
            SceneKind::Custom(_) => panic!("no default custom scene"),
        };
        match value.expect("serializes") {
            toml::Value::Table(t) => t,
            other => panic!("not a table: {other}"),
        }
    }

    /// A scene file for checking `row` at `value` (a TOML literal): the
    /// text and the dotted path its messages name, or `None` if the row has
    /// no fixture (then the test that asks fails).
    fn fixture(section: &Section, row: &Row, value: &str) -> Option<(String, String)> {
        let custom = |scene: &str, wall: &str, block: &str| {
            format!(
                "[scene]\nkind = \"custom\"\n{scene}\n[[wall]]\n{wall}\n[[fluid_block]]\n{block}\n"
            )
        };
        let box_wall = "shape = \"box\"\nmin = [0, 0]\nmax = [1, 1]";
        let box_block = "shape = \"box\"\nmin = [0.1, 0.1]\nmax = [0.5, 0.5]";
        let shape = |of: &str| match of.split(", ").next() {
            Some("box") | None | Some("") => box_wall.to_string(),
            Some("circle") => "shape = \"circle\"\ncenter = [0.5, 0.5]\nradius = 0.5".into(),
            Some(s) => format!("shape = \"{s}\"\npoints = [[0, 0], [1, 0], [1, 1]]"),
        };
        // The lines of `text` but the one setting `key`.
        let without = |text: &str, key: &str| {
            text.lines()
                .filter(|l| !l.starts_with(&format!("{key} = ")))
                .collect::<Vec<_>>()
                .join("\n")
        };
        let path = &row.path;
        if let Some(key) = path.strip_prefix("wall[].motion.") {
            let motion = match row.of.as_str() {
                "oscillate" => {
                    let mut fields = vec![("amplitude", "[0.1, 0]"), ("frequency", "1")];
                    fields.retain(|(k, _)| *k != key);
                    fields.push((key, value));
                    let fields: Vec<String> =
                        fields.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                    format!("motion = {{ law = \"oscillate\", {} }}", fields.join(", "))
                }
                _ => return None,
            };
            let text = custom("", &format!("{box_wall}\n{motion}"), box_block);
            return Some((text, format!("wall[0].motion.{key}")));
        }
        if let Some(key) = path.strip_prefix("wall[].") {
            let wall = without(&shape(&row.of), key);
            let text = custom("", &format!("{wall}\n{key} = {value}"), box_block);
            return Some((text, format!("wall[0].{key}")));
        }
        if let Some(key) = path.strip_prefix("fluid_block[].") {
            let block = match row.of.as_str() {
                "box" | "" => box_block.to_string(),
                "circle" => "shape = \"circle\"\ncenter = [0.5, 0.5]\nradius = 0.2".into(),
                _ => "shape = \"polygon\"\npoints = [[0.1, 0.1], [0.5, 0.1], [0.5, 0.5]]".into(),
            };
            let block = without(&block, key);
            let text = custom("", box_wall, &format!("{block}\n{key} = {value}"));
            return Some((text, format!("fluid_block[0].{key}")));
        }
        if section.kind == Some(Kind::Custom) {
            let key = path.strip_prefix("scene.")?;
            return Some((
                custom(&format!("{key} = {value}"), box_wall, box_block),
                path.clone(),
            ));
        }
        let text = match section.kind {
            None => BASE.to_string(),
            Some(kind) => format!("[scene]\nkind = \"{}\"\n", crate::config::name(&kind)),
        };
        // Set by its dotted path, as `--set` does.
        let mut table: toml::Table = text.parse().ok()?;
        let keys: Vec<&str> = path.split('.').collect();
        let mut current = &mut table;
        for key in &keys[..keys.len() - 1] {
            current = current
                .entry(key.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()?;
        }
        let parsed: toml::Table = format!("v = {value}").parse().ok()?;
        current.insert(keys[keys.len() - 1].to_string(), parsed["v"].clone());
        Some((toml::to_string(&table).ok()?, path.clone()))
    }

    /// Every range `sph fields` lists is the loader's: its bounds (just
    /// inside) are not refused as out of range, and just outside each the
    /// loader refuses naming the field and that same bound.
    #[test]
    fn every_listed_range_is_the_one_the_loader_checks() {
        let mut checked = 0;
        for section in sections() {
            for row in &section.rows {
                let Allowed::Range { lo, open_lo, hi } = row.allowed else {
                    continue;
                };
                // Just inside / just outside each finite bound.
                let step = |b: f64| match row.ty {
                    Ty::Int => 1.0,
                    _ => (b.abs() * 1e-3).max(1e-6),
                };
                let inside_lo = if open_lo { lo + step(lo) } else { lo };
                let outside_lo = if open_lo { lo } else { lo - step(lo) };
                let mut accepted = vec![inside_lo];
                // A negative integer is refused by its type before its range.
                let mut refused = if row.ty == Ty::Int && outside_lo < 0.0 {
                    vec![]
                } else {
                    vec![outside_lo]
                };
                if hi.is_finite() {
                    accepted.push(hi);
                    refused.push(hi + step(hi));
                }
                let load = |v: f64| {
                    let value = literal(row.ty, v);
                    let (text, path) = fixture(&section, row, &value)
                        .unwrap_or_else(|| panic!("no fixture for {} ({})", row.path, row.of));
                    let result = crate::config::load(&text, "t.toml", &[]);
                    (result, path, text)
                };
                for v in accepted {
                    let (result, path, text) = load(v);
                    // Only a rule across fields (the column in the tank) may refuse it.
                    if let Err(e) = result {
                        let e = format!("{e:#}");
                        assert!(
                            !e.contains("out of range"),
                            "{path} = {v} refused:\n{text}\n{e}"
                        );
                    }
                }
                for v in refused {
                    let (result, path, text) = load(v);
                    let e = result
                        .err()
                        .unwrap_or_else(|| panic!("{path} = {v} accepted:\n{text}"));
                    let e = format!("{e:#}");
                    let bound = row.allowed.describe(&path);
                    assert!(
                        e.contains(&format!("`{path}`")) && e.contains(&bound),
                        "{path} = {v}: `{e}` does not name `{bound}`"
                    );
                }
                checked += 1;
            }
        }
        assert!(checked >= 80, "{checked}");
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

    /// Each built-in kind's `[scene]` keys (every field its struct reads,
    /// and every key of its template in scenes/) are listed under the kind,
    /// and every key listed is one the loader takes, at its listed default.
    #[test]
    fn every_kinds_scene_keys_are_listed_and_every_listed_key_is_read() {
        let sections = sections();
        let mut kinds = 0;
        for kind in Kind::all() {
            let Some(scene) = kind.default_scene() else {
                continue;
            };
            let name = crate::config::name(&kind);
            let listed: Vec<&Row> = sections
                .iter()
                .filter(|s| s.kind == Some(kind))
                .flat_map(|s| &s.rows)
                .filter(|r| r.path.starts_with("scene."))
                .collect();
            let mut keys: Vec<String> = scene_table(&scene).keys().cloned().collect();
            let template = crate::scenes::built_in(name)
                .expect("a built-in scene")
                .toml;
            let template: toml::Table = template.parse().expect("TOML");
            keys.extend(
                template["scene"]
                    .as_table()
                    .expect("[scene]")
                    .keys()
                    .filter(|k| *k != "kind")
                    .cloned(),
            );
            for key in &keys {
                assert!(
                    listed
                        .iter()
                        .any(|r| r.path == format!("scene.{key}") && r.of == name),
                    "scene.{key} ({name}) is not listed"
                );
            }
            for row in &listed {
                assert!(
                    keys.iter().any(|k| row.path == format!("scene.{k}")),
                    "{} ({name}) is not a field of the kind",
                    row.path
                );
                let value = match row.ty {
                    Ty::Name => format!("\"{}\"", row.default),
                    _ => row.default.clone(),
                };
                let text = format!("[scene]\nkind = \"{name}\"\n");
                crate::config::load(&text, "t.toml", &[format!("{}={value}", row.path)])
                    .unwrap_or_else(|e| panic!("{} = {value} ({name}): {e:#}", row.path));
            }
            kinds += 1;
        }
        assert_eq!(kinds, 9);
    }

    /// The heart's `[scene]` takes nothing but `kind`, as its section says.
    #[test]
    fn the_hearts_scene_takes_only_kind() {
        let e = crate::config::load("[scene]\nkind = \"heart\"\nbeats = 2\n", "t.toml", &[])
            .expect_err("refused");
        assert!(format!("{e:#}").contains("`scene.beats`"), "{e:#}");
    }

    /// The gauges' rows are the fields its reader takes.
    #[test]
    fn the_gauge_rows_are_the_gauge_fields() {
        let rows = crate::gauges::listing().rows;
        let keys = field_names::<crate::gauges::Entry>();
        assert!(!keys.is_empty());
        for key in keys {
            assert!(
                rows.iter().any(|r| r.path == format!("gauge[].{key}")),
                "gauge[].{key} is not listed"
            );
        }
        for row in &rows {
            let key = row.path.strip_prefix("gauge[].").expect("a gauge field");
            assert!(keys.contains(&key), "{} is not a gauge field", row.path);
        }
    }

    #[test]
    fn readme_field_table_is_up_to_date() {
        let readme = include_str!("../../../README.md");
        let table = markdown(None);
        assert!(
            readme.contains(&table),
            "README.md's field table differs from `sph fields --markdown`; paste this between its markers:\n{table}"
        );
    }

    /// Outside code spans the Markdown has no `<word`, which would be read as HTML.
    #[test]
    fn the_markdown_has_no_tag_outside_code() {
        for line in markdown(None).lines() {
            for (k, outside) in line.split('`').enumerate().filter(|(k, _)| k % 2 == 0) {
                let tag = outside
                    .split('<')
                    .skip(1)
                    .any(|rest| rest.starts_with(|c: char| c.is_ascii_alphabetic() || c == '/'));
                assert!(!tag, "part {k} of `{line}`");
            }
        }
    }

    #[test]
    fn one_kind_lists_only_its_own_sections() {
        let text = text(Some(Kind::DamBreak));
        assert!(text.contains("scene.tank_width (dam_break)"), "{text}");
        assert!(
            !text.contains("fluid.dx") && !text.contains("(sloshing)"),
            "{text}"
        );
        let custom = markdown(Some(Kind::Custom));
        for needle in [
            "`wall[].restitution`",
            "`fluid_block[].velocity`",
            "`inflow[].start`",
        ] {
            assert!(custom.contains(needle), "{needle}: {custom}");
        }
        assert!(!custom.contains("`heart."), "{custom}");
    }
}
