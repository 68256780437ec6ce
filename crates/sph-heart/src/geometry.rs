//! Geometry and wall motion of the 2-D long-axis ventricle (docs/heart.md §4).
//!
//! The cavity is the lower half of an ellipse (semi-axes `a` base to apex,
//! `b` across) under the valve plane y = 0. Wall node k has a material angle
//! θ_k ∈ [−π/2, π/2] (θ = 0 at the apex, ±π/2 at the hinges) and sits at
//!
//! `x_k = b_ED sin θ_k [1 − (1 − β) w_k]`, `y_k = −a(t) cos θ_k`,
//!
//! with `a(t) = a_ED (V/V_ED)^0.1497`, local weights
//! `w̃_k = (0.05 + T_a,k)/(0.05 + e)` tapered to the hinges,
//! `w_k = 1 + (w̃_k − 1) cos²θ_k`, and β chosen so that the single-plane
//! area–length volume `V = 8A²/(3πL)` (L = a(t)) equals the 0-D volume.
//! The cavity area is affine in β (every x_k is, and the shoelace area is
//! linear in the x's at fixed y's), so the 1-D root find is exact in one
//! step; [`VentricleGeometry::shape`] checks the residual.

use std::f64::consts::{FRAC_PI_2, PI};

use glam::DVec2;

use crate::error::{HeartError, invalid, positive};

/// Geometry of the ventricle, valve plane and stubs, in metres.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GeometryParameters {
    /// End-diastolic base-to-apex semi-axis a_ED (m). Default 0.08.
    pub long_axis: f64,
    /// End-diastolic half-width b_ED (m). Default 0.027.
    pub short_axis: f64,
    /// Exponent of the long-axis shortening `a = a_ED (V/V_ED)^k`. Default 0.1497.
    pub length_exponent: f64,
    /// Offset in the local weights `(offset + T_a)/(offset + e)`. Default 0.05.
    pub weight_offset: f64,
    /// Whether the local weights are tapered by cos²θ toward the hinges
    /// (default true; without it the late-activated base drives the hinges
    /// into the ports).
    pub taper: bool,
    /// Valve plane half-width (m): the rigid plane runs from −this to +this at y = 0. Default 0.027.
    pub valve_plane_half_width: f64,
    /// Mitral port `[x_min, x_max]` on the valve plane (m). Default [−0.016, −0.002].
    pub mitral_port: [f64; 2],
    /// Aortic port `[x_min, x_max]` (m). Default [0.002, 0.015].
    pub aortic_port: [f64; 2],
    /// Height of the atrial stub above the mitral port (m). Default 0.02.
    pub atrial_stub_height: f64,
    /// Height of the aortic root stub above the aortic port (m). Default 0.03.
    pub aortic_stub_height: f64,
}

impl Default for GeometryParameters {
    fn default() -> Self {
        Self {
            long_axis: 0.08,
            short_axis: 0.027,
            length_exponent: 0.1497,
            weight_offset: 0.05,
            taper: true,
            valve_plane_half_width: 0.027,
            mitral_port: [-0.016, -0.002],
            aortic_port: [0.002, 0.015],
            atrial_stub_height: 0.02,
            aortic_stub_height: 0.03,
        }
    }
}

