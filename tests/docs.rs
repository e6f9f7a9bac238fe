//! The documentation stays true to the code: docs/scene.md's field table is `scene::fields::FIELDS`
//! row by row, every entry of `FIELDS` is a key the scene parser knows (and every key the scene
//! writer emits is in `FIELDS`), the documented defaults are the parser's, and every relative
//! link of the Markdown documents points at a file (and heading) that exists.

use microsurf::Error;
use microsurf::scene::fields::{FIELDS, FieldDoc};
use microsurf::scene::{CONDUCTOR_PRESETS, Scene};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()))
}

/// The cells of a Markdown table row (`| a | b \| c |` → `["a", "b \| c"]`), or `None` for a
/// line that is not a row.
fn cells(line: &str) -> Option<Vec<String>> {
    let line = line.trim();
    let inner = line.strip_prefix('|')?.strip_suffix('|')?;
    let mut out = Vec::new();
    let mut cell = String::new();
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                cell.push('\\');
                cell.push(chars.next().unwrap_or('|'));
            }
            '|' => out.push(std::mem::take(&mut cell).trim().to_owned()),
            c => cell.push(c),
        }
    }
    out.push(cell.trim().to_owned());
    Some(out)
}

/// The rows of the table whose header starts with `first_header`, header and separator left
/// out.
fn table_rows(text: &str, first_header: &str) -> Vec<Vec<String>> {
    let mut lines = text.lines();
    for line in lines.by_ref() {
        if cells(line).is_some_and(|c| c.first().is_some_and(|h| h == first_header)) {
            break;
        }
    }
    lines.skip(1).map_while(cells).collect::<Vec<Vec<String>>>()
}

/// docs/scene.md's field rows as (name, type, default, accepted): the rows whose first cell is
/// one backticked key (section rows such as `**[surface]**` are left out).
fn documented_fields() -> Vec<(String, String, String, String)> {
    let text = read(&root().join("docs/scene.md"));
    let rows = table_rows(&text, "Field");
    assert!(
        !rows.is_empty(),
        "docs/scene.md has no table headed `| Field |`"
    );
    rows.into_iter()
        .filter_map(|row| {
            let name = row
                .first()?
                .strip_prefix('`')?
                .strip_suffix('`')?
                .to_owned();
            assert_eq!(
                row.len(),
                5,
                "docs/scene.md row of `{name}` has not 5 cells: {row:?}"
            );
            Some((name, row[1].clone(), row[2].clone(), row[3].clone()))
        })
        .collect()
}

#[test]
fn scene_md_field_table_is_fields() {
    let documented = documented_fields();
    let code: Vec<(String, String, String, String)> = FIELDS
        .iter()
        .map(|f| {
            (
                f.name.to_owned(),
                f.ty.to_owned(),
                f.default.to_owned(),
                f.range.to_owned(),
            )
        })
        .collect();
    for (i, (doc, code)) in documented.iter().zip(&code).enumerate() {
        assert_eq!(
            doc, code,
            "row {i} of docs/scene.md's field table (left) differs from FIELDS[{i}] (right) in \
             src/scene/fields.rs"
        );
    }
    assert_eq!(
        documented.len(),
        code.len(),
        "docs/scene.md documents {} keys, FIELDS has {}",
        documented.len(),
        code.len()
    );
}

