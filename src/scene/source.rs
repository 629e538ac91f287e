//! Scene source text and error messages that point into it.
//!
//! Every scene error is printed the same way, whether the TOML parser or the semantic
//! checks found it:
//!
//! ```text
//! error: scenes/bad.toml:7:10: sphere[0].radius must be > 0, found -1
//!   |
//! 7 | radius = -1
//!   |          ^^
//! ```

use std::ops::Range;

/// A scene's text and the name it is reported under (a path, or `<embedded default>`).
#[derive(Clone, Debug)]
pub struct SourceText {
    /// How the source is named in messages.
    pub name: String,
    /// The TOML text.
    pub text: String,
}

impl SourceText {
    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = &self.text[..floor_char_boundary(&self.text, offset)];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let col = before[line_start..].chars().count() + 1;
        (line, col)
    }

    /// The full message for an error at `span`: `error: name:line:col: message` followed
    /// by the source line and a caret under the span.
    pub fn message_at(&self, span: Option<Range<usize>>, message: &str) -> String {
        let Some(span) = span else {
            return format!("error: {}: {message}", self.name);
        };
        let (line, col) = self.line_col(span.start);
        let line_text = self.text.lines().nth(line - 1).unwrap_or("");
        let width = line.to_string().len();
        // The caret covers the span, clipped to the first line of it.
        let rest_of_line = line_text.chars().count().saturating_sub(col - 1);
        let span_chars = self
            .text
            .get(span.clone())
            .map_or(1, |s| s.chars().take_while(|&c| c != '\n').count());
        let carets = span_chars.clamp(1, rest_of_line.max(1));
        format!(
            "error: {}:{line}:{col}: {message}\n{pad} |\n{line:>width$} | {line_text}\n{pad} | {space}{caret}",
            self.name,
            pad = " ".repeat(width),
            space = " ".repeat(col - 1),
            caret = "^".repeat(carets),
        )
    }
}

/// The largest char boundary at or below `i`.
fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;

    fn src(text: &str) -> SourceText {
        SourceText {
            name: "t.toml".into(),
            text: text.into(),
        }
    }

    #[test]
    fn line_and_column_are_one_based() {
        let s = src("a = 1\nbb = 2\n");
        assert_eq!(s.line_col(0), (1, 1));
        assert_eq!(s.line_col(6), (2, 1));
        assert_eq!(s.line_col(11), (2, 6));
    }

    #[test]
    fn message_has_caret_under_span() {
        let s = src("[camera]\nfov_y = 200\n");
        let m = s.message_at(Some(17..20), "camera.fov_y must be in (0, 180)");
        assert_eq!(
            m,
            "error: t.toml:2:9: camera.fov_y must be in (0, 180)\n  |\n2 | fov_y = 200\n  |         ^^^"
        );
    }

    #[test]
    fn columns_count_characters_not_bytes() {
        let s = src("# é\nx = 1");
        assert_eq!(s.line_col(s.text.find('x').unwrap() + 4), (2, 5));
    }
}
