//! Controllers driven from outside (`physfield fly`): the team's measured positions go in
//! after every physics step, velocity commands come out every control interval. It runs
//! the `Run` that `run_episode` runs, with the same controller, inputs, field, noise stream
//! and failure handling; only the bodies are elsewhere. Fed the positions an episode's
//! physics produced, and its failures when they fell, it commands what the episode
//! commanded, bit for bit.

use std::borrow::Cow;
use std::sync::Arc;

use crate::agents::World;
use crate::episode::{EpisodeResult, Run, Scenario};
use crate::error::{Error, Result};
use crate::policy::Policy;

pub struct Pilot<'a> {
    run: Run<'a>,
    /// Holds the run's arena only for the bookkeeping it shares with `run_episode`; it is
    /// never stepped.
    world: World,
    step: usize,
    /// The last commands, failed agents' zeroed.
    commands: Vec<[f64; 2]>,
}

impl Pilot<'static> {
    /// `new`, holding its own copy of the policy (for a caller that keeps the pilot).
    pub fn owning(
        scn: &Arc<Scenario>,
        policy: Option<Policy>,
        seed: u64,
        starts: Option<&[[f64; 2]]>,
        record: bool,
    ) -> Result<Self> {
        Self::with_policy(scn, policy.map(Cow::Owned), seed, starts, record)
    }
}

impl<'a> Pilot<'a> {
    /// A pilot of episode `seed` (its map, noise and initial field), the agents starting at
    /// `starts` (measured), or where the seed puts them. No failure falls by itself: the
    /// caller reports them (`sense`).
    pub fn new(
        scn: &Arc<Scenario>,
        policy: Option<&'a Policy>,
        seed: u64,
        starts: Option<&[[f64; 2]]>,
        record: bool,
    ) -> Result<Self> {
        Self::with_policy(scn, policy.map(Cow::Borrowed), seed, starts, record)
    }

    fn with_policy(
        scn: &Arc<Scenario>,
        policy: Option<Cow<'a, Policy>>,
        seed: u64,
        starts: Option<&[[f64; 2]]>,
        record: bool,
    ) -> Result<Self> {
        let map = scn.map(seed)?;
        let starts = match starts {
            Some(s) if s.len() != scn.config.agents.count => {
                return Err(Error::input(
                    "starts",
                    format!("must hold {} positions, got {}", scn.config.agents.count, s.len()),
                ));
            }
            Some(s) => s.to_vec(),
            None => scn.start_positions(seed, &map.obstacles)?,
        };
        let mut world = World::new(&scn.config);
        let none = vec![None; starts.len()];
        let run = Run::start_at(scn, policy, seed, map, &starts, none, record, &mut world)?;
        let commands = vec![[0.0; 2]; starts.len()];
        Ok(Self { run, world, step: 0, commands })
    }

    /// Physics steps done so far.
    pub fn step(&self) -> usize {
        self.step
    }

    /// Whether the episode's duration has been flown.
    pub fn finished(&self) -> bool {
        self.step >= self.run.scn().steps
    }

    /// The episode's map: its obstacles, fixed ones first.
    pub fn obstacles(&self) -> &[crate::config::Obstacle] {
        &self.run.map.obstacles
    }

    /// The field's interior weights now (field controllers; `None` for the others).
    pub fn field_weights(&self) -> Option<&[f64]> {
        self.run.controller.field_weights()
    }

    /// What the team has sensed so far.
    pub fn coverage(&self) -> &crate::coverage::CoverageGrid {
        &self.run.grid
    }

    /// The agents' positions as last sensed (at first, where they start).
    pub fn positions(&self) -> &[[f64; 2]] {
        &self.run.positions
    }

    /// The velocity commands for the coming physics step: new ones at every control step,
    /// else the last ones. A failed agent's is zero.
    pub fn decide(&mut self) -> &[[f64; 2]] {
        self.run.before_physics(self.step, &mut self.world);
        for ((out, c), &ok) in
            self.commands.iter_mut().zip(&self.run.commands).zip(&self.run.working)
        {
            *out = if ok { *c } else { [0.0; 2] };
        }
        &self.commands
    }

    /// The physics step has passed: the agents are at `positions`, and those `failed` have
    /// failed (now or before).
    pub fn sense(&mut self, positions: &[[f64; 2]], failed: &[bool]) -> Result<()> {
        let n = self.run.positions.len();
        if positions.len() != n || failed.len() != n {
            return Err(Error::input(
                "positions",
                format!(
                    "positions and failed must hold {n} agents, got {} and {}",
                    positions.len(),
                    failed.len()
                ),
            ));
        }
        if let Some(i) = positions.iter().flatten().position(|v| !v.is_finite()) {
            return Err(Error::input("positions", format!("element {i} is not finite")));
        }
        let t = (self.step + 1) as f64 * self.run.scn().config.episode.physics_dt;
        for (f, &now) in self.run.failures.iter_mut().zip(failed) {
            if now && f.is_none() {
                *f = Some(t);
            }
        }
        self.run.positions.copy_from_slice(positions);
        self.run.sense(self.step, &mut self.world);
        self.step += 1;
        Ok(())
    }

