//! `EpisodeRecord`: one recorded episode as typed attributes (NumPy arrays and numbers),
//! the result `simulate` returns.

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods};
use physfield_core as core;
use pyo3::prelude::*;

/// One recorded episode. Arrays are NumPy; `obstacles` is the episode's map as the config
/// writes obstacles (JSON), since a map mixes boxes and circles.
#[pyclass(module = "physfield._core", frozen, get_all)]
pub struct EpisodeRecord {
    coverage_m2: f64,
    coverage_fraction: f64,
    distance_flown: f64,
    idleness_mean: f64,
    idleness_worst: f64,
    /// When each target was found, s (NaN: never), (targets,); empty without targets.
    detection_times: Py<PyArray1<f64>>,
    /// The mean time to detection, a target never found counting the episode's end plus
    /// `targets.miss_penalty`, s (0 without targets).
    detection_cost: f64,
    /// When the episode ended, s: its duration, or when the last target was found.
    ended_at: f64,
    agent_wall: u32,
    agent_obstacle: u32,
    agent_agent: u32,
    agent_moving: u32,
    reversals: u32,
    pheromones: u32,
    /// Paths a planner gave up on a sensed map, blocked by a newly found obstacle.
    replans: u32,
    /// Local comms (zero with global ones): broadcasts, their bytes, messages received.
    messages: u64,
    message_bytes: u64,
    messages_delivered: u64,
    /// Mean age of what agents believe of covered cells, s; mean fraction they know of.
    belief_staleness: f64,
    belief_known: f64,
    /// Area covered again by agents that believed it uncovered, m².
    stale_redundant_m2: f64,
    /// When each agent failed, s (NaN: it worked to the end), (agents,).
    failure_times: Py<PyArray1<f64>>,
    /// Batteries (`[energy]`): flights begun, agents run dry, agent-seconds flying home,
    /// flying out again, on the ground and in the air.
    sorties: u32,
    ran_dry: u32,
    to_base_s: f64,
    from_base_s: f64,
    ground_s: f64,
    airborne_s: f64,
    /// Each battery's charge as a share of a full one at each sample (T, agents); (0,
    /// agents) without batteries.
    energy_curve: Py<PyArray2<f64>>,
    /// Sample times, s (T,).
    times: Py<PyArray1<f64>>,
    /// Covered m² at each sample (T,).
    coverage_curve: Py<PyArray1<f64>>,
    /// Mean idleness at each sample, s (T,).
    idleness_curve: Py<PyArray1<f64>>,
    /// The fraction of the map known at each sample (T,).
    known_curve: Py<PyArray1<f64>>,
    /// The fraction of the map known at the end.
    known_fraction: f64,
    /// Agent positions (T, agents, 2); NaN once an agent failed.
    trajectory: Py<PyArray3<f64>>,
    field_times: Py<PyArray1<f64>>,
    /// Interior generator weights (rows, G): the initial field, then every update.
    field_weights: Py<PyArray2<f64>>,
    /// Interior generator positions (G, 2).
    generators: Py<PyArray2<f64>>,
    /// Visit counts per coverage cell (cells_x, cells_y).
    visits: Py<PyArray2<u32>>,
    /// Which cells the map lets be covered (cells_x, cells_y).
    coverable: Py<PyArray2<bool>>,
    obstacles: String,
}

impl EpisodeRecord {
    /// The record of `ep`, an episode of `scn` run with `record = true`.
    pub fn new(py: Python<'_>, scn: &core::Scenario, ep: core::EpisodeResult) -> PyResult<Self> {
        let rec = ep.recording.expect("a recorded episode has a recording");
        let agents = scn.config.agents.count;
        let (cx, cy) = scn.cells();
        let generators: Vec<f64> = scn.generator_positions().into_iter().flatten().collect();
        let g = generators.len() / 2;
        let (t, rows) = (rec.times.len(), rec.field_times.len());
        let failed: Vec<f64> = ep.failure_times.iter().map(|t| t.unwrap_or(f64::NAN)).collect();
        Ok(Self {
            coverage_m2: ep.coverage_m2,
            coverage_fraction: ep.coverage_fraction,
            distance_flown: ep.distance_flown,
            idleness_mean: ep.idleness_mean,
            idleness_worst: ep.idleness_worst,
            detection_times: ep.detection_times.into_pyarray(py).unbind(),
            detection_cost: ep.detection_cost,
            ended_at: ep.ended_at,
            agent_wall: ep.contacts.agent_wall,
            agent_obstacle: ep.contacts.agent_obstacle,
            agent_agent: ep.contacts.agent_agent,
            agent_moving: ep.contacts.agent_moving,
            reversals: ep.controller.reversals,
            pheromones: ep.controller.pheromones,
            replans: ep.controller.replans,
            messages: ep.comms.messages,
            message_bytes: ep.comms.bytes,
            messages_delivered: ep.comms.delivered,
            belief_staleness: ep.comms.staleness,
            belief_known: ep.comms.known,
            stale_redundant_m2: ep.comms.redundant_m2,
            failure_times: failed.into_pyarray(py).unbind(),
            sorties: ep.energy.sorties,
            ran_dry: ep.energy.ran_dry,
            to_base_s: ep.energy.to_base_s,
            from_base_s: ep.energy.from_base_s,
            ground_s: ep.energy.ground_s,
            airborne_s: ep.energy.airborne_s,
            energy_curve: {
                let rows = rec.energy.len() / agents.max(1);
                rec.energy.into_pyarray(py).reshape([rows, agents])?.unbind()
            },
            times: rec.times.into_pyarray(py).unbind(),
            coverage_curve: rec.coverage_curve.into_pyarray(py).unbind(),
            idleness_curve: rec.idleness_curve.into_pyarray(py).unbind(),
            known_curve: rec.known_curve.into_pyarray(py).unbind(),
            known_fraction: ep.known_fraction,
            trajectory: rec.trajectory.into_pyarray(py).reshape([t, agents, 2])?.unbind(),
            field_times: rec.field_times.into_pyarray(py).unbind(),
            field_weights: rec.field_weights.into_pyarray(py).reshape([rows, g])?.unbind(),
            generators: generators.into_pyarray(py).reshape([g, 2])?.unbind(),
            visits: ep.visits.into_pyarray(py).reshape([cx, cy])?.unbind(),
            coverable: ep.coverable.into_pyarray(py).reshape([cx, cy])?.unbind(),
            obstacles: core::config::obstacles_json(&ep.obstacles),
        })
    }
}
