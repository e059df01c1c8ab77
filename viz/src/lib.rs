//! What the visualizer node publishes, computed from what it hears, without DDS: a [`Scene`]
//! takes world states, coalition assignments and payoff maps (checking each as the agents
//! do) and renders them as standard ROS 2 messages for RViz2 and Foxglove, in frame `map`
//! with one metre a cell:
//!
//! - a `MarkerArray`: the grid's border, the obstacles, every pursuer (a cylinder in its
//!   coalition's colour, grey in none), every evader (a cube in its group's colour, faded once
//!   captured) with a label naming it and its difficulty, a line from each pursuer to the
//!   evader it is going for, and a text with the tick and round;
//! - an `OccupancyGrid` of the obstacles (100) and free cells (0);
//! - one `OccupancyGrid` per group: its payoff map (eq. 4, as the organizer computed and sent
//!   it) on the map's window, scaled to 0..100 by the map's own peak;
//! - the static transform `world` → `map` (identity), so that a viewer whose fixed frame is
//!   either finds a path.
//!
//! Cell (x, y) is the square [x, x + 1) × [y, y + 1) of the map frame, so grids and markers
//! line up: an OccupancyGrid's cell (0, 0) starts at its origin.

use pursuit_msgs::{CoalitionAssignment, PayoffMap, WorldState};
use ros_std_msgs::builtin_interfaces::Time;
use ros_std_msgs::geometry_msgs::{Point, Pose, Quaternion, Transform, TransformStamped, Vector3};
use ros_std_msgs::nav_msgs::{MapMetaData, OccupancyGrid};
use ros_std_msgs::std_msgs::{ColorRGBA, Header};
use ros_std_msgs::tf2_msgs::TFMessage;
use ros_std_msgs::visualization_msgs::{Marker, MarkerArray};
use std::collections::BTreeMap;
use std::sync::Arc;
use world::payoff_parts::{assemble, Added, Assembler};
use world::{Grid, Scenario, StateView, WorldMachine};

/// The frame everything is drawn in.
pub const FRAME: &str = "map";
/// The parent of [`FRAME`] in the static transform.
pub const WORLD_FRAME: &str = "world";

/// Tableau 10 without its grey, as in `experiments render`: a coalition takes the colour of
/// its lowest-numbered evader, so a group keeps its colour from round to round.
pub const COALITION_COLOURS: [[u8; 3]; 9] = [
    [78, 121, 167],
    [242, 142, 43],
    [225, 87, 89],
    [118, 183, 178],
    [89, 161, 79],
    [237, 201, 72],
    [176, 122, 161],
    [255, 157, 167],
    [156, 117, 95],
];
/// Pursuers in no coalition, evaders in no group.
pub const NO_COALITION: [u8; 3] = [150, 150, 150];
/// Opacity of a captured evader.
pub const CAPTURED_ALPHA: f32 = 0.25;

/// Marker namespaces, one per kind of thing; ids inside are agent ids (or 0).
pub mod ns {
    pub const BOUNDS: &str = "bounds";
    pub const OBSTACLES: &str = "obstacles";
    pub const PURSUERS: &str = "pursuers";
    pub const EVADERS: &str = "evaders";
    pub const LABELS: &str = "evader_labels";
    pub const TARGETS: &str = "targets";
    pub const TICK: &str = "tick";
}

/// The colour of a coalition with these evaders.
pub fn coalition_colour(evaders: &[u32]) -> [u8; 3] {
    evaders.iter().min().map_or(NO_COALITION, |e| {
        COALITION_COLOURS[*e as usize % COALITION_COLOURS.len()]
    })
}

/// Why an input was not taken (logged by the node, never fatal).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ignored {
    /// A state that does not fit the scenario.
    BadState(String),
    /// Older than what is shown, or a repeat.
    Stale,
    /// A map whose size does not fit its values or whose window leaves the grid.
    BadMap(String),
}

impl std::fmt::Display for Ignored {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::BadState(w) => write!(f, "{w}"),
            Self::Stale => write!(f, "older than the one shown, or a repeat"),
            Self::BadMap(w) => write!(f, "payoff map refused: {w}"),
        }
    }
}

