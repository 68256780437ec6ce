//! Scene files: TOML in, a checked [`SceneFile`] out.
//!
//! Loading goes in four steps, each with its own kind of message:
//!
//! 1. the text is parsed as TOML (syntax errors come with line and column);
//! 2. `--set path=value` overrides are applied to the parsed table;
//! 3. each section is deserialised with unknown fields rejected, so a typo or
//!    a wrong type is reported with its dotted path (and the line it is on);
//! 4. values are range-checked, again naming the path, the value and what is
//!    allowed.
//!
//! The scene table is kept as the *effective* scene (file + overrides): the
//! runner writes it into the output directory, and `sph resume` rebuilds the
//! run from it.

use std::fmt;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sph_solver::{
    DensityKernel, EquationOfStateKind, Integrator, Preset, PressureForce, PressureKernel,
    WallModel, variant_name, variant_names,
};
use toml::{Table, Value};

use crate::fields::{Allowed, POSITIVE, Ty, range};

/// A user-input error: exit code 2, message shown as is.
#[derive(Debug)]
pub struct InputError(pub String);

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

/// Shorthand for an input error as an `anyhow::Error`.
pub fn input_error(message: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(InputError(message.into()))
}

/// The sections of a scene file (see `scenes/*.toml` and the README).
#[derive(Clone, Debug)]
pub struct SceneFile {
    /// The effective table (file + overrides), kept for the output directory.
    pub table: Table,
    /// `[scene] kind = …`.
    pub kind: SceneKind,
    /// `[fluid]`.
    pub fluid: FluidSection,
    /// `[boundary]`.
    pub boundary: BoundarySection,
    /// `[run]`.
    pub run: RunSection,
    /// `[output]`.
    pub output: OutputSection,
    /// `[[gauge]]` probes.
    pub gauges: Vec<crate::gauges::Gauge>,
}

/// The scene kinds and their geometry (the `[scene]` table).
#[derive(Clone, Debug, PartialEq)]
pub enum SceneKind {
    /// Martin & Moyce dam break.
    DamBreak(DamBreakScene),
    /// Still water in a box.
    HydrostaticTank(TankScene),
    /// A drop falling into a pool.
    DropIntoPool(DropScene),
    /// Water in an oscillating container.
    Sloshing(SloshingScene),
    /// A piston pushing water along a channel.
    Piston(PistonScene),
    /// Start-up of body-force-driven channel flow.
    Poiseuille(PoiseuilleScene),
    /// Start-up of lid-driven channel flow.
    Couette(CouetteScene),
    /// The decaying Taylor–Green vortex.
    TaylorGreen(TaylorGreenScene),
    /// The beating left ventricle with SPH blood.
    Heart(HeartScene),
    /// A scene described element by element ([`crate::custom`]).
    Custom(Box<crate::custom::CustomScene>),
}

/// A scene kind by name: what `[scene] kind` holds (its serde names).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// [`SceneKind::DamBreak`].
    DamBreak,
    /// [`SceneKind::HydrostaticTank`].
    HydrostaticTank,
    /// [`SceneKind::DropIntoPool`].
    DropIntoPool,
    /// [`SceneKind::Sloshing`].
    Sloshing,
    /// [`SceneKind::Piston`].
    Piston,
    /// [`SceneKind::Poiseuille`].
    Poiseuille,
    /// [`SceneKind::Couette`].
    Couette,
    /// [`SceneKind::TaylorGreen`].
    TaylorGreen,
    /// [`SceneKind::Heart`].
    Heart,
    /// [`SceneKind::Custom`].
    Custom,
}

impl SceneKind {
    /// Its kind, without the geometry.
    pub fn kind(&self) -> Kind {
        match self {
            Self::DamBreak(_) => Kind::DamBreak,
            Self::HydrostaticTank(_) => Kind::HydrostaticTank,
            Self::DropIntoPool(_) => Kind::DropIntoPool,
            Self::Sloshing(_) => Kind::Sloshing,
            Self::Piston(_) => Kind::Piston,
            Self::Poiseuille(_) => Kind::Poiseuille,
            Self::Couette(_) => Kind::Couette,
            Self::TaylorGreen(_) => Kind::TaylorGreen,
            Self::Heart(_) => Kind::Heart,
            Self::Custom(_) => Kind::Custom,
        }
    }

    /// The `kind` string.
    pub fn name(&self) -> &'static str {
        name(&self.kind())
    }

    /// The scene's own name: a custom scene's `scene.name`, else the `kind`
    /// string (the default output directory, `summary.json`'s `scene`).
    pub fn title(&self) -> &str {
        match self {
            Self::Custom(custom) => &custom.name,
            other => other.name(),
        }
    }

    /// The `[scene]` fields of a built-in kind with their values (none for
    /// the heart, whose `[scene]` takes only `kind`, and a custom scene,
    /// read by [`crate::custom`]).
    pub fn fields(&self) -> Vec<SceneField> {
        match self {
            Self::DamBreak(s) => s.fields(),
            Self::HydrostaticTank(s) => s.fields(),
            Self::DropIntoPool(s) => s.fields(),
            Self::Sloshing(s) => s.fields(),
            Self::Piston(s) => s.fields(),
            Self::Poiseuille(s) => s.fields(),
            Self::Couette(s) => s.fields(),
            Self::TaylorGreen(s) => s.fields(),
            Self::Heart(_) | Self::Custom(_) => Vec::new(),
        }
    }

    /// What the `[scene]` fields must satisfy together, besides each its range.
    pub fn rule(&self) -> Option<&'static str> {
        match self {
            Self::DamBreak(_) => Some(DamBreakScene::RULE),
            Self::DropIntoPool(_) => Some(DropScene::RULE),
            Self::Piston(_) => Some(PistonScene::RULE),
            _ => None,
        }
    }
}

impl Kind {
    /// Every kind, in declaration order.
    pub fn all() -> Vec<Self> {
        kinds()
            .iter()
            .filter_map(|k| Self::deserialize(Value::String((*k).into())).ok())
            .collect()
    }

