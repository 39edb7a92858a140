//! `Pilot`: a controller driven from outside (measured positions in, velocity commands
//! out, for `physfield fly`), and `Bodies`: an episode's Rapier bodies driven from outside
//! (the stand-in robots of `physfield robots`).

use std::sync::{Arc, Mutex, MutexGuard};

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArrayDyn,
};
use physfield_core as core;
use pyo3::prelude::*;

use crate::config::CoreConfig;
use crate::convert::{as_flat, contiguous, genome_policy};
use crate::errors::{py_err, InputError};
use crate::pools::detached;
use crate::record::EpisodeRecord;

fn pairs(flat: &[f64]) -> Vec<[f64; 2]> {
    flat.chunks_exact(2).map(|p| [p[0], p[1]]).collect()
}

fn array2<'py>(py: Python<'py>, points: &[[f64; 2]]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = points.iter().flatten().copied().collect();
    flat.into_pyarray(py).reshape([points.len(), 2])
}

/// One episode's controller, fed the team's measured positions after every physics step
/// (`sense`) and asked for velocity commands before the next (`decide`). It runs what
/// `simulate` runs: fed `simulate`'s positions, it commands what `simulate` commanded.
#[pyclass(module = "physfield._core")]
pub struct Pilot {
    inner: Mutex<Option<core::pilot::Pilot<'static>>>,
    scn: Arc<core::Scenario>,
}

impl Pilot {
    fn pilot(&self) -> MutexGuard<'_, Option<core::pilot::Pilot<'static>>> {
        self.inner.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    fn with<T>(
        &self,
        work: impl FnOnce(&mut core::pilot::Pilot<'static>) -> PyResult<T>,
    ) -> PyResult<T> {
        let mut guard = self.pilot();
        match guard.as_mut() {
            Some(p) => work(p),
            None => Err(InputError::new_err("pilot: finished, make a new one")),
        }
    }
}

#[pymethods]
impl Pilot {
    #[new]
    #[pyo3(signature = (config, genome, seed, starts=None))]
    fn new(
        py: Python<'_>,
        config: &CoreConfig,
        genome: Option<PyReadonlyArray1<'_, f64>>,
        seed: u64,
        starts: Option<PyReadonlyArrayDyn<'_, f64>>,
    ) -> PyResult<Self> {
        let scn = Arc::clone(config.scenario());
        let policy = genome_policy(&scn, &genome)?;
        let n = scn.config.agents.count;
        let starts = match &starts {
            Some(s) => Some(pairs(as_flat("starts", s, &[n, 2])?)),
            None => None,
        };
        let pilot = detached(py, "Pilot", || {
            core::pilot::Pilot::owning(&scn, policy, seed, starts.as_deref(), true)
        })?;
        Ok(Self { inner: Mutex::new(Some(pilot)), scn })
    }

    /// Physics steps flown so far.
    #[getter]
    fn step(&self) -> PyResult<usize> {
        self.with(|p| Ok(p.step()))
    }

    /// Whether the episode's duration has been flown.
    #[getter]
    fn finished(&self) -> PyResult<bool> {
        self.with(|p| Ok(p.finished()))
    }

    /// The episode's map as the config writes obstacles (JSON), fixed ones first.
    fn obstacles(&self) -> PyResult<String> {
        self.with(|p| Ok(core::config::obstacles_json(p.obstacles())))
    }

    /// The field's interior weights now, (generators,), in the order of `generators`;
    /// `None` for a controller without a field.
    fn field_weights<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.with(|p| Ok(p.field_weights().map(|w| w.to_vec().into_pyarray(py))))
    }

    /// The interior generators' positions, (generators, 2).
    #[getter]
    fn generators<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, &self.scn.generator_positions())
    }

    /// Visits per coverage cell so far, (cells_x, cells_y), and the covered area in m² and
    /// as a fraction of the coverable area.
    fn coverage<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyArray2<u32>>, f64, f64)> {
        let (cx, cy) = self.scn.cells();
        let (visits, m2, fraction) = self.with(|p| {
            let grid = p.coverage();
            Ok((grid.visits().to_vec(), grid.covered_m2(), grid.fraction()))
        })?;
        Ok((visits.into_pyarray(py).reshape([cx, cy])?, m2, fraction))
    }

    /// The agents' positions as last sensed (at first, where they start), (agents, 2).
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.with(|p| array2(py, p.positions()))
    }

    /// The velocity commands for the coming physics step, (agents, 2): new at every control
    /// step, else the last ones; zero for failed agents.
    fn decide<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let commands = self.with(|p| detached(py, "decide", || Ok(p.decide().to_vec())))?;
        array2(py, &commands)
    }

    /// A physics step has passed: the agents are at `positions` (agents, 2); `failed`
    /// (agents,) marks those that have failed.
    fn sense(
        &self,
        py: Python<'_>,
        positions: PyReadonlyArrayDyn<'_, f64>,
        failed: PyReadonlyArray1<'_, bool>,
    ) -> PyResult<()> {
        let n = self.scn.config.agents.count;
        let positions = pairs(as_flat("positions", &positions, &[n, 2])?);
        let failed = contiguous("failed", &failed)?.to_vec();
        self.with(|p| detached(py, "sense", || p.sense(&positions, &failed)))
    }

    /// `steps` physics steps have passed with the agents at `positions` (agents, 2) and
    /// `failed` (agents,) those failed: each sensed and the next commands decided, in one
    /// call. The commands for the coming physics step, (agents, 2).
    fn advance<'py>(
        &self,
        py: Python<'py>,
        positions: PyReadonlyArrayDyn<'_, f64>,
        failed: PyReadonlyArray1<'_, bool>,
        steps: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.scn.config.agents.count;
        let positions = pairs(as_flat("positions", &positions, &[n, 2])?);
        let failed = contiguous("failed", &failed)?.to_vec();
        let commands = self.with(|p| {
            detached(py, "advance", || Ok(p.advance(&positions, &failed, steps)?.to_vec()))
        })?;
        array2(py, &commands)
    }

    /// What was flown, as `simulate` records it (contacts unknown: zero). Ends the pilot.
    fn finish(&self, py: Python<'_>) -> PyResult<EpisodeRecord> {
        let pilot = self.pilot().take();
        let Some(pilot) = pilot else {
            return Err(InputError::new_err("pilot: finished already"));
        };
        let ep = pilot.finish();
        EpisodeRecord::new(py, &self.scn, ep)
    }
}