#[test]
fn scene_md_preset_table_is_the_presets() {
    let text = read(&root().join("docs/scene.md"));
    let rows = table_rows(&text, "Preset");
    let join = |v: &[f64]| {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let code: Vec<Vec<String>> = CONDUCTOR_PRESETS
        .iter()
        .map(|p| vec![format!("`{}`", p.name), join(&p.eta), join(&p.k)])
        .collect();
    assert_eq!(
        rows, code,
        "docs/scene.md's preset table against CONDUCTOR_PRESETS"
    );
}

/// A minimal valid scene as dotted-key lines, with `key` set to `value` and the context the
/// key needs (another Fresnel mode, the other α axis) so that the value itself is judged.
fn scene_with(key: &str, value: &str) -> String {
    let mut lines: Vec<(String, String)> = vec![("surface.alpha".into(), "0.3".into())];
    fn set(lines: &mut Vec<(String, String)>, k: &str, v: &str) {
        lines.retain(|(old, _)| old != k);
        lines.push((k.to_owned(), v.to_owned()));
    }
    match key {
        "surface.alpha_x" | "surface.alpha_y" => {
            lines = vec![(
                if key == "surface.alpha_x" {
                    "surface.alpha_y"
                } else {
                    "surface.alpha_x"
                }
                .to_owned(),
                "0.3".to_owned(),
            )];
        }
        "material.f0" => set(&mut lines, "material.fresnel", "\"schlick\""),
        "material.eta" => {
            set(&mut lines, "material.fresnel", "\"conductor\"");
            set(&mut lines, "material.k", "1.0");
        }
        "material.k" => {
            set(&mut lines, "material.fresnel", "\"conductor\"");
            set(&mut lines, "material.eta", "1.0");
        }
        "material.preset" => set(&mut lines, "material.fresnel", "\"conductor\""),
        _ => {}
    }
    if let Some(sub) = key.strip_prefix("beam.incident[].") {
        let other = if sub == "theta_i_deg" {
            "phi_i_deg"
        } else {
            "theta_i_deg"
        };
        set(
            &mut lines,
            "beam.incident",
            &format!("[{{ {sub} = {value}, {other} = 0.0 }}]"),
        );
    } else {
        set(&mut lines, key, value);
    }
    lines.iter().map(|(k, v)| format!("{k} = {v}\n")).collect()
}

/// A value of `f`'s type that the parser must refuse.
fn invalid_value(f: &FieldDoc) -> &'static str {
    match f.ty {
        "float" | "float or list" => "nan",
        "integer" => "-1",
        "bool" => "\"maybe\"",
        "string" => "\"no-such-value\"",
        "list of strings" => "[]",
        t if t.starts_with("list of `{") => "[]",
        t => panic!(
            "FIELDS entry `{}` has a type this test does not know: {t:?}",
            f.name
        ),
    }
}

/// `beam.incident[3].theta_i_deg` → `beam.incident[].theta_i_deg`.
fn without_indices(field: &str) -> String {
    let mut out = String::new();
    let mut in_index = false;
    for c in field.chars() {
        match c {
            '[' => {
                in_index = true;
                out.push('[');
            }
            ']' => {
                in_index = false;
                out.push(']');
            }
            _ if in_index => {}
            c => out.push(c),
        }
    }
    out
}

#[test]
fn every_documented_key_is_known_to_the_parser() {
    for f in FIELDS {
        let text = scene_with(f.name, invalid_value(f));
        let err = Scene::from_toml_str(&text, "docs.toml")
            .err()
            .unwrap_or_else(|| panic!("`{}` = an invalid value was accepted:\n{text}", f.name));
        match &err {
            Error::InvalidField { field, .. } => {
                let field = without_indices(field);
                let name = without_indices(f.name);
                assert!(
                    field == name || field.starts_with(&format!("{name}[")),
                    "`{}` set to an invalid value gave an error about `{field}`: {err}\n{text}",
                    f.name
                );
            }
            // A wrong TOML type (a bool given as a string) is refused by the schema itself,
            // which says what it expected; an unknown key would say "unknown field".
            Error::SceneSyntax { message, .. } => {
                assert!(
                    !message.contains("unknown field") && message.contains("invalid type"),
                    "`{}` is not a key the parser knows: {err}\n{text}",
                    f.name
                );
                let last = f.name.rsplit('.').next().unwrap_or(f.name);
                assert!(
                    message.contains(last),
                    "the error does not show `{last}`: {err}"
                );
            }
            other => panic!("`{}`: unexpected error {other}", f.name),
        }
    }
}

/// Every key of a TOML document as a dotted name, list-of-table entries as `name[].key`.
fn keys(table: &toml::Table, prefix: &str, out: &mut BTreeSet<String>) {
    for (k, v) in table {
        let name = format!("{prefix}{k}");
        match v {
            toml::Value::Table(t) => keys(t, &format!("{name}."), out),
            toml::Value::Array(items) if items.iter().any(toml::Value::is_table) => {
                out.insert(name.clone());
                for item in items {
                    if let toml::Value::Table(t) = item {
                        keys(t, &format!("{name}[]."), out);
                    }
                }
            }
            _ => {
                out.insert(name);
            }
        }
    }
}

