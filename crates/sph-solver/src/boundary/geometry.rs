//! Plane geometry the walls use, as free functions over point lists: the
//! crossing-number point-in-polygon test and the closest point on a segment.
//!
//! Each comes in `f32` ([`Vec2`]) and `f64` ([`DVec2`]) from one body (a
//! macro), with the same operations in the same order, so a caller that
//! works in `f64` (the heart builds its scene in `f64`) gets the solver's own
//! formula, not a copy of it.

use glam::{DVec2, Vec2};

macro_rules! plane_geometry {
    ($point:ty, $scalar:ty, $contains:ident, $closest:ident, $distance:ident) => {
        /// Whether `p` lies inside the closed polygon `polygon` (the last
        /// vertex joins the first), by the crossing-number rule.
        pub fn $contains(polygon: &[$point], p: $point) -> bool {
            let n = polygon.len();
            let mut inside = false;
            for k in 0..n {
                let (a, b) = (polygon[k], polygon[(k + 1) % n]);
                if (a.y > p.y) != (b.y > p.y) {
                    let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                    if p.x < x {
                        inside = !inside;
                    }
                }
            }
            inside
        }

        /// The point of segment `a`–`b` closest to `p`, and where it lies
        /// along the segment (0 at `a`, 1 at `b`).
        #[inline]
        pub fn $closest(p: $point, a: $point, b: $point) -> ($point, $scalar) {
            let ab = b - a;
            let along = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
            (a + along * ab, along)
        }

        /// Distance from `p` to segment `a`–`b`.
        #[inline]
        pub fn $distance(p: $point, a: $point, b: $point) -> $scalar {
            p.distance($closest(p, a, b).0)
        }
    };
}

plane_geometry!(
    Vec2,
    f32,
    polygon_contains,
    closest_on_segment,
    segment_distance
);
plane_geometry!(
    DVec2,
    f64,
    polygon_contains_f64,
    closest_on_segment_f64,
    segment_distance_f64
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_precisions_agree_on_a_square() {
        let square = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        let wide: Vec<DVec2> = square.iter().map(|v| v.as_dvec2()).collect();
        for p in [Vec2::splat(0.5), Vec2::new(1.5, 0.5), Vec2::new(0.5, -0.1)] {
            assert_eq!(
                polygon_contains(&square, p),
                polygon_contains_f64(&wide, p.as_dvec2())
            );
        }
        assert!(polygon_contains(&square, Vec2::splat(0.5)));
        let (c, along) = closest_on_segment(Vec2::new(0.25, 1.0), Vec2::ZERO, Vec2::X);
        assert_eq!((c, along), (Vec2::new(0.25, 0.0), 0.25));
        assert_eq!(
            segment_distance_f64(DVec2::new(2.0, 0.0), DVec2::ZERO, DVec2::X),
            1.0
        );
    }
}
