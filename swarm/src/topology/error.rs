//! Diagnostics: what is wrong with a topology file, and where, in the style of a compiler.

use std::fmt;
use std::ops::Range;

/// One problem found in a topology file.
///
/// `line` and `column` are 1-based; the column counts characters (not bytes) from the
/// start of the line. Both are 0 only when the problem has no place in the text (the
/// file could not be read at all).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// The file as the caller named it.
    pub file: String,
    /// 1-based line of the offending text (0: no position).
    pub line: usize,
    /// 1-based column, in characters (0: no position).
    pub column: usize,
    /// What is wrong, without the position.
    pub message: String,
    /// The offending line of the file, for the caret display, or an excerpt of it around
    /// the problem (marked with `...`) if the line is long; empty when there is no position.
    pub source_line: String,
    /// 1-based character position in `source_line` where the caret starts (the column,
    /// unless `source_line` is an excerpt).
    pub caret: usize,
    /// How many characters the caret underlines (at least 1 when there is a position).
    pub width: usize,
}

impl Diagnostic {
    /// `file:line:column: message`, one line, as a compiler prints it.
    pub fn headline(&self) -> String {
        if self.line == 0 {
            format!("{}: {}", self.file, self.message)
        } else {
            format!(
                "{}:{}:{}: {}",
                self.file, self.line, self.column, self.message
            )
        }
    }
}

impl fmt::Display for Diagnostic {
    /// The headline, then the source line with a caret under the offending text.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.headline())?;
        if self.line == 0 {
            return Ok(());
        }
        let number = self.line.to_string();
        let pad = " ".repeat(number.len());
        // Keep tabs as tabs in the caret's indent so that it lines up under the text.
        let indent: String = self
            .source_line
            .chars()
            .take(self.caret.saturating_sub(1))
            .map(|c| if c == '\t' { '\t' } else { ' ' })
            .collect();
        write!(
            f,
            "\n{pad} |\n{number} | {}\n{pad} | {indent}{}",
            self.source_line,
            "^".repeat(self.width.max(1))
        )
    }
}

/// Everything wrong with a topology file (never empty), sorted by position.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopologyError {
    /// Each problem found, in the order of the file (at most
    /// [`MAX_DIAGNOSTICS`](super::MAX_DIAGNOSTICS)).
    pub diagnostics: Vec<Diagnostic>,
    /// How many more problems were found but not kept.
    pub suppressed: usize,
}

impl TopologyError {
    /// The first problem in the file.
    pub fn first(&self) -> Option<&Diagnostic> {
        self.diagnostics.first()
    }
}

impl fmt::Display for TopologyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.diagnostics.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        let total = self.diagnostics.len() + self.suppressed;
        if self.suppressed > 0 {
            write!(f, "\n... and {} more", self.suppressed)?;
        }
        if total > 1 {
            write!(f, "\n{total} problems in the topology file")?;
        }
        Ok(())
    }
}

impl std::error::Error for TopologyError {}

/// Turns byte offsets of one text into lines and columns.
pub(crate) struct SourceMap<'a> {
    pub(crate) file: &'a str,
    pub(crate) text: &'a str,
    /// Byte offset at which each line starts.
    line_starts: Vec<usize>,
}

impl<'a> SourceMap<'a> {
    pub(crate) fn new(file: &'a str, text: &'a str) -> Self {
        let mut line_starts = vec![0];
        line_starts.extend(
            text.bytes()
                .enumerate()
                .filter(|(_, b)| *b == b'\n')
                .map(|(i, _)| i + 1),
        );
        SourceMap {
            file,
            text,
            line_starts,
        }
    }

    /// The largest char boundary at or below `offset` (offsets from the parser should be
    /// boundaries already; this keeps a bad one from panicking a slice).
    fn floor(&self, offset: usize) -> usize {
        let mut o = offset.min(self.text.len());
        while !self.text.is_char_boundary(o) {
            o -= 1;
        }
        o
    }

    /// 0-based line index and byte offset of that line's start.
    fn line_of(&self, offset: usize) -> (usize, usize) {
        let i = match self.line_starts.binary_search(&offset) {
            Ok(i) => i,
            Err(i) => i - 1, // line_starts[0] == 0 <= offset, so i >= 1
        };
        (i, self.line_starts[i])
    }

