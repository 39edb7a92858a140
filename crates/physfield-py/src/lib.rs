//! `physfield._core`: the Python face of `physfield-core`. It only translates: a config
//! parsed once into a `CoreConfig`, arrays in and out, core errors to Python exceptions,
//! and the GIL released around every call that simulates.

mod config;
mod convert;
mod errors;
mod functions;
mod pilot;
mod pools;
mod record;
mod stepper;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PhysFieldError", py.get_type::<errors::PhysFieldError>())?;
    m.add("ConfigError", py.get_type::<errors::ConfigError>())?;
    m.add("InputError", py.get_type::<errors::InputError>())?;
    m.add_class::<config::CoreConfig>()?;
    m.add_class::<record::EpisodeRecord>()?;
    m.add_class::<stepper::Stepper>()?;
    m.add_class::<pilot::Pilot>()?;
    m.add_class::<pilot::Bodies>()?;
    m.add_function(wrap_pyfunction!(functions::default_config, m)?)?;
    m.add_function(wrap_pyfunction!(functions::controller_registry, m)?)?;
    m.add_function(wrap_pyfunction!(functions::config_schema, m)?)?;
    m.add_function(wrap_pyfunction!(functions::field_force, m)?)?;
    m.add_function(wrap_pyfunction!(functions::config_force, m)?)?;
    m.add_function(wrap_pyfunction!(functions::policy_forward, m)?)?;
    m.add_function(wrap_pyfunction!(functions::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(functions::draw_maps, m)?)?;
    m.add_function(wrap_pyfunction!(functions::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(functions::path_field_cost, m)?)?;
    m.add_function(wrap_pyfunction!(functions::profile_episode, m)?)?;
    Ok(())
}