/// The episode as the visualizer knows it.
pub struct Scene {
    scenario: Scenario,
    grid: Grid,
    state: Option<(WorldState, StateView)>,
    assignment: Option<CoalitionAssignment>,
    /// Maps by (round, group); only the rounds from the shown assignment's on are kept (a
    /// map may arrive before its round's assignment: they travel on different topics).
    maps: BTreeMap<(u32, u32), PayoffMap>,
    /// The parts of maps not yet whole (`world::payoff_parts`).
    parts: Assembler,
}

impl Scene {
    pub fn new(scenario: &Scenario) -> Self {
        Self {
            scenario: scenario.clone(),
            grid: WorldMachine::new(scenario).grid().clone(),
            state: None,
            assignment: None,
            maps: BTreeMap::new(),
            // Two rounds' groups: a round's maps may come before its assignment.
            parts: Assembler::new(2 * scenario.agents.evaders as usize),
        }
    }

    fn counts(&self) -> world::coalition_checks::Counts {
        world::coalition_checks::Counts {
            pursuers: self.scenario.agents.pursuers,
            evaders: self.scenario.agents.evaders,
        }
    }

    /// Groups that can exist: one per evader at most.
    pub fn max_groups(&self) -> u32 {
        self.scenario.agents.evaders
    }

    /// The latest tick shown.
    pub fn tick(&self) -> Option<u64> {
        self.state.as_ref().map(|(s, _)| s.tick)
    }

    /// The round shown.
    pub fn round(&self) -> Option<u32> {
        self.assignment.as_ref().map(|a| a.round)
    }

    /// Takes a newer state (a re-sent or older one changes nothing).
    pub fn on_world_state(&mut self, s: &WorldState) -> Result<(), Ignored> {
        if self.tick().is_some_and(|t| s.tick <= t) {
            return Err(Ignored::Stale);
        }
        let view = StateView::new(&self.scenario, &self.grid, s)
            .map_err(|e| Ignored::BadState(e.to_string()))?;
        self.state = Some((s.clone(), view));
        Ok(())
    }

    /// Takes a newer round's assignment, after the checks the pursuers make.
    pub fn on_assignment(&mut self, a: &CoalitionAssignment) -> Result<(), Ignored> {
        if self.round().is_some_and(|r| a.round <= r) {
            return Err(Ignored::Stale);
        }
        world::coalition_checks::assignment(self.counts(), a)
            .map_err(|e| Ignored::BadState(format!("assignment refused: {e}")))?;
        self.assignment = Some(a.clone());
        self.maps.retain(|(round, _), _| *round >= a.round);
        self.parts.drop_before(a.round);
        Ok(())
    }

    /// Takes a part of a group's map; returns the group once the map is whole and belongs to
    /// the round shown (then its grid is worth publishing), `None` while parts are missing or
    /// the map waits for its round's assignment.
    pub fn on_payoff_map(&mut self, m: &PayoffMap) -> Result<Option<u32>, Ignored> {
        if self.round().is_some_and(|r| m.round < r) {
            return Err(Ignored::Stale);
        }
        world::coalition_checks::payoff_map(&self.grid, self.counts(), m)
            .map_err(Ignored::BadMap)?;
        if m.group_id >= self.max_groups() {
            return Err(Ignored::BadMap(format!(
                "group {} of at most {}",
                m.group_id,
                self.max_groups()
            )));
        }
        let parts = match self
            .parts
            .add(&Arc::new(m.clone()))
            .map_err(Ignored::BadMap)?
        {
            Added::Complete(parts) => parts,
            Added::Waiting | Added::Repeat => return Ok(None),
        };
        self.maps.insert((m.round, m.group_id), assemble(&parts));
        Ok((self.round() == Some(m.round)).then_some(m.group_id))
    }

    /// The groups of the round shown, with their maps (in group order).
    pub fn round_maps(&self) -> Vec<&PayoffMap> {
        match self.round() {
            Some(r) => self
                .maps
                .range((r, 0)..=(r, u32::MAX))
                .map(|(_, m)| m)
                .collect(),
            None => Vec::new(),
        }
    }

    fn header(stamp: Time) -> Header {
        Header {
            stamp,
            frame_id: FRAME.to_string(),
        }
    }

