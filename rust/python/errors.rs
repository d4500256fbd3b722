//! The one conversion of core errors to Python exceptions.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::PyErr;

pyo3::create_exception!(
    hoprs,
    InfeasibleError,
    PyValueError,
    "No motion within the robot's limits meets the request; the message names the limits in the way."
);

pyo3::create_exception!(
    hoprs,
    UndecidedError,
    PyRuntimeError,
    "No motion was found that meets the request, but the search cannot prove that none exists within the \
     robot's limits; the message says what it found."
);

use crate::error::HoprsError;

/// Invalid settings and shapes become `ValueError`, infeasible requests `InfeasibleError` (a `ValueError`),
/// requests neither planned nor refused `UndecidedError` and numerical failures `RuntimeError`.
impl From<HoprsError> for PyErr {
    fn from(error: HoprsError) -> Self {
        match error {
            HoprsError::InvalidSetting { .. } | HoprsError::Shape { .. } => {
                PyValueError::new_err(error.to_string())
            }
            HoprsError::Infeasible(_) => InfeasibleError::new_err(error.to_string()),
            HoprsError::Undecided(_) => UndecidedError::new_err(error.to_string()),
            HoprsError::Numerical(_) => PyRuntimeError::new_err(error.to_string()),
        }
    }
}

/// Runs a binding's body, turning a panic (a bug of the core, on this thread or one it joined) into
/// `RuntimeError("internal error in hoprs: ...")`: pyo3's own `PanicException` is a `BaseException` that
/// `except Exception` does not catch. The interpreter stays usable; the panic's message was printed to
/// stderr by the panic hook.
pub fn guard<T>(body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|payload| {
        let what = payload
            .downcast_ref::<&str>()
            .map(ToString::to_string)
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".into());
        Err(PyRuntimeError::new_err(format!(
            "internal error in hoprs: {what}; please report it with the call that raised it"
        )))
    })
}

/// Panics inside [`guard`], on the calling thread or (with `worker=True`) in a thread-pool worker while the
/// GIL is released: the test of the panic mapping, which a correct core never exercises otherwise.
#[pyfunction]
#[pyo3(signature = (*, worker=false))]
pub fn trigger_internal_error(py: Python<'_>, worker: bool) -> PyResult<()> {
    guard(|| {
        if worker {
            py.detach(|| {
                use rayon::prelude::*;
                (0..4)
                    .into_par_iter()
                    .for_each(|i| assert!(i < 2, "triggered in a worker for tests"));
            });
        } else {
            panic!("triggered for tests");
        }
        Ok(())
    })
}
