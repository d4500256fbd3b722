//! The one error type of the core.
//!
//! Every fallible function of the core returns [`HoprsError`]; the Python binding maps each variant to one
//! exception class, so a message written here is the message a user reads.

/// What can go wrong in hoprs: an invalid setting (refused before any work starts) or a numerical failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HoprsError {
    /// A setting is outside its allowed range; `field` is the user-facing name, `allowed` the range.
    #[error("{field} must be {allowed}, got {got}")]
    InvalidSetting {
        /// The user-facing name of the setting, e.g. `Problem.duration`.
        field: String,
        /// The allowed range in words, e.g. `finite and > 0`.
        allowed: String,
        /// The offending value, formatted.
        got: String,
    },
    /// An array has the wrong length.
    #[error("{field} must have length {expected}, got {got}")]
    Shape {
        /// The user-facing name of the array.
        field: String,
        /// The expected length.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// The request is valid but no motion within the robot's limits meets it; the message names the limits
    /// in the way.
    #[error("{0}")]
    Infeasible(String),
    /// No motion found meets the request, yet the search for `theta(T)`'s reach within the limits cannot
    /// refuse it: the target lies within the reach found, or an extreme of it did not converge.
    #[error("{0}")]
    Undecided(String),
    /// A computation could not produce a finite result (e.g. the adaptive integrator's step underflowed).
    #[error("{0}")]
    Numerical(String),
}

/// Shorthand for results of the core.
pub type Result<T> = std::result::Result<T, HoprsError>;

impl HoprsError {
    /// An [`HoprsError::InvalidSetting`] for `field`, stating the `allowed` range and the value `got`.
    pub fn invalid(field: &str, allowed: &str, got: impl std::fmt::Display) -> Self {
        let got = got.to_string();
        Self::InvalidSetting {
            field: field.to_owned(),
            allowed: allowed.to_owned(),
            got: got.parse::<f64>().map_or(got.clone(), |x| {
                if got.len() > 16 {
                    number(x)
                } else {
                    got
                }
            }),
        }
    }
}

/// `x` as a message shows it: Rust's `1e-300` is 300 zeros long, so very small and very large numbers are
/// written with an exponent.
pub(crate) fn number(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e16).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

/// Refuses a non-finite or non-positive value.
pub(crate) fn positive(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(HoprsError::invalid(field, "finite and > 0", value))
    }
}

/// Refuses a non-finite value.
pub(crate) fn finite(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(HoprsError::invalid(field, "finite", value))
    }
}

/// Refuses a slice of the wrong length or with a non-finite entry.
pub(crate) fn finite_slice(field: &str, values: &[f64], expected: usize) -> Result<()> {
    if values.len() != expected {
        return Err(HoprsError::Shape {
            field: field.to_owned(),
            expected,
            got: values.len(),
        });
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(HoprsError::invalid(
            &format!("{field}[{i}]"),
            "finite",
            values[i],
        )),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_messages_read_well() {
        let message = positive("Problem.duration", -1e-300)
            .unwrap_err()
            .to_string();
        assert_eq!(
            message,
            "Problem.duration must be finite and > 0, got -1e-300"
        );
        assert_eq!(number(1e300), "1e300");
        assert_eq!(number(0.25), "0.25");
        assert_eq!(number(0.0), "0");
        assert_eq!(
            HoprsError::invalid("x", "y", 12).to_string(),
            "x must be y, got 12"
        );
    }
}
