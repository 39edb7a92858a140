//! `Config::validate`: every value against its allowed range (the schema's table), then
//! the rules between keys; one error that names the offending key and the range.

use super::*;

/// `lo <= value <= hi` and finite, else an error naming `field` and the range.
fn in_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be in [{lo}, {hi}], got {value}")))
    }
}

/// `lo < value <= hi` and finite.
fn positive_up_to(field: &str, value: f64, hi: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 && value <= hi {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be in (0, {hi}], got {value}")))
    }
}

impl Config {
    /// Checks every value against its allowed range: the table of ranges (`RANGES`), then
    /// the rules between keys (`RULES`).
    pub fn validate(&self) -> Result<()> {
        for range in RANGES {
            range.check(self)?;
        }
        let a = &self.area;
        for (i, o) in a.obstacles.iter().enumerate() {
            self.validate_obstacle(i, o)?;
        }
        if let Some(r) = &a.random_obstacles {
            self.validate_random_obstacles(r)?;
        }
        if let Some(r) = &a.random_rooms {
            self.validate_random_rooms(r)?;
        }
        for (i, m) in a.moving_obstacles.iter().enumerate() {
            self.validate_moving(i, m)?;
        }

        let f = &self.field;
        let generators =
            (a.width / f.generator_spacing).ceil() * (a.height / f.generator_spacing).ceil();
        if generators > MAX_GRID_CELLS {
            return Err(Error::config(
                "field.generator_spacing",
                format!("gives {generators} generators, at most {MAX_GRID_CELLS} allowed"),
            ));
        }
        if f.endgame > 0.0 && f.combine != FieldCombine::Sharpened {
            return Err(Error::config(
                "field.endgame",
                "the end game is part of the sharpened sum: set field.combine = \"sharpened\"",
            ));
        }
        if f.solver == FieldSolver::Split {
            let side = a.width.min(a.height);
            if !(f.split_radius.is_finite()
                && f.split_radius >= f.generator_spacing
                && f.split_radius <= side)
            {
                return Err(Error::config(
                    "field.split_radius",
                    format!(
                        "must be in [{}, {side}] (one generator spacing to the area's shorter \
                         side), got {}",
                        f.generator_spacing, f.split_radius
                    ),
                ));
            }
            if f.distance == FieldDistance::Path {
                return Err(Error::config(
                    "field.distance",
                    "\"path\" needs field.solver = \"direct\" (the split solver's far field is \
                     straight-line)",
                ));
            }
            if f.combine == FieldCombine::Sharpened {
                return Err(Error::config(
                    "field.combine",
                    "\"sharpened\" needs field.solver = \"direct\" (it weighs each generator's \
                     pull, which the far field sums away)",
                ));
            }
            if ![4, 6, 8].contains(&f.split_order) {
                return Err(Error::config(
                    "field.split_order",
                    format!("must be 4, 6 or 8, got {}", f.split_order),
                ));
            }
        }

        let g = &self.agents;
        if 2.0 * g.radius >= a.width.min(a.height) {
            return Err(Error::config(
                "agents.radius",
                format!("an agent of diameter {} does not fit in the area", 2.0 * g.radius),
            ));
        }
        if let Some(starts) = &g.start_positions {
            self.validate_starts(starts)?;
        }

        let p = &self.policy;
        if p.hidden.len() > 8 {
            return Err(Error::config(
                "policy.hidden",
                format!("at most 8 layers, got {}", p.hidden.len()),
            ));
        }
        for (i, &h) in p.hidden.iter().enumerate() {
            if !(1..=1024).contains(&h) {
                return Err(Error::config(
                    format!("policy.hidden[{i}]"),
                    format!("must be in [1, 1024], got {h}"),
                ));
            }
        }
        if p.inputs.is_empty() || p.inputs.len() > 16 {
            return Err(Error::config(
                "policy.inputs",
                format!("must name 1 to 16 inputs, got {}", p.inputs.len()),
            ));
        }
        let [lo, hi] = p.weight_range;
        if !(lo.is_finite()
            && hi.is_finite()
            && -WEIGHT_LIMIT <= lo
            && lo < hi
            && hi <= WEIGHT_LIMIT)
        {
            return Err(Error::config(
                "policy.weight_range",
                format!("must be [lo, hi] with -100 <= lo < hi <= 100, got [{lo}, {hi}]"),
            ));
        }
        if g.failures > g.count {
            return Err(Error::config(
                "agents.failures",
                format!("must be in [0, agents.count = {}], got {}", g.count, g.failures),
            ));
        }

        let c = &self.coverage;
        let cells = (a.width / c.cell).ceil() * (a.height / c.cell).ceil();
        if cells > MAX_GRID_CELLS {
            return Err(Error::config(
                "coverage.cell",
                format!("gives {cells} cells, at most {MAX_GRID_CELLS} allowed"),
            ));
        }

        let e = &self.episode;
        if e.duration / e.physics_dt > MAX_PHYSICS_STEPS {
            return Err(Error::config(
                "episode.duration",
                format!(
                    "needs more than {MAX_PHYSICS_STEPS} physics steps; raise episode.physics_dt"
                ),
            ));
        }
        self.validate_comms()?;
        self.validate_airframe()?;
        self.validate_energy()?;
        self.validate_targets()
    }

