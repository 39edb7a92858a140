//! `Stepper`: N episodes an outside caller steps one decision at a time (the RL
//! environments' core), every stepping call with the GIL released.

use std::sync::{Arc, Mutex, MutexGuard};

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArray1,
    PyReadonlyArrayDyn,
};
use physfield_core as core;
use pyo3::prelude::*;

use crate::config::CoreConfig;
use crate::convert::{as_flat, check_tile, contiguous};
use crate::errors::{py_err, InputError};
use crate::pools::{detached, on_pool, thread_pool};

/// N episodes stepped one decision at a time (RL environments): `steer = "field"` sets
/// every episode's interior weights each field update; `"agents"` commands every agent's
/// velocity each control interval. All calls that simulate release the GIL.
#[pyclass(module = "physfield._core")]
pub struct Stepper {
    inner: Mutex<core::stepping::Episodes>,
    pool: Option<Arc<rayon::ThreadPool>>,
    cells: (usize, usize),
    view: core::stepping::AgentView,
    /// Seconds spent in the core's stepping (GIL released), for the overhead benchmark.
    core_seconds: Mutex<f64>,
}

impl Stepper {
    fn episodes(&self) -> MutexGuard<'_, core::stepping::Episodes> {
        // A panic inside a call is caught (and reported) before the lock is released.
        self.inner.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Runs `work` on the stepper's pool (or the global one), GIL released.
    fn run<T: Send>(
        &self,
        py: Python<'_>,
        call: &str,
        work: impl FnOnce(&mut core::stepping::Episodes) -> core::Result<T> + Send,
    ) -> PyResult<T> {
        let mut guard = self.episodes();
        let episodes: &mut core::stepping::Episodes = &mut guard;
        let started = std::time::Instant::now();
        let result = detached(py, call, || on_pool(self.pool.as_deref(), || work(episodes)));
        *self.core_seconds.lock().unwrap_or_else(|p| p.into_inner()) +=
            started.elapsed().as_secs_f64();
        result
    }
}