    /// The scene of this kind with every default (`None` for `custom`,
    /// which has no default scene).
    pub fn default_scene(self) -> Option<SceneKind> {
        Some(match self {
            Self::DamBreak => SceneKind::DamBreak(Default::default()),
            Self::HydrostaticTank => SceneKind::HydrostaticTank(Default::default()),
            Self::DropIntoPool => SceneKind::DropIntoPool(Default::default()),
            Self::Sloshing => SceneKind::Sloshing(Default::default()),
            Self::Piston => SceneKind::Piston(Default::default()),
            Self::Poiseuille => SceneKind::Poiseuille(Default::default()),
            Self::Couette => SceneKind::Couette(Default::default()),
            Self::TaylorGreen => SceneKind::TaylorGreen(Default::default()),
            Self::Heart => SceneKind::Heart(Default::default()),
            Self::Custom => return None,
        })
    }
}

/// The serde name of a scene-file enum value (`"dam_break"`, `"surface"`).
pub fn name<T: Serialize>(value: &T) -> &'static str {
    variant_name(value).unwrap_or_default()
}

/// The scene kinds, as written in `[scene] kind`.
pub fn kinds() -> &'static [&'static str] {
    variant_names::<Kind>()
}

/// `scene.container` of the sloshing scene.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContainerShape {
    /// A circle of `radius`.
    #[default]
    Circle,
    /// A regular polygon of `sides` with circumradius `radius`.
    Polygon,
}

/// `output.mode`: how the particles are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DrawMode {
    /// Discs coloured by `color_by`.
    #[default]
    Points,
    /// The liquid look (kernel splat and threshold).
    Surface,
}

/// A per-particle field to colour by (`output.color_by`, the viewer's `c` key).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColorBy {
    /// |v| (m/s).
    #[default]
    Speed,
    /// ρ (kg/m³).
    Density,
    /// p (Pa).
    Pressure,
    /// ω (1/s).
    Vorticity,
    /// One colour.
    None,
}

impl ColorBy {
    /// The quantity and its unit, as the colour bar names them.
    pub fn quantity(self) -> &'static str {
        match self {
            Self::Speed => "speed m/s",
            Self::Density => "density kg/m3",
            Self::Pressure => "pressure Pa",
            Self::Vorticity => "vorticity 1/s",
            Self::None => "",
        }
    }

    /// The next field in declaration order (after `None`, `Speed` again).
    pub fn next(self) -> Self {
        match self {
            Self::Speed => Self::Density,
            Self::Density => Self::Pressure,
            Self::Pressure => Self::Vorticity,
            Self::Vorticity => Self::None,
            Self::None => Self::Speed,
        }
    }
}

/// `output.colormap`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColormapName {
    /// [`sph_render::Colormap::Viridis`].
    #[default]
    Viridis,
    /// [`sph_render::Colormap::Plasma`].
    Plasma,
    /// [`sph_render::Colormap::Coolwarm`] (diverging, for signed fields).
    Coolwarm,
    /// [`sph_render::Colormap::Grayscale`].
    Grey,
}

impl ColormapName {
    /// The renderer's colormap.
    pub fn colormap(self) -> sph_render::Colormap {
        match self {
            Self::Viridis => sph_render::Colormap::Viridis,
            Self::Plasma => sph_render::Colormap::Plasma,
            Self::Coolwarm => sph_render::Colormap::Coolwarm,
            Self::Grey => sph_render::Colormap::Grayscale,
        }
    }
}

/// `output.particles`: per-frame particle data.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ParticleData {
    /// VTK XML PolyData (`.vtp`) with a `.pvd` collection.
    #[default]
    Vtk,
    /// CSV.
    Csv,
    /// None.
    None,
}

/// `output.renderer`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RendererChoice {
    /// A hardware GPU if wgpu finds one, else the CPU renderer.
    #[default]
    Auto,
    /// wgpu on whatever adapter there is (an error if none).
    Gpu,
    /// The CPU renderer.
    Cpu,
}

/// `run.backend`: where the SPH step runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The CPU solver (every scene and option).
    #[default]
    Cpu,
    /// The wgpu compute solver (WCSPH with symplectic Euler, walls that
    /// stand still or slide; anything else is refused by name).
    Gpu,
    /// The GPU when a hardware adapter is found and the scene is supported,
    /// otherwise the CPU (saying why on stderr).
    Auto,
}

/// `kind = "dam_break"`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct DamBreakScene {
    /// Column width W (m).
    pub column_width: f32,
    /// Column height H (m).
    pub column_height: f32,
    /// Tank width (m).
    pub tank_width: f32,
    /// Tank height (m).
    pub tank_height: f32,
}

impl Default for DamBreakScene {
    fn default() -> Self {
        Self {
            column_width: 1.0,
            column_height: 2.0,
            tank_width: 4.0,
            tank_height: 3.0,
        }
    }
}

impl DamBreakScene {
    /// What the sizes must satisfy besides their ranges.
    pub const RULE: &str = "column_width ≤ tank_width and column_height ≤ tank_height";

    /// Its `[scene]` fields ([`SceneField`]).
    pub fn fields(&self) -> Vec<SceneField> {
        vec![
            SceneField::length("column_width", self.column_width),
            SceneField::length("column_height", self.column_height),
            SceneField::length("tank_width", self.tank_width),
            SceneField::length("tank_height", self.tank_height),
        ]
    }
}

/// `kind = "hydrostatic_tank"`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct TankScene {
    /// Tank width (m).
    pub width: f32,
    /// Water depth H (m).
    pub depth: f32,
}

impl Default for TankScene {
    fn default() -> Self {
        Self {
            width: 1.0,
            depth: 0.5,
        }
    }
}

impl TankScene {
    /// Its `[scene]` fields ([`SceneField`]).
    pub fn fields(&self) -> Vec<SceneField> {
        vec![
            SceneField::length("width", self.width),
            SceneField::length("depth", self.depth),
        ]
    }
}

/// `kind = "drop_into_pool"`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct DropScene {
    /// Tank width (m).
    pub width: f32,
    /// Pool depth (m).
    pub depth: f32,
    /// Drop radius (m).
    pub radius: f32,
    /// Height of the drop's centre (m).
    pub height: f32,
}

impl Default for DropScene {
    fn default() -> Self {
        Self {
            width: 1.0,
            depth: 0.3,
            radius: 0.1,
            height: 0.8,
        }
    }
}

impl DropScene {
    /// What the sizes must satisfy besides their ranges.
    pub const RULE: &str =
        "2 radius < width and height − radius > depth (the drop inside the tank, above the pool)";

