//! `physfield._core`: the Python face of `physfield-core`. It only translates: arrays in
//! and out, the config as JSON, core errors to Python exceptions, and the GIL released
//! around every call that simulates.

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArray1,
    PyReadonlyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use physfield_core as core;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

create_exception!(physfield._core, PhysFieldError, PyValueError, "Base class of PhysField errors.");
create_exception!(
    physfield._core,
    ConfigError,
    PhysFieldError,
    "A config value is unknown or out of range."
);
create_exception!(
    physfield._core,
    InputError,
    PhysFieldError,
    "An argument has a wrong shape or value."
);

/// The one conversion from core errors, so every call site raises the same way.
fn py_err(e: core::Error) -> PyErr {
    match e {
        core::Error::Config { .. } => ConfigError::new_err(e.to_string()),
        core::Error::Input { .. } => InputError::new_err(e.to_string()),
    }
}

/// Runs heavy core work of the binding `call` with the GIL released. A panic, should one
/// ever happen, becomes a `PhysFieldError` naming the call, never a `PanicException`.
fn detached<T: Send>(
    py: Python<'_>,
    call: &str,
    work: impl FnOnce() -> core::Result<T> + Send,
) -> PyResult<T> {
    match py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(work))) {
        Ok(result) => result.map_err(py_err),
        Err(panic) => Err(panic_error(call, panic)),
    }
}

/// A rayon pool of `threads` threads, built once per size and kept: a fresh pool per call
/// would pay for new threads, with cold caches and heaps, on every `evaluate`.
fn thread_pool(threads: usize) -> PyResult<std::sync::Arc<rayon::ThreadPool>> {
    static POOLS: std::sync::Mutex<Vec<(usize, std::sync::Arc<rayon::ThreadPool>)>> =
        std::sync::Mutex::new(Vec::new());
    let threads = threads.max(1);
    let mut pools = POOLS.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some((_, pool)) = pools.iter().find(|(n, _)| *n == threads) {
        return Ok(pool.clone());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| InputError::new_err(format!("threads: {e}")))?;
    let pool = std::sync::Arc::new(pool);
    pools.push((threads, pool.clone()));
    Ok(pool)
}

/// Episodes per Rapier world, when given: 1 to `MAX_ARENAS`.
fn check_tile(tile: Option<usize>) -> PyResult<()> {
    match tile {
        Some(k) if !(1..=core::agents::MAX_ARENAS).contains(&k) => Err(InputError::new_err(
            format!("tile: must be in [1, {}], got {k}", core::agents::MAX_ARENAS),
        )),
        _ => Ok(()),
    }
}

fn panic_error(call: &str, panic: Box<dyn std::any::Any + Send>) -> PyErr {
    let what = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string());
    PhysFieldError::new_err(format!(
        "{call}: internal error ({what}); please report it with the config and seed"
    ))
}

/// [`detached`], calling `callback(episodes_done)` from this thread (with the GIL) about
/// every 0.1 s while the work runs on another. If the callback raises (a KeyboardInterrupt,
/// say), tiles not yet started are skipped and its exception is what the call raises.
fn watched<T: Send>(
    py: Python<'_>,
    call: &str,
    work: impl FnOnce() -> core::Result<T> + Send,
    watch: &core::Progress,
    callback: &Bound<'_, PyAny>,
) -> PyResult<T> {
    use std::sync::atomic::Ordering;
    use std::sync::mpsc;
    use std::time::Duration;

    std::thread::scope(|scope| {
        let (sender, mut receiver) = mpsc::channel();
        scope.spawn(move || {
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work));
            // The receiver outlives this thread (the scope joins it first).
            let _ = sender.send(outcome);
        });
        let mut raised: Option<PyErr> = None;
        let outcome = loop {
            // The receiver travels into the GIL-free closure and back (it is Send, not Sync).
            let (waited, back) = py.detach(move || {
                let waited = receiver.recv_timeout(Duration::from_millis(100));
                (waited, receiver)
            });
            receiver = back;
            match waited {
                Ok(outcome) => break outcome,
                Err(mpsc::RecvTimeoutError::Timeout) if raised.is_none() => {
                    if let Err(err) = callback.call1((watch.done.load(Ordering::Relaxed),)) {
                        watch.cancel.store(true, Ordering::Relaxed);
                        raised = Some(err);
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    unreachable!("the worker sends before it ends")
                }
            }
        };
        if let Some(err) = raised {
            return Err(err);
        }
        callback.call1((watch.done.load(Ordering::Relaxed),))?;
        match outcome {
            Ok(result) => result.map_err(py_err),
            Err(panic) => Err(panic_error(call, panic)),
        }
    })
}

fn scenario(config_json: &str) -> PyResult<core::Scenario> {
    core::Config::from_json(config_json).and_then(core::Scenario::new).map_err(py_err)
}

/// A C-contiguous view of an array argument, or an error naming it.
fn contiguous<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    name: &str,
    a: &'a PyReadonlyArray<'_, T, D>,
) -> PyResult<&'a [T]> {
    a.as_slice().map_err(|_| InputError::new_err(format!("{name}: must be a C-contiguous array")))
}

