//! One episode: random generator weights and start positions, the policy reshaping the
//! field every `field_update_interval`, agents following it through Rapier, coverage
//! updated after every physics step.

use std::borrow::Cow;
use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use crate::agents::{Contacts, World};
use crate::comms::{Beliefs, CommsStats};
use crate::config::{CommsMode, EpisodeStop, Obstacle};
use crate::controllers::{self, Controller, ControllerStats, Steered, View};
use crate::coverage::CoverageGrid;
pub use crate::energy::EnergyStats;
use crate::energy::{Change, Energy};
use crate::error::Result;
use crate::flight::Flight;
use crate::map::Map;
use crate::map_beliefs::MapBeliefs;
use crate::policy::Policy;
use crate::position_noise::PositionNoise;
use crate::records::Idleness;
pub use crate::records::Recording;
use crate::scenario::FailureTimes;
pub use crate::scenario::Scenario;
use crate::shared::Exchanged;
use crate::stages::{self, Stage};
use crate::streams::{stream, STREAM_NOISE};
use crate::targets::{TargetBeliefs, Targets};

/// The team's `View` at (`step`, `t`) of a run's fields, each borrowed on its own so that
/// the caller may hold the controller mutably beside it.
macro_rules! team_view {
    ($step:expr, $t:expr, $positions:expr, $working:expr, $grid:expr, $map:expr,
     $beliefs:expr, $targets:expr, $map_belief:expr) => {
        View {
            step: $step,
            t: $t,
            positions: $positions,
            working: $working,
            coverage: $grid,
            map: $map,
            beliefs: $beliefs.as_ref(),
            targets: $targets.as_ref(),
            believer: None,
            map_belief: $map_belief.as_ref().map(MapBeliefs::team),
            map_beliefs: $map_belief.as_ref(),
        }
    };
}

/// The outcome of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeResult {
    pub coverage_m2: f64,
    pub coverage_fraction: f64,
    pub contacts: Contacts,
    pub controller: ControllerStats,
    /// Total path length of all agents, metres.
    pub distance_flown: f64,
    /// Idleness (the time a coverable cell has gone unsensed), sampled every second: its
    /// mean over cells and samples, and the worst any cell reached, seconds.
    pub idleness_mean: f64,
    pub idleness_worst: f64,
    /// The covered area over the episode, sampled every second, averaged, m²: the area
    /// under the coverage curve over its length (covering sooner scores more).
    pub coverage_mean: f64,
    /// The fraction of the map the team knew at the end (1 with known obstacles).
    pub known_fraction: f64,
    /// When each target was found, seconds (NaN: never; empty without targets).
    pub detection_times: Vec<f64>,
    /// The `detection` fitness's cost: the mean time to find a target, one never found
    /// counting the episode's end plus `targets.miss_penalty`, seconds (0 without targets).
    pub detection_cost: f64,
    /// When the episode ended, seconds: its duration, or when the last target was found
    /// (`episode.stop = "all_found"`).
    pub ended_at: f64,
    /// Cells x-major (`ix * cells_y + iy`).
    pub visits: Vec<u32>,
    /// The episode's map: its obstacles, fixed ones first, and which cells it lets be
    /// covered (x-major, as `visits`).
    pub obstacles: Vec<Obstacle>,
    pub coverable: Vec<bool>,
    /// When each agent failed, seconds (`None`: it worked to the end); with `[energy]`,
    /// also when one ran dry.
    pub failure_times: Vec<Option<f64>>,
    /// Sorties, agents run dry, and time to and from the bases (`[energy]`).
    pub energy: EnergyStats,
    /// Messages, bytes and how well beliefs kept up (all zero with global comms).
    pub comms: CommsStats,
    pub recording: Option<Recording>,
}

