//! The agents' bodies: a Rapier 2D world of one or more episodes' arenas (a tile), a
//! dynamic ball per agent inside fixed walls and obstacles. Agents track their commanded velocity like a quadrotor:
//! a first-order lag with bounded acceleration.

use std::sync::atomic::{AtomicU32, Ordering};

use rapier2d::prelude::*;

use crate::config::{Config, Obstacle, ObstacleKind};

/// What a collider is, in the low bits of its `user_data`; the arena (episode) it belongs to
/// is in the bits above, so contacts are counted per episode.
const AGENT: u128 = 0;
const WALL: u128 = 1;
const OBSTACLE: u128 = 2;
/// A moving obstacle (`area.moving_obstacles`): a kinematic body.
const MOVING: u128 = 3;
const KIND_BITS: u32 = 2;

/// Wall thickness, metres: thick enough that nothing tunnels through at agent speeds.
const WALL_THICKNESS: f64 = 1.0;

/// Largest step, in agent radii, at which CCD is left off: half of Rapier's fast-body
/// criterion (a step of half the radius).
const CCD_FREE_STEP: f64 = 0.25;

/// Most arenas one world holds: one collision-group bit each, so no collider of one arena
/// ever touches another's although every fourth one lies at the same coordinates.
pub const MAX_ARENAS: usize = 32;

/// How an arena lies in the shared world: given 0 to 3 quarter turns about the origin, so
/// consecutive arenas fill the four quadrants around it. A quarter turn is exact in
/// floating point (a swap and a negation) and Rapier's 2D arithmetic turns with it, so an
/// arena's numbers are those it has unturned (`tests/tiles.rs` checks every controller,
/// with obstacles). Shifting arenas apart instead would round differently; turned, the
/// broad phase sees a quarter of the overlaps between arenas (about 3% faster).
#[derive(Clone, Copy, Debug)]
struct Turn(u8);

impl Turn {
    fn of(arena: usize) -> Self {
        Turn((arena % 4) as u8)
    }

    /// An arena point or vector, in the world.
    fn to_world<T: std::ops::Neg<Output = T>>(self, [x, y]: [T; 2]) -> [T; 2] {
        match self.0 {
            0 => [x, y],
            1 => [-y, x],
            2 => [-x, -y],
            _ => [y, -x],
        }
    }

    /// A world point or vector, in the arena: the turns that complete a full one.
    fn to_arena<T: std::ops::Neg<Output = T>>(self, p: [T; 2]) -> [T; 2] {
        Turn((4 - self.0) % 4).to_world(p)
    }

    /// Half extents of an axis-aligned box, in the world.
    fn extents(self, [hx, hy]: [f64; 2]) -> [f64; 2] {
        if self.0 % 2 == 1 {
            [hy, hx]
        } else {
            [hx, hy]
        }
    }
}

/// Contact starts counted over an episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Contacts {
    pub agent_wall: u32,
    pub agent_obstacle: u32,
    pub agent_agent: u32,
    /// With moving obstacles (`area.moving_obstacles`).
    pub agent_moving: u32,
}

/// Counts `Started` collision events by arena and by the kinds of the two colliders.
#[derive(Default)]
struct ContactCounter {
    /// Per arena: agent–wall, agent–obstacle, agent–agent, agent–moving obstacle.
    counts: Vec<[AtomicU32; 4]>,
}

impl EventHandler for ContactCounter {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        colliders: &ColliderSet,
        event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
        if !event.started() {
            return;
        }
        let tag = |h| colliders.get(h).map(|c| c.user_data);
        let (Some(a), Some(b)) = (tag(event.collider1()), tag(event.collider2())) else {
            return;
        };
        let kind = |t: u128| t & ((1 << KIND_BITS) - 1);
        let slot = match (kind(a).min(kind(b)), kind(a).max(kind(b))) {
            (AGENT, WALL) => 0,
            (AGENT, OBSTACLE) => 1,
            (AGENT, AGENT) => 2,
            (AGENT, MOVING) => 3,
            _ => return,
        };
        let arena = (a >> KIND_BITS) as usize;
        self.counts[arena][slot].fetch_add(1, Ordering::Relaxed);
    }

    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _contact_pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

