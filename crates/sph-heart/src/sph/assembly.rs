//! Scene assembly: the checks that the SPH settings fit the geometry, the
//! blood's solver parameters, the domain, and the [`Scene`] of walls, plugs
//! and openings around a wall shape (particles come from `super::fill`).

use glam::{DVec2, Vec2};
use sph_solver::boundary::{FluidSide, Wall, WallMotion};
use sph_solver::{DfsphSolve, Domain, FluidParameters, FluidScheme, Periodic, Scene, TimeStep};

use super::SphParameters;
use super::ports::{PortLayout, SceneHandles};
use crate::error::{HeartError, invalid};
use crate::geometry::GeometryParameters;

/// Under DFSPH, the largest predicted density error the blood's density
/// solve leaves in any particle (`DfsphParameters::density_peak_tolerance`):
/// the mean tolerance alone let a few particles at the apex and at the
/// aortic opening reach 1.0–1.4 % (docs/heart.md §8).
pub(super) const DFSPH_PEAK_TOLERANCE: f32 = 0.003;

/// Checks that the SPH settings fit geometry `g`: stubs tall enough for the
/// buffers, lips that fit the septum and the plane, and dummy layers that
/// stay inside the septum.
pub(super) fn check_fits(g: &GeometryParameters, sph: &SphParameters) -> Result<(), HeartError> {
    for (field, height) in [
        ("geometry.atrial_stub_height", g.atrial_stub_height),
        ("geometry.aortic_stub_height", g.aortic_stub_height),
    ] {
        let least = 10.0 * sph.particle_spacing;
        // (A relative hair below, so 2 cm at 2 mm from an f32 spacing passes.)
        if height < least * (1.0 - 1e-6) {
            return Err(invalid(
                field,
                height,
                format!(
                    "≥ 10 dx = {least} m (the inflow buffer, or the outlet buffer and sink, sit in the stub)"
                ),
            ));
        }
    }
    let septum = g.aortic_port[0] - g.mitral_port[1];
    if 2.0 * sph.inner_lip_radius > septum {
        return Err(invalid(
            "sph.inner_lip_radius",
            sph.inner_lip_radius,
            format!("≤ half the septum between the ports, {} m", 0.5 * septum),
        ));
    }
    // Each stub wall's dummy layers, ceil(h/dx) of them at depths
    // (k + ½) dx, must stay inside the septum: a deeper one would stand
    // in the other stub's blood (where the two walls' layers overlap
    // inside the septum, each point is counted once).
    let ratio = sph.support_ratio();
    let layers = sph_solver::boundary::dummy_layer_count(ratio as f32) as f64;
    let spacing = sph.particle_spacing;
    if (layers - 0.5) * spacing >= septum {
        let most = (septum / spacing + 0.5).ceil() - 1.0;
        return Err(invalid(
            "sph.support_ratio",
            ratio,
            format!(
                "≤ {most} at dx = {spacing} m (the walls' dummy layers, (⌈h/dx⌉ − ½) dx deep, must stay inside the {septum} m septum between the ports; at least 1.5, so dx ≤ {} m)",
                septum / 1.5
            ),
        ));
    }
    let room = (g.valve_plane_half_width + g.mitral_port[0])
        .min(g.valve_plane_half_width - g.aortic_port[1]);
    if sph.outer_lip_radius > room {
        return Err(invalid(
            "sph.outer_lip_radius",
            sph.outer_lip_radius,
            format!("≤ the valve plane outside the ports, {room} m"),
        ));
    }
    Ok(())
}

/// The deepest the apex may go (m): the long axis at twice the
/// end-diastolic volume, the bottom of the domain and of the fill lattice.
pub(super) fn deepest(g: &GeometryParameters) -> f64 {
    g.long_axis_at(2.0 * g.end_diastolic_volume())
}

/// The blood as solver parameters: ρ0, ν, c0, h/dx and gravity of `sph`,
/// negative pressure allowed and the transport velocity on, the adaptive
/// step capped at [`SphParameters::time_step`].
fn fluid_parameters(sph: &SphParameters) -> FluidParameters {
    let dx = sph.particle_spacing;
    let dt = sph.time_step();
    let mut fluid = FluidParameters::water(dx as f32);
    fluid.rest_density = sph.rest_density as f32;
    fluid.dynamic_viscosity = (sph.rest_density * sph.kinematic_viscosity) as f32;
    fluid.sound_speed = sph.sound_speed as f32;
    fluid.support_ratio = sph.support_ratio() as f32;
    fluid.gravity = sph.gravity.as_vec2();
    // Confined blood (no free surface): negative pressure is allowed, and
    // the transport velocity (Adami et al. 2013) keeps the particles
    // evenly spread where the jets shear them.
    fluid.clamp_negative_pressure = false;
    fluid.transport_pressure = fluid.rest_density * fluid.sound_speed * fluid.sound_speed;
    fluid.time_step = TimeStep::adaptive(dt as f32);
    fluid.scheme = sph.scheme;
    // Under DFSPH the blood fills its chamber, walls and held blood on every
    // side, and may pull: the confined solve, whose density solve also makes
    // the inflow buffer's rows meet ρ0 before they are released, and takes
    // the free blood's errors back in full each step (Bender's β = 1;
    // docs/heart.md §8). The transport velocity carried a particle out of
    // the atrial buffer's edge by 0.05 dx a step there until the run blew
    // up: left out.
    fluid.dfsph.solve = DfsphSolve::Confined;
    fluid.dfsph.density_peak_tolerance = Some(DFSPH_PEAK_TOLERANCE);
    if sph.scheme == FluidScheme::Dfsph {
        fluid.transport_pressure = 0.0;
    }
    fluid
}

