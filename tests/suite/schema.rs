//! The world format's one definition, the parser (`cobot schema` asks it), held
//! to docs/worlds.md: every field the parser takes is documented under its table
//! (and its kind), every documented field is one the parser takes, and where both
//! give a number for the default they agree.

use cobot::world::fields::{documented, fields, Field};

/// A table or a list of tables: documented by its fields.
fn container(f: &Field) -> bool {
    f.ty.starts_with("struct") || f.ty.starts_with("internally tagged")
}

fn docs() -> Vec<cobot::world::fields::Documented> {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/worlds.md")).unwrap();
    documented(&text)
}

/// `[model]` takes `[plant]`'s keys ("The same keys as `[plant]`"), and a serial
/// arm's links and advantages; a guide's path is a `[path]` table.
fn documented_as(key: &str) -> String {
    // A serial arm's `[model]` takes its `[[joints]]`' and `[[cvts]]`' keys.
    if let Some(rest) = key
        .strip_prefix("model.")
        .filter(|r| r.starts_with("joints.") || r.starts_with("cvts."))
    {
        return rest.to_string();
    }
    if let Some(rest) = key.strip_prefix("model.") {
        return format!("plant.{rest}");
    }
    if let Some(rest) = key.strip_prefix("fixtures.guides.i.path.") {
        return format!("path.{rest}");
    }
    key.to_string()
}

/// The parser's leaf fields missing from the docs, and the documented fields the
/// parser does not take; and how many leaves were compared.
fn drift(doc: &[cobot::world::fields::Documented]) -> (Vec<String>, Vec<String>, usize) {
    let parsed = fields();
    let when_as = |w: &Option<String>| {
        w.as_ref()
            .map(|w| w.replace("fixtures.guides.i.path.", "path."))
    };
    let mut missing = Vec::new();
    let mut compared = 0;
    for f in parsed
        .iter()
        .filter(|f| !container(f) && !doc_entry_of_list(&parsed, &f.key))
    {
        let (key, when) = (documented_as(&f.key), when_as(&f.when));
        if !doc.iter().any(|d| d.key == key && d.when == when) {
            missing.push(format!("{} [{:?}]", f.key, f.when));
        }
        compared += 1;
    }
    let stale = doc
        .iter()
        .filter(|d| {
            !parsed.iter().any(|f| {
                documented_as(&f.key) == d.key && (when_as(&f.when) == d.when || d.when.is_none())
            })
        })
        .map(|d| format!("{} [{:?}]", d.key, d.when))
        .collect();
    (missing, stale, compared)
}

#[test]
fn every_field_the_parser_takes_is_documented_and_every_documented_field_exists() {
    let doc = docs();
    let (missing, stale, compared) = drift(&doc);
    eprintln!(
        "{} fields parsed, {compared} leaves compared, {} documented",
        fields().len(),
        doc.len()
    );
    assert!(missing.is_empty(), "undocumented: {missing:#?}");
    assert!(stale.is_empty(), "documented but not parsed: {stale:#?}");
    assert!(compared > 150, "{compared}");
}

#[test]
fn a_field_dropped_from_the_docs_or_renamed_in_them_is_caught() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/worlds.md")).unwrap();
    let dropped: String = text
        .lines()
        .filter(|l| !l.starts_with("| `max_accel`"))
        .map(|l| format!("{l}\n"))
        .collect();
    let renamed = text.replace("| `rest_speed` |", "| `rest_sped` |");
    let (missing, stale, _) = drift(&documented(&dropped));
    assert_eq!(
        (missing, stale.len()),
        (vec!["fixtures.walls.i.max_accel [None]".to_string()], 0)
    );
    let (missing, stale, _) = drift(&documented(&renamed));
    assert_eq!(missing, vec!["fixtures.free.rest_speed [None]".to_string()]);
    assert_eq!(stale, vec!["fixtures.free.rest_sped [None]".to_string()]);
}

/// A list of tables (its entries' fields are documented, not the list).
fn doc_entry_of_list(parsed: &[Field], key: &str) -> bool {
    let entry = format!("{key}.i.");
    parsed.iter().any(|f| f.key.starts_with(&entry))
}

