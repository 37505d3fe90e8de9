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