#[pymethods]
impl Stepper {
    #[new]
    #[pyo3(signature = (config, steer, seeds, patch=7, neighbours=4, tile=None, threads=None, fitness="coverage"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        config: &CoreConfig,
        steer: &str,
        seeds: PyReadonlyArray1<'_, u64>,
        patch: usize,
        neighbours: usize,
        tile: Option<usize>,
        threads: Option<usize>,
        fitness: &str,
    ) -> PyResult<Self> {
        let score = core::Score::named(fitness).map_err(py_err)?;
        let steered = match steer {
            "field" => core::controllers::Steered::Field,
            "agents" => core::controllers::Steered::Agents,
            other => {
                return Err(InputError::new_err(format!(
                    "steer: must be 'field' or 'agents', got {other:?}"
                )))
            }
        };
        check_tile(tile)?;
        let pool = threads.map(thread_pool).transpose()?;
        let scn = Arc::clone(config.scenario());
        let cells = scn.cells();
        let view = core::stepping::AgentView { patch, neighbours };
        let s = contiguous("seeds", &seeds)?.to_vec();
        let build =
            || Ok(core::stepping::Episodes::new(scn, steered, view, &s, tile)?.scored(score));
        let episodes = detached(py, "Stepper", || on_pool(pool.as_deref(), build))?;
        Ok(Self { inner: Mutex::new(episodes), pool, cells, view, core_seconds: Mutex::new(0.0) })
    }

    /// Starts every episode again at t = 0, one per seed.
    fn reset(&self, py: Python<'_>, seeds: PyReadonlyArray1<'_, u64>) -> PyResult<()> {
        let s = contiguous("seeds", &seeds)?.to_vec();
        self.run(py, "reset", |e| e.reset(&s))
    }

    /// Field: weights = scale × values (N, G) for one update interval; returns the newly
    /// covered m² (N,) and the observation (N, 4, cells_x, cells_y) after it.
    #[pyo3(signature = (values, scale=100.0, name="action"))]
    #[allow(clippy::type_complexity)]
    fn step_field<'py>(
        &self,
        py: Python<'py>,
        values: PyReadonlyArrayDyn<'py, f64>,
        scale: f64,
        name: &str,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArrayDyn<f32>>)> {
        let (n, g) = {
            let e = self.episodes();
            (e.len(), e.generators())
        };
        let v = as_flat(name, &values, &[n, g])?;
        let (cx, cy) = self.cells;
        let (gains, obs) = self.run(py, "step_field", |e| {
            let gains = e.advance_field(v, scale, name)?;
            Ok((gains, e.field_observation()))
        })?;
        let shape = [n, core::stepping::FIELD_CHANNELS, cx, cy];
        Ok((gains.into_pyarray(py), obs.into_pyarray(py).reshape(shape)?.to_dyn().clone()))
    }

    /// Agents: velocity = max_speed × actions (N, agents, 2) for one control interval;
    /// returns the newly covered m² (N,), the observation (N, agents, size) and which
    /// agents still work (N, agents).
    #[allow(clippy::type_complexity)]
    fn step_agents<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArrayDyn<f32>>,
        Bound<'py, PyArrayDyn<bool>>,
    )> {
        let (n, a) = {
            let e = self.episodes();
            (e.len(), e.agents())
        };
        let v = as_flat("actions", &actions, &[n, a, 2])?;
        let size = self.view.size();
        let (gains, obs, working) = self.run(py, "step_agents", |e| {
            let gains = e.advance_agents(v)?;
            Ok((gains, e.agent_observation(), e.working()))
        })?;
        Ok((
            gains.into_pyarray(py),
            obs.into_pyarray(py).reshape([n, a, size])?.to_dyn().clone(),
            working.into_pyarray(py).reshape([n, a])?.to_dyn().clone(),
        ))
    }

    /// Field: the weights the genome's network would set now in every episode (N, G).
    fn policy_weights<'py>(
        &self,
        py: Python<'py>,
        genome: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let g = contiguous("genome", &genome)?;
        let (n, gens, policy) = {
            let e = self.episodes();
            (e.len(), e.generators(), e.scenario().policy(g).map_err(py_err)?)
        };
        let out = self.run(py, "policy_weights", |e| e.policy_weights(&policy))?;
        out.into_pyarray(py).reshape([n, gens])
    }

    /// Field observation now: (N, 4, cells_x, cells_y), float32.
    fn field_observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let e = self.episodes();
        let (cx, cy) = self.cells;
        Ok(e.field_observation()
            .into_pyarray(py)
            .reshape([e.len(), core::stepping::FIELD_CHANNELS, cx, cy])?
            .to_dyn()
            .clone())
    }

    /// Agent observation now: (N, agents, size), float32.
    fn agent_observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let e = self.episodes();
        Ok(e.agent_observation()
            .into_pyarray(py)
            .reshape([e.len(), e.agents(), self.view.size()])?
            .to_dyn()
            .clone())
    }

    /// Agent centres (N, agents, 2).
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let e = self.episodes();
        Ok(e.positions().into_pyarray(py).reshape([e.len(), e.agents(), 2])?.to_dyn().clone())
    }

    /// Which agents still work (N, agents).
    fn working<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<bool>>> {
        let e = self.episodes();
        Ok(e.working().into_pyarray(py).reshape([e.len(), e.agents()])?.to_dyn().clone())
    }

    /// Interior generator weights (N, G).
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let e = self.episodes();
        e.weights().into_pyarray(py).reshape([e.len(), e.generators()])
    }

    /// Coverage grid visit counts (N, cells_x, cells_y).
    fn visits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<u32>>> {
        let e = self.episodes();
        let (cx, cy) = self.cells;
        Ok(e.visits().into_pyarray(py).reshape([e.len(), cx, cy])?.to_dyn().clone())
    }

    /// Every episode's obstacles, as the config writes them (N JSON lists).
    fn obstacles(&self) -> Vec<String> {
        self.episodes().obstacles().iter().map(|m| core::config::obstacles_json(m)).collect()
    }

    /// Interior generator positions (G, 2).
    fn generator_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let e = self.episodes();
        let g: Vec<f64> = e.scenario().generator_positions().into_iter().flatten().collect();
        g.into_pyarray(py).reshape([e.generators(), 2])
    }

    /// Covered m² of every episode (N,).
    fn covered_m2<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.episodes().covered_m2().into_pyarray(py)
    }

    #[getter]
    fn len(&self) -> usize {
        self.episodes().len()
    }

    /// Physics steps done so far.
    #[getter]
    fn step(&self) -> usize {
        self.episodes().step()
    }

    /// Physics steps in the whole episode.
    #[getter]
    fn steps(&self) -> usize {
        self.episodes().scenario().steps()
    }

    #[getter]
    fn steps_per_decision(&self) -> usize {
        self.episodes().steps_per_decision()
    }

    #[getter]
    fn finished(&self) -> bool {
        self.episodes().finished()
    }

    #[getter]
    fn agents(&self) -> usize {
        self.episodes().agents()
    }

    #[getter]
    fn generators(&self) -> usize {
        self.episodes().generators()
    }

    /// (cells_x, cells_y) of the coverage grid.
    #[getter]
    fn cells(&self) -> (usize, usize) {
        self.cells
    }

    /// Floats in one agent's observation.
    #[getter]
    fn observation_size(&self) -> usize {
        self.view.size()
    }

    /// Seconds the core has spent stepping and observing for this stepper (GIL released).
    #[getter]
    fn core_seconds(&self) -> f64 {
        *self.core_seconds.lock().unwrap_or_else(|p| p.into_inner())
    }
}
