//! NumPy arguments to slices, with errors that name the argument.

use numpy::{PyReadonlyArray, PyReadonlyArray1, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use physfield_core as core;
use pyo3::PyResult;

use crate::errors::{py_err, InputError};

/// A C-contiguous view of an array argument, or an error naming it.
pub fn contiguous<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    name: &str,
    a: &'a PyReadonlyArray<'_, T, D>,
) -> PyResult<&'a [T]> {
    a.as_slice().map_err(|_| InputError::new_err(format!("{name}: must be a C-contiguous array")))
}

/// The policy of an optional genome argument on `scn`'s network (none without a genome).
pub fn genome_policy(
    scn: &core::Scenario,
    genome: &Option<PyReadonlyArray1<'_, f64>>,
) -> PyResult<Option<core::Policy>> {
    match genome {
        Some(g) => Ok(Some(scn.policy(contiguous("genome", g)?).map_err(py_err)?)),
        None => Ok(None),
    }
}

/// A 2-D argument of `columns` columns.
pub fn check_columns(name: &str, shape: &[usize], columns: usize) -> PyResult<()> {
    if shape[1] != columns {
        return Err(InputError::new_err(format!(
            "{name}: must have shape (n, {columns}), got {shape:?}"
        )));
    }
    Ok(())
}

/// An argument of exactly `shape`, flat.
pub fn as_flat<'a>(
    name: &str,
    a: &'a PyReadonlyArrayDyn<'_, f64>,
    shape: &[usize],
) -> PyResult<&'a [f64]> {
    if a.shape() != shape {
        return Err(InputError::new_err(format!(
            "{name}: must have shape {shape:?}, got {:?}",
            a.shape()
        )));
    }
    contiguous(name, a)
}

/// Episodes per Rapier world, when given: 1 to `MAX_ARENAS`.
pub fn check_tile(tile: Option<usize>) -> PyResult<()> {
    match tile {
        Some(k) if !(1..=core::agents::MAX_ARENAS).contains(&k) => Err(InputError::new_err(
            format!("tile: must be in [1, {}], got {k}", core::agents::MAX_ARENAS),
        )),
        _ => Ok(()),
    }
}
