//! Foot placement from the capture point with thrust (seed section III): the linear pendulum
//! at height z0 with g' = g − F_z,thrust / m (virtual buoyancy), ω' = √(g'/z0), and the
//! divergent component ξ = c + ċ/ω' (the seed's capture point). Over a step with the CoP fixed
//! at p, ξ(t) = p + (ξ₀ − p) e^{ω' t}. Placing the next foot at ξ(T) − b gives the next step
//! the offset b; a periodic gait with step length L and step time T needs
//!   sagittal   b_x = L / (e^{ω'T} − 1)      (every step the same),
//!   frontal    b_y = L_y / (1 + e^{ω'T})    (period two, L_y = ± step width),
//! where L_y is the lateral step the new stance foot takes at the end of its step
//! (derivation: docs/model.md, "Walking controller"). The thrust's pitching moment about the CoM
//! shifts the pendulum's effective pivot: with L̇ ≈ 0 the ground force must pass d = M_y/F_z
//! ahead of the pivot the LIP assumes, so the foot goes d further forward (and −M_x/F_z
//! sideways).

use nalgebra::Vector2;

/// ω' of the thrust-lightened pendulum; None if the thrust carries the whole weight.
pub fn omega(g: f64, lift: f64, mass: f64, z0: f64) -> Option<f64> {
    let g_eff = g - lift / mass;
    if g_eff > 0.0 && z0 > 0.0 { Some((g_eff / z0).sqrt()) } else { None }
}

/// Sagittal and frontal offsets b of the periodic gait (heading frame).
pub fn periodic_offset(step_length: f64, lateral_step: f64, omega: f64, step_time: f64) -> Vector2<f64> {
    let e = (omega * step_time).exp();
    Vector2::new(step_length / (e - 1.0), lateral_step / (1.0 + e))
}

/// Capture point ξ predicted at the end of the step, `remaining` seconds ahead, for CoM
/// position/velocity (horizontal, heading frame) about the effective pivot, with a horizontal
/// thrust acceleration `a_t` held over the step: ẍ = ω²(x − p) + a_t moves the pendulum's
/// equilibrium to p − a_t/ω² (the x* of docs/capture_point.md), about which ξ diverges.
pub fn predicted_capture_point(com: &Vector2<f64>, com_vel: &Vector2<f64>, pivot: &Vector2<f64>, omega: f64, remaining: f64, a_t: &Vector2<f64>) -> Vector2<f64> {
    let xi = com + com_vel / omega;
    let eq = pivot - a_t / (omega * omega);
    eq + (xi - eq) * (omega * remaining.max(0.0)).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periodic_offsets_reproduce_the_orbit() {
        // Integrate ξ̇ = ω(ξ − p) over steps placed by the law: ξ − p must repeat.
        let (w, t) = (3.7, 0.35);
        let (l, wy) = (0.1, 0.13);
        let mut p = Vector2::new(0.0, wy / 2.0);
        let mut lat = -wy; // left stance: next step goes right
        let mut xi = p + periodic_offset(l, lat, w, t);
        let mut offsets = vec![];
        for _ in 0..6 {
            let xi_t = p + (xi - p) * (w * t).exp();
            let next_lat = -lat;
            let b = periodic_offset(l, next_lat, w, t);
            let next = xi_t - b;
            assert!((next.x - p.x - l).abs() < 1e-12, "step length {}", next.x - p.x);
            assert!((next.y - p.y - lat).abs() < 1e-12, "step width {}", next.y - p.y);
            p = next;
            xi = xi_t;
            lat = next_lat;
            offsets.push(xi - p);
        }
        assert!((offsets[0] - offsets[2]).norm() < 1e-12 && (offsets[1] - offsets[3]).norm() < 1e-12);
    }
}