/// One episode's bodies in PhysField's own physics (its map, its start positions), driven
/// one physics step at a time by velocity commands from outside.
#[pyclass(module = "physfield._core")]
pub struct Bodies {
    swarm: Mutex<core::agents::Swarm>,
    starts: Vec<[f64; 2]>,
    failure_times: Vec<f64>,
}

#[pymethods]
impl Bodies {
    #[new]
    fn new(config: &CoreConfig, seed: u64) -> PyResult<Self> {
        let scn = config.scenario();
        let map = scn.map(seed).map_err(py_err)?;
        let starts = scn.start_positions(seed, &map.obstacles).map_err(py_err)?;
        let swarm = core::agents::Swarm::with_obstacles(&scn.config, &map.obstacles, &starts);
        let failure_times =
            scn.failure_times(seed).into_iter().map(|t| t.unwrap_or(f64::NAN)).collect();
        Ok(Self { swarm: Mutex::new(swarm), starts, failure_times })
    }

    /// Where the episode starts its agents, exactly (the bodies hold single precision).
    #[getter]
    fn starts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, &self.starts)
    }

    /// When the seed fails each agent, s (NaN: never), as `simulate` fails them.
    #[getter]
    fn failure_times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.failure_times.clone().into_pyarray(py)
    }

    /// Every body's centre, (agents, 2).
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let swarm = self.swarm.lock().unwrap_or_else(|p| p.into_inner());
        let mut out = vec![[0.0; 2]; swarm.len()];
        swarm.positions(&mut out);
        array2(py, &out)
    }

    /// Tracks `commands` (agents, 2) for one physics step.
    fn step(&self, py: Python<'_>, commands: PyReadonlyArrayDyn<'_, f64>) -> PyResult<()> {
        let mut swarm = self.swarm.lock().unwrap_or_else(|p| p.into_inner());
        let commands = pairs(as_flat("commands", &commands, &[swarm.len(), 2])?);
        let swarm: &mut core::agents::Swarm = &mut swarm;
        detached(py, "step", || {
            swarm.step(&commands);
            Ok(())
        })
    }

    /// Agent `agent` fails: its body stops and no longer collides.
    fn fail(&self, agent: usize) -> PyResult<()> {
        let mut swarm = self.swarm.lock().unwrap_or_else(|p| p.into_inner());
        if agent >= swarm.len() {
            return Err(InputError::new_err(format!(
                "agent: must be below {}, got {agent}",
                swarm.len()
            )));
        }
        swarm.fail(agent);
        Ok(())
    }
}
