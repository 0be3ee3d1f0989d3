//! `docs/ARCHITECTURE.md`'s crate table against `cargo metadata`, both ways.
//!
//! The "depends on" column lists a crate's normal dependencies (`[dependencies]`), workspace
//! crates and external ones, each in backticks; text in parentheses is commentary and never
//! read. Dev-dependencies (tests, benches, examples) are not listed: they do not ship with the
//! crate, and the one rule they must keep, no libtorch in the tch-free crates, is checked by
//! `tch_free_crates_never_pull_in_torch`. "may not depend on" is checked against the normal
//! dependencies too.
use crate::run::workspace_root;
use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// A JSON value, as much of it as `cargo metadata` needs (std only: xtask has no dependencies).
#[derive(Debug)]
enum Json {
    Null,
    Bool,
    Num,
    Str(String),
    Arr(Vec<Json>),
    Obj(Vec<(String, Json)>),
}

impl Json {
    fn get(&self, key: &str) -> Option<&Json> {
        match self {
            Json::Obj(fields) => fields.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    fn str(&self) -> Option<&str> {
        match self {
            Json::Str(s) => Some(s),
            _ => None,
        }
    }

    fn arr(&self) -> &[Json] {
        match self {
            Json::Arr(v) => v,
            _ => &[],
        }
    }
}

fn parse(text: &str) -> Json {
    let bytes: Vec<char> = text.chars().collect();
    let mut at = 0;
    let v = value(&bytes, &mut at);
    skip_ws(&bytes, &mut at);
    assert_eq!(at, bytes.len(), "trailing text after the JSON value");
    v
}

fn skip_ws(s: &[char], at: &mut usize) {
    while *at < s.len() && s[*at].is_whitespace() {
        *at += 1;
    }
}

fn value(s: &[char], at: &mut usize) -> Json {
    skip_ws(s, at);
    match s[*at] {
        '{' => {
            *at += 1;
            let mut fields = Vec::new();
            loop {
                skip_ws(s, at);
                if s[*at] == '}' {
                    *at += 1;
                    return Json::Obj(fields);
                }
                let key = match value(s, at) {
                    Json::Str(k) => k,
                    other => panic!("object key {other:?}"),
                };
                skip_ws(s, at);
                assert_eq!(s[*at], ':');
                *at += 1;
                fields.push((key, value(s, at)));
                skip_ws(s, at);
                if s[*at] == ',' {
                    *at += 1;
                }
            }
        }
        '[' => {
            *at += 1;
            let mut items = Vec::new();
            loop {
                skip_ws(s, at);
                if s[*at] == ']' {
                    *at += 1;
                    return Json::Arr(items);
                }
                items.push(value(s, at));
                skip_ws(s, at);
                if s[*at] == ',' {
                    *at += 1;
                }
            }
        }
        '"' => {
            *at += 1;
            let mut out = String::new();
            while s[*at] != '"' {
                if s[*at] == '\\' {
                    *at += 1;
                    match s[*at] {
                        'n' => out.push('\n'),
                        't' => out.push('\t'),
                        'u' => {
                            let hex: String = s[*at + 1..*at + 5].iter().collect();
                            out.push(char::from_u32(u32::from_str_radix(&hex, 16).unwrap()).unwrap_or('?'));
                            *at += 4;
                        }
                        c => out.push(c),
                    }
                } else {
                    out.push(s[*at]);
                }
                *at += 1;
            }
            *at += 1;
            Json::Str(out)
        }
        _ => {
            let start = *at;
            while *at < s.len() && !matches!(s[*at], ',' | ']' | '}') && !s[*at].is_whitespace() {
                *at += 1;
            }
            match s[start..*at].iter().collect::<String>().as_str() {
                "null" => Json::Null,
                "true" | "false" => Json::Bool,
                _ => Json::Num,
            }
        }
    }
}

/// Normal dependencies of each workspace package, from `cargo metadata`.
fn metadata_deps() -> BTreeMap<String, BTreeSet<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(workspace_root())
        .args(["metadata", "--format-version", "1", "--no-deps", "--offline"])
        .output()
        .expect("cargo metadata runs");
    assert!(out.status.success(), "cargo metadata failed: {}", String::from_utf8_lossy(&out.stderr));
    let meta = parse(&String::from_utf8_lossy(&out.stdout));
    let mut deps = BTreeMap::new();
    for pkg in meta.get("packages").expect("packages").arr() {
        let name = pkg.get("name").and_then(Json::str).expect("package name").to_string();
        let normal: BTreeSet<String> = pkg
            .get("dependencies")
            .map(Json::arr)
            .unwrap_or_default()
            .iter()
            .filter(|d| matches!(d.get("kind"), Some(Json::Null) | None))
            .filter_map(|d| d.get("name").and_then(Json::str).map(str::to_string))
            .collect();
        deps.insert(name, normal);
    }
    deps
}

/// Backticked names of a table cell, outside parentheses.
fn names(cell: &str) -> BTreeSet<String> {
    let mut depth = 0usize;
    let mut outside = String::new();
    for c in cell.chars() {
        match c {
            '(' => depth += 1,
            ')' => depth = depth.saturating_sub(1),
            _ if depth == 0 => outside.push(c),
            _ => {}
        }
    }
    outside.split('`').skip(1).step_by(2).map(str::to_string).collect()
}

/// `crate -> (depends on, may not depend on)` from the table.
fn table() -> BTreeMap<String, (BTreeSet<String>, BTreeSet<String>)> {
    let doc =
        std::fs::read_to_string(workspace_root().join("docs/ARCHITECTURE.md")).expect("docs/ARCHITECTURE.md");
    doc.lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split(" | ").collect();
            assert_eq!(cells.len(), 4, "table row without 4 cells: {l}");
            let name = cells[0].trim().trim_matches('`').to_string();
            (name, (names(cells[2]), names(cells[3])))
        })
        .collect()
}

#[test]
fn architecture_table_lists_exactly_the_normal_dependencies() {
    let (meta, doc) = (metadata_deps(), table());
    let mut problems = Vec::new();
    for (krate, real) in &meta {
        let Some((listed, banned)) = doc.get(krate) else {
            problems.push(format!("{krate}: no row in docs/ARCHITECTURE.md"));
            continue;
        };
        for d in real.difference(listed) {
            problems.push(format!("{krate}: depends on `{d}`, which its row does not list"));
        }
        for d in listed.difference(real) {
            problems.push(format!("{krate}: its row lists `{d}`, which is not a dependency"));
        }
        for d in real.intersection(banned) {
            problems.push(format!("{krate}: depends on `{d}`, which it may not"));
        }
    }
    for krate in doc.keys().filter(|k| !meta.contains_key(*k)) {
        problems
            .push(format!("docs/ARCHITECTURE.md has a row for `{krate}`, which is not a workspace crate"));
    }
    assert!(
        problems.is_empty(),
        "docs/ARCHITECTURE.md disagrees with cargo metadata:\n{}",
        problems.join("\n")
    );
}

#[test]
fn cells_read_backticked_names_outside_parentheses() {
    let got = names("`grasp-core`, `robot-pose` (its `DepthFile`), `image`");
    assert_eq!(got, ["grasp-core", "image", "robot-pose"].map(String::from).into());
    let j = parse(r#"{"a": [1, null, {"b": "x\"y"}], "c": true}"#);
    assert_eq!(j.get("a").unwrap().arr()[2].get("b").and_then(Json::str), Some("x\"y"));
}
