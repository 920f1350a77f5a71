//! `cobot schema`: every world field, found by asking the parser itself. The
//! world's serde types (src/world/schema/) are the one definition of the
//! format: a probe field in a table draws the parser's list of the fields it
//! takes, a probe value the type it wants, a probe name the names an enum takes;
//! a tagged table (`[path]`, `[operator]`) is asked once per kind. The defaults are
//! the parsed defaults of a minimal world. docs/worlds.md gives each field's rule,
//! unit and meaning, and tests/suite/schema.rs holds the two to each other.

use super::schema::WorldFile;
use serde::Serialize;

/// One field of the world format.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Field {
    /// Dotted, list entries as `i` (`plant.wheels.i.mu`).
    pub key: String,
    /// The kind of its tagged table it belongs to (`path.kind = "circle"`).
    pub when: Option<String>,
    /// What the parser takes: `f64`, `a sequence`, `a boolean`, `u64`, `string`,
    /// a whole number in its range (`a whole number from 1 to 1000`), `one of
    /// "a", "b"`, or a table.
    pub ty: String,
    /// The value a minimal world takes when the field is left out, if the parser
    /// has one without further fields.
    pub default: Option<String>,
}

/// The smallest world the parser takes: what every probe adds to.
const BASE: &str = r#"cobot = "jib"
[path]
kind = "line"
point = [1.5, 0.0]
direction = [0.0, 1.0]
[operator]
kind = "speed"
speed = 0.5
[initial]
config = [1.5, 0.0]
direction = [0.0, 1.0]
"#;

const PROBE: &str = "zz_probe";

fn base() -> toml::Value {
    toml::Value::Table(BASE.parse::<toml::Table>().expect("the probe's base world"))
}

/// The parser's complaint about `doc` with `key` set to `value`, if it has one
/// (the world's own probe of the parser, [`super::asked`]).
fn ask(doc: &toml::Value, key: &str, value: &str) -> Option<String> {
    super::asked(doc, key, value).map(|(_, message)| message)
}

/// The backquoted names after `expected` in a serde message.
fn expected_names(msg: &str) -> Vec<String> {
    let Some(at) = msg.find("expected") else {
        return Vec::new();
    };
    msg[at..]
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

fn join(table: &str, field: &str) -> String {
    if table.is_empty() {
        field.to_string()
    } else {
        format!("{table}.{field}")
    }
}

/// A key with list indices written `i`.
fn generic(key: &str) -> String {
    key.split('.')
        .map(|p| if p.parse::<usize>().is_ok() { "i" } else { p })
        .collect::<Vec<_>>()
        .join(".")
}

/// Every field of the world format, in the parser's order.
pub fn fields() -> Vec<Field> {
    let doc = base();
    let defaults = serde_path_to_error::deserialize::<_, WorldFile>(doc.clone())
        .ok()
        .and_then(|w| toml::Value::try_from(&w).ok());
    let mut out = Vec::new();
    explore(&doc, "", None, defaults.as_ref(), &mut out);
    out
}

fn lookup<'a>(v: &'a toml::Value, key: &str) -> Option<&'a toml::Value> {
    key.split('.').try_fold(v, |v, p| match v {
        toml::Value::Table(t) => t.get(p),
        toml::Value::Array(a) => p.parse::<usize>().ok().and_then(|i| a.get(i)),
        _ => None,
    })
}