    /// Its `[scene]` fields ([`SceneField`]).
    pub fn fields(&self) -> Vec<SceneField> {
        vec![
            SceneField::length("width", self.width),
            SceneField::length("depth", self.depth),
            SceneField::length("radius", self.radius),
            SceneField::length("height", self.height),
        ]
    }
}

/// `kind = "sloshing"`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct SloshingScene {
    /// The container's shape.
    pub container: ContainerShape,
    /// Number of sides of a polygon container (≥ 3).
    pub sides: u32,
    /// Radius (circumradius of a polygon) (m).
    pub radius: f32,
    /// Filled fraction of the height, in (0, 1).
    pub fill: f32,
    /// Horizontal oscillation amplitude (m).
    pub amplitude: f32,
    /// Oscillation frequency (Hz).
    pub frequency: f32,
}

impl Default for SloshingScene {
    fn default() -> Self {
        Self {
            container: ContainerShape::Circle,
            sides: 7,
            radius: 0.5,
            fill: 0.45,
            amplitude: 0.05,
            frequency: 1.0,
        }
    }
}

impl SloshingScene {
    /// Its `[scene]` fields ([`SceneField`]).
    pub fn fields(&self) -> Vec<SceneField> {
        vec![
            SceneField::choice("container", &self.container),
            SceneField::count("sides", self.sides, range(3.0, 64.0)),
            SceneField::length("radius", self.radius),
            SceneField::number("fill", "", self.fill, range(0.01, 0.95)),
            SceneField::number("amplitude", "m", self.amplitude, range(0.0, 10.0)),
            SceneField::number("frequency", "Hz", self.frequency, range(0.0, 100.0)),
        ]
    }
}

/// `kind = "piston"`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct PistonScene {
    /// Channel length (m).
    pub length: f32,
    /// Water depth (m); the channel is twice as high.
    pub height: f32,
    /// Length of the water block at the right end (m).
    pub water_length: f32,
    /// Piston speed (m/s).
    pub speed: f32,
    /// Piston travel (m).
    pub stroke: f32,
}

impl Default for PistonScene {
    fn default() -> Self {
        Self {
            length: 2.0,
            height: 0.3,
            water_length: 1.5,
            speed: 0.5,
            stroke: 0.4,
        }
    }
}

impl PistonScene {
    /// What the sizes must satisfy besides their ranges.
    pub const RULE: &str = "stroke < water_length < length (the piston starts at the water and stops before the far wall)";

    /// Its `[scene]` fields ([`SceneField`]).
    pub fn fields(&self) -> Vec<SceneField> {
        vec![
            SceneField::length("length", self.length),
            SceneField::length("height", self.height),
            SceneField::length("water_length", self.water_length),
            SceneField::number("speed", "m/s", self.speed, POSITIVE),
            SceneField::length("stroke", self.stroke),
        ]
    }
}

/// `kind = "poiseuille"`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct PoiseuilleScene {
    /// Channel width L (m).
    pub width: f32,
    /// Driving body force per unit mass F (m/s²).
    pub body_force: f32,
}

impl Default for PoiseuilleScene {
    fn default() -> Self {
        Self {
            width: 1e-3,
            body_force: 2e-4,
        }
    }
}

impl PoiseuilleScene {
    /// Its `[scene]` fields ([`SceneField`]).
    pub fn fields(&self) -> Vec<SceneField> {
        vec![
            SceneField::length("width", self.width),
            SceneField::number("body_force", "m/s²", self.body_force, range(-1e3, 1e3)),
        ]
    }
}

/// `kind = "couette"`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct CouetteScene {
    /// Channel width L (m).
    pub width: f32,
    /// Speed of the upper plate (m/s).
    pub lid_speed: f32,
}

impl Default for CouetteScene {
    fn default() -> Self {
        Self {
            width: 1e-3,
            lid_speed: 2.5e-5,
        }
    }
}

impl CouetteScene {
    /// Its `[scene]` fields ([`SceneField`]).
    pub fn fields(&self) -> Vec<SceneField> {
        vec![
            SceneField::length("width", self.width),
            SceneField::number("lid_speed", "m/s", self.lid_speed, range(-1e3, 1e3)),
        ]
    }
}

/// `kind = "taylor_green"`: the periodic unit square; `fluid.dx` sets the
/// particle count (1/dx per side).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct TaylorGreenScene {
    /// Reynolds number U L/ν with U = 1 m/s, L = 1 m.
    pub reynolds: f32,
}

impl Default for TaylorGreenScene {
    fn default() -> Self {
        Self { reynolds: 100.0 }
    }
}

impl TaylorGreenScene {
    /// Its `[scene]` fields ([`SceneField`]).
    pub fn fields(&self) -> Vec<SceneField> {
        vec![SceneField::number(
            "reynolds",
            "",
            self.reynolds,
            range(1.0, 1e5),
        )]
    }
}

/// A `[scene]` table that takes nothing but `kind`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NoFields {}

/// One `[scene]` field of a built-in kind: its key, unit, type, value and
/// what is allowed. A kind's `fields()` is the one table of its `[scene]`
/// fields: [`load`] range-checks every number in it, and `sph fields` lists
/// the default scene's (its values are the defaults).
#[derive(Clone, Copy, Debug)]
pub struct SceneField {
    /// The key under `[scene]`, e.g. `tank_width`.
    pub key: &'static str,
    /// SI unit ("" for none).
    pub unit: &'static str,
    /// Its TOML type.
    pub ty: Ty,
    /// The value (of the default scene: the default).
    pub value: SceneValue,
    /// What is allowed.
    pub allowed: Allowed,
}

/// The value of a [`SceneField`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SceneValue {
    /// A number (an f32 or an integer field, as f64).
    Number(f64),
    /// One of [`Allowed::Names`].
    Name(&'static str),
}

impl SceneField {
    /// A length (m), > 0.
    fn length(key: &'static str, value: f32) -> Self {
        Self::number(key, "m", value, POSITIVE)
    }

    /// An f32 field.
    fn number(key: &'static str, unit: &'static str, value: f32, allowed: Allowed) -> Self {
        Self {
            key,
            unit,
            ty: Ty::F32,
            value: SceneValue::Number(value.into()),
            allowed,
        }
    }

    /// A non-negative integer field.
    fn count(key: &'static str, value: u32, allowed: Allowed) -> Self {
        Self {
            key,
            unit: "",
            ty: Ty::Int,
            value: SceneValue::Number(value.into()),
            allowed,
        }
    }

