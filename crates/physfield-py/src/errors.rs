//! The exceptions of `physfield._core`, and the one mapping from core errors and panics.

use physfield_core as core;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

create_exception!(physfield._core, PhysFieldError, PyValueError, "Base class of PhysField errors.");
create_exception!(
    physfield._core,
    ConfigError,
    PhysFieldError,
    "A config value is unknown or out of range."
);
create_exception!(
    physfield._core,
    InputError,
    PhysFieldError,
    "An argument has a wrong shape or value."
);

/// The one conversion from core errors, so every call site raises the same way.
pub fn py_err(e: core::Error) -> PyErr {
    match e {
        core::Error::Config { .. } => ConfigError::new_err(e.to_string()),
        core::Error::Input { .. } => InputError::new_err(e.to_string()),
    }
}

/// A panic caught in `call`, should one ever happen: a `PhysFieldError` naming the call,
/// never a `PanicException`.
pub fn panic_error(call: &str, panic: Box<dyn std::any::Any + Send>) -> PyErr {
    let what = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string());
    PhysFieldError::new_err(format!(
        "{call}: internal error ({what}); please report it with the config and seed"
    ))
}