use numpy::PyReadonlyArray;

fn check_columns(name: &str, shape: &[usize], columns: usize) -> PyResult<()> {
    if shape[1] != columns {
        return Err(InputError::new_err(format!(
            "{name}: must have shape (n, {columns}), got {shape:?}"
        )));
    }
    Ok(())
}

/// Validates a config given as JSON; raises ConfigError naming the key.
#[pyfunction]
fn validate_config(config_json: &str) -> PyResult<()> {
    core::Config::from_json(config_json).map(|_| ()).map_err(py_err)
}

/// The core's default config as JSON: the one source of defaults Python is checked against.
#[pyfunction]
fn default_config() -> String {
    core::Config::default().to_json()
}

/// Number of genes of the config's network.
#[pyfunction]
fn genome_size(config_json: &str) -> PyResult<usize> {
    Ok(scenario(config_json)?.config.genome_size())
}

/// F(p) at each agent: (N, 2), (G, 2), (G,) -> (N, 2).
#[pyfunction]
#[pyo3(signature = (agents, generators, weights, k=1.0))]
fn field_force<'py>(
    py: Python<'py>,
    agents: PyReadonlyArray2<'py, f64>,
    generators: PyReadonlyArray2<'py, f64>,
    weights: PyReadonlyArray1<'py, f64>,
    k: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    check_columns("agents", agents.shape(), 2)?;
    check_columns("generators", generators.shape(), 2)?;
    let n = agents.shape()[0];
    let (a, g, w) = (
        contiguous("agents", &agents)?,
        contiguous("generators", &generators)?,
        contiguous("weights", &weights)?,
    );
    let out = detached(py, "field_force", || core::field::force_at(a, g, w, k))?;
    out.into_pyarray(py).reshape([n, 2])
}

/// New generator weights of a genome's network: (D,), (M, len(inputs)) -> (M,).
#[pyfunction]
fn policy_forward<'py>(
    py: Python<'py>,
    config_json: &str,
    genome: PyReadonlyArray1<'py, f64>,
    inputs: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let scn = scenario(config_json)?;
    check_columns("inputs", inputs.shape(), scn.config.policy.inputs.len())?;
    let policy = scn.policy(contiguous("genome", &genome)?).map_err(py_err)?;
    let x = contiguous("inputs", &inputs)?;
    Ok(detached(py, "policy_forward", || policy.new_weights(x))?.into_pyarray(py))
}

/// The obstacles of each seed's map, as the config writes them (JSON lists), without
/// running the episodes.
#[pyfunction]
fn draw_maps<'py>(
    py: Python<'py>,
    config_json: &str,
    seeds: PyReadonlyArray1<'py, u64>,
) -> PyResult<Vec<String>> {
    let scn = scenario(config_json)?;
    let s = contiguous("seeds", &seeds)?;
    let draw = || s.iter().map(|&seed| core::map::draw_obstacles(&scn.config, seed)).collect();
    let maps: Vec<Vec<core::Obstacle>> = detached(py, "draw_maps", draw)?;
    Ok(maps.iter().map(|m| core::config::obstacles_json(m)).collect())
}

/// One recorded episode, as a dict of NumPy arrays and numbers.
#[pyfunction]
#[pyo3(signature = (config_json, genome, seed))]
fn simulate<'py>(
    py: Python<'py>,
    config_json: &str,
    genome: Option<PyReadonlyArray1<'py, f64>>,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let scn = scenario(config_json)?;
    let policy = match &genome {
        Some(g) => Some(scn.policy(contiguous("genome", g)?).map_err(py_err)?),
        None => None,
    };
    let ep = detached(py, "simulate", || core::run_episode(&scn, policy.as_ref(), seed, true))?;
    let rec = ep.recording.expect("a recorded episode has a recording");
    let agents = scn.config.agents.count;
    let (cx, cy) = scn.cells();
    let generators: Vec<f64> = scn.generator_positions().into_iter().flatten().collect();
    let g = generators.len() / 2;
    let d = PyDict::new(py);
    d.set_item("coverage_m2", ep.coverage_m2)?;
    d.set_item("coverage_fraction", ep.coverage_fraction)?;
    d.set_item("distance_flown", ep.distance_flown)?;
    d.set_item("agent_wall", ep.contacts.agent_wall)?;
    d.set_item("agent_obstacle", ep.contacts.agent_obstacle)?;
    d.set_item("agent_agent", ep.contacts.agent_agent)?;
    d.set_item("reversals", ep.controller.reversals)?;
    d.set_item("pheromones", ep.controller.pheromones)?;
    let failed: Vec<f64> = ep.failure_times.iter().map(|t| t.unwrap_or(f64::NAN)).collect();
    d.set_item("failure_times", failed.into_pyarray(py))?;
    let t = rec.times.len();
    let rows = rec.field_times.len();
    d.set_item("times", rec.times.into_pyarray(py))?;
    d.set_item("coverage_curve", rec.coverage_curve.into_pyarray(py))?;
    d.set_item("trajectory", rec.trajectory.into_pyarray(py).reshape([t, agents, 2])?)?;
    d.set_item("field_times", rec.field_times.into_pyarray(py))?;
    d.set_item("field_weights", rec.field_weights.into_pyarray(py).reshape([rows, g])?)?;
    d.set_item("generators", generators.into_pyarray(py).reshape([g, 2])?)?;
    d.set_item("visits", ep.visits.into_pyarray(py).reshape([cx, cy])?)?;
    d.set_item("coverable", ep.coverable.into_pyarray(py).reshape([cx, cy])?)?;
    // The episode's map, as the config writes obstacles (JSON; Python parses it).
    d.set_item("obstacles", core::config::obstacles_json(&ep.obstacles))?;
    Ok(d)
}

