//! The `--ros-args` part of a command line, as `ros2 run` and launch files pass it. ros2-client
//! reads none of it, so every node binary strips it here before its own flag parser runs: the
//! binary's parser then sees only its own flags, and a node started by ROS tooling behaves the
//! way the tooling expects (namespace, node name, topic remaps, parameters, log level).
//!
//! Grammar (as rcl): `--ros-args` opens a section that runs to a lone `--` or to the end of the
//! line; there may be several sections. Inside a section:
//! `-r`/`--remap [node:]from:=to` (with the special names `__ns` and `__node`/`__name`),
//! `-p`/`--param [node:]name:=value`, `--params-file FILE`, `--log-level [logger:=]LEVEL`,
//! `--enable-`/`--disable-rosout-logs`, `--enable-`/`--disable-stdout-logs`,
//! `--enable-`/`--disable-external-lib-logs`, and `-e`/`--enclave NAME` (the DDS Security
//! enclave, used with `ROS_SECURITY_ENABLE=true`: `crate::security`).

use std::ffi::OsString;
use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

/// A malformed `--ros-args` section. One line, meant for stderr next to exit status 2.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RosArgsError {
    #[error("invalid --ros-args: `{flag}` needs a value")]
    MissingValue { flag: String },
    #[error("invalid --ros-args: unknown ROS argument `{0}`")]
    UnknownFlag(String),
    #[error("invalid --ros-args: `{flag} {value}`: {why}")]
    BadValue {
        flag: String,
        value: String,
        why: String,
    },
    #[error("invalid --ros-args: an argument is not valid UTF-8")]
    NotUtf8,
}

/// A log severity as ROS names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    Debug,
    Info,
    Warn,
    Error,
    Fatal,
}

impl FromStr for LogLevel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "debug" => Ok(LogLevel::Debug),
            "info" => Ok(LogLevel::Info),
            "warn" | "warning" => Ok(LogLevel::Warn),
            "error" => Ok(LogLevel::Error),
            "fatal" => Ok(LogLevel::Fatal),
            _ => Err(format!(
                "unknown log level `{s}` (expected debug, info, warn, error or fatal)"
            )),
        }
    }
}

impl fmt::Display for LogLevel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LogLevel::Debug => "debug",
            LogLevel::Info => "info",
            LogLevel::Warn => "warn",
            LogLevel::Error => "error",
            LogLevel::Fatal => "fatal",
        })
    }
}

/// `[node:]from:=to`. `from` is `__ns` or `__node` for the namespace and node-name rules.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Applies only to the node of this name, when given.
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

/// `[node:]name:=value`, the value still as text (YAML, parsed by `params`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamArg {
    pub node: Option<String>,
    pub name: String,
    pub value: String,
}

/// `--log-level [logger:=]LEVEL`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogLevelArg {
    pub logger: Option<String>,
    pub level: LogLevel,
}

/// Everything found in the `--ros-args` sections, in command-line order.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RosArgs {
    pub remaps: Vec<Remap>,
    pub params: Vec<ParamArg>,
    pub params_files: Vec<PathBuf>,
    pub log_levels: Vec<LogLevelArg>,
    pub rosout_logs: Option<bool>,
    pub stdout_logs: Option<bool>,
    pub external_lib_logs: Option<bool>,
    pub enclave: Option<String>,
}

/// The rules that concern one node, with `__ns`/`__node` taken out of the remaps.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeArgs {
    pub namespace: String,
    pub node_name: String,
    /// Topic remaps (`from`, `to`) in command-line order, still unresolved.
    pub remaps: Vec<(String, String)>,
}

