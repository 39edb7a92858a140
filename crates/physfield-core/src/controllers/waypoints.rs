//! What every planner that flies its agents through waypoints shares (both lawnmowers,
//! frontier and the cyclic patrol): arrival within a radius, the watch on progress that
//! says an agent has stalled, easing in to a waypoint, and the room paths keep.

use crate::config::Config;

/// Extra room the planners' paths keep from obstacles beyond the agent's radius, metres.
pub(super) const PLAN_SLACK: f64 = 0.1;
/// How long an agent may gain nothing on its waypoint before it counts as stalled (and
/// flies a path around what blocks it, gives the waypoint up, or looks again), seconds.
pub(super) const STALL_SECONDS: f64 = 1.5;
/// The least gain that counts as progress, metres.
pub(super) const STALL_GAIN: f64 = 0.05;

/// The radius within which a planner's waypoint counts as reached: its own `radius`, or
/// for an airframe that cannot stop at least its tightest turn's, since a waypoint inside
/// the circle it turns on could only be circled.
pub(super) fn arrival_radius(cfg: &Config, radius: f64) -> f64 {
    radius.max(cfg.airframe.least_turn_radius())
}

/// Moves `next` past every waypoint of `points` within `radius` of `p`; the way from `p` to
/// the first one beyond, and its length by `length(dx, dy)` (`None`: none left).
pub(super) fn arrive(
    points: &[[f64; 2]],
    next: &mut usize,
    p: [f64; 2],
    radius: f64,
    length: impl Fn(f64, f64) -> f64,
) -> Option<([f64; 2], f64)> {
    while let Some(&w) = points.get(*next) {
        let d = [w[0] - p[0], w[1] - p[1]];
        let dist = length(d[0], d[1]);
        if dist >= radius {
            return Some((d, dist));
        }
        *next += 1;
    }
    None
}

/// The watch on an agent's progress toward its waypoint: the waypoint watched, the nearest
/// the agent came to it, and when.
#[derive(Clone, Copy, Debug)]
pub(super) struct StallWatch {
    waypoint: usize,
    best: f64,
    since: f64,
}

impl Default for StallWatch {
    fn default() -> Self {
        Self::NEW
    }
}

impl StallWatch {
    /// Nothing watched yet.
    pub(super) const NEW: Self = Self { waypoint: usize::MAX, best: f64::INFINITY, since: 0.0 };

    /// Waypoint `waypoint` watched from time `t`, nothing gained yet.
    pub(super) fn watching(waypoint: usize, t: f64) -> Self {
        Self { waypoint, best: f64::INFINITY, since: t }
    }

    /// Whether the agent, `dist` from waypoint `next` at time `t`, has gained nothing on it
    /// for `STALL_SECONDS`; a stall starts the watch afresh.
    pub(super) fn stalled(&mut self, next: usize, dist: f64, t: f64) -> bool {
        if self.waypoint != next || dist < self.best - STALL_GAIN {
            *self = Self { waypoint: next, best: dist, since: t };
            false
        } else if t - self.since > STALL_SECONDS {
            self.best = f64::INFINITY;
            true
        } else {
            false
        }
    }
}

/// Full speed along `d` (`dist` long, not zero), easing in over the last metre so the lag
/// does not overshoot.
pub(super) fn ease_toward(d: [f64; 2], dist: f64, max_speed: f64) -> [f64; 2] {
    let speed = max_speed.min(dist);
    [speed * d[0] / dist, speed * d[1] / dist]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::AirframeKind;

    #[test]
    fn a_vehicle_that_cannot_stop_reaches_a_waypoint_within_its_least_turn_radius() {
        let mut cfg = Config::default();
        assert_eq!(arrival_radius(&cfg, 0.2), 0.2);
        cfg.airframe.kind = AirframeKind::Unicycle;
        assert_eq!(arrival_radius(&cfg, 0.2), 0.2, "a unicycle turns on the spot");
        cfg.airframe.kind = AirframeKind::FixedWing;
        cfg.airframe.min_speed = 0.5;
        cfg.airframe.max_turn_rate = 90.0;
        let least = 0.5 / std::f64::consts::FRAC_PI_2;
        assert!((arrival_radius(&cfg, 0.2) - least).abs() < 1e-12);
        assert_eq!(arrival_radius(&cfg, 1.0), 1.0, "a wider radius of its own stays");
    }
}
