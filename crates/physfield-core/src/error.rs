//! The one error type of the core; the bindings map each variant to a Python exception.

/// Everything that can go wrong in the core is a bad value handed to it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A configuration value is missing, unknown, or out of its allowed range.
    #[error("config {field}: {message}")]
    Config { field: String, message: String },
    /// An array or scalar argument has the wrong shape, length, or a non-finite value.
    #[error("{name}: {message}")]
    Input { name: String, message: String },
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn config(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Config { field: field.into(), message: message.into() }
    }

    pub fn input(name: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Input { name: name.into(), message: message.into() }
    }
}

/// Rejects NaN and infinities in an input array, naming the argument and the index.
pub fn check_finite(name: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => {
            Err(Error::input(name, format!("element {i} is {} (must be finite)", values[i])))
        }
        None => Ok(()),
    }
}
