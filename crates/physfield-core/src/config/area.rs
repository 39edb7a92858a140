//! The area (`[area]`): its size, fixed, random and moving obstacles, floor plans.

use serde::{Deserialize, Serialize};

use super::Obstacle;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AreaConfig {
    /// Extent along x, metres.
    pub width: f64,
    /// Extent along y, metres.
    pub height: f64,
    /// Static obstacles inside the area, the same in every episode.
    pub obstacles: Vec<Obstacle>,
    /// Obstacles drawn anew for every episode from its seed, added to the fixed ones.
    pub random_obstacles: Option<RandomObstacles>,
    /// A floor plan drawn anew for every episode from its seed: its walls join the fixed
    /// obstacles, before any random ones (furniture).
    pub random_rooms: Option<RandomRooms>,
    /// Obstacles that move along looped waypoints (vehicles, people), the same in every
    /// episode: kinematic bodies agents collide with (docs/targets.md, "Traffic").
    pub moving_obstacles: Vec<MovingObstacle>,
}

/// A box or circle that moves along `waypoints` (the last joins the first) at `speed`,
/// starting at the first (`[[area.moving_obstacles]]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MovingObstacle {
    pub kind: ObstacleKind,
    /// A box's sides, metres.
    pub size: [f64; 2],
    /// A circle's radius, metres.
    pub radius: f64,
    /// Where its centre passes, in order, looped, metres.
    pub waypoints: Vec<[f64; 2]>,
    /// m/s along the loop.
    pub speed: f64,
}

impl Default for MovingObstacle {
    fn default() -> Self {
        Self {
            kind: ObstacleKind::Box,
            size: [1.0, 1.0],
            radius: 0.5,
            waypoints: vec![[10.0, 10.0]],
            speed: 0.5,
        }
    }
}

impl MovingObstacle {
    /// Its shape with its centre at `center`.
    pub fn at(&self, center: [f64; 2]) -> Obstacle {
        match self.kind {
            ObstacleKind::Box => Obstacle::Box { center, size: self.size },
            ObstacleKind::Circle => Obstacle::Circle { center, radius: self.radius },
        }
    }

    /// Its centre `t` seconds into the episode: `speed · t` along the looped waypoints.
    pub fn center(&self, t: f64) -> [f64; 2] {
        let w = &self.waypoints;
        let leg = |i: usize| {
            let (a, b) = (w[i], w[(i + 1) % w.len()]);
            libm::hypot(b[0] - a[0], b[1] - a[1])
        };
        let loop_length: f64 = (0..w.len()).map(leg).sum();
        if w.len() < 2 || loop_length == 0.0 || self.speed == 0.0 {
            return w[0];
        }
        let mut s = (self.speed * t) % loop_length;
        for i in 0..w.len() {
            let l = leg(i);
            if s <= l && l > 0.0 {
                let (a, b) = (w[i], w[(i + 1) % w.len()]);
                let f = s / l;
                return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
            }
            s -= l;
        }
        w[0]
    }

    /// Its shape `t` seconds into the episode.
    pub fn shape(&self, t: f64) -> Obstacle {
        self.at(self.center(t))
    }
}

/// How each episode draws its own floor plan (`[area.random_rooms]`, docs/maps.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomRooms {
    /// How many rooms, uniform in [min, max].
    pub rooms: [usize; 2],
    /// Width of a door, metres.
    pub door: f64,
    /// Thickness of a wall, metres.
    pub wall: f64,
    /// Of the walls between two rooms left without a door by the spanning tree, the
    /// fraction that get one (0: one way between any two rooms; 1: a door in every wall).
    pub loops: f64,
}

/// A room of a random floor plan is at least a door and twice this across, metres; a door
/// keeps half of it from the walls that end its stretch.
pub const DOOR_MARGIN: f64 = 1.0;

impl RandomRooms {
    /// The least side of a room of these plans, metres.
    pub fn min_side(&self) -> f64 {
        self.door + 2.0 * DOOR_MARGIN
    }

    /// The most rooms of `min_side` that fit in a `width` × `height` area.
    pub fn most_rooms(&self, width: f64, height: f64) -> usize {
        let s = self.min_side();
        ((width / s).floor() * (height / s).floor()) as usize
    }
}

impl Default for RandomRooms {
    fn default() -> Self {
        Self { rooms: [4, 8], door: 1.2, wall: 0.2, loops: 0.0 }
    }
}

/// The shape of a random obstacle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObstacleKind {
    Box,
    Circle,
}

/// How each episode draws its own map (`[area.random_obstacles]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomObstacles {
    /// How many obstacles, uniform in [min, max].
    pub count: [usize; 2],
    /// The shapes drawn from, uniformly.
    pub kinds: Vec<ObstacleKind>,
    /// A box's sides and a circle's diameter, uniform in [min, max], metres.
    pub size: [f64; 2],
    /// The least free gap between two obstacles and between an obstacle and a wall,
    /// metres.
    pub clearance: f64,
}

impl Default for RandomObstacles {
    fn default() -> Self {
        Self {
            count: [1, 4],
            kinds: vec![ObstacleKind::Box, ObstacleKind::Circle],
            size: [1.0, 6.0],
            clearance: 1.0,
        }
    }
}

/// Most random obstacles one map may have.
pub const MAX_RANDOM_OBSTACLES: usize = 100;

/// Most vertices of one polygon obstacle.
pub const MAX_POLYGON_POINTS: usize = 100_000;

impl Default for AreaConfig {
    fn default() -> Self {
        Self {
            width: 20.0,
            height: 20.0,
            obstacles: Vec::new(),
            random_obstacles: None,
            random_rooms: None,
            moving_obstacles: Vec::new(),
        }
    }
}
