//! The controller's documentation against its code: every configuration
//! key has its row in docs/controller.md's table, and every row is a key.

use std::collections::BTreeSet;

#[test]
fn every_configuration_key_has_its_row_in_the_controller_doc_and_no_row_is_stale() {
    // The keys a file may hold: the serde names of the run configuration.
    let keys: BTreeSet<String> =
        match serde_json::to_value(rtik_controller::config::RunConfig::default()) {
            Ok(serde_json::Value::Object(map)) => map.keys().cloned().collect(),
            other => panic!("the configuration serializes to an object: {other:?}"),
        };
    assert!(keys.len() > 25, "{keys:?}");
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../docs/controller.md"
    ))
    .expect("docs/controller.md");
    let rows: BTreeSet<String> = doc
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .filter(|k| {
            k.chars()
                .all(|c| c.is_ascii_lowercase() || c == '_' || c.is_ascii_digit())
        })
        .map(str::to_string)
        .collect();
    let missing: Vec<_> = keys.difference(&rows).collect();
    assert!(
        missing.is_empty(),
        "keys without a row in docs/controller.md: {missing:?}"
    );
    // Rows of the configuration table that name no key (a renamed or
    // removed one): every `| \`x\` | \`--...\`` row.
    let table: BTreeSet<String> = doc
        .lines()
        .filter(|l| l.starts_with("| `") && l.contains("` | `--"))
        .filter_map(|l| l.strip_prefix("| `").and_then(|l| l.split('`').next()))
        .map(str::to_string)
        .collect();
    let stale: Vec<_> = table.difference(&keys).collect();
    assert!(
        stale.is_empty(),
        "rows of docs/controller.md that are no key: {stale:?}"
    );
}
