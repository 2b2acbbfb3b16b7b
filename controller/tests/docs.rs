//! The controller's documentation against its code: docs/controller.md's
//! table has one row per configuration key, in the order declared, and each
//! row's flag and default are the ones `--help` gives.

use clap::Args;
use rtik_controller::config::{default_shown, RunArgs, KEYS};

/// The configuration table's rows (`| \`key\` | \`--flag\` ...`), split
/// into their columns (an escaped `\|` kept inside its column).
fn rows(doc: &str) -> Vec<Vec<String>> {
    doc.lines()
        .filter(|l| l.starts_with("| `") && l.contains("` | `--"))
        .map(|l| {
            l.replace("\\|", "\u{1}")
                .trim_matches('|')
                .split('|')
                .map(|c| c.trim().replace('\u{1}', "\\|"))
                .collect()
        })
        .collect()
}

/// The flag column `--help` implies: the flag, its aliases, and for a flag
/// without a value the one it sets, the other of the default.
fn flag_column(arg: &clap::Arg, default: &str) -> String {
    let mut s = format!("`--{}`", arg.get_long().expect("every key has a long flag"));
    for alias in arg.get_visible_aliases().unwrap_or_default() {
        s.push_str(&format!(" (alias `--{alias}`)"));
    }
    if arg.get_num_args().is_some_and(|n| !n.takes_values()) {
        let sets = if default == "true" { "false" } else { "true" };
        s.push_str(&format!(" (sets {sets})"));
    }
    s
}

#[test]
fn the_controller_doc_has_one_row_per_key_with_its_flag_and_default() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../docs/controller.md"
    ))
    .expect("docs/controller.md");
    let rows = rows(&doc);
    let names: Vec<String> = rows.iter().map(|r| r[0].trim_matches('`').into()).collect();
    let keys: Vec<String> = KEYS.iter().map(|k| k.name.to_string()).collect();
    assert_eq!(
        names, keys,
        "docs/controller.md's configuration table: one row per key of controller/src/config/keys.rs, in its order"
    );
    let cmd = RunArgs::augment_args(clap::Command::new("run"));
    for (row, key) in rows.iter().zip(KEYS) {
        let arg = cmd
            .get_arguments()
            .find(|a| a.get_id() == key.name)
            .unwrap_or_else(|| panic!("{} has a flag", key.name));
        let default = default_shown(key.name).expect("every key has a default");
        let flag = flag_column(arg, &default);
        assert_eq!(row[1], flag, "the flag column of `{}`", key.name);
        assert_eq!(
            row[2].replace('`', ""),
            default,
            "the default column of `{}`",
            key.name
        );
    }
}
