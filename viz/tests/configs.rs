//! The shipped viewer configurations (rviz/pursuit.rviz, foxglove/pursuit.layout.json) name
//! only topics of the topic table and the marker namespaces the scene uses, so a rename in the
//! table or the scene cannot leave them showing nothing.

use pursuit_msgs::topics;
use std::collections::BTreeSet;

fn repo(file: &str) -> String {
    let path = format!("{}/../{file}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Whether `name` (absolute) is a visualizer or protocol topic of the table.
fn known(name: &str) -> bool {
    let payoff = topics::PAYOFF_GRID.name.trim_end_matches("<k>");
    topics::VIZ.iter().chain(topics::ALL).any(|t| {
        let table = format!("/{}", t.name.trim_start_matches('/'));
        table == name
            || (t.name == topics::PAYOFF_GRID.name
                && name
                    .strip_prefix(&format!("/{payoff}"))
                    .is_some_and(|k| k.parse::<u32>().is_ok()))
    })
}

/// Every `/pursuit/...` name in a text, without RViz's `<topic>_updates` companions (which
/// RViz subscribes to on its own; the visualizer sends whole grids).
fn pursuit_names(text: &str) -> BTreeSet<String> {
    text.split(|c: char| c.is_whitespace() || c == '"')
        .filter(|w| w.starts_with("/pursuit/"))
        .map(|w| w.trim_end_matches([':', ',']).to_string())
        .filter(|w| !w.ends_with("_updates"))
        .collect()
}

#[test]
fn the_rviz_config_shows_table_topics_and_scene_namespaces() {
    let text = repo("rviz/pursuit.rviz");
    let names = pursuit_names(&text);
    assert!(names.contains("/pursuit/markers") && names.contains("/pursuit/map"));
    for n in &names {
        assert!(
            known(n),
            "rviz/pursuit.rviz names {n}, not in the topic table"
        );
    }
    assert!(text.contains("Fixed Frame: map"));
    for ns in [
        viz::ns::BOUNDS,
        viz::ns::OBSTACLES,
        viz::ns::PURSUERS,
        viz::ns::EVADERS,
        viz::ns::LABELS,
        viz::ns::TARGETS,
        viz::ns::TICK,
    ] {
        assert!(
            text.contains(&format!("        {ns}: true")),
            "namespace {ns}"
        );
    }
}

#[test]
fn the_foxglove_layout_shows_table_topics_in_frame_map() {
    let text = repo("foxglove/pursuit.layout.json");
    let layout: serde_json::Value = serde_json::from_str(&text).expect("layout is JSON");
    let panel = &layout["configById"]["3D!pursuit"];
    assert_eq!(panel["followTf"], viz::FRAME);
    let shown: Vec<&String> = panel["topics"]
        .as_object()
        .expect("topics")
        .keys()
        .collect();
    assert!(shown.iter().any(|t| *t == "/pursuit/markers"));
    for t in shown {
        assert!(known(t), "the layout shows {t}, not in the topic table");
    }
    assert!(known(
        layout["configById"]["RawMessages!pursuitresult"]["topicPath"]
            .as_str()
            .unwrap()
    ));
}
