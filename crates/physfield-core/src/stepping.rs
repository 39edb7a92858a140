//! Episodes an outside caller steps one decision at a time (RL environments): a batch of N
//! episodes of one scenario, in tiles that share Rapier worlds as `batch` does, stepped
//! together over rayon. Either the caller sets the field's weights every update (`Field`:
//! the paper's problem) or commands every agent's velocity every control interval
//! (`Agents`). Fed the decisions a genome makes, a `Field` episode gives the same bits as
//! `run_episode` with that genome: both run the same `Run` through the same calls.

use std::sync::Arc;

use rayon::prelude::*;

use crate::agents::{World, MAX_ARENAS};
use crate::batch::Score;
use crate::config::WEIGHT_LIMIT;
use crate::controllers::{Steered, Steering};
use crate::episode::{step_tile, Run, Scenario};
use crate::error::{Error, Result};
use crate::policy::Policy;

/// What each agent observes in an `Agents` batch, and how it is laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AgentView {
    /// Side of the square coverage patch around the agent's cell, cells (odd).
    pub patch: usize,
    /// How many nearest working teammates are seen.
    pub neighbours: usize,
}

impl AgentView {
    /// Floats per agent: position (2), velocity (2), the patch, and per teammate its
    /// offset (2) and a presence flag.
    pub fn size(&self) -> usize {
        4 + self.patch * self.patch + 3 * self.neighbours
    }
}

/// Buffers one tile's observation reuses from episode to episode.
#[derive(Default)]
struct Scratch {
    velocities: Vec<[f64; 2]>,
    /// Teammates by squared distance.
    order: Vec<(f64, usize)>,
}

/// Channels of a `Field` observation, each cells_x × cells_y: coverage, agents, weights,
/// obstacles.
pub const FIELD_CHANNELS: usize = 4;

/// Steered runs in one Rapier world. They borrow nothing: each holds the scenario by `Arc`.
struct Tile {
    world: World,
    runs: Vec<Run<'static>>,
}

/// N steered episodes of one scenario, all at the same step.
pub struct Episodes {
    scn: Arc<Scenario>,
    tiles: Vec<Tile>,
    steered: Steered,
    view: AgentView,
    tile: usize,
    len: usize,
    step: usize,
    /// Per coverage cell, the interior generator nearest its centre (`Field` weights channel).
    nearest_generator: Vec<usize>,
    /// What the rewards add up to: the area covered, or minus the mean idleness.
    score: Score,
}

fn tiles_of(
    scn: &Arc<Scenario>,
    steered: Steered,
    seeds: &[u64],
    tile: usize,
) -> Result<Vec<Tile>> {
    seeds
        .chunks(tile)
        .map(|chunk| {
            let mut world = World::new(&scn.config);
            let runs = chunk
                .iter()
                .map(|&seed| Run::start_steered(scn, steered, seed, &mut world))
                .collect::<Result<Vec<_>>>()?;
            Ok(Tile { world, runs })
        })
        .collect()
}

fn check(name: &str, values: &[f64], expected: usize, limit: f64) -> Result<()> {
    if values.len() != expected {
        return Err(Error::input(
            name,
            format!("has {} values, expected {expected}", values.len()),
        ));
    }
    match values.iter().position(|v| !v.is_finite() || v.abs() > limit) {
        Some(i) => Err(Error::input(
            name,
            format!("element {i} is {} (must be finite, in [-{limit}, {limit}])", values[i]),
        )),
        None => Ok(()),
    }
}

impl Episodes {
    /// `seeds.len()` episodes at t = 0, `tile` per Rapier world (`None`: as `batch` chooses,
    /// for the current rayon pool).
    pub fn new(
        scn: Arc<Scenario>,
        steered: Steered,
        view: AgentView,
        seeds: &[u64],
        tile: Option<usize>,
    ) -> Result<Self> {
        if view.patch % 2 == 0 {
            return Err(Error::input("patch", format!("must be odd, got {}", view.patch)));
        }
        let tile =
            tile.unwrap_or_else(|| crate::batch::auto_tile(seeds.len())).clamp(1, MAX_ARENAS);
        let nearest_generator = nearest_generators(&scn);
        let tiles = tiles_of(&scn, steered, seeds, tile)?;
        let (len, score) = (seeds.len(), Score::Coverage);
        Ok(Self { scn, tiles, steered, view, tile, len, step: 0, nearest_generator, score })
    }

