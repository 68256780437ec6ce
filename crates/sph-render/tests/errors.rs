//! Bad input is rejected with an error naming what is wrong, never a panic.

use glam::Vec2;
use sph_render::{CpuRenderer, Rect, RenderError, Scene, Style, Wall};

fn check(
    scene: &Scene<'_>,
    style: &Style,
    size: (u32, u32),
    expected: impl Fn(&RenderError) -> bool,
) {
    let result = CpuRenderer::new().render(scene, style, size.0, size.1);
    match result {
        Err(e) => {
            assert!(expected(&e), "unexpected error: {e}");
            assert!(!e.to_string().is_empty());
        }
        Ok(_) => panic!("bad input was accepted"),
    }
}

#[test]
fn bad_input_is_rejected_with_a_named_error() {
    let world = Rect::new(Vec2::ZERO, Vec2::ONE);
    let points = [Vec2::splat(0.5), Vec2::splat(0.25)];
    let style = Style::points(0.01);
    check(&Scene::new(world, &points), &style, (0, 10), |e| {
        matches!(e, RenderError::InvalidSize { .. })
    });
    check(&Scene::new(world, &points), &style, (10, 100_000), |e| {
        matches!(e, RenderError::InvalidSize { .. })
    });
    check(
        &Scene::new(Rect::new(Vec2::ONE, Vec2::ZERO), &points),
        &style,
        (10, 10),
        |e| matches!(e, RenderError::InvalidWorld { .. }),
    );
    check(
        &Scene::new(Rect::new(Vec2::ZERO, Vec2::new(f32::NAN, 1.0)), &points),
        &style,
        (10, 10),
        |e| matches!(e, RenderError::InvalidWorld { .. }),
    );
    check(
        &Scene::new(world, &points).with_scalars(&[1.0]),
        &style,
        (10, 10),
        |e| {
            matches!(
                e,
                RenderError::LengthMismatch {
                    what: "scalars",
                    found: 1,
                    expected: 2,
                    ..
                }
            )
        },
    );
    let ring = [Vec2::ZERO, Vec2::X, Vec2::ONE];
    let walls = [Wall::polygon(&ring).with_scalars(&[1.0, 2.0])];
    check(
        &Scene::new(world, &points).with_walls(&walls),
        &style,
        (10, 10),
        |e| {
            matches!(
                e,
                RenderError::LengthMismatch {
                    what: "wall scalars",
                    ..
                }
            )
        },
    );
    let mut bad = Style::surface(0.01);
    bad.surface.particle_spacing = -1.0;
    check(&Scene::new(world, &points), &bad, (10, 10), |e| {
        matches!(
            e,
            RenderError::InvalidStyle {
                field: "surface.particle_spacing",
                ..
            }
        )
    });
    let mut bad = Style::points(f32::INFINITY);
    bad.wall_thickness = 1.0;
    check(&Scene::new(world, &points), &bad, (10, 10), |e| {
        matches!(
            e,
            RenderError::InvalidStyle {
                field: "particle_radius",
                ..
            }
        )
    });
}

#[test]
fn non_finite_particles_are_skipped_not_fatal() {
    let world = Rect::new(Vec2::ZERO, Vec2::ONE);
    let points = [
        Vec2::splat(0.5),
        Vec2::new(f32::NAN, 0.5),
        Vec2::splat(f32::INFINITY),
    ];
    let scalars = [1.0, f32::NAN, 2.0];
    let scene = Scene::new(world, &points).with_scalars(&scalars);
    for style in [Style::points(0.05), Style::surface(0.05)] {
        let image = CpuRenderer::new()
            .render(&scene, &style, 64, 48)
            .expect("renders");
        assert_eq!(image.dimensions(), (64, 48));
    }
}

#[test]
fn the_camera_letterboxes_and_centres_the_world() {
    // A square world in a wide image: bars left and right, a centred disc.
    let world = Rect::new(Vec2::ZERO, Vec2::ONE);
    let points = [Vec2::splat(0.5)];
    let mut style = Style::points(0.1);
    style.color_bar = None;
    let image = CpuRenderer::new()
        .render(&Scene::new(world, &points), &style, 200, 100)
        .expect("renders");
    let letterbox = image.get_pixel(10, 50);
    let background = image.get_pixel(60, 5);
    let disc = image.get_pixel(100, 50);
    assert_ne!(
        letterbox, background,
        "letterbox and world background differ"
    );
    assert_ne!(disc, background, "the disc is drawn at the centre");
    assert_eq!(
        image.get_pixel(10, 50),
        image.get_pixel(190, 50),
        "symmetric bars"
    );
    // Radius 0.1 of a 100-pixel world is 10 pixels: 12 pixels out is background.
    assert_eq!(image.get_pixel(112, 50), background);
}
