use super::*;
use crate::ros_args::ParamArg;
use ros2_client::ParameterValue as V;

#[test]
fn values_are_yaml() {
    assert_eq!(parse_value("a", "7").unwrap(), V::Integer(7));
    assert_eq!(parse_value("a", "-3").unwrap(), V::Integer(-3));
    assert_eq!(parse_value("a", "2.5").unwrap(), V::Double(2.5));
    assert_eq!(parse_value("a", "1e3").unwrap(), V::Double(1000.0));
    assert_eq!(parse_value("a", "true").unwrap(), V::Boolean(true));
    assert_eq!(
        parse_value("a", "SOFM+AGRMF").unwrap(),
        V::String("SOFM+AGRMF".into())
    );
    assert_eq!(parse_value("a", "'7'").unwrap(), V::String("7".into()));
    assert_eq!(parse_value("a", "").unwrap(), V::String(String::new()));
    assert_eq!(
        parse_value("a", "[1, 2]").unwrap(),
        V::IntegerArray(vec![1, 2])
    );
    assert_eq!(
        parse_value("a", "[1, 2.5]").unwrap(),
        V::DoubleArray(vec![1.0, 2.5])
    );
    assert_eq!(
        parse_value("a", "[true, false]").unwrap(),
        V::BooleanArray(vec![true, false])
    );
    assert_eq!(
        parse_value("a", "[x, y]").unwrap(),
        V::StringArray(vec!["x".into(), "y".into()])
    );
}

#[test]
fn unusable_values_are_errors() {
    for bad in ["[1, x]", "[[1]]", "{a: 1}", "null", "[unclosed"] {
        let e = parse_value("p", bad).expect_err(bad);
        assert!(e.to_string().starts_with("parameter `p`"), "{e}");
    }
}

#[test]
fn section_keys_match_like_rcl() {
    assert!(section_matches("/**", "/pursuer_0"));
    assert!(section_matches("/**", "/a/b/pursuer_0"));
    assert!(section_matches("pursuer_0", "/pursuer_0"));
    assert!(section_matches("/pursuer_0", "/pursuer_0"));
    assert!(!section_matches("pursuer_0", "/team/pursuer_0"));
    assert!(section_matches("/team/pursuer_0", "/team/pursuer_0"));
    assert!(section_matches("/team/*", "/team/pursuer_0"));
    assert!(!section_matches("/team/*", "/team/x/pursuer_0"));
    assert!(section_matches("/**/pursuer_0", "/team/x/pursuer_0"));
    assert!(section_matches("/**/pursuer_0", "/pursuer_0"));
    assert!(!section_matches("/pursuer_1", "/pursuer_0"));
}

const FILE: &str = r#"
/**:
  ros__parameters:
    seed: 3
    shared: common
pursuer_0:
  ros__parameters:
    seed: 4
    nested:
      a: 1.5
      b: [x, y]
pursuer_1:
  ros__parameters:
    seed: 99
"#;

#[test]
fn params_files_are_flattened_and_filtered() {
    let got = parse_params_file(FILE, "f.yaml", "/pursuer_0").unwrap();
    let names: Vec<_> = got.iter().map(|(n, _, s)| (n.as_str(), *s)).collect();
    assert_eq!(
        names,
        [
            ("seed", false),
            ("shared", false),
            ("seed", true),
            ("nested.a", true),
            ("nested.b", true)
        ]
    );
    assert_eq!(got[2].1, V::Integer(4));
    assert_eq!(got[4].1, V::StringArray(vec!["x".into(), "y".into()]));
}

#[test]
fn malformed_files_name_the_file() {
    for bad in [
        "- a\n- b\n",
        "node: {other: 1}\n",
        "node:\n  ros__parameters: [1]\n",
        "node: {ros__parameters: {a: [[1]]}}\n",
        "a: [\n",
    ] {
        let e = parse_params_file(bad, "bad.yaml", "/node").expect_err(bad);
        assert!(e.to_string().starts_with("params file bad.yaml"), "{e}");
    }
    assert!(parse_params_file("", "empty.yaml", "/node")
        .unwrap()
        .is_empty());
}

#[test]
fn overrides_apply_files_then_dash_p() {
    let dir = std::env::temp_dir().join(format!("ros_node_params_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("p.yaml");
    std::fs::write(&file, FILE).unwrap();
    let ros = RosArgs {
        params_files: vec![file.clone()],
        params: vec![
            ParamArg {
                node: None,
                name: "case".into(),
                value: "AGR".into(),
            },
            ParamArg {
                node: Some("pursuer_1".into()),
                name: "seed".into(),
                value: "8".into(),
            },
        ],
        ..Default::default()
    };
    let o = Overrides::collect(&ros, "/pursuer_0", &["pursuer_0"]).unwrap();
    assert_eq!(o.unsigned("seed").unwrap(), Some(4));
    assert_eq!(o.string("case").unwrap().as_deref(), Some("AGR"));
    assert!(o.string("seed").is_err());
    let o1 = Overrides::collect(&ros, "/pursuer_1", &["pursuer_1"]).unwrap();
    assert_eq!(o1.unsigned("seed").unwrap(), Some(8));
    let missing = RosArgs {
        params_files: vec![dir.join("missing.yaml")],
        ..Default::default()
    };
    assert!(Overrides::collect(&missing, "/x", &["x"]).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn table_reports_unknown_specific_names_only() {
    let mut t = ParamTable::new();
    t.int("seed", 1)
        .string("case", "AGR")
        .unsigned("big", u64::MAX);
    assert_eq!(t.get("big"), Some(&V::String(u64::MAX.to_string())));
    t.int("seed", 2);
    assert_eq!(t.entries().len(), 3);
    let mut o = Overrides::default();
    o.insert("nope", V::Integer(1));
    o.insert("seed", V::Integer(2));
    o.values.insert(
        "shared".into(),
        Supplied {
            value: V::Integer(1),
            source: "params file x".into(),
            specific: false,
        },
    );
    assert_eq!(t.unknown(&o), [("nope", "-p")]);
}