    /// The obstacle grid: the whole grid, 100 on obstacles, 0 elsewhere.
    pub fn obstacle_grid(&self, stamp: Time) -> OccupancyGrid {
        let (w, h) = (self.grid.width(), self.grid.height());
        let data = (0..self.grid.cell_count())
            .map(|i| {
                if self.grid.is_obstacle(self.grid.cell_at(i)) {
                    100
                } else {
                    0
                }
            })
            .collect();
        OccupancyGrid {
            header: Self::header(stamp),
            info: meta(stamp, w, h, 0, 0),
            data,
        }
    }

    /// Group `group`'s payoff grid in the round shown: the map's window, eq. 4 scaled to
    /// 0..100 by the map's peak (an all-zero map stays 0). A group the round does not have
    /// gets an empty grid, so that a viewer drops the previous round's.
    pub fn payoff_grid(&self, group: u32, stamp: Time) -> OccupancyGrid {
        let Some(m) = self.round().and_then(|r| self.maps.get(&(r, group))) else {
            return OccupancyGrid {
                header: Self::header(stamp),
                info: meta(stamp, 0, 0, 0, 0),
                data: Vec::new(),
            };
        };
        let peak = m.values.iter().copied().fold(0.0f32, f32::max);
        let data = m
            .values
            .iter()
            .map(|v| {
                if peak > 0.0 {
                    (f64::from(v.max(0.0) / peak) * 100.0)
                        .round()
                        .clamp(0.0, 100.0) as i8
                } else {
                    0
                }
            })
            .collect();
        OccupancyGrid {
            header: Self::header(stamp),
            info: meta(stamp, m.width, m.height, m.origin_x, m.origin_y),
            data,
        }
    }

    /// `world` → `map`, the identity.
    pub fn static_transforms(stamp: Time) -> TFMessage {
        TFMessage {
            transforms: vec![TransformStamped {
                header: Header {
                    stamp,
                    frame_id: WORLD_FRAME.to_string(),
                },
                child_frame_id: FRAME.to_string(),
                transform: Transform::default(),
            }],
        }
    }

    /// Each pursuer's coalition colour and target, by pursuer id: the rule every pursuer
    /// applies to itself (`pursuer::targets::split`, what `of_coalition` gives); `None` outside any coalition or
    /// once its coalition's evaders are all caught.
    fn pursuer_roles(&self, view: &StateView) -> Vec<([u8; 3], Option<u32>)> {
        let mut roles = vec![(NO_COALITION, None); view.pursuers.len()];
        if let Some(a) = &self.assignment {
            for c in &a.coalitions {
                let colour = coalition_colour(&c.evader_ids);
                let targets = pursuer::targets::split(view, &self.scenario.pursuer, c);
                for (p, t) in c.pursuer_ids.iter().zip(targets) {
                    if let Some(r) = roles.get_mut(*p as usize) {
                        *r = (colour, t);
                    }
                }
            }
        }
        roles
    }

