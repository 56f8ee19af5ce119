//! What the topology tests share: a file that must load, one that must not, and
//! where a piece of text is in it.

use swarm::topology::{parse, Topology, TopologyError};

/// `text` checked as `test.toml`, which must be good.
pub fn ok(text: &str) -> Topology {
    match parse(text, "test.toml") {
        Ok(t) => t,
        Err(e) => panic!("expected a good file, got:\n{e}\nfor:\n{text}"),
    }
}

/// `text` checked as `test.toml`, which must be refused.
pub fn bad(text: &str) -> TopologyError {
    match parse(text, "test.toml") {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e,
    }
}

/// 1-based line and column (in characters) of the first occurrence of `needle`,
/// found by plain search so that it checks the loader's spans independently. An `@`
/// in the needle marks the point meant inside it: `"b = @0"` is the `0` of `b = 0`.
pub fn pos(text: &str, needle: &str) -> (usize, usize) {
    let (pre, post) = needle.split_once('@').unwrap_or(("", needle));
    let at = text
        .find(&format!("{pre}{post}"))
        .unwrap_or_else(|| panic!("`{needle}` not in text"))
        + pre.len();
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let col = before[before.rfind('\n').map_or(0, |i| i + 1)..]
        .chars()
        .count()
        + 1;
    (line, col)
}

/// The error of `text` has a diagnostic at `needle`'s position ([`pos`]) whose
/// message has every fragment, and its text names `test.toml:line:column:`.
#[allow(dead_code)] // not every test file places errors
pub fn expect_at(text: &str, needle: &str, fragments: &[&str]) {
    let e = bad(text);
    let at = pos(text, needle);
    let found = e
        .diagnostics
        .iter()
        .any(|d| (d.line, d.column) == at && fragments.iter().all(|f| d.message.contains(f)));
    assert!(
        found,
        "no diagnostic at {}:{} with {fragments:?}; got:\n{e}",
        at.0, at.1
    );
    assert!(e
        .to_string()
        .contains(&format!("test.toml:{}:{}:", at.0, at.1)));
}
