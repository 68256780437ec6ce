//! Port and lip geometry: the valve plane with its two stubs and rounded
//! lips, the plugs that stand for shut valves, the mitral inflow, the aortic
//! outlet buffer and outflow box ([`PortLayout`]), and the names under which
//! the scene's walls, holds and openings are found in the solver
//! ([`SceneHandles`]).

use glam::{DVec2, Vec2};
use sph_solver::{Hold, Inflow, Outflow};

use super::SphParameters;
use crate::geometry::GeometryParameters;

/// Where the heart's walls, holds and openings sit in the solver's lists,
/// by name: each index is taken when its item is pushed into the scene
/// (`super::assembly`), so no code depends on the order of the pushes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SceneHandles {
    /// Wall: the ventricle (kinematic, set every step).
    pub ventricle: usize,
    /// Wall: the valve plane and the two stubs (static).
    pub valve_plane: usize,
    /// Hold: the mitral plug (the atrial stub's blood, held while the valve is shut).
    pub mitral_plug: usize,
    /// Hold: the aortic plug (the aortic root's blood, held while the valve is shut).
    pub aortic_plug: usize,
    /// Hold: the outlet buffer below the aortic outflow box.
    pub aortic_outlet: usize,
    /// Inflow: the emitter across the top of the atrial stub.
    pub mitral_inflow: usize,
    /// Outflow: the box at the top of the aortic root.
    pub aortic_outflow: usize,
}

/// The static part of the scene around the ports, at spacing dx (m).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct PortLayout {
    /// The valve plane with its stubs, the four lips rounded, from −(w + 2 dx)
    /// to w + 2 dx (the hinges always end on it).
    pub(super) plane: Vec<DVec2>,
    /// The mitral plug over the atrial stub (active: shut).
    pub(super) mitral_plug: Hold,
    /// The aortic plug over the aortic root (active: shut).
    pub(super) aortic_plug: Hold,
    /// The outlet buffer, ⌈h/dx⌉ rows under the outflow box.
    pub(super) outlet: Hold,
    /// The mitral emitter, closed.
    pub(super) inflow: Inflow,
    /// The aortic outflow box, closed.
    pub(super) outflow: Outflow,
    /// Height of the inflow's line (m): dx/2 below the atrial cap.
    pub(super) inflow_y: f64,
    /// Bottom of the outflow box (m): 2 dx below the top of the aortic root.
    pub(super) outflow_bottom: f64,
}

