//! The module's functions: each takes a `CoreConfig`, checks its arguments, runs the core
//! with the GIL released and hands NumPy arrays (or an `EpisodeRecord`) back.

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use physfield_core as core;
use pyo3::prelude::*;

use crate::config::CoreConfig;
use crate::convert::{check_columns, check_tile, contiguous, genome_policy};
use crate::errors::py_err;
use crate::pools::{detached, on_pool, thread_pool, watched};
use crate::record::EpisodeRecord;

/// The core's default config as JSON: the one source of defaults Python is checked against.
#[pyfunction]
pub fn default_config() -> String {
    core::Config::default().to_json()
}

/// The controller registry as JSON: one record per kind, in declaration order.
#[pyfunction]
pub fn controller_registry() -> String {
    core::config::registry_json()
}

/// The config's schema as JSON: every number's range and why, the rules between keys,
/// every enumerated key's variants, and each policy input's meaning.
#[pyfunction]
pub fn config_schema() -> String {
    core::config::schema_json()
}

/// F(p) at each agent: (N, 2), (G, 2), (G,) -> (N, 2).
#[pyfunction]
#[pyo3(signature = (agents, generators, weights, k=1.0))]
pub fn field_force<'py>(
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

/// F at each agent of the config's generators with the given interior weights, by the
/// config's `field.solver`: (N, 2), (G,) -> (N, 2).
#[pyfunction]
pub fn config_force<'py>(
    py: Python<'py>,
    config: &CoreConfig,
    agents: PyReadonlyArray2<'py, f64>,
    weights: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    check_columns("agents", agents.shape(), 2)?;
    let n = agents.shape()[0];
    let (a, w) = (contiguous("agents", &agents)?, contiguous("weights", &weights)?);
    let points: Vec<[f64; 2]> = a.chunks_exact(2).map(|p| [p[0], p[1]]).collect();
    let scn = config.scenario();
    let forces = detached(py, "config_force", || scn.field_force(&points, w))?;
    forces.as_flattened().to_vec().into_pyarray(py).reshape([n, 2])
}

/// New generator weights of a genome's network: (D,), (M, len(inputs)) -> (M,).
#[pyfunction]
pub fn policy_forward<'py>(
    py: Python<'py>,
    config: &CoreConfig,
    genome: PyReadonlyArray1<'py, f64>,
    inputs: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let cfg = config.config();
    check_columns("inputs", inputs.shape(), cfg.policy.inputs.len())?;
    let genes = contiguous("genome", &genome)?;
    let policy = core::Policy::for_config(cfg, genes).map_err(py_err)?;
    let x = contiguous("inputs", &inputs)?;
    Ok(detached(py, "policy_forward", || policy.new_weights(x))?.into_pyarray(py))
}

/// The obstacles of each seed's map, as the config writes them (JSON lists), without
/// running the episodes.
#[pyfunction]
pub fn draw_maps<'py>(
    py: Python<'py>,
    config: &CoreConfig,
    seeds: PyReadonlyArray1<'py, u64>,
) -> PyResult<Vec<String>> {
    let cfg = config.config();
    let s = contiguous("seeds", &seeds)?;
    let draw = || s.iter().map(|&seed| core::drawing::draw_obstacles(cfg, seed)).collect();
    let maps: Vec<Vec<core::Obstacle>> = detached(py, "draw_maps", draw)?;
    Ok(maps.iter().map(|m| core::config::obstacles_json(m)).collect())
}

/// One recorded episode.
#[pyfunction]
#[pyo3(signature = (config, genome, seed))]
pub fn simulate<'py>(
    py: Python<'py>,
    config: &CoreConfig,
    genome: Option<PyReadonlyArray1<'py, f64>>,
    seed: u64,
) -> PyResult<EpisodeRecord> {
    let scn = config.scenario();
    let policy = genome_policy(scn, &genome)?;
    let ep = detached(py, "simulate", || core::run_episode(scn, policy.as_ref(), seed, true))?;
    EpisodeRecord::new(py, scn, ep)
}