impl GeometryParameters {
    /// Checks the fields: positive axes, ports ordered, disjoint and on the
    /// valve plane inside the end-diastolic cavity (|x| < b_ED), stubs > 0.
    pub fn validate(&self) -> Result<(), HeartError> {
        positive("geometry.long_axis", self.long_axis)?;
        positive("geometry.short_axis", self.short_axis)?;
        positive("geometry.weight_offset", self.weight_offset)?;
        positive("geometry.atrial_stub_height", self.atrial_stub_height)?;
        positive("geometry.aortic_stub_height", self.aortic_stub_height)?;
        if !(self.length_exponent.is_finite() && (0.0..1.0).contains(&self.length_exponent)) {
            return Err(invalid(
                "geometry.length_exponent",
                self.length_exponent,
                "a number in [0, 1)",
            ));
        }
        if self.valve_plane_half_width < self.short_axis {
            return Err(invalid(
                "geometry.valve_plane_half_width",
                self.valve_plane_half_width,
                format!("≥ short_axis = {}", self.short_axis),
            ));
        }
        let [m0, m1] = self.mitral_port;
        let [a0, a1] = self.aortic_port;
        let b = self.short_axis;
        if !(m0.is_finite() && m1.is_finite() && -b < m0 && m0 < m1 && m1 < a0 && a0 < a1 && a1 < b)
        {
            return Err(invalid(
                "geometry.mitral_port/aortic_port",
                format!("mitral {m0}..{m1}, aortic {a0}..{a1}"),
                format!("−b_ED < mitral_min < mitral_max < aortic_min < aortic_max < b_ED = {b}"),
            ));
        }
        Ok(())
    }

    /// End-diastolic area–length volume `(2/3) π a b²` (m³; 122.15 mL by default).
    pub fn end_diastolic_volume(&self) -> f64 {
        2.0 / 3.0 * PI * self.long_axis * self.short_axis * self.short_axis
    }

    /// Base-to-apex length `a(V) = a_ED (V/V_ED)^k` (m) at volume `volume` (m³).
    pub fn long_axis_at(&self, volume: f64) -> f64 {
        self.long_axis * (volume / self.end_diastolic_volume()).powf(self.length_exponent)
    }

    /// The cavity area (m²) whose area–length volume is `volume` (m³):
    /// `A = √(3π L V/8)` with `L = a(V)`.
    pub fn area_at(&self, volume: f64) -> f64 {
        (3.0 * PI * self.long_axis_at(volume) * volume / 8.0).sqrt()
    }
}

/// Area–length volume `8A²/(3πL)` (m³) of a cavity of area `area` (m²) and length `length` (m).
pub fn area_length_volume(area: f64, length: f64) -> f64 {
    8.0 * area * area / (3.0 * PI * length)
}

/// Arc length (m) of the ellipse `x = b sin θ, y = −a cos θ` from θ = −π/2 to
/// `theta` (composite Gauss–Legendre, 5 points on 64 panels).
pub fn ellipse_arc(a: f64, b: f64, theta: f64) -> f64 {
    const NODES: [f64; 5] = [
        -0.906_179_845_938_664,
        -0.538_469_310_105_683,
        0.0,
        0.538_469_310_105_683,
        0.906_179_845_938_664,
    ];
    const WEIGHTS: [f64; 5] = [
        0.236_926_885_056_189,
        0.478_628_670_499_366,
        0.568_888_888_888_889,
        0.478_628_670_499_366,
        0.236_926_885_056_189,
    ];
    let panels = 64;
    let (start, width) = (-FRAC_PI_2, (theta + FRAC_PI_2) / panels as f64);
    let mut sum = 0.0;
    for p in 0..panels {
        let centre = start + (p as f64 + 0.5) * width;
        for (x, w) in NODES.iter().zip(WEIGHTS) {
            let t = centre + 0.5 * width * x;
            sum += w * (b * b * t.cos().powi(2) + a * a * t.sin().powi(2)).sqrt();
        }
    }
    0.5 * width * sum
}

/// One instant of the wall: node positions and the scalars that made them.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallShape {
    /// Polyline vertices (m): the left hinge, the cable nodes in order, the
    /// right hinge (`nodes + 2` points).
    pub points: Vec<DVec2>,
    /// The contraction factor β (1 at end-diastole).
    pub beta: f64,
    /// Base-to-apex length L = a(t) (m).
    pub long_axis: f64,
    /// Cavity area A (m²) of the polygon closed by the valve plane.
    pub area: f64,
    /// |area–length volume − target| / target after the root find.
    pub volume_residual: f64,
}