    /// Rewards that add up to `score` over an episode: the area covered (the default), or
    /// minus the mean idleness, each decision's share of it.
    pub fn scored(mut self, score: Score) -> Self {
        self.score = score;
        self
    }

    /// The running total an episode's rewards are differences of, at time `t` (`over`:
    /// the episode has ended).
    fn total(score: Score, run: &Run, samples: f64, t: f64) -> f64 {
        match score {
            Score::Coverage => run.grid.covered_m2(),
            Score::CoverageMean => run.idleness.sum_of_covered() / samples,
            Score::Idleness => -run.idleness.sum_of_means() / samples,
            // Minus the worst so far: rewards are its growth, summing to the episode's.
            Score::IdlenessWorst => -run.idleness.worst(),
            Score::Detection => run.targets.as_ref().map_or(0.0, |targets| {
                let t = run.ended_at.unwrap_or(t);
                -targets.detection_cost(t, run.is_over())
            }),
        }
    }

    /// Starts every episode again at t = 0 with new seeds (as many as before or not).
    pub fn reset(&mut self, seeds: &[u64]) -> Result<()> {
        // Random start placement can fail for a new seed where it worked for the old ones:
        // then no episode is left (len 0) and the error is returned.
        match tiles_of(&self.scn, self.steered, seeds, self.tile) {
            Ok(tiles) => {
                self.tiles = tiles;
                self.len = seeds.len();
                self.step = 0;
                Ok(())
            }
            Err(e) => {
                self.tiles.clear();
                self.len = 0;
                Err(e)
            }
        }
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scn
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Physics steps done; the time is `step × physics_dt`.
    pub fn step(&self) -> usize {
        self.step
    }

    /// True once the episodes have run their `duration` (or, with `episode.stop =
    /// "all_found"`, every episode has found all its targets).
    pub fn finished(&self) -> bool {
        self.step >= self.scenario().steps || (self.len > 0 && self.runs().all(Run::is_over))
    }

    pub fn agents(&self) -> usize {
        self.scenario().config.agents.count
    }

    /// Interior generators: the length of one episode's `Field` decision.
    pub fn generators(&self) -> usize {
        self.scenario().generators.interior
    }

    /// Physics steps per decision: a field update interval (`Field`) or a control
    /// interval (`Agents`).
    pub fn steps_per_decision(&self) -> usize {
        let scn = self.scenario();
        match self.steered {
            Steered::Field => scn.steps_per_update,
            Steered::Agents => scn.steps_per_control,
        }
    }

    fn runs(&self) -> impl Iterator<Item = &Run<'static>> {
        self.tiles.iter().flat_map(|t| t.runs.iter())
    }

    /// Runs every episode to its next decision point (or its end), in parallel over tiles,
    /// after `steer` gave each run its decision; each episode's newly covered m².
    fn advance(&mut self, steer: impl Fn(usize, &mut Run) + Sync) -> Result<Vec<f64>> {
        if self.finished() {
            return Err(Error::input("step", "the episodes are over: reset them first"));
        }
        let start = self.step;
        let end = (start + self.steps_per_decision()).min(self.scenario().steps);
        let tile = self.tile;
        let (score, samples) =
            (self.score, self.scenario().config.episode.duration.floor().max(1.0));
        let dt = self.scenario().config.episode.physics_dt;
        let (t0, t1) = (start as f64 * dt, end as f64 * dt);
        let mut gains = vec![0.0; self.len];
        self.tiles.par_iter_mut().zip(gains.par_chunks_mut(tile)).enumerate().for_each(
            |(t, (tile_runs, gains))| {
                let Tile { world, runs } = tile_runs;
                let before: Vec<f64> =
                    runs.iter().map(|r| Self::total(score, r, samples, t0)).collect();
                for (i, run) in runs.iter_mut().enumerate() {
                    steer(t * tile + i, run);
                }
                step_tile(runs, world, start..end);
                for ((g, run), b) in gains.iter_mut().zip(runs.iter()).zip(before) {
                    *g = Self::total(score, run, samples, t1) - b;
                }
            },
        );
        self.step = end;
        Ok(gains)
    }

