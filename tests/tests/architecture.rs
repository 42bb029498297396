//! docs/architecture.md against the crate graph `cargo metadata` reports.
//!
//! The crate table there has two columns this test holds to the manifests:
//! * "depends on": exactly the workspace crates among a crate's normal dependencies (not dev,
//!   not build), an optional one marked `(optional)`; `none` for no workspace crate;
//! * "never reaches": workspace crates it may not depend on, directly or through any chain of
//!   normal dependencies (optional ones included); `none` for no such rule.
//!
//! Every workspace member must have exactly one row, and every row must name a member.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use serde_json::Value;

/// The doc's path inside the workspace.
const ARCHITECTURE_DOC: &str = "docs/architecture.md";
/// The header cells that identify the crate table and its checked columns.
const CRATE_COLUMN: &str = "crate (folder)";
const DEPENDS_ON_COLUMN: &str = "depends on";
const NEVER_REACHES_COLUMN: &str = "never reaches";
/// Marks an optional dependency in the "depends on" column.
const OPTIONAL_MARK: &str = "(optional)";

/// A workspace crate's normal dependency on another workspace crate.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct Dependency {
    name: String,
    optional: bool,
}

impl std::fmt::Display for Dependency {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.optional {
            write!(f, "`{}` {OPTIONAL_MARK}", self.name)
        } else {
            write!(f, "`{}`", self.name)
        }
    }
}

/// The workspace as `cargo metadata` sees it.
struct Workspace {
    root: PathBuf,
    /// Each member's normal dependencies on other members.
    dependencies: BTreeMap<String, BTreeSet<Dependency>>,
}

/// One row of the doc's crate table.
struct Row {
    line: usize,
    depends_on: BTreeSet<Dependency>,
    never_reaches: BTreeSet<String>,
}

fn workspace() -> Workspace {
    let metadata: Value = auvms_tests::workspace_metadata();
    let members: BTreeSet<&str> = metadata["workspace_members"]
        .as_array()
        .expect("workspace_members")
        .iter()
        .map(|id| id.as_str().expect("a package id"))
        .collect();
    let packages: Vec<&Value> = metadata["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .filter(|package| members.contains(package["id"].as_str().expect("a package id")))
        .collect();
    let names: BTreeSet<&str> = packages
        .iter()
        .map(|package| package["name"].as_str().expect("a package name"))
        .collect();
    let dependencies = packages
        .iter()
        .map(|package| {
            let on_members = package["dependencies"]
                .as_array()
                .expect("dependencies")
                .iter()
                .filter(|dependency| dependency["kind"].is_null())
                .filter(|dependency| names.contains(dependency["name"].as_str().unwrap_or("")))
                .map(|dependency| Dependency {
                    name: dependency["name"].as_str().expect("a name").to_owned(),
                    optional: dependency["optional"].as_bool().unwrap_or(false),
                })
                .collect();
            (
                package["name"].as_str().expect("a name").to_owned(),
                on_members,
            )
        })
        .collect();
    let root = PathBuf::from(metadata["workspace_root"].as_str().expect("workspace_root"));
    Workspace { root, dependencies }
}

/// The cells of a Markdown table line, without the outer pipes, trimmed.
fn cells(line: &str) -> Vec<&str> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    inner.split('|').map(str::trim).collect()
}

/// The first `code` span of a cell.
fn first_code_span(cell: &str) -> Option<&str> {
    let start = cell.find('`')? + 1;
    let len = cell[start..].find('`')?;
    Some(&cell[start..start + len])
}

/// A list cell: `none`, or comma-separated items, each a code span optionally followed by
/// [`OPTIONAL_MARK`] (when `allow_optional`). Errors say what is wrong with which item.
fn list_cell(cell: &str, allow_optional: bool) -> Result<BTreeSet<Dependency>, String> {
    if cell == "none" {
        return Ok(BTreeSet::new());
    }
    let mut items = BTreeSet::new();
    for item in cell.split(',').map(str::trim) {
        let (name_part, optional) = match item.strip_suffix(OPTIONAL_MARK) {
            Some(rest) if allow_optional => (rest.trim_end(), true),
            _ => (item, false),
        };
        let name = name_part
            .strip_prefix('`')
            .and_then(|rest| rest.strip_suffix('`'))
            .filter(|name| !name.is_empty() && !name.contains('`'))
            .ok_or_else(|| format!("item {item:?} is not a `crate-name`"))?;
        let dependency = Dependency {
            name: name.to_owned(),
            optional,
        };
        if !items.insert(dependency) {
            return Err(format!("`{name}` is listed twice"));
        }
    }
    Ok(items)
}

