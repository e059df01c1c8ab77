use super::*;
use experiments::episode::run_episode_observed;
use experiments::network::{Observer, Role};
use pursuit_msgs::Message;
use std::collections::BTreeSet;
use std::path::Path;

fn small() -> Scenario {
    Scenario::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/small.toml"
    )))
    .unwrap()
}

const STAMP: Time = Time {
    sec: 12,
    nanosec: 34,
};

/// Feeds a whole in-process episode to a scene and checks what it would publish at every tick.
struct Check {
    scene: Scene,
    ticks: u64,
    grids: usize,
    last_tick: Option<u64>,
}

impl Check {
    fn markers_follow(&self, s: &WorldState) {
        let array = self.scene.markers(STAMP);
        let keys: BTreeSet<(String, i32)> =
            array.markers.iter().map(|m| (m.ns.clone(), m.id)).collect();
        assert_eq!(keys.len(), array.markers.len(), "each (ns, id) once");
        assert!(array
            .markers
            .iter()
            .all(|m| m.header.frame_id == FRAME && m.header.stamp == STAMP));
        let find = |ns: &str, id: u32| {
            array
                .markers
                .iter()
                .find(|m| m.ns == ns && m.id == id as i32)
                .unwrap_or_else(|| panic!("tick {}: no marker {ns}/{id}", s.tick))
        };
        for p in &s.pursuers {
            let m = find(ns::PURSUERS, p.id);
            assert_eq!(
                (m.pose.position.x, m.pose.position.y),
                (f64::from(p.cell.x) + 0.5, f64::from(p.cell.y) + 0.5),
                "tick {} pursuer {}",
                s.tick,
                p.id
            );
        }
        for e in &s.evaders {
            let m = find(ns::EVADERS, e.id);
            assert_eq!(m.pose.position.x, f64::from(e.cell.x) + 0.5);
            assert_eq!(
                m.color.a < 1.0,
                e.captured,
                "tick {} evader {}",
                s.tick,
                e.id
            );
            let label = find(ns::LABELS, e.id);
            assert!(label
                .text
                .starts_with(&format!("e{} d{}", e.id, e.difficulty)));
        }
        // A line per pursuer with a target, from its cell to a free evader of its coalition.
        let lines = find(ns::TARGETS, 0);
        assert_eq!(lines.points.len() % 2, 0);
        assert_eq!(lines.colors.len(), lines.points.len());
        let a = self.scene.assignment.as_ref().unwrap();
        for pair in lines.points.chunks(2) {
            let p = s
                .pursuers
                .iter()
                .find(|p| {
                    f64::from(p.cell.x) + 0.5 == pair[0].x && f64::from(p.cell.y) + 0.5 == pair[0].y
                })
                .expect("a line starts at a pursuer");
            let c = a
                .coalitions
                .iter()
                .find(|c| c.pursuer_ids.contains(&p.id))
                .unwrap();
            assert!(c.evader_ids.iter().any(|e| {
                let e = &s.evaders[*e as usize];
                !e.captured
                    && f64::from(e.cell.x) + 0.5 == pair[1].x
                    && f64::from(e.cell.y) + 0.5 == pair[1].y
            }));
        }
        let tick = find(ns::TICK, 0);
        assert!(
            tick.text.starts_with(&format!("tick {} ", s.tick)),
            "{}",
            tick.text
        );
    }
}

impl Observer for Check {
    fn on_publish(&mut self, _from: Role, message: &Message) {
        match message {
            // The final state goes out a few times; the scene takes it once.
            Message::WorldState(s) if self.last_tick != Some(s.tick) => {
                self.last_tick = Some(s.tick);
                self.on_world_state(s)
            }
            Message::Assignment(a) => {
                self.scene.on_assignment(a).unwrap();
                assert_eq!(self.scene.on_assignment(a), Err(Ignored::Stale));
            }
            Message::PayoffMap(m) => self.on_payoff_map(m),
            _ => {}
        }
    }
}