    /// The slowest flight lies in [0, agents.max_speed], and a fixed wing cannot hover.
    fn validate_airframe(&self) -> Result<()> {
        let a = &self.airframe;
        let top = self.agents.max_speed;
        if !(a.min_speed.is_finite() && (0.0..=top).contains(&a.min_speed)) {
            return Err(Error::config(
                "airframe.min_speed",
                format!("must be in [0, agents.max_speed = {top}], got {}", a.min_speed),
            ));
        }
        if a.kind == AirframeKind::FixedWing && a.min_speed <= 0.0 {
            return Err(Error::config(
                "airframe.min_speed",
                "a fixed wing cannot hover: must be positive (up to agents.max_speed)",
            ));
        }
        Ok(())
    }

    /// With batteries: at least one base, each inside the area and off the fixed
    /// obstacles, and global comms (what a teammate's absence means to local beliefs is
    /// not built). The capacity is checked against each map (`energy.rs`).
    fn validate_energy(&self) -> Result<()> {
        let e = &self.energy;
        if !e.is_on() {
            return Ok(());
        }
        if e.bases.is_empty() {
            return Err(Error::config(
                "energy.bases",
                "name at least one base [x, y] when energy.capacity > 0",
            ));
        }
        for (i, &p) in e.bases.iter().enumerate() {
            self.validate_body_at(&format!("energy.bases[{i}]"), p, "lies in")?;
        }
        if self.comms.mode == CommsMode::Local {
            return Err(Error::config(
                "energy.capacity",
                "batteries need comms.mode = \"global\" (sorties with local comms are not built)",
            ));
        }
        Ok(())
    }

    /// A moving obstacle: a positive size, a speed, and a loop that keeps it inside the
    /// area (it is convex, so inside at every waypoint is inside all along); clear of every
    /// fixed start position at t = 0.
    fn validate_moving(&self, i: usize, m: &MovingObstacle) -> Result<()> {
        let field = format!("area.moving_obstacles[{i}]");
        let (w, h) = (self.area.width, self.area.height);
        match m.kind {
            ObstacleKind::Box => {
                positive_up_to(&format!("{field}.size[0]"), m.size[0], w)?;
                positive_up_to(&format!("{field}.size[1]"), m.size[1], h)?;
            }
            ObstacleKind::Circle => positive_up_to(&format!("{field}.radius"), m.radius, w.max(h))?,
        }
        in_range(&format!("{field}.speed"), m.speed, 0.0, 1.0e3)?;
        if m.waypoints.is_empty() || m.waypoints.len() > 1000 {
            return Err(Error::config(
                format!("{field}.waypoints"),
                format!("must list 1 to 1000 points, got {}", m.waypoints.len()),
            ));
        }
        for (j, p) in m.waypoints.iter().enumerate() {
            let [x0, y0, x1, y1] = m.at(*p).bounds();
            if !(p[0].is_finite()
                && p[1].is_finite()
                && x0 >= 0.0
                && y0 >= 0.0
                && x1 <= w
                && y1 <= h)
            {
                return Err(Error::config(
                    format!("{field}.waypoints[{j}]"),
                    format!(
                        "the obstacle leaves the area there: centred at ({}, {}) it spans \
                         [{x0}, {x1}] × [{y0}, {y1}], the area [0, {w}] × [0, {h}]",
                        p[0], p[1]
                    ),
                ));
            }
        }
        let start = m.shape(0.0);
        for (j, p) in self.agents.start_positions.iter().flatten().enumerate() {
            if start.distance(*p) < self.agents.radius {
                return Err(Error::config(
                    format!("{field}.waypoints[0]"),
                    format!("the obstacle starts on agent {j} at ({}, {})", p[0], p[1]),
                ));
            }
        }
        Ok(())
    }