/// One episode in progress in a shared world: everything but the bodies, which live in the
/// tile's `World` under `arena`. Kept together so the step reads like the model. The
/// lifetime is the policy's borrow; runs an outside caller steers have none (`'static`).
pub(crate) struct Run<'a> {
    scn: Arc<Scenario>,
    pub(crate) map: Arc<Map>,
    pub(crate) arena: usize,
    pub(crate) controller: Box<dyn Controller + 'a>,
    pub(crate) grid: CoverageGrid,
    /// Each agent's belief, with local comms.
    pub(crate) beliefs: Option<Beliefs>,
    noise: ChaCha8Rng,
    pub(crate) positions: Vec<[f64; 2]>,
    previous: Vec<[f64; 2]>,
    pub(crate) commands: Vec<[f64; 2]>,
    /// What stands between the commands and the bodies: an airframe, the wind (`None`:
    /// neither, and the bodies track the commands).
    flight: Option<Flight>,
    /// The errors on the positions the controllers see (`None`: they see the true ones).
    position_noise: Option<PositionNoise>,
    /// False once an agent has failed, and while it is on the ground at a base.
    pub(crate) working: Vec<bool>,
    /// The batteries and the return rule (`None`: agents fly forever).
    energy: Option<Energy>,
    /// What the batteries changed at this instant, and who ran dry this step (reused).
    changes: Vec<Change>,
    ran_dry: Vec<usize>,
    pub(crate) failures: FailureTimes,
    failed_at: Vec<Option<f64>>,
    distance_flown: f64,
    pub(crate) idleness: Idleness,
    /// The targets to find, when the config has targets, and what the team (and with local
    /// comms each agent) believes of where they are.
    pub(crate) targets: Option<Targets>,
    pub(crate) target_beliefs: Option<TargetBeliefs>,
    /// What the team has sensed of the map, when obstacles are found in flight.
    pub(crate) map_belief: Option<MapBeliefs>,
    /// The moving obstacles now (shape, speed), and their centres at the end of the step.
    pub(crate) moving: Vec<(Obstacle, f64)>,
    moving_next: Vec<[f64; 2]>,
    /// The time the episode ended: its duration, or sooner once every target is found
    /// (`episode.stop = "all_found"`); `None` while it runs.
    pub(crate) ended_at: Option<f64>,
    recording: Option<Recording>,
}

impl<'a> Run<'a> {
    /// Sets the episode up in its own arena of `world`, at t = 0, with the config's
    /// controller.
    pub(crate) fn start(
        scn: &Arc<Scenario>,
        policy: Option<&'a Policy>,
        seed: u64,
        record: bool,
        world: &mut World,
    ) -> Result<Self> {
        let map = scn.map(seed)?;
        let starts = scn.start_positions(seed, &map.obstacles)?;
        let failures = scn.failure_times(seed);
        let policy = policy.map(Cow::Borrowed);
        Self::start_at(scn, policy, seed, map, &starts, failures, record, world)
    }