    /// Every marker of the scene. Ids are stable (agent ids), so each array replaces the
    /// previous one in place; markers that have nothing to show are sent as DELETE.
    pub fn markers(&self, stamp: Time) -> MarkerArray {
        let header = Self::header(stamp);
        let base = |ns: &str, id: i32, kind: i32| Marker {
            header: header.clone(),
            ns: ns.to_string(),
            id,
            r#type: kind,
            action: Marker::ADD,
            ..Marker::default()
        };
        let (w, h) = (f64::from(self.grid.width()), f64::from(self.grid.height()));
        let mut out = Vec::new();

        let mut bounds = base(ns::BOUNDS, 0, Marker::LINE_STRIP);
        bounds.scale.x = 0.2;
        bounds.color = colour([40, 40, 40], 1.0);
        bounds.points = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h), (0.0, 0.0)]
            .iter()
            .map(|&(x, y)| Point { x, y, z: 0.0 })
            .collect();
        out.push(bounds);

        let mut obstacles = base(ns::OBSTACLES, 0, Marker::CUBE_LIST);
        obstacles.scale = Vector3 {
            x: 1.0,
            y: 1.0,
            z: 1.0,
        };
        obstacles.color = colour([90, 90, 90], 1.0);
        obstacles.points = self
            .grid
            .obstacle_cells()
            .iter()
            .map(|c| centre(c.x, c.y, 0.5))
            .collect();
        if obstacles.points.is_empty() {
            obstacles.action = Marker::DELETE;
        }
        out.push(obstacles);

        let Some((state, view)) = &self.state else {
            return MarkerArray { markers: out };
        };
        let roles = self.pursuer_roles(view);
        for p in &state.pursuers {
            let mut m = base(ns::PURSUERS, p.id as i32, Marker::CYLINDER);
            m.pose = pose(centre(p.cell.x, p.cell.y, 0.3));
            m.scale = Vector3 {
                x: 0.8,
                y: 0.8,
                z: 0.6,
            };
            m.color = colour(roles.get(p.id as usize).map_or(NO_COALITION, |r| r.0), 1.0);
            out.push(m);
        }
        let mut group_colour: BTreeMap<u32, [u8; 3]> = BTreeMap::new();
        if let Some(a) = &self.assignment {
            for c in &a.coalitions {
                for e in &c.evader_ids {
                    group_colour.insert(*e, coalition_colour(&c.evader_ids));
                }
            }
        }
        for e in &state.evaders {
            let alpha = if e.captured { CAPTURED_ALPHA } else { 1.0 };
            let rgb = if e.captured {
                NO_COALITION
            } else {
                group_colour.get(&e.id).copied().unwrap_or(NO_COALITION)
            };
            let mut m = base(ns::EVADERS, e.id as i32, Marker::CUBE);
            m.pose = pose(centre(e.cell.x, e.cell.y, 0.45));
            m.scale = Vector3 {
                x: 0.9,
                y: 0.9,
                z: 0.9,
            };
            m.color = colour(rgb, alpha);
            out.push(m);
            let mut label = base(ns::LABELS, e.id as i32, Marker::TEXT_VIEW_FACING);
            label.pose = pose(centre(e.cell.x, e.cell.y, 1.8));
            label.scale.z = 1.2;
            label.color = colour([20, 20, 20], if e.captured { 0.4 } else { 1.0 });
            label.text = if e.captured {
                format!("e{} d{} (captured)", e.id, e.difficulty)
            } else {
                format!("e{} d{}", e.id, e.difficulty)
            };
            out.push(label);
        }

        let mut lines = base(ns::TARGETS, 0, Marker::LINE_LIST);
        lines.scale.x = 0.12;
        lines.color = colour([40, 40, 40], 0.8);
        for (p, (rgb, target)) in state.pursuers.iter().zip(&roles) {
            let Some(e) = target.and_then(|t| state.evaders.get(t as usize)) else {
                continue;
            };
            lines.points.push(centre(p.cell.x, p.cell.y, 0.3));
            lines.points.push(centre(e.cell.x, e.cell.y, 0.3));
            lines.colors.push(colour(*rgb, 0.8));
            lines.colors.push(colour(*rgb, 0.8));
        }
        if lines.points.is_empty() {
            lines.action = Marker::DELETE;
        }
        out.push(lines);

        let mut tick = base(ns::TICK, 0, Marker::TEXT_VIEW_FACING);
        tick.pose = pose(Point {
            x: w / 2.0,
            y: h + 3.0,
            z: 0.0,
        });
        tick.scale.z = (w.max(h) / 25.0).max(1.5);
        tick.color = colour([0, 0, 0], 1.0);
        let captured = state.evaders.iter().filter(|e| e.captured).count();
        tick.text = format!(
            "tick {}{} · {captured}/{} captured",
            state.tick,
            self.round()
                .map_or(String::new(), |r| format!(" · round {r}")),
            state.evaders.len()
        );
        out.push(tick);
        MarkerArray { markers: out }
    }
}

fn meta(stamp: Time, width: u32, height: u32, x: i32, y: i32) -> MapMetaData {
    MapMetaData {
        map_load_time: stamp,
        resolution: 1.0,
        width,
        height,
        origin: pose(Point {
            x: f64::from(x),
            y: f64::from(y),
            z: 0.0,
        }),
    }
}

fn centre(x: i32, y: i32, z: f64) -> Point {
    Point {
        x: f64::from(x) + 0.5,
        y: f64::from(y) + 0.5,
        z,
    }
}

fn pose(position: Point) -> Pose {
    Pose {
        position,
        orientation: Quaternion::default(),
    }
}

fn colour(rgb: [u8; 3], a: f32) -> ColorRGBA {
    ColorRGBA::rgb8(rgb[0], rgb[1], rgb[2], a)
}

#[cfg(test)]
mod tests;
