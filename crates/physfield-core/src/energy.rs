//! Battery endurance with return to base (`[energy]`, docs/uavs.md#endurance): the one
//! return rule every controller's commands pass through. Each agent's battery drains with
//! the power its airspeed draws; when what is left reaches the flight home by path plus the
//! reserve, the agent leaves its controller, flies home, lands, swaps and takes off again.

use crate::config::{signed_clearance, AirframeKind, Config, Obstacle};
use crate::coverage::CoverageGrid;
use crate::error::{Error, Result};
use crate::paths::{Cells, GridSearch, MOVES};

/// How many cells down the path home an agent aims: far enough to fly smoothly, near
/// enough not to cut a corner by much.
const LOOKAHEAD: usize = 4;

/// What an episode's batteries came to (all zero but `sorties` without `[energy]`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyStats {
    /// Flights begun: one per agent at the start, and one per take-off after a swap.
    pub sorties: u32,
    /// Agents whose battery ran out in flight (each failed where it was).
    pub ran_dry: u32,
    /// Agent-seconds flying home, and flying out again after a swap: until the agent
    /// first covers a cell nobody had, for at most as long as its flight home took.
    pub to_base_s: f64,
    pub from_base_s: f64,
    /// Agent-seconds on the ground at a base, and in the air.
    pub ground_s: f64,
    pub airborne_s: f64,
}

/// Where one agent is in its sorties.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Flying for its controller.
    OnDuty,
    /// Flying home by the return rule.
    Returning,
    /// On the ground, swapping, until the given time.
    Landed { until: f64 },
    /// Out for good (failed, or ran dry).
    Out,
}

/// What changed for one agent at a control instant, for the episode to act on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Change {
    /// It turns for home: its controller's work is handed to the others.
    Leaves(usize),
    /// It reached a base: its body leaves the world until take-off.
    Lands(usize),
    /// It takes off again, a fresh battery in: a new agent joining.
    TakesOff(usize),
}

/// How far outside the clear cells an agent looks for the nearest one, cells.
const REACH_FOR_CLEAR: i64 = 6;

/// The bases and every clear cell's path distance to the nearest (Dial's search over the
/// cells whose centre is clear of walls and obstacles by an agent's radius and half a
/// cell: a path along them keeps the body off every face and corner).
struct Homes {
    cells: Cells,
    search: GridSearch,
    bases: Vec<[f64; 2]>,
    /// Each base's cell, in the config's order.
    base_cells: Vec<usize>,
    /// The area's size: the last cells of a row or column stop at its edge.
    size: [f64; 2],
}

impl Homes {
    fn new(cfg: &Config, grid: &CoverageGrid, obstacles: &[Obstacle]) -> Result<Self> {
        let size = [cfg.area.width, cfg.area.height];
        let margin = cfg.agents.radius + 0.5 * grid.cell();
        let clear = (0..grid.cells_x * grid.cells_y)
            .map(|c| {
                grid.is_coverable(c)
                    && signed_clearance(size, obstacles, grid.centre_of(c)) >= margin
            })
            .collect();
        let cells = Cells::new(grid.cells_x, grid.cells_y, grid.cell(), clear);
        let bases = &cfg.energy.bases;
        let mut base_cells = Vec::with_capacity(bases.len());
        for (i, &b) in bases.iter().enumerate() {
            match cells.free_at(b, |c| grid.centre_of(c)) {
                Some(c) => base_cells.push(c),
                None => {
                    return Err(Error::config(
                        format!("energy.bases[{i}]"),
                        format!(
                            "[{}, {}] lies in an obstacle of this map, or nearer one than an \
                             agent can land ({margin} m)",
                            b[0], b[1]
                        ),
                    ))
                }
            }
        }
        let mut search = GridSearch::default();
        search.run(&cells, base_cells.iter().copied());
        Ok(Homes { cells, search, bases: bases.to_vec(), base_cells, size })
    }

    fn centre_of(&self, c: usize) -> [f64; 2] {
        let cell = self.cells.cell;
        let mid = |i: usize, size: f64| {
            let lo = i as f64 * cell;
            (lo + (lo + cell).min(size)) / 2.0
        };
        [mid(c / self.cells.ny, self.size[0]), mid(c % self.cells.ny, self.size[1])]
    }

    /// The nearest base by straight line (for an agent off the grid's free cells).
    fn nearest_base(&self, p: [f64; 2]) -> [f64; 2] {
        *self
            .bases
            .iter()
            .min_by(|a, b| distance(**a, p).total_cmp(&distance(**b, p)))
            .expect("at least one base")
    }

