//! `kind = "custom"`: scenes described element by element in the scene file.
//!
//! ```toml
//! [scene]
//! kind = "custom"
//! name = "my_tank"                 # the output directory's default name
//!
//! [[wall]]                         # box, circle, polygon or polyline
//! shape = "box"
//! min = [0, 0]
//! max = [2, 1]
//! solid = "outside"                # the solid side: outside a container
//!
//! [[fluid_block]]                  # box, circle or polygon of liquid
//! shape = "box"
//! min = [0, 0]
//! max = [0.5, 0.6]
//! velocity = [1, 0]
//! ```
//!
//! Every element is read and checked when the file is loaded, so that a bad
//! one gets exit code 2 and a message naming it by its index and field
//! (`wall[2].points`): too few points, a self-crossing outline, a non-finite
//! coordinate, a missing or unreadable CSV/SVG file. [`build`] then lays the
//! particles and refuses a fluid block outside the domain or on a wall's
//! solid side, and an inflow that does not lie in an opening of the walls.
//!
//! File paths (`file = "tank.svg"`) are relative to the scene file; loading
//! rewrites them to absolute paths in the effective scene, so a run
//! directory's `scene.toml` still finds them on `sph resume`.

use std::path::{Path, PathBuf};

use glam::Vec2;
use rayon::prelude::*;
use serde::Deserialize;
use sph_solver::boundary::{FluidSide, Wall, WallMotion};
use sph_solver::scene::IMPACT_ARTIFICIAL_VISCOSITY;
use sph_solver::{Domain, FluidParameters, Inflow, Outflow, Periodic, Scene};
use toml::{Table, Value};

use crate::config::{BoundarySection, Context, Kind, SceneFile, input_error, section};
use crate::expr::Expr;
use crate::fields::{Allowed, NON_NEGATIVE, POSITIVE, Row, Section, Ty, range};

/// The top-level tables of a custom scene (besides the common ones).
pub const SECTIONS: [&str; 5] = ["domain", "wall", "fluid_block", "inflow", "outflow"];

/// The most points an outline may have (its self-crossing check compares
/// every pair of edges).
pub const MAX_POINTS: usize = 20_000;

/// The particle spacing of a custom scene without `fluid.dx` (m).
pub const DEFAULT_SPACING: f32 = 0.02;

/// A wall's `restitution`, `friction` and `no_slip`.
pub const CONTACT: Allowed = range(0.0, 1.0);

/// The pieces each curve of an SVG outline is sampled in: `curve_segments`.
pub const CURVE_SEGMENTS: Allowed = range(1.0, 1000.0);

/// `curve_segments` when absent.
pub const DEFAULT_CURVE_SEGMENTS: u32 = 16;

/// `frequency` of an oscillating wall (Hz).
pub const FREQUENCY: Allowed = NON_NEGATIVE;

/// A custom scene, every element read and checked.
#[derive(Clone, Debug, PartialEq)]
pub struct CustomScene {
    /// The scene file's name, for messages.
    pub source: String,
    /// `scene.name`: the solver scene's name and the default output directory.
    pub name: String,
    /// `scene.expected_speed` (m/s): the largest flow speed, which sets the
    /// default sound speed (10 ×); estimated from the scene when absent.
    pub expected_speed: Option<f32>,
    /// `scene.body_force` (m/s²), added to gravity.
    pub body_force: Vec2,
    /// `[domain]`: corners and periodic axes; the bounding box of the
    /// elements with a margin of 2 dx when the corners are absent.
    pub domain: Option<(Vec2, Vec2)>,
    /// `domain.periodic`.
    pub periodic: Periodic,
    /// `[[wall]]`.
    pub walls: Vec<WallSpec>,
    /// `[[fluid_block]]`.
    pub blocks: Vec<BlockSpec>,
    /// `[[inflow]]`.
    pub inflows: Vec<Inflow>,
    /// `[[outflow]]`.
    pub outflows: Vec<Outflow>,
    /// Where the elements that [`build`] may refuse are in the file
    /// (" (line N)"), by path.
    pub locations: std::collections::BTreeMap<String, String>,
}

/// The outline of a wall or a fluid block.
#[derive(Clone, Debug, PartialEq)]
pub enum Outline {
    /// An axis-aligned box.
    Box {
        /// Lower corner (m).
        min: Vec2,
        /// Upper corner (m).
        max: Vec2,
    },
    /// A circle (a wall: a regular polygon with edges at most `max_edge`).
    Circle {
        /// Centre (m).
        center: Vec2,
        /// Radius (m).
        radius: f32,
        /// Longest edge of a circular wall (m); dx/2 when absent.
        max_edge: Option<f32>,
    },
    /// A polygon (`closed`) or a polyline through points.
    Points {
        /// The points (m).
        points: Vec<Vec2>,
        /// Whether the last point joins the first.
        closed: bool,
    },
}

impl Outline {
    /// The bounding box.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        match self {
            Self::Box { min, max } => (*min, *max),
            Self::Circle { center, radius, .. } => (
                *center - Vec2::splat(*radius),
                *center + Vec2::splat(*radius),
            ),
            Self::Points { points, .. } => bounds(points),
        }
    }
}

fn bounds(points: &[Vec2]) -> (Vec2, Vec2) {
    points.iter().fold(
        (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    )
}

/// A `[[wall]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct WallSpec {
    /// Its outline.
    pub outline: Outline,
    /// The fluid's side (the solid is the other).
    pub side: FluidSide,
    /// Restitution; `[boundary]`'s, else the solver's default, when absent.
    pub restitution: Option<f32>,
    /// Contact friction; as `restitution`.
    pub friction: Option<f32>,
    /// No-slip factor; as `restitution`.
    pub no_slip: Option<f32>,
    /// Its prescribed motion.
    pub motion: WallMotion,
}

impl WallSpec {
    /// The solver's wall at particle spacing `dx`, with `[boundary]` as
    /// the default of the contact fields it does not set.
    pub fn wall(&self, dx: f32, boundary: &BoundarySection) -> Wall {
        let wall = match &self.outline {
            Outline::Box { min, max } => Wall::rectangle(*min, *max, self.side),
            Outline::Circle {
                center,
                radius,
                max_edge,
            } => Wall::circle(*center, *radius, self.side, max_edge.unwrap_or(0.5 * dx)),
            Outline::Points {
                points,
                closed: true,
            } => Wall::polygon(points.clone(), self.side),
            Outline::Points {
                points,
                closed: false,
            } => match self.side {
                FluidSide::Both => Wall::polyline(points.clone()),
                side => Wall::one_sided(points.clone(), side),
            },
        };
        let mut wall = wall.with_motion(self.motion.clone());
        if let Some(e) = self.restitution.or(boundary.restitution) {
            wall.restitution = e;
        }
        if let Some(f) = self.friction.or(boundary.friction) {
            wall.friction = f;
        }
        if let Some(n) = self.no_slip.or(boundary.no_slip) {
            wall.no_slip = n;
        }
        wall
    }

    /// The box the wall sweeps through while it moves.
    fn swept_bounds(&self) -> (Vec2, Vec2) {
        let (lo, hi) = self.outline.bounds();
        match &self.motion {
            WallMotion::Oscillate { amplitude, .. } => (lo - amplitude.abs(), hi + amplitude.abs()),
            WallMotion::Translate {
                velocity,
                start,
                stop,
            } => {
                let shift = *velocity * (stop - start);
                (lo.min(lo + shift), hi.max(hi + shift))
            }
            WallMotion::Rotate {
                center,
                angular_velocity,
                start,
                stop,
            } if *angular_velocity != 0.0 && stop > start => {
                let corners = [lo, hi, Vec2::new(lo.x, hi.y), Vec2::new(hi.x, lo.y)];
                let reach = corners
                    .iter()
                    .map(|c| c.distance(*center))
                    .fold(0.0, f32::max);
                (
                    lo.min(*center - Vec2::splat(reach)),
                    hi.max(*center + Vec2::splat(reach)),
                )
            }
            WallMotion::Table { offsets, .. } => {
                let (a, b) = bounds(offsets);
                (lo.min(lo + a), hi.max(hi + b))
            }
            _ => (lo, hi),
        }
    }
}

/// One component of an initial field: a number or an expression of x, y.
#[derive(Clone, Debug, PartialEq)]
pub enum Component {
    /// A constant.
    Constant(f32),
    /// An expression of the position ([`crate::expr`]).
    Expression(Expr),
}

impl Component {
    fn at(&self, x: Vec2) -> f32 {
        match self {
            Self::Constant(v) => *v,
            Self::Expression(e) => e.eval(f64::from(x.x), f64::from(x.y)) as f32,
        }
    }
}

/// A `[[fluid_block]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockSpec {
    /// Its outline (closed).
    pub outline: Outline,
    /// Initial velocity (m/s), by component.
    pub velocity: [Component; 2],
    /// Displacement of each lattice particle (m), by component.
    pub shift: Option<[Component; 2]>,
    /// Keep only the particles at least dx/2 on the fluid side of every wall
    /// (the liquid filling a container up to a level), instead of refusing
    /// a block that overlaps a wall's solid side.
    pub clip: bool,
}

// --- The scene file's tables -------------------------------------------------

#[derive(Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
struct Header {
    name: Option<String>,
    expected_speed: Option<f32>,
    body_force: Option<[f32; 2]>,
}