impl Check {
    fn on_world_state(&mut self, s: &WorldState) {
        self.scene.on_world_state(s).unwrap();
        assert_eq!(self.scene.on_world_state(s), Err(Ignored::Stale));
        // The round formed on this state comes after it: check the previous tick's picture.
        if self.scene.assignment.is_some() {
            self.markers_follow(s);
        }
        self.ticks += 1;
    }

    fn on_payoff_map(&mut self, m: &PayoffMap) {
        assert_eq!(self.scene.on_payoff_map(m), Ok(Some(m.group_id)));
        let g = self.scene.payoff_grid(m.group_id, STAMP);
        assert_eq!((g.info.width, g.info.height), (m.width, m.height));
        assert_eq!(
            (g.info.origin.position.x, g.info.origin.position.y),
            (f64::from(m.origin_x), f64::from(m.origin_y))
        );
        assert_eq!(g.data.len(), m.values.len());
        assert!(g.data.iter().all(|v| (0..=100).contains(v)));
        if m.values.iter().any(|v| *v > 0.0) {
            assert_eq!(g.data.iter().max(), Some(&100));
            let peak = m.values.iter().copied().fold(0.0f32, f32::max);
            let at = m.values.iter().position(|v| *v == peak).unwrap();
            assert_eq!(g.data[at], 100);
        }
        self.grids += 1;
    }
}

#[test]
fn a_whole_episode_is_drawn_where_the_agents_are() {
    let scenario = small();
    let mut check = Check {
        scene: Scene::new(&scenario),
        ticks: 0,
        grids: 0,
        last_tick: None,
    };
    let run = run_episode_observed(&scenario, None, None, Some(&mut check)).unwrap();
    assert_eq!(check.ticks, run.result.iterations + 1);
    assert!(check.grids >= run.result.rounds as usize);
    // After the last round only its groups have grids; the others are empty.
    let groups: BTreeSet<u32> = check
        .scene
        .round_maps()
        .iter()
        .map(|m| m.group_id)
        .collect();
    for g in 0..check.scene.max_groups() {
        let grid = check.scene.payoff_grid(g, STAMP);
        assert_eq!(grid.data.is_empty(), !groups.contains(&g), "group {g}");
    }
}

#[test]
fn a_map_before_its_assignment_waits_and_bad_maps_are_refused() {
    let scenario = small();
    let mut scene = Scene::new(&scenario);
    let map = PayoffMap {
        episode: 0,
        run_id: 0,
        round: 0,
        group_id: 1,
        pursuer_ids: vec![0],
        map_origin_x: 2,
        map_origin_y: 3,
        map_width: 2,
        map_height: 1,
        part: 0,
        parts: 1,
        origin_x: 2,
        origin_y: 3,
        width: 2,
        height: 1,
        values: vec![0.5, 1.0],
    };
    assert_eq!(scene.on_payoff_map(&map), Ok(None));
    assert!(scene.payoff_grid(1, STAMP).data.is_empty());
    let a = CoalitionAssignment {
        round: 0,
        expires_tick: 10,
        coalitions: vec![pursuit_msgs::Coalition {
            group_id: 1,
            evader_ids: vec![0],
            pursuer_ids: vec![0],
        }],
        ..Default::default()
    };
    scene.on_assignment(&a).unwrap();
    assert_eq!(scene.payoff_grid(1, STAMP).data, vec![50, 100]);
    let mut off = map.clone();
    off.origin_x = 29;
    assert!(matches!(scene.on_payoff_map(&off), Err(Ignored::BadMap(_))));
    let mut short = map.clone();
    short.values.pop();
    assert!(matches!(
        scene.on_payoff_map(&short),
        Err(Ignored::BadMap(_))
    ));
    let mut far = map;
    far.group_id = 99;
    assert!(matches!(scene.on_payoff_map(&far), Err(Ignored::BadMap(_))));
}