    /// `start` with the agents at `starts` and failing at `failures` (for a pilot: measured
    /// starts, and failures reported as they come).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn start_at(
        scn: &Arc<Scenario>,
        policy: Option<Cow<'a, Policy>>,
        seed: u64,
        map: Arc<Map>,
        starts: &[[f64; 2]],
        failures: FailureTimes,
        record: bool,
        world: &mut World,
    ) -> Result<Self> {
        let controller = controllers::build(scn, policy, seed, starts, &map);
        Self::start_with(scn, map, controller, (seed, failures), starts, record, world)
    }

    /// The scenario this run is an episode of.
    pub(crate) fn scn(&self) -> &Scenario {
        &self.scn
    }

    /// `start` for an episode an outside caller steers.
    pub(crate) fn start_steered(
        scn: &Arc<Scenario>,
        steered: Steered,
        seed: u64,
        world: &mut World,
    ) -> Result<Self> {
        let map = scn.map(seed)?;
        let starts = scn.start_positions(seed, &map.obstacles)?;
        let controller = controllers::build_steered(scn, steered, seed, starts.len());
        let failures = scn.failure_times(seed);
        Self::start_with(scn, map, controller, (seed, failures), &starts, false, world)
    }

    fn start_with(
        scn: &Arc<Scenario>,
        map: Arc<Map>,
        controller: Box<dyn Controller + 'a>,
        (seed, failures): (u64, FailureTimes),
        starts: &[[f64; 2]],
        record: bool,
        world: &mut World,
    ) -> Result<Self> {
        let targets = Targets::new(&scn.config, &map.grid, seed)?;
        let target_beliefs =
            targets.as_ref().map(|_| TargetBeliefs::of_targets(&scn.config, &map.grid));
        let starts = starts.to_vec();
        let n = starts.len();
        let position_noise = PositionNoise::new(&scn.config, seed, &starts, &map.grid);
        let energy = Energy::new(&scn.config, (&map.grid, &map.obstacles), n)?;
        let mut run = Run {
            scn: Arc::clone(scn),
            arena: world.add_arena(&scn.config, &map.obstacles, &starts),
            controller,
            grid: map.grid.clone(),
            beliefs: (scn.config.comms.mode == CommsMode::Local)
                .then(|| Beliefs::new(&scn.config, &map.grid, &starts, seed)),
            map,
            noise: stream(seed, STREAM_NOISE),
            positions: starts.clone(),
            previous: starts.clone(),
            commands: vec![[0.0; 2]; n],
            flight: Flight::new(&scn.config, seed, &starts),
            position_noise,
            working: vec![true; n],
            energy,
            changes: Vec::new(),
            ran_dry: Vec::new(),
            failures,
            failed_at: vec![None; n],
            distance_flown: 0.0,
            idleness: Idleness::first_at_one_second(),
            targets,
            target_beliefs,
            map_belief: None,
            moving: scn
                .config
                .area
                .moving_obstacles
                .iter()
                .map(|m| (m.shape(0.0), m.speed))
                .collect(),
            moving_next: Vec::new(),
            ended_at: None,
            recording: record.then(Recording::default),
        };
        for p in &starts {
            run.grid.observe(*p, None, 0.0);
        }
        if scn.config.senses_obstacles() {
            run.map_belief = Some(MapBeliefs::of_map(&scn.config, &run.map.grid));
        }
        run.sense_map();
        run.fail_due(world, 0, 0.0);
        let known = run.known_fraction();
        if let Some(rec) = run.recording.as_mut() {
            rec.sample(0.0, (&run.grid, known), &run.positions, &run.working);
            rec.field(0.0, run.controller.field_weights());
            if let Some(energy) = &run.energy {
                rec.energy.extend(energy.levels());
            }
        }
        Ok(run)
    }

    /// `decide` of the controller at the moment before physics step `step`.
    pub(crate) fn decide(&mut self, policy: &Policy, step: usize, out: &mut [f64]) -> bool {
        let t = step as f64 * self.scn.config.episode.physics_dt;
        self.tell_controller(step, t, |controller, view| controller.decide(policy, view, out))
    }

    /// Agents fail at the first sample instant at or after their failure time, before that
    /// instant is recorded: the trajectory is NaN from the failure time on.
    fn fail_due(&mut self, world: &mut World, step: usize, t: f64) {
        for agent in 0..self.failures.len() {
            if self.working[agent] && self.failures[agent].is_some_and(|w| t >= w) {
                self.fail(world, agent, step, t);
            }
        }
    }

    /// Agent `agent` fails at (`step`, `t`): its body leaves the world, for good.
    fn fail(&mut self, world: &mut World, agent: usize, step: usize, t: f64) {
        self.working[agent] = false;
        world.fail(self.arena, agent);
        self.failed_at[agent] = Some(t);
        if let Some(energy) = self.energy.as_mut() {
            energy.is_out(agent);
        }
        self.tell_controller(step, t, |controller, view| controller.on_failure(agent, view));
    }

    /// Calls `tell` with the controller and the team's view at (`step`, `t`); its answer.
    fn tell_controller<R>(
        &mut self,
        step: usize,
        t: f64,
        tell: impl FnOnce(&mut dyn Controller, &View) -> R,
    ) -> R {
        let Run {
            controller,
            positions,
            working,
            grid,
            map,
            beliefs,
            target_beliefs,
            map_belief,
            position_noise,
            energy,
            ..
        } = self;
        let (positions, grid) = seen(position_noise, positions, grid);
        let working = on_duty(energy, working);
        let view =
            team_view!(step, t, positions, working, grid, map, beliefs, target_beliefs, map_belief);
        tell(controller.as_mut(), &view)
    }

    /// At a control instant: who turns for home (its work handed out), who lands (its body
    /// out of the world) and who takes off again (a new agent joining its controller).
    fn review_batteries(&mut self, world: &mut World, step: usize, t: f64) {
        let Some(energy) = self.energy.as_mut() else {
            return;
        };
        let mut changes = std::mem::take(&mut self.changes);
        changes.clear();
        energy.review(t, seen(&self.position_noise, &self.positions, &self.grid).0, &mut changes);
        for &change in &changes {
            match change {
                Change::Leaves(i) => self.tell_controller(step, t, |c, v| c.on_leave(i, v)),
                Change::Lands(i) => {
                    self.working[i] = false;
                    world.fail(self.arena, i);
                }
                Change::TakesOff(i) => {
                    self.working[i] = true;
                    world.take_off(self.arena, i);
                    if let Some(flight) = self.flight.as_mut() {
                        flight.take_off(i);
                    }
                    self.tell_controller(step, t, |c, v| c.on_rejoin(i, v));
                }
            }
        }
        self.changes = changes;
    }

    /// Before physics step `step`: the controller's housekeeping, commands every control
    /// interval, and the bodies' velocity tracking.
    pub(crate) fn before_physics(&mut self, step: usize, world: &mut World) {
        let t = step as f64 * self.scn.config.episode.physics_dt;
        let Run {
            controller,
            positions,
            working,
            grid,
            commands,
            noise,
            recording,
            map,
            beliefs,
            target_beliefs,
            map_belief,
            position_noise,
            energy,
            ..
        } = self;
        let truth = &positions[..];
        let (positions, grid) = seen(position_noise, positions, grid);
        let flying = &working[..];
        let working = on_duty(energy, working);
        // Messages carry the state at their instant: the beliefs before the controller
        // acts on them, and the marks it drops at this step.
        let exchange = beliefs.is_some() && step % self.scn.steps_per_exchange == 0;
        let clock = stages::start();
        if let (Some(b), true) = (beliefs.as_mut(), exchange) {
            b.exchange(t, (truth, positions), flying);
            let senders = flying.iter().filter(|&&ok| ok).count() as u64;
            let shared = [
                target_beliefs.as_mut().map(|t| t as &mut dyn Exchanged),
                map_belief.as_mut().map(|m| m as &mut dyn Exchanged),
            ];
            for held in shared.into_iter().flatten() {
                held.exchange(b.deliveries());
                b.count_bytes(senders * held.message_bytes());
            }
        }
        clock.stop(Stage::Sensing);
        let view =
            team_view!(step, t, positions, working, grid, map, beliefs, target_beliefs, map_belief);
        let clock = stages::start();
        let reshaped = controller.before_step(&view);
        clock.stop(Stage::Policy);
        if reshaped {
            if let Some(rec) = recording.as_mut() {
                rec.field(t, controller.field_weights());
            }
        }
        if let (Some(b), true) = (beliefs.as_mut(), exchange) {
            controller.exchange(b.deliveries());
            let senders = (0..working.len()).filter(|&s| working[s]);
            b.count_bytes(senders.map(|s| controller.message_bytes(s)).sum());
        }
        let view =
            team_view!(step, t, positions, working, grid, map, beliefs, target_beliefs, map_belief);
        if step % self.scn.steps_per_control == 0 {
            let clock = stages::start();
            controller.command(&view, commands, noise);
            if let Some(energy) = energy.as_ref() {
                energy.steer(positions, commands);
            }
            clock.stop(Stage::Controller);
        }
        let cfg = &self.scn.config;
        if !cfg.area.moving_obstacles.is_empty() {
            let dt = cfg.episode.physics_dt;
            self.moving.clear();
            self.moving.extend(cfg.area.moving_obstacles.iter().map(|m| (m.shape(t), m.speed)));
            if step % self.scn.steps_per_control == 0 {
                controllers::steer_clear(
                    cfg,
                    &self.moving,
                    seen(&self.position_noise, &self.positions, &self.grid).0,
                    &self.working,
                    &mut self.commands,
                );
            }
            self.moving_next.clear();
            let next = (step + 1) as f64 * dt;
            self.moving_next.extend(cfg.area.moving_obstacles.iter().map(|m| m.center(next)));
            world.move_obstacles(self.arena, &self.moving_next);
        }
        let clock = stages::start();
        match self.flight.as_mut() {
            Some(flight) => flight.fly(world, self.arena, &self.commands, &self.working),
            None => world.track(self.arena, &self.commands),
        }
        clock.stop(Stage::Rapier);
    }

    /// After physics step `step`: the working agents sense and fly, failures fall due, and
    /// every control interval (and at the end) a sample is recorded.
    fn after_physics(&mut self, step: usize, world: &mut World) {
        let clock = stages::start();
        world.positions(self.arena, &mut self.positions);
        clock.stop(Stage::Rapier);
        self.sense(step, world);
    }

    /// After physics step `step`, with `positions` where the agents now are: what
    /// `after_physics` does once it has read them from the world.
    pub(crate) fn sense(&mut self, step: usize, world: &mut World) {
        let done = step + 1;
        let t = done as f64 * self.scn.config.episode.physics_dt;
        let clock = stages::start();
        if let Some(noise) = self.position_noise.as_mut() {
            let new_fix = done % self.scn.steps_per_control == 0;
            noise.after_step(&self.positions, &self.working, t, new_fix);
        }
        if let Some(beliefs) = self.beliefs.as_mut() {
            // Each agent's own coverage lies where its fixes put it; against the team's
            // grid before this step, what it already held is redundant.
            let (now, before) = match &self.position_noise {
                Some(noise) => (noise.seen(), noise.seen_before()),
                None => (&self.positions[..], &self.previous[..]),
            };
            for (i, (p, q)) in now.iter().zip(before).enumerate() {
                if self.working[i] {
                    beliefs.observe(i, *p, *q, t, &self.grid);
                }
            }
        }
        clock.stop(Stage::Sensing);
        let clock = stages::start();
        for (i, ((p, q), &ok)) in
            self.positions.iter().zip(&self.previous).zip(&self.working).enumerate()
        {
            if !ok {
                continue;
            }
            match self.energy.as_mut().filter(|e| e.is_outbound(i)) {
                Some(energy) => {
                    let mut fresh = false;
                    self.grid.observe_noting(*p, Some(*q), t, |_| fresh = true);
                    if fresh {
                        energy.covered_new(i);
                    }
                }
                None => self.grid.observe(*p, Some(*q), t),
            }
            let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
            self.distance_flown += (dx * dx + dy * dy).sqrt();
        }
        if let Some(energy) = self.energy.as_mut() {
            let wind = self.flight.as_ref().map_or([0.0; 2], Flight::wind);
            let dt = self.scn.config.episode.physics_dt;
            energy.drain((&self.previous, &self.positions), wind, dt, &mut self.ran_dry);
        }
        self.previous.copy_from_slice(&self.positions);
        clock.stop(Stage::Coverage);

        let clock = stages::start();
        if let (Some(targets), Some(beliefs)) =
            (self.targets.as_mut(), self.target_beliefs.as_mut())
        {
            targets.sense(&self.grid, &self.positions, &self.working, t);
            beliefs.sense(&self.grid, &self.positions, &self.working, targets.miss_per_step());
        }
        self.fail_due(world, done, t);
        while let Some(agent) = self.ran_dry.pop() {
            self.fail(world, agent, done, t);
        }
        if done % self.scn.steps_per_control == 0 {
            self.review_batteries(world, done, t);
            if let Some(beliefs) = self.beliefs.as_mut() {
                beliefs.sample(&self.grid, &self.working);
            }
            self.idleness.sample(&self.grid, t);
            if let (Some(targets), Some(beliefs)) =
                (self.targets.as_mut(), self.target_beliefs.as_mut())
            {
                targets.advance(&self.grid, &self.positions, &self.working);
                beliefs.advance(&self.positions, &self.working);
            }
            self.sense_map();
        }
        clock.stop(Stage::Sensing);
        let found = self.scn.config.episode.stop == EpisodeStop::AllFound
            && self.targets.as_ref().is_some_and(Targets::all_found);
        if done % self.scn.steps_per_control == 0 || done == self.scn.steps || found {
            let known = self.known_fraction();
            if let Some(rec) = self.recording.as_mut() {
                rec.sample(t, (&self.grid, known), &self.positions, &self.working);
                if let Some(energy) = &self.energy {
                    rec.energy.extend(energy.levels());
                }
            }
        }
        if found || done == self.scn.steps {
            self.ended_at = Some(t);
        }
    }

    /// Where the controllers see the agents: their true positions, or with
    /// `[sensing.position]` each one's fix.
    pub(crate) fn seen_positions(&self) -> &[[f64; 2]] {
        seen(&self.position_noise, &self.positions, &self.grid).0
    }

    /// The coverage the controllers see: the team's, or with `[sensing.position]` the
    /// coverage as the fixes place it.
    pub(crate) fn seen_coverage(&self) -> &CoverageGrid {
        seen(&self.position_noise, &self.positions, &self.grid).1
    }

    /// The fraction of the map the team knows (1 with known obstacles).
    fn known_fraction(&self) -> f64 {
        self.map_belief.as_ref().map_or(1.0, |b| b.team().known_fraction())
    }

    /// With sensed obstacles, every working agent looks round (at the start and every
    /// control interval).
    fn sense_map(&mut self) {
        if let Some(beliefs) = self.map_belief.as_mut() {
            beliefs.sense(&self.map.grid, &self.positions, &self.working);
        }
    }

    /// Whether cell `i` is free as the team knows the map: coverable, or with sensed
    /// obstacles not known to be occupied (an unknown cell is believed free).
    pub(crate) fn seems_free(&self, i: usize) -> bool {
        match &self.map_belief {
            Some(beliefs) => !beliefs.team().is_occupied(i),
            None => self.grid.is_coverable(i),
        }
    }

    /// Whether a moving obstacle covers the centre of coverage cell `i` now.
    pub(crate) fn is_under_traffic(&self, i: usize) -> bool {
        let c = self.grid.centre_of(i);
        self.moving.iter().any(|(o, _)| o.distance(c) < 0.0)
    }

    /// Whether the episode is over (its duration run, or every target found with
    /// `episode.stop = "all_found"`): the step loop then passes it by.
    pub(crate) fn is_over(&self) -> bool {
        self.ended_at.is_some()
    }

    pub(crate) fn finish(self, world: &World) -> EpisodeResult {
        let ended =
            self.ended_at.unwrap_or(self.scn.steps as f64 * self.scn.config.episode.physics_dt);
        EpisodeResult {
            coverage_m2: self.grid.covered_m2(),
            coverage_fraction: self.grid.fraction(),
            contacts: world.contacts(self.arena),
            controller: self.controller.stats(),
            distance_flown: self.distance_flown,
            idleness_mean: self.idleness.mean(),
            idleness_worst: self.idleness.worst(),
            coverage_mean: self.idleness.mean_covered(),
            known_fraction: self.known_fraction(),
            detection_times: self
                .targets
                .as_ref()
                .map(Targets::detection_times)
                .unwrap_or_default(),
            detection_cost: self.targets.as_ref().map_or(0.0, |t| t.detection_cost(ended, true)),
            ended_at: ended,
            visits: self.grid.visits().to_vec(),
            coverable: self.grid.coverable_mask(),
            obstacles: self.map.obstacles.clone(),
            failure_times: self.failed_at,
            energy: self.energy.as_ref().map_or(
                EnergyStats { sorties: self.working.len() as u32, ..EnergyStats::default() },
                Energy::stats,
            ),
            comms: self.beliefs.as_ref().map(Beliefs::stats).unwrap_or_default(),
            recording: self.recording,
        }
    }
}

