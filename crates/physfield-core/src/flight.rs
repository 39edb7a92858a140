//! How commands become motion (docs/uavs.md): the airframe every command passes through
//! (its turn rate and speed limits, a fixed wing's loiter) and the wind that carries the
//! vehicles. Both are off by default, and then an episode tracks its commands as it always
//! has (`World::track`).

use rand_chacha::ChaCha8Rng;

use crate::agents::World;
use crate::config::{AirframeKind, Config};
use crate::streams::{stream, GaussMarkov, STREAM_WIND};

/// A command slower than this is a command to stop, m/s.
const STOP: f64 = 1e-9;

/// One episode's flight model: what stands between its commands and its bodies.
pub(crate) struct Flight {
    airframe: Option<Airframe>,
    wind: Option<Wind>,
    /// The velocities the airframe flies this step (air-relative), reused.
    flown: Vec<[f64; 2]>,
    /// The top airspeed, m/s (`agents.max_speed`).
    max_speed: f64,
}

impl Flight {
    /// The flight model of episode `seed` with the agents at `starts`, or `None` when the
    /// config has neither an airframe with a heading nor any wind.
    pub(crate) fn new(cfg: &Config, seed: u64, starts: &[[f64; 2]]) -> Option<Self> {
        let airframe = cfg.airframe.has_heading().then(|| Airframe::new(cfg, starts));
        let wind = cfg.wind.blows().then(|| Wind::new(cfg, seed));
        (airframe.is_some() || wind.is_some()).then(|| Flight {
            airframe,
            wind,
            flown: vec![[0.0; 2]; starts.len()],
            max_speed: cfg.agents.max_speed,
        })
    }

    /// The wind over the step just flown, m/s (none without `[wind]`).
    pub(crate) fn wind(&self) -> [f64; 2] {
        self.wind.as_ref().map_or([0.0; 2], Wind::now)
    }

    /// Agent `agent` takes off again after a swap: a fixed wing at its slowest, a unicycle
    /// at rest, each along the heading it landed on.
    pub(crate) fn take_off(&mut self, agent: usize) {
        if let Some(airframe) = self.airframe.as_mut() {
            airframe.state[agent].speed = airframe.min_speed;
        }
    }

    /// Moves the bodies of `arena` for the next physics step from the controller's
    /// `commands`: through the airframe, in the wind.
    pub(crate) fn fly(
        &mut self,
        world: &mut World,
        arena: usize,
        commands: &[[f64; 2]],
        working: &[bool],
    ) {
        let (before, now) = match self.wind.as_mut() {
            Some(w) => w.advance(),
            None => ([0.0; 2], [0.0; 2]),
        };
        let taken_off = self.wind.as_ref().map_or([0.0; 2], Wind::compensated);
        for ((f, c), &ok) in self.flown.iter_mut().zip(commands).zip(working) {
            let air = [c[0] - taken_off[0], c[1] - taken_off[1]];
            // Taking the wind off may ask for more than the top airspeed.
            let over = libm::hypot(air[0], air[1]) / self.max_speed;
            *f = match (ok, over > 1.0) {
                (false, _) => [0.0; 2],
                (true, true) => [air[0] / over, air[1] / over],
                (true, false) => air,
            };
        }
        match self.airframe.as_mut() {
            None => world.track_in_wind(arena, &self.flown, before, now),
            Some(airframe) => {
                airframe.fly(&mut self.flown, working);
                for (v, &ok) in self.flown.iter_mut().zip(working) {
                    if ok {
                        *v = [v[0] + now[0], v[1] + now[1]];
                    }
                }
                world.set_velocities(arena, &self.flown);
            }
        }
    }
}

/// A vehicle that flies along its heading (`airframe.kind = "unicycle" | "fixed_wing"`),
/// turning at most `max_turn` a step and changing speed at most `max_dv` a step, between
/// `min_speed` and `max_speed`. Headings are unit vectors turned by one fixed rotation, so
/// a step takes no trigonometry.
struct Airframe {
    kind: AirframeKind,
    /// The cosine and sine of the largest turn in one step.
    max_turn: [f64; 2],
    max_dv: f64,
    min_speed: f64,
    max_speed: f64,
    state: Vec<Heading>,
}

#[derive(Clone, Copy, Debug)]
struct Heading {
    /// The unit vector the vehicle flies along.
    heading: [f64; 2],
    /// Airspeed along it, m/s.
    speed: f64,
}

impl Airframe {
    /// Each vehicle starts facing the area's centre (east from the centre itself): a fixed
    /// wing already flying at its slowest, a unicycle at rest.
    fn new(cfg: &Config, starts: &[[f64; 2]]) -> Self {
        let a = &cfg.airframe;
        let turn = a.max_turn_rate.to_radians() * cfg.episode.physics_dt;
        let centre = [cfg.area.width / 2.0, cfg.area.height / 2.0];
        let speed = if a.kind == AirframeKind::FixedWing { a.min_speed } else { 0.0 };
        let state = starts
            .iter()
            .map(|p| Heading { heading: unit([centre[0] - p[0], centre[1] - p[1]]), speed })
            .collect();
        Airframe {
            kind: a.kind,
            max_turn: [libm::cos(turn), libm::sin(turn)],
            max_dv: cfg.agents.max_accel * cfg.episode.physics_dt,
            min_speed: a.min_speed,
            max_speed: cfg.agents.max_speed,
            state,
        }
    }