#[test]
fn obstacles_are_occupied_cells_and_cubes() {
    let mut scenario = small();
    scenario.world.obstacles = vec![[3, 4], [0, 0]];
    let scene = Scene::new(&scenario);
    let g = scene.obstacle_grid(STAMP);
    assert_eq!(
        (g.info.width, g.info.height, g.info.resolution),
        (30, 30, 1.0)
    );
    let occupied: Vec<usize> = (0..g.data.len()).filter(|&i| g.data[i] == 100).collect();
    assert_eq!(occupied, vec![0, 4 * 30 + 3]);
    assert!(g.data.iter().all(|v| *v == 0 || *v == 100));
    let array = scene.markers(STAMP);
    let cubes = array
        .markers
        .iter()
        .find(|m| m.ns == ns::OBSTACLES)
        .unwrap();
    assert_eq!(cubes.action, Marker::ADD);
    assert_eq!(cubes.points.len(), 2);
    // Without a state only the grid is drawn.
    assert_eq!(array.markers.len(), 2);
    let without = Scene::new(&small()).markers(STAMP);
    assert_eq!(without.markers[1].action, Marker::DELETE);
}

#[test]
fn a_state_of_another_scenario_is_refused_and_tf_is_the_identity() {
    let mut scene = Scene::new(&small());
    let s = WorldState {
        width: 10,
        height: 10,
        ..Default::default()
    };
    assert!(matches!(
        scene.on_world_state(&s),
        Err(Ignored::BadState(_))
    ));
    let tf = Scene::static_transforms(STAMP);
    assert_eq!(tf.transforms.len(), 1);
    let t = &tf.transforms[0];
    assert_eq!(
        (t.header.frame_id.as_str(), t.child_frame_id.as_str()),
        (WORLD_FRAME, FRAME)
    );
    assert_eq!(t.transform.rotation.w, 1.0);
}

#[test]
fn coalition_colours_follow_the_lowest_evader() {
    assert_eq!(coalition_colour(&[4, 2]), COALITION_COLOURS[2]);
    assert_eq!(coalition_colour(&[]), NO_COALITION);
    assert_eq!(coalition_colour(&[10]), COALITION_COLOURS[1]);
}

#[test]
fn a_map_in_parts_is_drawn_once_whole_with_zeros_between_its_parts() {
    let scenario = small();
    let mut scene = Scene::new(&scenario);
    let a = CoalitionAssignment {
        round: 0,
        expires_tick: 10,
        coalitions: vec![pursuit_msgs::Coalition {
            group_id: 1,
            evader_ids: vec![0],
            pursuer_ids: vec![0],
        }],
        ..Default::default()
    };
    scene.on_assignment(&a).unwrap();
    // A 4 × 1 map at (2, 3) in two parts: (2, 3) and (5, 3); the cells between pay 0.
    let part = |k: u32, x: i32, v: f32| PayoffMap {
        group_id: 1,
        pursuer_ids: vec![0],
        map_origin_x: 2,
        map_origin_y: 3,
        map_width: 4,
        map_height: 1,
        part: k,
        parts: 2,
        origin_x: x,
        origin_y: 3,
        width: 1,
        height: 1,
        values: vec![v],
        ..Default::default()
    };
    assert_eq!(scene.on_payoff_map(&part(1, 5, 0.5)), Ok(None));
    assert!(scene.payoff_grid(1, STAMP).data.is_empty());
    let overlapping = PayoffMap {
        width: 4,
        values: vec![1.0; 4],
        ..part(0, 2, 1.0)
    };
    assert!(matches!(
        scene.on_payoff_map(&overlapping),
        Err(Ignored::BadMap(_))
    ));
    assert_eq!(scene.on_payoff_map(&part(0, 2, 1.0)), Ok(Some(1)));
    let grid = scene.payoff_grid(1, STAMP);
    assert_eq!((grid.info.width, grid.info.height), (4, 1));
    assert_eq!(grid.data, vec![100, 0, 0, 50]);
}
