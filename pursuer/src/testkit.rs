//! Hand-made states for the unit tests.

use pursuit_msgs::{AgentPose, EvaderStatus, GridCell, WorldState};
use world::{Grid, Scenario, StateView};

/// A view of a `w`×`h` grid with pursuers and evaders (cell, difficulty) at the given cells.
pub fn view(w: u32, h: u32, pursuers: &[(i32, i32)], evaders: &[((i32, i32), u8)]) -> StateView {
    let mut s = Scenario::default();
    s.world.width = w;
    s.world.height = h;
    s.agents.pursuers = pursuers.len() as u32;
    s.agents.evaders = evaders.len() as u32;
    let state = WorldState {
        episode: 0,
        run_id: 0,
        header: Default::default(),
        tick: 0,
        width: w,
        height: h,
        pursuers: pursuers
            .iter()
            .enumerate()
            .map(|(i, (x, y))| AgentPose {
                id: i as u32,
                cell: GridCell::new(*x, *y),
            })
            .collect(),
        evaders: evaders
            .iter()
            .enumerate()
            .map(|(i, ((x, y), d))| EvaderStatus {
                id: i as u32,
                cell: GridCell::new(*x, *y),
                difficulty: *d,
                captured: false,
                captured_tick: 0,
            })
            .collect(),
        finished: false,
    };
    StateView::new(&s, &Grid::new(w, h), &state).expect("valid test state")
}

pub fn ids(n: u32) -> Vec<u32> {
    (0..n).collect()
}
