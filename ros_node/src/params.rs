//! Parameters: what a node declares (and serves through the ROS 2 parameter services), and the
//! values that `--params-file` and `-p` supply for it. Values are YAML as in rcl, so `-p seed:=7`
//! is an integer, `-p case:=AGRMF` a string and `-p xs:=[1, 2]` an integer array.
//!
//! Precedence, lowest first: the node's own default, params files in command-line order (in a
//! file, later matching sections win), `-p` in command-line order, and an explicit flag of the
//! binary. The declared values are fixed for the episode: the nodes are deterministic functions
//! of their inputs, so `ros2 param set` is refused rather than silently ignored.

use crate::ros_args::RosArgs;
use ros2_client::ParameterValue;
use std::collections::BTreeMap;
use std::path::Path;
use yaml_rust2::{Yaml, YamlLoader};

/// A parameter value or file that cannot be used. One line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParamError {
    #[error("params file {path}: {why}")]
    File { path: String, why: String },
    #[error("parameter `{name}`: {why}")]
    Value { name: String, why: String },
}

/// Parses the text of one `-p` value.
pub fn parse_value(name: &str, text: &str) -> Result<ParameterValue, ParamError> {
    let bad = |why: String| ParamError::Value {
        name: name.to_string(),
        why,
    };
    if text.trim().is_empty() {
        return Ok(ParameterValue::String(String::new()));
    }
    let docs = YamlLoader::load_from_str(text).map_err(|e| bad(format!("not YAML: {e}")))?;
    match docs.as_slice() {
        [doc] => from_yaml(doc).map_err(bad),
        _ => Err(bad("expected a single value".into())),
    }
}

fn scalar(y: &Yaml) -> Result<ParameterValue, String> {
    Ok(match y {
        Yaml::Boolean(b) => ParameterValue::Boolean(*b),
        Yaml::Integer(i) => ParameterValue::Integer(*i),
        Yaml::Real(r) => {
            ParameterValue::Double(y.as_f64().ok_or_else(|| format!("`{r}` is not a number"))?)
        }
        Yaml::String(s) => ParameterValue::String(s.clone()),
        Yaml::Null => return Err("null is not a parameter value".into()),
        Yaml::Array(_) | Yaml::Hash(_) => return Err("nested arrays are not supported".into()),
        Yaml::Alias(_) | Yaml::BadValue => return Err("unsupported YAML value".into()),
    })
}

/// A YAML value as a ROS parameter value: scalars, and arrays whose items are all of one type
/// (integers and doubles mixed become doubles, as in rcl).
fn from_yaml(y: &Yaml) -> Result<ParameterValue, String> {
    let Yaml::Array(items) = y else {
        if let Yaml::Hash(_) = y {
            return Err("a mapping is not a parameter value".into());
        }
        return scalar(y);
    };
    let values = items.iter().map(scalar).collect::<Result<Vec<_>, _>>()?;
    let all = |pred: fn(&ParameterValue) -> bool| values.iter().all(pred);
    Ok(if values.is_empty() {
        ParameterValue::StringArray(Vec::new())
    } else if all(|v| matches!(v, ParameterValue::Boolean(_))) {
        ParameterValue::BooleanArray(
            values
                .iter()
                .filter_map(|v| match v {
                    ParameterValue::Boolean(b) => Some(*b),
                    _ => None,
                })
                .collect(),
        )
    } else if all(|v| matches!(v, ParameterValue::Integer(_))) {
        ParameterValue::IntegerArray(
            values
                .iter()
                .filter_map(|v| match v {
                    ParameterValue::Integer(i) => Some(*i),
                    _ => None,
                })
                .collect(),
        )
    } else if all(|v| matches!(v, ParameterValue::Integer(_) | ParameterValue::Double(_))) {
        ParameterValue::DoubleArray(
            values
                .iter()
                .filter_map(|v| match v {
                    ParameterValue::Integer(i) => Some(*i as f64),
                    ParameterValue::Double(d) => Some(*d),
                    _ => None,
                })
                .collect(),
        )
    } else if all(|v| matches!(v, ParameterValue::String(_))) {
        ParameterValue::StringArray(
            values
                .iter()
                .filter_map(|v| match v {
                    ParameterValue::String(s) => Some(s.clone()),
                    _ => None,
                })
                .collect(),
        )
    } else {
        return Err("array items must all have the same type".into());
    })
}

/// Whether a params-file section key (`node`, `/ns/node`, `/**`, `/ns/*`, …) selects the node
/// whose fully qualified name is `fqn`. `*` matches one name token, `**` any number of them.
pub fn section_matches(key: &str, fqn: &str) -> bool {
    let key = key.strip_prefix('/').unwrap_or(key);
    let fqn = fqn.strip_prefix('/').unwrap_or(fqn);
    let pattern: Vec<&str> = key.split('/').collect();
    let name: Vec<&str> = fqn.split('/').collect();
    // As in rcl, a bare `node` means `/node`; `/**/node` is the way to say "any namespace".
    glob(&pattern, &name)
}

