//! Leg inverse kinematics for the paper's leg (eqs. pos_com, pos_other with the l4(φ_k)
//! linkage): joint angles (γ_h, φ_h, φ_k) that put the foot at a point given relative to p_B in
//! body coordinates. Damped Newton on the 3×3 foot Jacobian, warm-started from the last
//! solution (one or two iterations per control tick).

use crate::kinematics::Geometry;
use crate::so3::{rot_x, rot_y};
use nalgebra::{Matrix3, Vector3};

/// Knee range kept by the solver, rad: at −0.6 the foot is folded up behind the knee, at π/2
/// the linkage is fully stretched (leg-length singularity).
pub const KNEE_MIN: f64 = -0.6;
pub const KNEE_MAX: f64 = 1.4;

/// Foot position relative to p_B (body coordinates) and its Jacobian with respect to
/// (γ_h, φ_h, φ_k) for leg `side`.
pub fn foot_and_jacobian(geo: &Geometry, side: usize, q: &[f64; 3]) -> (Vector3<f64>, Matrix3<f64>) {
    let rp = rot_x(q[0]);
    let rt = rp * rot_y(q[1]);
    let r_p = geo.l1[side];
    let r_h = r_p + rp * geo.l2[side];
    let (l4, dl4) = geo.l4(q[2]);
    let r_f = r_h + rt * (geo.l3[side] + l4);
    let z_h = rp * Vector3::y();
    let j = Matrix3::from_columns(&[Vector3::x().cross(&(r_f - r_p)), z_h.cross(&(r_f - r_h)), rt * dl4]);
    (r_f, j)
}

/// Foot-position tolerance of the solver, m. Converged to near round-off so that the joint
/// references do not depend on the warm start (the Poincaré analysis differentiates the closed
/// loop); from the last tick's predicted solution one Newton step gets there.
pub const TOL: f64 = 1e-11;

#[derive(Debug, Clone, Copy)]
pub struct IkSolution {
    pub q: [f64; 3],
    /// Distance between the reached and the asked foot position, m.
    pub residual: f64,
    /// Jacobian at the solution (for joint-rate references).
    pub jacobian: Matrix3<f64>,
}

/// Solves for the joint angles that reach `target`; unreachable targets give the closest
/// reachable point (damped least squares), with the residual reported.
pub fn solve(geo: &Geometry, side: usize, target: &Vector3<f64>, q0: &[f64; 3]) -> IkSolution {
    const DAMPING: f64 = 1e-6;
    let mut q = *q0;
    q[2] = q[2].clamp(KNEE_MIN, KNEE_MAX);
    let (mut r, mut j) = foot_and_jacobian(geo, side, &q);
    for it in 0..12 {
        let e = target - r;
        // Always one Newton step from the warm start (then the result is a smooth function of
        // the target, not of a stopping test), more only if that did not converge.
        if it > 0 && e.norm() < TOL {
            break;
        }
        let jt = j.transpose();
        let dq = (jt * j + Matrix3::identity() * DAMPING).try_inverse().map(|inv| inv * jt * e).unwrap_or_else(Vector3::zeros);
        // Cap the step so one tick never jumps across the workspace.
        let scale = (0.3 / dq.amax().max(1e-300)).min(1.0);
        for k in 0..3 {
            q[k] += scale * dq[k];
        }
        q[2] = q[2].clamp(KNEE_MIN, KNEE_MAX);
        (r, j) = foot_and_jacobian(geo, side, &q);
    }
    IkSolution { q, residual: (target - r).norm(), jacobian: j }
}

/// Joint rates that move the foot with relative velocity `rdot` (body coordinates).
pub fn joint_rates(sol: &IkSolution, rdot: &Vector3<f64>) -> [f64; 3] {
    match sol.jacobian.try_inverse() {
        Some(inv) => {
            let v = inv * rdot;
            [v.x, v.y, v.z]
        }
        None => [0.0; 3],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;

    #[test]
    fn ik_inverts_forward_kinematics() {
        for p in [Params::harpy(), Params::lab()] {
            let geo = Geometry::new(&p);
            for side in 0..2 {
                for q in [[0.05, -0.5, 0.4], [-0.1, 0.3, 0.9], [0.2, -0.9, 0.2]] {
                    let (target, _) = foot_and_jacobian(&geo, side, &q);
                    let sol = solve(&geo, side, &target, &[0.0, -0.4, 0.6]);
                    assert!(sol.residual < TOL, "residual {} for {q:?}", sol.residual);
                }
            }
        }
    }
}