    fn validate_targets(&self) -> Result<()> {
        let t = &self.targets;
        if t.prior == TargetPrior::Gaussian {
            in_range("targets.center[0]", t.center[0], 0.0, self.area.width)?;
            in_range("targets.center[1]", t.center[1], 0.0, self.area.height)?;
        }
        let kind = self.controller.kind;
        if kind.info().needs_targets && t.count == 0 {
            return Err(Error::config(
                "controller.kind",
                format!("\"{}\" searches for targets: set targets.count > 0", kind.info().kind),
            ));
        }
        if kind.info().known_map && self.senses_obstacles() {
            return Err(Error::config(
                "controller.kind",
                format!(
                    "\"{}\" plans on a map known in advance: set sensing.obstacles = \"known\"",
                    kind.info().kind
                ),
            ));
        }
        if self.episode.stop == EpisodeStop::AllFound && t.count == 0 {
            return Err(Error::config(
                "episode.stop",
                "\"all_found\" needs targets to find (targets.count > 0)",
            ));
        }
        Ok(())
    }

    fn validate_comms(&self) -> Result<()> {
        let c = &self.comms;
        if c.mode == CommsMode::Local {
            let dt = self.episode.control_interval;
            in_range("comms.interval", c.interval, dt, 1.0e3)?;
            in_range("comms.failure_timeout", c.failure_timeout, c.interval, 1.0e6)?;
            if self.field.solver == FieldSolver::Split {
                return Err(Error::config(
                    "comms.mode",
                    "\"local\" needs field.solver = \"direct\" (each agent has its own field)",
                ));
            }
        }
        Ok(())
    }

    fn validate_obstacle(&self, i: usize, o: &Obstacle) -> Result<()> {
        let field = format!("area.obstacles[{i}]");
        let (w, h) = (self.area.width, self.area.height);
        let center = match o {
            Obstacle::Box { center, size } => {
                positive_up_to(&format!("{field}.size[0]"), size[0], w)?;
                positive_up_to(&format!("{field}.size[1]"), size[1], h)?;
                center
            }
            Obstacle::Circle { center, radius } => {
                positive_up_to(&format!("{field}.radius"), *radius, w.max(h))?;
                center
            }
            Obstacle::Polygon { points } => return self.validate_polygon(&field, points),
        };
        in_range(&format!("{field}.center[0]"), center[0], 0.0, w)?;
        in_range(&format!("{field}.center[1]"), center[1], 0.0, h)
    }

    /// A polygon: at least 3 vertices, each inside the area, and a non-zero area. (Whether
    /// its ring crosses itself is checked where polygons are made, in Python with shapely.)
    fn validate_polygon(&self, field: &str, points: &[[f64; 2]]) -> Result<()> {
        if points.len() < 3 || points.len() > MAX_POLYGON_POINTS {
            return Err(Error::config(
                format!("{field}.points"),
                format!("must have 3 to {MAX_POLYGON_POINTS} vertices, got {}", points.len()),
            ));
        }
        let (w, h) = (self.area.width, self.area.height);
        for (j, p) in points.iter().enumerate() {
            in_range(&format!("{field}.points[{j}][0]"), p[0], 0.0, w)?;
            in_range(&format!("{field}.points[{j}][1]"), p[1], 0.0, h)?;
        }
        if ring_area(points).abs() < 1e-9 {
            return Err(Error::config(format!("{field}.points"), "enclose no area"));
        }
        Ok(())
    }