    /// The text of the line starting at byte `start`, without its line ending.
    fn line_text(&self, start: usize) -> &'a str {
        let rest = &self.text[start..];
        let end = rest.find('\n').unwrap_or(rest.len());
        rest[..end].strip_suffix('\r').unwrap_or(&rest[..end])
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub(crate) fn position(&self, offset: usize) -> (usize, usize) {
        let offset = self.floor(offset);
        let (line, start) = self.line_of(offset);
        let column = self.text[start..offset].chars().count() + 1;
        (line + 1, column)
    }

    /// The text a span covers (empty if the span is not inside the text).
    pub(crate) fn slice(&self, span: &Range<usize>) -> &'a str {
        self.text.get(span.clone()).unwrap_or("")
    }

    /// A diagnostic for the text at `span`.
    pub(crate) fn diagnostic(&self, span: &Range<usize>, message: String) -> Diagnostic {
        let start = self.floor(span.start);
        let end = self.floor(span.end.max(span.start));
        let (line, line_start) = self.line_of(start);
        let source_line = self.line_text(line_start);
        let column = self.text[line_start..start].chars().count() + 1;
        // Underline to the span's end, or to the end of the line if it goes on further.
        let line_end = line_start + source_line.len();
        let width = self.text[start..end.min(line_end).max(start)]
            .chars()
            .count()
            .max(1);
        let (source_line, caret, width) = excerpt(source_line, column, width);
        Diagnostic {
            file: self.file.to_string(),
            line: line + 1,
            column,
            message,
            source_line,
            caret,
            width,
        }
    }
}

/// Lines longer than this are shown as an excerpt around the problem.
const EXCERPT_CHARS: usize = 120;

/// The part of `line` to show for a caret at `column` (1-based, in characters) that is
/// `width` wide: all of it if short, else about `EXCERPT_CHARS` around the caret.
/// Returns the text, the caret's position in it and the (possibly shortened) width.
fn excerpt(line: &str, column: usize, width: usize) -> (String, usize, usize) {
    let n = line.chars().count();
    if n <= EXCERPT_CHARS {
        return (line.to_string(), column, width);
    }
    let from = column.saturating_sub(1 + EXCERPT_CHARS / 2);
    let to = (from + EXCERPT_CHARS).min(n);
    let mut s = String::new();
    let mut caret = column - from;
    if from > 0 {
        s.push_str("...");
        caret += 3;
    }
    s.extend(line.chars().skip(from).take(to - from));
    if to < n {
        s.push_str("...");
    }
    let width = width.min(to.saturating_sub(column - 1)).max(1);
    (s, caret, width)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_are_one_based_and_count_characters() {
        let text = "a = 1\nnamé = \"x\"\r\nb = 2";
        let map = SourceMap::new("f.toml", text);
        assert_eq!(map.position(0), (1, 1));
        assert_eq!(map.position(4), (1, 5));
        assert_eq!(map.position(6), (2, 1));
        // 'é' is two bytes: the '=' after it is the 6th character of line 2.
        let eq = text.find("= \"x\"").unwrap();
        assert_eq!(map.position(eq), (2, 6));
        let b = text.rfind('b').unwrap();
        assert_eq!(map.position(b), (3, 1));
        // Past the end and inside a character: clamped, never a panic.
        assert_eq!(map.position(10_000), (3, 6));
        assert_eq!(map.position(8), (2, 3));
    }

    #[test]
    fn display_has_headline_source_and_caret() {
        let text = "[time]\nduration = -5\n";
        let map = SourceMap::new("run.toml", text);
        let start = text.find("-5").unwrap();
        let d = map.diagnostic(&(start..start + 2), "duration must be positive".into());
        assert_eq!(d.headline(), "run.toml:2:12: duration must be positive");
        assert_eq!(
            d.to_string(),
            "run.toml:2:12: duration must be positive\n  |\n2 | duration = -5\n  |            ^^"
        );
    }

    #[test]
    fn long_lines_are_shown_as_an_excerpt_around_the_caret() {
        let text = format!("x = [{}\"bad\"{}]", "1, ".repeat(500), ", 2".repeat(500));
        let map = SourceMap::new("f.toml", &text);
        let at = text.find("\"bad\"").unwrap();
        let d = map.diagnostic(&(at..at + 5), "bad".into());
        assert_eq!(d.column, at + 1);
        assert!(d.source_line.len() < 130 + 6);
        assert!(d.source_line.starts_with("...") && d.source_line.ends_with("..."));
        let shown: String = d
            .source_line
            .chars()
            .skip(d.caret - 1)
            .take(d.width)
            .collect();
        assert_eq!(shown, "\"bad\"");
    }
}
