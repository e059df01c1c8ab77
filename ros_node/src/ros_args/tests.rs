use super::*;

fn split(args: &[&str]) -> Result<(Vec<String>, RosArgs), RosArgsError> {
    let argv = std::iter::once("prog")
        .chain(args.iter().copied())
        .map(OsString::from);
    split_ros_args(argv).map(|(own, ros)| {
        (
            own.into_iter().map(|a| a.into_string().unwrap()).collect(),
            ros,
        )
    })
}

#[test]
fn no_ros_args_passes_everything_through() {
    let (own, ros) = split(&["--id", "3", "--seed", "4"]).unwrap();
    assert_eq!(own, ["prog", "--id", "3", "--seed", "4"]);
    assert_eq!(ros, RosArgs::default());
}

#[test]
fn a_section_runs_to_double_dash_or_the_end() {
    let (own, ros) = split(&[
        "--id",
        "1",
        "--ros-args",
        "-r",
        "__ns:=/team",
        "--",
        "--seed",
        "2",
        "--ros-args",
        "-p",
        "case:=AGR",
    ])
    .unwrap();
    assert_eq!(own, ["prog", "--id", "1", "--seed", "2"]);
    assert_eq!(ros.remaps.len(), 1);
    assert_eq!(
        ros.params,
        [ParamArg {
            node: None,
            name: "case".into(),
            value: "AGR".into()
        }]
    );
}

#[test]
fn namespace_node_name_and_topic_remaps() {
    let (_, ros) = split(&[
        "--ros-args",
        "-r",
        "__ns:=team_a/",
        "--remap",
        "__node:=hunter",
        "-r",
        "pursuit/moves:=/elsewhere/moves",
        "-r",
        "evader_0:__ns:=/other",
    ])
    .unwrap();
    let n = ros.for_node("pursuer_0");
    assert_eq!(n.namespace, "/team_a");
    assert_eq!(n.node_name, "hunter");
    assert_eq!(
        n.remaps,
        [("pursuit/moves".to_string(), "/elsewhere/moves".to_string())]
    );
    assert_eq!(ros.for_node("evader_0").namespace, "/other");
}

#[test]
fn params_with_and_without_node_prefix() {
    let (_, ros) = split(&[
        "--ros-args",
        "-p",
        "seed:=5",
        "--param",
        "pursuer_1:agent_id:=1",
        "-p",
        "label:=a:=b",
    ])
    .unwrap();
    let for_p0: Vec<_> = ros.params_for(&["pursuer_0"]).map(|p| &p.name).collect();
    assert_eq!(for_p0, ["seed", "label"]);
    let for_p1: Vec<_> = ros.params_for(&["pursuer_1"]).map(|p| &p.name).collect();
    assert_eq!(for_p1, ["seed", "agent_id", "label"]);
    assert_eq!(ros.params[2].value, "a:=b");
}

#[test]
fn files_levels_and_switches() {
    let (_, ros) = split(&[
        "--ros-args",
        "--params-file",
        "a.yaml",
        "--params-file",
        "b.yaml",
        "--log-level",
        "DEBUG",
        "--log-level",
        "rustdds:=warn",
        "--disable-rosout-logs",
        "--disable-stdout-logs",
        "--enable-external-lib-logs",
        "-e",
        "/enclave",
    ])
    .unwrap();
    assert_eq!(
        ros.params_files,
        [PathBuf::from("a.yaml"), PathBuf::from("b.yaml")]
    );
    assert_eq!(
        ros.log_levels,
        [
            LogLevelArg {
                logger: None,
                level: LogLevel::Debug
            },
            LogLevelArg {
                logger: Some("rustdds".into()),
                level: LogLevel::Warn
            }
        ]
    );
    assert_eq!(ros.rosout_logs, Some(false));
    assert_eq!(ros.stdout_logs, Some(false));
    assert_eq!(ros.external_lib_logs, Some(true));
    assert_eq!(ros.enclave.as_deref(), Some("/enclave"));
}

#[test]
fn malformed_sections_are_one_line_errors() {
    let cases: &[&[&str]] = &[
        &["--ros-args", "-r"],
        &["--ros-args", "-r", "nonsense"],
        &["--ros-args", "-r", ":=x"],
        &["--ros-args", "-r", "a:="],
        &["--ros-args", "-r", "a b:=c"],
        &["--ros-args", "-r", "__ns:=/bad-ns"],
        &["--ros-args", "-r", "__node:=9lives"],
        &["--ros-args", "-r", "bad-node:a:=b"],
        &["--ros-args", "-p", "seed"],
        &["--ros-args", "-p", "bad name:=1"],
        &["--ros-args", "-p", ".x:=1"],
        &["--ros-args", "--params-file"],
        &["--ros-args", "--params-file", ""],
        &["--ros-args", "--log-level", "loud"],
        &["--ros-args", "--log-level", ":=info"],
        &["--ros-args", "--unknown"],
        &["--ros-args", "stray"],
    ];
    for args in cases {
        let e = split(args).expect_err(&format!("{args:?} accepted"));
        let text = e.to_string();
        assert!(text.starts_with("invalid --ros-args"), "{text}");
        assert!(!text.contains('\n'), "{text}");
    }
}

#[test]
fn private_and_absolute_remap_names_are_valid() {
    let (_, ros) = split(&["--ros-args", "-r", "~/x:=/abs/y", "-r", "~:=z"]).unwrap();
    assert_eq!(ros.remaps.len(), 2);
}

#[test]
fn levels_parse_case_insensitively() {
    assert_eq!("Warning".parse::<LogLevel>(), Ok(LogLevel::Warn));
    assert_eq!("FATAL".parse::<LogLevel>(), Ok(LogLevel::Fatal));
    assert!("verbose".parse::<LogLevel>().is_err());
}