    /// One of the names of the enum `T`.
    fn choice<T: Serialize + DeserializeOwned>(key: &'static str, value: &T) -> Self {
        Self {
            key,
            unit: "",
            ty: Ty::Name,
            value: SceneValue::Name(name(value)),
            allowed: Allowed::Names(variant_names::<T>),
        }
    }

    /// An error if the value is a number that [`Self::allowed`] refuses,
    /// naming `scene.KEY`, the value and what is allowed.
    pub fn check(&self) -> anyhow::Result<()> {
        match self.value {
            SceneValue::Number(value) => crate::fields::check_number(
                &format!("scene.{}", self.key),
                self.ty,
                self.allowed,
                self.unit,
                value,
            ),
            // serde read it, refusing any other name.
            SceneValue::Name(_) => Ok(()),
        }
    }
}

/// `[heart]` (with `kind = "heart"`): the ventricle of docs/heart.md with SPH blood.
///
/// The physiology (rate, `[heart.circulation]`, `[heart.electro]`,
/// `[heart.geometry]`) is [`sph_heart::Physiology`] in clinical units, with
/// the ranges of docs/heart.md §11; `[heart.blood]` is the blood's viscosity.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct HeartScene {
    /// Beats simulated with SPH blood (each 60/rate s).
    pub beats: usize,
    /// Beats of the 0-D model run first to reach its periodic state.
    pub warmup_beats: usize,
    /// Heart rate (bpm).
    pub rate: f64,
    /// `[heart.circulation]`: elastances, resistances, compliance, atrial pressure.
    pub circulation: sph_heart::physiology::Circulation,
    /// `[heart.electro]`: FHN a, b, ε, conduction velocity, tension time constants.
    pub electro: sph_heart::physiology::Electro,
    /// `[heart.geometry]`: the chamber's end-diastolic length and diameter.
    pub geometry: sph_heart::physiology::Geometry,
    /// `[heart.blood]`.
    pub blood: HeartBlood,
}

impl Default for HeartScene {
    fn default() -> Self {
        Self {
            beats: 1,
            warmup_beats: 5,
            rate: sph_heart::physiology::DEFAULT_RATE,
            circulation: Default::default(),
            electro: Default::default(),
            geometry: Default::default(),
            blood: HeartBlood::default(),
        }
    }
}

impl HeartScene {
    /// The physiology of the scene (unchecked here; [`load`] checks its ranges).
    pub fn physiology(&self) -> sph_heart::Physiology {
        sph_heart::Physiology {
            rate: self.rate,
            circulation: self.circulation,
            electro: self.electro,
            geometry: self.geometry,
        }
    }
}

/// `[heart.blood]`: the blood of the SPH run.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct HeartBlood {
    /// Kinematic viscosity ν (m²/s); μ = ρ0 ν with ρ0 = 1060 kg/m³.
    pub viscosity: f64,
}

/// The range of `heart.beats`.
pub const HEART_BEATS_RANGE: (f64, f64) = (1.0, 100.0);

/// The range of `heart.warmup_beats`.
pub const HEART_WARMUP_RANGE: (f64, f64) = (0.0, 100.0);

/// The range of `heart.blood.viscosity` (m²/s).
pub const HEART_VISCOSITY_RANGE: (f64, f64) = (1e-5, 4e-5);

impl Default for HeartBlood {
    fn default() -> Self {
        Self {
            viscosity: sph_heart::SphParameters::default().kinematic_viscosity,
        }
    }
}

/// `[fluid]`: every field is optional; an absent one keeps the scene's default.
///
/// The method fields are the solver's own enums, named as their serde derive
/// spells them (`"wendland_c2"`, `"velocity_verlet"`, …): an unknown name is
/// rejected with the list of known ones.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct FluidSection {
    /// The method choices of a preset ([`Preset`]; `paper` = Müller 2003 as written).
    pub preset: Option<Preset>,
    /// Particle spacing dx (m).
    pub dx: Option<f32>,
    /// h/dx.
    pub support_ratio: Option<f32>,
    /// ρ0 (kg/m³).
    pub rest_density: Option<f32>,
    /// c0 (m/s).
    pub sound_speed: Option<f32>,
    /// μ (Pa·s).
    pub dynamic_viscosity: Option<f32>,
    /// Gravity [gx, gy] (m/s²).
    pub gravity: Option<[f32; 2]>,
    /// The equation of state ([`EquationOfStateKind`]; Tait with `gamma`).
    pub equation_of_state: Option<EquationOfStateKind>,
    /// Tait exponent γ.
    pub gamma: Option<f32>,
    /// Clamp negative pressure to zero.
    pub clamp_negative_pressure: Option<bool>,
    /// The pressure-force form ([`PressureForce`]).
    pub pressure_force: Option<PressureForce>,
    /// Whose gradient the pressure force uses ([`PressureKernel`]).
    pub pressure_kernel: Option<PressureKernel>,
    /// The density kernel ([`DensityKernel`]).
    pub density_kernel: Option<DensityKernel>,
    /// How walls take part ([`WallModel`]).
    pub wall_model: Option<WallModel>,
    /// Background pressure of the transport-velocity correction (Pa; 0 = off).
    pub transport_pressure: Option<f32>,
    /// Monaghan α.
    pub artificial_viscosity: Option<f32>,
    /// XSPH ε.
    pub xsph: Option<f32>,
    /// The time integrator ([`Integrator`]).
    pub integrator: Option<Integrator>,
    /// Blow-up threshold on ρ/ρ0.
    pub max_density_ratio: Option<f32>,
    /// `[fluid.time_step]`.
    pub time_step: TimeStepSection,
    /// The pressure scheme ([`sph_solver::FluidScheme`]: `wcsph`, `dfsph`).
    pub scheme: Option<sph_solver::FluidScheme>,
    /// `[fluid.dfsph]`.
    pub dfsph: DfsphSection,
}

/// `[fluid.dfsph]`: the DFSPH solves' stopping rules
/// ([`sph_solver::DfsphParameters`]); read with `scheme = "dfsph"`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct DfsphSection {
    /// Mean predicted compression the density solve stops at (fraction).
    pub density_tolerance: Option<f32>,
    /// Mean compression rate times the step the divergence solve stops at (of ρ0).
    pub divergence_tolerance: Option<f32>,
    /// Iterations each solve does at least.
    pub min_iterations: Option<u32>,
    /// Iterations each solve does at most.
    pub max_iterations: Option<u32>,
}

