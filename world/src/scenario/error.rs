use std::fmt;

/// A scenario that cannot be used, with the dotted path of the offending field
/// (`world.width`, `organizer.case`). Its `Display` is one line, meant for stderr.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioError {
    pub field: String,
    pub message: String,
}

impl ScenarioError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }

    /// A parse or type error of `text`: the field is the dotted path serde reached or, when
    /// the TOML reader failed before reaching a field (a syntax error, a number too large for
    /// any type), the key on the offending line under its `[section]`; the message ends with
    /// the line and column.
    pub(crate) fn from_serde(e: serde_path_to_error::Error<toml::de::Error>, text: &str) -> Self {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let mut message = inner.message().trim().replace('\n', " ");
        let at = inner.span().map(|span| line_and_column(text, span.start));
        let field = if path.is_empty() || path == "." {
            at.and_then(|(line, _)| key_on_line(text, line))
                .unwrap_or_else(|| "file".to_string())
        } else {
            path
        };
        if let Some((line, column)) = at {
            message.push_str(&format!(" (line {line}, column {column})"));
        }
        Self { field, message }
    }
}

/// 1-based line and column (in characters) of byte `offset` in `text`.
fn line_and_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The dotted name of the key assigned on 1-based `line` (`world.width` for `width = …`
/// under `[world]`), if that line is an assignment.
fn key_on_line(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let own = lines.get(line.checked_sub(1)?)?;
    let (key, _) = own.split_once('=')?;
    let key = key.trim().trim_matches('"');
    let bare = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
    if key.is_empty() || !key.chars().all(bare) {
        return None;
    }
    let section = lines[..line - 1]
        .iter()
        .rev()
        .map(|l| l.trim())
        .find(|l| l.starts_with('[') && !l.starts_with("[["))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    Some(match section {
        Some(section) if !section.is_empty() => format!("{section}.{key}"),
        _ => key.to_string(),
    })
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid scenario: `{}`: {}", self.field, self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// Shorthand for range checks: `check(cond, "world.width", || format!(...))`.
pub(crate) fn check(
    ok: bool,
    field: &str,
    message: impl FnOnce() -> String,
) -> Result<(), ScenarioError> {
    if ok {
        Ok(())
    } else {
        Err(ScenarioError::new(field, message()))
    }
}