/// What the controllers see of agents at `positions` that covered `grid`: with position
/// noise, their fixes and the coverage as the fixes place it.
fn seen<'a>(
    noise: &'a Option<PositionNoise>,
    positions: &'a [[f64; 2]],
    grid: &'a CoverageGrid,
) -> (&'a [[f64; 2]], &'a CoverageGrid) {
    noise.as_ref().map_or((positions, grid), |n| (n.seen(), n.grid()))
}

/// Who flies for the controller: the working agents, less those away at a base.
fn on_duty<'a>(energy: &'a Option<Energy>, working: &'a [bool]) -> &'a [bool] {
    energy.as_ref().map_or(working, Energy::duty)
}

/// Runs one episode with the config's controller. For `physfield`, `policy = None` is the
/// static field: the random initial weights stay. With `record = false` nothing is
/// allocated after setup.
pub fn run_episode(
    scn: &Arc<Scenario>,
    policy: Option<&Policy>,
    seed: u64,
    record: bool,
) -> Result<EpisodeResult> {
    run_tile(scn, &[(policy, seed)], record).pop().expect("one job, one result")
}

/// Runs several episodes of one scenario in one Rapier world (a tile of at most
/// `MAX_ARENAS`), stepped together: each result is bit-identical to `run_episode` of the
/// same policy and seed, since the arenas share coordinates but never touch. An episode
/// that cannot start (say its team does not fit) gives its error; the others run.
pub fn run_tile(
    scn: &Arc<Scenario>,
    jobs: &[(Option<&Policy>, u64)],
    record: bool,
) -> Vec<Result<EpisodeResult>> {
    let mut world = World::new(&scn.config);
    let (mut runs, mut started) = (Vec::with_capacity(jobs.len()), Vec::new());
    let mut failed = Vec::new();
    for (i, &(policy, seed)) in jobs.iter().enumerate() {
        match Run::start(scn, policy, seed, record, &mut world) {
            Ok(run) => {
                runs.push(run);
                started.push(i);
            }
            Err(e) => failed.push((i, e)),
        }
    }
    step_tile(&mut runs, &mut world, 0..scn.steps);
    let mut results: Vec<Option<Result<EpisodeResult>>> = (0..jobs.len()).map(|_| None).collect();
    for (run, i) in runs.into_iter().zip(started) {
        results[i] = Some(Ok(run.finish(&world)));
    }
    for (i, e) in failed {
        results[i] = Some(Err(e));
    }
    results.into_iter().map(|r| r.expect("every job has a result")).collect()
}