/// `[fluid.time_step]`: adaptive unless `fixed` is given.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct TimeStepSection {
    /// A fixed step (s); replaces the adaptive control.
    pub fixed: Option<f32>,
    /// Acoustic Courant number λ_c.
    pub courant: Option<f32>,
    /// Force number λ_f.
    pub force: Option<f32>,
    /// Viscous number λ_ν.
    pub viscous: Option<f32>,
    /// Largest adaptive step (s).
    pub max: Option<f32>,
}

/// `[boundary]`: applied to every wall of the scene when given.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct BoundarySection {
    /// Coefficient of restitution e ∈ [0, 1].
    pub restitution: Option<f32>,
    /// Tangential friction on contact ∈ [0, 1].
    pub friction: Option<f32>,
    /// No-slip factor of the wall particles ∈ [0, 1].
    pub no_slip: Option<f32>,
}

/// `[run]`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct RunSection {
    /// Simulated time to reach (s). For the heart it is ignored (`scene.beats`).
    pub end_time: f64,
    /// Worker threads (0 = one per core). Results do not depend on it.
    pub threads: usize,
    /// Simulated time between checkpoints (s); 0 = only at the end.
    pub checkpoint_interval: f64,
    /// Where the SPH step runs (`resolved.toml` records the one used: `cpu`
    /// or `gpu`, never `auto`).
    pub backend: Backend,
}

impl Default for RunSection {
    fn default() -> Self {
        Self {
            end_time: 2.0,
            threads: 0,
            checkpoint_interval: 0.5,
            backend: Backend::Cpu,
        }
    }
}

/// `[output]`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSection {
    /// Frames per simulated second (0 = no frames).
    pub fps: f64,
    /// Frame width (pixels).
    pub width: u32,
    /// Frame height (pixels).
    pub height: u32,
    /// How particles are drawn.
    pub mode: DrawMode,
    /// The particle colour.
    pub color_by: ColorBy,
    /// The colormap.
    pub colormap: ColormapName,
    /// Write PNG frames.
    pub frames: bool,
    /// Write `animation.gif` (and `animation.mp4` when ffmpeg is on PATH).
    pub animation: bool,
    /// Per-frame particle data.
    pub particles: ParticleData,
    /// How `.vtp` arrays are stored (with `particles = "vtk"`).
    pub vtk_encoding: crate::vtk::VtkEncoding,
    /// The frame renderer.
    pub renderer: RendererChoice,
    /// Diagnostics rows per simulated second.
    pub diagnostics_rate: f64,
    /// The colour range `[min, max]` of `color_by`, in its unit (absent:
    /// the scene's own range).
    pub color_range: Option<[f32; 2]>,
}

impl Default for OutputSection {
    fn default() -> Self {
        Self {
            fps: 30.0,
            width: 960,
            height: 540,
            mode: DrawMode::Points,
            color_by: ColorBy::Speed,
            colormap: ColormapName::Viridis,
            frames: true,
            animation: true,
            particles: ParticleData::Vtk,
            vtk_encoding: crate::vtk::VtkEncoding::Binary,
            renderer: RendererChoice::Auto,
            diagnostics_rate: 200.0,
            color_range: None,
        }
    }
}

/// Parses `text` (named `source` in messages), applies `overrides`
/// (`path=value`), and checks every field.
pub fn load(text: &str, source: &str, overrides: &[String]) -> anyhow::Result<SceneFile> {
    let dir = Path::new(source).parent().unwrap_or(Path::new(""));
    load_in(text, source, dir, overrides)
}

/// [`load`] with the directory that the files a custom scene names are
/// relative to (the scene file's own directory for [`load`]).
pub fn load_in(
    text: &str,
    source: &str,
    dir: &Path,
    overrides: &[String],
) -> anyhow::Result<SceneFile> {
    let mut table: Table = text
        .parse()
        .map_err(|e: toml::de::Error| input_error(format!("{source}: invalid TOML: {e}")))?;
    let mut overridden = Vec::new();
    for assignment in overrides {
        let path = apply_override(&mut table, assignment)?;
        overridden.push(path);
    }
    crate::custom::absolutize(&mut table, dir);
    let context = Context {
        text,
        source,
        overridden: &overridden,
    };
    let file = typed(&table, &context)?;
    check(&file)?;
    Ok(file)
}

/// Where a value came from, for messages.
pub(crate) struct Context<'a> {
    text: &'a str,
    pub(crate) source: &'a str,
    overridden: &'a [String],
}

impl Context<'_> {
    /// " (line N)" or " (set by --set)" for `path`, or "" if unknown.
    pub(crate) fn location(&self, path: &str) -> String {
        if self.overridden.iter().any(|p| p == path) {
            return " (set by --set)".into();
        }
        locate(self.text, path).map_or(String::new(), |line| format!(" (line {line})"))
    }

    pub(crate) fn error(&self, path: &str, message: impl fmt::Display) -> anyhow::Error {
        input_error(format!(
            "{}: `{path}`{}: {message}",
            self.source,
            self.location(path)
        ))
    }
}

/// The 1-based line on which `path` (`section.key`, or `section.sub.key`) is
/// assigned in `text`, found by tracking `[section]` headers.
fn locate(text: &str, path: &str) -> Option<usize> {
    if let Some(line) = crate::custom::locate(text, path) {
        return Some(line);
    }
    let (section, key) = path.rsplit_once('.').unwrap_or(("", path));
    let mut current = String::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if let Some(header) = line.strip_prefix('[') {
            current = header.trim_end_matches(']').trim().to_string();
            if current == path {
                return Some(k + 1);
            }
            continue;
        }
        if current == section
            && let Some((lhs, _)) = line.split_once('=')
            && lhs.trim() == key
        {
            return Some(k + 1);
        }
    }
    None
}

