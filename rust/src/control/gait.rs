//! Gait state machine: a short standing phase after the drop, then alternating single support.
//! The swing foot's touchdown (ground force) ends the step once a minimum fraction of the
//! nominal step time has passed; the nominal time times `max_swing_fraction` is the guard.

use nalgebra::Vector3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Both legs hold the body until `until` (landing after the drop).
    Standing { until: f64 },
    /// Single support on `stance`; the other foot swings from `lift_off` since `since`.
    Single { stance: usize, since: f64, lift_off: Vector3<f64> },
    /// Optional double support after a touchdown, until `until`, then `next_swing` lifts.
    Double { until: f64, next_swing: usize },
}

impl Phase {
    /// Stance foot index, or None when both feet support.
    pub fn stance(&self) -> Option<usize> {
        match self {
            Phase::Single { stance, .. } => Some(*stance),
            _ => None,
        }
    }

    /// Fraction of the nominal step elapsed (single support), else 0.
    pub fn progress(&self, t: f64, step_time: f64) -> f64 {
        match self {
            Phase::Single { since, .. } => (t - since) / step_time,
            _ => 0.0,
        }
    }

    /// Numeric code for recording: 0 standing, 1 left stance, 2 right stance, 3 double.
    pub fn code(&self) -> u8 {
        match self {
            Phase::Standing { .. } => 0,
            Phase::Single { stance, .. } => 1 + *stance as u8,
            Phase::Double { .. } => 3,
        }
    }
}
