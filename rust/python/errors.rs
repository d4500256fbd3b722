//! The one conversion of core errors to Python exceptions.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;

use crate::error::HoprsError;

/// Invalid settings and shapes become `ValueError`; numerical failures `RuntimeError`.
impl From<HoprsError> for PyErr {
    fn from(error: HoprsError) -> Self {
        match error {
            HoprsError::InvalidSetting { .. } | HoprsError::Shape { .. } => {
                PyValueError::new_err(error.to_string())
            }
            HoprsError::Numerical(_) => PyRuntimeError::new_err(error.to_string()),
        }
    }
}
