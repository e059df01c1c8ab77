use super::*;

fn err(text: &str) -> ScenarioError {
    Scenario::from_toml(text).expect_err("must be rejected")
}

#[test]
fn shipped_scenarios_are_valid() {
    let p = Scenario::paper();
    assert_eq!(
        (
            p.world.width,
            p.world.height,
            p.agents.pursuers,
            p.agents.evaders
        ),
        (100, 100, 33, 9)
    );
    assert_eq!(p.organizer.case, Case::SofmAgrmf);
    let s = Scenario::from_toml(SMALL_TOML).unwrap();
    assert_eq!(
        (s.world.width, s.agents.pursuers, s.agents.evaders),
        (30, 6, 2)
    );
    assert_eq!(Scenario::from_toml(&p.to_toml()).unwrap(), p);
}

#[test]
fn bad_values_name_their_field() {
    assert_eq!(err("[world]\nwidth = 0").field, "world.width");
    assert_eq!(
        err("[agents]\ndifficulty_max = 5").field,
        "agents.difficulty_max"
    );
    assert_eq!(
        err("[agents]\ndifficulty_min = 0").field,
        "agents.difficulty_min"
    );
    assert_eq!(
        err("[world]\nwidth = 5\nheight = 5\n[agents]\npursuers = 20\nevaders = 9").field,
        "agents.pursuers"
    );
    assert_eq!(err("[organizer]\ncase = \"FOO\"").field, "organizer.case");
    assert_eq!(
        err("[evader]\npolicy = \"teleport\"").field,
        "evader.policy"
    );
    assert_eq!(err("[payoff]\nsigma = -1.0").field, "payoff.sigma");
    assert_eq!(err("[world]\nwidht = 3").field, "world.widht");
    assert_eq!(err("[world]\nwidth = -3").field, "world.width");
    assert_eq!(
        err("[world]\nobstacles = [[200, 1]]").field,
        "world.obstacles[0]"
    );
    assert_eq!(
        err("[pursuer.qlearning]\ndiscount = 1.0").field,
        "pursuer.qlearning.discount"
    );
    assert_eq!(err("[organizer]\nlife = 0").field, "organizer.life");
    let e = err("[world]\nwidth = 0");
    assert!(
        e.to_string().starts_with("invalid scenario: `world.width`"),
        "{e}"
    );
    assert!(!e.to_string().contains('\n'));
    assert_eq!(err("not toml at all = = =").field, "file");
}

#[test]
fn names_parse() {
    assert_eq!("sofm+agrmf".parse::<Case>().unwrap(), Case::SofmAgrmf);
    assert_eq!("KMEAN+AGRMF".parse::<Case>().unwrap(), Case::KmeansAgrmf);
    assert!("X".parse::<Case>().is_err());
    assert_eq!("flee".parse::<EvaderPolicy>().unwrap(), EvaderPolicy::Flee);
    assert!("fly".parse::<EvaderPolicy>().is_err());
}

