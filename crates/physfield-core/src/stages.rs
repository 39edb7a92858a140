//! Where an episode's time goes, stage by stage (`physfield bench --worlds`): counters in
//! the step loop, kept only for what runs inside `profiled` on its thread. Elsewhere a
//! stage costs one read of a thread-local flag, and no clock is read.

use std::cell::Cell;
use std::time::Instant;

/// The stages an episode's time is split into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Rapier: the bodies' velocity tracking, the physics step, reading the positions.
    Rapier,
    /// The controller's housekeeping before a step: the policy's weight updates (the
    /// network, or a hand rule) and a sensed map's renewals.
    Policy,
    /// The field at the agents: the force (straight or by path) or the sharpened heading.
    Field,
    /// The rest of the controller's commands: planners, walkers, repulsion, noise.
    Controller,
    /// The coverage grid: the cells each agent's sensor sweeps.
    Coverage,
    /// Sensing beyond coverage: beliefs and their exchanges, targets, a sensed map.
    Sensing,
}

/// Every stage, in the order `profiled` reports them.
pub const STAGES: [Stage; 6] = [
    Stage::Rapier,
    Stage::Policy,
    Stage::Field,
    Stage::Controller,
    Stage::Coverage,
    Stage::Sensing,
];

impl Stage {
    /// As the bench names it.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Rapier => "rapier",
            Stage::Policy => "policy",
            Stage::Field => "field",
            Stage::Controller => "controller",
            Stage::Coverage => "coverage",
            Stage::Sensing => "sensing",
        }
    }
}

thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static SECONDS: Cell<[f64; STAGES.len()]> = const { Cell::new([0.0; STAGES.len()]) };
}

/// A stage's clock, running only while profiling.
#[must_use]
pub struct Timer(Option<Instant>);

/// Starts timing (nothing, unless this thread is profiling).
#[inline]
pub fn start() -> Timer {
    Timer(ON.with(Cell::get).then(Instant::now))
}

impl Timer {
    /// Adds the time since `start` to `stage` (and, for the field inside a command,
    /// takes it from the controller's).
    #[inline]
    pub fn stop(self, stage: Stage) {
        if let Some(t0) = self.0 {
            let s = t0.elapsed().as_secs_f64();
            SECONDS.with(|c| {
                let mut all = c.get();
                all[stage as usize] += s;
                if stage == Stage::Field {
                    all[Stage::Controller as usize] -= s;
                }
                c.set(all);
            });
        }
    }
}

/// Runs `f` with this thread's stages counted; what it returns, the seconds it took, and
/// each stage's seconds in `STAGES`' order (what no stage counts is the rest of the loop).
pub fn profiled<R>(f: impl FnOnce() -> R) -> (R, f64, [f64; STAGES.len()]) {
    SECONDS.with(|c| c.set([0.0; STAGES.len()]));
    ON.with(|on| on.set(true));
    let t0 = Instant::now();
    let out = f();
    let total = t0.elapsed().as_secs_f64();
    ON.with(|on| on.set(false));
    (out, total, SECONDS.with(Cell::get))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_count_only_inside_profiled_and_the_field_comes_out_of_the_controller() {
        start().stop(Stage::Rapier); // not profiling: nothing kept
        let ((), total, seconds) = profiled(|| {
            let command = start();
            let field = start();
            std::thread::sleep(std::time::Duration::from_millis(20));
            field.stop(Stage::Field);
            command.stop(Stage::Controller);
        });
        assert_eq!(seconds[Stage::Rapier as usize], 0.0);
        assert!(seconds[Stage::Field as usize] >= 0.02 && total >= 0.02);
        // The command's time less the field's, which it spans: never below zero.
        assert!(seconds[Stage::Controller as usize] >= 0.0);
    }
}