/// One episode's bodies in a shared world, and how they track their commands.
struct Arena {
    bodies: Vec<RigidBodyHandle>,
    /// The moving obstacles' kinematic bodies, in the config's order.
    moving: Vec<RigidBodyHandle>,
    turn: Turn,
    /// Fraction of the velocity error closed in one step: 1 − exp(−dt/τ).
    lag_gain: f64,
    /// Largest velocity change in one step: max_accel · dt.
    max_dv: f64,
}

/// One Rapier world holding the arenas of up to `MAX_ARENAS` episodes (a tile), stepped
/// together so they share the pipeline's fixed cost per step. Each arena is its episode's
/// area exactly, or that area given quarter turns about the origin (`Turn`), so an
/// episode's numbers are those it has alone; collision groups keep overlapping arenas apart.
pub struct World {
    world: PhysicsWorld,
    arenas: Vec<Arena>,
    counter: ContactCounter,
}

fn vec2(p: [f64; 2]) -> Vector {
    Vector::new(p[0] as Real, p[1] as Real)
}

impl World {
    /// An empty world stepping at `physics_dt` (all episodes of a tile share one config).
    pub fn new(cfg: &Config) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        let ip = &mut world.integration_parameters;
        ip.dt = cfg.episode.physics_dt as Real;
        // A handful of slow balls: one solver iteration resolves their contacts.
        ip.num_solver_iterations = 1;
        // Rapier sweeps (CCD) a body that moves more than half its radius in one step.
        // Where the top speed keeps agents under half of that, the sweep can never fire, so
        // it is switched off and not even checked each step (same results, 5% faster).
        if cfg.agents.max_speed * cfg.episode.physics_dt <= CCD_FREE_STEP * cfg.agents.radius {
            ip.max_ccd_substeps = 0;
        }
        Self { world, arenas: Vec::new(), counter: ContactCounter::default() }
    }

    /// Adds an episode's walls, its map's `obstacles` and one agent at each of `starts`;
    /// its index.
    pub fn add_arena(
        &mut self,
        cfg: &Config,
        obstacles: &[Obstacle],
        starts: &[[f64; 2]],
    ) -> usize {
        let index = self.arenas.len();
        assert!(index < MAX_ARENAS, "a world holds at most {MAX_ARENAS} arenas");
        let bit = Group::from_bits_truncate(1 << index);
        let groups = InteractionGroups::new(bit, bit, InteractionTestMode::And);
        let tag = |kind: u128| ((index as u128) << KIND_BITS) | kind;
        let turn = Turn::of(index);
        let at = |p: [f64; 2]| vec2(turn.to_world(p));
        let world = &mut self.world;

        let (w, h) = (cfg.area.width, cfg.area.height);
        let t = WALL_THICKNESS;
        let walls = world.insert_body(RigidBodyBuilder::fixed());
        // Left, right, bottom, top; each overlaps the corners so no gap is left.
        for (centre, half) in [
            ([-t / 2.0, h / 2.0], [t / 2.0, h / 2.0 + t]),
            ([w + t / 2.0, h / 2.0], [t / 2.0, h / 2.0 + t]),
            ([w / 2.0, -t / 2.0], [w / 2.0 + t, t / 2.0]),
            ([w / 2.0, h + t / 2.0], [w / 2.0 + t, t / 2.0]),
        ] {
            let half = turn.extents(half);
            let wall = ColliderBuilder::cuboid(half[0] as Real, half[1] as Real)
                .translation(at(centre))
                .friction(0.0)
                .collision_groups(groups)
                .user_data(tag(WALL));
            world.insert_collider(wall, Some(walls));
        }
        for o in obstacles {
            let collider = match o {
                Obstacle::Box { center, size } => {
                    let half = turn.extents([size[0] / 2.0, size[1] / 2.0]);
                    ColliderBuilder::cuboid(half[0] as Real, half[1] as Real)
                        .translation(at(*center))
                }
                Obstacle::Circle { center, radius } => {
                    ColliderBuilder::ball(*radius as Real).translation(at(*center))
                }
                // A closed polyline along the ring: the outline of a real area, or a hole.
                Obstacle::Polygon { points } => {
                    let n = points.len() as u32;
                    let indices = (0..n).map(|i| [i, (i + 1) % n]).collect();
                    ColliderBuilder::polyline(
                        points.iter().map(|p| at(*p)).collect(),
                        Some(indices),
                    )
                }
            };
            let collider = collider.friction(0.0).collision_groups(groups).user_data(tag(OBSTACLE));
            world.insert_collider(collider, Some(walls));
        }

        let moving = cfg
            .area
            .moving_obstacles
            .iter()
            .map(|m| {
                let body =
                    RigidBodyBuilder::kinematic_position_based().translation(at(m.center(0.0)));
                let shape = match m.kind {
                    ObstacleKind::Box => {
                        let half = turn.extents([m.size[0] / 2.0, m.size[1] / 2.0]);
                        ColliderBuilder::cuboid(half[0] as Real, half[1] as Real)
                    }
                    ObstacleKind::Circle => ColliderBuilder::ball(m.radius as Real),
                };
                let collider = shape.friction(0.0).collision_groups(groups).user_data(tag(MOVING));
                world.insert(body, collider).0
            })
            .collect();
        let a = &cfg.agents;
        let area = std::f64::consts::PI * a.radius * a.radius;
        let bodies = starts
            .iter()
            .map(|&p| {
                let body = RigidBodyBuilder::dynamic()
                    .translation(at(p))
                    .lock_rotations()
                    .can_sleep(false);
                let ball = ColliderBuilder::ball(a.radius as Real)
                    .density((a.mass / area) as Real)
                    .friction(0.0)
                    .restitution(0.0)
                    .collision_groups(groups)
                    .user_data(tag(AGENT))
                    .active_events(ActiveEvents::COLLISION_EVENTS);
                world.insert(body, ball).0
            })
            .collect();
        let dt = cfg.episode.physics_dt;
        self.arenas.push(Arena {
            bodies,
            moving,
            turn,
            lag_gain: 1.0 - libm::exp(-dt / a.velocity_tau),
            max_dv: a.max_accel * dt,
        });
        self.counter.counts.push(Default::default());
        index
    }

    /// Agent centres of one arena, written into `out`.
    pub fn positions(&self, arena: usize, out: &mut [[f64; 2]]) {
        let Arena { bodies, turn, .. } = &self.arenas[arena];
        for (o, &h) in out.iter_mut().zip(bodies) {
            let t = self.world.bodies[h].translation();
            *o = turn.to_arena([t.x as f64, t.y as f64]);
        }
    }

    /// Agent velocities of one arena, written into `out`.
    pub fn velocities(&self, arena: usize, out: &mut [[f64; 2]]) {
        let Arena { bodies, turn, .. } = &self.arenas[arena];
        for (o, &h) in out.iter_mut().zip(bodies) {
            let v = self.world.bodies[h].linvel();
            // `+ 0.0` reads −0 as 0: turning a zero component negates it, and an observation
            // must have the same bits in every arena.
            *o = turn.to_arena([v.x as f64, v.y as f64]).map(|c| c + 0.0);
        }
    }

    /// Moves each agent's velocity toward its command (lagged, acceleration-bounded); the
    /// next `step` integrates it.
    pub fn track(&mut self, arena: usize, commands: &[[f64; 2]]) {
        let Arena { bodies, turn, lag_gain, max_dv, .. } = &self.arenas[arena];
        for (&h, cmd) in bodies.iter().zip(commands) {
            let body = &mut self.world.bodies[h];
            let v = body.linvel();
            // The f32 sum below is taken in the arena's frame, as an unturned arena takes it.
            let [vx, vy] = turn.to_arena([v.x, v.y]);
            let mut dvx = (cmd[0] - vx as f64) * lag_gain;
            let mut dvy = (cmd[1] - vy as f64) * lag_gain;
            let dv = (dvx * dvx + dvy * dvy).sqrt();
            if dv > *max_dv {
                dvx *= max_dv / dv;
                dvy *= max_dv / dv;
            }
            let [x, y] = turn.to_world([vx + dvx as Real, vy + dvy as Real]);
            body.set_linvel(Vector::new(x, y), true);
        }
    }

    /// `track` for air-relative commands in a wind that blows `before` over the last step
    /// and `now` over the next: each body's air velocity (its velocity less the wind)
    /// tracks its command as in still air, and the wind carries it.
    pub fn track_in_wind(
        &mut self,
        arena: usize,
        commands: &[[f64; 2]],
        before: [f64; 2],
        now: [f64; 2],
    ) {
        let Arena { bodies, turn, lag_gain, max_dv, .. } = &self.arenas[arena];
        for (&h, cmd) in bodies.iter().zip(commands) {
            let body = &mut self.world.bodies[h];
            let v = body.linvel();
            let [vx, vy] = turn.to_arena([v.x, v.y]);
            let air = [vx as f64 - before[0], vy as f64 - before[1]];
            let mut dv = [(cmd[0] - air[0]) * lag_gain, (cmd[1] - air[1]) * lag_gain];
            let size = (dv[0] * dv[0] + dv[1] * dv[1]).sqrt();
            if size > *max_dv {
                dv = [dv[0] * max_dv / size, dv[1] * max_dv / size];
            }
            let ground = [air[0] + dv[0] + now[0], air[1] + dv[1] + now[1]];
            let [x, y] = turn.to_world([ground[0] as Real, ground[1] as Real]);
            body.set_linvel(Vector::new(x, y), true);
        }
    }

    /// Sets each body's velocity for the next step to `velocities` (an airframe's motion,
    /// which already bounds its own turns and acceleration).
    pub fn set_velocities(&mut self, arena: usize, velocities: &[[f64; 2]]) {
        let Arena { bodies, turn, .. } = &self.arenas[arena];
        for (&h, v) in bodies.iter().zip(velocities) {
            let [x, y] = turn.to_world([v[0] as Real, v[1] as Real]);
            self.world.bodies[h].set_linvel(Vector::new(x, y), true);
        }
    }

    /// Where one arena's moving obstacles are at the end of the next step: their centres,
    /// in the config's order.
    pub fn move_obstacles(&mut self, arena: usize, centres: &[[f64; 2]]) {
        let Arena { moving, turn, .. } = &self.arenas[arena];
        for (&h, c) in moving.iter().zip(centres) {
            self.world.bodies[h].set_next_kinematic_translation(vec2(turn.to_world(*c)));
        }
    }

    /// Advances every arena one physics step; Rapier resolves the contacts.
    pub fn step(&mut self) {
        self.world.step_with_events(&(), &self.counter);
    }

    /// Agent `i` of `arena` fails: its body leaves the simulation (no motion, no contacts).
    pub fn fail(&mut self, arena: usize, i: usize) {
        let body = &mut self.world.bodies[self.arenas[arena].bodies[i]];
        body.set_linvel(Vector::ZERO, false);
        body.set_enabled(false);
    }

    /// Agent `i` of `arena`, out of the simulation since `fail` (landed at a base), flies
    /// again from where it is, at rest.
    pub fn take_off(&mut self, arena: usize, i: usize) {
        let body = &mut self.world.bodies[self.arenas[arena].bodies[i]];
        body.set_enabled(true);
        body.set_linvel(Vector::ZERO, true);
    }

    pub fn contacts(&self, arena: usize) -> Contacts {
        let [wall, obstacle, agent, moving] = &self.counter.counts[arena];
        Contacts {
            agent_wall: wall.load(Ordering::Relaxed),
            agent_obstacle: obstacle.load(Ordering::Relaxed),
            agent_agent: agent.load(Ordering::Relaxed),
            agent_moving: moving.load(Ordering::Relaxed),
        }
    }
}