#[test]
fn resolve_applies_overrides_and_words_errors_in_one_line() {
    let paper = Scenario::resolve(None, None, None).unwrap();
    assert_eq!(paper, Scenario::paper());
    let s = Scenario::resolve(None, Some("AGRMF"), Some(9)).unwrap();
    assert_eq!((s.organizer.case, s.seed), (Case::Agrmf, 9));

    let e = Scenario::resolve(None, Some("nope"), None).unwrap_err();
    assert!(e.starts_with("--case: "), "{e}");

    let missing = std::path::Path::new("/nonexistent/scenario.toml");
    let e = Scenario::resolve(Some(missing), None, None).unwrap_err();
    assert!(
        e.starts_with("cannot read /nonexistent/scenario.toml"),
        "{e}"
    );

    let dir = std::env::temp_dir().join(format!("scenario-resolve-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[world]\nwidth = 0\n").unwrap();
    let e = Scenario::resolve(Some(&bad), None, None).unwrap_err();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(e.starts_with(&format!("{}: ", bad.display())), "{e}");
    assert!(e.contains("world.width"), "{e}");
    assert!(!e.contains('\n'));
}

#[test]
fn learning_policy_parses_and_its_keys_are_checked() {
    assert_eq!(
        "learning".parse::<EvaderPolicy>().unwrap(),
        EvaderPolicy::Learning
    );
    assert!(EvaderPolicy::ALL.contains(&EvaderPolicy::Learning));
    assert_eq!(EvaderPolicy::Learning.name(), "learning");
    let unknown = "fly".parse::<EvaderPolicy>().unwrap_err();
    assert!(unknown.contains("learning"), "{unknown}");

    let s = Scenario::from_toml(
        "[evader]\npolicy = \"learning\"\n[evader.learning]\nradius = 5\nsigma = 1.5",
    )
    .unwrap();
    assert_eq!(s.evader.policy, EvaderPolicy::Learning);
    assert_eq!(
        (s.evader.learning.radius, s.evader.learning.sigma),
        (5, 1.5)
    );
    assert_eq!(
        s.evader.learning.discount, 0.8,
        "unnamed keys keep defaults"
    );
    assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);

    for (text, field) in [
        ("radius = 0", "evader.learning.radius"),
        ("radius = 65", "evader.learning.radius"),
        ("sigma = 0.0", "evader.learning.sigma"),
        ("sigma = 0.05", "evader.learning.sigma"),
        ("sigma = -2.0", "evader.learning.sigma"),
        ("sigma = inf", "evader.learning.sigma"),
        ("sigma = nan", "evader.learning.sigma"),
        ("discount = 0.0", "evader.learning.discount"),
        ("discount = 1.0", "evader.learning.discount"),
        ("discount = nan", "evader.learning.discount"),
        ("max_sweeps = 0", "evader.learning.max_sweeps"),
        ("radious = 3", "evader.learning.radious"),
    ] {
        let e = err(&format!("[evader.learning]\n{text}"));
        assert_eq!(e.field, field, "{text}: {e}");
        assert!(e.to_string().contains(field), "{e}");
    }
}

#[test]
fn turn_rules_parse_and_name_their_field() {
    let s = Scenario::from_toml(
        "[world]\nturn_order = \"evaders_first\"\nfollow = true\ncapture_check = \"after_each_phase\"",
    )
    .unwrap();
    assert_eq!(s.world.turn_order, TurnOrder::EvadersFirst);
    assert!(s.world.follow);
    assert_eq!(s.world.capture_check, CaptureCheck::AfterEachPhase);
    assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
    let p = Scenario::paper();
    assert_eq!(p.world.turn_order, TurnOrder::Simultaneous);
    assert!(!p.world.follow);
    assert_eq!(p.world.capture_check, CaptureCheck::EndOfIteration);
    assert_eq!(p, Scenario::default(), "paper.toml spells out the defaults");
    for (text, field) in [
        ("[world]\nturn_order = \"round_robin\"", "world.turn_order"),
        ("[world]\nfollow = \"yes\"", "world.follow"),
        ("[world]\ncapture_check = \"never\"", "world.capture_check"),
    ] {
        let e = err(text);
        assert_eq!(e.field, field, "{text}: {e}");
        assert!(!e.to_string().contains('\n'), "{e}");
    }
}

#[test]
fn evader_placement_parses_and_names_its_field() {
    let s = Scenario::from_toml(
        "[agents]\nevader_placement = \"clustered\"\nevader_clusters = 2\ncluster_spread = 1.5",
    )
    .unwrap();
    assert_eq!(s.agents.evader_placement, EvaderPlacement::Clustered);
    assert_eq!(
        (s.agents.evader_clusters, s.agents.cluster_spread),
        (2, 1.5)
    );
    assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
    assert_eq!(
        Scenario::paper().agents.evader_placement,
        EvaderPlacement::Uniform
    );
    for (text, field) in [
        (
            "[agents]\nevader_placement = \"grid\"",
            "agents.evader_placement",
        ),
        ("[agents]\nevader_clusters = 0", "agents.evader_clusters"),
        ("[agents]\nevader_clusters = -1", "agents.evader_clusters"),
        ("[agents]\ncluster_spread = 0.0", "agents.cluster_spread"),
        ("[agents]\ncluster_spread = -2.0", "agents.cluster_spread"),
        ("[agents]\ncluster_spread = nan", "agents.cluster_spread"),
        ("[agents]\ncluster_spread = inf", "agents.cluster_spread"),
        (
            "[agents]\nevaders = 1\nevader_cells = [[1, 1]]\nevader_placement = \"clustered\"",
            "agents.evader_placement",
        ),
    ] {
        let e = err(text);
        assert_eq!(e.field, field, "{text}: {e}");
        assert!(!e.to_string().contains('\n'), "{e}");
    }
}

