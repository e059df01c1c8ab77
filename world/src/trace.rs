//! The trace lines of docs/TRACE.md as pure functions of what they show, so that every writer
//! of a trace produces the same bytes: the world machine (in-process runner and world node)
//! from its own state, and a bag replay from the `WorldState` messages it finds in the bag.

use crate::grid::Cell;
use pursuit_msgs::WorldState;

/// What the first line of a trace describes.
pub struct EpisodeHeader<'a> {
    pub scenario: &'a str,
    pub case: &'a str,
    pub seed: u64,
    pub width: u32,
    pub height: u32,
    pub obstacles: &'a [Cell],
    pub pursuers: usize,
    /// Every evader's difficulty, by id.
    pub difficulties: &'a [u8],
}

/// The first line of a trace.
pub fn header(h: &EpisodeHeader<'_>) -> serde_json::Value {
    serde_json::json!({
        "type": "episode",
        "scenario": h.scenario,
        "case": h.case,
        "seed": h.seed,
        "width": h.width,
        "height": h.height,
        "obstacles": h.obstacles.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>(),
        "pursuers": h.pursuers,
        "evaders": h.difficulties.iter().enumerate()
            .map(|(id, d)| serde_json::json!({"id": id, "difficulty": d}))
            .collect::<Vec<_>>(),
    })
}

/// One trace line: the state of a tick and the evaders captured by the step that led to it.
pub fn state_line(state: &WorldState, captured: &[u32]) -> serde_json::Value {
    serde_json::json!({
        "tick": state.tick,
        "pursuers": state.pursuers.iter()
            .map(|p| serde_json::json!({"id": p.id, "cell": [p.cell.x, p.cell.y]}))
            .collect::<Vec<_>>(),
        "evaders": state.evaders.iter()
            .map(|e| serde_json::json!({"id": e.id, "cell": [e.cell.x, e.cell.y], "captured": e.captured}))
            .collect::<Vec<_>>(),
        "captured": captured,
    })
}

/// The evaders captured between two consecutive states (by id, ascending): the `captured`
/// of the later state's trace line.
pub fn captured_between(before: &WorldState, after: &WorldState) -> Vec<u32> {
    let was_captured = |id: u32| before.evaders.iter().any(|e| e.id == id && e.captured);
    let mut ids: Vec<u32> = after
        .evaders
        .iter()
        .filter(|e| e.captured && !was_captured(e.id))
        .map(|e| e.id)
        .collect();
    ids.sort_unstable();
    ids
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::{AgentPose, EvaderStatus, GridCell};

    fn state(tick: u64, captured: &[bool]) -> WorldState {
        WorldState {
            episode: 0,
            run_id: 0,
            header: Default::default(),
            tick,
            width: 5,
            height: 4,
            pursuers: vec![AgentPose {
                id: 0,
                cell: GridCell::new(1, 2),
            }],
            evaders: captured
                .iter()
                .enumerate()
                .map(|(id, &c)| EvaderStatus {
                    id: id as u32,
                    cell: GridCell::new(id as i32, 0),
                    difficulty: 2,
                    captured: c,
                    captured_tick: if c { tick } else { 0 },
                })
                .collect(),
            finished: false,
        }
    }

    #[test]
    fn captured_between_lists_only_new_captures() {
        let a = state(3, &[true, false, false]);
        let b = state(4, &[true, true, true]);
        assert_eq!(captured_between(&a, &b), vec![1, 2]);
        assert!(captured_between(&b, &b).is_empty());
    }

    #[test]
    fn a_state_line_has_the_documented_fields() {
        let line = state_line(&state(7, &[false, true]), &[1]);
        assert_eq!(line["tick"], 7);
        assert_eq!(line["pursuers"][0]["cell"], serde_json::json!([1, 2]));
        assert_eq!(line["evaders"][1]["captured"], true);
        assert_eq!(line["captured"], serde_json::json!([1]));
    }
}
