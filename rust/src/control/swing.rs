//! Swing-foot trajectory: a quintic blend (zero velocity and acceleration at both ends) from
//! lift-off to the placement target, with a clearance bump of the given apex height, ending
//! slightly below the ground so that touchdown happens near the nominal step time.

use nalgebra::Vector3;

/// Quintic blend σ(s) = 10s³ − 15s⁴ + 6s⁵ and its derivative dσ/ds, s clamped to [0, 1].
#[inline]
pub fn blend(s: f64) -> (f64, f64) {
    let s = s.clamp(0.0, 1.0);
    (s * s * s * (10.0 + s * (-15.0 + 6.0 * s)), 30.0 * s * s * (1.0 - s) * (1.0 - s))
}

/// Desired swing-foot position and velocity (inertial) at time `t` since lift-off.
/// Past the step time the foot keeps descending at `descend_speed` until it touches down.
pub fn reference(
    start: &Vector3<f64>,
    target: &Vector3<f64>,
    apex: f64,
    step_time: f64,
    t: f64,
    descend_speed: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    if t >= step_time {
        let late = t - step_time;
        return (target - Vector3::z() * (descend_speed * late), -Vector3::z() * descend_speed);
    }
    let s = t / step_time;
    let (sig, dsig) = blend(s);
    let mut p = start + (target - start) * sig;
    let mut v = (target - start) * (dsig / step_time);
    // Clearance bump 16 s²(1 − s)²: apex at s = ½, zero slope at both ends.
    let bump = 16.0 * s * s * (1.0 - s) * (1.0 - s);
    let dbump = 32.0 * s * (1.0 - s) * (1.0 - 2.0 * s);
    p.z += apex * bump;
    v.z += apex * dbump / step_time;
    (p, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectory_meets_its_ends_and_apex() {
        let a = Vector3::new(0.0, 0.1, 0.0);
        let b = Vector3::new(0.2, 0.05, -0.003);
        let (p0, v0) = reference(&a, &b, 0.05, 0.4, 0.0, 0.2);
        let (p1, v1) = reference(&a, &b, 0.05, 0.4, 0.4 - 1e-12, 0.2);
        assert!((p0 - a).norm() < 1e-12 && v0.norm() < 1e-12);
        assert!((p1 - b).norm() < 1e-9 && v1.norm() < 1e-9);
        let (pm, _) = reference(&a, &b, 0.05, 0.4, 0.2, 0.2);
        assert!((pm.z - (0.5 * (a.z + b.z) + 0.05)).abs() < 1e-12);
    }
}