    /// `Field`: sets every episode's interior weights to `scale × values` (N × G, each
    /// value in [−100/scale, 100/scale]) and runs one field update interval. `name` is the
    /// argument's name in errors. Returns each episode's newly covered m².
    pub fn advance_field(&mut self, values: &[f64], scale: f64, name: &str) -> Result<Vec<f64>> {
        if self.steered != Steered::Field {
            return Err(Error::input(name, "these episodes steer agents, not the field"));
        }
        let g = self.generators();
        check(name, values, self.len * g, WEIGHT_LIMIT / scale)?;
        let weights: Vec<f64> = values.iter().map(|v| (v * scale).clamp(-100.0, 100.0)).collect();
        self.advance(|i, run| run.controller.steer(Steering::Weights(&weights[i * g..(i + 1) * g])))
    }

    /// `Agents`: commands every agent's velocity, `max_speed × actions` (N × agents × 2,
    /// each in [−1, 1], the vector clipped to `max_speed`), for one control interval.
    /// Failed agents' actions are ignored. Returns each episode's newly covered m².
    pub fn advance_agents(&mut self, actions: &[f64]) -> Result<Vec<f64>> {
        if self.steered != Steered::Agents {
            return Err(Error::input("actions", "these episodes steer the field, not agents"));
        }
        let a = self.agents();
        check("actions", actions, self.len * a * 2, 1.0)?;
        let v = self.scenario().config.agents.max_speed;
        let velocities: Vec<[f64; 2]> =
            actions.chunks_exact(2).map(|c| [c[0] * v, c[1] * v]).collect();
        self.advance(|i, run| {
            run.controller.steer(Steering::Velocities(&velocities[i * a..(i + 1) * a]))
        })
    }

    /// `Field`: the weights the network `policy` would set now in every episode (N × G),
    /// the same bits as `run_episode` with it would compute at this update.
    pub fn policy_weights(&mut self, policy: &Policy) -> Result<Vec<f64>> {
        if self.steered != Steered::Field {
            return Err(Error::input("genome", "these episodes steer agents, not the field"));
        }
        let (g, step) = (self.generators(), self.step);
        let mut out = vec![0.0; self.len * g];
        let mut chunks = out.chunks_mut(g);
        for run in self.tiles.iter_mut().flat_map(|t| t.runs.iter_mut()) {
            run.decide(policy, step, chunks.next().expect("one row per episode"));
        }
        Ok(out)
    }

    /// Visit counts of every episode's coverage grid, N × cells (x-major).
    pub fn visits(&self) -> Vec<u32> {
        self.runs().flat_map(|r| r.grid.visits().iter().copied()).collect()
    }

    /// Covered m² of every episode (N).
    pub fn covered_m2(&self) -> Vec<f64> {
        self.runs().map(|r| r.grid.covered_m2()).collect()
    }

    /// Agent centres, N × agents × 2 (failed agents where they stopped).
    pub fn positions(&self) -> Vec<f64> {
        self.runs().flat_map(|r| r.positions.iter().flatten().copied()).collect()
    }

    /// Every episode's map: its obstacles, fixed ones first (N lists).
    pub fn obstacles(&self) -> Vec<Vec<crate::config::Obstacle>> {
        self.runs().map(|r| r.map.obstacles.clone()).collect()
    }

    /// Which agents still work, N × agents.
    pub fn working(&self) -> Vec<bool> {
        self.runs().flat_map(|r| r.working.iter().copied()).collect()
    }

    /// Interior weights of every episode, N × G (zeros for `Agents` episodes, which have
    /// no field).
    pub fn weights(&self) -> Vec<f64> {
        let g = self.generators();
        let mut out = vec![0.0; self.len * g];
        for (o, run) in out.chunks_exact_mut(g).zip(self.runs()) {
            if let Some(w) = run.controller.field_weights() {
                o.copy_from_slice(w);
            }
        }
        out
    }