fn explore(
    doc: &toml::Value,
    table: &str,
    when: Option<&str>,
    defaults: Option<&toml::Value>,
    out: &mut Vec<Field>,
) {
    let Some(msg) = ask(doc, &join(table, PROBE), "1") else {
        return;
    };
    if msg.starts_with("missing field `kind`") {
        return tagged(doc, table, defaults, out);
    }
    if !msg.starts_with(&format!("unknown field `{PROBE}`")) {
        return;
    }
    for f in expected_names(&msg) {
        let key = join(table, &f);
        let ty = type_of(doc, &key);
        // A default is what the parser fills in: not a value the base world gives.
        let default = defaults
            .filter(|_| lookup(&base(), &key).is_none())
            .and_then(|d| lookup(d, &key))
            .filter(|v| !v.is_table())
            .map(|v| v.to_string());
        out.push(Field {
            key: generic(&key),
            when: when.map(str::to_string),
            ty: ty.clone(),
            default,
        });
        if ty.starts_with("internally tagged enum") {
            tagged(doc, &key, defaults, out);
        } else if ty.starts_with("struct") || ty == "a map" {
            explore(doc, &key, when, defaults, out);
        } else if ty == "a sequence" {
            // A list of tables: its entries' fields.
            let entry = format!("{key}.0");
            if ask(doc, &join(&entry, PROBE), "1")
                .is_some_and(|m| m.starts_with(&format!("unknown field `{PROBE}`")))
            {
                explore(doc, &entry, when, defaults, out);
            }
        }
    }
}

/// A table tagged by `kind`: the kinds the parser names, and each one's fields.
fn tagged(doc: &toml::Value, table: &str, defaults: Option<&toml::Value>, out: &mut Vec<Field>) {
    let key = join(table, "kind");
    let msg = ask(doc, &key, &format!("\"{PROBE}\"")).unwrap_or_default();
    let kinds = expected_names(&msg);
    out.push(Field {
        key: generic(&key),
        when: None,
        ty: one_of(&kinds),
        default: None,
    });
    for k in kinds {
        // The kind alone, without the base's fields of another kind.
        let mut d = doc.clone();
        // (A list entry the base does not have is made with the kind.)
        if let Some(toml::Value::Table(t)) = lookup_mut(&mut d, table) {
            t.clear();
        }
        let _ = super::apply_override(&mut d, &key, &format!("\"{k}\""));
        let when = format!("{} = \"{k}\"", generic(&key));
        // A kind's defaults: the base's when it is the base's kind.
        let same = defaults
            .and_then(|v| lookup(v, &key))
            .and_then(|v| v.as_str())
            == Some(k.as_str());
        explore(&d, table, Some(&when), defaults.filter(|_| same), out);
    }
}

fn lookup_mut<'a>(v: &'a mut toml::Value, key: &str) -> Option<&'a mut toml::Value> {
    key.split('.').try_fold(v, |v, p| match v {
        toml::Value::Table(t) => t.get_mut(p),
        toml::Value::Array(a) => p.parse::<usize>().ok().and_then(|i| a.get_mut(i)),
        _ => None,
    })
}

