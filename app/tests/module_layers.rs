//! The module folders read in one direction: no two sibling modules of `app/src/gui`,
//! `core/src/search` or `core/src/synth` import each other, directly or through others, and the
//! GUI's layers (model → workers → widgets → tabs → app) only import downwards.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module folder and the path its modules are named by from anywhere in the crate.
struct Folder {
    dir: PathBuf,
    crate_path: &'static str,
}

fn repository() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("a source folder") {
        let path = entry.expect("a folder entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module path of `file` below `dir`: `a.rs` and `a/mod.rs` → [a], `a/b.rs` → [a, b].
fn module_path(dir: &Path, file: &Path) -> Vec<String> {
    let relative = file
        .strip_prefix(dir)
        .expect("a file under the folder")
        .with_extension("");
    let mut parts: Vec<String> = relative
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// Each path named after `prefix::` in `text`, expanding `prefix::{a, b::c}` groups; the
/// first segment of each.
fn heads_after(text: &str, prefix: &str) -> Vec<String> {
    let mut heads = Vec::new();
    let pattern = format!("{prefix}::");
    let mut rest = text;
    while let Some(at) = rest.find(&pattern) {
        // Not the tail of a longer path (`super::super::` is matched with its own prefix).
        let before = rest[..at].chars().next_back();
        let after = &rest[at + pattern.len()..];
        rest = after;
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        if let Some(group) = after.strip_prefix('{') {
            let mut depth = 1;
            let end = group
                .char_indices()
                .find(|&(_, c)| {
                    depth += match c {
                        '{' => 1,
                        '}' => -1,
                        _ => 0,
                    };
                    depth == 0
                })
                .map_or(group.len(), |(i, _)| i);
            let mut item_depth = 0;
            let mut start = 0;
            for (i, c) in group[..end].char_indices().chain([(end, ',')]) {
                match c {
                    '{' => item_depth += 1,
                    '}' => item_depth -= 1,
                    ',' if item_depth == 0 => {
                        heads.push(ident(group[start..i].trim()));
                        start = i + 1;
                    }
                    _ => {}
                }
            }
        } else {
            heads.push(ident(after));
        }
    }
    heads.retain(|h| !h.is_empty());
    heads
}

fn ident(text: &str) -> String {
    text.chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect()
}

/// Edges between the folder's child modules: `from → to` when a file of `from` names `to`.
fn module_graph(folder: &Folder) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(&folder.dir, &mut files);
    let children: BTreeSet<String> = files
        .iter()
        .filter_map(|f| module_path(&folder.dir, f).first().cloned())
        .collect();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in &files {
        let path = module_path(&folder.dir, file);
        let Some(from) = path.first() else {
            continue;
        };
        let source = std::fs::read_to_string(file).expect("a source file");
        // Comments (doc links included) name modules without importing them.
        let text: String = source
            .lines()
            .map(|line| line.split("//").next().unwrap_or_default())
            .collect::<Vec<_>>()
            .join("\n");
        let mut targets = heads_after(&text, folder.crate_path);
        // `super::x` from a module at depth d names `x` at depth d − 1: a child of the folder
        // when that is 0, else something inside this file's own child module.
        for (levels, prefix) in [
            (1, "super"),
            (2, "super::super"),
            (3, "super::super::super"),
        ] {
            if path.len() < levels {
                continue;
            }
            let base = path.len() - levels;
            for head in heads_after(&text, prefix) {
                targets.push(if base == 0 { head } else { path[0].clone() });
            }
        }
        for to in targets {
            if children.contains(&to) && &to != from {
                graph.entry(from.clone()).or_default().insert(to);
            }
        }
    }
    graph
}

/// A cycle through the graph, if one exists (depth-first search).
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = stack.iter().position(|n| n == node) {
            let mut cycle = stack[at..].to_vec();
            cycle.push(node.to_owned());
            return Some(cycle);
        }
        if done.contains(node) {
            return None;
        }
        stack.push(node.to_owned());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(cycle) = visit(next, graph, stack, done) {
                return Some(cycle);
            }
        }
        stack.pop();
        done.insert(node.to_owned());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|node| visit(node, graph, &mut Vec::new(), &mut done))
}

fn folders() -> [Folder; 3] {
    let root = repository();
    [
        Folder {
            dir: root.join("app/src/gui"),
            crate_path: "crate::gui",
        },
        Folder {
            dir: root.join("core/src/search"),
            crate_path: "crate::search",
        },
        Folder {
            dir: root.join("core/src/synth"),
            crate_path: "crate::synth",
        },
    ]
}

#[test]
fn sibling_modules_never_import_each_other_in_a_cycle() {
    for folder in folders() {
        let graph = module_graph(&folder);
        assert!(
            graph.values().map(BTreeSet::len).sum::<usize>() > 3,
            "{}: too few imports found; is the scan broken? {graph:?}",
            folder.dir.display()
        );
        if let Some(cycle) = find_cycle(&graph) {
            panic!(
                "{}: modules import each other in a cycle: {}",
                folder.dir.display(),
                cycle.join(" → ")
            );
        }
    }
}

#[test]
fn the_gui_layers_only_import_downwards() {
    let layers = ["model", "workers", "widgets", "tabs", "app"];
    let graph = module_graph(&folders()[0]);
    for (from, targets) in &graph {
        let Some(from_rank) = layers.iter().position(|l| l == from) else {
            continue;
        };
        for to in targets {
            let to_rank = layers.iter().position(|l| l == to);
            assert!(
                to_rank.is_some_and(|r| r < from_rank),
                "gui::{from} imports gui::{to}, which is not a layer below it"
            );
        }
    }
    // And the GUI never reaches into the command line.
    let mut files = Vec::new();
    rust_files(&folders()[0].dir, &mut files);
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(
            !text.contains("crate::cli"),
            "{} imports the command line",
            file.display()
        );
    }
}

#[test]
fn the_scan_finds_a_planted_cycle() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("b")).unwrap();
    std::fs::write(dir.path().join("a.rs"), "use super::b::Thing;").unwrap();
    std::fs::write(
        dir.path().join("b/mod.rs"),
        "use crate::gui::{c::X, d};\nuse super::super::e;",
    )
    .unwrap();
    std::fs::write(dir.path().join("b/inner.rs"), "use super::super::a::Y;").unwrap();
    std::fs::write(dir.path().join("c.rs"), "").unwrap();
    let graph = module_graph(&Folder {
        dir: dir.path().to_path_buf(),
        crate_path: "crate::gui",
    });
    assert_eq!(graph["a"], BTreeSet::from([String::from("b")]));
    assert_eq!(
        graph["b"],
        BTreeSet::from([String::from("a"), String::from("c")])
    );
    assert_eq!(
        find_cycle(&graph),
        Some(vec![
            String::from("a"),
            String::from("b"),
            String::from("a")
        ])
    );
}