#[derive(Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
struct DomainEntry {
    min: Option<[f32; 2]>,
    max: Option<[f32; 2]>,
    periodic: Vec<Axis>,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum Axis {
    X,
    Y,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum WallShape {
    Box,
    Circle,
    Polygon,
    Polyline,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum BlockShape {
    Box,
    Circle,
    Polygon,
}

/// `wall[k].solid`: where the solid is.
#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum Solid {
    /// Outside a closed wall: a container.
    Outside,
    /// Inside a closed wall: an obstacle.
    Inside,
    /// Left of an open wall, walking from its first point to its last.
    Left,
    /// Right of an open wall.
    Right,
    /// Neither side of an open wall: a thin plate with fluid on both sides.
    None,
}

/// The outline fields shared by walls and blocks.
struct Geometry {
    min: Option<[f32; 2]>,
    max: Option<[f32; 2]>,
    center: Option<[f32; 2]>,
    radius: Option<f32>,
    points: Option<Vec<[f32; 2]>>,
    file: Option<String>,
    scale: Option<f32>,
    offset: Option<[f32; 2]>,
    curve_segments: Option<u32>,
    path_id: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WallEntry {
    shape: WallShape,
    #[serde(default)]
    min: Option<[f32; 2]>,
    #[serde(default)]
    max: Option<[f32; 2]>,
    #[serde(default)]
    center: Option<[f32; 2]>,
    #[serde(default)]
    radius: Option<f32>,
    #[serde(default)]
    max_edge: Option<f32>,
    #[serde(default)]
    points: Option<Vec<[f32; 2]>>,
    #[serde(default)]
    file: Option<String>,
    #[serde(default)]
    scale: Option<f32>,
    #[serde(default)]
    offset: Option<[f32; 2]>,
    #[serde(default)]
    curve_segments: Option<u32>,
    #[serde(default)]
    path_id: Option<String>,
    #[serde(default)]
    solid: Option<Solid>,
    #[serde(default)]
    restitution: Option<f32>,
    #[serde(default)]
    friction: Option<f32>,
    #[serde(default)]
    no_slip: Option<f32>,
    #[serde(default)]
    motion: Option<Value>,
}

/// `wall[k].motion.law`; the rest of the motion table is that law's entry.
#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum Law {
    Oscillate,
    Translate,
    Slide,
    Rotate,
    Table,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OscillateEntry {
    amplitude: [f32; 2],
    frequency: f32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TranslateEntry {
    velocity: [f32; 2],
    #[serde(default)]
    start: f32,
    stop: f32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SlideEntry {
    velocity: [f32; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotateEntry {
    center: [f32; 2],
    angular_velocity: f32,
    #[serde(default)]
    start: f32,
    #[serde(default)]
    stop: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TableEntry {
    #[serde(default)]
    times: Option<Vec<f32>>,
    #[serde(default)]
    offsets: Option<Vec<[f32; 2]>>,
    #[serde(default)]
    file: Option<String>,
}

/// A motion table read by its law.
enum MotionEntry {
    Oscillate(OscillateEntry),
    Translate(TranslateEntry),
    Slide(SlideEntry),
    Rotate(RotateEntry),
    Table(TableEntry),
}

/// Reads `wall[k].motion` (at `path`): its `law`, then the rest as that law's fields.
fn motion_entry(value: &Value, path: &str, context: &Context<'_>) -> anyhow::Result<MotionEntry> {
    let laws = || {
        sph_solver::variant_names::<Law>()
            .iter()
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let Value::Table(table) = value else {
        return Err(context.error(
            path,
            format!(
                "expected an inline table `{{ law = …, … }}`, found {}",
                value.type_str()
            ),
        ));
    };
    let mut rest = table.clone();
    let law_path = format!("{path}.law");
    let law = match rest.remove("law") {
        None => {
            return Err(context.error(path, format!("missing `law`: one of {}", laws())));
        }
        Some(law @ Value::String(_)) => Law::deserialize(law).map_err(|e| {
            let message = e.to_string();
            context.error(&law_path, message.trim_end())
        })?,
        Some(other) => {
            return Err(context.error(
                &law_path,
                format!(
                    "expected a string, one of {}; found {}",
                    laws(),
                    other.type_str()
                ),
            ));
        }
    };
    let rest = Value::Table(rest);
    let rest = Some(&rest);
    Ok(match law {
        Law::Oscillate => MotionEntry::Oscillate(section(rest, path, context)?),
        Law::Translate => MotionEntry::Translate(section(rest, path, context)?),
        Law::Slide => MotionEntry::Slide(section(rest, path, context)?),
        Law::Rotate => MotionEntry::Rotate(section(rest, path, context)?),
        Law::Table => MotionEntry::Table(section(rest, path, context)?),
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BlockEntry {
    shape: BlockShape,
    #[serde(default)]
    min: Option<[f32; 2]>,
    #[serde(default)]
    max: Option<[f32; 2]>,
    #[serde(default)]
    center: Option<[f32; 2]>,
    #[serde(default)]
    radius: Option<f32>,
    #[serde(default)]
    points: Option<Vec<[f32; 2]>>,
    #[serde(default)]
    file: Option<String>,
    #[serde(default)]
    scale: Option<f32>,
    #[serde(default)]
    offset: Option<[f32; 2]>,
    #[serde(default)]
    curve_segments: Option<u32>,
    #[serde(default)]
    path_id: Option<String>,
    #[serde(default)]
    velocity: Option<[Value; 2]>,
    #[serde(default)]
    shift: Option<[Value; 2]>,
    #[serde(default)]
    clip: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InflowEntry {
    start: [f32; 2],
    end: [f32; 2],
    velocity: [f32; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OutflowEntry {
    min: [f32; 2],
    max: [f32; 2],
}

// --- The listing of `sph fields` ---------------------------------------------

/// `"a" / "b"` for the names serde takes for `T`.
fn names_of<T: serde::de::DeserializeOwned>() -> String {
    Allowed::Names(sph_solver::variant_names::<T>).short()
}

/// The outline fields of a wall or a fluid block (`prefix`: `wall[]`,
/// `fluid_block[]`), as [`outline`] reads and checks them; `points_shapes`
/// names the shapes drawn through points.
fn outline_rows(prefix: &str, points_shapes: &str, wall: bool) -> Vec<Row> {
    let path = |key: &str| format!("{prefix}.{key}");
    let point = "[x, y], finite";
    let mut rows = vec![
        Row::said(path("min"), "m", Ty::Pair, "(required)", point).of("box"),
        Row::said(
            path("max"),
            "m",
            Ty::Pair,
            "(required)",
            "[x, y], finite; > min on both axes",
        )
        .of("box"),
        Row::said(path("center"), "m", Ty::Pair, "(required)", point).of("circle"),
        Row::new(path("radius"), "m", Ty::F32, "(required)", POSITIVE).of("circle"),
    ];
    if wall {
        rows.push(
            Row::new(path("max_edge"), "m", Ty::F32, "dx/2", POSITIVE)
                .of("circle")
                .note(format!(
                    "the circle is a regular polygon of at most {MAX_POINTS} edges this long"
                )),
        );
    }
    let needed = if wall {
        "at least 3 (a polygon) or 2 (a polyline)"
    } else {
        "at least 3"
    };
    rows.extend([
        Row::said(
            path("points"),
            "m",
            Ty::List,
            "(required, or `file`)",
            format!(
                "[[x, y], …], finite: {needed}, at most {MAX_POINTS}; no edge of zero length; not crossing itself"
            ),
        )
        .of(points_shapes),
        Row::said(
            path("file"),
            "",
            Ty::Text,
            "(or `points`)",
            "a `.csv` of x, y rows or an `.svg` with a `<path>`, relative to the scene file; not with `points`",
        )
        .of(points_shapes),
        Row::new(path("scale"), "", Ty::F32, "1", POSITIVE)
            .of(points_shapes)
            .note("a point (x, y) is placed at offset + scale (x, y); SVG: (x, −y)"),
        Row::said(path("offset"), "m", Ty::Pair, "[0, 0]", point).of(points_shapes),
        Row::new(
            path("curve_segments"),
            "",
            Ty::Int,
            DEFAULT_CURVE_SEGMENTS.to_string(),
            CURVE_SEGMENTS,
        )
        .of(points_shapes)
        .note("pieces per SVG curve"),
        Row::said(
            path("path_id"),
            "",
            Ty::Text,
            "the first `<path>`",
            "the `id` of the SVG `<path>` to read",
        )
        .of(points_shapes),
    ]);
    rows
}

/// A custom scene's tables for `sph fields`, from the constants and names
/// the reader checks with: `[scene]`, `[domain]`, `[[wall]]` and its
/// `motion`, `[[fluid_block]]`, `[[inflow]]` and `[[outflow]]`.
pub(crate) fn listing() -> Vec<Section> {
    let kind = Some(Kind::Custom);
    let point = "[x, y], finite";
    let section = |title: &str, rows: Vec<Row>| Section {
        kind,
        title: title.into(),
        rows,
    };
    let scene = vec![
        Row::said(
            "scene.name",
            "",
            Ty::Text,
            "custom",
            "letters, digits, `_`, `-` (the output directory `out/<name>/`)",
        )
        .of("custom"),
        Row::new(
            "scene.expected_speed",
            "m/s",
            Ty::F32,
            "estimated (docs/custom_scenes.md)",
            POSITIVE,
        )
        .of("custom")
        .note("the largest flow speed; the default sound speed is 10 × it"),
        Row::said(
            "scene.body_force",
            "m/s²",
            Ty::Pair,
            "[0, 0]",
            "[x, y], finite; added to gravity",
        )
        .of("custom"),
    ];
    let domain = vec![
        Row::said(
            "domain.min",
            "m",
            Ty::Pair,
            "the elements' box − 2 dx",
            "[x, y], finite; with `max`",
        ),
        Row::said(
            "domain.max",
            "m",
            Ty::Pair,
            "the elements' box + 2 dx",
            "[x, y], finite; > min on both axes; with `min`",
        ),
        Row::said(
            "domain.periodic",
            "",
            Ty::List,
            "[]",
            format!(
                "a list of {} (then `min` and `max` are needed: one period)",
                names_of::<Axis>()
            ),
        ),
    ];
    let defaults = Wall::rectangle(Vec2::ZERO, Vec2::ONE, FluidSide::Inside);
    let contact = |key: &str, value: f32| {
        Row::new(
            format!("wall[].{key}"),
            "",
            Ty::F32,
            format!("`[boundary]`'s, else {value}"),
            CONTACT,
        )
    };
    let mut wall = vec![
        Row::new(
            "wall[].shape",
            "",
            Ty::Name,
            "(required)",
            Allowed::Names(sph_solver::variant_names::<WallShape>),
        )
        .note("polyline: open, the others closed"),
    ];
    wall.extend(outline_rows("wall[]", "polygon, polyline", true));
    wall.extend([
        Row::new(
            "wall[].solid",
            "",
            Ty::Name,
            "outside (closed), none (open)",
            Allowed::Names(sph_solver::variant_names::<Solid>),
        )
        .note("closed: outside (a container) or inside (an obstacle); open: left or right (walking from the first point) or none (a plate)"),
        contact("restitution", defaults.restitution),
        contact("friction", defaults.friction),
        contact("no_slip", defaults.no_slip),
        Row::said(
            "wall[].motion",
            "",
            Ty::Text,
            "none (standing still)",
            "an inline table: `law` and that law's fields",
        ),
    ]);
    let law = |law: &str, key: &str, unit: &str, ty: Ty, default: &str, note: &str| {
        Row::said(format!("wall[].motion.{key}"), unit, ty, default, note).of(law)
    };
    let motion = vec![
        Row::new(
            "wall[].motion.law",
            "",
            Ty::Name,
            "(required)",
            Allowed::Names(sph_solver::variant_names::<Law>),
        ),
        law(
            "oscillate",
            "amplitude",
            "m",
            Ty::Pair,
            "(required)",
            "[x, y], finite; moves by A sin(2π f t)",
        ),
        Row::new(
            "wall[].motion.frequency",
            "Hz",
            Ty::F32,
            "(required)",
            FREQUENCY,
        )
        .of("oscillate"),
        law(
            "translate",
            "velocity",
            "m/s",
            Ty::Pair,
            "(required)",
            point,
        ),
        law("translate", "start", "s", Ty::F32, "0", "finite"),
        law(
            "translate",
            "stop",
            "s",
            Ty::F32,
            "(required)",
            "finite, ≥ start",
        ),
        law(
            "slide",
            "velocity",
            "m/s",
            Ty::Pair,
            "(required)",
            "[x, y], finite; the surface moves along itself, the wall stays",
        ),
        law("rotate", "center", "m", Ty::Pair, "(required)", point),
        law(
            "rotate",
            "angular_velocity",
            "rad/s",
            Ty::F32,
            "(required)",
            "finite; counter-clockwise",
        ),
        law("rotate", "start", "s", Ty::F32, "0", "finite"),
        law("rotate", "stop", "s", Ty::F32, "never", "finite, ≥ start"),
        law(
            "table",
            "times",
            "s",
            Ty::List,
            "(with `offsets`, or `file`)",
            "finite, strictly increasing",
        ),
        law(
            "table",
            "offsets",
            "m",
            Ty::List,
            "(with `times`)",
            "[[x, y], …], finite, one per time; linear in between",
        ),
        law(
            "table",
            "file",
            "",
            Ty::Text,
            "(or `times` and `offsets`)",
            "a CSV of t, x, y rows, relative to the scene file",
        ),
    ];
    let expression = "numbers or expressions of x, y in quotes (docs/custom_scenes.md)";
    let mut block = vec![Row::new(
        "fluid_block[].shape",
        "",
        Ty::Name,
        "(required)",
        Allowed::Names(sph_solver::variant_names::<BlockShape>),
    )];
    block.extend(outline_rows("fluid_block[]", "polygon", false));
    block.extend([
        Row::said(
            "fluid_block[].velocity",
            "m/s",
            Ty::Pair,
            "[0, 0]",
            format!("[vx, vy], {expression}"),
        ),
        Row::said(
            "fluid_block[].shift",
            "m",
            Ty::Pair,
            "none",
            format!("[sx, sy], {expression}: each particle's displacement"),
        ),
        Row::said(
            "fluid_block[].clip",
            "",
            Ty::Bool,
            "false",
            "true/false; true keeps only the particles at least dx/2 on the fluid side of every wall",
        ),
    ]);
    let openings = vec![
        Row::said(
            "inflow[].start",
            "m",
            Ty::Pair,
            "(required)",
            "[x, y], finite; the segment in an opening of the walls, in the domain",
        ),
        Row::said(
            "inflow[].end",
            "m",
            Ty::Pair,
            "(required)",
            "[x, y], finite; ≠ start",
        ),
        Row::said(
            "inflow[].velocity",
            "m/s",
            Ty::Pair,
            "(required)",
            "[x, y], finite; crossing the segment",
        ),
        Row::said("outflow[].min", "m", Ty::Pair, "(required)", point),
        Row::said(
            "outflow[].max",
            "m",
            Ty::Pair,
            "(required)",
            "[x, y], finite; > min on both axes",
        ),
    ];
    vec![
        section(
            "`[scene]` of `kind = \"custom\"`: a scene element by element (docs/custom_scenes.md)",
            scene,
        ),
        section("`[domain]` (custom)", domain),
        section("`[[wall]]` (custom), one table per wall", wall),
        section("`wall[].motion` (custom): `law` and its fields", motion),
        section(
            "`[[fluid_block]]` (custom), one table per block; a scene needs a block or an inflow",
            block,
        ),
        section(
            "`[[inflow]]`, `[[outflow]]` (custom), one table each",
            openings,
        ),
    ]
}

// --- Reading -----------------------------------------------------------------

/// The entries of the array of tables `name` (`[[wall]]`), each with its path.
fn entries<'a>(
    table: &'a Table,
    name: &str,
    context: &Context<'_>,
) -> anyhow::Result<Vec<(String, &'a Value)>> {
    match table.get(name) {
        None => Ok(Vec::new()),
        Some(Value::Array(items)) => Ok(items
            .iter()
            .enumerate()
            .map(|(k, item)| (format!("{name}[{k}]"), item))
            .collect()),
        Some(other) => Err(context.error(
            name,
            format!(
                "expected an array of tables (`[[{name}]]`), found {}",
                other.type_str()
            ),
        )),
    }
}

/// Reads and checks the custom scene: `scene` is the `[scene]` table
/// without `kind`, `table` the whole file.
pub(crate) fn parse(
    table: &Table,
    scene: &Value,
    context: &Context<'_>,
) -> anyhow::Result<CustomScene> {
    let header: Header = section(Some(scene), "scene", context)?;
    let name = header.name.unwrap_or_else(|| "custom".into());
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(context.error(
            "scene.name",
            format!("`{name}` is not a plain name: allowed letters, digits, `_` and `-`"),
        ));
    }
    if let Some(speed) = header.expected_speed {
        admitted(
            speed,
            Ty::F32,
            POSITIVE,
            "m/s",
            "scene.expected_speed",
            context,
        )?;
    }
    let body_force = point(
        header.body_force.unwrap_or_default(),
        "scene.body_force",
        context,
    )?;

    let domain: DomainEntry = section(table.get("domain"), "domain", context)?;
    let periodic = Periodic {
        x: domain.periodic.contains(&Axis::X),
        y: domain.periodic.contains(&Axis::Y),
    };
    let corners = match (domain.min, domain.max) {
        (Some(min), Some(max)) => {
            let min = point(min, "domain.min", context)?;
            let max = point(max, "domain.max", context)?;
            if !min.cmplt(max).all() {
                return Err(context.error(
                    "domain.max",
                    format!("{max} must exceed `domain.min` = {min} on both axes"),
                ));
            }
            Some((min, max))
        }
        (None, None) if periodic.x || periodic.y => {
            return Err(context.error(
                "domain.periodic",
                "a periodic axis needs the domain's `min` and `max` (one period long)",
            ));
        }
        (None, None) => None,
        (Some(_), None) => {
            return Err(context.error(
                "domain.max",
                "missing: give both `min` and `max`, or neither",
            ));
        }
        (None, Some(_)) => {
            return Err(context.error(
                "domain.min",
                "missing: give both `min` and `max`, or neither",
            ));
        }
    };

    let mut walls = Vec::new();
    for (path, value) in entries(table, "wall", context)? {
        let entry: WallEntry = section(Some(value), &path, context)?;
        walls.push(wall(entry, &path, context)?);
    }
    let mut blocks = Vec::new();
    for (path, value) in entries(table, "fluid_block", context)? {
        let entry: BlockEntry = section(Some(value), &path, context)?;
        blocks.push(block(entry, &path, context)?);
    }
    let mut inflows = Vec::new();
    for (path, value) in entries(table, "inflow", context)? {
        let entry: InflowEntry = section(Some(value), &path, context)?;
        let start = point(entry.start, &format!("{path}.start"), context)?;
        let end = point(entry.end, &format!("{path}.end"), context)?;
        let velocity = point(entry.velocity, &format!("{path}.velocity"), context)?;
        if start.distance(end) <= 0.0 {
            return Err(context.error(
                &format!("{path}.end"),
                format!("{end} equals `start`: an inflow needs a segment of positive length"),
            ));
        }
        let normal = (end - start).perp().normalize();
        if velocity.dot(normal).abs() <= 1e-6 * velocity.length() || velocity == Vec2::ZERO {
            return Err(context.error(
                &format!("{path}.velocity"),
                format!(
                    "{velocity} does not cross the segment {start}–{end}: allowed a velocity with a component across it"
                ),
            ));
        }
        inflows.push(Inflow::new(start, end, velocity));
    }
    let mut outflows = Vec::new();
    for (path, value) in entries(table, "outflow", context)? {
        let entry: OutflowEntry = section(Some(value), &path, context)?;
        let min = point(entry.min, &format!("{path}.min"), context)?;
        let max = point(entry.max, &format!("{path}.max"), context)?;
        if !min.cmplt(max).all() {
            return Err(context.error(
                &format!("{path}.max"),
                format!("{max} must exceed `min` = {min} on both axes"),
            ));
        }
        outflows.push(Outflow::new(min, max));
    }
    if blocks.is_empty() && inflows.is_empty() {
        return Err(context.error(
            "fluid_block",
            "a custom scene needs at least one `[[fluid_block]]` or `[[inflow]]`",
        ));
    }
    let mut locations = std::collections::BTreeMap::new();
    for path in (0..blocks.len())
        .flat_map(|j| ["", ".velocity", ".shift"].map(|field| format!("fluid_block[{j}]{field}")))
        .chain((0..inflows.len()).map(|i| format!("inflow[{i}].start")))
    {
        let location = context.location(&path);
        locations.insert(path, location);
    }
    Ok(CustomScene {
        locations,
        source: context.source.to_string(),
        name,
        expected_speed: header.expected_speed,
        body_force,
        domain: corners,
        periodic,
        walls,
        blocks,
        inflows,
        outflows,
    })
}

/// A finite point.
fn point(p: [f32; 2], path: &str, context: &Context<'_>) -> anyhow::Result<Vec2> {
    let v = Vec2::from(p);
    if v.is_finite() {
        Ok(v)
    } else {
        Err(context.error(
            path,
            format!("[{}, {}] is not finite: allowed finite numbers", p[0], p[1]),
        ))
    }
}

/// `value` (a `ty`) if `allowed` admits it, else an error naming `path`,
/// the value and what is allowed (in `unit`).
fn admitted<T: Copy + Into<f64> + std::fmt::Display>(
    value: T,
    ty: Ty,
    allowed: Allowed,
    unit: &str,
    path: &str,
    context: &Context<'_>,
) -> anyhow::Result<T> {
    if allowed.admits(ty, value.into()) {
        return Ok(value);
    }
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    Err(context.error(
        path,
        format!(
            "{value} is out of range: allowed {}{unit}",
            allowed.describe(path)
        ),
    ))
}

fn required<T>(
    value: Option<T>,
    path: &str,
    what: &str,
    context: &Context<'_>,
) -> anyhow::Result<T> {
    value.ok_or_else(|| context.error(path, format!("missing: {what}")))
}

/// The outline of a wall or a block from its fields.
fn outline(
    shape: &str,
    g: Geometry,
    closed: bool,
    path: &str,
    context: &Context<'_>,
) -> anyhow::Result<Outline> {
    let field = |name: &str| format!("{path}.{name}");
    match shape {
        "box" => {
            let min = required(g.min, &field("min"), "a box needs `min` and `max`", context)?;
            let max = required(g.max, &field("max"), "a box needs `min` and `max`", context)?;
            let min = point(min, &field("min"), context)?;
            let max = point(max, &field("max"), context)?;
            if !min.cmplt(max).all() {
                return Err(context.error(
                    &field("max"),
                    format!("{max} must exceed `min` = {min} on both axes"),
                ));
            }
            Ok(Outline::Box { min, max })
        }
        "circle" => {
            let center = required(
                g.center,
                &field("center"),
                "a circle needs `center` and `radius`",
                context,
            )?;
            let radius = required(
                g.radius,
                &field("radius"),
                "a circle needs `center` and `radius`",
                context,
            )?;
            Ok(Outline::Circle {
                center: point(center, &field("center"), context)?,
                radius: admitted(radius, Ty::F32, POSITIVE, "m", &field("radius"), context)?,
                max_edge: None,
            })
        }
        _ => {
            let scale = admitted(
                g.scale.unwrap_or(1.0),
                Ty::F32,
                POSITIVE,
                "",
                &field("scale"),
                context,
            )?;
            let segments = admitted(
                g.curve_segments.unwrap_or(DEFAULT_CURVE_SEGMENTS),
                Ty::Int,
                CURVE_SEGMENTS,
                "",
                &field("curve_segments"),
                context,
            )? as usize;
            let points = match (g.points, g.file) {
                (Some(points), None) => {
                    let mut out = Vec::with_capacity(points.len());
                    for (k, p) in points.iter().enumerate() {
                        let v = Vec2::from(*p);
                        if !v.is_finite() {
                            return Err(context.error(
                                &field("points"),
                                format!(
                                    "point {k} = [{}, {}] is not finite: allowed finite numbers",
                                    p[0], p[1]
                                ),
                            ));
                        }
                        out.push(v);
                    }
                    let offset = Vec2::from(g.offset.unwrap_or_default());
                    out.iter().map(|p| *p * scale + offset).collect::<Vec<_>>()
                }
                (None, Some(file)) => {
                    let offset = point(g.offset.unwrap_or_default(), &field("offset"), context)?;
                    let mut points = read_outline(
                        Path::new(&file),
                        g.path_id.as_deref(),
                        segments,
                        &field("file"),
                        context,
                    )?;
                    for p in &mut points {
                        *p = *p * scale + offset;
                    }
                    // Files may repeat a point (a curve's end, the closing point).
                    points.dedup();
                    if closed && points.len() > 1 && points.first() == points.last() {
                        points.pop();
                    }
                    points
                }
                (Some(_), Some(_)) => {
                    return Err(context.error(&field("file"), "give `points` or `file`, not both"));
                }
                (None, None) => {
                    return Err(context.error(
                        &field("points"),
                        format!(
                            "missing: a {shape} needs `points` (inline) or `file` (CSV or SVG)"
                        ),
                    ));
                }
            };
            let what = if closed { "polygon" } else { "polyline" };
            if points.len() > MAX_POINTS {
                return Err(context.error(
                    &field("points"),
                    format!(
                        "{} points: a {what} has at most {MAX_POINTS} (fewer `curve_segments` for an SVG)",
                        points.len()
                    ),
                ));
            }
            let needed = if closed { 3 } else { 2 };
            if points.len() < needed {
                return Err(context.error(
                    &field("points"),
                    format!("{} points: a {what} needs at least {needed}", points.len()),
                ));
            }
            if let Some(k) = points.iter().position(|p| !p.is_finite()) {
                return Err(context.error(
                    &field("points"),
                    format!("point {k} = {} is not finite", points[k]),
                ));
            }
            let edges = if closed {
                points.len()
            } else {
                points.len() - 1
            };
            for e in 0..edges {
                let (a, b) = (points[e], points[(e + 1) % points.len()]);
                if a == b {
                    return Err(context.error(
                        &field("points"),
                        format!(
                            "points {e} and {} are the same point {a}: a {what}'s edges need a positive length",
                            (e + 1) % points.len()
                        ),
                    ));
                }
            }
            if let Some((e, f, at)) = self_crossing(&points, closed) {
                return Err(context.error(
                    &field("points"),
                    format!(
                        "the {what} crosses itself: edge {e} (points {e}–{}) meets edge {f} (points {f}–{}) near {at}",
                        (e + 1) % points.len(),
                        (f + 1) % points.len()
                    ),
                ));
            }
            Ok(Outline::Points { points, closed })
        }
    }
}

/// The first pair of non-adjacent edges that meet, with where.
fn self_crossing(points: &[Vec2], closed: bool) -> Option<(usize, usize, Vec2)> {
    let n = points.len();
    let edges = if closed { n } else { n - 1 };
    let edge = |e: usize| (points[e], points[(e + 1) % n]);
    for e in 0..edges {
        for f in e + 1..edges {
            let adjacent = f == e + 1 || (closed && e == 0 && f == n - 1);
            let (a, b) = edge(e);
            let (c, d) = edge(f);
            if adjacent {
                // Adjacent edges share a point; they overlap only if they fold back.
                let shared = if f == e + 1 { b } else { a };
                let (u, v) = if f == e + 1 {
                    (a - b, d - c)
                } else {
                    (b - a, c - d)
                };
                if u.perp_dot(v).abs() <= 1e-6 * u.length() * v.length() && u.dot(v) > 0.0 {
                    return Some((e, f, shared));
                }
                continue;
            }
            if segment_distance(a, b, c, d) <= 0.0 {
                return Some((e, f, a.lerp(b, 0.5)));
            }
        }
    }
    None
}

/// The first edges of two different walls that lie on top of each other at
/// their rest positions: parallel (within 1e-3 rad), less than dx/4 apart,
/// and overlapping along their length by more than dx/2. Returns the walls,
/// the edges and where the overlap starts and ends.
fn coincident_edges(walls: &[Wall], dx: f32) -> Option<(usize, usize, usize, usize, Vec2, Vec2)> {
    let edges = |w: &Wall| -> Vec<(Vec2, Vec2)> {
        let v = w.rest_vertices();
        let n = v.len();
        let count = if w.is_closed() {
            n
        } else {
            n.saturating_sub(1)
        };
        (0..count).map(|e| (v[e], v[(e + 1) % n])).collect()
    };
    let all: Vec<Vec<(Vec2, Vec2)>> = walls.iter().map(edges).collect();
    for (i, a_edges) in all.iter().enumerate() {
        for (j, b_edges) in all.iter().enumerate().skip(i + 1) {
            for (e, &(a, b)) in a_edges.iter().enumerate() {
                let length = a.distance(b);
                if length <= 0.0 {
                    continue;
                }
                let t = (b - a) / length;
                for (f, &(c, d)) in b_edges.iter().enumerate() {
                    let other = c.distance(d);
                    if other <= 0.0 || t.perp_dot((d - c) / other).abs() > 1e-3 {
                        continue;
                    }
                    // Both ends of c–d within dx/4 of the line through a–b.
                    if t.perp_dot(c - a).abs() >= 0.25 * dx || t.perp_dot(d - a).abs() >= 0.25 * dx
                    {
                        continue;
                    }
                    let (u, w) = (t.dot(c - a), t.dot(d - a));
                    let (lo, hi) = (u.min(w).max(0.0), u.max(w).min(length));
                    if hi - lo > 0.5 * dx {
                        return Some((i, e, j, f, a + lo * t, a + hi * t));
                    }
                }
            }
        }
    }
    None
}

/// The distance between segments a–b and c–d (0 if they cross or touch).
fn segment_distance(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> f32 {
    let orient = |p: Vec2, q: Vec2, r: Vec2| (q - p).perp_dot(r - p);
    let (o1, o2, o3, o4) = (
        orient(a, b, c),
        orient(a, b, d),
        orient(c, d, a),
        orient(c, d, b),
    );
    if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
        return 0.0;
    }
    let to_segment = |p: Vec2, s: Vec2, t: Vec2| {
        let st = t - s;
        let along = ((p - s).dot(st) / st.length_squared()).clamp(0.0, 1.0);
        p.distance(s + along * st)
    };
    to_segment(a, c, d)
        .min(to_segment(b, c, d))
        .min(to_segment(c, a, b))
        .min(to_segment(d, a, b))
}

fn wall(entry: WallEntry, path: &str, context: &Context<'_>) -> anyhow::Result<WallSpec> {
    let field = |name: &str| format!("{path}.{name}");
    let (shape, closed) = match entry.shape {
        WallShape::Box => ("box", true),
        WallShape::Circle => ("circle", true),
        WallShape::Polygon => ("polygon", true),
        WallShape::Polyline => ("polyline", false),
    };
    let geometry = Geometry {
        min: entry.min,
        max: entry.max,
        center: entry.center,
        radius: entry.radius,
        points: entry.points,
        file: entry.file,
        scale: entry.scale,
        offset: entry.offset,
        curve_segments: entry.curve_segments,
        path_id: entry.path_id,
    };
    let mut outline = outline(shape, geometry, closed, path, context)?;
    if let (
        Outline::Circle {
            max_edge, radius, ..
        },
        Some(edge),
    ) = (&mut outline, entry.max_edge)
    {
        let edge = admitted(edge, Ty::F32, POSITIVE, "m", &field("max_edge"), context)?;
        if std::f32::consts::TAU * *radius / edge > MAX_POINTS as f32 {
            return Err(context.error(
                &field("max_edge"),
                format!(
                    "{edge} m gives a circle of radius {radius} m more than {MAX_POINTS} edges: allowed ≥ {} m",
                    std::f32::consts::TAU * *radius / MAX_POINTS as f32
                ),
            ));
        }
        *max_edge = Some(edge);
    }
    let solid = entry
        .solid
        .unwrap_or(if closed { Solid::Outside } else { Solid::None });
    let side = match (closed, solid) {
        (true, Solid::Outside) => FluidSide::Inside,
        (true, Solid::Inside) => FluidSide::Outside,
        (false, Solid::Left) => FluidSide::Right,
        (false, Solid::Right) => FluidSide::Left,
        (false, Solid::None) => FluidSide::Both,
        (true, _) => {
            return Err(context.error(
                &field("solid"),
                format!(
                    "a closed {shape} is solid `outside` (a container) or `inside` (an obstacle)"
                ),
            ));
        }
        (false, _) => {
            return Err(context.error(
                &field("solid"),
                "an open polyline is solid on its `left` or `right` (walking from its first point to its last) or `none` (a thin plate)",
            ));
        }
    };
    for (name, value) in [
        ("restitution", entry.restitution),
        ("friction", entry.friction),
        ("no_slip", entry.no_slip),
    ] {
        if let Some(v) = value {
            admitted(v, Ty::F32, CONTACT, "", &field(name), context)?;
        }
    }
    let motion = match &entry.motion {
        None => WallMotion::Static,
        Some(motion) => {
            let entry = motion_entry(motion, &field("motion"), context)?;
            wall_motion(entry, &field("motion"), context)?
        }
    };
    Ok(WallSpec {
        outline,
        side,
        restitution: entry.restitution,
        friction: entry.friction,
        no_slip: entry.no_slip,
        motion,
    })
}

fn finite(value: f32, path: &str, context: &Context<'_>) -> anyhow::Result<f32> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(context.error(
            path,
            format!("{value} is not finite: allowed a finite number"),
        ))
    }
}

fn wall_motion(
    entry: MotionEntry,
    path: &str,
    context: &Context<'_>,
) -> anyhow::Result<WallMotion> {
    let field = |name: &str| format!("{path}.{name}");
    let window = |start: f32, stop: f32| -> anyhow::Result<()> {
        finite(start, &field("start"), context)?;
        finite(stop, &field("stop"), context)?;
        if start > stop {
            return Err(context.error(
                &field("stop"),
                format!("{stop} is before `start` = {start}: allowed start ≤ stop"),
            ));
        }
        Ok(())
    };
    Ok(match entry {
        MotionEntry::Oscillate(OscillateEntry {
            amplitude,
            frequency,
        }) => {
            let amplitude = point(amplitude, &field("amplitude"), context)?;
            admitted(
                frequency,
                Ty::F32,
                FREQUENCY,
                "Hz",
                &field("frequency"),
                context,
            )?;
            WallMotion::Oscillate {
                amplitude,
                frequency,
            }
        }
        MotionEntry::Translate(TranslateEntry {
            velocity,
            start,
            stop,
        }) => {
            let velocity = point(velocity, &field("velocity"), context)?;
            window(start, stop)?;
            WallMotion::Translate {
                velocity,
                start,
                stop,
            }
        }
        MotionEntry::Slide(SlideEntry { velocity }) => WallMotion::Slide {
            velocity: point(velocity, &field("velocity"), context)?,
        },
        MotionEntry::Rotate(RotateEntry {
            center,
            angular_velocity,
            start,
            stop,
        }) => {
            let stop = stop.unwrap_or(f32::MAX);
            window(start, stop)?;
            WallMotion::Rotate {
                center: point(center, &field("center"), context)?,
                angular_velocity: finite(angular_velocity, &field("angular_velocity"), context)?,
                start,
                stop,
            }
        }
        MotionEntry::Table(TableEntry {
            times,
            offsets,
            file,
        }) => {
            let rows: Vec<(f32, Vec2)> = match (times, offsets, file) {
                (Some(times), Some(offsets), None) => {
                    if times.len() != offsets.len() {
                        return Err(context.error(
                            &field("offsets"),
                            format!(
                                "{} offsets for {} times: allowed one offset per time",
                                offsets.len(),
                                times.len()
                            ),
                        ));
                    }
                    times
                        .into_iter()
                        .zip(offsets)
                        .map(|(t, x)| (t, Vec2::from(x)))
                        .collect()
                }
                (None, None, Some(file)) => read_csv(Path::new(&file), 3, &field("file"), context)?
                    .into_iter()
                    .map(|row| (row[0], Vec2::new(row[1], row[2])))
                    .collect(),
                _ => {
                    return Err(context.error(
                        &field("times"),
                        "a table needs `times` and `offsets`, or a CSV `file` of `t, x, y` rows",
                    ));
                }
            };
            if rows.is_empty() {
                return Err(context.error(&field("times"), "the table is empty"));
            }
            if let Some(k) = rows
                .iter()
                .position(|(t, x)| !(t.is_finite() && x.is_finite()))
            {
                return Err(context.error(
                    &field("times"),
                    format!("row {k} ({}, {}) is not finite", rows[k].0, rows[k].1),
                ));
            }
            if let Some(k) = rows.windows(2).position(|w| w[0].0 >= w[1].0) {
                return Err(context.error(
                    &field("times"),
                    format!(
                        "time {} = {} does not follow {}: allowed strictly increasing times",
                        k + 1,
                        rows[k + 1].0,
                        rows[k].0
                    ),
                ));
            }
            WallMotion::table(&rows)
        }
    })
}

fn component(value: &Value, path: &str, context: &Context<'_>) -> anyhow::Result<Component> {
    match value {
        Value::Float(v) => Ok(Component::Constant(finite(*v as f32, path, context)?)),
        Value::Integer(v) => Ok(Component::Constant(*v as f32)),
        Value::String(text) => Expr::parse(text)
            .map(Component::Expression)
            .map_err(|e| context.error(path, format!("`{text}`: {e}"))),
        other => Err(context.error(
            path,
            format!(
                "expected a number or an expression of x and y in quotes, found {}",
                other.type_str()
            ),
        )),
    }
}

fn block(entry: BlockEntry, path: &str, context: &Context<'_>) -> anyhow::Result<BlockSpec> {
    let shape = match entry.shape {
        BlockShape::Box => "box",
        BlockShape::Circle => "circle",
        BlockShape::Polygon => "polygon",
    };
    let geometry = Geometry {
        min: entry.min,
        max: entry.max,
        center: entry.center,
        radius: entry.radius,
        points: entry.points,
        file: entry.file,
        scale: entry.scale,
        offset: entry.offset,
        curve_segments: entry.curve_segments,
        path_id: entry.path_id,
    };
    let outline = outline(shape, geometry, true, path, context)?;
    let field = |name: &str, k: usize| format!("{path}.{name}[{k}]");
    let velocity = match &entry.velocity {
        None => [Component::Constant(0.0), Component::Constant(0.0)],
        Some([vx, vy]) => [
            component(vx, &field("velocity", 0), context)?,
            component(vy, &field("velocity", 1), context)?,
        ],
    };
    let shift = match &entry.shift {
        None => None,
        Some([sx, sy]) => Some([
            component(sx, &field("shift", 0), context)?,
            component(sy, &field("shift", 1), context)?,
        ]),
    };
    Ok(BlockSpec {
        outline,
        velocity,
        shift,
        clip: entry.clip,
    })
}

/// Rows of at least `columns` numbers from a CSV file (commas, semicolons
/// or blanks between values; `#` comments; a first line that is not all
/// numbers is a header).
fn read_csv(
    file: &Path,
    columns: usize,
    path: &str,
    context: &Context<'_>,
) -> anyhow::Result<Vec<Vec<f32>>> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| context.error(path, format!("cannot read {}: {e}", file.display())))?;
    let mut rows = Vec::new();
    let mut header = false;
    for (k, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let values: Result<Vec<f32>, _> = line
            .split([',', ';', ' ', '\t'])
            .filter(|s| !s.is_empty())
            .map(str::parse::<f32>)
            .collect();
        match values {
            Ok(values) if values.len() >= columns => rows.push(values),
            Err(_) if rows.is_empty() && !header => header = true,
            _ => {
                return Err(context.error(
                    path,
                    format!(
                        "{} line {}: `{line}` is not {columns} numbers",
                        file.display(),
                        k + 1
                    ),
                ));
            }
        }
    }
    Ok(rows)
}

/// The points of an outline file: CSV (`x, y` rows) or the first subpath of
/// an SVG `<path>` (curves sampled with `segments` pieces each; y flipped,
/// SVG's axis points down).
fn read_outline(
    file: &Path,
    path_id: Option<&str>,
    segments: usize,
    path: &str,
    context: &Context<'_>,
) -> anyhow::Result<Vec<Vec2>> {
    let extension = file
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match extension.as_deref() {
        Some("csv" | "txt") => Ok(read_csv(file, 2, path, context)?
            .into_iter()
            .map(|row| Vec2::new(row[0], row[1]))
            .collect()),
        Some("svg") => read_svg(file, path_id, segments, path, context),
        _ => Err(context.error(
            path,
            format!(
                "{}: allowed a `.csv` file of `x, y` rows or an `.svg` file with a <path>",
                file.display()
            ),
        )),
    }
}

fn read_svg(
    file: &Path,
    path_id: Option<&str>,
    segments: usize,
    path: &str,
    context: &Context<'_>,
) -> anyhow::Result<Vec<Vec2>> {
    let shown = file.display();
    let text = std::fs::read_to_string(file)
        .map_err(|e| context.error(path, format!("cannot read {shown}: {e}")))?;
    let document = roxmltree::Document::parse(&text)
        .map_err(|e| context.error(path, format!("{shown} is not valid SVG (XML): {e}")))?;
    let element = document
        .descendants()
        .find(|n| n.has_tag_name("path") && path_id.is_none_or(|id| n.attribute("id") == Some(id)))
        .ok_or_else(|| {
            context.error(
                path,
                match path_id {
                    Some(id) => format!("{shown} has no <path> with id `{id}`"),
                    None => format!("{shown} has no <path> element"),
                },
            )
        })?;
    if element
        .ancestors()
        .any(|n| n.attribute("transform").is_some())
    {
        return Err(context.error(
            path,
            format!(
                "{shown}: the <path> or a group around it has a `transform`, which is not applied; flatten the drawing (or use `scale` and `offset`)"
            ),
        ));
    }
    let d = element
        .attribute("d")
        .ok_or_else(|| context.error(path, format!("{shown}: the <path> has no `d` attribute")))?;
    let mut points: Vec<Vec2> = Vec::new();
    let mut current = Vec2::ZERO;
    let flip = |x: f64, y: f64| Vec2::new(x as f32, -(y as f32));
    for segment in svgtypes::SimplifyingPathParser::from(d) {
        let segment = segment.map_err(|e| {
            context.error(
                path,
                format!("{shown}: the <path>'s `d` does not parse: {e}"),
            )
        })?;
        use svgtypes::SimplePathSegment as S;
        match segment {
            S::MoveTo { x, y } => {
                if !points.is_empty() {
                    break; // the first subpath only
                }
                current = flip(x, y);
                points.push(current);
            }
            S::LineTo { x, y } => {
                current = flip(x, y);
                points.push(current);
            }
            S::CurveTo {
                x1,
                y1,
                x2,
                y2,
                x,
                y,
            } => {
                let (p0, p1, p2, p3) = (current, flip(x1, y1), flip(x2, y2), flip(x, y));
                for k in 1..=segments {
                    let t = k as f32 / segments as f32;
                    let s = 1.0 - t;
                    points.push(
                        s * s * s * p0
                            + 3.0 * s * s * t * p1
                            + 3.0 * s * t * t * p2
                            + t * t * t * p3,
                    );
                }
                current = p3;
            }
            S::Quadratic { x1, y1, x, y } => {
                let (p0, p1, p2) = (current, flip(x1, y1), flip(x, y));
                for k in 1..=segments {
                    let t = k as f32 / segments as f32;
                    let s = 1.0 - t;
                    points.push(s * s * p0 + 2.0 * s * t * p1 + t * t * p2);
                }
                current = p2;
            }
            S::ClosePath => {}
        }
    }
    Ok(points)
}

/// Rewrites every `file` of the custom elements to an absolute path (the
/// scene file's directory `dir` joined with it), so the effective scene
/// finds them from anywhere.
pub(crate) fn absolutize(table: &mut Table, dir: &Path) {
    let absolute = |value: &mut Value| {
        if let Value::String(file) = value {
            let joined: PathBuf = dir.join(&*file);
            let joined = std::path::absolute(&joined).unwrap_or(joined);
            *file = joined.to_string_lossy().into_owned();
        }
    };
    for name in ["wall", "fluid_block"] {
        let Some(Value::Array(items)) = table.get_mut(name) else {
            continue;
        };
        for item in items {
            let Value::Table(item) = item else { continue };
            if let Some(file) = item.get_mut("file") {
                absolute(file);
            }
            if let Some(Value::Table(motion)) = item.get_mut("motion")
                && let Some(file) = motion.get_mut("file")
            {
                absolute(file);
            }
        }
    }
}

/// The 1-based line of `name[k].key…` in `text`: the key's line in the
/// k-th `[[name]]` table (its header line for `name[k]` alone).
pub(crate) fn locate(text: &str, path: &str) -> Option<usize> {
    let (element, rest) = path.split_once('.').unwrap_or((path, ""));
    let (name, index) = element.strip_suffix(']')?.split_once('[')?;
    let index: usize = index.parse().ok()?;
    let key = rest.split(['.', '[']).next().unwrap_or("");
    let header = format!("[[{name}]]");
    let mut seen = 0usize;
    let mut inside = false;
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.starts_with('[') {
            inside = line.replace(' ', "") == header && {
                seen += 1;
                seen == index + 1
            };
            if inside && key.is_empty() {
                return Some(k + 1);
            }
            continue;
        }
        if inside
            && let Some((lhs, _)) = line.split_once('=')
            && lhs.trim() == key
        {
            return Some(k + 1);
        }
    }
    None
}

// --- Building ----------------------------------------------------------------

/// Estimated fluid area (m²) and wall length (m) of a custom scene, and its
/// domain extent (m) when given, for the memory check.
pub fn estimate(custom: &CustomScene) -> (f64, f64) {
    let area = custom
        .blocks
        .iter()
        .map(|b| match &b.outline {
            Outline::Box { min, max } => f64::from((*max - *min).x * (*max - *min).y),
            Outline::Circle { radius, .. } => std::f64::consts::PI * f64::from(*radius).powi(2),
            Outline::Points { points, .. } => polygon_area(points),
        })
        .sum();
    let length = custom
        .walls
        .iter()
        .map(|w| match &w.outline {
            Outline::Box { min, max } => 2.0 * f64::from((*max - *min).x + (*max - *min).y),
            Outline::Circle { radius, .. } => std::f64::consts::TAU * f64::from(*radius),
            Outline::Points { points, closed } => {
                let open: f64 = points
                    .windows(2)
                    .map(|e| f64::from(e[0].distance(e[1])))
                    .sum();
                let closing = match (closed, points.first(), points.last()) {
                    (true, Some(a), Some(b)) => f64::from(a.distance(*b)),
                    _ => 0.0,
                };
                open + closing
            }
        })
        .sum();
    (area, length)
}

fn polygon_area(points: &[Vec2]) -> f64 {
    let n = points.len();
    0.5 * (0..n)
        .map(|k| f64::from(points[k].perp_dot(points[(k + 1) % n])))
        .sum::<f64>()
        .abs()
}

/// The domain of a custom scene at spacing `dx`: the given one, or the box
/// around the walls' swept extents, the fluid blocks and the inflows with a
/// margin of 2 dx.
pub fn domain(custom: &CustomScene, dx: f32) -> Domain {
    if let Some((min, max)) = custom.domain {
        return Domain {
            min,
            max,
            periodic: custom.periodic,
        };
    }
    let mut lo = Vec2::splat(f32::INFINITY);
    let mut hi = Vec2::splat(f32::NEG_INFINITY);
    let mut add = |(a, b): (Vec2, Vec2)| {
        lo = lo.min(a);
        hi = hi.max(b);
    };
    for w in &custom.walls {
        add(w.swept_bounds());
    }
    for b in &custom.blocks {
        add(b.outline.bounds());
    }
    for i in &custom.inflows {
        add((i.start.min(i.end), i.start.max(i.end)));
    }
    Domain {
        min: lo - Vec2::splat(2.0 * dx),
        max: hi + Vec2::splat(2.0 * dx),
        periodic: custom.periodic,
    }
}

/// Why a fluid particle at `x` may not stand there: the wall whose solid
/// side it is on or closer than `clearance` to, and the signed distance.
/// Containers: it must be at least `clearance` inside one of them.
/// Obstacles: at least `clearance` outside each. One-sided open walls: not
/// behind one (beyond its ends: not within `reach` behind it) or closer
/// than `clearance` in front. Plates: not closer than `clearance`.
fn misplaced(x: Vec2, walls: &[Wall], clearance: f32, reach: f32) -> Option<(usize, f32)> {
    let mut best_container: Option<(usize, f32)> = None;
    for (k, wall) in walls.iter().enumerate() {
        let d = wall.signed_distance(x).distance;
        match wall.side() {
            FluidSide::Inside => {
                if best_container.is_none_or(|(_, best)| d > best) {
                    best_container = Some((k, d));
                }
            }
            FluidSide::Outside | FluidSide::Both => {
                if d < clearance {
                    return Some((k, d));
                }
            }
            FluidSide::Left | FluidSide::Right => {
                // Beyond either end of the line its side is a guess: there
                // only the wall particles' reach counts.
                let w = wall.signed_distance(x);
                let beyond = (w.edge == 0 && w.along <= 0.0)
                    || (w.edge + 1 == wall.edge_count() && w.along >= 1.0);
                if d < clearance && (!beyond || d > -reach) {
                    return Some((k, d));
                }
            }
        }
    }
    best_container.filter(|(_, d)| *d < clearance)
}

/// Builds the solver scene of a custom scene at spacing `dx` (before the
/// `[fluid]` fields are applied): walls, particles, openings, domain and the
/// default sound speed (10 × the expected speed). Refuses fluid outside the
/// domain or on a wall's solid side and an inflow not in an opening.
pub fn build(custom: &CustomScene, file: &SceneFile, dx: f32) -> anyhow::Result<Scene> {
    let source = &custom.source;
    let error = |path: &str, message: String| {
        let at = custom.locations.get(path).map_or("", String::as_str);
        input_error(format!("{source}: `{path}`{at}: {message}"))
    };

    let mut fluid = FluidParameters::water(dx);
    fluid.artificial_viscosity = IMPACT_ARTIFICIAL_VISCOSITY;
    if let Some(g) = file.fluid.gravity {
        fluid.gravity = Vec2::from(g);
    }
    let ratio = file.fluid.support_ratio.unwrap_or(fluid.support_ratio);
    let h = ratio * dx;
    let domain = domain(custom, dx);
    let mut scene = Scene::empty(&custom.name, fluid, domain);
    scene.walls = custom
        .walls
        .iter()
        .map(|w| w.wall(dx, &file.boundary))
        .collect();
    let walls = scene.walls.clone();
    if let Some((i, e, j, f, from, to)) = coincident_edges(&walls, dx) {
        return Err(error(
            &format!("wall[{j}].points"),
            format!(
                "edge {f} lies on edge {e} of wall[{i}] from {from} to {to}: two walls' solids there would stand for the same solid twice (their wall particles overlap and the liquid next to them is pushed twice as hard); move one wall off the other (by at least dx = {dx} m) or join them into one outline"
            ),
        ));
    }
    let in_domain = |x: Vec2| x.cmpge(domain.min).all() && x.cmple(domain.max).all();
    let mut block_speed = 0.0f32;
    let mut heights: Option<(f32, f32)> = None;
    let g = scene.fluid.gravity;
    let up = if g.length() > 0.0 {
        -g / g.length()
    } else {
        Vec2::ZERO
    };
    for (j, block) in custom.blocks.iter().enumerate() {
        let path = format!("fluid_block[{j}]");
        let (min, max) = block.outline.bounds();
        let inside: Box<dyn Fn(Vec2) -> bool + Sync> = match &block.outline {
            Outline::Box { .. } => Box::new(|_| true),
            Outline::Circle { center, radius, .. } => {
                let (c, r) = (*center, *radius);
                Box::new(move |x: Vec2| x.distance(c) < r)
            }
            Outline::Points { points, .. } => {
                let polygon = Wall::polygon(points.clone(), FluidSide::Inside);
                Box::new(move |x: Vec2| polygon.contains(x))
            }
        };
        let first = scene.positions.len();
        let clip = block.clip;
        let velocity = &block.velocity;
        scene.fill(
            min,
            max,
            |x| inside(x) && !(clip && misplaced(x, &walls, 0.5 * dx, 2.0 * h).is_some()),
            |x| Vec2::new(velocity[0].at(x), velocity[1].at(x)),
        );
        if let Some(shift) = &block.shift {
            for x in &mut scene.positions[first..] {
                *x += Vec2::new(shift[0].at(*x), shift[1].at(*x));
            }
        }
        let laid = &scene.positions[first..];
        if laid.is_empty() {
            return Err(error(
                &path,
                format!(
                    "holds no particle at `fluid.dx` = {dx} m{}",
                    if clip {
                        " on the fluid side of the walls"
                    } else {
                        ": it is smaller than the spacing"
                    }
                ),
            ));
        }
        if let Some(k) = laid.iter().position(|x| !x.is_finite()) {
            return Err(error(
                &format!("{path}.shift"),
                format!("moves particle {k} to the non-finite {}", laid[k]),
            ));
        }
        if let Some(k) = scene.velocities[first..]
            .iter()
            .position(|v| !v.is_finite())
        {
            return Err(error(
                &format!("{path}.velocity"),
                format!(
                    "is not finite at {}: {}",
                    laid[k],
                    scene.velocities[first + k]
                ),
            ));
        }
        if let Some(x) = laid.iter().find(|x| !in_domain(**x)) {
            return Err(error(
                &path,
                format!(
                    "reaches outside the domain {}..{} (a particle at {x}): allowed inside it",
                    domain.min, domain.max
                ),
            ));
        }
        if !clip
            && let Some((x, (k, d))) = laid
                .par_iter()
                .find_map_first(|x| misplaced(*x, &walls, 0.25 * dx, 2.0 * h).map(|m| (*x, m)))
        {
            return Err(error(
                &path,
                format!(
                    "overlaps the solid side of wall[{k}]: a particle at {x} is {d:.4} m from it (at least dx/4 = {} m on the fluid side needed); move the block, or set `clip = true` to keep only the part on the fluid side",
                    0.25 * dx
                ),
            ));
        }
        for v in &scene.velocities[first..] {
            block_speed = block_speed.max(v.length());
        }
        for corner in [min, max, Vec2::new(min.x, max.y), Vec2::new(max.x, min.y)] {
            let height = corner.dot(up);
            heights = Some(heights.map_or((height, height), |(lo, hi)| {
                (lo.min(height), hi.max(height))
            }));
        }
    }
    let mut inflow_speed = 0.0f32;
    for (i, inflow) in custom.inflows.iter().enumerate() {
        let path = format!("inflow[{i}]");
        for end in [inflow.start, inflow.end] {
            if !in_domain(end) {
                return Err(error(
                    &format!("{path}.start"),
                    format!(
                        "the segment {}–{} reaches outside the domain {}..{}",
                        inflow.start, inflow.end, domain.min, domain.max
                    ),
                ));
            }
        }
        // Its inner part, away from the wall ends it may meet.
        let along = (inflow.end - inflow.start).normalize();
        let trim = (0.5 * dx).min(0.25 * inflow.start.distance(inflow.end));
        let (a, b) = (inflow.start + trim * along, inflow.end - trim * along);
        for (k, wall) in walls.iter().enumerate() {
            for e in 0..wall.edge_count() {
                let (c, d) = wall.edge(e);
                if segment_distance(a, b, c, d) < 0.25 * dx {
                    return Err(error(
                        &format!("{path}.start"),
                        format!(
                            "the segment {}–{} lies on or crosses wall[{k}] (its edge {c}–{d}): an inflow must lie in an opening, a gap in the walls",
                            inflow.start, inflow.end
                        ),
                    ));
                }
            }
        }
        inflow_speed = inflow_speed.max(inflow.velocity.length());
    }
    scene.inflows = custom.inflows.clone();
    scene.outflows = custom.outflows.clone();
    scene.body_force = custom.body_force;
    let wall_speed = scene
        .walls
        .iter()
        .map(|w| w.motion.max_speed(w.rest_vertices()))
        .fold(0.0, f32::max);
    let head = heights.map_or(0.0, |(lo, hi)| hi - lo);
    let expected = custom.expected_speed.unwrap_or_else(|| {
        (2.0 * g.length() * head).sqrt() + 2.0 * wall_speed + block_speed.max(inflow_speed)
    });
    if expected <= 0.0 && file.fluid.sound_speed.is_none() {
        return Err(error(
            "scene.expected_speed",
            "missing: the scene has no gravity head, moving wall, initial velocity or inflow to estimate the flow speed from; set `scene.expected_speed` or `fluid.sound_speed`".into(),
        ));
    }
    scene.fluid.sound_speed = 10.0 * expected;
    scene.expected_speed = expected;
    Ok(scene)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{SceneKind, load};
    use crate::scenes::{self, BUILT_IN};

    /// The custom twin of each built-in flow scene, in `scenes/examples/twins/`.
    fn twin(name: &str) -> String {
        format!(
            "{}/../../scenes/examples/twins/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        )
    }

    fn assert_close(what: &str, a: &[Vec2], b: &[Vec2], scale: f32) {
        assert_eq!(a.len(), b.len(), "{what}: counts differ");
        for (k, (p, q)) in a.iter().zip(b).enumerate() {
            assert!(
                (*p - *q).abs().max_element() <= 1e-5 * scale,
                "{what} {k}: {p} vs {q}"
            );
        }
    }

    /// Builds both scene files and checks that they give the same particles
    /// (positions, velocities), wall particles, domain and fluid.
    fn assert_same_scene(name: &str, built_in: &SceneFile, custom: &SceneFile) {
        let a = scenes::build(built_in).unwrap_or_else(|e| panic!("{name}: {e}"));
        let b = scenes::build(custom).unwrap_or_else(|e| panic!("{name} twin: {e}"));
        let extent = (a.domain.max - a.domain.min).max_element();
        assert_close(
            &format!("{name}: domain"),
            &[a.domain.min, a.domain.max],
            &[b.domain.min, b.domain.max],
            extent,
        );
        assert_eq!(a.domain.periodic, b.domain.periodic, "{name}");
        assert_close(
            &format!("{name}: position"),
            &a.positions,
            &b.positions,
            extent,
        );
        let speed = a
            .velocities
            .iter()
            .map(|v| v.length())
            .fold(1e-30, f32::max);
        assert_close(
            &format!("{name}: velocity"),
            &a.velocities,
            &b.velocities,
            speed,
        );
        assert_close(
            &format!("{name}: body force"),
            &[a.body_force],
            &[b.body_force],
            1e-3,
        );
        let relative = |x: f32, y: f32| (x - y).abs() <= 1e-5 * x.abs().max(y.abs());
        assert!(
            relative(a.fluid.sound_speed, b.fluid.sound_speed),
            "{name}: c0 {} vs {}",
            a.fluid.sound_speed,
            b.fluid.sound_speed
        );
        assert!(
            relative(a.expected_speed, b.expected_speed),
            "{name}: expected speed {} vs {}",
            a.expected_speed,
            b.expected_speed
        );
        let mut fluid = b.fluid;
        fluid.sound_speed = a.fluid.sound_speed;
        fluid.particle_spacing = a.fluid.particle_spacing;
        assert!(
            relative(a.fluid.particle_spacing, b.fluid.particle_spacing),
            "{name}: dx"
        );
        assert_eq!(a.fluid, fluid, "{name}: fluid parameters");
        assert_eq!(a.walls.len(), b.walls.len(), "{name}: walls");
        for (w, v) in a.walls.iter().zip(&b.walls) {
            assert_eq!(
                (w.side(), w.is_closed(), &w.motion),
                (v.side(), v.is_closed(), &v.motion),
                "{name}"
            );
            assert_eq!(
                (w.restitution, w.friction, w.no_slip),
                (v.restitution, v.friction, v.no_slip),
                "{name}"
            );
        }
        let a = sph_solver::Solver::new(a).unwrap_or_else(|e| panic!("{name}: {e}"));
        let b = sph_solver::Solver::new(b).unwrap_or_else(|e| panic!("{name} twin: {e}"));
        let (wa, wb) = (a.boundaries(), b.boundaries());
        assert!(
            wa.particle_count() > 0 || name == "taylor_green",
            "{name}: no wall particles"
        );
        assert_close(
            &format!("{name}: wall particle"),
            wa.positions(),
            wb.positions(),
            extent,
        );
        assert_close(
            &format!("{name}: wall velocity"),
            wa.velocities(),
            wb.velocities(),
            1.0,
        );
    }

    #[test]
    fn every_built_in_flow_scene_has_a_custom_twin_that_builds_the_same_particles() {
        let mut checked = 0;
        for b in BUILT_IN.iter().filter(|b| b.name != "heart") {
            let path = twin(b.name);
            let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
            let custom = load(&text, &path, &[]).unwrap_or_else(|e| panic!("{e}"));
            assert!(matches!(custom.kind, SceneKind::Custom(_)), "{path}");
            let built_in = load(b.toml, b.name, &[]).expect("valid");
            assert_same_scene(b.name, &built_in, &custom);
            checked += 1;
        }
        assert_eq!(checked, 8);
    }

    #[test]
    fn the_readme_example_builds() {
        let readme = include_str!("../../../README.md");
        let start = readme
            .find("```toml\n[scene]\nkind = \"custom\"")
            .expect("README has a custom scene example");
        let text = &readme[start + 8..];
        let text = &text[..text.find("```").expect("closed")];
        let file = load(text, "README.md", &[]).unwrap_or_else(|e| panic!("{e}"));
        let scene = scenes::build(&file).unwrap_or_else(|e| panic!("{e}"));
        assert!(scene.positions.len() > 1000);
        assert_eq!(scene.walls.len(), 3);
        assert_eq!(scene.walls[1].restitution, 0.2);
        sph_solver::Solver::new(scene).expect("valid");
    }

    #[test]
    fn the_polygon_sloshing_tank_has_a_twin_too() {
        let built_in = load(
            scenes::built_in("sloshing").expect("built in").toml,
            "sloshing",
            &["scene.container=polygon".into(), "fluid.dx=0.02".into()],
        )
        .expect("valid");
        let scene = scenes::build(&built_in).expect("builds");
        let points: Vec<String> = scene.walls[0]
            .vertices()
            .iter()
            .map(|p| format!("[{:?}, {:?}]", p.x, p.y))
            .collect();
        let text = std::fs::read_to_string(twin("sloshing"))
            .expect("twin")
            .replace(
                "shape = \"circle\"\ncenter = [0, 0]\nradius = 0.5",
                &format!("shape = \"polygon\"\npoints = [{}]", points.join(", ")),
            )
            .replace("min = [-0.57, -0.57]", "min = [-0.59, -0.59]")
            .replace("max = [0.57, 0.57]", "max = [0.59, 0.59]");
        assert!(text.contains("polygon"));
        let custom =
            load(&text, "twin", &["fluid.dx=0.02".into()]).unwrap_or_else(|e| panic!("{e}"));
        assert_same_scene("sloshing (polygon)", &built_in, &custom);
    }

    #[test]
    fn segments_that_cross_touch_or_miss() {
        let (a, b) = (Vec2::ZERO, Vec2::new(2.0, 0.0));
        assert_eq!(
            segment_distance(a, b, Vec2::new(1.0, -1.0), Vec2::new(1.0, 1.0)),
            0.0
        );
        assert_eq!(
            segment_distance(a, b, Vec2::new(1.0, 0.0), Vec2::new(3.0, 0.0)),
            0.0
        );
        assert!(
            (segment_distance(a, b, Vec2::new(1.0, 0.5), Vec2::new(1.0, 1.0)) - 0.5).abs() < 1e-6
        );
    }

    #[test]
    fn a_bow_tie_crosses_itself_and_a_square_does_not() {
        let square = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        assert_eq!(self_crossing(&square, true), None);
        let bow_tie = [Vec2::ZERO, Vec2::ONE, Vec2::X, Vec2::Y];
        assert!(self_crossing(&bow_tie, true).is_some());
        // Folding back on the previous edge.
        let folded = [Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::X];
        assert!(self_crossing(&folded, false).is_some());
    }

    /// Every field the custom reader takes (each table's struct, each
    /// motion law's) is listed by `sph fields` under its path, and every
    /// listed one is a field it takes.
    #[test]
    fn every_field_of_a_custom_scene_is_listed_and_every_listed_one_is_read() {
        use crate::fields::tests::field_names;
        let rows: Vec<Row> = listing().into_iter().flat_map(|s| s.rows).collect();
        let mut fields: Vec<(String, String)> = Vec::new();
        for (prefix, names) in [
            ("scene", field_names::<Header>()),
            ("domain", field_names::<DomainEntry>()),
            ("wall[]", field_names::<WallEntry>()),
            ("fluid_block[]", field_names::<BlockEntry>()),
            ("inflow[]", field_names::<InflowEntry>()),
            ("outflow[]", field_names::<OutflowEntry>()),
        ] {
            assert!(!names.is_empty(), "{prefix}");
            fields.extend(
                names
                    .iter()
                    .map(|n| (format!("{prefix}.{n}"), String::new())),
            );
        }
        fields.push(("wall[].motion.law".into(), String::new()));
        for law in sph_solver::variant_names::<Law>() {
            let parsed = Law::deserialize(Value::String((*law).into())).expect("a law");
            let names = match parsed {
                Law::Oscillate => field_names::<OscillateEntry>(),
                Law::Translate => field_names::<TranslateEntry>(),
                Law::Slide => field_names::<SlideEntry>(),
                Law::Rotate => field_names::<RotateEntry>(),
                Law::Table => field_names::<TableEntry>(),
            };
            assert!(!names.is_empty(), "{law}");
            fields.extend(
                names
                    .iter()
                    .map(|n| (format!("wall[].motion.{n}"), law.to_string())),
            );
        }
        // A row of a law names it; other rows may name the shapes they are for.
        let of_law = |row: &Row| {
            if row.path.starts_with("wall[].motion.") && row.path != "wall[].motion.law" {
                row.of.clone()
            } else {
                String::new()
            }
        };
        for (path, law) in &fields {
            assert!(
                rows.iter().any(|r| &r.path == path && &of_law(r) == law),
                "{path} ({law}) is read but not listed"
            );
        }
        for row in &rows {
            let key = (row.path.clone(), of_law(row));
            assert!(
                fields.contains(&key),
                "{} ({}) is listed but not read",
                row.path,
                row.of
            );
        }
        // Each shape a row is for is a shape of its table.
        for row in rows
            .iter()
            .filter(|r| !r.path.starts_with("wall[].motion."))
        {
            for shape in row
                .of
                .split(", ")
                .filter(|s| !s.is_empty() && *s != "custom")
            {
                let shapes = if row.path.starts_with("wall[]") {
                    sph_solver::variant_names::<WallShape>()
                } else {
                    sph_solver::variant_names::<BlockShape>()
                };
                assert!(shapes.contains(&shape), "{}: {shape}", row.path);
            }
        }
    }

    #[test]
    fn array_table_lines_are_found() {
        let text = "[scene]\nkind = \"custom\"\n\n[[wall]]\nshape = \"box\"\n\n[[wall]]\nshape = \"polygon\"\npoints = [[0, 0]]\nmotion = { law = \"slide\", velocity = [1, 0] }\n";
        assert_eq!(locate(text, "wall[1].points"), Some(9));
        assert_eq!(locate(text, "wall[0].shape"), Some(5));
        assert_eq!(locate(text, "wall[1]"), Some(7));
        assert_eq!(locate(text, "wall[1].motion.law"), Some(10));
        assert_eq!(locate(text, "wall[2].points"), None);
    }
}
