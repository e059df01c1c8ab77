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

    pub(crate) fn from_serde(e: serde_path_to_error::Error<toml::de::Error>) -> Self {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = inner.message().trim().replace('\n', " ");
        let field = if path.is_empty() || path == "." {
            "file".to_string()
        } else {
            path
        };
        Self { field, message }
    }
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
