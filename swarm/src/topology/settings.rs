//! `--set KEY=VALUE` changes written into a topology's text, before it is checked:
//! `recording check` runs an agent under a changed law, `supervisor batch` runs every
//! seed of a changed scenario. The text is changed, not the checked [`super::Topology`],
//! so that a changed value passes the same checks, units and defaults as one typed
//! into the file, and a key that does not exist is the checker's error.

/// Why a `--set` could not be written into the text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SettingError(pub String);

/// The topology text with `key=value` settings (`algorithm.beta=0.2`) written in, in
/// order (a later one wins). A value is read as TOML (`0.2`, `"spin"`, `[1, 2]`, `true`);
/// anything else is taken as a string. Tables on the way are made if missing. The text
/// comes back re-serialised (comments dropped), or unchanged without settings.
pub fn with_settings(text: &str, sets: &[String]) -> Result<String, SettingError> {
    if sets.is_empty() {
        return Ok(text.to_string());
    }
    let bad = |s: String| SettingError(s);
    let mut doc: toml::Table =
        toml::from_str(text).map_err(|e| bad(format!("the topology is not TOML: {e}")))?;
    for set in sets {
        let (key, value) = set.split_once('=').ok_or_else(|| {
            bad(format!(
                "--set {set:?}: expected KEY=VALUE, like algorithm.beta=0.2"
            ))
        })?;
        let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.to_string()));
        let path: Vec<&str> = key.trim().split('.').map(str::trim).collect();
        if path.iter().any(|p| p.is_empty()) {
            return Err(bad(format!(
                "--set {set:?}: the key has an empty part; keys are like algorithm.beta"
            )));
        }
        let (last, tables) = path.split_last().expect("split gives one part at least");
        let mut table = &mut doc;
        for t in tables {
            table = table
                .entry(t.to_string())
                .or_insert_with(|| toml::Value::Table(Default::default()))
                .as_table_mut()
                .ok_or_else(|| bad(format!("--set {set:?}: {t} is not a table")))?;
        }
        table.insert(last.to_string(), value);
    }
    toml::to_string(&doc).map_err(|e| bad(format!("--set: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str =
        "name = \"t\" # a comment\nseed = 1\n\n[algorithm]\nlaw = \"scaled\"\nbeta = 0.3\n";

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).expect("TOML")
    }

    #[test]
    fn no_settings_leave_the_text_as_it_is() {
        assert_eq!(with_settings(TEXT, &[]).unwrap(), TEXT);
    }

    #[test]
    fn a_setting_changes_a_value_and_keeps_the_rest() {
        let t = table(&with_settings(TEXT, &["algorithm.beta=0.2".into()]).unwrap());
        assert_eq!(t["algorithm"]["beta"].as_float(), Some(0.2));
        assert_eq!(t["algorithm"]["law"].as_str(), Some("scaled"));
        assert_eq!(t["seed"].as_integer(), Some(1));
    }

    #[test]
    fn values_are_toml_else_strings_and_the_last_setting_wins() {
        let sets = [
            "seed=7".to_string(),
            "algorithm.law=zone-offset".to_string(),
            "camera.perfect=true".to_string(),
            "field.size=[2, 3]".to_string(),
            "seed=9".to_string(),
        ];
        let t = table(&with_settings(TEXT, &sets).unwrap());
        assert_eq!(t["seed"].as_integer(), Some(9));
        assert_eq!(t["algorithm"]["law"].as_str(), Some("zone-offset"));
        // A missing table is made.
        assert_eq!(t["camera"]["perfect"].as_bool(), Some(true));
        assert_eq!(t["field"]["size"].as_array().map(Vec::len), Some(2));
    }

    #[test]
    fn malformed_settings_say_which_and_why() {
        let err = |set: &str| with_settings(TEXT, &[set.to_string()]).unwrap_err().0;
        assert!(err("algorithm.beta").contains("expected KEY=VALUE"));
        assert!(err("=3").contains("empty part"));
        assert!(err("algorithm..beta=3").contains("empty part"));
        assert!(err("seed.x=3").contains("seed is not a table"));
        let e = with_settings("name = ", &["seed=1".into()]).unwrap_err().0;
        assert!(e.contains("not TOML"), "{e}");
    }
}
