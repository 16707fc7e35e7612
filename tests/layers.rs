//! The crate table of docs/design.md ("Crates": which workspace crates each crate depends
//! on) is the crates' own `Cargo.toml` files, so the diagram a newcomer reads stays true.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Every library crate: its directory (the table's first column) and its name (what the
/// others depend on).
const CRATES: [(&str, &str); 10] = [
    ("barrier", "barrier"),
    ("protocol", "protocol"),
    ("planner", "planner"),
    ("coordinator", "coordinator"),
    ("agents", "agents"),
    ("sim/judge", "judge"),
    ("sim/world", "world"),
    ("sim/links", "links"),
    ("bridge", "bridge"),
    ("lab", "lab"),
];

/// `crate directory -> workspace crates it depends on`, from the table under "### Crates".
fn documented() -> BTreeMap<String, BTreeSet<String>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let design = std::fs::read_to_string(root.join("docs/design.md")).expect("docs/design.md is readable");
    let section = design.split("### Crates").nth(1).expect("a Crates section");
    let mut table = BTreeMap::new();
    for line in section.lines().take_while(|l| !l.starts_with("### ")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let Some(name) = cells.get(1).and_then(|c| c.strip_prefix('`')?.strip_suffix("/`")) else { continue };
        let deps = cells[2].split(',').map(|d| d.trim().trim_matches('`')).filter(|d| !d.is_empty());
        table.insert(name.to_string(), deps.map(str::to_string).collect());
    }
    table
}

/// The workspace crates the `Cargo.toml` in `dir` lists under `[dependencies]`.
fn declared(dir: &str) -> BTreeSet<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join(dir).join("Cargo.toml")).expect("a crate manifest");
    let manifest: toml::Value = text.parse().expect("the manifest is TOML");
    let deps = manifest.get("dependencies").and_then(toml::Value::as_table).cloned().unwrap_or_default();
    deps.keys().filter(|k| CRATES.iter().any(|(_, name)| name == k)).cloned().collect()
}

#[test]
fn the_crate_table_lists_every_crate_with_the_dependencies_its_manifest_has() {
    let table = documented();
    let listed: BTreeSet<&str> = table.keys().map(String::as_str).collect();
    assert_eq!(listed, CRATES.iter().map(|(dir, _)| *dir).collect(), "every library crate has its row");
    for (dir, _) in CRATES {
        assert_eq!(table[dir], declared(dir), "docs/design.md's row for {dir}/");
    }
}
