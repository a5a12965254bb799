//! Core errors as Python exceptions: one `toposlice.errors` class per [`CoreError`] variant,
//! chosen by an exhaustive `match` (a new variant does not compile until it is mapped here).

use pyo3::prelude::*;
use toposlice_core::CoreError;

pyo3::import_exception!(toposlice.errors, InvalidTreeError);
pyo3::import_exception!(toposlice.errors, InfeasibleSingularitiesError);
pyo3::import_exception!(toposlice.errors, TooLargeError);
pyo3::import_exception!(toposlice.errors, OutOfRangeError);
pyo3::import_exception!(toposlice.errors, ArgumentError);
pyo3::import_exception!(toposlice.errors, InternalError);

/// The Python exception of a core error.
pub fn to_py(e: CoreError) -> PyErr {
    let message = e.to_string();
    match e {
        CoreError::InvalidTree { .. } => InvalidTreeError::new_err(message),
        CoreError::InfeasibleSingularities(_) => InfeasibleSingularitiesError::new_err(message),
        CoreError::TooLarge(_) => TooLargeError::new_err(message),
        CoreError::OutOfRange(_) => OutOfRangeError::new_err(message),
        CoreError::InvalidArgument(_) => ArgumentError::new_err(message),
        CoreError::Internal(_) => InternalError::new_err(message),
    }
}

/// An argument the bindings refuse before calling the core (wrong shape, bad index).
pub fn argument(message: impl Into<String>) -> PyErr {
    ArgumentError::new_err(message.into())
}

/// An argument outside its range.
pub fn out_of_range(message: impl Into<String>) -> PyErr {
    OutOfRangeError::new_err(message.into())
}
