//! `artreg._core`: thin pyo3 bindings over artreg-core, one file per topic.
//!
//! Arguments are validated here (dtype, shape, finiteness) and every core error becomes a
//! `ValueError` or `TypeError` naming the argument, so no panic reaches Python.
#![allow(non_snake_case)] // argument names follow the maths: T, T1, R.

mod arrays;
mod nn;
mod perception;
mod se3;
mod tracker;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    se3::register(m)?;
    nn::register(m)?;
    tracker::register(m)?;
    perception::register(m)?;
    Ok(())
}