fn glob(pattern: &[&str], name: &[&str]) -> bool {
    match pattern.split_first() {
        None => name.is_empty(),
        Some((&"**", rest)) => (0..=name.len()).any(|skip| glob(rest, &name[skip..])),
        Some((p, rest)) => match name.split_first() {
            Some((n, name_rest)) => (*p == "*" || p == n) && glob(rest, name_rest),
            None => false,
        },
    }
}

/// Flattens `ros__parameters` (nested mappings join their keys with `.`).
fn flatten(
    prefix: &str,
    y: &Yaml,
    out: &mut Vec<(String, ParameterValue)>,
) -> Result<(), ParamError> {
    let Yaml::Hash(map) = y else {
        return Err(ParamError::Value {
            name: prefix.to_string(),
            why: "ros__parameters must be a mapping".into(),
        });
    };
    for (k, v) in map {
        let key = match k {
            Yaml::String(s) => s.clone(),
            Yaml::Integer(i) => i.to_string(),
            Yaml::Boolean(b) => b.to_string(),
            _ => {
                return Err(ParamError::Value {
                    name: prefix.to_string(),
                    why: "parameter names must be strings".into(),
                })
            }
        };
        let name = if prefix.is_empty() {
            key
        } else {
            format!("{prefix}.{key}")
        };
        if let Yaml::Hash(_) = v {
            flatten(&name, v, out)?;
        } else {
            let value = from_yaml(v).map_err(|why| ParamError::Value {
                name: name.clone(),
                why,
            })?;
            out.push((name, value));
        }
    }
    Ok(())
}

/// The parameters a params file gives the node `fqn`, in file order, plus whether each came
/// from a section naming the node itself (rather than a wildcard).
pub fn parse_params_file(
    text: &str,
    path: &str,
    fqn: &str,
) -> Result<Vec<(String, ParameterValue, bool)>, ParamError> {
    let file_err = |why: String| ParamError::File {
        path: path.to_string(),
        why,
    };
    let docs = YamlLoader::load_from_str(text).map_err(|e| file_err(e.to_string()))?;
    let mut out = Vec::new();
    for doc in &docs {
        let Yaml::Hash(sections) = doc else {
            if matches!(doc, Yaml::Null) {
                continue;
            }
            return Err(file_err(
                "expected `node_name: {ros__parameters: {...}}`".into(),
            ));
        };
        for (key, body) in sections {
            let Yaml::String(key) = key else {
                return Err(file_err("node names must be strings".into()));
            };
            if !section_matches(key, fqn) {
                continue;
            }
            let specific = !key.contains('*');
            let params = &body["ros__parameters"];
            if params.is_badvalue() {
                return Err(file_err(format!("section `{key}` has no ros__parameters")));
            }
            if matches!(params, Yaml::Null) {
                continue;
            }
            let mut flat = Vec::new();
            flatten("", params, &mut flat).map_err(|e| file_err(e.to_string()))?;
            out.extend(flat.into_iter().map(|(n, v)| (n, v, specific)));
        }
    }
    Ok(out)
}

/// One supplied value and where it came from (for messages).
#[derive(Debug, Clone, PartialEq)]
pub struct Supplied {
    pub value: ParameterValue,
    pub source: String,
    /// Whether it names this node (a `-p` or a node's own section), so an unknown name is
    /// worth a warning; wildcard sections shared by every node are not.
    pub specific: bool,
}

/// The parameter values supplied on the command line for one node.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    values: BTreeMap<String, Supplied>,
}

impl Overrides {
    /// Reads the params files and `-p` arguments that apply to the node `fqn` (also known by
    /// `names`: its built-in and final base names).
    pub fn collect(ros: &RosArgs, fqn: &str, names: &[&str]) -> Result<Self, ParamError> {
        let mut out = Overrides::default();
        for path in &ros.params_files {
            let shown = path.display().to_string();
            let text = read_file(path)?;
            for (name, value, specific) in parse_params_file(&text, &shown, fqn)? {
                out.values.insert(
                    name,
                    Supplied {
                        value,
                        source: format!("params file {shown}"),
                        specific,
                    },
                );
            }
        }
        for p in ros.params_for(names) {
            let value = parse_value(&p.name, &p.value)?;
            out.values.insert(
                p.name.clone(),
                Supplied {
                    value,
                    source: "-p".into(),
                    specific: true,
                },
            );
        }
        Ok(out)
    }

    pub fn get(&self, name: &str) -> Option<&ParameterValue> {
        self.values.get(name).map(|s| &s.value)
    }

    pub fn iter(&self) -> impl Iterator<Item = (&String, &Supplied)> {
        self.values.iter()
    }

    pub fn insert(&mut self, name: &str, value: ParameterValue) {
        self.values.insert(
            name.to_string(),
            Supplied {
                value,
                source: "-p".into(),
                specific: true,
            },
        );
    }

    /// A supplied string parameter, if any.
    pub fn string(&self, name: &str) -> Result<Option<String>, ParamError> {
        match self.get(name) {
            None => Ok(None),
            Some(ParameterValue::String(s)) => Ok(Some(s.clone())),
            Some(other) => Err(type_error(name, "a string", other)),
        }
    }