/// Scenes that between them make the writer emit every key: isotropic and anisotropic, every
/// Fresnel mode, a preset, and incident directions that are not a product.
const WRITER_SCENES: &[&str] = &[
    "surface.alpha = 0.3\n",
    "surface.alpha_x = 0.2\nsurface.alpha_y = 0.3\nmaterial.fresnel = \"schlick\"\nmaterial.f0 = 0.04\n",
    "surface.alpha = 0.3\nmaterial.fresnel = \"conductor\"\nmaterial.eta = 0.2\nmaterial.k = 3.0\n",
    "surface.alpha = 0.3\nmaterial.fresnel = \"conductor\"\nmaterial.preset = \"gold\"\n\
     beam.incident = [{ theta_i_deg = 0.0, phi_i_deg = 0.0 }, { theta_i_deg = 30.0, phi_i_deg = 90.0 }]\n",
    "surface.alpha = 0.3\nsurface.spectrum = \"power_law\"\nsurface.hurst = 0.6\nsurface.cutoff_length = 0.02\n",
    "surface.heightmap = \"examples/maps/small-grid.txt\"\nsurface.pixel_size = 12.5\nsurface.z_scale = 1.0\nsurface.periodize = \"mirror\"\n",
];

#[test]
fn every_key_the_scene_writer_emits_is_documented() {
    let documented: BTreeSet<&str> = FIELDS.iter().map(|f| f.name).collect();
    let mut written = BTreeSet::new();
    for text in WRITER_SCENES {
        let scene = Scene::from_toml_str(text, "docs.toml").expect("a valid scene");
        let toml_text = scene.to_toml_string();
        let table: toml::Table = toml_text.parse().expect("the writer's TOML parses");
        keys(&table, "", &mut written);
    }
    let missing: Vec<&String> = written
        .iter()
        .filter(|k| !documented.contains(k.as_str()))
        .collect();
    assert!(
        missing.is_empty(),
        "keys the scene writer emits but FIELDS (and docs/scene.md) do not document: {missing:?}"
    );
    // Every documented key except the alternatives of another one is written by some scene.
    let unwritten: Vec<&&str> = documented
        .iter()
        .filter(|k| !written.contains(**k))
        .collect();
    assert!(
        unwritten.is_empty(),
        "FIELDS documents keys no scene above writes (add a scene that uses them): {unwritten:?}"
    );
}

/// The first backticked literal of a default cell (`` `32` with masking `` → `32`), read as a
/// TOML value.
fn default_literal(cell: &str) -> Option<toml::Value> {
    let rest = cell.strip_prefix('`')?;
    let literal = &rest[..rest.find('`')?];
    let doc: toml::Table = format!("v = {literal}").parse().ok()?;
    doc.get("v").cloned()
}

/// `documented` equals `written`, numbers compared as numbers and a scalar standing for a list
/// of equal values (a broadcast per-channel value, a one-element angle list).
fn same_value(documented: &toml::Value, written: &toml::Value) -> bool {
    use toml::Value::{Array, Float, Integer};
    match (documented, written) {
        (Integer(a), Float(b)) | (Float(b), Integer(a)) => *a as f64 == *b,
        (Array(a), Array(b)) => {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same_value(x, y))
        }
        (scalar, Array(b)) if !matches!(scalar, Array(_)) => {
            !b.is_empty() && b.iter().all(|y| same_value(scalar, y))
        }
        (a, b) => a == b,
    }
}