    fn validate_random_rooms(&self, r: &RandomRooms) -> Result<()> {
        let field = "area.random_rooms";
        let (w, h) = (self.area.width, self.area.height);
        in_range(&format!("{field}.wall"), r.wall, 0.01, 1.0)?;
        let least = 2.0 * self.agents.radius;
        let widest = w.min(h) - 2.0 * DOOR_MARGIN;
        if !(r.door.is_finite() && r.door >= least && r.door <= widest) {
            return Err(Error::config(
                format!("{field}.door"),
                format!(
                    "must be in [{least}, {widest}] (two agent radii to a room's width less \
                     {} m of wall each side), got {}",
                    DOOR_MARGIN, r.door
                ),
            ));
        }
        let [lo, hi] = r.rooms;
        let most = r.most_rooms(w, h);
        if lo < 1 || lo > hi || hi > most {
            return Err(Error::config(
                format!("{field}.rooms"),
                format!(
                    "must be [min, max] with 1 <= min <= max <= {most} (rooms at least {} m \
                     across in {w} × {h} m), got [{lo}, {hi}]",
                    r.min_side()
                ),
            ));
        }
        in_range(&format!("{field}.loops"), r.loops, 0.0, 1.0)
    }

    fn validate_random_obstacles(&self, r: &RandomObstacles) -> Result<()> {
        let field = "area.random_obstacles";
        let [lo, hi] = r.count;
        if lo > hi || hi > MAX_RANDOM_OBSTACLES {
            return Err(Error::config(
                format!("{field}.count"),
                format!("must be [min, max] with min <= max <= {MAX_RANDOM_OBSTACLES}, got [{lo}, {hi}]"),
            ));
        }
        if r.kinds.is_empty() {
            return Err(Error::config(
                format!("{field}.kinds"),
                "must name at least one of \"box\", \"circle\"",
            ));
        }
        let side = self.area.width.min(self.area.height);
        let [s0, s1] = r.size;
        positive_up_to(&format!("{field}.size[0]"), s0, side)?;
        in_range(&format!("{field}.size[1]"), s1, s0, side)?;
        in_range(&format!("{field}.clearance"), r.clearance, 0.0, side)?;
        // The smallest obstacle must fit between the walls, and the fewest of them in the
        // area, each with its clearance; a map that passes may still fail to be drawn, and
        // that error names this key too.
        if s0 + 2.0 * r.clearance > side {
            return Err(Error::config(
                format!("{field}.size[0]"),
                format!(
                    "an obstacle of {s0} m with {} m clearance does not fit in the area",
                    r.clearance
                ),
            ));
        }
        let footprint = lo as f64 * (s0 + r.clearance).powi(2);
        if footprint > self.area.width * self.area.height {
            return Err(Error::config(
                format!("{field}.count"),
                format!(
                    "{lo} obstacles of at least {s0} m with {} m clearance do not fit in the area",
                    r.clearance
                ),
            ));
        }
        Ok(())
    }

    /// An agent's body at `p` (the point `field`) lies inside the area and off the fixed
    /// obstacles; `meets` words the clash with one.
    fn validate_body_at(&self, field: &str, p: [f64; 2], meets: &str) -> Result<()> {
        let r = self.agents.radius;
        in_range(&format!("{field}[0]"), p[0], r, self.area.width - r)?;
        in_range(&format!("{field}[1]"), p[1], r, self.area.height - r)?;
        match self.area.obstacles.iter().position(|o| o.distance(p) < r) {
            Some(j) => Err(Error::config(field, format!("{meets} area.obstacles[{j}]"))),
            None => Ok(()),
        }
    }

