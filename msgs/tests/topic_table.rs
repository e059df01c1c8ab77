//! docs/PROTOCOL.md shows the topic table generated from `pursuit_msgs::topics`; this keeps
//! the document true when a topic, type or QoS changes.

#[test]
fn protocol_doc_lists_the_topic_table() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/PROTOCOL.md"))
        .unwrap();
    let table = pursuit_msgs::topics::markdown_table();
    assert!(
        doc.contains(&table),
        "docs/PROTOCOL.md must contain exactly:\n{table}"
    );
    let viz = pursuit_msgs::topics::viz_markdown_table();
    assert!(
        doc.contains(&viz),
        "docs/PROTOCOL.md must contain exactly:\n{viz}"
    );
    for t in pursuit_msgs::topics::ALL {
        assert_eq!(t.package, pursuit_msgs::PACKAGE, "{}", t.name);
        assert!(
            pursuit_msgs::MESSAGE_FILES
                .iter()
                .any(|(name, _)| *name == t.type_name),
            "{}",
            t.type_name
        );
    }
}