    /// `Field` observations, N × 4 × cells_x × cells_y: coverage (1 sensed), agents (count
    /// of working agents whose centre lies in the cell), weights (the nearest interior
    /// generator's, / 100), obstacles (1 where a cell cannot be covered, or with sensed
    /// obstacles where it is known to be occupied; and where a moving obstacle covers its
    /// centre now).
    pub fn field_observation(&self) -> Vec<f32> {
        let scn = self.scenario();
        let (cx, cy) = scn.cells();
        let cells = cx * cy;
        let mut out = vec![0.0f32; self.len * FIELD_CHANNELS * cells];
        let cell = scn.config.coverage.cell;
        for (o, run) in out.chunks_exact_mut(FIELD_CHANNELS * cells).zip(self.runs()) {
            let (coverage, rest) = o.split_at_mut(cells);
            let (agents, rest) = rest.split_at_mut(cells);
            let (weights, obstacles) = rest.split_at_mut(cells);
            for (c, &v) in coverage.iter_mut().zip(run.seen_coverage().visits()) {
                *c = if v > 0 { 1.0 } else { 0.0 };
            }
            for (p, _) in run.seen_positions().iter().zip(&run.working).filter(|(_, &ok)| ok) {
                let ix = ((p[0] / cell).max(0.0) as usize).min(cx - 1);
                let iy = ((p[1] / cell).max(0.0) as usize).min(cy - 1);
                agents[ix * cy + iy] += 1.0;
            }
            let w = run.controller.field_weights().unwrap_or(&[]);
            for (o, &g) in weights.iter_mut().zip(&self.nearest_generator) {
                *o = w.get(g).map_or(0.0, |w| (w / WEIGHT_LIMIT) as f32);
            }
            for (i, o) in obstacles.iter_mut().enumerate() {
                *o = if run.seems_free(i) && !run.is_under_traffic(i) { 0.0 } else { 1.0 };
            }
        }
        out
    }

    /// `Agents` observations, N × agents × `AgentView::size`, every value in [−1, 1]: the
    /// position over the area's size, the velocity over `max_speed`, the patch of cells
    /// around the agent's (dx-major; 1 sensed, 0 not yet, −1 outside the area or under an
    /// obstacle, moving ones included), then the nearest working teammates, nearest first: offset over the area
    /// diagonal and 1 (0, 0, 0 where there are fewer). A failed agent sees zeros.
    pub fn agent_observation(&self) -> Vec<f32> {
        let mut out = vec![0.0f32; self.len * self.agents() * self.view.size()];
        let per_tile = self.tile * self.agents() * self.view.size();
        out.par_chunks_mut(per_tile).zip(self.tiles.par_iter()).for_each(|(out, tile)| {
            let per_run = self.agents() * self.view.size();
            let mut scratch = Scratch::default();
            for (o, run) in out.chunks_mut(per_run).zip(&tile.runs) {
                self.observe_agents(tile, run, o, &mut scratch);
            }
        });
        out
    }

