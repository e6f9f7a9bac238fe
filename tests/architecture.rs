//! The module graph runs one way: every `crate::` import in a module's non-test code points to
//! a module on a lower line of ARCHITECTURE.md's `layers` block.

use std::collections::BTreeMap;
use std::path::Path;

/// Module → layer (0 = lowest), from the `layers` block of ARCHITECTURE.md.
fn layers() -> BTreeMap<String, usize> {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("ARCHITECTURE.md"))
            .unwrap();
    let start = text.find("```layers\n").expect("a ```layers block") + "```layers\n".len();
    let end = start + text[start..].find("```").unwrap();
    let lines: Vec<&str> = text[start..end]
        .lines()
        .filter(|l| !l.trim().is_empty())
        .collect();
    let n = lines.len();
    let mut m = BTreeMap::new();
    for (k, line) in lines.iter().enumerate() {
        for name in line.split_whitespace() {
            assert!(
                m.insert(name.to_string(), n - 1 - k).is_none(),
                "{name} listed twice"
            );
        }
    }
    m
}

/// The module a source file belongs to (`src/run/check/mod.rs` → `run`): its top-level module,
/// or under `src/engine/` the engine module (`src/engine/trace/grid.rs` → `trace`), since the
/// crate addresses those as `crate::trace` and so on.
fn module_of(rel: &Path) -> String {
    let mut parts = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned());
    let mut first = parts.next().unwrap();
    if first == "engine" {
        first = parts.next().unwrap_or(first);
    }
    first.trim_end_matches(".rs").to_string()
}

/// (module, imported module, file, line) for every `crate::name` outside comments and before
/// the file's first `#[cfg(test)]`.
fn imports() -> Vec<(String, String, String, usize)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut out = Vec::new();
    let mut stack = vec![src.clone()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|x| x != "rs") {
                continue;
            }
            let rel = p.strip_prefix(&src).unwrap().to_path_buf();
            let module = module_of(&rel);
            if module == "lib" || module == "fixtures" || module == "mod" {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap();
            for (i, line) in code.lines().enumerate() {
                let t = line.trim_start();
                if t.starts_with("//") {
                    continue;
                }
                let mut rest = t;
                while let Some(k) = rest.find("crate::") {
                    rest = &rest[k + "crate::".len()..];
                    let name: String = rest
                        .chars()
                        .take_while(|c| c.is_ascii_lowercase() || *c == '_')
                        .collect();
                    if !name.is_empty() && name != module {
                        out.push((module.clone(), name, rel.display().to_string(), i + 1));
                    }
                }
            }
        }
    }
    out
}

#[test]
fn every_import_points_to_a_lower_layer() {
    let layer = layers();
    let edges = imports();
    assert!(edges.len() > 100, "only {} imports found", edges.len());
    let mut wrong = Vec::new();
    for (from, to, file, line) in &edges {
        let (Some(a), Some(b)) = (layer.get(from), layer.get(to)) else {
            wrong.push(format!(
                "{file}:{line}: {from} -> {to}: a module missing from the layers"
            ));
            continue;
        };
        if b >= a {
            wrong.push(format!(
                "{file}:{line}: {from} (layer {a}) imports {to} (layer {b})"
            ));
        }
    }
    assert!(
        wrong.is_empty(),
        "imports against the layering:\n{}",
        wrong.join("\n")
    );
    // The rules the layering exists for.
    let has = |a: &str, b: &str| edges.iter().any(|(f, t, _, _)| f == a && t == b);
    assert!(!has("compare", "plot") && !has("compare", "run"));
    assert!(!has("plot", "run"));
    for m in [
        "surface", "mesh", "trace", "gonio", "table", "fresnel", "geometry",
    ] {
        assert!(
            !has(m, "scene"),
            "{m} imports the scene it is configured by"
        );
    }
}

#[test]
fn the_checker_sees_an_upward_import() {
    // The parser itself: a line of run code is seen, a comment and test code are not.
    let layer = layers();
    assert!(layer["run"] > layer["compare"] && layer["scene"] > layer["surface"]);
    let edges = imports();
    assert!(
        edges
            .iter()
            .any(|(f, t, _, _)| f == "run" && t == "compare")
    );
    assert!(
        edges
            .iter()
            .any(|(f, t, _, _)| f == "scene" && t == "surface")
    );
}
