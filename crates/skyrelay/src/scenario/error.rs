//! Errors of reading a scenario file.

use std::ops::Range;
use std::path::PathBuf;

/// Why a scenario file could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{}: cannot read the scenario file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file is not a valid scenario: `FILE:LINE:COL: message`.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column, in characters.
        column: usize,
        /// What is wrong and what was expected.
        message: String,
        /// The text of the offending line, for a caret display.
        source_line: String,
    },
    /// A `--set KEY=VALUE` gives a value the scenario cannot take.
    #[error("{}: --set {setting}: {message}", path.display())]
    Override {
        /// The scenario file it was applied to.
        path: PathBuf,
        /// The override, `KEY=VALUE`.
        setting: String,
        /// What is wrong and what was expected.
        message: String,
    },
}

impl ScenarioError {
    /// An error at byte `span` of `text`.
    pub(crate) fn at(path: &std::path::Path, text: &str, span: Range<usize>, message: impl Into<String>) -> Self {
        let offset = span.start.min(text.len());
        let before = &text[..floor_char_boundary(text, offset)];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[line_start..].chars().count() + 1;
        let source_line = text[line_start..].lines().next().unwrap_or("").to_string();
        ScenarioError::Invalid { path: path.to_path_buf(), line, column, message: message.into(), source_line }
    }
}

impl ScenarioError {
    /// An error at the `index`-th `[[target]]` table of scenario `text`
    /// (0-based; the file's start when it has none there).
    pub fn at_target(path: &std::path::Path, text: &str, index: usize, message: impl Into<String>) -> Self {
        Self::at(path, text, super::validate::target_span(text, index), message)
    }
}

fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn line_and_column_are_one_based_characters() {
        let text = "a = 1\nbé = 2\n";
        let err = ScenarioError::at(Path::new("f.toml"), text, 10..11, "bad");
        assert_eq!(err.to_string(), "f.toml:2:4: bad");
        match err {
            ScenarioError::Invalid { source_line, .. } => assert_eq!(source_line, "bé = 2"),
            _ => unreachable!(),
        }
    }
}
