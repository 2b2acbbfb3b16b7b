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

/// The usage lines of `docs/kinematics.md` name every flag of the offline
/// commands, as `--help` lists them.
#[test]
fn the_kinematics_doc_usage_names_every_flag_of_the_offline_commands() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../docs/kinematics.md"
    ))
    .expect("docs/kinematics.md");
    let flags = |text: &str| -> std::collections::BTreeSet<String> {
        text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
            .filter(|w| w.starts_with("--") && w.len() > 2)
            .map(str::to_string)
            .collect()
    };
    for sub in ["solve", "ik-bench", "table1"] {
        let help = std::process::Command::new(env!("CARGO_BIN_EXE_rtik-controller"))
            .args([sub, "--help"])
            .output()
            .expect("run rtik-controller");
        let mut want = flags(&String::from_utf8_lossy(&help.stdout));
        want.remove("--help");
        // The usage lines: those that start with the command, and the
        // indented ones that continue them.
        let prefix = format!("rtik-controller {sub} ");
        let mut usage = String::new();
        let mut inside = false;
        for line in doc.lines() {
            if line.starts_with(&prefix) {
                inside = true;
            } else if !(inside && line.starts_with("    ")) {
                inside = false;
            }
            if inside {
                usage.push_str(line);
                usage.push('\n');
            }
        }
        let have = flags(&usage);
        let missing: Vec<_> = want.difference(&have).collect();
        assert!(
            missing.is_empty(),
            "docs/kinematics.md's usage of `{sub}` lacks {missing:?}:\n{usage}"
        );
    }
}
