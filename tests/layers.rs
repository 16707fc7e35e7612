//! The layer table of docs/design.md ("Layers": which workspace crates each crate depends
//! on) is the crates' own `Cargo.toml` files, so the diagram a newcomer reads stays true.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

const CRATES: [&str; 8] = ["barrier", "protocol", "planner", "coordinator", "agents", "sim", "bridge", "lab"];

/// `crate -> workspace crates it depends on`, from the table under "### Layers".
fn documented() -> BTreeMap<String, BTreeSet<String>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let design = std::fs::read_to_string(root.join("docs/design.md")).expect("docs/design.md is readable");
    let section = design.split("### Layers").nth(1).expect("a Layers section");
    let mut table = BTreeMap::new();
    for line in section.lines().take_while(|l| !l.starts_with("### ")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let Some(name) = cells.get(1).and_then(|c| c.strip_prefix('`')?.strip_suffix("/`")) else { continue };
        let deps = cells[2].split(',').map(|d| d.trim().trim_matches('`')).filter(|d| !d.is_empty());
        table.insert(name.to_string(), deps.map(str::to_string).collect());
    }
    table
}

/// The workspace crates `name`'s `Cargo.toml` lists under `[dependencies]`.
fn declared(name: &str) -> BTreeSet<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join(name).join("Cargo.toml")).expect("a crate manifest");
    let manifest: toml::Value = text.parse().expect("the manifest is TOML");
    let deps = manifest.get("dependencies").and_then(toml::Value::as_table).cloned().unwrap_or_default();
    deps.keys().filter(|k| CRATES.contains(&k.as_str())).cloned().collect()
}

#[test]
fn the_layer_table_lists_every_crate_with_the_dependencies_its_manifest_has() {
    let table = documented();
    let listed: BTreeSet<&str> = table.keys().map(String::as_str).collect();
    assert_eq!(listed, CRATES.into_iter().collect(), "every library crate has its row");
    for name in CRATES {
        assert_eq!(table[name], declared(name), "docs/design.md's row for {name}");
    }
}