/// A world of one arena: one team, stepped on its own.
pub struct Swarm {
    world: World,
    agents: usize,
}

impl Swarm {
    /// Builds the world with one agent at each of `starts`.
    pub fn new(cfg: &Config, starts: &[[f64; 2]]) -> Self {
        Self::with_obstacles(cfg, &cfg.area.obstacles, starts)
    }

    /// The world of a map holding `obstacles` (an episode's), one agent at each of `starts`.
    pub fn with_obstacles(cfg: &Config, obstacles: &[Obstacle], starts: &[[f64; 2]]) -> Self {
        let mut world = World::new(cfg);
        world.add_arena(cfg, obstacles, starts);
        Self { world, agents: starts.len() }
    }

    pub fn len(&self) -> usize {
        self.agents
    }

    pub fn is_empty(&self) -> bool {
        self.agents == 0
    }

    pub fn positions(&self, out: &mut [[f64; 2]]) {
        self.world.positions(0, out);
    }

    pub fn velocities(&self, out: &mut [[f64; 2]]) {
        self.world.velocities(0, out);
    }

    /// Tracks the commands, then advances the world one physics step.
    pub fn step(&mut self, commands: &[[f64; 2]]) {
        self.world.track(0, commands);
        self.world.step();
    }

    pub fn fail(&mut self, i: usize) {
        self.world.fail(0, i);
    }