fn one_of(names: &[String]) -> String {
    format!(
        "one of {}",
        names
            .iter()
            .map(|n| format!("\"{n}\""))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// What the parser wants at `key`: asked by giving it a string it cannot take.
fn type_of(doc: &toml::Value, key: &str) -> String {
    let msg = ask(doc, key, &format!("\"{PROBE}\""));
    match msg {
        Some(m) if m.starts_with("invalid type: string") => {
            m.split("expected ").nth(1).unwrap_or("").trim().to_string()
        }
        Some(m) if m.starts_with(&format!("unknown variant `{PROBE}`")) => {
            one_of(&expected_names(&m))
        }
        _ => "string".into(),
    }
}

/// What docs/worlds.md says of a field: its row's cells between the key and the
/// meaning (type, rule, unit, the cobot it applies to), its default, its meaning.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Documented {
    pub key: String,
    pub when: Option<String>,
    pub rule: String,
    pub default: Option<String>,
    pub meaning: String,
}

/// docs/worlds.md, compiled in.
pub const WORLDS_DOC: &str = include_str!("../../docs/worlds.md");

/// Every field docs/worlds.md documents in a table: a `| key | ... |` table under
/// the section or paragraph naming its TOML table (`## [plant]`, "`[fixtures.free]`,
/// ..."), or a `| kind | keys | meaning |` table of a tagged table's kinds.
pub fn documented(doc: &str) -> Vec<Documented> {
    let mut out = Vec::new();
    let (mut prefix, mut when): (String, Option<String>) = (String::new(), None);
    let mut header: Vec<String> = Vec::new();
    let ticks = |s: &str| -> Vec<String> {
        s.split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_string)
            .collect()
    };
    let table_name = |t: &str| -> Option<String> {
        let t = t.trim();
        if let Some(inner) = t.strip_prefix("[[").and_then(|x| x.strip_suffix("]]")) {
            return Some(format!("{inner}.i"));
        }
        t.strip_prefix('[')
            .and_then(|x| x.strip_suffix(']'))
            .map(str::to_string)
    };
    for line in doc.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            when = None;
            header.clear();
            prefix = if h.starts_with("Top level") {
                String::new()
            } else {
                match ticks(h).first().and_then(|t| table_name(t)) {
                    Some(p) => p,
                    None => "?".into(),
                }
            };
            continue;
        }
        if let Some(h) = line.strip_prefix("### ") {
            header.clear();
            if let Some(k) = ticks(h)
                .first()
                .and_then(|t| t.strip_prefix("kind = ").map(str::to_string))
            {
                when = Some(format!("{prefix}.kind = {k}"));
            }
            continue;
        }
        if line.starts_with('`') {
            // A sub-table's paragraph, within its kind's section if there is one.
            if let Some(p) = ticks(line).first().and_then(|t| table_name(t)) {
                prefix = p;
            }
            continue;
        }
        if !line.starts_with('|') {
            header.clear();
            continue;
        }
        let cells: Vec<String> = line
            .trim_matches('|')
            .split(" | ")
            .map(|c| c.trim().to_string())
            .collect();
        if cells.iter().all(|c| c.chars().all(|ch| ch == '-')) {
            continue;
        }
        if header.is_empty() {
            header = cells;
            continue;
        }
        let name = |k: &str| {
            k.chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '.')
        };
        if header[0] == "kind" {
            // A tagged table's kinds, each with the keys it takes.
            let Some(kind) = ticks(&cells[0]).first().cloned() else {
                continue;
            };
            let key = join(&prefix, "kind");
            if !out.iter().any(|d: &Documented| d.key == key) {
                out.push(Documented {
                    key,
                    when: None,
                    rule: "the kinds of the table below".into(),
                    default: None,
                    meaning: "which kind of table this is".into(),
                });
            }
            let w = format!("{prefix}.kind = \"{kind}\"");
            for k in ticks(cells.get(1).map_or("", |c| c.as_str()))
                .iter()
                .filter(|k| name(k))
            {
                out.push(Documented {
                    key: join(&prefix, k),
                    when: Some(w.clone()),
                    rule: cells[1].clone(),
                    default: None,
                    meaning: cells.last().cloned().unwrap_or_default(),
                });
            }
            continue;
        }
        if header[0] != "key" || cells.len() < 2 {
            continue;
        }
        let d = header.iter().position(|h| h == "default");
        let meaning_at = cells.len() - 1;
        let rule = cells[1..d.unwrap_or(meaning_at).clamp(1, meaning_at)].join("; ");
        let defaults: Vec<String> = d
            .and_then(|d| cells.get(d))
            .map(|c| c.split(", ").map(str::to_string).collect())
            .unwrap_or_default();
        let keys: Vec<String> = ticks(&cells[0]).into_iter().filter(|k| name(k)).collect();
        for (i, k) in keys.iter().enumerate() {
            // `a`, `b` with defaults `1, 2`: one each; otherwise the cell as it is.
            let default = d.and_then(|d| cells.get(d)).map(|c| {
                if defaults.len() == keys.len() {
                    defaults[i].clone()
                } else {
                    c.clone()
                }
            });
            out.push(Documented {
                key: join(&prefix, k),
                when: when.clone(),
                rule: rule.clone(),
                default,
                meaning: cells[meaning_at].clone(),
            });
        }
    }
    out
}

/// A field with what the docs say of it (`[model]` takes `[plant]`'s keys, a
/// guide's path is a `[path]`).
#[derive(Clone, Debug, Serialize)]
pub struct Entry {
    #[serde(flatten)]
    pub field: Field,
    pub rule: Option<String>,
    pub documented_default: Option<String>,
    pub meaning: Option<String>,
}