    /// Replaces each working agent's commanded air velocity with the one it flies this
    /// step.
    fn fly(&mut self, velocities: &mut [[f64; 2]], working: &[bool]) {
        let [cos_max, sin_max] = self.max_turn;
        for ((v, s), &ok) in velocities.iter_mut().zip(&mut self.state).zip(working) {
            if !ok {
                continue;
            }
            let asked = libm::hypot(v[0], v[1]);
            let h = s.heading;
            let wanted = if asked > STOP {
                let d = [v[0] / asked, v[1] / asked];
                let (cos_error, cross) = (h[0] * d[0] + h[1] * d[1], h[0] * d[1] - h[1] * d[0]);
                s.heading = if cos_error >= cos_max {
                    d
                } else {
                    // Short of it by the largest turn, the shorter way round (left at 180°).
                    let sin = if cross >= 0.0 { sin_max } else { -sin_max };
                    unit([h[0] * cos_max - h[1] * sin, h[0] * sin + h[1] * cos_max])
                };
                match self.kind {
                    // A ground robot slows for a turn, down to turning on the spot.
                    AirframeKind::Unicycle => asked * cos_error.max(0.0),
                    _ => asked,
                }
            } else {
                if self.min_speed > 0.0 {
                    // Told to stop, a vehicle that cannot hover circles at its tightest.
                    s.heading =
                        unit([h[0] * cos_max - h[1] * sin_max, h[0] * sin_max + h[1] * cos_max]);
                }
                0.0
            };
            let target = wanted.clamp(self.min_speed, self.max_speed);
            s.speed += (target - s.speed).clamp(-self.max_dv, self.max_dv);
            *v = [s.speed * s.heading[0], s.speed * s.heading[1]];
        }
    }
}

/// `v` over its length (east for the zero vector).
fn unit(v: [f64; 2]) -> [f64; 2] {
    let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if n > 0.0 {
        [v[0] / n, v[1] / n]
    } else {
        [1.0, 0.0]
    }
}

/// The wind over one episode's area: the config's mean plus gusts on each axis, a
/// Gauss–Markov process stepped every physics step from the episode's wind stream.
struct Wind {
    mean: [f64; 2],
    gust: [f64; 2],
    process: GaussMarkov,
    rng: ChaCha8Rng,
    /// No gusts (`sigma = 0`): nothing to draw.
    steady: bool,
    compensate: bool,
}

impl Wind {
    fn new(cfg: &Config, seed: u64) -> Self {
        let w = &cfg.wind;
        let process = GaussMarkov::new(w.sigma, w.tau, cfg.episode.physics_dt);
        let mut rng = stream(seed, STREAM_WIND);
        let gust = process.start(&mut rng);
        Wind { mean: w.mean, gust, process, rng, steady: w.sigma == 0.0, compensate: w.compensate }
    }

    fn now(&self) -> [f64; 2] {
        [self.mean[0] + self.gust[0], self.mean[1] + self.gust[1]]
    }

    /// The wind over the last step and over the next.
    fn advance(&mut self) -> ([f64; 2], [f64; 2]) {
        let before = self.now();
        if self.steady {
            return (before, before);
        }
        self.gust = self.process.next(self.gust, &mut self.rng);
        (before, self.now())
    }

    /// What each autopilot takes off its command: the mean wind, when it compensates.
    fn compensated(&self) -> [f64; 2] {
        if self.compensate {
            self.mean
        } else {
            [0.0; 2]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    /// The angle between two unit vectors, radians.
    fn angle(a: [f64; 2], b: [f64; 2]) -> f64 {
        libm::atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1]).abs()
    }

    #[test]
    fn every_step_turns_and_speeds_up_within_the_airframes_limits() {
        for (kind, min_speed) in [(AirframeKind::Unicycle, 0.0), (AirframeKind::FixedWing, 0.4)] {
            let mut cfg = Config::default();
            cfg.airframe.kind = kind;
            cfg.airframe.min_speed = min_speed;
            cfg.airframe.max_turn_rate = 30.0;
            let most = 30f64.to_radians() * cfg.episode.physics_dt;
            let starts = [[3.0, 4.0], [10.0, 10.0], [18.0, 2.0]];
            let mut airframe = Airframe::new(&cfg, &starts);
            let max_dv = airframe.max_dv;
            let mut rng = stream(7, 0);
            let mut v = [[0.0; 2]; 3];
            let mut turned = 0.0f64;
            for step in 0..2000 {
                let before: Vec<Heading> = airframe.state.clone();
                // Commands that jump about, some to stop, some too fast.
                for c in &mut v {
                    let (a, s) = (rng.random::<f64>() * 7.0, rng.random::<f64>() * 2.0 - 0.3);
                    *c = [s.max(0.0) * libm::cos(a), s.max(0.0) * libm::sin(a)];
                }
                let working = [true, true, step % 3 != 0];
                airframe.fly(&mut v, &working);
                for (k, (b, a)) in before.iter().zip(&airframe.state).enumerate() {
                    let turn = angle(b.heading, a.heading);
                    turned = turned.max(turn);
                    assert!(turn <= most + 1e-9, "{turn} > {most}");
                    assert!((libm::hypot(a.heading[0], a.heading[1]) - 1.0).abs() < 1e-12);
                    assert!((a.speed - b.speed).abs() <= max_dv + 1e-12);
                    assert!(a.speed <= cfg.agents.max_speed && a.speed >= min_speed);
                    if working[k] {
                        assert_eq!(v[k], [a.speed * a.heading[0], a.speed * a.heading[1]]);
                    }
                }
            }
            assert!(turned > 0.99 * most, "{turned}: the commands ask for sharp turns");
        }
    }
}