    /// The clear cell `p` flies from, if a path from it reaches a base: its own or a
    /// neighbour's, or beside a wall the nearest within `REACH_FOR_CLEAR` cells.
    fn cell_of(&self, p: [f64; 2]) -> Option<usize> {
        let reaches = |c: usize| self.search.cost[c] != u32::MAX;
        if let Some(c) = self.cells.free_at(p, |c| self.centre_of(c)).filter(|&c| reaches(c)) {
            return Some(c);
        }
        let ny = self.cells.ny as i64;
        let at = self.cells.index_of(p) as i64;
        let (ix, iy) = (at / ny, at % ny);
        let r = REACH_FOR_CLEAR;
        (-r..=r)
            .flat_map(|dx| (-r..=r).map(move |dy| (ix + dx, iy + dy)))
            .filter(|&(x, y)| self.cells.is_free(x, y))
            .map(|(x, y)| (x * ny + y) as usize)
            .filter(|&c| reaches(c))
            .min_by(|&a, &b| {
                let (da, db) = (distance(p, self.centre_of(a)), distance(p, self.centre_of(b)));
                da.total_cmp(&db).then(a.cmp(&b))
            })
    }

    /// The length of the flight home from `p`, metres: the path from its cell, plus the
    /// way to that cell's centre.
    fn distance_home(&self, p: [f64; 2]) -> f64 {
        match self.cell_of(p) {
            Some(c) => self.search.metres(c, self.cells.cell) + distance(p, self.centre_of(c)),
            None => distance(p, self.nearest_base(p)),
        }
    }

    /// Where an agent at `p` heads for home: `LOOKAHEAD` cells down the path, or the base
    /// itself once the path reaches its cell.
    fn aim(&self, p: [f64; 2]) -> [f64; 2] {
        let Some(mut c) = self.cell_of(p) else {
            return self.nearest_base(p);
        };
        let ny = self.cells.ny as i64;
        let cost = &self.search.cost;
        for _ in 0..LOOKAHEAD {
            if cost[c] == 0 {
                break;
            }
            let (ix, iy) = (c as i64 / ny, c as i64 % ny);
            let free = |dx: i64, dy: i64| self.cells.is_free(ix + dx, iy + dy);
            let downhill = MOVES
                .iter()
                .enumerate()
                .filter(|&(k, &(dx, dy))| free(dx, dy) && (k < 4 || (free(dx, 0) && free(0, dy))))
                .map(|(_, &(dx, dy))| ((ix + dx) * ny + iy + dy) as usize)
                .min_by_key(|&j| (cost[j], j));
            match downhill {
                Some(j) if cost[j] < cost[c] => c = j,
                _ => break,
            }
        }
        match self.base_cells.iter().position(|&b| b == c) {
            Some(base) => self.bases[base],
            None => self.centre_of(c),
        }
    }

    /// The farthest coverable cell's flight home, metres (cells no path reaches aside).
    fn farthest(&self) -> f64 {
        let cell = self.cells.cell;
        (0..self.search.cost.len())
            .filter(|&c| self.search.cost[c] != u32::MAX)
            .map(|c| self.search.metres(c, cell))
            .fold(0.0, f64::max)
    }
}

/// One episode's batteries and the return rule.
pub(crate) struct Energy {
    capacity: f64,
    reserve: f64,
    swap_time: f64,
    power: Power,
    /// The ground speed the flight home is planned at: cruise less the mean wind (gusts
    /// are the reserve's to meet), m/s.
    home_speed: f64,
    max_speed: f64,
    /// How near a base an agent lands, metres: two radii, or a fixed wing's least turn.
    land_radius: f64,
    homes: Homes,
    /// Each battery's charge, seconds at cruise.
    level: Vec<f64>,
    phase: Vec<Phase>,
    /// Who flies for the controller: what its `View` calls working.
    duty: Vec<bool>,
    /// Flying out after a swap, no new cell covered yet: for how much longer it counts as
    /// transit (0: not flying out). Each flight home's length, while it lasts.
    outbound: Vec<f64>,
    flight_home: Vec<f64>,
    stats: EnergyStats,
}

/// The power an airspeed draws, as a share of the power at cruise (`agents.max_speed`).
#[derive(Clone, Copy, Debug)]
enum Power {
    /// `hover + (1 - hover)·(v / cruise)²`.
    Multirotor { hover: f64 },
    /// `induced·(cruise / v) + (1 - induced)·(v / cruise)³`, v never below `slowest`.
    FixedWing { induced: f64, slowest: f64 },
}