#[test]
fn huge_lattices_and_vanishing_widths_are_refused_naming_the_key() {
    // 65536 × 65536 wrapped to 0 in u32 and passed; 4294967295² overflowed.
    for text in [
        "[organizer.sofm]\nrows = 65536\ncols = 65536",
        "[organizer.sofm]\nrows = 4294967295\ncols = 4294967295",
    ] {
        let e = err(text);
        assert_eq!(e.field, "organizer.sofm.rows", "{text}: {e}");
    }
    // 2σ² underflows to 0 at the first four, which made every payoff map NaN; it overflows at
    // the next two, and the window margin ⌈3σ⌉ + 1 left u32 from 1.5e9 on.
    for sigma in [
        "1e-170", "0.0", "-1.0", "0.001", "1e300", "1e155", "2e9", "10000.5", "nan", "inf",
    ] {
        let e = err(&format!("[payoff]\nsigma = {sigma}"));
        assert_eq!(e.field, "payoff.sigma", "{sigma}: {e}");
        assert!(!e.to_string().contains('\n'), "{e}");
        let e = err(&format!("[evader.learning]\nsigma = {sigma}"));
        assert_eq!(e.field, "evader.learning.sigma", "{sigma}: {e}");
    }
    for sigma in ["0.01", "1.0", "10000.0"] {
        let s = Scenario::from_toml(&format!("[payoff]\nsigma = {sigma}")).unwrap();
        let two_s2 = 2.0 * s.payoff.sigma * s.payoff.sigma;
        assert!(two_s2.is_normal() && two_s2 > 0.0, "{sigma}");
        assert!(s.payoff.margin() > 0);
    }
    assert!(Scenario::from_toml("[evader.learning]\nsigma = 10000.0").is_ok());
}

#[test]
fn a_cell_is_exactly_two_numbers() {
    for (text, field) in [
        ("[world]\nobstacles = [[1, 2, 3, 4, 5]]", "world.obstacles"),
        ("[world]\nobstacles = [[1]]", "world.obstacles"),
        (
            "[agents]\npursuers = 2\npursuer_cells = [[0, 0, 99], [5, 5]]",
            "agents.pursuer_cells",
        ),
        (
            "[agents]\npursuers = 2\npursuer_cells = [[0, 0], [5, 5, \"x\"]]",
            "agents.pursuer_cells",
        ),
        (
            "[agents]\nevaders = 1\nevader_cells = [[3, 3, 3]]",
            "agents.evader_cells",
        ),
    ] {
        let e = err(text);
        assert!(e.field.starts_with(field), "{text}: {e}");
        assert!(!e.to_string().contains('\n'), "{e}");
    }
    let s = Scenario::from_toml(
        "[world]\nobstacles = [[1, 2]]\n[agents]\npursuers = 1\npursuer_cells = [[0, 0]]",
    )
    .unwrap();
    assert_eq!(s.world.obstacles, vec![[1, 2]]);
    assert_eq!(s.agents.pursuer_cells, Some(vec![[0, 0]]));
    assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
}

#[test]
fn syntax_errors_name_the_key_and_the_line() {
    // An unquoted string on line 3 and a number too large for any integer.
    let e = err("name = \"x\"\n[organizer]\ncase = SOFM\n");
    assert_eq!(e.field, "organizer.case", "{e}");
    assert!(e.message.contains("line 3"), "{e}");
    let e = err("[world]\nwidth = 9223372036854775808\n");
    assert_eq!(e.field, "world.width", "{e}");
    assert!(e.message.contains("line 2"), "{e}");
    assert!(!e.to_string().contains('\n'), "{e}");
    // A type error keeps serde's path and gains the position.
    let e = err("[world]\nheight = \"tall\"\n");
    assert_eq!(e.field, "world.height", "{e}");
    assert!(e.message.contains("line 2"), "{e}");
}