/// Applies one `path=value` override; the value is read as a TOML value
/// (`0.01`, `true`, `[0, -9.81]`, `"cpu"`), and as a string if it is not one.
fn apply_override(table: &mut Table, assignment: &str) -> anyhow::Result<String> {
    let (path, raw) = assignment.split_once('=').ok_or_else(|| {
        input_error(format!(
            "--set {assignment}: expected `path=value`, e.g. `fluid.dx=0.01`"
        ))
    })?;
    let path = path.trim();
    let raw = raw.trim();
    if path.is_empty() || path.split('.').any(str::is_empty) {
        return Err(input_error(format!(
            "--set {assignment}: `{path}` is not a dotted path like `scene.column_width`"
        )));
    }
    let value = match format!("v = {raw}").parse::<Table>() {
        Ok(mut parsed) => parsed.remove("v").unwrap_or(Value::String(raw.into())),
        Err(_) => Value::String(raw.into()),
    };
    let keys: Vec<&str> = path.split('.').collect();
    let mut current = table;
    for (k, key) in keys.iter().enumerate() {
        if k + 1 == keys.len() {
            current.insert((*key).to_string(), value);
            break;
        }
        let entry = current
            .entry((*key).to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        current = match entry {
            Value::Table(inner) => inner,
            _ => {
                return Err(input_error(format!(
                    "--set {assignment}: `{}` is a value, not a table",
                    keys[..=k].join(".")
                )));
            }
        };
    }
    Ok(path.to_string())
}

/// Deserialises `value` as `T`, naming the failing field by its dotted path under `prefix`.
pub(crate) fn section<T: DeserializeOwned>(
    value: Option<&Value>,
    prefix: &str,
    context: &Context<'_>,
) -> anyhow::Result<T> {
    let value = match value {
        None => Value::Table(Table::new()),
        Some(v @ Value::Table(_)) => v.clone(),
        Some(other) => {
            return Err(context.error(
                prefix,
                format!("expected a table, found {}", other.type_str()),
            ));
        }
    };
    serde_path_to_error::deserialize(value).map_err(|e| {
        let inner = e.path().to_string();
        let path = if inner == "." || inner.is_empty() {
            prefix.to_string()
        } else {
            format!("{prefix}.{inner}")
        };
        // An unknown field is reported at its parent; name the field itself.
        let message = e.inner().to_string();
        // toml appends "in `key`"; the path already says where.
        let message = match message.rsplit_once("\nin `") {
            Some((head, _)) => head.trim_end().to_string(),
            None => message.trim_end().to_string(),
        };
        let path = match message
            .strip_prefix("unknown field `")
            .and_then(|rest| rest.split('`').next())
        {
            Some(field) if !path.ends_with(&format!(".{field}")) => format!("{path}.{field}"),
            _ => path,
        };
        context.error(&path, message)
    })
}

const SECTIONS: [&str; 7] = [
    "scene", "fluid", "boundary", "run", "output", "heart", "gauge",
];

fn typed(table: &Table, context: &Context<'_>) -> anyhow::Result<SceneFile> {
    for key in table.keys() {
        if !SECTIONS.contains(&key.as_str()) && !crate::custom::SECTIONS.contains(&key.as_str()) {
            return Err(context.error(
                key,
                format!(
                    "unknown section, expected one of {}, {}",
                    SECTIONS.join(", "),
                    crate::custom::SECTIONS.join(", ")
                ),
            ));
        }
    }
    let mut scene = match table.get("scene") {
        Some(Value::Table(t)) => t.clone(),
        Some(other) => {
            return Err(context.error(
                "scene",
                format!("expected a table, found {}", other.type_str()),
            ));
        }
        None => {
            return Err(input_error(format!(
                "{}: missing `[scene]` table with `kind = \"…\"` (one of {})",
                context.source,
                kinds().join(", ")
            )));
        }
    };
    let kind = match scene.remove("kind") {
        Some(Value::String(kind)) => kind,
        Some(other) => {
            return Err(context.error(
                "scene.kind",
                format!("expected a string, found {}", other.type_str()),
            ));
        }
        None => {
            return Err(context.error(
                "scene",
                format!("missing field `kind` (one of {})", kinds().join(", ")),
            ));
        }
    };
    let scene = Value::Table(scene);
    let s = Some(&scene);
    let Ok(known) = Kind::deserialize(Value::String(kind.clone())) else {
        return Err(context.error(
            "scene.kind",
            format!(
                "unknown scene `{kind}`, expected one of {}",
                kinds().join(", ")
            ),
        ));
    };
    let kind = match known {
        Kind::DamBreak => SceneKind::DamBreak(section(s, "scene", context)?),
        Kind::HydrostaticTank => SceneKind::HydrostaticTank(section(s, "scene", context)?),
        Kind::DropIntoPool => SceneKind::DropIntoPool(section(s, "scene", context)?),
        Kind::Sloshing => SceneKind::Sloshing(section(s, "scene", context)?),
        Kind::Piston => SceneKind::Piston(section(s, "scene", context)?),
        Kind::Poiseuille => SceneKind::Poiseuille(section(s, "scene", context)?),
        Kind::Couette => SceneKind::Couette(section(s, "scene", context)?),
        Kind::TaylorGreen => SceneKind::TaylorGreen(section(s, "scene", context)?),
        Kind::Heart => {
            section::<NoFields>(s, "scene", context)?;
            SceneKind::Heart(section(table.get("heart"), "heart", context)?)
        }
        Kind::Custom => SceneKind::Custom(Box::new(crate::custom::parse(table, &scene, context)?)),
    };
    if !matches!(kind, SceneKind::Custom(_))
        && let Some(key) = crate::custom::SECTIONS
            .iter()
            .find(|key| table.contains_key(**key))
    {
        return Err(context.error(
            key,
            format!("`{key}` belongs to `kind = \"custom\"` scenes only"),
        ));
    }
    if table.contains_key("heart") && !matches!(kind, SceneKind::Heart(_)) {
        return Err(context.error(
            "heart",
            "the `[heart]` section belongs to `kind = \"heart\"` only",
        ));
    }
    Ok(SceneFile {
        table: table.clone(),
        kind,
        fluid: section(table.get("fluid"), "fluid", context)?,
        boundary: section(table.get("boundary"), "boundary", context)?,
        run: section(table.get("run"), "run", context)?,
        output: section(table.get("output"), "output", context)?,
        gauges: crate::gauges::parse(table, context)?,
    })
}

/// A range check: `Ok` if `value` is finite and in `lo..=hi`.
pub(crate) fn within(path: &str, value: f64, lo: f64, hi: f64) -> anyhow::Result<()> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(input_error(format!(
            "`{path}` = {value} is out of range: allowed {lo} ≤ {path} ≤ {hi}"
        )))
    }
}

