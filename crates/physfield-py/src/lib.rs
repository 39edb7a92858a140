//! `physfield._core`: the Python face of `physfield-core`. It only translates: arrays in
//! and out, the config as JSON, core errors to Python exceptions, and the GIL released
//! around every call that simulates.

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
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
    d.set_item("coverable", scn.coverable_mask().into_pyarray(py).reshape([cx, cy])?)?;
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
    if tile.is_some_and(|k| !(1..=core::agents::MAX_ARENAS).contains(&k)) {
        return Err(InputError::new_err(format!(
            "tile: must be in [1, {}], got {}",
            core::agents::MAX_ARENAS,
            tile.unwrap_or(0)
        )));
    }
    let pool = match threads {
        None => None,
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n.max(1))
                .build()
                .map_err(|e| InputError::new_err(format!("threads: {e}")))?,
        ),
    };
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
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    Ok(())
}