impl WallShape {
    /// Hinge x positions `(left, right)` (m).
    pub fn hinges(&self) -> (f64, f64) {
        let n = self.points.len();
        (self.points[0].x, self.points[n - 1].x)
    }

    /// The smallest distance (m) from a hinge to the outer edge of the port
    /// next to it (mitral on the left, aortic on the right); negative when a
    /// hinge has moved into a port.
    pub fn hinge_clearance(&self, geometry: &GeometryParameters) -> f64 {
        let (left, right) = self.hinges();
        (geometry.mitral_port[0] - left).min(right - geometry.aortic_port[1])
    }
}

/// The ventricle's material description: the angles of the wall nodes.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VentricleGeometry {
    parameters: GeometryParameters,
    theta: Vec<f64>,
    arc_length: f64,
}

impl VentricleGeometry {
    /// `nodes` cell-centred nodes at equal end-diastolic arc length: node k
    /// at arc `(k + ½) L_arc/nodes` from the left hinge.
    pub fn new(parameters: GeometryParameters, nodes: usize) -> Result<Self, HeartError> {
        parameters.validate()?;
        if nodes < 3 {
            return Err(invalid("geometry.nodes", nodes, "at least 3 wall nodes"));
        }
        let (a, b) = (parameters.long_axis, parameters.short_axis);
        let arc_length = ellipse_arc(a, b, FRAC_PI_2);
        let spacing = arc_length / nodes as f64;
        let theta = (0..nodes)
            .map(|k| {
                // Mirror the right half from the left so the nodes are exactly
                // symmetric about the apex.
                let mirrored = k >= nodes.div_ceil(2);
                let j = if mirrored { nodes - 1 - k } else { k };
                let target = (j as f64 + 0.5) * spacing;
                let (mut low, mut high) = (-FRAC_PI_2, FRAC_PI_2);
                for _ in 0..60 {
                    let middle = 0.5 * (low + high);
                    if ellipse_arc(a, b, middle) < target {
                        low = middle;
                    } else {
                        high = middle;
                    }
                }
                let t = 0.5 * (low + high);
                if mirrored { -t } else { t }
            })
            .collect();
        Ok(Self {
            parameters,
            theta,
            arc_length,
        })
    }

    /// The geometry parameters.
    pub fn parameters(&self) -> &GeometryParameters {
        &self.parameters
    }

    /// Material angles θ_k (rad), one per cable node.
    pub fn angles(&self) -> &[f64] {
        &self.theta
    }

    /// End-diastolic arc length of the half ellipse, hinge to hinge (m).
    pub fn arc_length(&self) -> f64 {
        self.arc_length
    }

    /// Arc length of node k from the left hinge (m), end-diastolic.
    pub fn node_arc(&self, k: usize) -> f64 {
        (k as f64 + 0.5) * self.arc_length / self.theta.len() as f64
    }

