//! Topic names as ROS resolves them: a relative name lives under the node's namespace, `~` is
//! the node's private namespace, and remap rules are matched on the fully qualified name (both
//! sides resolved the same way), first matching rule wins. The result is always absolute, so
//! ros2-client adds nothing to it.

use crate::ros_args::NodeArgs;

/// A name that cannot be resolved (bad characters, empty tokens).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid name `{name}`: {why}")]
pub struct NameError {
    pub name: String,
    pub why: String,
}

/// The fully qualified form of `name` for a node `node` in namespace `namespace`.
pub fn resolve(name: &str, namespace: &str, node: &str) -> Result<String, NameError> {
    let bad = |why: &str| NameError {
        name: name.to_string(),
        why: why.to_string(),
    };
    let base = namespace.trim_end_matches('/');
    let full = if name.starts_with('/') {
        name.to_string()
    } else if name == "~" {
        format!("{base}/{node}")
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{base}/{node}/{rest}")
    } else if name.starts_with('~') {
        return Err(bad("`~` must be followed by `/`"));
    } else {
        format!("{base}/{name}")
    };
    let tokens = &full[1..];
    if tokens.is_empty() {
        return Err(bad("empty name"));
    }
    for t in tokens.split('/') {
        if t.is_empty() {
            return Err(bad("empty token (repeated or trailing `/`)"));
        }
        if !crate::ros_args::is_base_name(t) || t.contains("__") {
            return Err(bad(&format!(
                "token `{t}` must be letters, digits and single underscores, not starting with a digit"
            )));
        }
    }
    Ok(full)
}

/// The remap rules of one node, resolved once.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Remapper {
    rules: Vec<(String, String)>,
}

impl Remapper {
    pub fn new(args: &NodeArgs) -> Result<Self, NameError> {
        let rules = args
            .remaps
            .iter()
            .map(|(from, to)| {
                Ok((
                    resolve(from, &args.namespace, &args.node_name)?,
                    resolve(to, &args.namespace, &args.node_name)?,
                ))
            })
            .collect::<Result<_, NameError>>()?;
        Ok(Self { rules })
    }

    /// The name a fully qualified topic name is remapped to (itself when no rule matches).
    pub fn apply<'a>(&'a self, fqn: &'a str) -> &'a str {
        self.rules
            .iter()
            .find(|(from, _)| from == fqn)
            .map_or(fqn, |(_, to)| to.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(ns: &str, remaps: &[(&str, &str)]) -> NodeArgs {
        NodeArgs {
            namespace: ns.into(),
            node_name: "pursuer_0".into(),
            remaps: remaps
                .iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect(),
        }
    }

    #[test]
    fn relative_names_live_under_the_namespace() {
        assert_eq!(
            resolve("pursuit/moves", "/", "n").unwrap(),
            "/pursuit/moves"
        );
        assert_eq!(
            resolve("pursuit/moves", "/a/b", "n").unwrap(),
            "/a/b/pursuit/moves"
        );
        assert_eq!(resolve("/x/y", "/a", "n").unwrap(), "/x/y");
        assert_eq!(resolve("~/log", "/a", "n").unwrap(), "/a/n/log");
        assert_eq!(resolve("~", "/", "n").unwrap(), "/n");
    }

    #[test]
    fn bad_names_are_errors() {
        for bad in ["", "/", "a//b", "a/", "1a", "a__b", "~x", "a-b"] {
            assert!(resolve(bad, "/", "n").is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn remaps_match_on_the_resolved_name() {
        let r = Remapper::new(&args(
            "/ns",
            &[("pursuit/moves", "/other/moves"), ("/ns/a", "b")],
        ))
        .unwrap();
        assert_eq!(r.apply("/ns/pursuit/moves"), "/other/moves");
        assert_eq!(r.apply("/ns/a"), "/ns/b");
        assert_eq!(r.apply("/pursuit/moves"), "/pursuit/moves");
    }

    #[test]
    fn first_matching_rule_wins() {
        let r = Remapper::new(&args("/", &[("a", "b"), ("a", "c")])).unwrap();
        assert_eq!(r.apply("/a"), "/b");
    }
}
