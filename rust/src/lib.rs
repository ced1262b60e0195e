//! harpy-rs: full-dynamics simulation of the Harpy biped (seed paper, section II), its
//! reduced-order VLIP model and the thrust-aware capture-point law (section III), and the
//! closed-loop walking controller built on them (section IV).
//!
//! The core is plain Rust; the pyo3 binding layer lives in `py/` behind the `python` feature.

pub mod control;
pub mod error;
pub mod memory;
pub mod model;
pub mod numerics;
pub mod rom;
pub mod schema;
pub mod sim;

#[cfg(feature = "python")]
mod py;

pub use error::{HarpyError, Result};
pub use model::dynamics::{BodyForce, Inputs, Model};
pub use model::params::Params;
pub use model::state::State;
pub use model::terrain::Terrain;
pub use numerics::integrate::{Method, Stepper};

/// The instruction-set level this build was compiled for: "x86-64-v3" (the Python extension's
/// second build on x86-64 Linux, build.rs, or a build with `RUSTFLAGS="-C
/// target-cpu=x86-64-v3"`), "x86-64" (the baseline) or the architecture's name.
pub const BUILD_TARGET: &str = if cfg!(target_arch = "x86_64") {
    if cfg!(all(target_feature = "avx2", target_feature = "fma", target_feature = "bmi2")) {
        "x86-64-v3"
    } else {
        "x86-64"
    }
} else {
    std::env::consts::ARCH
};
