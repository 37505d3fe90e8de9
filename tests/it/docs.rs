//! The documentation a user who clones the repository reads: it is all in
//! the repository, and every document the README links is there.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The text files under `dir` (recursively) whose names end with one of
/// `exts`, leaving out build output and virtual environments.
fn files(dir: &Path, exts: &[&str], out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if path.is_dir() {
            if !["target", ".git", "__pycache__", ".venv"].contains(&name.as_str()) {
                files(&path, exts, out);
            }
        } else if exts.iter().any(|e| name.ends_with(e)) {
            out.push(path);
        }
    }
}

#[test]
fn nothing_points_outside_the_repository() {
    // The project's working tree had the shared data beside it; a user's
    // clone does not. No document, source comment, script or fixture note
    // may send a reader there.
    let mut all = Vec::new();
    for dir in [
        "docs",
        "fixtures",
        "examples",
        "src",
        "python",
        "recordings",
        "tests",
        "benches",
        ".ci",
    ] {
        files(
            &root().join(dir),
            &[".md", ".rs", ".py", ".toml", ".sh", ".ipynb", "run"],
            &mut all,
        );
    }
    all.push(root().join("README.md"));
    assert!(all.len() > 50, "only {} files found", all.len());
    let this = root().join("tests/it/docs.rs");
    for path in all.iter().filter(|p| **p != this) {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        for (k, line) in text.lines().enumerate() {
            assert!(
                !line.contains("../shared"),
                "{}:{}: {line}",
                path.display(),
                k + 1
            );
        }
    }
}

#[test]
fn every_document_the_readme_links_is_in_the_repository() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let mut links = Vec::new();
    let mut rest = readme.as_str();
    while let Some(i) = rest.find("](") {
        let tail = &rest[i + 2..];
        let end = tail.find(')').unwrap_or(tail.len());
        links.push(tail[..end].to_string());
        rest = &tail[end..];
    }
    let local: Vec<&String> = links
        .iter()
        .filter(|l| !l.starts_with("http") && !l.starts_with('#'))
        .collect();
    for want in ["docs/rig-file.md", "docs/model.md", "docs/laws.md"] {
        assert!(
            local.iter().any(|l| l.starts_with(want)),
            "README does not link {want}"
        );
    }
    for link in local {
        let file = link.split('#').next().unwrap();
        assert!(
            root().join(file).exists(),
            "README links {link}, which is not in the repository"
        );
    }
    // The model's document cites the seed paper in full.
    let model = std::fs::read_to_string(root().join("docs/model.md")).unwrap();
    let words: Vec<&str> = model.split_whitespace().collect();
    let model = words.join(" ");
    for part in [
        "J. Awrejcewicz and P. Olejnik",
        "Friction pair modeling by a 2-DOF system",
        "International Journal of Bifurcation and Chaos 15(6), 2005",
    ] {
        assert!(model.contains(part), "docs/model.md does not cite {part:?}");
    }
}

#[test]
fn docs_laws_holds_every_built_in_form_as_its_definition_gives_it() {
    // Each form's formula and parameter table (names, units, fitted or
    // fixed, meaning) are written by its definition (`Form::doc_entry`):
    // the page cannot drift from the code.
    let page = std::fs::read_to_string(root().join("docs/laws.md")).unwrap();
    for form in frictionlab::model::form::BUILT_IN {
        let heading = format!("## `{}`", form.name());
        let at = page
            .find(&heading)
            .unwrap_or_else(|| panic!("docs/laws.md has no section {heading}"));
        let entry = form.doc_entry();
        assert!(
            page[at..].contains(&entry),
            "docs/laws.md, section {heading}, should hold:\n{entry}"
        );
    }
}

/// The library's non-test source of `path` with `#[cfg(test)]` modules and
/// line comments removed.
fn non_test_source(path: &Path) -> String {
    let mut s = std::fs::read_to_string(path).unwrap();
    while let Some(at) = s.find("#[cfg(test)]") {
        let rest = &s[at..];
        // A test module's block (brace-matched), or the one item after the
        // attribute (a `mod tests;` line).
        let end = match (rest.find('{'), rest.find(';')) {
            (Some(open), semi) if semi.is_none_or(|s| open < s) => {
                let mut depth = 0;
                let mut end = rest.len();
                for (k, ch) in rest[open..].char_indices() {
                    match ch {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = open + k + 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                end
            }
            (_, Some(semi)) => semi + 1,
            _ => rest.len(),
        };
        s.replace_range(at..at + end, "");
    }
    s.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn layers_point_one_way() {
    // docs/architecture.md lists the library's modules lowest first; each
    // may use only those listed before it.
    let page = std::fs::read_to_string(root().join("docs/architecture.md")).unwrap();
    let block = page
        .split("```text\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("docs/architecture.md has the layers in a text block");
    let order: Vec<&str> = block
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let src = root().join("src");
    let mut listed: Vec<String> = std::fs::read_dir(&src)
        .unwrap()
        .filter_map(|e| {
            let e = e.unwrap();
            let name = e.file_name().into_string().unwrap();
            let module = name.strip_suffix(".rs").unwrap_or(&name).to_string();
            (!["lib", "main", "cli"].contains(&module.as_str())).then_some(module)
        })
        .collect();
    listed.sort();
    let mut documented: Vec<String> = order.iter().map(|s| s.to_string()).collect();
    documented.sort();
    assert_eq!(
        documented, listed,
        "docs/architecture.md lists every module of src/ once"
    );
    let rank = |m: &str| order.iter().position(|o| *o == m);
    let mut upward = Vec::new();
    let mut stack = vec![src.clone()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let path = e.unwrap().path();
            if path.is_dir() {
                if path.file_name().unwrap() != "tests" {
                    stack.push(path);
                }
                continue;
            }
            let rel = path.strip_prefix(&src).unwrap();
            let top = rel
                .components()
                .next()
                .unwrap()
                .as_os_str()
                .to_str()
                .unwrap();
            let top = top.strip_suffix(".rs").unwrap_or(top);
            let Some(own) = rank(top) else { continue };
            if path.extension().is_none_or(|x| x != "rs") || path.file_name().unwrap() == "tests.rs"
            {
                continue;
            }
            let text = non_test_source(&path);
            for (k, _) in text.match_indices("crate::") {
                let name: String = text[k + 7..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                // `crate::Error` and `crate::Result` are the error layer's.
                let name = if name == "Error" || name == "Result" {
                    "error".to_string()
                } else {
                    name
                };
                if let Some(used) = rank(&name) {
                    if used > own {
                        upward.push(format!("{} uses crate::{name}", rel.display()));
                    }
                }
            }
        }
    }
    upward.sort();
    upward.dedup();
    assert!(
        upward.is_empty(),
        "imports from a layer above:\n{}",
        upward.join("\n")
    );
}

#[test]
fn docs_laws_holds_every_dynamic_law_as_its_definition_gives_it() {
    let page = std::fs::read_to_string(root().join("docs/laws.md")).unwrap();
    for law in frictionlab::model::dynamic::BUILT_IN {
        let heading = format!("## Dynamic law `{}`", law.name());
        let at = page
            .find(&heading)
            .unwrap_or_else(|| panic!("docs/laws.md has no section {heading}"));
        let entry = law.doc_entry();
        assert!(
            page[at..].contains(&entry),
            "docs/laws.md, section {heading}, should hold:\n{entry}"
        );
    }
}
