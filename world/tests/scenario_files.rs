//! Every scenario shipped in scenarios/ parses and validates, and builds its world: a file
//! added there is checked without being listed anywhere.

use std::path::Path;
use world::{Scenario, WorldMachine};

#[test]
fn every_shipped_scenario_loads_and_builds_its_world() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut names: Vec<String> = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("scenarios/ is readable") {
        let path = entry.expect("a directory entry").path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let world = WorldMachine::new(&scenario);
        assert_eq!(
            world.grid().width(),
            scenario.world.width,
            "{}",
            path.display()
        );
        names.push(path.file_stem().unwrap().to_string_lossy().into_owned());
    }
    names.sort();
    for expected in ["large", "paper", "small"] {
        assert!(
            names.iter().any(|n| n == expected),
            "scenarios/{expected}.toml is checked (found {names:?})"
        );
    }
}

#[test]
fn the_large_scenario_is_the_paper_scaled_up() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let large = Scenario::load(&dir.join("large.toml")).expect("large.toml");
    let paper = Scenario::load(&dir.join("paper.toml")).expect("paper.toml");
    assert_eq!((large.world.width, large.world.height), (1000, 1000));
    assert_eq!((large.agents.pursuers, large.agents.evaders), (330, 90));
    assert_eq!(
        (large.agents.difficulty_min, large.agents.difficulty_max),
        (2, 4)
    );
    // Everything else is the paper's.
    let mut scaled = paper.clone();
    scaled.name = large.name.clone();
    scaled.world.width = 1000;
    scaled.world.height = 1000;
    scaled.agents.pursuers = 330;
    scaled.agents.evaders = 90;
    assert_eq!(scaled.to_toml(), large.to_toml());
}