    pub fn contacts(&self) -> Contacts {
        self.world.contacts(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(swarm: &mut Swarm, cmd: [f64; 2], steps: usize) {
        let commands = vec![cmd; swarm.len()];
        for _ in 0..steps {
            swarm.step(&commands);
        }
    }

    #[test]
    fn velocity_follows_command_with_bounded_acceleration() {
        let cfg = Config::default();
        let mut s = Swarm::new(&cfg, &[[10.0, 10.0]]);
        let mut v = [[0.0; 2]];
        s.step(&[[1.0, 0.0]]);
        s.velocities(&mut v);
        // One step may change the speed by at most max_accel·dt = 0.05 m/s.
        assert!(v[0][0] > 0.0 && v[0][0] <= 3.0 / 60.0 + 1e-6, "{v:?}");
        run(&mut s, [1.0, 0.0], 180);
        s.velocities(&mut v);
        assert!((v[0][0] - 1.0).abs() < 0.01, "{v:?}");
    }

    #[test]
    fn walls_stop_agents_and_count_contacts() {
        let cfg = Config::default();
        let mut s = Swarm::new(&cfg, &[[18.0, 10.0]]);
        run(&mut s, [1.0, 0.0], 600);
        let mut p = [[0.0; 2]];
        s.positions(&mut p);
        assert!(p[0][0] <= 20.0 - 0.25 + 0.01, "{p:?}");
        assert!(p[0][0] > 19.5, "{p:?}");
        assert_eq!(s.contacts().agent_wall, 1);
    }

    #[test]
    fn agents_bump_into_each_other_and_obstacles() {
        let mut cfg = Config::default();
        cfg.agents.count = 2;
        cfg.area.obstacles.push(Obstacle::Circle { center: [10.0, 15.0], radius: 1.0 });
        let mut s = Swarm::new(&cfg, &[[5.0, 10.0], [7.0, 10.0]]);
        for _ in 0..240 {
            s.step(&[[1.0, 0.0], [-1.0, 0.0]]);
        }
        assert!(s.contacts().agent_agent >= 1);
        let mut s = Swarm::new(&cfg, &[[10.0, 12.0], [3.0, 3.0]]);
        run(&mut s, [0.0, 1.0], 300);
        let mut p = [[0.0; 2]; 2];
        s.positions(&mut p);
        assert_eq!(s.contacts().agent_obstacle, 1);
        assert!(cfg.area.obstacles[0].distance(p[0]) > 0.24, "{p:?}");
    }

    #[test]
    fn fast_agents_do_not_tunnel_through_thin_obstacles() {
        // 300 m/s at 60 Hz is 5 m a step: without Rapier's CCD the ball jumps the 0.2 m box.
        let mut cfg = Config::default();
        cfg.agents.count = 1;
        cfg.agents.max_speed = 300.0;
        cfg.agents.max_accel = 1.0e5;
        cfg.agents.velocity_tau = 1.0e-3;
        cfg.area.obstacles.push(Obstacle::Box { center: [10.0, 10.0], size: [0.2, 19.0] });
        let mut s = Swarm::new(&cfg, &[[5.0, 10.0]]);
        run(&mut s, [300.0, 0.0], 30);
        let mut p = [[0.0; 2]];
        s.positions(&mut p);
        assert!(p[0][0] < 10.0, "{p:?}");
        assert_eq!(s.contacts().agent_obstacle, 1);
    }

    #[test]
    fn quarter_turns_are_exact_and_undo_each_other() {
        let p = [0.1f64, 19.7];
        for k in 0..4 {
            let turn = Turn::of(k);
            let back = turn.to_arena(turn.to_world(p));
            assert_eq!(back.map(f64::to_bits), p.map(f64::to_bits), "turn {k}");
        }
        // Each arena of the four lies in its own quadrant.
        let quadrants: Vec<_> = (0..4).map(|k| Turn::of(k).to_world(p).map(|c| c > 0.0)).collect();
        assert_eq!(quadrants, [[true, true], [false, true], [false, false], [true, false]]);
    }
}
