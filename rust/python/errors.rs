//! The one conversion of core errors to Python exceptions.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;

pyo3::create_exception!(
    hoprs,
    InfeasibleError,
    PyValueError,
    "No motion within the robot's limits meets the request; the message names the limits in the way."
);

use crate::error::HoprsError;

/// Invalid settings and shapes become `ValueError`, infeasible requests `InfeasibleError` (a `ValueError`),
/// numerical failures `RuntimeError`.
impl From<HoprsError> for PyErr {
    fn from(error: HoprsError) -> Self {
        match error {
            HoprsError::InvalidSetting { .. } | HoprsError::Shape { .. } => {
                PyValueError::new_err(error.to_string())
            }
            HoprsError::Infeasible(_) => InfeasibleError::new_err(error.to_string()),
            HoprsError::Numerical(_) => PyRuntimeError::new_err(error.to_string()),
        }
    }
}