/// [`within`] with the unit after the range.
fn in_unit(path: &str, value: f64, lo: f64, hi: f64, unit: &str) -> anyhow::Result<()> {
    within(path, value, lo, hi).map_err(|e| input_error(format!("{e} {unit}")))
}

/// A check that `value` is finite and > 0.
pub(crate) fn positive(path: &str, value: f64) -> anyhow::Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(input_error(format!(
            "`{path}` = {value} is out of range: it must be a finite number > 0"
        )))
    }
}

/// Range checks the solver does not do itself (it checks the fluid).
fn check(file: &SceneFile) -> anyhow::Result<()> {
    // [scene] of a built-in kind: its one table, then what it must satisfy together.
    for field in file.kind.fields() {
        field.check()?;
    }
    match &file.kind {
        SceneKind::DamBreak(s) => {
            if s.column_width > s.tank_width || s.column_height > s.tank_height {
                return Err(input_error(format!(
                    "the water column ({} × {} m, `scene.column_width` × `scene.column_height`) does not fit in the tank ({} × {} m): particles would be placed outside the walls; allowed {}",
                    s.column_width,
                    s.column_height,
                    s.tank_width,
                    s.tank_height,
                    DamBreakScene::RULE
                )));
            }
        }
        SceneKind::DropIntoPool(s) => {
            if 2.0 * s.radius >= s.width || s.height - s.radius <= s.depth {
                return Err(input_error(format!(
                    "the drop (`scene.radius` {} m at `scene.height` {} m) must lie above the pool (`scene.depth` {} m) and inside the tank (`scene.width` {} m): allowed {}",
                    s.radius,
                    s.height,
                    s.depth,
                    s.width,
                    DropScene::RULE
                )));
            }
        }
        SceneKind::Piston(s) => {
            if s.water_length >= s.length || s.stroke >= s.water_length {
                return Err(input_error(format!(
                    "`scene.stroke` = {}, `scene.water_length` = {}, `scene.length` = {}: allowed {}",
                    s.stroke,
                    s.water_length,
                    s.length,
                    PistonScene::RULE
                )));
            }
        }
        SceneKind::Heart(s) => {
            let (lo, hi) = HEART_BEATS_RANGE;
            within("heart.beats", s.beats as f64, lo, hi)?;
            let (lo, hi) = HEART_WARMUP_RANGE;
            within("heart.warmup_beats", s.warmup_beats as f64, lo, hi)?;
            let physiology = s.physiology();
            for bound in physiology.ranges() {
                in_unit(
                    &format!("heart.{}", bound.path),
                    bound.value,
                    bound.lo,
                    bound.hi,
                    bound.unit,
                )?;
            }
            physiology
                .validate()
                .map_err(|e| input_error(format!("invalid heart scene: {e}")))?;
            let (lo, hi) = HEART_VISCOSITY_RANGE;
            in_unit("heart.blood.viscosity", s.blood.viscosity, lo, hi, "m²/s")?;
            // Only the spacings the blood is validated at run (docs/heart.md §7).
            if let Some(dx) = file.fluid.dx {
                let (lo, hi) = sph_heart::sph::SphParameters::VALIDATED_SPACING;
                let allowed = crate::fields::range(lo, hi);
                if !allowed.admits(crate::fields::Ty::F32, dx.into()) {
                    return Err(input_error(format!(
                        "`fluid.dx` = {dx} m is out of range for the heart: allowed {} m, the spacings at which its blood meets the checks of docs/heart.md §7 (largest density error under 3 % over a beat, under 1 % with `fluid.scheme = \"dfsph\"`; at 2 mm they reached 8 % and 5 %)",
                        allowed.describe("fluid.dx")
                    )));
                }
            }
        }
        // No rule across their fields.
        SceneKind::HydrostaticTank(_)
        | SceneKind::Sloshing(_)
        | SceneKind::Poiseuille(_)
        | SceneKind::Couette(_)
        | SceneKind::TaylorGreen(_) => {}
        // Checked element by element as it was read.
        SceneKind::Custom(_) => {}
    }
    // [fluid], [fluid.time_step], [boundary], [run], [output]: one table.
    crate::fields::check(file)?;
    let out = &file.output;
    if let Some([lo, hi]) = out.color_range
        && !(lo.is_finite() && hi.is_finite() && lo < hi)
    {
        return Err(input_error(format!(
            "`output.color_range` = [{lo}, {hi}]: allowed two finite numbers [min, max] with min < max"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error(text: &str, overrides: &[&str]) -> String {
        let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        load(text, "test.toml", &overrides)
            .expect_err("should be rejected")
            .to_string()
    }

    #[test]
    fn a_minimal_file_takes_every_default() {
        let file = load("[scene]\nkind = \"dam_break\"\n", "t", &[]).expect("valid");
        assert_eq!(file.kind, SceneKind::DamBreak(DamBreakScene::default()));
        assert_eq!(file.run, RunSection::default());
        assert_eq!(file.output, OutputSection::default());
    }

    #[test]
    fn overrides_reach_every_section_by_dotted_path() {
        let file = load(
            "[scene]\nkind = \"dam_break\"\n",
            "t",
            &[
                "fluid.dx=0.05".into(),
                "scene.column_width=0.5".into(),
                "output.renderer=cpu".into(),
                "fluid.time_step.fixed=1e-4".into(),
                "fluid.gravity=[0, -1]".into(),
            ],
        )
        .expect("valid");
        assert_eq!(file.fluid.dx, Some(0.05));
        assert_eq!(file.fluid.time_step.fixed, Some(1e-4));
        assert_eq!(file.fluid.gravity, Some([0.0, -1.0]));
        assert_eq!(file.output.renderer, RendererChoice::Cpu);
        let SceneKind::DamBreak(scene) = file.kind else {
            panic!("dam break")
        };
        assert_eq!(scene.column_width, 0.5);
    }

    #[test]
    fn messages_name_the_path_the_line_and_what_is_allowed() {
        let text = "[scene]\nkind = \"dam_break\"\n\n[fluid]\ndxx = 0.01\n";
        let e = error(text, &[]);
        assert!(e.contains("`fluid.dxx` (line 5)"), "{e}");
        assert!(e.contains("unknown field"), "{e}");
        let e = error("[scene]\nkind = \"dam_break\"\n[fluid]\ndx = \"a\"\n", &[]);
        assert!(
            e.contains("`fluid.dx` (line 4)") && e.contains("invalid type"),
            "{e}"
        );
        let e = error(
            "[scene]\nkind = \"dam_break\"\n",
            &["boundary.restitution=1.5"],
        );
        assert!(
            e.contains("boundary.restitution") && e.contains("≤ 1"),
            "{e}"
        );
        let e = error("[scene]\nkind = \"dam_brake\"\n", &[]);
        assert!(e.contains("unknown scene `dam_brake`"), "{e}");
        let e = error("[scene\nkind = 1", &[]);
        assert!(e.contains("invalid TOML") && e.contains("line 1"), "{e}");
        let e = error("[scene]\nkind = \"dam_break\"\n", &["scene.nope=1"]);
        assert!(e.contains("`scene.nope` (set by --set)"), "{e}");
    }

    #[test]
    fn the_heart_physiology_is_read_by_dotted_path_and_range_checked() {
        let text = "[scene]\nkind = \"heart\"\n[heart.circulation]\nemax = 1.15\n";
        let file = load(text, "t", &["heart.rate=120".into()]).expect("valid");
        let SceneKind::Heart(heart) = &file.kind else {
            panic!("heart")
        };
        assert_eq!(heart.rate, 120.0);
        assert_eq!(heart.circulation.emax, 1.15);
        assert_eq!(
            heart.circulation.emin, 0.08,
            "the others keep their defaults"
        );
        let defaults = load("[scene]\nkind = \"heart\"\n", "t", &[]).expect("valid");
        let SceneKind::Heart(heart) = &defaults.kind else {
            panic!("heart")
        };
        assert_eq!(heart.physiology(), sph_heart::Physiology::default());
        let e = error(text, &["heart.circulation.emax=-1"]);
        assert!(
            e.contains("`heart.circulation.emax` = -1 is out of range: allowed 1 ≤ heart.circulation.emax ≤ 3.5 mmHg/mL"),
            "{e}"
        );
        let e = error(
            "[scene]\nkind = \"heart\"\n[heart.electro]\nepsilon = \"fast\"\n",
            &[],
        );
        assert!(
            e.contains("`heart.electro.epsilon` (line 4): invalid type"),
            "{e}"
        );
        let e = error("[scene]\nkind = \"heart\"\n", &["heart.geometry.width=50"]);
        assert!(
            e.contains("`heart.geometry.width` (set by --set): unknown field"),
            "{e}"
        );
    }

    #[test]
    fn method_names_are_the_solver_enums() {
        let file = load(
            "[scene]\nkind = \"dam_break\"\n[fluid]\npreset = \"paper\"\nintegrator = \"velocity_verlet\"\ndensity_kernel = \"wendland_c2\"\npressure_force = \"muller2003\"\n",
            "t",
            &["fluid.wall_model=dummy".into(), "fluid.equation_of_state=linear".into()],
        )
        .expect("valid");
        let f = &file.fluid;
        assert_eq!(f.preset, Some(Preset::Paper));
        assert_eq!(f.integrator, Some(Integrator::VelocityVerlet));
        assert_eq!(f.density_kernel, Some(DensityKernel::WendlandC2));
        assert_eq!(f.pressure_force, Some(PressureForce::Muller2003));
        assert_eq!(f.wall_model, Some(WallModel::Dummy));
        assert_eq!(f.equation_of_state, Some(EquationOfStateKind::Linear));
        // An unknown name: serde's message, with the dotted path and where it is.
        let e = error(
            "[scene]\nkind = \"dam_break\"\n[fluid]\nintegrator = \"euler\"\n",
            &[],
        );
        assert!(
            e.contains("`fluid.integrator` (line 4): unknown variant `euler`, expected `symplectic_euler` or `velocity_verlet`"),
            "{e}"
        );
        let e = error(
            "[scene]\nkind = \"dam_break\"\n",
            &["fluid.density_kernel=cubic"],
        );
        assert!(
            e.contains("`fluid.density_kernel` (set by --set): unknown variant `cubic`, expected `poly6` or `wendland_c2`"),
            "{e}"
        );
        let e = error("[scene]\nkind = \"dam_break\"\n", &["fluid.preset=fast"]);
        assert!(
            e.contains("unknown variant `fast`, expected `water` or `paper`"),
            "{e}"
        );
    }

    #[test]
    fn output_and_scene_choices_are_enums_too() {
        let file = load(
            "[scene]\nkind = \"sloshing\"\ncontainer = \"polygon\"\n[output]\nmode = \"surface\"\ncolor_by = \"vorticity\"\ncolormap = \"grey\"\nparticles = \"csv\"\n",
            "t",
            &[],
        )
        .expect("valid");
        assert_eq!(file.kind.kind(), Kind::Sloshing);
        assert_eq!(file.kind.name(), "sloshing");
        let SceneKind::Sloshing(sloshing) = &file.kind else {
            panic!("sloshing")
        };
        assert_eq!(sloshing.container, ContainerShape::Polygon);
        let out = &file.output;
        assert_eq!(out.mode, DrawMode::Surface);
        assert_eq!(out.color_by, ColorBy::Vorticity);
        assert_eq!(out.colormap, ColormapName::Grey);
        assert_eq!(out.particles, ParticleData::Csv);
        let e = error(
            "[scene]\nkind = \"dam_break\"\n[output]\ncolor_by = \"heat\"\n",
            &[],
        );
        assert!(
            e.contains("`output.color_by` (line 4): unknown variant `heat`, expected one of `speed`, `density`, `pressure`, `vorticity`, `none`"),
            "{e}"
        );
        let e = error(
            "[scene]\nkind = \"sloshing\"\ncontainer = \"square\"\n",
            &[],
        );
        assert!(
            e.contains("`scene.container` (line 3): unknown variant `square`, expected `circle` or `polygon`"),
            "{e}"
        );
        assert_eq!(kinds().len(), 10);
        assert_eq!(kinds()[0], "dam_break");
        let mut field = ColorBy::Speed;
        for name in variant_names::<ColorBy>() {
            assert_eq!(
                super::name(&field),
                *name,
                "next() walks the declaration order"
            );
            field = field.next();
        }
        assert_eq!(field, ColorBy::Speed);
    }
}
