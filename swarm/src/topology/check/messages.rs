//! The words of messages: serde's complaints in the file's words, unknown keys and
//! keywords with a suggestion, lists, and one line per message.

use super::{Span, Tree};
use toml::de::DeValue;

/// "a, b and c"
pub(super) fn and_list(words: &[String]) -> String {
    match words {
        [] => String::new(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// The path of keys (and `[i]` indices) from `tree` to the value or key spanning `span`,
/// whether it is a key, and the value there (a key's value, for a key). The path of
/// `tree` itself is empty.
pub(super) fn find_path<'t, 'i>(
    tree: &'t Tree<'i>,
    span: &Span,
) -> Option<(Vec<String>, bool, &'t DeValue<'i>)> {
    fn walk<'t, 'i>(
        v: &'t Tree<'i>,
        span: &Span,
        path: &mut Vec<String>,
    ) -> Option<(bool, &'t DeValue<'i>)> {
        match v.get_ref() {
            DeValue::Table(t) => {
                for (k, val) in t.iter() {
                    path.push(k.get_ref().to_string());
                    if k.span() == *span {
                        return Some((true, val.get_ref()));
                    }
                    if val.span() == *span {
                        return Some((false, val.get_ref()));
                    }
                    if let Some(found) = walk(val, span, path) {
                        return Some(found);
                    }
                    path.pop();
                }
            }
            DeValue::Array(a) => {
                for (i, val) in a.iter().enumerate() {
                    path.push(format!("[{i}]"));
                    if val.span() == *span {
                        return Some((false, val.get_ref()));
                    }
                    if let Some(found) = walk(val, span, path) {
                        return Some(found);
                    }
                    path.pop();
                }
            }
            _ => {}
        }
        None
    }
    if tree.span() == *span {
        return Some((Vec::new(), false, tree.get_ref()));
    }
    let mut path = Vec::new();
    walk(tree, span, &mut path).map(|(k, v)| (path, k, v))
}

/// What a value is, in the file's words: "a table", "a date-time".
pub(super) fn kind_of(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a number",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date-time",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

pub(super) fn join_path(prefix: &str, path: &[String]) -> String {
    let mut s = prefix.to_string();
    for p in path {
        if !p.starts_with('[') && !s.is_empty() {
            s.push('.');
        }
        s.push_str(p);
    }
    s
}

/// The words between backticks in a message.
fn backticked(m: &str) -> Vec<&str> {
    m.split('`').skip(1).step_by(2).collect()
}

pub(super) fn unknown_key_message(key: &str, place: &str, expected: &[&str]) -> String {
    match suggest(key, expected) {
        Some(s) => format!("unknown key `{key}` {place} (did you mean `{s}`?)"),
        None => format!(
            "unknown key `{key}` {place}; expected {}",
            or_list(expected, "`")
        ),
    }
}

/// serde's and toml's complaints, in the file's words.
///
/// `table` is the path of the table holding `key` (when the complaint is about a key),
/// `path` the path of the value complained about, `found` what that value is, `written`
/// its text in the file.
pub(super) fn humanise(
    m: &str,
    table: &str,
    path: &str,
    key: Option<&str>,
    found: Option<&'static str>,
    written: &str,
) -> String {
    let place = if table.is_empty() {
        "this table".to_string()
    } else {
        format!("[{table}]")
    };
    if let Some(key) = key {
        if m.starts_with("unknown field") {
            let words = backticked(m);
            return unknown_key_message(key, &format!("in {place}"), words.get(1..).unwrap_or(&[]));
        }
        if let Some(rest) = m.strip_prefix("unexpected keys in table: ") {
            let available: Vec<&str> = rest
                .split_once("available keys: ")
                .map(|(_, a)| a.split(", ").collect())
                .unwrap_or_default();
            return unknown_key_message(key, &format!("in {place}"), &available);
        }
    }
    let what = if path.is_empty() {
        "value".to_string()
    } else {
        path.to_string()
    };
    if let Some(field) = m.strip_prefix("missing field `") {
        let field = field.trim_end_matches('`');
        let place = if path.is_empty() {
            "this table".to_string()
        } else {
            format!("[{path}]")
        };
        return format!("{place}: missing key `{field}`");
    }
    // toml hands a date-time to serde as a table with one private key.
    if m.contains("$__toml_private_datetime") {
        return format!("{what} must be a table, got a date-time");
    }
    // Literals that toml's lexer takes and its number parser does not.
    if m.contains("floating-point number overflowed") {
        return format!(
            "{what} must be a finite number, got {written}, beyond the largest a float holds (about 1.8e308)"
        );
    }
    if m.contains("integer number overflowed") {
        return format!("{what} must be a number, got {written}, which is no 64-bit integer");
    }
    let one_shape = || {
        format!(
            "{what} must hold exactly one shape: {{ circle = {{ center, radius }} }}, {{ ellipse = {{ center, a, b, orientation_deg }} }}, {{ box = {{ min, max }} }} or {{ polygon = {{ vertices }} }}"
        )
    };
    if let Some(rest) = m.strip_prefix("invalid type: ") {
        if let Some((got, exp)) = rest.rsplit_once(", expected ") {
            // A region written as a bare word (`region = "circle"`) reads as an enum variant.
            if got.contains("variant") {
                return one_shape();
            }
            // serde's words for tables (and date-times) and arrays.
            let got = match got {
                "map" => found.unwrap_or("a table"),
                "sequence" => "an array",
                other => other,
            };
            return format!("{what} must be {}, got {got}", expected_words(exp));
        }
    }
    if let Some(rest) = m.strip_prefix("invalid value: ") {
        if let Some((got, exp)) = rest.rsplit_once(", expected ") {
            // An integer beyond 64 bits, where an integer is expected.
            if exp == "i64" && got.starts_with("integer") {
                let n = backticked(got).first().copied().unwrap_or(got);
                return format!(
                    "{what} must be an integer of 64 bits at most (-9223372036854775808 to 9223372036854775807), got {n}"
                );
            }
            return format!("{what} must be {}, got {got}", expected_words(exp));
        }
    }
    if let Some(rest) = m.strip_prefix("invalid length ") {
        if let Some((n, exp)) = rest.split_once(", expected ") {
            let values = if n == "1" { "value" } else { "values" };
            return format!("{what} must be {}, got {n} {values}", expected_words(exp));
        }
    }
    if m.starts_with("unknown variant") {
        let words = backticked(m);
        let shapes = ["circle", "ellipse", "box", "polygon"];
        let word = words.first().copied().unwrap_or("");
        let hint =
            suggest(word, &shapes).map_or(String::new(), |s| format!(" (did you mean `{s}`?)"));
        return format!(
            "{what}: unknown region shape `{word}`{hint}; expected {}",
            or_list(&shapes, "`")
        );
    }
    if m.contains("exactly 1 e") || m.contains("wanted string or table") {
        return one_shape();
    }
    format!("{what}: {m}")
}

fn expected_words(exp: &str) -> String {
    match exp {
        "f64" => "a number".into(),
        "i64" => "an integer".into(),
        "a sequence" => "an array".into(),
        e if e.starts_with("struct ") => "a table".into(),
        e if e.starts_with("enum ") => {
            "a table like { circle = { center = [x, y], radius = r } }".into()
        }
        e => e.into(),
    }
}

/// The names of a keyword table (`Law::NAMES`), in its order.
pub(super) fn names<T>(table: &[(&'static str, T)]) -> Vec<&'static str> {
    table.iter().map(|(n, _)| *n).collect()
}

/// Each choice of a keyword written out: "`mode = \"lockstep\"` or `mode = \"realtime\"`".
pub(super) fn settings<T>(key: &str, table: &[(&str, T)]) -> String {
    let written: Vec<String> = table
        .iter()
        .map(|(n, _)| format!("{key} = \"{n}\""))
        .collect();
    let words: Vec<&str> = written.iter().map(String::as_str).collect();
    or_list(&words, "`")
}

/// "`a`, `b` or `c`"
pub(super) fn or_list(words: &[&str], quote: &str) -> String {
    let q: Vec<String> = words.iter().map(|w| format!("{quote}{w}{quote}")).collect();
    match q.len() {
        0 => "nothing here".into(),
        1 => q[0].clone(),
        n => format!("{} or {}", q[..n - 1].join(", "), q[n - 1]),
    }
}

/// The candidate nearest to `word`, if it is near enough to be a slip of the keyboard
/// (or differs only in case and `-`/`_`).
pub(super) fn suggest<'c>(word: &str, candidates: &[&'c str]) -> Option<&'c str> {
    let norm = |s: &str| s.to_ascii_lowercase().replace('-', "_");
    let w = norm(word);
    let limit = if w.chars().count() < 4 { 1 } else { 2 };
    candidates
        .iter()
        .map(|c| (edit_distance(&w, &norm(c)), *c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// A message on one line: the text it quotes from the file (a multi-line string, a key
/// with an escaped newline) may hold line breaks and other control characters, which
/// are shown escaped (`\n`), as a headline is one line.
pub(super) fn one_line(message: String) -> String {
    if !message.chars().any(char::is_control) {
        return message;
    }
    let mut out = String::with_capacity(message.len() + 8);
    for c in message.chars() {
        if c.is_control() && c != '\t' {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions() {
        assert_eq!(suggest("heigth", &["height", "position"]), Some("height"));
        assert_eq!(
            suggest("zone_offset", &["zone-offset", "scaled"]),
            Some("zone-offset")
        );
        assert_eq!(suggest("banana", &["height", "position"]), None);
    }
}
