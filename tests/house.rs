//! The house rules, checked on the tree itself: no source file over 900 lines; the layers
//! import one way (cli → api → jobs → fit → merl → brdf, store beside jobs, viz beside jobs above fit, export below jobs); no import cycle
//! between the files of `fit/`; nothing points outside the repository (`../shared`); no commit
//! hash in the README or `docs/` (history belongs to git); job status is never compared as a
//! string outside `store/`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Every `.rs` file below `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The code of a file: without its `#[cfg(test)]` modules (test code may reach anywhere) and
/// without comment lines (a doc link is not an import).
fn non_test(text: &str) -> String {
    let code = text
        .find("#[cfg(test)]\nmod tests")
        .map_or(text, |i| &text[..i]);
    code.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Names `a` in `crate::a`, `crate::a::…` of a text.
fn crate_refs(text: &str, prefix: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (i, _) in text.match_indices(prefix) {
        let rest = &text[i + prefix.len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if !name.is_empty() {
            out.insert(name);
        }
    }
    out
}

#[test]
fn no_source_file_is_over_900_lines() {
    let long: Vec<String> = rust_files(&Path::new(ROOT).join("src"))
        .into_iter()
        .filter_map(|p| {
            let n = read(&p).lines().count();
            (n > 900).then(|| format!("{} ({n} lines)", p.display()))
        })
        .collect();
    assert!(long.is_empty(), "files over 900 lines: {long:?}");
}

#[test]
fn the_layers_import_one_way() {
    // what each top-level module may import: the modules below it
    let allowed: BTreeMap<&str, &[&str]> = BTreeMap::from([
        ("brdf", &[][..]),
        ("merl", &["brdf"][..]),
        ("fit", &["merl", "brdf"][..]),
        ("store", &[][..]),
        ("viz", &["fit", "merl", "brdf"][..]),
        ("jobs", &["export", "fit", "merl", "brdf", "store"][..]),
        ("export", &["brdf"][..]),
        (
            "api",
            &["jobs", "viz", "export", "fit", "merl", "brdf", "store"][..],
        ),
        (
            "cli",
            &[
                "api", "jobs", "viz", "export", "fit", "merl", "brdf", "store",
            ][..],
        ),
    ]);
    let mut wrong = Vec::new();
    for (module, ok) in &allowed {
        for p in rust_files(&Path::new(ROOT).join("src").join(module)) {
            for r in crate_refs(&non_test(&read(&p)), "crate::") {
                if r != *module && allowed.contains_key(r.as_str()) && !ok.contains(&r.as_str()) {
                    wrong.push(format!("{} imports crate::{r}", p.display()));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "imports against the layers: {wrong:#?}");
}

#[test]
fn the_files_of_fit_import_each_other_without_a_cycle() {
    let fit = Path::new(ROOT).join("src/fit");
    // the node of a file: its module directly under fit/ (fit/lad/band.rs is `lad`)
    let node = |p: &Path| -> Option<String> {
        let rel = p.strip_prefix(&fit).ok()?;
        let first = rel.components().next()?.as_os_str().to_str()?.to_string();
        let name = first.trim_end_matches(".rs").to_string();
        (name != "mod").then_some(name)
    };
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for p in rust_files(&fit) {
        let Some(from) = node(&p) else { continue };
        if p.file_name().is_some_and(|f| f == "tests.rs") {
            continue;
        }
        let text = non_test(&read(&p));
        let nested = p.parent() != Some(fit.as_path());
        let mut to = crate_refs(&text, "crate::fit::");
        if !nested {
            to.extend(crate_refs(&text, "super::"));
        }
        to.remove(&from);
        edges.entry(from).or_default().extend(to);
    }
    // depth-first search for a back edge
    fn visit(
        n: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match state.get(n) {
            Some(1) => {
                let i = path.iter().position(|x| x == n).unwrap_or(0);
                let mut cycle = path[i..].to_vec();
                cycle.push(n.to_string());
                return Some(cycle);
            }
            Some(_) => return None,
            None => {}
        }
        state.insert(n.to_string(), 1);
        path.push(n.to_string());
        for m in edges.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, edges, state, path) {
                return Some(c);
            }
        }
        path.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in edges.keys() {
        let cycle = visit(n, &edges, &mut state, &mut Vec::new());
        assert!(cycle.is_none(), "import cycle in fit/: {cycle:?}");
    }
    assert!(
        edges.len() >= 10,
        "the walk found the files of fit/: {edges:?}"
    );
}

/// The README, every file of docs/ and every source file.
fn texts() -> Vec<(PathBuf, String)> {
    let root = Path::new(ROOT);
    let mut files = vec![root.join("README.md")];
    for e in std::fs::read_dir(root.join("docs")).unwrap() {
        files.push(e.unwrap().path());
    }
    files.extend(rust_files(&root.join("src")));
    files.into_iter().map(|p| (p.clone(), read(&p))).collect()
}

#[test]
fn nothing_points_outside_the_repository() {
    let outside: Vec<String> = texts()
        .into_iter()
        .filter(|(_, t)| t.contains("../shared"))
        .map(|(p, _)| p.display().to_string())
        .collect();
    assert!(outside.is_empty(), "files citing ../shared: {outside:?}");
}

/// A word of 7 to 40 hex digits with a letter and a digit in it: what a commit hash looks like
/// (a sha256 is 64 digits; decimals have no letter; words have no digit). A word right after a
/// decimal point is the fraction of a number (2.344793624253e0), not a hash.
fn commit_hashes(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut start = None;
    let chars: Vec<char> = text.chars().chain(std::iter::once(' ')).collect();
    for (i, c) in chars.iter().enumerate() {
        match (start, c.is_ascii_alphanumeric()) {
            (None, true) => start = Some(i),
            (Some(s), false) => {
                let w: String = chars[s..i].iter().collect();
                let fraction = s > 0 && chars[s - 1] == '.';
                if !fraction
                    && (7..=40).contains(&w.len())
                    && w.chars()
                        .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase())
                    && w.chars().any(|c| c.is_ascii_digit())
                    && w.chars().any(|c| c.is_ascii_alphabetic())
                {
                    out.push(w);
                }
                start = None;
            }
            _ => {}
        }
    }
    out
}

#[test]
fn the_readme_and_docs_hold_no_commit_hash() {
    assert_eq!(
        commit_hashes("fixed in 3462a09, see 7149f58b."),
        ["3462a09", "7149f58b"]
    );
    assert!(
        commit_hashes("sha256 326addd14cf8e3ecc26317ec3aab41e0ae8aa089ecac9747d66fd8ddc0367cf7")
            .is_empty()
    );
    assert!(commit_hashes("0.13473355073034469 2.344793624253e0 decade facade").is_empty());
    let found: Vec<String> = texts()
        .into_iter()
        .filter(|(p, _)| p.extension().is_some_and(|x| x == "md"))
        .flat_map(|(p, t)| {
            commit_hashes(&t)
                .into_iter()
                .map(move |h| format!("{}: {h}", p.display()))
        })
        .collect();
    assert!(found.is_empty(), "commit hashes: {found:?}");
}

#[test]
fn job_status_is_compared_as_a_string_only_in_the_store() {
    let statuses = ["queued", "running", "succeeded", "failed", "cancelled"];
    let mut found = Vec::new();
    for p in rust_files(&Path::new(ROOT).join("src")) {
        if p.components().any(|c| c.as_os_str() == "store") {
            continue;
        }
        let code = non_test(&read(&p));
        for s in statuses {
            for pat in [
                format!("== \"{s}\""),
                format!("!= \"{s}\""),
                format!("\"{s}\" =>"),
                format!("\"{s}\" |"),
            ] {
                if code.contains(&pat) {
                    found.push(format!("{}: {pat}", p.display()));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "status strings compared outside store/: {found:?}"
    );
}