/// Every field, with its documentation.
pub fn schema() -> Vec<Entry> {
    let docs = documented(WORLDS_DOC);
    fields()
        .into_iter()
        .map(|field| {
            let key = field
                .key
                .strip_prefix("model.")
                .map(|r| format!("plant.{r}"))
                .or_else(|| {
                    field
                        .key
                        .strip_prefix("fixtures.guides.i.path.")
                        .map(|r| format!("path.{r}"))
                })
                .unwrap_or_else(|| field.key.clone());
            let when = field
                .when
                .as_ref()
                .map(|w| w.replace("fixtures.guides.i.path.", "path."));
            let d = docs
                .iter()
                .find(|d| d.key == key && (d.when == when || d.when.is_none()));
            Entry {
                rule: d.map(|d| d.rule.clone()),
                documented_default: d.and_then(|d| d.default.clone()),
                meaning: d.map(|d| d.meaning.clone()),
                field,
            }
        })
        .collect()
}

/// What a field takes in the world file's words: a section is a table (its
/// serde type is the code's name, not the user's), one chosen by its `kind`
/// a table with that key.
fn shown(ty: &str) -> &str {
    if ty.starts_with("struct ") {
        "a table"
    } else if ty.starts_with("internally tagged enum ") {
        "a table chosen by its `kind`"
    } else {
        ty
    }
}

/// The schema for a terminal: a block per field.
pub fn print(entries: &[Entry]) -> String {
    let mut out = String::new();
    for e in entries {
        let f = &e.field;
        out.push_str(&f.key);
        if let Some(w) = &f.when {
            out.push_str(&format!("  (with {w})"));
        }
        out.push('\n');
        out.push_str(&format!("    takes    {}\n", shown(&f.ty)));
        if let Some(r) = e.rule.as_ref().filter(|r| !r.is_empty()) {
            out.push_str(&format!("    rule     {r}\n"));
        }
        match (&f.default, &e.documented_default) {
            (Some(d), _) => out.push_str(&format!("    default  {d}\n")),
            (None, Some(d)) if !d.is_empty() => out.push_str(&format!("    default  {d}\n")),
            _ => {}
        }
        if let Some(m) = &e.meaning {
            out.push_str(&format!("    meaning  {m}\n"));
        }
    }
    out
}

/// The fields as a table: key, what the parser takes, the default, and the kind
/// they belong to.
pub fn table(fields: &[Field]) -> String {
    let mut out = String::new();
    let w = fields.iter().map(|f| f.key.len()).max().unwrap_or(0);
    for f in fields {
        out.push_str(&format!(
            "{:<w$}  {}{}{}\n",
            f.key,
            shown(&f.ty),
            f.default
                .as_ref()
                .map(|d| format!("  (default {d})"))
                .unwrap_or_default(),
            f.when
                .as_ref()
                .map(|k| format!("  [{k}]"))
                .unwrap_or_default(),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parser_names_its_fields_types_and_kinds() {
        let f = fields();
        let get = |k: &str, when: Option<&str>| {
            f.iter()
                .find(|x| x.key == k && x.when.as_deref() == when)
                .unwrap_or_else(|| panic!("no {k} ({when:?}) in {}", table(&f)))
        };
        assert_eq!(get("sim.dt", None).ty, "f64");
        assert_eq!(get("sim.dt", None).default.as_deref(), Some("0.001"));
        assert!(get("sim.plant", None).ty.contains("\"physics\""));
        assert_eq!(get("plant.wheels.i.mu", None).ty, "f64");
        assert!(get("path.kind", None).ty.contains("\"waypoints\""));
        get("path.radius", Some("path.kind = \"circle\""));
        get(
            "operator.targets.i.duration",
            Some("operator.kind = \"human\""),
        );
        get("fixtures.walls.i.max_accel", None);
        assert!(f.len() > 150, "{} fields", f.len());
    }
}
