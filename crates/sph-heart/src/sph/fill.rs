//! The start of the coupled run: the chamber and both stubs filled on
//! lattices ([`fill`]), then relaxed by damped steps with the wall still
//! ([`relax`]), the solver's clock reset to 0.

use glam::{DVec2, Vec2};
use sph_solver::boundary::geometry::{
    closest_on_segment_f64, polygon_contains_f64, segment_distance_f64,
};
use sph_solver::{FluidScheme, Hold, Scene, Solver};

use super::SphParameters;
use super::ports::{PortLayout, SceneHandles};
use crate::error::HeartError;
use crate::geometry::{GeometryParameters, WallShape};

/// Damped steps that relax the initial particle arrangement in the chamber
/// (stubs held) before the coupled run starts ([`super::HeartSimulation::new`]).
pub const RELAXATION_STEPS: usize = 600;

/// Further damped steps with the valves as they are at the start.
pub const RELAXATION_PORT_STEPS: usize = 300;

/// Velocity factor applied after each relaxation step.
const RELAXATION_DAMPING: f32 = 0.9;

/// `p` moved away from the nearest point of `polyline` to distance
/// `clearance` if it is closer (unchanged otherwise).
fn clear_of(polyline: &[DVec2], p: DVec2, clearance: f64) -> DVec2 {
    let mut best = (f64::INFINITY, p);
    for s in polyline.windows(2) {
        let c = closest_on_segment_f64(p, s[0], s[1]).0;
        let d = p.distance(c);
        if d < best.0 {
            best = (d, c);
        }
    }
    let (d, c) = best;
    if d >= clearance || d <= 0.0 {
        p
    } else {
        c + (p - c) * (clearance / d)
    }
}

/// Fills `scene` with blood at rest: lattice points inside the chamber
/// below `shape` or in a stub, clear of every wall.
///
/// Every cell whose centre is inside the chamber is filled (N dx² then
/// matches the area without bias), a centre closer than the clearance to the
/// curved ventricle moved out to it along the normal. Each stub gets a
/// lattice that fits its walls: `n = round(width/dx)` columns `width/n` apart
/// (the atrial stub's are the inflow's lanes) and rows `dx²/(width/n)` apart,
/// so every particle stands for dx². The small bays of the rounded lips
/// start empty: the relaxation and the fill offset take care of them.
pub(super) fn fill(
    scene: &mut Scene,
    g: &GeometryParameters,
    sph: &SphParameters,
    ports: &PortLayout,
    shape: &WallShape,
) {
    let dx = sph.particle_spacing;
    let (m0, m1) = (g.mitral_port[0], g.mitral_port[1]);
    let (a0, a1) = (g.aortic_port[0], g.aortic_port[1]);
    let w = g.valve_plane_half_width;
    let deepest = super::assembly::deepest(g);
    let clearance = sph.fill_clearance * dx;
    let plane = &ports.plane;
    let near_wall = |p: DVec2| {
        plane
            .windows(2)
            .any(|s| segment_distance_f64(p, s[0], s[1]) < clearance)
    };
    let (nx0, nx1) = ((-w / dx).floor() as i64, (w / dx).ceil() as i64);
    let ny0 = (-deepest / dx).floor() as i64;
    for j in ny0..0 {
        for i in nx0..nx1 {
            let p = DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
            if polygon_contains_f64(&shape.points, p) && !near_wall(p) {
                scene
                    .positions
                    .push(clear_of(&shape.points, p, clearance).as_vec2());
                scene.velocities.push(Vec2::ZERO);
            }
        }
    }
    // The atrial stub's rows run down from the inflow's line (its top row
    // is the inflow's last), the aortic stub's up from the port line.
    let (inflow_y, outflow_bottom) = (ports.inflow_y, ports.outflow_bottom);
    for (x0, x1, atrial) in [(m0, m1, true), (a0, a1, false)] {
        let columns = ((x1 - x0) / dx).round().max(1.0);
        let lateral = (x1 - x0) / columns;
        let row = dx * dx / lateral;
        // Whole rows that fit: below the inflow's line down to half a row
        // above the port line, or from there up to half a row under the
        // outflow box.
        let (rows, bottom) = if atrial {
            let below = ((inflow_y - 0.5 * row) / row + 1e-6).floor();
            (below as usize + 1, inflow_y - row * below)
        } else {
            (((outflow_bottom / row) + 1e-6).floor() as usize, 0.5 * row)
        };
        for j in 0..rows {
            for k in 0..columns as usize {
                let p = DVec2::new(x0 + (k as f64 + 0.5) * lateral, bottom + j as f64 * row);
                if !near_wall(p) {
                    scene.positions.push(p.as_vec2());
                    scene.velocities.push(Vec2::ZERO);
                }
            }
        }
    }
}