/// The domain: the valve plane's width and the deepest apex, with the
/// stubs above, and 4 dx of margin all round.
fn domain(g: &GeometryParameters, dx: f64) -> Domain {
    let (ha, hao, w) = (
        g.atrial_stub_height,
        g.aortic_stub_height,
        g.valve_plane_half_width,
    );
    let deepest = deepest(g);
    let margin = 4.0 * dx;
    Domain {
        min: Vec2::new((-w - margin) as f32, (-deepest - margin) as f32),
        max: Vec2::new((w + margin) as f32, (ha.max(hao) + margin) as f32),
        periodic: Periodic::default(),
    }
}

/// The scene without particles: the ventricle along `wall` (kinematic) and
/// the valve plane of `ports` (static), both one-sided; the plugs active
/// where `valves_open` (mitral, aortic) says shut and the outlet buffer while
/// the aortic valve is open; the mitral inflow and the aortic outflow, closed
/// (the first step opens them). Returns the scene and where each item went.
pub(super) fn scene(
    g: &GeometryParameters,
    sph: &SphParameters,
    ports: &PortLayout,
    wall: &[DVec2],
    valves_open: (bool, bool),
) -> (Scene, SceneHandles) {
    let mut scene = Scene::empty(
        "heart",
        fluid_parameters(sph),
        domain(g, sph.particle_spacing),
    );
    scene.expected_speed = sph.expected_speed as f32;
    let (mitral_open, aortic_open) = valves_open;
    // Both walls are one-sided (layers on the solid side only, corners
    // filled as a closed container's): the ventricle has the blood on its
    // left walking from the left hinge over the apex, the plane on its right.
    let ventricle = push(
        &mut scene.walls,
        Wall::one_sided(wall.iter().map(|p| p.as_vec2()).collect(), FluidSide::Left)
            .with_motion(WallMotion::Kinematic),
    );
    let valve_plane = push(
        &mut scene.walls,
        Wall::one_sided(
            ports.plane.iter().map(|p| p.as_vec2()).collect(),
            FluidSide::Right,
        ),
    );
    let mut mitral_plug = ports.mitral_plug;
    mitral_plug.active = !mitral_open;
    let mitral_plug = push(&mut scene.holds, mitral_plug);
    let mut aortic_plug = ports.aortic_plug;
    aortic_plug.active = !aortic_open;
    let aortic_plug = push(&mut scene.holds, aortic_plug);
    let mitral_inflow = push(&mut scene.inflows, ports.inflow);
    let mut outlet = ports.outlet;
    outlet.active = aortic_open;
    let aortic_outlet = push(&mut scene.holds, outlet);
    let aortic_outflow = push(&mut scene.outflows, ports.outflow);
    let handles = SceneHandles {
        ventricle,
        valve_plane,
        mitral_plug,
        aortic_plug,
        aortic_outlet,
        mitral_inflow,
        aortic_outflow,
    };
    (scene, handles)
}

/// Pushes `item` and returns its index.
fn push<T>(list: &mut Vec<T>, item: T) -> usize {
    list.push(item);
    list.len() - 1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blood runs under the scheme its settings name; under DFSPH without
    /// the transport velocity (docs/heart.md §8).
    #[test]
    fn the_blood_runs_under_the_scheme_it_is_given() {
        let wcsph = fluid_parameters(&SphParameters::default());
        assert_eq!(wcsph.scheme, FluidScheme::Wcsph);
        assert!(wcsph.transport_pressure > 0.0);
        let dfsph = fluid_parameters(&SphParameters {
            scheme: FluidScheme::Dfsph,
            ..SphParameters::default()
        });
        assert_eq!(dfsph.scheme, FluidScheme::Dfsph);
        assert_eq!(dfsph.dfsph.solve, DfsphSolve::Confined);
        assert_eq!(dfsph.dfsph.density_relaxation, 1.0);
        assert_eq!(
            dfsph.dfsph.density_peak_tolerance,
            Some(DFSPH_PEAK_TOLERANCE)
        );
        assert_eq!(dfsph.transport_pressure, 0.0);
        assert_eq!(dfsph.time_step, wcsph.time_step);
    }
}
