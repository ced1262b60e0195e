//! The settings of one closed-loop run that are not the controller's, declared once: the
//! Python functions' defaults, the sweep's columns and the command line's options read them.

use crate::numerics::integrate::Method;
use crate::schema::{Range, scalar_table};

scalar_table! {
    /// Settings of one closed-loop run that are not the controller's.
    pub struct WalkSettings, owner "" {
        /// Simulated time.
        duration: f64 = 10.0, "s", Range::NON_NEGATIVE;
        /// Integrator step; must divide the controller period.
        dt: f64 = 1e-3, "s", Range::POSITIVE;
        /// Integrator: "verlet" (Störmer–Verlet with implicit contact, second order),
        /// "semi_implicit" (symplectic Euler, first order) or "rk4" (explicit; at 1 ms the stiff
        /// friction is beyond its stability bound).
        method: Method = Method::default(), "", Range::ANY;
        /// Record every n-th controller tick; 0 keeps no per-tick channels (the summary and the
        /// events only: what a batch needs). Past the run's ticks, only the first is recorded.
        record_every: usize = 1, "", Range::closed(0.0, 1e15);
        /// Averages of the summary start at this time (or half the run when it is shorter than
        /// settle + 1 s).
        settle: f64 = 5.0, "s", Range::NON_NEGATIVE;
        /// Height of the soles above the ground at the start, when no start state is given (the
        /// standing pose, dropped).
        drop_height: f64 = 0.02, "m", Range::ANY;
        /// Limit-cycle criterion: the stride-to-stride change of the reduced state (max norm, SI
        /// units) below which a stride counts as converged.
        converged_tol: f64 = 1e-3, "SI", Range::POSITIVE;
        /// Limit-cycle criterion: how many strides in a row must change by less than
        /// converged_tol.
        converged_strides: usize = 5, "", Range::closed(1.0, 1e9);
    }
}

impl WalkSettings {
    /// Settings are checked field by field; there is no rule between them here (the step's
    /// relation to the controller period is checked where both are known).
    pub fn validate(&self) -> crate::error::Result<()> {
        self.check_fields()
    }
}