    fn validate_starts(&self, starts: &[[f64; 2]]) -> Result<()> {
        let field = "agents.start_positions";
        if starts.len() != self.agents.count {
            return Err(Error::config(
                field,
                format!("has {} positions but agents.count is {}", starts.len(), self.agents.count),
            ));
        }
        let r = self.agents.radius;
        for (i, p) in starts.iter().enumerate() {
            self.validate_body_at(&format!("{field}[{i}]"), *p, "overlaps")?;
            // Overlapping bodies would be pushed apart by Rapier: not the start asked for.
            if let Some(j) =
                starts[..i].iter().position(|q| libm::hypot(p[0] - q[0], p[1] - q[1]) < 2.0 * r)
            {
                return Err(Error::config(
                    format!("{field}[{i}]"),
                    format!("is closer than two radii ({} m) to {field}[{j}]", 2.0 * r),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_names_field_and_range() {
        let err = Config::from_json(r#"{"agents": {"max_speed": -1.0}}"#).unwrap_err();
        assert_eq!(err.to_string(), "config agents.max_speed: must be in (0, 1000], got -1");
    }

    #[test]
    fn random_rooms_and_path_distance_are_checked_by_name() {
        let refused = |edit: fn(&mut RandomRooms)| {
            let mut c = Config::default();
            (c.area.width, c.area.height) = (24.0, 16.0);
            let mut r = RandomRooms::default();
            edit(&mut r);
            c.area.random_rooms = Some(r);
            c.validate().unwrap_err().to_string()
        };
        let err = refused(|r| r.door = 0.4);
        assert!(err.starts_with("config area.random_rooms.door: must be in [0.5, 14]"), "{err}");
        let err = refused(|r| r.door = 15.0);
        assert!(err.starts_with("config area.random_rooms.door: must be in [0.5, 14]"), "{err}");
        let err = refused(|r| r.wall = 0.005);
        assert!(err.starts_with("config area.random_rooms.wall: must be in [0.01, 1]"), "{err}");
        // 3.2 m rooms: 7 × 5 of them fit.
        let err = refused(|r| r.rooms = [4, 36]);
        assert!(err.starts_with("config area.random_rooms.rooms: must be [min, max]"), "{err}");
        assert!(err.contains("<= 35 (rooms at least 3.2 m across in 24 × 16 m)"), "{err}");
        let err = refused(|r| r.rooms = [0, 3]);
        assert!(err.starts_with("config area.random_rooms.rooms"), "{err}");
        let err = refused(|r| r.loops = 1.5);
        assert!(err.starts_with("config area.random_rooms.loops: must be in [0, 1]"), "{err}");
        let mut c = Config::default();
        c.field.distance = FieldDistance::Path;
        c.field.solver = FieldSolver::Split;
        let err = c.validate().unwrap_err().to_string();
        assert!(err.starts_with("config field.distance: \"path\" needs field.solver"), "{err}");
        let unknown = Config::from_json(r#"{"field": {"distance": "geodesic"}}"#).unwrap_err();
        assert!(unknown.to_string().starts_with("config field.distance: unknown variant"));
    }

    #[test]
    fn random_obstacles_are_checked_by_name() {
        let refused = |edit: fn(&mut RandomObstacles)| {
            let mut c = Config::default();
            let mut r = RandomObstacles::default();
            edit(&mut r);
            c.area.random_obstacles = Some(r);
            c.validate().unwrap_err().to_string()
        };
        assert!(refused(|r| r.kinds.clear()).starts_with("config area.random_obstacles.kinds:"));
        let err = refused(|r| r.count = [3, 2]);
        assert!(err.starts_with("config area.random_obstacles.count: must be [min, max]"), "{err}");
        let err = refused(|r| r.size = [4.0, 2.0]);
        assert!(
            err.starts_with("config area.random_obstacles.size[1]: must be in [4, 20]"),
            "{err}"
        );
        let err = refused(|r| r.size = [19.0, 19.0]);
        assert!(err.contains("size[0]: an obstacle of 19 m with 1 m clearance does not fit"));
        let err = refused(|r| (r.count, r.size) = ([30, 30], [3.0, 3.0]));
        assert!(err.starts_with("config area.random_obstacles.count: 30 obstacles"), "{err}");
    }
}