/// The crate table of the doc: one row per crate name. Panics with the line at fault when the
/// table cannot be read.
fn crate_table(doc: &str) -> BTreeMap<String, Row> {
    let lines: Vec<&str> = doc.lines().collect();
    let header_index = lines
        .iter()
        .position(|line| {
            let header = cells(line);
            line.trim_start().starts_with('|')
                && header.first() == Some(&CRATE_COLUMN)
                && header.contains(&DEPENDS_ON_COLUMN)
                && header.contains(&NEVER_REACHES_COLUMN)
        })
        .unwrap_or_else(|| {
            panic!(
                "{ARCHITECTURE_DOC}: no table whose header starts with {CRATE_COLUMN:?} and has \
                 the columns {DEPENDS_ON_COLUMN:?} and {NEVER_REACHES_COLUMN:?}"
            )
        });
    let header = cells(lines[header_index]);
    let column = |name: &str| {
        header
            .iter()
            .position(|cell| *cell == name)
            .expect("checked")
    };
    let (depends_on, never_reaches) = (column(DEPENDS_ON_COLUMN), column(NEVER_REACHES_COLUMN));
    let mut rows = BTreeMap::new();
    let body = lines[header_index + 2..]
        .iter()
        .enumerate()
        .take_while(|(_, line)| line.trim_start().starts_with('|'));
    for (offset, line) in body {
        let line_number = header_index + 3 + offset;
        let at = |what: String| format!("{ARCHITECTURE_DOC}:{line_number}: {what}");
        let row = cells(line);
        if row.len() != header.len() {
            panic!(
                "{}",
                at(format!(
                    "{} cells, the header has {}",
                    row.len(),
                    header.len()
                ))
            );
        }
        let name = first_code_span(row[0])
            .unwrap_or_else(|| panic!("{}", at("the crate cell names no `crate`".into())));
        let depends_on = list_cell(row[depends_on], true)
            .unwrap_or_else(|e| panic!("{}", at(format!("{DEPENDS_ON_COLUMN}: {e}"))));
        let never_reaches = list_cell(row[never_reaches], false)
            .unwrap_or_else(|e| panic!("{}", at(format!("{NEVER_REACHES_COLUMN}: {e}"))))
            .into_iter()
            .map(|dependency| dependency.name)
            .collect();
        let parsed = Row {
            line: line_number,
            depends_on,
            never_reaches,
        };
        if let Some(earlier) = rows.insert(name.to_owned(), parsed) {
            panic!(
                "{}",
                at(format!("`{name}` has a row already, line {}", earlier.line))
            );
        }
    }
    rows
}

/// Every workspace crate `name` reaches through normal dependencies (optional ones included),
/// each with one chain that reaches it.
fn reachable(
    dependencies: &BTreeMap<String, BTreeSet<Dependency>>,
    name: &str,
) -> BTreeMap<String, Vec<String>> {
    let mut chains: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut frontier = vec![vec![name.to_owned()]];
    while let Some(chain) = frontier.pop() {
        let last = chain.last().expect("never empty");
        for dependency in dependencies.get(last).into_iter().flatten() {
            if chains.contains_key(&dependency.name) || dependency.name == name {
                continue;
            }
            let mut longer = chain.clone();
            longer.push(dependency.name.clone());
            chains.insert(dependency.name.clone(), longer.clone());
            frontier.push(longer);
        }
    }
    chains
}

fn join(items: impl IntoIterator<Item = String>) -> String {
    let joined: Vec<String> = items.into_iter().collect();
    if joined.is_empty() {
        "none".into()
    } else {
        joined.join(", ")
    }
}