impl Power {
    fn at(self, v: f64, cruise: f64) -> f64 {
        match self {
            Power::Multirotor { hover } => {
                let r = v / cruise;
                hover + (1.0 - hover) * r * r
            }
            Power::FixedWing { induced, slowest } => {
                let r = v.max(slowest) / cruise;
                induced / r + (1.0 - induced) * r * r * r
            }
        }
    }
}

impl Energy {
    /// The batteries of an episode on `grid` of `obstacles` with `n` agents, or `None` without
    /// `[energy]`; an error when a base lies in an obstacle of this map, or a full battery
    /// cannot reach the farthest coverable cell and come back with the reserve.
    pub(crate) fn new(
        cfg: &Config,
        (grid, obstacles): (&CoverageGrid, &[Obstacle]),
        n: usize,
    ) -> Result<Option<Self>> {
        let e = &cfg.energy;
        if !e.is_on() {
            return Ok(None);
        }
        let homes = Homes::new(cfg, grid, obstacles)?;
        let cruise = cfg.agents.max_speed;
        let wind = libm::hypot(cfg.wind.mean[0], cfg.wind.mean[1]);
        let home_speed = (cruise - wind).max(0.25 * cruise);
        let farthest = homes.farthest();
        let needed = 2.0 * farthest / home_speed + e.reserve;
        if e.capacity < needed {
            return Err(Error::config(
                "energy.capacity",
                format!(
                    "{} s cannot reach the farthest coverable cell ({farthest:.1} m from a base \
                     by path) and come back with the reserve: needs at least {needed:.1} s",
                    e.capacity
                ),
            ));
        }
        let power = match cfg.airframe.kind {
            AirframeKind::FixedWing => Power::FixedWing {
                induced: e.induced,
                slowest: cfg.airframe.min_speed.max(0.1 * cruise),
            },
            _ => Power::Multirotor { hover: e.hover },
        };
        Ok(Some(Energy {
            capacity: e.capacity,
            reserve: e.reserve,
            swap_time: e.swap_time,
            power,
            home_speed,
            max_speed: cruise,
            land_radius: (2.0 * cfg.agents.radius).max(cfg.airframe.least_turn_radius()),
            homes,
            level: vec![e.capacity; n],
            phase: vec![Phase::OnDuty; n],
            duty: vec![true; n],
            outbound: vec![0.0; n],
            flight_home: vec![0.0; n],
            stats: EnergyStats { sorties: n as u32, ..EnergyStats::default() },
        }))
    }

    /// Who flies for the controller now.
    pub(crate) fn duty(&self) -> &[bool] {
        &self.duty
    }

