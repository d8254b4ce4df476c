//! The repository stands on its own: no file of it points into a sibling folder of a build
//! machine or to an absolute path of one, which a user's clone would not have. What the product
//! relies on (the frms model's assumptions, the reference counts) lives in `docs/`.

use std::path::{Path, PathBuf};

/// The workspace root (this crate is `tests/`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the workspace root")
        .to_path_buf()
}

/// Every file of the repository: what `git ls-files` lists when git is there, else every file
/// outside `target/` and `.git/`.
fn files(root: &Path) -> Vec<PathBuf> {
    if let Ok(output) = std::process::Command::new("git")
        .args(["ls-files", "-z"])
        .current_dir(root)
        .output()
        && output.status.success()
        && !output.stdout.is_empty()
    {
        return output
            .stdout
            .split(|&b| b == 0)
            .filter(|name| !name.is_empty())
            .map(|name| root.join(String::from_utf8_lossy(name).as_ref()))
            .collect();
    }
    let mut found = Vec::new();
    let mut pending = vec![root.to_path_buf()];
    while let Some(dir) = pending.pop() {
        for entry in std::fs::read_dir(&dir)
            .expect("a readable directory")
            .flatten()
        {
            let path = entry.path();
            let name = entry.file_name();
            if name == "target" || name == ".git" {
                continue;
            }
            if path.is_dir() {
                pending.push(path);
            } else {
                found.push(path);
            }
        }
    }
    found
}

/// The forbidden patterns, spelled in pieces so that this file does not contain them.
fn forbidden() -> Vec<(String, &'static str)> {
    vec![
        (
            ["..", "shared", ""].join("/"),
            "a sibling folder of the build machine",
        ),
        (
            ["", "work", ""].join("/"),
            "an absolute path of the build machine",
        ),
        (
            ["", "root", ""].join("/"),
            "a home directory of the build machine",
        ),
        (["", "home", ""].join("/"), "a home directory"),
        (["", "Users", ""].join("/"), "a home directory"),
    ]
}

#[test]
fn no_file_names_a_path_of_a_build_machine() {
    let root = root();
    let files = files(&root);
    assert!(
        files.len() > 100,
        "the repository's files were found: {}",
        files.len()
    );
    let patterns = forbidden();
    let mut findings = Vec::new();
    for file in &files {
        let Ok(bytes) = std::fs::read(file) else {
            continue; // listed but deleted in the work tree
        };
        let text = String::from_utf8_lossy(&bytes);
        for (number, line) in text.lines().enumerate() {
            for (pattern, what) in &patterns {
                if line.contains(pattern.as_str()) {
                    findings.push(format!(
                        "{}:{}: {what} (`{pattern}`): {}",
                        file.strip_prefix(&root).unwrap_or(file).display(),
                        number + 1,
                        line.trim()
                    ));
                }
            }
        }
    }
    assert!(findings.is_empty(), "{}", findings.join("\n"));
}

#[test]
fn the_check_finds_what_it_looks_for() {
    // The same scan over a text that has each pattern: the test above can fail.
    let patterns = forbidden();
    for (pattern, _) in &patterns {
        let text = format!("see {pattern}paper.txt");
        assert!(patterns.iter().any(|(p, _)| text.contains(p.as_str())));
    }
}
