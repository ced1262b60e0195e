//! Recording of a closed-loop walk: per-sample channels (decimated) and the touchdown events,
//! each located between integrator steps by interpolating the foot's signed distance to the
//! ground (not the nearest sample), with the state interpolated to that instant.

use crate::so3;
use crate::state::{NX, State};
use nalgebra::Vector3;

#[derive(Debug, Clone, Copy)]
pub struct Touchdown {
    pub t: f64,
    /// 0 left, 1 right.
    pub foot: usize,
    pub position: Vector3<f64>,
    pub state: [f64; NX],
}

/// State at the fraction α ∈ [0, 1] between two consecutive states: R_B along the geodesic,
/// everything else linearly.
pub fn interpolate(a: &State, b: &State, alpha: f64) -> State {
    let mut out = State::from_slice_unchecked(
        &a.to_array().iter().zip(b.to_array().iter()).map(|(u, v)| u + alpha * (v - u)).collect::<Vec<f64>>(),
    );
    out.r = a.r * so3::exp(&(so3::log(&(a.r.transpose() * b.r)) * alpha));
    out
}

/// Channels recorded per sample, row-major.
#[derive(Debug, Clone, Default)]
pub struct WalkRecord {
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub u_joint: Vec<f64>,
    pub knee_torque: Vec<f64>,
    pub u_thrust: Vec<f64>,
    pub thrust_requested: Vec<f64>,
    pub thrust_saturated: Vec<bool>,
    pub u_ground: Vec<f64>,
    pub cop: Vec<f64>,
    pub cop_valid: Vec<bool>,
    pub capture_point: Vec<f64>,
    pub target: Vec<f64>,
    pub omega: Vec<f64>,
    /// −1 double/standing, 0 left, 1 right.
    pub stance: Vec<i8>,
    /// Gait phase code: 0 standing, 1 left stance, 2 right stance, 3 double support.
    pub phase: Vec<u8>,
    /// Elapsed fraction of the nominal step.
    pub progress: Vec<f64>,
    pub touchdowns: Vec<Touchdown>,
    /// Ground forces applied over every integrator step are summed here for the impulse.
    pub status: crate::sim::Status,
    pub message: String,
    /// Time reached (the last good state's time), s.
    pub t_end: f64,
    pub steps: usize,
}

impl WalkRecord {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

impl Default for crate::sim::Status {
    fn default() -> Self {
        crate::sim::Status::Ok
    }
}
