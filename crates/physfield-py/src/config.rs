//! `CoreConfig`: a config parsed and validated once, and the scenario built from it on
//! first use, shared by every call that takes it.

use std::sync::{Arc, OnceLock};

use physfield_core as core;
use pyo3::prelude::*;

use crate::errors::py_err;

/// A config as the core holds it: parsed and validated once at construction. Its
/// `Scenario` (layout, fixed map) is built on first use and then shared, by `Arc`, by
/// every episode of every call.
#[pyclass(module = "physfield._core", frozen)]
pub struct CoreConfig {
    config: core::ValidConfig,
    scenario: OnceLock<Arc<core::Scenario>>,
}

impl CoreConfig {
    pub fn scenario(&self) -> &Arc<core::Scenario> {
        self.scenario.get_or_init(|| core::Scenario::from_valid(self.config.clone()))
    }

    pub fn config(&self) -> &core::Config {
        &self.config
    }
}

#[pymethods]
impl CoreConfig {
    /// Parses and validates `config_json`; raises ConfigError naming the key.
    #[new]
    fn new(config_json: &str) -> PyResult<Self> {
        let config = core::ValidConfig::from_json(config_json).map_err(py_err)?;
        let scenario = OnceLock::new();
        if config.energy.is_on() {
            // What only the map can refuse (batteries too small for it) is refused here.
            let scn = core::Scenario::checked(config.clone()).map_err(py_err)?;
            let _ = scenario.set(scn);
        }
        Ok(Self { config, scenario })
    }

    /// Genes of the config's network (no scenario needed).
    #[getter]
    fn genome_size(&self) -> usize {
        self.config.genome_size()
    }

    /// Interior generators: the length of one field decision.
    #[getter]
    fn generators(&self) -> usize {
        self.scenario().interior_generators()
    }

    /// (cells_x, cells_y) of the coverage grid.
    #[getter]
    fn cells(&self) -> (usize, usize) {
        self.scenario().cells()
    }
}