    /// One episode's agent observations into `out` (agents × size).
    fn observe_agents(&self, tile: &Tile, run: &Run, out: &mut [f32], scratch: &mut Scratch) {
        let scn = self.scenario();
        let cfg = &scn.config;
        let (cx, cy) = scn.cells();
        let cell = cfg.coverage.cell;
        let (w, h, v) = (cfg.area.width, cfg.area.height, cfg.agents.max_speed);
        let diagonal = libm::hypot(w, h);
        let size = self.view.size();
        let half = (self.view.patch / 2) as i64;
        let Scratch { velocities, order } = scratch;
        velocities.resize(run.positions.len(), [0.0; 2]);
        tile.world.velocities(run.arena, velocities);
        let t = self.step() as f64 * cfg.episode.physics_dt;
        let (mut believed, mut believed_working) = (Vec::new(), Vec::new());
        // Where the agents see themselves and each other (with position noise, their fixes).
        let seen = run.seen_positions();
        for ((i, p), o) in seen.iter().enumerate().zip(out.chunks_exact_mut(size)) {
            o.fill(0.0);
            if !run.working[i] {
                continue;
            }
            // With local comms, what the agent believes: its coverage belief, its teammates
            // where it last heard of them.
            let (visits, team, team_working) = match &run.beliefs {
                Some(b) => {
                    b.team_of(i, t, *p, &mut believed, &mut believed_working);
                    (b.grid(i).visits(), &believed[..], &believed_working[..])
                }
                None => (run.seen_coverage().visits(), seen, &run.working[..]),
            };
            let clamp = |x: f64| x.clamp(-1.0, 1.0) as f32;
            o[0] = clamp(p[0] / w);
            o[1] = clamp(p[1] / h);
            o[2] = clamp(velocities[i][0] / v);
            o[3] = clamp(velocities[i][1] / v);
            let ix = ((p[0] / cell).max(0.0) as i64).min(cx as i64 - 1);
            let iy = ((p[1] / cell).max(0.0) as i64).min(cy as i64 - 1);
            let mut k = 4;
            for dx in -half..=half {
                for dy in -half..=half {
                    let (x, y) = (ix + dx, iy + dy);
                    let inside = x >= 0 && y >= 0 && x < cx as i64 && y < cy as i64;
                    let c = if inside { x as usize * cy + y as usize } else { 0 };
                    o[k] = if !inside || !run.seems_free(c) || run.is_under_traffic(c) {
                        -1.0
                    } else if visits[c] > 0 {
                        1.0
                    } else {
                        0.0
                    };
                    k += 1;
                }
            }
            order.clear();
            for (j, q) in team.iter().enumerate() {
                if j != i && team_working[j] {
                    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
                    order.push((dx * dx + dy * dy, j));
                }
            }
            order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            for &(_, j) in order.iter().take(self.view.neighbours) {
                let q = team[j];
                o[k] = clamp((q[0] - p[0]) / diagonal);
                o[k + 1] = clamp((q[1] - p[1]) / diagonal);
                o[k + 2] = 1.0;
                k += 3;
            }
        }
    }
}