impl RosArgs {
    /// The namespace, node name and topic remaps of the node whose built-in name is
    /// `default_name`; rules prefixed with another node's name are left out.
    pub fn for_node(&self, default_name: &str) -> NodeArgs {
        let mine = |node: &Option<String>| node.as_deref().is_none_or(|n| n == default_name);
        let mut out = NodeArgs {
            namespace: "/".to_string(),
            node_name: default_name.to_string(),
            remaps: Vec::new(),
        };
        for r in self.remaps.iter().filter(|r| mine(&r.node)) {
            match r.from.as_str() {
                "__ns" => out.namespace = normalize_namespace(&r.to),
                "__node" | "__name" => out.node_name = r.to.clone(),
                _ => out.remaps.push((r.from.clone(), r.to.clone())),
            }
        }
        out
    }

    /// The `-p` arguments for a node known by any of `names` (built-in and final name).
    pub fn params_for<'a>(&'a self, names: &'a [&'a str]) -> impl Iterator<Item = &'a ParamArg> {
        self.params
            .iter()
            .filter(move |p| p.node.as_deref().is_none_or(|n| names.contains(&n)))
    }
}

/// `__ns:=x` means `/x`, as in rcl; trailing slashes are dropped.
fn normalize_namespace(ns: &str) -> String {
    let trimmed = ns.trim_end_matches('/');
    if trimmed.is_empty() {
        "/".to_string()
    } else if trimmed.starts_with('/') {
        trimmed.to_string()
    } else {
        format!("/{trimmed}")
    }
}

/// Splits a command line (program name first) into the arguments meant for the program and
/// the ROS arguments.
pub fn split_ros_args<I>(args: I) -> Result<(Vec<OsString>, RosArgs), RosArgsError>
where
    I: IntoIterator<Item = OsString>,
{
    let mut own = Vec::new();
    let mut ros = RosArgs::default();
    let mut it = args.into_iter();
    while let Some(arg) = it.next() {
        if arg != "--ros-args" {
            own.push(arg);
            continue;
        }
        parse_section(&mut it, &mut ros)?;
    }
    Ok((own, ros))
}

fn next_arg(it: &mut dyn Iterator<Item = OsString>) -> Result<Option<String>, RosArgsError> {
    match it.next() {
        None => Ok(None),
        Some(a) => a.into_string().map(Some).map_err(|_| RosArgsError::NotUtf8),
    }
}

/// The value that must follow `flag`.
fn flag_value(flag: &str, it: &mut dyn Iterator<Item = OsString>) -> Result<String, RosArgsError> {
    next_arg(it)?.ok_or_else(|| RosArgsError::MissingValue {
        flag: flag.to_string(),
    })
}

fn parse_section(
    it: &mut dyn Iterator<Item = OsString>,
    ros: &mut RosArgs,
) -> Result<(), RosArgsError> {
    while let Some(flag) = next_arg(it)? {
        let value = |it: &mut dyn Iterator<Item = OsString>| flag_value(&flag, it);
        match flag.as_str() {
            "--" => return Ok(()),
            "--ros-args" => {}
            "-r" | "--remap" => {
                let v = value(it)?;
                ros.remaps.push(parse_remap(&flag, &v)?);
            }
            "-p" | "--param" => {
                let v = value(it)?;
                let (node, name, val) = parse_assignment(&flag, &v)?;
                check_param_name(&flag, &v, &name)?;
                ros.params.push(ParamArg {
                    node,
                    name,
                    value: val,
                });
            }
            "--params-file" => {
                let v = value(it)?;
                if v.is_empty() {
                    return Err(RosArgsError::MissingValue { flag });
                }
                ros.params_files.push(PathBuf::from(v));
            }
            "--log-level" => {
                let v = value(it)?;
                ros.log_levels.push(parse_log_level(&flag, &v)?);
            }
            "-e" | "--enclave" => {
                let v = value(it)?;
                ros.enclave = Some(v);
            }
            "--enable-rosout-logs" => ros.rosout_logs = Some(true),
            "--disable-rosout-logs" => ros.rosout_logs = Some(false),
            "--enable-stdout-logs" => ros.stdout_logs = Some(true),
            "--disable-stdout-logs" => ros.stdout_logs = Some(false),
            "--enable-external-lib-logs" => ros.external_lib_logs = Some(true),
            "--disable-external-lib-logs" => ros.external_lib_logs = Some(false),
            other => return Err(RosArgsError::UnknownFlag(other.to_string())),
        }
    }
    Ok(())
}