    /// `steps` physics steps have passed with the agents held at `positions` (a real-time
    /// loop that fell behind, or one step in lockstep): each is sensed, and the commands for
    /// the next step decided, until the episode is flown. The last commands.
    pub fn advance(
        &mut self,
        positions: &[[f64; 2]],
        failed: &[bool],
        steps: usize,
    ) -> Result<&[[f64; 2]]> {
        for _ in 0..steps {
            if self.finished() {
                break;
            }
            self.sense(positions, failed)?;
            if !self.finished() {
                self.decide();
            }
        }
        Ok(&self.commands)
    }

    /// What was flown, as `run_episode` reports it (contacts are not known: zero).
    pub fn finish(self) -> EpisodeResult {
        self.run.finish(&self.world)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{
        CommsMode, Config, ControllerKind, FieldDistance, Obstacle, PolicyInput::*,
    };

    /// An episode run as `run_episode` runs it, with the positions after every physics step,
    /// the agents working then, and the commands of every step.
    type Flown = (Vec<Vec<[f64; 2]>>, Vec<Vec<bool>>, Vec<Vec<[f64; 2]>>);

    fn fly(scn: &Arc<Scenario>, policy: Option<&Policy>, seed: u64) -> Flown {
        let mut world = World::new(&scn.config);
        let mut run = Run::start(scn, policy, seed, false, &mut world).unwrap();
        let (mut positions, mut working, mut commands) = (Vec::new(), Vec::new(), Vec::new());
        for step in 0..scn.steps {
            crate::episode::step_tile(std::slice::from_mut(&mut run), &mut world, step..step + 1);
            commands.push(run.commands.clone());
            positions.push(run.positions.clone());
            working.push(run.working.clone());
        }
        (positions, working, commands)
    }

    #[test]
    fn a_pilot_fed_an_episodes_positions_commands_what_the_episode_commanded() {
        use ControllerKind::*;
        for (kind, local, path) in [
            (Physfield, false, false),
            (Physfield, true, false),
            (Physfield, true, true),
            (CoverageField, false, false),
            (CoverageField, false, true),
            (Frontier, true, false),
            (Pherphys, false, false),
            (Stico, true, false),
            (Lawnmower, false, false),
            (CorrelatedWalk, false, false),
        ] {
            let mut cfg = Config::default();
            cfg.controller.kind = kind;
            cfg.controller.lawnmower.replan = true;
            cfg.episode.duration = 15.0;
            cfg.agents.failures = 2;
            cfg.agents.failure_window = [3.0, 10.0];
            cfg.policy.inputs = vec![Covered, TimeSinceVisit, NearestDistance, PreviousWeight];
            if local {
                cfg.comms.mode = CommsMode::Local;
            }
            if path {
                // A wall with a door across the square, and the field's distances round it.
                cfg.area.obstacles = vec![
                    Obstacle::Box { center: [10.0, 6.0], size: [0.4, 12.0] },
                    Obstacle::Box { center: [10.0, 17.5], size: [0.4, 5.0] },
                ];
                cfg.field.distance = FieldDistance::Path;
                cfg.policy.inputs = vec![Covered, PathUncovered, PathNearestDistance, VisitAge];
            }
            let scn = Scenario::new(cfg).unwrap();
            let genome: Vec<f64> =
                (0..scn.config.genome_size()).map(|i| (i as f64 * 0.7).sin()).collect();
            let policy = scn.policy(&genome).unwrap();
            let (positions, working, commands) = fly(&scn, Some(&policy), 11);
            let mut pilot = Pilot::new(&scn, Some(&policy), 11, None, false).unwrap();
            for step in 0..scn.steps {
                let got = pilot.decide().to_vec();
                // Working before this step: a failed agent's command is zero.
                let before =
                    if step == 0 { vec![true; got.len()] } else { working[step - 1].clone() };
                for (i, (g, c)) in got.iter().zip(&commands[step]).enumerate() {
                    let want = if before[i] { *c } else { [0.0; 2] };
                    assert_eq!(
                        g.map(f64::to_bits),
                        want.map(f64::to_bits),
                        "{kind:?} {local} {path} step {step}"
                    );
                }
                let failed: Vec<bool> = working[step].iter().map(|w| !w).collect();
                pilot.sense(&positions[step], &failed).unwrap();
            }
            assert!(pilot.finished());
            let ep = pilot.finish();
            let alone = crate::run_episode(&scn, Some(&policy), 11, false).unwrap();
            assert_eq!(ep.coverage_m2, alone.coverage_m2, "{kind:?}");
            assert_eq!(ep.visits, alone.visits);
            assert_eq!(ep.failure_times, alone.failure_times);
        }
    }

    #[test]
    fn bad_positions_are_refused_by_name() {
        let scn = Scenario::lasting(1.0);
        let mut pilot = Pilot::new(&scn, None, 0, None, false).unwrap();
        pilot.decide();
        let err = pilot.sense(&[[0.0; 2]; 3], &[false; 3]).unwrap_err().to_string();
        assert!(err.contains("positions"), "{err}");
        let err = pilot.sense(&[[f64::NAN, 0.0]; 5], &[false; 5]).unwrap_err().to_string();
        assert!(err.contains("not finite"), "{err}");
        assert!(Pilot::new(&scn, None, 0, Some(&[[1.0, 1.0]]), false).is_err());
    }
}
