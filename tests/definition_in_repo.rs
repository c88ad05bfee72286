//! The normative definition lives in the repository: code and shaders cite
//! docs/method.md, never the shared METHOD-SPEC.md outside it, and the page
//! carries each of the definition's sections.
use std::path::Path;

fn files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files(&path, out);
        } else if path
            .extension()
            .is_some_and(|e| ["rs", "glsl", "comp", "h", "c", "py", "sh"].contains(&e.to_str().unwrap()))
        {
            out.push(path);
        }
    }
}

#[test]
fn code_cites_docs_method_md_not_the_shared_spec() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut all = vec![];
    for dir in ["src", "glsl", "include", "examples", "benches", "tools"] {
        if root.join(dir).is_dir() {
            files(&root.join(dir), &mut all);
        }
    }
    assert!(all.len() > 50, "source files found: {}", all.len());
    let cited: Vec<_> = all
        .iter()
        .filter(|p| std::fs::read_to_string(p).unwrap_or_default().contains("METHOD-SPEC"))
        .map(|p| p.strip_prefix(root).unwrap().display().to_string())
        .collect();
    assert!(cited.is_empty(), "cite docs/method.md instead of METHOD-SPEC.md in {cited:?}");
}

#[test]
fn docs_method_md_carries_the_whole_definition() {
    let page = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/method.md")).unwrap();
    for part in [
        "**Input.**",
        "**Parameters.**",
        "**Exact division.**",
        "**The window of a pivot**",
        "**Compatibility**",
        "**The level frame**",
        "**The mask.**",
        "**Window policies**",
        "**Scanners that see all around**",
        "**Throughput.**",
    ] {
        assert!(page.contains(part), "docs/method.md lacks {part:?}");
    }
}