    /// Each battery's charge as a share of a full one.
    pub(crate) fn levels(&self) -> impl Iterator<Item = f64> + '_ {
        self.level.iter().map(|l| l / self.capacity)
    }

    pub(crate) fn stats(&self) -> EnergyStats {
        self.stats
    }

    /// Whether `agent` flies out after a swap, no new cell covered yet.
    pub(crate) fn is_outbound(&self, agent: usize) -> bool {
        self.outbound[agent] > 0.0
    }

    /// `agent` has just covered a cell for the first time.
    pub(crate) fn covered_new(&mut self, agent: usize) {
        self.outbound[agent] = 0.0;
    }

    /// `agent` is out for good (a failure): no more sorties.
    pub(crate) fn is_out(&mut self, agent: usize) {
        self.phase[agent] = Phase::Out;
        self.duty[agent] = false;
        self.outbound[agent] = 0.0;
    }

    /// One physics step of `dt` flown from `before` to `now` in a wind of `wind`: every
    /// airborne battery drains by the power of its airspeed. The agents whose battery ran
    /// out are returned, for the episode to fail them where they are.
    pub(crate) fn drain(
        &mut self,
        (before, now): (&[[f64; 2]], &[[f64; 2]]),
        wind: [f64; 2],
        dt: f64,
        ran_dry: &mut Vec<usize>,
    ) {
        for (i, (p, q)) in now.iter().zip(before).enumerate() {
            match self.phase[i] {
                Phase::Out => continue,
                Phase::Landed { .. } => {
                    self.stats.ground_s += dt;
                    continue;
                }
                Phase::Returning => {
                    self.stats.to_base_s += dt;
                    self.flight_home[i] += dt;
                }
                Phase::OnDuty if self.outbound[i] > 0.0 => {
                    self.stats.from_base_s += dt;
                    self.outbound[i] -= dt;
                }
                Phase::OnDuty => {}
            }
            self.stats.airborne_s += dt;
            let air = [(p[0] - q[0]) / dt - wind[0], (p[1] - q[1]) / dt - wind[1]];
            let airspeed = (air[0] * air[0] + air[1] * air[1]).sqrt();
            self.level[i] -= self.power.at(airspeed, self.max_speed) * dt;
            if self.level[i] <= 0.0 {
                self.level[i] = 0.0;
                self.stats.ran_dry += 1;
                ran_dry.push(i);
            }
        }
    }

    /// At a control instant `t`, with the agents where the controllers see them: who turns
    /// for home, who lands and who takes off, in agent order, written to `changes`.
    pub(crate) fn review(&mut self, t: f64, positions: &[[f64; 2]], changes: &mut Vec<Change>) {
        for (i, &p) in positions.iter().enumerate() {
            match self.phase[i] {
                Phase::OnDuty => {
                    let home = self.homes.distance_home(p) / self.home_speed;
                    if self.level[i] <= home + self.reserve {
                        self.phase[i] = Phase::Returning;
                        self.duty[i] = false;
                        self.outbound[i] = 0.0;
                        self.flight_home[i] = 0.0;
                        changes.push(Change::Leaves(i));
                    }
                }
                Phase::Returning => {
                    if distance(p, self.homes.nearest_base(p)) <= self.land_radius {
                        self.phase[i] = Phase::Landed { until: t + self.swap_time };
                        changes.push(Change::Lands(i));
                    }
                }
                Phase::Landed { until } if t + 1e-9 >= until => {
                    self.phase[i] = Phase::OnDuty;
                    self.duty[i] = true;
                    self.outbound[i] = self.flight_home[i];
                    self.level[i] = self.capacity;
                    self.stats.sorties += 1;
                    changes.push(Change::TakesOff(i));
                }
                Phase::Landed { .. } | Phase::Out => {}
            }
        }
    }

    /// The return rule's commands: each agent flying home heads down its path at full
    /// speed, easing in to the base (speed = distance, as the planners ease in).
    pub(crate) fn steer(&self, positions: &[[f64; 2]], commands: &mut [[f64; 2]]) {
        for (i, &p) in positions.iter().enumerate() {
            if self.phase[i] != Phase::Returning {
                continue;
            }
            let aim = self.homes.aim(p);
            let d = [aim[0] - p[0], aim[1] - p[1]];
            let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
            let speed = match self.homes.bases.contains(&aim) {
                true => self.max_speed.min(dist),
                false => self.max_speed,
            };
            commands[i] = match dist > 0.0 {
                true => [d[0] * speed / dist, d[1] * speed / dist],
                false => [0.0; 2],
            };
        }
    }
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cruise_draws_one_and_each_airframe_pays_its_own_way_off_it() {
        let rotor = Power::Multirotor { hover: 0.7 };
        assert!((rotor.at(2.0, 2.0) - 1.0).abs() < 1e-12);
        assert!((rotor.at(0.0, 2.0) - 0.7).abs() < 1e-12);
        let wing = Power::FixedWing { induced: 0.5, slowest: 1.0 };
        assert!((wing.at(2.0, 2.0) - 1.0).abs() < 1e-12);
        // Slower costs more induced power; never slower than the stall margin.
        assert!((wing.at(1.0, 2.0) - (0.5 * 2.0 + 0.5 * 0.125)).abs() < 1e-12);
        assert_eq!(wing.at(0.0, 2.0), wing.at(1.0, 2.0));
    }

    #[test]
    fn the_way_home_runs_down_the_path_round_a_wall() {
        let mut cfg = Config::default();
        cfg.area.obstacles =
            vec![crate::config::Obstacle::Box { center: [10.0, 8.0], size: [2.0, 16.0] }];
        cfg.energy.bases = vec![[2.0, 2.0]];
        let grid = CoverageGrid::with_obstacles(&cfg, &cfg.area.obstacles);
        let homes = Homes::new(&cfg, &grid, &cfg.area.obstacles).unwrap();
        // From the far side, up past the wall's top (y = 16) and down again, a body's
        // clearance off it: about 40 m on the grid's eight moves, not the straight 16.
        let far = homes.distance_home([18.0, 2.0]);
        assert!((36.0..44.0).contains(&far), "{far}");
        let aim = homes.aim([12.0, 4.0]);
        assert!(aim[1] > 4.0, "heads up toward the gap, not into the wall: {aim:?}");
        assert_eq!(homes.aim([2.3, 2.2]), [2.0, 2.0], "the base itself, once its cell is near");
    }
}