#[test]
fn the_documented_defaults_are_the_parsers() {
    let (parsed, doc) = (fields(), docs());
    let mut compared = 0;
    let mut differ = Vec::new();
    for f in &parsed {
        let Some(default) = f.default.as_ref().and_then(|d| d.parse::<f64>().ok()) else {
            continue;
        };
        let key = documented_as(&f.key);
        for d in doc.iter().filter(|d| d.key == key && d.when == f.when) {
            let Some(dd) = d
                .default
                .as_ref()
                .and_then(|x| x.trim().parse::<f64>().ok())
            else {
                continue;
            };
            if dd != default {
                differ.push(format!("{}: parser {default}, docs {dd}", f.key));
            }
            compared += 1;
        }
    }
    eprintln!("{compared} defaults compared");
    assert!(differ.is_empty(), "{differ:#?}");
    assert!(compared >= 15, "{compared}");
}

#[test]
fn cobot_schema_prints_every_field_with_its_documentation() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args(["schema", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let entries = v.as_array().unwrap();
    assert_eq!(entries.len(), fields().len());
    let get = |key: &str, when: Option<&str>| {
        entries
            .iter()
            .find(|e| e["key"] == key && e["when"].as_str() == when)
            .unwrap_or_else(|| panic!("no {key}"))
    };
    let dt = get("sim.dt", None);
    assert_eq!(
        (dt["ty"].as_str(), dt["default"].as_str()),
        (Some("f64"), Some("0.001"))
    );
    let k = get("operator.stiffness", Some("operator.kind = \"human\""));
    assert_eq!(k["documented_default"], "400");
    assert!(k["rule"].as_str().unwrap().contains("N/m"));
    // A value the minimal world gives is not a default.
    assert!(get("cobot", None)["default"].is_null());
    let documented = entries.iter().filter(|e| !e["meaning"].is_null()).count();
    eprintln!("{} fields, {documented} with a meaning", entries.len());
    assert!(documented >= 150, "{documented}");
    // The text speaks of tables, not of the code's types.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cobot"))
        .arg("schema")
        .output()
        .unwrap();
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("plant\n    takes    a table\n"), "{text}");
    assert!(!text.contains("struct ") && !text.contains("internally tagged"));
}

/// docs/metrics.md's table names every field of the `--json` summary, and
/// only those: the summaries of worlds that between them fill every optional
/// field (obstacles, a person, a payload, faults, a path that settles).
#[test]
fn the_metrics_table_names_every_summary_field() {
    let mut fields = std::collections::BTreeSet::new();
    for world in [
        "scooter_obstacle",
        "study_walls",
        "jib_load",
        "scooter_helix",
        "fault_servo_stuck",
    ] {
        let o = crate::common::cli::cobot(&["run", world, "--json"]);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("a JSON summary");
        fields.extend(v.as_object().unwrap().keys().cloned());
    }
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/metrics.md")).unwrap();
    // The table's first column: one or more `field` names a row.
    let mut documented = std::collections::BTreeSet::new();
    for row in text.lines().filter(|l| l.starts_with("| `")) {
        let first = row.split('|').nth(1).unwrap();
        documented.extend(first.split('`').skip(1).step_by(2).map(str::to_string));
    }
    let undocumented: Vec<_> = fields.difference(&documented).collect();
    let unknown: Vec<_> = documented.difference(&fields).collect();
    assert!(
        undocumented.is_empty() && unknown.is_empty(),
        "in the summary, not in docs/metrics.md: {undocumented:?}; in docs/metrics.md, not in any summary: {unknown:?}"
    );
}

/// docs/metrics.md's paragraph on `cobot sweep` names its metric columns in
/// the table's order, every one of them and only those (besides the statuses
/// and failure kinds it explains).
#[test]
fn the_sweep_paragraph_names_every_sweep_column_in_order() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/metrics.md")).unwrap();
    let start = text
        .find("`cobot sweep` prints, per case,")
        .expect("the paragraph");
    let end = start + text[start..].find("\n\n").expect("its end");
    let explained = [
        "cobot sweep",
        "case",
        "ok",
        "failed",
        "rejected",
        "singular",
        "diverged",
        "plant",
        "sensed_non_finite",
        "sweep",
        "cases",
        "shard",
        "K/N",
        "pandas.read_csv(f)",
    ];
    let named: Vec<&str> = text[start..end]
        .split('`')
        .skip(1)
        .step_by(2)
        .filter(|w| !explained.contains(w))
        .collect();
    let columns: Vec<&str> = cobot::sweep::table::METRICS
        .iter()
        .map(|m| m.name)
        .collect();
    assert_eq!(
        named, columns,
        "docs/metrics.md's sweep paragraph against the table"
    );
}