impl PortLayout {
    /// The layout of geometry `g` at the spacing and lip radii of `sph`,
    /// every plug and the outlet active, the openings closed (the valves
    /// switch them, [`super::assembly::scene`]).
    pub(super) fn new(g: &GeometryParameters, sph: &SphParameters) -> Self {
        let dx = sph.particle_spacing;
        let (m0, m1) = (g.mitral_port[0], g.mitral_port[1]);
        let (a0, a1) = (g.aortic_port[0], g.aortic_port[1]);
        let (ha, hao, w) = (
            g.atrial_stub_height,
            g.aortic_stub_height,
            g.valve_plane_half_width,
        );
        // The plane runs 2 dx past ±w so the hinges always end on it.
        let reach = w + 2.0 * dx;
        let plane: Vec<DVec2> = [
            (-reach, 0.0),
            (m0, 0.0),
            (m0, ha),
            (m1, ha),
            (m1, 0.0),
            (a0, 0.0),
            (a0, hao),
            (a1, hao),
            (a1, 0.0),
            (reach, 0.0),
        ]
        .iter()
        .map(|&(x, y)| DVec2::new(x, y))
        .collect();
        let (outer, inner) = (sph.outer_lip_radius, sph.inner_lip_radius);
        let plane = round_port_lips(&plane, outer, inner, m1, a0);
        // A shut port is its stub's blood held still: a plug whose pressure
        // closes the port to the chamber's fluid, with no wall particles
        // appearing inside anyone's support when the valve shuts. The plug
        // reaches over the rounded lips and starts a contact distance (dx/4,
        // the collision layer's) above the port line, so that blood pressed
        // against it is pushed back rather than caught.
        let plug = |x0: f64, x1: f64, top: f64| {
            Hold::still(
                Vec2::new(x0 as f32, (0.25 * dx) as f32),
                Vec2::new(x1 as f32, (top + dx) as f32),
            )
        };
        let mitral_plug = plug(m0 - outer, m1 + inner, ha);
        // Under DFSPH the aortic plug's rows next to the chamber are brought
        // to ρ0 by the density solve, as the inflow buffer's are, so the root
        // starts the ejection at the density it should have (its release
        // reached 1.0–1.3 % otherwise); the mitral plug's stay a boundary (as
        // rows they moved the peak at 1.5 mm to 1.4–1.9 % and the area
        // tracking to 2.0 %, docs/heart.md §8).
        let aortic_plug = Hold {
            density_rows: true,
            ..plug(a0 - inner, a1 + outer, hao)
        };
        // Inflow dx/2 below the atrial cap, where a lattice's first row sits
        // next to a wall; its buffer strip moves kinematically, so no particle
        // gets above the emitting line.
        let inflow_y = ha - 0.5 * dx;
        // Laid right to left, so that its left (the side an inflow without
        // velocity holds its buffer on) is downstream, into the stub.
        let mut inflow = Inflow::new(
            Vec2::new(m1 as f32, inflow_y as f32),
            Vec2::new(m0 as f32, inflow_y as f32),
            Vec2::new(0.0, -1e-3),
        );
        inflow.open = false;
        // The outflow box is the top 2 dx of the aortic root, and the outlet
        // buffer the whole kernel supports, ⌈h/dx⌉ rows, below it: they move
        // up at the chamber's area rate over the port width, so what leaves
        // is exactly what the wall pushes out (a velocity outlet, as the
        // inflow is an inlet), with no sink pulling on the root's blood. The
        // buffer's plug flow blocks the jet, which runs along the septum
        // faster than the mean: kept high in the root (it reached down to
        // 8 dx below the top before, where at dx = 1.5 mm the jet was pressed
        // into the wall at 3.5 % density; 1.9 % now).
        let buffer_rows =
            sph_solver::boundary::dummy_layer_count(sph.support_ratio() as f32) as f64;
        let outflow_bottom = hao - 2.0 * dx;
        let outlet = Hold::moving(
            Vec2::new(a0 as f32, (outflow_bottom - buffer_rows * dx) as f32),
            Vec2::new(a1 as f32, outflow_bottom as f32),
            Vec2::ZERO,
        );
        let mut outflow = Outflow::new(
            Vec2::new(a0 as f32, outflow_bottom as f32),
            Vec2::new(a1 as f32, (hao + dx) as f32),
        );
        outflow.open = false;
        Self {
            plane,
            mitral_plug,
            aortic_plug,
            outlet,
            inflow,
            outflow,
            inflow_y,
            outflow_bottom,
        }
    }
}

/// The valve-plane polyline with its four port lips (the vertices on y = 0
/// where the plane meets a stub wall) rounded to quarter circles (four
/// segments), of radius `r_inner` at the septum between the ports (x = `m1`,
/// `a0`) and `r_outer` at the outer lips; a radius 0 leaves the corner.
fn round_port_lips(plane: &[DVec2], r_outer: f64, r_inner: f64, m1: f64, a0: f64) -> Vec<DVec2> {
    let mut out = Vec::with_capacity(plane.len() + 16);
    for (k, &corner) in plane.iter().enumerate() {
        let lip = k > 0 && k + 1 < plane.len() && corner.y == 0.0;
        if !lip {
            out.push(corner);
            continue;
        }
        let r = if corner.x == m1 || corner.x == a0 {
            r_inner
        } else {
            r_outer
        };
        if r <= 0.0 {
            out.push(corner);
            continue;
        }
        let d_in = (corner - plane[k - 1]).normalize();
        let d_out = (plane[k + 1] - corner).normalize();
        let centre = corner - r * d_in + r * d_out;
        let segments = 4;
        for i in 0..=segments {
            let phi = std::f64::consts::FRAC_PI_2 * i as f64 / segments as f64;
            let p = centre + r * (-d_out * phi.cos() + d_in * phi.sin());
            // Two lips meeting (the septum's at full radius) share a point.
            if out.last().is_none_or(|q: &DVec2| q.distance(p) > 1e-9) {
                out.push(p);
            }
        }
    }
    out
}