/// An episode's profile: its seconds, the simulated seconds it ran, each stage's seconds.
type Profile = (f64, f64, Vec<(&'static str, f64)>);

/// Where one unrecorded episode's time goes on this thread: its seconds, the simulated
/// seconds it ran (less than the duration where it stops once every target is found), and
/// each stage's seconds (`core::stages::STAGES`, by name), for `physfield bench --worlds`.
#[pyfunction]
#[pyo3(signature = (config, genome, seed))]
pub fn profile_episode<'py>(
    py: Python<'py>,
    config: &CoreConfig,
    genome: Option<PyReadonlyArray1<'py, f64>>,
    seed: u64,
) -> PyResult<Profile> {
    let scn = config.scenario();
    let policy = genome_policy(scn, &genome)?;
    let (ep, total, seconds) = detached(py, "profile_episode", || {
        Ok(core::stages::profiled(|| core::run_episode(scn, policy.as_ref(), seed, false)))
    })?;
    let ended_at = ep.map_err(py_err)?.ended_at;
    let named = core::stages::STAGES.iter().zip(seconds).map(|(s, v)| (s.name(), v)).collect();
    Ok((total, ended_at, named))
}

/// What building the path field of episode `seed`'s map costs: seconds (on a pool of
/// `threads`, or the global one), the bytes it can grow to, and its corners.
#[pyfunction]
#[pyo3(signature = (config, seed, threads=None))]
pub fn path_field_cost(
    py: Python<'_>,
    config: &CoreConfig,
    seed: u64,
    threads: Option<usize>,
) -> PyResult<(f64, usize, usize)> {
    let scn = config.scenario();
    let pool = threads.map(thread_pool).transpose()?;
    let build = || {
        let obstacles = core::drawing::draw_obstacles(&scn.config, seed)?;
        let map = core::map::Map::new(&scn.config, scn.generators(), obstacles);
        let start = std::time::Instant::now();
        let paths = map.paths(scn.generators()).ok_or_else(|| {
            core::Error::input("config", "reads no path distances (field.distance or an input)")
        })?;
        Ok((start.elapsed().as_secs_f64(), paths.memory_at_most(), paths.corners()))
    };
    detached(py, "path_field_cost", || on_pool(pool.as_deref(), build))
}

/// The score of every genome on every seed: (P, D) or None (static field), (E,) -> (P, E);
/// `fitness` `"coverage"` (m²), `"idleness"` (minus the mean idleness, s) or `"detection"`
/// (minus the mean time to detection, s).
/// `threads` runs on a pool of that size instead of the global one (all cores); `tile`
/// fixes the episodes per Rapier world (1 to 32) instead of choosing.
#[pyfunction]
#[pyo3(signature = (config, genomes, seeds, threads=None, tile=None, progress=None, fitness="coverage"))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate<'py>(
    py: Python<'py>,
    config: &CoreConfig,
    genomes: Option<PyReadonlyArray2<'py, f64>>,
    seeds: PyReadonlyArray1<'py, u64>,
    threads: Option<usize>,
    tile: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    fitness: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let score = core::Score::named(fitness).map_err(py_err)?;
    let scn = config.scenario();
    let policies = match &genomes {
        Some(g) => {
            check_columns("genomes", g.shape(), scn.config.genome_size())?;
            core::policies(scn, contiguous("genomes", g)?, g.shape()[0]).map_err(py_err)?
        }
        None => vec![None],
    };
    let s = contiguous("seeds", &seeds)?;
    check_tile(tile)?;
    let pool = threads.map(thread_pool).transpose()?;
    let watch = core::Progress::default();
    let run = || {
        on_pool(pool.as_deref(), || core::evaluate_scored(scn, &policies, s, tile, &watch, score))
    };
    let out = match progress {
        None => detached(py, "evaluate", run)?,
        Some(callback) => watched(py, "evaluate", run, &watch, &callback)?,
    };
    out.into_pyarray(py).reshape([policies.len(), s.len()])
}