    /// The wall at volume `volume` (m³) with per-node active tension
    /// `tension` (one per node, dimensionless) and mean activation `e`.
    pub fn shape(&self, volume: f64, tension: &[f64], mean_activation: f64) -> WallShape {
        let g = &self.parameters;
        let long_axis = g.long_axis_at(volume);
        let target_area = g.area_at(volume);
        let n = self.theta.len();
        // x_k = c_k + β d_k, with c_k = b sinθ (1 − w), d_k = b sinθ w.
        let mut fixed = Vec::with_capacity(n + 2);
        let mut slope = Vec::with_capacity(n + 2);
        let mut ys = Vec::with_capacity(n + 2);
        let mut push = |theta: f64, weight: f64| {
            let s = g.short_axis * theta.sin();
            fixed.push(s * (1.0 - weight));
            slope.push(s * weight);
            ys.push(-long_axis * theta.cos());
        };
        push(-FRAC_PI_2, 1.0);
        let denominator = g.weight_offset + mean_activation;
        for (k, &theta) in self.theta.iter().enumerate() {
            let local = (g.weight_offset + tension.get(k).copied().unwrap_or(0.0)) / denominator;
            let weight = if g.taper {
                1.0 + (local - 1.0) * theta.cos().powi(2)
            } else {
                local
            };
            push(theta, weight);
        }
        push(FRAC_PI_2, 1.0);
        ys[0] = 0.0;
        ys[n + 1] = 0.0;
        let area_of = |beta: f64| -> f64 {
            let m = ys.len();
            let x = |k: usize| fixed[k] + beta * slope[k];
            // Shoelace over the closed polygon (the closing edge lies on y = 0).
            let twice: f64 = (0..m)
                .map(|k| {
                    let j = (k + 1) % m;
                    x(k) * ys[j] - x(j) * ys[k]
                })
                .sum();
            0.5 * twice
        };
        let (a0, a1) = (area_of(0.0), area_of(1.0));
        let beta = (target_area - a0) / (a1 - a0);
        let area = area_of(beta);
        let points = (0..ys.len())
            .map(|k| DVec2::new(fixed[k] + beta * slope[k], ys[k]))
            .collect();
        let volume_residual = (area_length_volume(area, long_axis) - volume).abs() / volume;
        WallShape {
            points,
            beta,
            long_axis,
            area,
            volume_residual,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_ellipse_volume_and_area_length_rule() {
        let g = GeometryParameters::default();
        // (2/3) π a b² = 122.15 mL.
        assert!((crate::units::to_ml(g.end_diastolic_volume()) - 122.15).abs() < 0.01);
        let area = PI * g.long_axis * g.short_axis / 2.0;
        let v = area_length_volume(area, g.long_axis);
        assert!((v - g.end_diastolic_volume()).abs() < 1e-12);
        assert!((g.area_at(g.end_diastolic_volume()) - area).abs() < 1e-12);
    }

    #[test]
    fn end_diastolic_shape_is_the_ellipse_and_beta_is_one() {
        let geometry = VentricleGeometry::new(GeometryParameters::default(), 72).expect("ok");
        let n = geometry.angles().len();
        let shape = geometry.shape(
            geometry.parameters().end_diastolic_volume(),
            &vec![0.0; n],
            0.0,
        );
        // The polygon is inscribed in the ellipse, so β is a hair above 1.
        assert!((shape.beta - 1.0).abs() < 2e-3, "{}", shape.beta);
        assert!(shape.volume_residual < 1e-12);
        // Symmetric angles.
        for k in 0..n {
            assert_eq!(geometry.angles()[k], -geometry.angles()[n - 1 - k]);
        }
        assert!(
            (geometry.arc_length() - 0.17855).abs() < 2e-4,
            "{}",
            geometry.arc_length()
        );
    }

    #[test]
    fn contraction_starts_at_the_apex_and_spares_the_hinges() {
        let geometry = VentricleGeometry::new(GeometryParameters::default(), 72).expect("ok");
        let n = geometry.angles().len();
        // Apex half active, base not yet.
        let tension: Vec<f64> = geometry
            .angles()
            .iter()
            .map(|t| if t.abs() < 0.5 { 0.8 } else { 0.0 })
            .collect();
        let e = tension.iter().sum::<f64>() / n as f64;
        let volume = 0.8 * geometry.parameters().end_diastolic_volume();
        let shape = geometry.shape(volume, &tension, e);
        assert!(shape.volume_residual < 1e-12);
        assert!(shape.beta < 1.0);
        let relaxed = geometry.shape(volume, &vec![0.0; n], 0.0);
        // The active apex region is drawn in more than in a uniform contraction.
        let mid = n / 2 + 3;
        assert!(shape.points[mid + 1].x.abs() < relaxed.points[mid + 1].x.abs());
        // Hinges move with β only.
        let (left, right) = shape.hinges();
        assert!((right - geometry.parameters().short_axis * shape.beta).abs() < 1e-15);
        assert!((left + right).abs() < 1e-15);
    }
}