/// Relaxes the filled blood before the clock starts.
///
/// First the cells the curved wall cut (their centres were moved out to the
/// clearance): [`RELAXATION_STEPS`] steps with the wall still, the inflow shut,
/// both stubs held (their lattice fits their straight walls and the
/// inflow's rows exactly) and every velocity damped after each. Under DFSPH
/// the aortic root relaxes with the chamber instead: a shut aortic valve
/// freezes its blood until the ejection, when it turns free at the density
/// it was held at, and the root's lattice does not fit the septum's wall
/// layers (its column there stood at 1.014 ρ0 at dx = 1.4 mm from the fill
/// on, and its release set that beat's 1.49 % peak).
/// Under WCSPH, whose held blood is a boundary of the pressure, a root
/// relaxed so started the beat 4 % off at 1.4 mm (docs/heart.md §8). Then the
/// ports' interfaces, [`RELAXATION_PORT_STEPS`] more with the valves as they
/// are at the start; an open mitral port keeps the top of its stub held,
/// where the inflow's buffer takes over at the start, so the buffer starts
/// as the fill's rows, not as blood relaxed against the cap. Under DFSPH
/// that top is the inflow's own buffer, open at zero velocity: the density
/// solve makes the buffer's rows next to the free blood meet ρ0, and they
/// must start so (held by a plug instead, they started 2 % off and the first
/// steps kicked the blood below at 0.5–1 m/s, docs/heart.md §8). Finally
/// every velocity is zeroed and the solver's time and step count restart at
/// 0.
pub(super) fn relax(
    solver: &mut Solver,
    handles: &SceneHandles,
    ports: &PortLayout,
    dx: f64,
) -> Result<(), HeartError> {
    let (mitral, aortic) = (handles.mitral_plug, handles.aortic_plug);
    let plugs = [solver.holds()[mitral].active, solver.holds()[aortic].active];
    let dfsph = solver.parameters().scheme == FluidScheme::Dfsph;
    solver.holds_mut()[mitral].active = true;
    solver.holds_mut()[aortic].active = !dfsph;
    for _ in 0..RELAXATION_STEPS {
        solver.step()?;
        solver.scale_velocities(RELAXATION_DAMPING)?;
    }
    let plug = solver.holds()[mitral];
    let inflow = handles.mitral_inflow;
    let buffer_rows = !plugs[0] && dfsph;
    let shut_inflow = solver.inflows_mut()[inflow];
    if buffer_rows {
        solver.holds_mut()[mitral].active = false;
        let buffer = &mut solver.inflows_mut()[inflow];
        buffer.open = true;
        buffer.velocity = Vec2::ZERO;
    } else if !plugs[0] {
        let buffer_bottom = ports.inflow_y - f64::from(solver.parameters().support_radius()) - dx;
        solver.holds_mut()[mitral].min.y = buffer_bottom as f32;
    }
    solver.holds_mut()[aortic].active = plugs[1];
    for _ in 0..RELAXATION_PORT_STEPS {
        solver.step()?;
        solver.scale_velocities(RELAXATION_DAMPING)?;
    }
    solver.inflows_mut()[inflow] = shut_inflow;
    solver.holds_mut()[mitral] = Hold {
        active: plugs[0],
        ..plug
    };
    solver.scale_velocities(0.0)?;
    // The relaxation is not part of the run: the solver's clock restarts.
    let mut relaxed = solver.snapshot();
    relaxed.time = 0.0;
    relaxed.steps = 0;
    solver.restore(&relaxed)?;
    Ok(())
}