/// For every coverage cell, the interior generator nearest its centre.
fn nearest_generators(scn: &Scenario) -> Vec<usize> {
    let (cx, cy) = scn.cells();
    let cell = scn.config.coverage.cell;
    let g = &scn.generators;
    let mut out = Vec::with_capacity(cx * cy);
    for ix in 0..cx {
        for iy in 0..cy {
            let c = [(ix as f64 + 0.5) * cell, (iy as f64 + 0.5) * cell];
            let nearest = (0..g.interior)
                .min_by(|&a, &b| {
                    let da = (g.xs[a] - c[0]).powi(2) + (g.ys[a] - c[1]).powi(2);
                    let db = (g.xs[b] - c[0]).powi(2) + (g.ys[b] - c[1]).powi(2);
                    da.total_cmp(&db)
                })
                .unwrap_or(0);
            out.push(nearest);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::run_episode;

    const VIEW: AgentView = AgentView { patch: 7, neighbours: 4 };

    #[test]
    fn a_field_fed_a_genomes_decisions_is_that_genomes_episode() {
        let scn = Scenario::lasting(9.0);
        let genome: Vec<f64> = (0..19).map(|i| (i as f64 * 0.41).sin() * 2.0).collect();
        let policy = scn.policy(&genome).unwrap();
        let seeds = [5, 8, 13];
        let mut eps = Episodes::new(scn.clone(), Steered::Field, VIEW, &seeds, Some(2)).unwrap();
        let initial = eps.covered_m2();
        let mut total = [0.0; 3];
        while !eps.finished() {
            let w = eps.policy_weights(&policy).unwrap();
            for (t, g) in total.iter_mut().zip(eps.advance_field(&w, 1.0, "weights").unwrap()) {
                *t += g;
            }
        }
        for (i, &seed) in seeds.iter().enumerate() {
            let alone = run_episode(&scn, Some(&policy), seed, true).unwrap();
            assert_eq!(eps.covered_m2()[i].to_bits(), alone.coverage_m2.to_bits());
            let positions = eps.positions();
            let last = alone.recording.unwrap().trajectory;
            assert_eq!(&positions[i * 10..(i + 1) * 10], &last[last.len() - 10..]);
            // The rewards add up to what was covered after the start.
            assert!((initial[i] + total[i] - alone.coverage_m2).abs() < 1e-9);
        }
        assert!(eps.advance_field(&vec![0.0; 3 * 400], 100.0, "action").is_err());
    }

    #[test]
    fn idleness_rewards_add_up_to_minus_the_episodes_mean_idleness() {
        let scn = Scenario::lasting(9.0);
        let genome: Vec<f64> = (0..19).map(|i| (i as f64 * 0.37).cos()).collect();
        let policy = scn.policy(&genome).unwrap();
        let seeds = [6, 11];
        let mut eps = Episodes::new(scn.clone(), Steered::Field, VIEW, &seeds, Some(2))
            .unwrap()
            .scored(Score::Idleness);
        let mut total = [0.0; 2];
        while !eps.finished() {
            let w = eps.policy_weights(&policy).unwrap();
            for (t, g) in total.iter_mut().zip(eps.advance_field(&w, 1.0, "weights").unwrap()) {
                assert!(g <= 0.0);
                *t += g;
            }
        }
        for (i, &seed) in seeds.iter().enumerate() {
            let alone = run_episode(&scn, Some(&policy), seed, false).unwrap();
            assert!(alone.idleness_mean > 0.0);
            assert!(
                (total[i] + alone.idleness_mean).abs() < 1e-9,
                "{} {}",
                total[i],
                alone.idleness_mean
            );
        }
    }

    #[test]
    fn agents_are_the_same_whatever_the_tile_and_position_in_the_batch() {
        let scn = Scenario::lasting(3.0);
        let actions = |n: usize, step: usize| -> Vec<f64> {
            (0..n * 10).map(|k| (((k % 10) + step) as f64 * 0.7).sin()).collect()
        };
        let run = |seeds: &[u64], tile: usize| {
            let mut e =
                Episodes::new(scn.clone(), Steered::Agents, VIEW, seeds, Some(tile)).unwrap();
            let mut step = 0;
            let mut rewards = Vec::new();
            while !e.finished() {
                rewards.push(e.advance_agents(&actions(seeds.len(), step)).unwrap());
                step += 1;
            }
            (e.covered_m2(), e.agent_observation(), rewards)
        };
        let bits = |obs: &[f32]| obs.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let (alone, alone_obs, _) = run(&[21], 1);
        let (many, many_obs, rewards) = run(&[3, 21, 4, 5], 3);
        assert_eq!(alone[0].to_bits(), many[1].to_bits());
        let size = 5 * VIEW.size();
        // Bits, not ==: a zero velocity must not read −0 in a turned arena.
        assert_eq!(bits(&alone_obs), bits(&many_obs[size..2 * size]));
        // At the start every agent is at rest: its velocity reads +0 in every arena.
        let e = Episodes::new(scn.clone(), Steered::Agents, VIEW, &[3, 21, 4, 5], Some(4)).unwrap();
        let start = e.agent_observation();
        let alone = Episodes::new(scn.clone(), Steered::Agents, VIEW, &[4], None).unwrap();
        assert_eq!(bits(&alone.agent_observation()), bits(&start[2 * size..3 * size]));
        assert_eq!(rewards.len(), 30);
        assert!(many_obs.iter().all(|v| (-1.0..=1.0).contains(v)));
    }

    #[test]
    fn bad_decisions_are_named() {
        let scn = Scenario::lasting(1.0);
        let mut e = Episodes::new(scn, Steered::Agents, VIEW, &[1, 2], None).unwrap();
        let err = e.advance_agents(&[0.0; 3]).unwrap_err().to_string();
        assert!(err.starts_with("actions: has 3 values, expected 20"), "{err}");
        let mut bad = vec![0.0; 20];
        bad[7] = f64::NAN;
        let err = e.advance_agents(&bad).unwrap_err().to_string();
        assert!(err.starts_with("actions: element 7 is NaN"), "{err}");
        bad[7] = 1.5;
        assert!(e.advance_agents(&bad).is_err());
    }
}