#[test]
fn documented_defaults_are_the_parsers() {
    let scene = Scene::from_toml_str("surface.alpha = 0.3\n", "docs.toml").expect("valid");
    let written: toml::Table = scene.to_toml_string().parse().expect("parses");
    let mut checked = 0;
    for f in FIELDS {
        let Some(documented) = default_literal(f.default) else {
            continue;
        };
        let mut value = Some(&written);
        let mut leaf = None;
        let parts: Vec<&str> = f.name.split('.').collect();
        for (i, part) in parts.iter().enumerate() {
            let table = value.take().expect("a table on the way");
            let v = table
                .get(*part)
                .unwrap_or_else(|| panic!("the default scene does not write `{}`", f.name));
            if i + 1 == parts.len() {
                leaf = Some(v);
            } else {
                value = v.as_table();
            }
        }
        let leaf = leaf.expect("a value");
        assert!(
            same_value(&documented, leaf),
            "`{}`: documented default {documented} but the parser fills in {leaf}",
            f.name
        );
        checked += 1;
    }
    assert!(checked >= 15, "only {checked} defaults could be checked");
}

/// GitHub's anchor of a heading: lower case, punctuation dropped, spaces as `-`.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

fn anchors(text: &str) -> BTreeSet<String> {
    let mut fenced = false;
    let mut out = BTreeSet::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            out.insert(slug(line.trim_start_matches('#')));
        }
    }
    out
}

/// The targets of the inline links and images `[text](target)` outside code.
fn link_targets(text: &str) -> Vec<String> {
    let mut fenced = false;
    let mut out = Vec::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        // Inline code spans are not links.
        let prose: String = line
            .split('`')
            .enumerate()
            .filter(|(i, _)| i % 2 == 0)
            .map(|(_, s)| s)
            .collect::<Vec<_>>()
            .join(" ");
        let mut rest = prose.as_str();
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let Some(end) = after.find(')') else { break };
            out.push(after[..end].trim().to_owned());
            rest = &after[end..];
        }
    }
    out
}

/// README.md, ARCHITECTURE.md, benches/README.md and docs/*.md.
fn documents() -> Vec<PathBuf> {
    let root = root();
    let mut docs = vec![
        root.join("README.md"),
        root.join("ARCHITECTURE.md"),
        root.join("benches/README.md"),
    ];
    let mut in_docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("a docs directory")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    in_docs.sort();
    docs.extend(in_docs);
    docs
}

#[test]
fn relative_links_point_at_existing_files() {
    let mut checked = 0;
    let mut broken = Vec::new();
    for doc in documents() {
        let text = read(&doc);
        let dir = doc.parent().expect("a parent directory");
        for target in link_targets(&text) {
            let target = target.trim_start_matches('<').trim_end_matches('>');
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            let (path, anchor) = match target.split_once('#') {
                Some((p, a)) => (p, Some(a)),
                None => (target, None),
            };
            let file = if path.is_empty() {
                doc.clone()
            } else {
                dir.join(path)
            };
            checked += 1;
            if !file.exists() {
                broken.push(format!(
                    "{}: ({target}): no file {}",
                    doc.display(),
                    file.display()
                ));
                continue;
            }
            if let Some(anchor) = anchor
                && file.extension().is_some_and(|x| x == "md")
                && !anchors(&read(&file)).contains(anchor)
            {
                broken.push(format!(
                    "{}: ({target}): no heading #{anchor}",
                    doc.display()
                ));
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
    assert!(checked >= 10, "only {checked} relative links found");
}

#[test]
fn readme_keeps_the_ci_test_command() {
    let readme = read(&root().join("README.md"));
    assert!(
        readme.lines().any(|l| l.trim() == "cargo test --release"),
        "README.md must show `cargo test --release` on a line of its own (CI runs exactly it)"
    );
    assert!(readme.lines().any(|l| l.trim() == "cargo run --release"));
    assert!(
        readme.lines().count() < 180,
        "README.md has {} lines; the details belong in docs/",
        readme.lines().count()
    );
}

#[test]
fn link_anchor_and_cell_parsers_find_what_they_should() {
    // The checks above would pass vacuously if these found nothing.
    let text = "# A title: (with) `code`\n\nSee [x](docs/a.md#b-c) and `[not](a link)`.\n\
                ```\n[inside](code.md)\n```\n";
    assert_eq!(link_targets(text), vec!["docs/a.md#b-c".to_owned()]);
    assert!(anchors(text).contains("a-title-with-code"));
    assert_eq!(
        cells(r"| `a` | b \| c | |"),
        Some(vec!["`a`".into(), r"b \| c".into(), String::new()])
    );
}
