//! Reduced-order model (seed section II, last part): the centre of pressure of the feet.
//!
//!   c = λ_L p_FL + λ_R p_FR,  λ_i = f_iz / (f_Lz + f_Rz).

use nalgebra::Vector3;

/// CoP of the two feet from their ground forces; None in flight (no vertical force), never NaN.
pub fn cop(feet: &[Vector3<f64>; 2], forces: &[Vector3<f64>; 2]) -> Option<Vector3<f64>> {
    let fz = [forces[0].z.max(0.0), forces[1].z.max(0.0)];
    let total = fz[0] + fz[1];
    if !(total > 0.0) {
        return None;
    }
    Some(feet[0] * (fz[0] / total) + feet[1] * (fz[1] / total))
}