    /// A supplied non-negative integer parameter, if any (strings of digits are accepted, as
    /// a seed beyond i64 cannot be a ROS integer).
    pub fn unsigned(&self, name: &str) -> Result<Option<u64>, ParamError> {
        match self.get(name) {
            None => Ok(None),
            Some(ParameterValue::Integer(i)) if *i >= 0 => Ok(Some(*i as u64)),
            Some(ParameterValue::String(s)) if s.parse::<u64>().is_ok() => Ok(s.parse().ok()),
            Some(other) => Err(type_error(name, "a non-negative integer", other)),
        }
    }

    /// `use_sim_time`, every ROS 2 node's parameter: false unless supplied true.
    pub fn use_sim_time(&self) -> Result<bool, ParamError> {
        match self.get("use_sim_time") {
            None => Ok(false),
            Some(ParameterValue::Boolean(b)) => Ok(*b),
            Some(other) => Err(type_error("use_sim_time", "a boolean", other)),
        }
    }

    /// A supplied number parameter, if any (integers are accepted).
    pub fn number(&self, name: &str) -> Result<Option<f64>, ParamError> {
        match self.get(name) {
            None => Ok(None),
            Some(ParameterValue::Double(d)) => Ok(Some(*d)),
            Some(ParameterValue::Integer(i)) => Ok(Some(*i as f64)),
            Some(other) => Err(type_error(name, "a number", other)),
        }
    }
}

fn type_error(name: &str, wanted: &str, got: &ParameterValue) -> ParamError {
    ParamError::Value {
        name: name.to_string(),
        why: format!("must be {wanted} (got {got:?})"),
    }
}

fn read_file(path: &Path) -> Result<String, ParamError> {
    std::fs::read_to_string(path).map_err(|e| ParamError::File {
        path: path.display().to_string(),
        why: e.to_string(),
    })
}

/// The parameters one node declares, in declaration order, with what `ros2 param describe`
/// says of each. Every declared parameter is read-only: the values are fixed for the episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamTable {
    entries: Vec<(String, ParameterValue)>,
    descriptions: BTreeMap<String, String>,
}

impl ParamTable {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn set(&mut self, name: &str, value: ParameterValue) -> &mut Self {
        match self.entries.iter_mut().find(|(n, _)| n == name) {
            Some(slot) => slot.1 = value,
            None => self.entries.push((name.to_string(), value)),
        }
        self
    }

    pub fn int(&mut self, name: &str, value: i64) -> &mut Self {
        self.set(name, ParameterValue::Integer(value))
    }

    /// A u64 (seed): an integer while it fits ROS's i64, else its decimal text.
    pub fn unsigned(&mut self, name: &str, value: u64) -> &mut Self {
        match i64::try_from(value) {
            Ok(v) => self.int(name, v),
            Err(_) => self.string(name, &value.to_string()),
        }
    }

    pub fn double(&mut self, name: &str, value: f64) -> &mut Self {
        self.set(name, ParameterValue::Double(value))
    }

    pub fn string(&mut self, name: &str, value: &str) -> &mut Self {
        self.set(name, ParameterValue::String(value.to_string()))
    }

    pub fn boolean(&mut self, name: &str, value: bool) -> &mut Self {
        self.set(name, ParameterValue::Boolean(value))
    }

    pub fn get(&self, name: &str) -> Option<&ParameterValue> {
        self.entries.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }

    /// Sets the description of the declared parameter `name` (ignored for one not declared).
    pub fn describe(&mut self, name: &str, description: &str) -> &mut Self {
        if self.contains(name) {
            self.descriptions
                .insert(name.to_string(), description.to_string());
        }
        self
    }

    /// Describes every declared parameter that `catalogue` (`(name, description)`) names.
    pub fn describe_from(&mut self, catalogue: &[(&str, &str)]) -> &mut Self {
        for (name, description) in catalogue {
            self.describe(name, description);
        }
        self
    }

    /// The description of `name`, empty when it has none.
    pub fn description(&self, name: &str) -> &str {
        self.descriptions.get(name).map_or("", String::as_str)
    }

    /// Whether `name` may change while the node runs: never, for a declared parameter.
    pub fn read_only(&self, name: &str) -> bool {
        self.contains(name)
    }

    /// The declared parameters without a description.
    pub fn undescribed(&self) -> Vec<&str> {
        self.entries
            .iter()
            .map(|(n, _)| n.as_str())
            .filter(|n| self.description(n).is_empty())
            .collect()
    }

    pub fn contains(&self, name: &str) -> bool {
        self.get(name).is_some()
    }

    pub fn entries(&self) -> &[(String, ParameterValue)] {
        &self.entries
    }

    /// Supplied values that name no declared parameter: (name, source). Only those aimed at
    /// this node are returned; wildcard sections legitimately carry other nodes' parameters.
    pub fn unknown<'a>(&self, overrides: &'a Overrides) -> Vec<(&'a str, &'a str)> {
        overrides
            .iter()
            .filter(|(name, s)| s.specific && !self.contains(name) && *name != "use_sim_time")
            .map(|(name, s)| (name.as_str(), s.source.as_str()))
            .collect()
    }
}

#[cfg(test)]
mod tests;