/// Coverage m² of every genome on every seed: (P, D) or None (static field), (E,) -> (P, E).
/// `threads` runs on a pool of that size instead of the global one (all cores); `tile`
/// fixes the episodes per Rapier world (1 to 32) instead of choosing.
#[pyfunction]
#[pyo3(signature = (config_json, genomes, seeds, threads=None, tile=None, progress=None))]
fn evaluate<'py>(
    py: Python<'py>,
    config_json: &str,
    genomes: Option<PyReadonlyArray2<'py, f64>>,
    seeds: PyReadonlyArray1<'py, u64>,
    threads: Option<usize>,
    tile: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let scn = scenario(config_json)?;
    let policies = match &genomes {
        Some(g) => {
            check_columns("genomes", g.shape(), scn.config.genome_size())?;
            core::policies(&scn, contiguous("genomes", g)?, g.shape()[0]).map_err(py_err)?
        }
        None => vec![None],
    };
    let s = contiguous("seeds", &seeds)?;
    check_tile(tile)?;
    let pool = threads.map(thread_pool).transpose()?;
    let watch = core::Progress::default();
    let run = || {
        let work = || core::evaluate_watched(&scn, &policies, s, tile, &watch);
        match &pool {
            None => work(),
            Some(pool) => pool.install(work),
        }
    };
    let out = match progress {
        None => detached(py, "evaluate", run)?,
        Some(callback) => watched(py, "evaluate", run, &watch, &callback)?,
    };
    out.into_pyarray(py).reshape([policies.len(), s.len()])
}

/// N episodes stepped one decision at a time (RL environments): `steer = "field"` sets
/// every episode's interior weights each field update; `"agents"` commands every agent's
/// velocity each control interval. All calls that simulate release the GIL.
#[pyclass(module = "physfield._core")]
struct Stepper {
    inner: std::sync::Mutex<core::stepping::Episodes>,
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
    cells: (usize, usize),
    view: core::stepping::AgentView,
    /// Seconds spent in the core's stepping (GIL released), for the overhead benchmark.
    core_seconds: std::sync::Mutex<f64>,
}

impl Stepper {
    fn episodes(&self) -> std::sync::MutexGuard<'_, core::stepping::Episodes> {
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
        let result = match &self.pool {
            None => detached(py, call, || work(episodes)),
            Some(pool) => detached(py, call, || pool.install(|| work(episodes))),
        };
        *self.core_seconds.lock().unwrap_or_else(|p| p.into_inner()) +=
            started.elapsed().as_secs_f64();
        result
    }
}

fn as_flat<'a>(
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

#[pymethods]
impl Stepper {
    #[new]
    #[pyo3(signature = (config_json, steer, seeds, patch=7, neighbours=4, tile=None, threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        config_json: &str,
        steer: &str,
        seeds: PyReadonlyArray1<'_, u64>,
        patch: usize,
        neighbours: usize,
        tile: Option<usize>,
        threads: Option<usize>,
    ) -> PyResult<Self> {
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
        let scn = scenario(config_json)?;
        let cells = scn.cells();
        let view = core::stepping::AgentView { patch, neighbours };
        let s = contiguous("seeds", &seeds)?.to_vec();
        let build = || core::stepping::Episodes::new(scn, steered, view, &s, tile);
        let episodes = match &pool {
            None => detached(py, "Stepper", build)?,
            Some(pool) => detached(py, "Stepper", || pool.install(build))?,
        };
        Ok(Self {
            inner: std::sync::Mutex::new(episodes),
            pool,
            cells,
            view,
            core_seconds: std::sync::Mutex::new(0.0),
        })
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

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PhysFieldError", py.get_type::<PhysFieldError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add_function(wrap_pyfunction!(validate_config, m)?)?;
    m.add_function(wrap_pyfunction!(default_config, m)?)?;
    m.add_function(wrap_pyfunction!(genome_size, m)?)?;
    m.add_function(wrap_pyfunction!(field_force, m)?)?;
    m.add_function(wrap_pyfunction!(policy_forward, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(draw_maps, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_class::<Stepper>()?;
    Ok(())
}
