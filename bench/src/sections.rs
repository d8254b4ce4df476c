//! The sections of `BENCHMARKS.md` that a program of this crate owns: each program rewrites
//! its own section (from its `## ` heading to the next one) and leaves the others as they are.

/// `old` with its section under `heading` replaced by `section` (up to the next `## `
/// heading), or with `section` inserted before the "Reading" section (at the end when there
/// is none).
pub fn splice(old: &str, heading: &str, section: &str) -> String {
    if let Some(start) = old.find(heading) {
        let after = start + heading.len();
        let end = old[after..]
            .find("\n## ")
            .map_or(old.len(), |i| after + i + 1);
        return format!("{}{section}\n{}", &old[..start], &old[end..]);
    }
    match old.find("## Reading") {
        Some(reading) => format!("{}{section}\n{}", &old[..reading], &old[reading..]),
        None => format!("{old}\n{section}"),
    }
}

/// Prints `section` (with `print_only`) or writes it into the workspace's `BENCHMARKS.md`
/// under `heading` ([`splice`]).
pub fn publish(heading: &str, section: &str, print_only: bool) -> anyhow::Result<()> {
    use anyhow::Context as _;
    if print_only {
        print!("{section}");
        return Ok(());
    }
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../BENCHMARKS.md");
    let old =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    std::fs::write(&path, splice(&old, heading, section))
        .with_context(|| format!("writing {}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// The section of `old` under `heading`, up to the next `## ` heading, if there is one.
pub fn section<'a>(old: &'a str, heading: &str) -> Option<&'a str> {
    let start = old.find(heading)?;
    let after = start + heading.len();
    let end = old[after..]
        .find("\n## ")
        .map_or(old.len(), |i| after + i + 1);
    Some(old[start..end].trim_end())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_section_is_replaced_in_place_or_inserted_before_reading() {
        let old = "# B\n\n## A\n\nold a\n## C\n\nc\n## Reading\n\nr\n";
        assert_eq!(
            splice(old, "## A", "## A\n\nnew a\n"),
            "# B\n\n## A\n\nnew a\n\n## C\n\nc\n## Reading\n\nr\n"
        );
        assert_eq!(
            splice(old, "## D", "## D\n\nd\n"),
            "# B\n\n## A\n\nold a\n## C\n\nc\n## D\n\nd\n\n## Reading\n\nr\n"
        );
        assert_eq!(section(old, "## C"), Some("## C\n\nc"));
        assert_eq!(section(old, "## D"), None);
    }
}