/// What differs between one crate's row and the manifests.
fn row_differences(
    workspace: &Workspace,
    name: &str,
    actual: &BTreeSet<Dependency>,
    row: &Row,
) -> Vec<String> {
    let mut differences = Vec::new();
    if &row.depends_on != actual {
        let missing = actual.difference(&row.depends_on).map(ToString::to_string);
        let extra = row.depends_on.difference(actual).map(ToString::to_string);
        differences.push(format!(
            "`{name}` (line {}): {DEPENDS_ON_COLUMN} should be {}; missing from the table: {}; \
             in the table but not in the manifest: {}",
            row.line,
            join(actual.iter().map(ToString::to_string)),
            join(missing),
            join(extra),
        ));
    }
    let reached = reachable(&workspace.dependencies, name);
    for forbidden in &row.never_reaches {
        if !workspace.dependencies.contains_key(forbidden) {
            differences.push(format!(
                "`{name}` (line {}): {NEVER_REACHES_COLUMN} names `{forbidden}`, which is no \
                 workspace crate",
                row.line
            ));
        } else if let Some(chain) = reached.get(forbidden) {
            differences.push(format!(
                "`{name}` (line {}): reaches `{forbidden}`, which it may not: {}",
                row.line,
                chain.join(" -> ")
            ));
        }
    }
    differences
}

/// Every disagreement between the doc's crate table and the manifests.
fn differences(workspace: &Workspace, doc: &str) -> Vec<String> {
    let table = crate_table(doc);
    let mut differences = Vec::new();
    for (name, actual) in &workspace.dependencies {
        match table.get(name) {
            None => differences.push(format!(
                "`{name}` has no row; its {DEPENDS_ON_COLUMN}: {}",
                join(actual.iter().map(ToString::to_string))
            )),
            Some(row) => differences.extend(row_differences(workspace, name, actual, row)),
        }
    }
    for (name, row) in &table {
        if !workspace.dependencies.contains_key(name) {
            differences.push(format!(
                "`{name}` (line {}) is no workspace member",
                row.line
            ));
        }
    }
    differences
}

fn read_doc(workspace: &Workspace) -> (PathBuf, String) {
    let path = workspace.root.join(ARCHITECTURE_DOC);
    let doc = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (path, doc)
}

#[test]
fn architecture_table_matches_the_crate_graph() {
    let workspace = workspace();
    let (path, doc) = read_doc(&workspace);
    let differences = differences(&workspace, &doc);
    assert!(
        differences.is_empty(),
        "{} disagrees with cargo metadata:\n  {}",
        path.display(),
        differences.join("\n  ")
    );
}

/// The check itself, on a table written from the manifests and then spoilt: a row that drops a
/// dependency, one that forbids a crate it reaches, and a missing row are each reported.
#[test]
fn a_wrong_table_is_reported() {
    let workspace = workspace();
    let (spoilt, _) = workspace
        .dependencies
        .iter()
        .find(|(_, dependencies)| !dependencies.is_empty())
        .expect("a crate with a workspace dependency");
    let (missing_row, _) = workspace
        .dependencies
        .iter()
        .find(|(name, _)| *name != spoilt)
        .expect("two crates");
    let dropped = workspace.dependencies[spoilt]
        .iter()
        .next()
        .expect("non-empty");
    let mut doc = format!(
        "| {CRATE_COLUMN} | {DEPENDS_ON_COLUMN} | {NEVER_REACHES_COLUMN} |\n|---|---|---|\n"
    );
    for (name, dependencies) in &workspace.dependencies {
        if name == missing_row {
            continue;
        }
        let (listed, forbidden) = if name == spoilt {
            let kept = dependencies.iter().filter(|d| *d != dropped);
            (
                join(kept.map(ToString::to_string)),
                format!("`{}`", dropped.name),
            )
        } else {
            (
                join(dependencies.iter().map(ToString::to_string)),
                "none".into(),
            )
        };
        doc.push_str(&format!("| `{name}` | {listed} | {forbidden} |\n"));
    }
    let differences = differences(&workspace, &doc).join("\n");
    assert!(
        differences.contains(&format!("missing from the table: {dropped}")),
        "{differences}"
    );
    assert!(
        differences.contains(&format!("reaches `{}`, which it may not", dropped.name)),
        "{differences}"
    );
    assert!(
        differences.contains(&format!("`{missing_row}` has no row")),
        "{differences}"
    );
}