/// Physics steps `steps` of every run of one tile: the one step loop, for whole episodes
/// (`run_tile`) and for episodes stepped a decision at a time (`stepping`).
pub(crate) fn step_tile(runs: &mut [Run<'_>], world: &mut World, steps: std::ops::Range<usize>) {
    for step in steps {
        if runs.iter().all(Run::is_over) {
            break;
        }
        for run in runs.iter_mut().filter(|r| !r.is_over()) {
            run.before_physics(step, world);
        }
        let clock = stages::start();
        world.step();
        clock.stop(Stage::Rapier);
        for run in runs.iter_mut().filter(|r| !r.is_over()) {
            run.after_physics(step, world);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn same_seed_same_episode_other_seed_differs() {
        let scn = Scenario::lasting(10.0);
        let a = run_episode(&scn, None, 7, true).unwrap();
        let b = run_episode(&scn, None, 7, true).unwrap();
        let c = run_episode(&scn, None, 8, true).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.recording.unwrap().trajectory, c.recording.unwrap().trajectory);
    }

    #[test]
    fn recording_has_a_sample_per_control_interval() {
        let scn = Scenario::lasting(10.0);
        let genome = vec![0.1; 19];
        let policy = scn.policy(&genome).unwrap();
        let ep = run_episode(&scn, Some(&policy), 1, true).unwrap();
        let rec = ep.recording.unwrap();
        assert_eq!(rec.times.len(), 101);
        assert!((rec.times[100] - 10.0).abs() < 1e-9);
        assert_eq!(rec.trajectory.len(), 101 * 5 * 2);
        // Initial random field, then updates at t = 0, 2, 4, 6, 8.
        assert_eq!(rec.field_times, vec![0.0, 0.0, 2.0, 4.0, 6.0, 8.0]);
        assert_eq!(rec.field_weights.len(), 6 * 400);
        assert_eq!(*rec.coverage_curve.last().unwrap(), ep.coverage_m2);
    }

    #[test]
    fn policy_sets_every_weight_within_bounds() {
        let scn = Scenario::lasting(2.5);
        let genome: Vec<f64> = (0..19).map(|i| (i as f64 * 0.77).sin() * 3.0).collect();
        let policy = scn.policy(&genome).unwrap();
        let rec = run_episode(&scn, Some(&policy), 3, true).unwrap().recording.unwrap();
        let initial = &rec.field_weights[..400];
        let updated = &rec.field_weights[400..800];
        assert!(updated.iter().all(|w| (-100.0..=100.0).contains(w)));
        assert_ne!(initial, updated);
    }

    #[test]
    fn given_start_positions_are_used() {
        let mut cfg = Config::default();
        cfg.agents.count = 2;
        cfg.agents.start_positions = Some(vec![[3.0, 4.0], [15.0, 16.0]]);
        cfg.episode.duration = 1.0;
        let scn = Scenario::new(cfg).unwrap();
        let rec = run_episode(&scn, None, 0, true).unwrap().recording.unwrap();
        assert_eq!(&rec.trajectory[..4], &[3.0, 4.0, 15.0, 16.0]);
    }

    #[test]
    fn random_starts_are_clear_of_walls_and_each_other() {
        let scn = Scenario::lasting(1.0);
        for seed in 0..50 {
            let s = scn.start_positions(seed, &[]).unwrap();
            for (i, p) in s.iter().enumerate() {
                assert!(p[0] >= 1.0 && p[0] <= 19.0 && p[1] >= 1.0 && p[1] <= 19.0);
                for q in &s[i + 1..] {
                    assert!((p[0] - q[0]).hypot(p[1] - q[1]) >= 0.5);
                }
            }
        }
    }

    #[test]
    fn impossible_placement_is_an_error() {
        let mut cfg = Config::default();
        cfg.agents.count = 10_000;
        let scn = Scenario::new(cfg).unwrap();
        let err = scn.start_positions(0, &[]).unwrap_err();
        assert!(err.to_string().contains("agents.count"), "{err}");
    }
}
