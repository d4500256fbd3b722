//! Watching a long run from Python: Ctrl-C and the progress callback.
//!
//! The run holds no GIL; every few iterations (and at least every 20 ms) the driving thread re-attaches to
//! check for signals, so Ctrl-C raises `KeyboardInterrupt` promptly, and to call the user's callback. No
//! SIGINT handler is installed, and Python code only ever runs on the driving thread, never in rayon workers.

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use pyo3::prelude::*;

/// How often signals are checked at the least.
const SIGNAL_INTERVAL: Duration = Duration::from_millis(20);

/// The observer state of one run.
pub struct Watch {
    callback: Option<Py<PyAny>>,
    every: usize,
    last_check: Instant,
    error: Option<PyErr>,
    stopped: bool,
}

impl Watch {
    /// A watch calling `callback(iteration, best_cost)` every `every` iterations.
    pub fn new(callback: Option<Py<PyAny>>, every: usize) -> Self {
        Self {
            callback,
            every,
            last_check: Instant::now(),
            error: None,
            stopped: false,
        }
    }

    /// Called after each iteration on the driving thread; breaks on Ctrl-C, a callback error, or a callback
    /// returning `False`.
    pub fn observe(&mut self, iteration: usize, best_cost: f64) -> ControlFlow<()> {
        // Once stopped, stay stopped: a run of several searches in turn stops all of them.
        if self.stopped {
            return ControlFlow::Break(());
        }
        let call = self.callback.is_some() && iteration.is_multiple_of(self.every);
        if !call && self.last_check.elapsed() < SIGNAL_INTERVAL {
            return ControlFlow::Continue(());
        }
        self.last_check = Instant::now();
        let outcome = Python::attach(|py| -> PyResult<bool> {
            py.check_signals()?;
            match (&self.callback, call) {
                (Some(f), true) => {
                    let answer = f.call1(py, (iteration, best_cost))?;
                    // Only an explicit `False` stops the run; `None` (a function without return) goes on.
                    Ok(!matches!(answer.extract::<bool>(py), Ok(false)))
                }
                _ => Ok(true),
            }
        });
        match outcome {
            Ok(true) => ControlFlow::Continue(()),
            Ok(false) => {
                self.stopped = true;
                ControlFlow::Break(())
            }
            Err(e) => {
                self.error = Some(e);
                self.stopped = true;
                ControlFlow::Break(())
            }
        }
    }

    /// Raises what the callback or a signal raised during the run, or a signal that arrived after the last
    /// check (during a polish, say).
    pub fn finish(self, py: Python<'_>) -> PyResult<()> {
        self.error.map_or(Ok(()), Err)?;
        py.check_signals()
    }
}