/// `[node:]lhs:=rhs` → (node, lhs, rhs). Splits at the first `:=`; ROS names never contain
/// `:`, so a `:` left of it separates the node prefix.
fn parse_assignment(
    flag: &str,
    text: &str,
) -> Result<(Option<String>, String, String), RosArgsError> {
    let bad = |why: &str| RosArgsError::BadValue {
        flag: flag.to_string(),
        value: text.to_string(),
        why: why.to_string(),
    };
    let (lhs, rhs) = text
        .split_once(":=")
        .ok_or_else(|| bad("expected NAME:=VALUE"))?;
    let (node, name) = match lhs.split_once(':') {
        Some((node, name)) => {
            if !is_base_name(node) {
                return Err(bad("the node prefix is not a valid node name"));
            }
            (Some(node.to_string()), name)
        }
        None => (None, lhs),
    };
    if name.is_empty() {
        return Err(bad("the name left of `:=` is empty"));
    }
    Ok((node, name.to_string(), rhs.to_string()))
}

fn parse_remap(flag: &str, text: &str) -> Result<Remap, RosArgsError> {
    let (node, from, to) = parse_assignment(flag, text)?;
    let bad = |why: String| RosArgsError::BadValue {
        flag: flag.to_string(),
        value: text.to_string(),
        why,
    };
    match from.as_str() {
        "__ns" => {
            let ns = normalize_namespace(&to);
            if ns != "/" && !ns[1..].split('/').all(is_token) {
                return Err(bad(format!("`{to}` is not a valid namespace")));
            }
        }
        "__node" | "__name" => {
            if !is_base_name(&to) {
                return Err(bad(format!("`{to}` is not a valid node name")));
            }
        }
        _ => {
            for side in [&from, &to] {
                if !is_topic_name(side) {
                    return Err(bad(format!("`{side}` is not a valid topic name")));
                }
            }
        }
    }
    Ok(Remap { node, from, to })
}

fn parse_log_level(flag: &str, text: &str) -> Result<LogLevelArg, RosArgsError> {
    let bad = |why: String| RosArgsError::BadValue {
        flag: flag.to_string(),
        value: text.to_string(),
        why,
    };
    let (logger, level) = match text.split_once(":=") {
        Some((logger, level)) => {
            if logger.is_empty() {
                return Err(bad("the logger name left of `:=` is empty".into()));
            }
            (Some(logger.to_string()), level)
        }
        None => (None, text),
    };
    let level = level.parse().map_err(bad)?;
    Ok(LogLevelArg { logger, level })
}

fn check_param_name(flag: &str, text: &str, name: &str) -> Result<(), RosArgsError> {
    let ok = name.split('.').all(|part| {
        !part.is_empty() && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    });
    if ok {
        Ok(())
    } else {
        Err(RosArgsError::BadValue {
            flag: flag.to_string(),
            value: text.to_string(),
            why: format!("`{name}` is not a valid parameter name"),
        })
    }
}

/// A node base name: letters, digits and `_`, not starting with a digit.
pub(crate) fn is_base_name(s: &str) -> bool {
    s.chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// One token of a topic name or namespace.
fn is_token(s: &str) -> bool {
    is_base_name(s) && !s.contains("__")
}

/// A topic name as a remap rule may spell it: absolute, relative or `~`-private.
fn is_topic_name(s: &str) -> bool {
    let rest = if s == "~" {
        return true;
    } else if let Some(r) = s.strip_prefix("~/") {
        r
    } else if let Some(r) = s.strip_prefix('/') {
        r
    } else {
        s
    };
    !rest.is_empty() && rest.split('/').all(is_token)
}

#[cfg(test)]
mod tests;
