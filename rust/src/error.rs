//! The one error type of the core. Every variant names the offending field so that the Python
//! layer can show "field: expected …, got …" without guessing.

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum HarpyError {
    /// A parameter violates a physical rule (negative mass, non-PD inertia, μ_c > μ_s, …).
    #[error("invalid parameter {field}: {rule} (got {got})")]
    InvalidParameter { field: String, rule: String, got: String },

    /// An input array or scalar has the wrong shape or a value outside its domain.
    #[error("{field}: expected {expected}, got {got}")]
    InvalidInput { field: String, expected: String, got: String },

    /// The reduced-order model does not apply (e.g. thrust at or above the weight: g' <= 0).
    #[error("not capturable by stepping: {0}")]
    NotCapturable(String),

    /// The user interrupted a long call (Ctrl-C).
    #[error("interrupted")]
    Interrupted,

    /// A numerical failure inside the core that is not the caller's fault.
    #[error("numerical failure: {0}")]
    Numerical(String),

    /// A request sized by `field` needs more memory than the process can get.
    #[error(
        "{field}: the request needs {bytes} bytes, more than the {available} this process can still allocate (the smallest of its address-space limit, its cgroup's limit and the system's available memory)"
    )]
    OutOfMemory { field: String, bytes: u128, available: u64 },

    /// A bug: a panic caught in the core (a run of a batch keeps it as its status).
    #[error("internal error: {0} (a bug of harpy-rs: please report it with the call that caused it)")]
    Internal(String),
}

impl HarpyError {
    pub fn input(field: impl Into<String>, expected: impl Into<String>, got: impl ToString) -> Self {
        HarpyError::InvalidInput { field: field.into(), expected: expected.into(), got: readable(got.to_string()) }
    }

    pub fn param(field: impl Into<String>, rule: impl Into<String>, got: impl ToString) -> Self {
        HarpyError::InvalidParameter { field: field.into(), rule: rule.into(), got: readable(got.to_string()) }
    }
}

/// A number as a message shows it: Rust prints an f64 with every digit (1e300 as 301 of them);
/// a long one is written with an exponent instead.
pub fn readable(text: String) -> String {
    match text.parse::<f64>() {
        Ok(v) if text.len() > 18 && v.is_finite() => format!("{v:e}"),
        _ => text,
    }
}

/// `readable` for a number.
pub fn num(v: f64) -> String {
    readable(v.to_string())
}

pub type Result<T> = std::result::Result<T, HarpyError>;

/// Rejects NaN/inf in a named slice, reporting the first bad index and value.
pub fn check_finite(field: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(HarpyError::input(format!("{field}[{i}]"), "a finite number", values[i])),
    }
}

/// Runs `f`; a panic in it (a bug) becomes `HarpyError::Internal` with the panic's text, so that
/// it reaches Python as hr.InternalError (an Exception, unlike pyo3's PanicException) or as a
/// batch run's status.
pub fn catch_panic<T>(f: impl FnOnce() -> Result<T>) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .unwrap_or_else(|payload| Err(HarpyError::Internal(panic_message(&payload))))
}

/// The text of a caught panic.
pub fn panic_message(payload: &Box<dyn std::any::Any + Send>) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}
