//! World files: loading, `--set` overrides, validation with file, line and key,
//! and building the runnable scenario.

pub mod build;
pub mod bundled;
mod check;
mod cobots;
pub mod fields;
mod fixtures;
pub mod info;
mod locate;
mod machine;
mod operator;
mod plant;
pub mod schema;
mod serial;

pub use crate::sim::{AnyScenario, Scenario};
pub use locate::Locator;
pub use schema::WorldFile;

use std::fmt;
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    Error,
    Warning,
}

/// One thing wrong with a world, in words a user understands.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Problem {
    pub severity: Severity,
    /// Dotted key path (`plant.wheels.1.x`); empty for the file as a whole.
    pub key: String,
    pub message: String,
    /// 1-based line in the file, when the key (or its table) is there.
    pub line: Option<usize>,
    /// The `--set` override the problem comes from: the key's own, a table
    /// holding it, or one that created the table the key belongs to.
    pub set_by: Option<String>,
}

impl Problem {
    pub fn error(key: impl Into<String>, message: impl Into<String>) -> Self {
        Problem {
            severity: Severity::Error,
            key: key.into(),
            message: message.into(),
            line: None,
            set_by: None,
        }
    }
    pub fn warning(key: impl Into<String>, message: impl Into<String>) -> Self {
        Problem {
            severity: Severity::Warning,
            key: key.into(),
            message: message.into(),
            line: None,
            set_by: None,
        }
    }
}

/// All the problems of one world file.
#[derive(Clone, Debug)]
pub struct WorldError {
    pub file: String,
    pub problems: Vec<Problem>,
}

impl WorldError {
    pub fn errors(&self) -> impl Iterator<Item = &Problem> {
        self.problems
            .iter()
            .filter(|p| p.severity == Severity::Error)
    }
}

impl fmt::Display for WorldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, p) in self.problems.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            let sev = match p.severity {
                Severity::Error => "error",
                Severity::Warning => "warning",
            };
            write!(f, "{}", self.file)?;
            if let Some(l) = p.line {
                write!(f, ":{l}")?;
            }
            write!(f, ": {sev}: ")?;
            if !p.key.is_empty() {
                write!(f, "{}: ", p.key)?;
            }
            write!(f, "{}", p.message)?;
            // `--plant P` is `--set sim.plant="P"`: either may have set it.
            let by = |k: &str| {
                if k == PLANT_KEY {
                    format!("--plant or --set {PLANT_KEY}")
                } else {
                    format!("--set {k}")
                }
            };
            // A key inside the value set (an element of an array, a field of
            // a table) was set by it too.
            let within = |k: &str| {
                p.key
                    .strip_prefix(k)
                    .is_some_and(|rest| rest.is_empty() || rest.starts_with('.'))
            };
            match &p.set_by {
                Some(k) if within(k) => write!(f, " (value set by {})", by(k))?,
                Some(k) => write!(f, " (from {})", by(k))?,
                None => {}
            }
        }
        Ok(())
    }
}

impl std::error::Error for WorldError {}

/// A world as read: the file's text, the document after overrides, the typed spec.
#[derive(Clone, Debug)]
pub struct World {
    pub file: String,
    pub text: String,
    pub overrides: Vec<(String, String)>,
    pub spec: WorldFile,
    pub warnings: Vec<Problem>,
}

/// The key that picks the plant: what `--plant P` sets (`--set sim.plant="P"`).
pub const PLANT_KEY: &str = "sim.plant";

/// Parses `key=value` as given to `--set`.
pub fn parse_override(s: &str) -> Result<(String, String), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("--set {s}: expected key=value"))?;
    let k = k.trim();
    if k.is_empty() || k.split('.').any(|p| p.is_empty()) {
        return Err(format!("--set {s}: the key is empty or has an empty part"));
    }
    Ok((k.to_string(), v.trim().to_string()))
}

/// A TOML syntax error's line and message. A missing comma is found at the
/// token after it; where that token starts its line, the comma (or the
/// bracket that closes the value) belongs to the line before, which is
/// named, with the line the parser stopped at.
fn syntax_error(text: &str, locator: &Locator, e: &toml::de::Error) -> (Option<usize>, String) {
    let message = format!("TOML syntax error: {}", e.message().trim());
    let Some(start) = e.span().map(|s| s.start.min(text.len())) else {
        return (None, message);
    };
    let line = locator.line_of_offset(start);
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let starts_line = text[line_start..start].trim().is_empty();
    // The parser tells a whole number past its range in its own types'
    // words (`as i128`, `u64 value`): say it in the file's.
    if message.contains(" as i128") || message.contains("u64 value was too large") {
        let this = text[line_start..].lines().next().unwrap_or("").trim();
        return (
            Some(line),
            format!("`{this}`: the whole number is too large (whole numbers go up to 9223372036854775807; one with a decimal point may be larger)"),
        );
    }
    if message.contains("string values must be quoted") {
        let end = e.span().map_or(start, |s| s.end.min(text.len()));
        if let Some(what) = unquoted(&text[start..end.max(start)], text, start) {
            return (Some(line), format!("{message}: {what}"));
        }
    }
    if message.ends_with("duplicate key") {
        if let Some(what) = duplicated(text, line_start) {
            return (Some(line), format!("{message}: {what}"));
        }
    }
    let before = text[..line_start]
        .lines()
        .enumerate()
        .filter(|(_, l)| {
            let l = l.trim();
            !l.is_empty() && !l.starts_with('#')
        })
        .last();
    match before {
        // A key inside an array: the array above it was not closed.
        Some((i, _)) if message.contains("`=` in array") && key_only(&text[line_start..start]) => {
            let Some(at) = unclosed_bracket(&text[..line_start]) else {
                return (Some(line), message);
            };
            let stopped = text[line_start..].lines().next().unwrap_or("").trim();
            let opened = format!(" (opened at line {})", locator.line_of_offset(at));
            (
                Some(i + 1),
                format!("{message}: the array{opened} is not closed: its `]` is missing at the end of this line (the parser stopped at line {line}: `{stopped}`)"),
            )
        }
        Some((i, _)) if starts_line && message.contains("missing comma") => {
            let stopped = text[line_start..].lines().next().unwrap_or("").trim();
            (
                Some(i + 1),
                format!("{message}: a comma, or the bracket that closes the value, is missing at the end of this line (the parser stopped at line {line}: `{stopped}`)"),
            )
        }
        _ => (Some(line), message),
    }
}

/// What the bare text `bare` at `start` is: values with no comma between
/// them in an array, a second value after a key's, or a string without its
/// quotes.
fn unquoted(bare: &str, text: &str, start: usize) -> Option<String> {
    let words: Vec<&str> = bare.split_whitespace().collect();
    let value = |w: &str| w.parse::<f64>().is_ok() || w == "true" || w == "false";
    let (first, second) = match words.as_slice() {
        [] => return None,
        [one] => {
            return Some(format!(
                "`{one}` is not a number, true or false: a string goes in quotes, \"{one}\""
            ))
        }
        [first, second, ..] => (*first, *second),
    };
    if !value(first) {
        return Some(format!(
            "`{bare}` is not a number, true or false: a string goes in quotes, \"{bare}\""
        ));
    }
    let innermost = brackets(&text[..start])
        .open
        .last()
        .map(|&at| &text[at..=at]);
    Some(if innermost == Some("[") {
        format!("a comma is missing between `{first}` and `{second}` (values in an array are separated by commas)")
    } else {
        format!("`{second}` follows the value `{first}`: one value to a key (a comment starts with `#`)")
    })
}

/// What a duplicate key at the line starting at `line_start` repeats: a
/// table header given twice, or a key set twice in one table, with the line
/// of the first.
fn duplicated(text: &str, line_start: usize) -> Option<String> {
    let uncommented = |l: &str| l.split('#').next().unwrap_or("").trim().to_string();
    let here = uncommented(text[line_start..].lines().next()?);
    // The lines above, each with whether it starts outside every bracket (a
    // row of a multi-line array starts with `[` too, and is no header).
    let top: std::collections::HashSet<usize> = brackets(&text[..line_start])
        .top_lines
        .into_iter()
        .collect();
    let mut before: Vec<(&str, bool)> = Vec::new();
    let mut at = 0;
    for l in text[..line_start].split_inclusive('\n') {
        before.push((l.trim_end_matches(['\n', '\r']), top.contains(&at)));
        at += l.len();
    }
    let key_of = |l: &str| {
        let (k, _) = l.split_once('=')?;
        let k = k.trim();
        key_only(k).then(|| k.to_string())
    };
    let is_header = |&(l, top): &(&str, bool)| top && l.trim_start().starts_with('[');
    if here.starts_with('[') && !here.starts_with("[[") {
        let first = before
            .iter()
            .position(|b| is_header(b) && uncommented(b.0) == here)?;
        return Some(format!(
            "the table `{here}` is given twice (first at line {}): put its keys under one",
            first + 1
        ));
    }
    if here.starts_with('[') {
        // `[[plant.wheels]]` (or `[plant.wheels]`) after `wheels = 3` under
        // `[plant]`: a key set as a value, then opened as a table.
        let path = here.trim_matches(['[', ']']).trim();
        let (parent, leaf) = path.rsplit_once('.').unwrap_or(("", path));
        let start = if parent.is_empty() {
            0
        } else {
            before.iter().position(|b| {
                is_header(b) && uncommented(b.0).trim_matches(['[', ']']).trim() == parent
            })? + 1
        };
        let end = before[start..]
            .iter()
            .position(is_header)
            .map_or(before.len(), |i| start + i);
        let first = before[start..end]
            .iter()
            .position(|&(l, top)| top && key_of(l.trim()).as_deref() == Some(leaf))?;
        return Some(format!(
            "`{path}` is set as a value at line {} and opened as a table here: one or the other",
            start + first + 1
        ));
    }
    let key = key_of(&here)?;
    if let Some(twice) = inline_twice(&here) {
        return Some(format!(
            "`{twice}` is set twice in the inline table of `{key}`: one value to a key"
        ));
    }
    // Back to the table's header: the first setting of the key is below it.
    let header = before.iter().rposition(is_header).map_or(0, |i| i + 1);
    let first = before[header..]
        .iter()
        .position(|&(l, top)| top && key_of(l.trim()).as_deref() == Some(key.as_str()))?;
    let table = header
        .checked_sub(1)
        .map(|i| format!(" in `{}`", uncommented(before[i].0)))
        .unwrap_or_default();
    Some(format!(
        "`{key}` is set twice{table} (first at line {})",
        header + first + 1
    ))
}

/// The first key set twice in the inline table a line's value opens (`k =
/// { a = 1, a = 2 }`; `a.c` in a table inside it), strings skipped.
fn inline_twice(line: &str) -> Option<String> {
    let (_, value) = line.split_once('=')?;
    let body = value.trim_start().strip_prefix('{')?;
    let (mut depth, mut quote, mut start, mut escaped) = (0usize, None, 0usize, false);
    let mut keys: Vec<String> = Vec::new();
    let entry = |piece: &str, keys: &mut Vec<String>| -> Option<String> {
        let (k, _) = piece.split_once('=')?;
        // `a` and `"a"` are one key.
        let k = k.trim().trim_matches(['"', '\'']).to_string();
        if let Some(inner) = inline_twice(piece) {
            return Some(format!("{k}.{inner}"));
        }
        if keys.contains(&k) {
            return Some(k);
        }
        keys.push(k);
        None
    };
    for (i, c) in body.char_indices() {
        match (quote, c) {
            // A basic string's `\"` does not close it; a literal string has
            // no escapes.
            (Some('"'), _) if escaped => escaped = false,
            (Some('"'), '\\') => escaped = true,
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']') => depth = depth.saturating_sub(1),
            (None, '}') if depth == 0 => return entry(&body[start..i], &mut keys),
            (None, '}') => depth -= 1,
            (None, ',') if depth == 0 => {
                if let Some(k) = entry(&body[start..i], &mut keys) {
                    return Some(k);
                }
                start = i + 1;
            }
            _ => {}
        }
    }
    None
}

/// Whether `text` (a line up to an `=`) is a key alone: bare or quoted parts
/// and dots, no value before it.
fn key_only(text: &str) -> bool {
    let t = text.trim();
    !t.is_empty()
        && t.chars()
            .all(|c| c.is_ascii_alphanumeric() || " \t_-.\"'".contains(c))
}

/// The offset of the outermost `[` or `{` still open at the end of `text`,
/// strings (one-line and multi-line) and comments skipped.
fn unclosed_bracket(text: &str) -> Option<usize> {
    brackets(text).open.first().copied()
}

/// What one pass over `text` finds of its brackets, strings and comments
/// skipped: the `[` and `{` still open at its end (outermost first), and the
/// offsets of the lines that start outside every bracket and string.
struct Brackets {
    open: Vec<usize>,
    top_lines: Vec<usize>,
}

fn brackets(text: &str) -> Brackets {
    let mut open: Vec<usize> = Vec::new();
    let mut top_lines = vec![0];
    let mut i = 0;
    while let Some(ch) = text[i..].chars().next() {
        let (at, rest) = (i, &text[i..]);
        i += ch.len_utf8();
        match ch {
            '\n' if open.is_empty() => top_lines.push(i),
            '#' => i += rest.find('\n').unwrap_or(rest.len()) - 1,
            '"' | '\'' => {
                let triple = if ch == '"' { "\"\"\"" } else { "'''" };
                if rest.starts_with(triple) {
                    // To the closing three (a multi-line string).
                    let body = &text[i + 2..];
                    i += 2 + body.find(triple).map_or(body.len(), |e| e + 3);
                    continue;
                }
                let mut escaped = false;
                for c in text[i..].chars() {
                    i += c.len_utf8();
                    if c == '\n' {
                        // A string left open ends with its line.
                        if open.is_empty() {
                            top_lines.push(i);
                        }
                        break;
                    }
                    if c == ch && !escaped {
                        break;
                    }
                    escaped = ch == '"' && c == '\\' && !escaped;
                }
            }
            '[' | '{' => open.push(at),
            ']' | '}' => {
                open.pop();
            }
            _ => {}
        }
    }
    Brackets { open, top_lines }
}

impl World {
    /// Reads, overrides, validates. Every problem found is reported at once.
    pub fn load(path: &Path, overrides: &[(String, String)]) -> Result<World, WorldError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| WorldError {
            file: file.clone(),
            problems: vec![Problem::error(
                "",
                format!("cannot read the world file: {e}"),
            )],
        })?;
        World::from_text(&file, &text, overrides)
    }

    pub fn from_text(
        file: &str,
        text: &str,
        overrides: &[(String, String)],
    ) -> Result<World, WorldError> {
        Self::checked(file, text, overrides, true)
    }

    /// The problems of `text` with `overrides`, as `(key, message)`: what
    /// [`World::from_text`] finds, without naming overrides.
    fn problems_with(
        file: &str,
        text: &str,
        overrides: &[(String, String)],
    ) -> Vec<(String, String)> {
        match Self::checked(file, text, overrides, false) {
            Ok(w) => w.warnings,
            Err(e) => e.problems,
        }
        .into_iter()
        .map(|p| (p.key, p.message))
        .collect()
    }

    /// [`World::from_text`]; with `trace`, a problem of the checks that the
    /// file alone does not have is put down to the override without which it
    /// goes away (checked by running the checks again without each).
    pub(crate) fn checked(
        file: &str,
        text: &str,
        overrides: &[(String, String)],
        trace: bool,
    ) -> Result<World, WorldError> {
        let fail = |problems: Vec<Problem>| WorldError {
            file: file.to_string(),
            problems,
        };
        let locator = Locator::new(text);
        let mut doc = match text.parse::<toml::Table>() {
            Ok(t) => toml::Value::Table(t),
            Err(e) => {
                let (line, message) = syntax_error(text, &locator, &e);
                let mut p = Problem::error("", message);
                p.line = line;
                return Err(fail(vec![p]));
            }
        };
        let mut problems = Vec::new();
        // The file's own document, to tell its tables from those a --set made.
        let original = doc.clone();
        for (k, _) in overrides {
            default_wheels(&mut doc, k);
            model_entries(&mut doc, k);
        }
        for (k, v) in overrides {
            if let Err(msg) = apply_override(&mut doc, k, v) {
                let mut p = Problem::error(k.clone(), msg);
                p.set_by = Some(k.clone());
                problems.push(p);
            }
        }
        if !problems.is_empty() {
            return Err(fail(problems));
        }
        let spec: WorldFile = match serde_path_to_error::deserialize(doc.clone()) {
            Ok(s) => s,
            Err(e) => {
                let (mut key, mut msg) =
                    inside_person(&doc, path_to_key(e.path())).unwrap_or_else(|| {
                        (
                            path_to_key(e.path()),
                            e.inner().message().trim().to_string(),
                        )
                    });
                // `[[x]]` where `[x]` goes: the array's first table in its place
                // moves the problem off the array.
                if let Some(table) = one_table_wanted(&doc, &key) {
                    let mut p = Problem::error(
                        table.clone(),
                        format!("is one table, `[{table}]`, not an array of tables `[[{table}]]`"),
                    );
                    place(&mut p, overrides, &original, &locator);
                    return Err(fail(vec![p]));
                }
                // Any other tagged table (`[path]`, another operator): the one value
                // of the type serde names inside it.
                if let Some(inner) = wrong_value_in(&doc, &key, &msg) {
                    key = inner;
                }
                // A name field given something else: the names it takes come from
                // asking again with a name it does not know.
                if msg.contains("variant") && !msg.starts_with("unknown variant") {
                    if let Some(names) = enum_names(&doc, &key) {
                        msg = format!("takes one of the names {names}, as a quoted string");
                    }
                }
                // An array too long: the length it takes, from asking again
                // with an empty one.
                if msg.contains("expected fewer elements") {
                    if let Some(n) = array_length(&doc, &key) {
                        msg = format!(
                            "{}, expected {n} values",
                            msg.split(", expected").next().unwrap_or(&msg)
                        );
                    }
                }
                // A missing or unknown field is named in the message; the path is its table.
                let field = field_in_message(&msg);
                let full = match (&field, key.is_empty()) {
                    (Some(f), true) => f.clone(),
                    (Some(f), false) if !key.ends_with(f.as_str()) => format!("{key}.{f}"),
                    _ => key.clone(),
                };
                let mut p = Problem::error(full, explain_serde(&msg));
                // An override names the field, a table holding it, or a sibling field
                // (a `--set` that created the table the missing field belongs to).
                place(&mut p, overrides, &original, &locator);
                return Err(fail(vec![p]));
            }
        };
        let mut world = World {
            file: file.to_string(),
            text: text.to_string(),
            overrides: overrides.to_vec(),
            spec,
            warnings: Vec::new(),
        };
        let mut problems = build::validate(&world.spec, world.base_dir().as_deref());
        for p in problems.iter_mut() {
            place(p, overrides, &original, &locator);
        }
        let failed = problems.iter().any(|p| p.severity == Severity::Error);
        if trace && failed && !overrides.is_empty() {
            // The file's own problems name no override; another is the first
            // override's without which it goes away (a cause in another table,
            // such as the plant, included); the key's rules are the fallback.
            let own = Self::problems_with(file, text, &[]);
            let without: Vec<Vec<(String, String)>> = (0..overrides.len())
                .map(|i| {
                    let mut rest = overrides.to_vec();
                    rest.remove(i);
                    Self::problems_with(file, text, &rest)
                })
                .collect();
            for p in problems.iter_mut() {
                let this = (p.key.clone(), p.message.clone());
                if own.contains(&this) {
                    attribute(p, None, &original, &locator);
                } else if let Some(i) = without.iter().position(|w| !w.contains(&this)) {
                    attribute(p, Some(overrides[i].0.clone()), &original, &locator);
                }
            }
        }
        if problems.iter().any(|p| p.severity == Severity::Error) {
            return Err(fail(problems));
        }
        world.warnings = problems;
        Ok(world)
    }

    /// The world's TOML document with its overrides applied: what `spec` was
    /// read from (`None` only if the text no longer parses).
    pub fn document(&self) -> Option<toml::Table> {
        let mut doc = toml::Value::Table(self.text.parse::<toml::Table>().ok()?);
        for (k, _) in &self.overrides {
            default_wheels(&mut doc, k);
            model_entries(&mut doc, k);
        }
        for (k, v) in &self.overrides {
            apply_override(&mut doc, k, v).ok()?;
        }
        match doc {
            toml::Value::Table(t) => Some(t),
            _ => None,
        }
    }

    pub fn warnings_display(&self) -> Option<String> {
        (!self.warnings.is_empty()).then(|| {
            WorldError {
                file: self.file.clone(),
                problems: self.warnings.clone(),
            }
            .to_string()
        })
    }

    pub fn build(&self) -> Result<AnyScenario, WorldError> {
        build::build(&self.spec, self.base_dir().as_deref())
            .map(|(s, _)| s)
            .map_err(|problems| WorldError {
                file: self.file.clone(),
                problems,
            })
    }

    /// The folder relative paths in the world (force logs) are read from; `None`
    /// for a bundled world, whose files are bundled too.
    pub fn base_dir(&self) -> Option<std::path::PathBuf> {
        if self.file.starts_with("<bundled ") {
            return None;
        }
        Some(
            std::path::Path::new(&self.file)
                .parent()
                .map(|p| p.to_path_buf())
                .unwrap_or_default(),
        )
    }
}

fn path_to_key(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut parts = Vec::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => parts.push(index.to_string()),
            Segment::Map { key } => parts.push(key.clone()),
            Segment::Enum { variant } => parts.push(variant.clone()),
            Segment::Unknown => {}
        }
    }
    parts.join(".")
}

/// serde reads an internally tagged table (`[operator]` with its `kind`) whole,
/// so an error inside it is reported at the table: for a person who reacts, the
/// table is read again as the person's own type to find the key (a target's
/// `to`, the `stiffness`).
fn inside_person(doc: &toml::Value, key: String) -> Option<(String, String)> {
    let table = doc.get("operator")?.as_table()?;
    if key != "operator" || table.get("kind")?.as_str()? != "human" {
        return None;
    }
    let mut person = table.clone();
    person.remove("kind");
    let e = serde_path_to_error::deserialize::<_, schema::HumanSpec>(toml::Value::Table(person))
        .err()?;
    let inner = path_to_key(e.path());
    Some((
        format!("operator.{inner}")
            .trim_end_matches('.')
            .to_string(),
        e.inner().message().trim().to_string(),
    ))
}

/// Where under the table at `key` stands the one value that a serde type
/// error (`invalid type: string "big", expected f64`) names: its key, where
/// exactly one value there is of that type and text.
fn wrong_value_in(doc: &toml::Value, key: &str, msg: &str) -> Option<String> {
    let got = msg
        .strip_prefix("invalid type: ")?
        .split(", expected")
        .next()?;
    let mut table = doc;
    for part in key.split('.').filter(|p| !p.is_empty()) {
        table = match table {
            toml::Value::Table(t) => t.get(part)?,
            toml::Value::Array(a) => a.get(part.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    let toml::Value::Table(fields) = table else {
        return None;
    };
    let same = |v: &toml::Value| match v {
        toml::Value::String(s) => got == format!("string {s:?}"),
        toml::Value::Integer(i) => got == format!("integer `{i}`"),
        toml::Value::Float(f) => {
            got == format!("floating point `{f:?}`") || got == format!("floating point `{f}`")
        }
        toml::Value::Boolean(b) => got == format!("boolean `{b}`"),
        toml::Value::Array(_) => got == "sequence",
        toml::Value::Table(_) => got == "map",
        toml::Value::Datetime(_) => false,
    };
    fn walk(
        v: &toml::Value,
        at: String,
        same: &dyn Fn(&toml::Value) -> bool,
        found: &mut Vec<String>,
    ) {
        if same(v) {
            found.push(at.clone());
        }
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    walk(v, format!("{at}.{k}"), same, found);
                }
            }
            toml::Value::Array(a) => {
                for (i, v) in a.iter().enumerate() {
                    walk(v, format!("{at}.{i}"), same, found);
                }
            }
            _ => {}
        }
    }
    let mut found = Vec::new();
    for (k, v) in fields {
        walk(v, format!("{key}.{k}"), &same, &mut found);
    }
    (found.len() == 1).then(|| found.remove(0))
}

fn field_in_message(msg: &str) -> Option<String> {
    for lead in ["unknown field `", "missing field `"] {
        if let Some(rest) = msg.strip_prefix(lead) {
            return rest.split('`').next().map(str::to_string);
        }
    }
    None
}

/// The key of an array of tables where one table goes, from the key of the
/// first problem serde met (`x.0...`): with the array's first table in its
/// place, the problem is gone or elsewhere.
fn one_table_wanted(doc: &toml::Value, key: &str) -> Option<String> {
    let parts: Vec<&str> = key.split('.').collect();
    let at = parts.iter().position(|p| p.parse::<usize>().is_ok())?;
    let table = parts[..at].join(".");
    let mut probe = doc.clone();
    let mut value = &mut probe;
    for part in &parts[..at] {
        value = value.as_table_mut()?.get_mut(*part)?;
    }
    let first = match value {
        toml::Value::Array(a) if !a.is_empty() && a.iter().all(|v| v.is_table()) => a[0].clone(),
        _ => return None,
    };
    *value = first;
    // The table in its place must leave no problem of its own: none at all,
    // a field missing elsewhere, one inside the table's fields, or one in
    // another table. At the key, at an index under it, or at a table holding
    // it (a tagged table, which serde names whole), it may be what was wanted.
    let settled = match serde_path_to_error::deserialize::<_, WorldFile>(probe) {
        Ok(_) => true,
        Err(e) => {
            let k = path_to_key(e.path());
            let under = k.strip_prefix(&format!("{table}."));
            let msg = e.inner().message();
            // A field of the table's own: missing, unknown or of the wrong type.
            let own_field = under
                .and_then(|rest| rest.split('.').next())
                .is_some_and(|n| n.parse::<usize>().is_err())
                || (k == table
                    && (msg.starts_with("missing field") || msg.starts_with("unknown field")));
            // A field missing from a table holding it (the world's `path`).
            let holds = k.is_empty() || table.starts_with(&format!("{k}."));
            let missing_elsewhere = msg.starts_with("missing field") && holds;
            // A problem in another table altogether.
            let elsewhere = k != table && under.is_none() && !holds;
            own_field || missing_elsewhere || elsewhere
        }
    };
    (!table.is_empty() && settled).then_some(table)
}

/// How many values the fixed array at `key` takes, read from the error of an
/// empty one.
fn array_length(doc: &toml::Value, key: &str) -> Option<usize> {
    let (at, m) = asked(doc, key, "[]")?;
    (at == key)
        .then_some(m)?
        .rsplit_once("an array of length ")?
        .1
        .parse()
        .ok()
}

/// The first problem serde finds in `doc` with `key` set to `value`: its key
/// and message (`None` where it takes it, or the value cannot be set there).
fn asked(doc: &toml::Value, key: &str, value: &str) -> Option<(String, String)> {
    let mut probe = doc.clone();
    apply_override(&mut probe, key, value).ok()?;
    let e = serde_path_to_error::deserialize::<_, WorldFile>(probe).err()?;
    Some((
        path_to_key(e.path()),
        e.inner().message().trim().to_string(),
    ))
}

/// The names an enum field takes, read from the error of a name it does not know.
fn enum_names(doc: &toml::Value, key: &str) -> Option<String> {
    let (_, m) = asked(doc, key, "\"\u{1}\"")?;
    m.starts_with("unknown variant")
        .then(|| {
            m.split_once(", expected ")
                .map(|(_, names)| names.trim_start_matches("one of ").to_string())
        })
        .flatten()
}

fn explain_serde(msg: &str) -> String {
    if msg.starts_with("unknown field") {
        format!("{msg} (unknown keys are errors: check the spelling against docs/worlds.md)")
    } else if msg.starts_with("missing field") {
        format!("{msg}: this field is required")
    } else if msg.starts_with("unknown variant") {
        msg.to_string()
    } else if let Some(given) = msg
        .strip_prefix("invalid type: ")
        .and_then(|m| m.rsplit_once(", expected struct "))
        .map(|(given, _)| given)
    {
        format!("is a table of fields (a [section] or {{ key = value }}), not {given}")
    } else if let Some((what, given, expected)) = [
        ("invalid type: ", "wrong type"),
        ("invalid value: ", "invalid value"),
    ]
    .into_iter()
    .find_map(|(prefix, what)| {
        let (given, expected) = msg.strip_prefix(prefix)?.rsplit_once(", expected ")?;
        Some((what, given, expected))
    }) {
        format!(
            "{what}: expected {}, found {}",
            expected_in_words(expected),
            given_in_words(given)
        )
    } else if msg.starts_with("invalid type") {
        format!("wrong type: {msg}")
    } else {
        msg.to_string()
    }
}

/// What a serde type error says it expected, in the world file's words.
fn expected_in_words(expected: &str) -> String {
    match expected.trim() {
        "f64" | "f32" => "a number".into(),
        "u8" => "a whole number from 0 to 255".into(),
        "u16" => "a whole number from 0 to 65535".into(),
        "u32" => "a whole number from 0 to 4294967295".into(),
        "u64" | "usize" => "a whole number, 0 or more".into(),
        "i8" | "i16" | "i32" | "i64" | "isize" => "a whole number".into(),
        "a boolean" => "true or false".into(),
        "a string" => "a string in quotes".into(),
        e if e.starts_with("a sequence") || e.starts_with("an array") => {
            format!(
                "an array [...]{}",
                e.split_once(" of length ")
                    .map_or(String::new(), |(_, n)| format!(" of {n} values"))
            )
        }
        e => e.into(),
    }
}

/// What a serde type error says it found, in the world file's words.
fn given_in_words(given: &str) -> String {
    let value = |rest: &str| rest.trim_matches('`').to_string();
    match given.trim() {
        "sequence" => "an array".into(),
        "map" => "a table".into(),
        g if g.starts_with("string ") => format!("the string {}", &g[7..]),
        g if g.starts_with("boolean ") => value(&g[8..]),
        g if g.starts_with("integer ") => format!("the whole number {}", value(&g[8..])),
        g if g.starts_with("floating point ") => format!("the number {}", value(&g[15..])),
        g => g.into(),
    }
}

/// The override a problem at `key` comes from, by key alone: one that set
/// the key or a table holding it, one that set a field of the key, or one
/// that set a field beside it.
fn set_by(overrides: &[(String, String)], key: &str) -> Option<String> {
    let own = overrides.iter().find(|(k, _)| {
        key == k
            || key.starts_with(&format!("{k}."))
            || (!key.is_empty() && k.starts_with(&format!("{key}.")))
    });
    if let Some((k, _)) = own {
        return Some(k.clone());
    }
    let (parent, _) = key.rsplit_once('.')?;
    overrides
        .iter()
        .find(|(k, _)| k.starts_with(&format!("{parent}.")))
        .map(|(k, _)| k.clone())
}

/// Whether the file has a line for a problem at `key` that override `k`
/// caused: not where `k` set the key or a table holding it, made the key, or
/// made the table the key belongs to.
fn file_line_for(key: &str, k: &str, file: &toml::Value) -> bool {
    let in_file = |path: &str| lookup(file, path).is_some();
    let set_it = key == k || key.starts_with(&format!("{k}."));
    let made_it = !in_file(key)
        && (k.starts_with(&format!("{key}."))
            || key
                .rsplit_once('.')
                .is_none_or(|(parent, _)| !in_file(parent)));
    !(set_it || made_it)
}

/// Puts a problem down to override `source` (none: the file's own), with
/// the file's line where the file has one for it.
fn attribute(p: &mut Problem, source: Option<String>, file: &toml::Value, locator: &Locator) {
    let line = source
        .as_ref()
        .is_none_or(|k| file_line_for(&p.key, k, file));
    p.line = if line {
        locator.line(&p.key).map(|l| l.0)
    } else {
        None
    };
    p.set_by = source;
}

/// Where a problem is shown by key alone: the override [`set_by`] names.
fn place(p: &mut Problem, overrides: &[(String, String)], file: &toml::Value, locator: &Locator) {
    attribute(p, set_by(overrides, &p.key), file, locator);
}

/// The value at the dotted `path` of a parsed file (list items by index).
fn lookup<'a>(file: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    path.split('.').try_fold(file, |at, part| match at {
        toml::Value::Table(t) => t.get(part),
        toml::Value::Array(a) => part.parse::<usize>().ok().and_then(|i| a.get(i)),
        _ => None,
    })
}

/// The list a `--set` by index (`SECTION.LIST.i...`) on a world of `cobot`
/// addresses, when the world does not give it: its section (created if missing)
/// and list name, for the caller to fill in.
fn missing_list<'a>(
    doc: &'a mut toml::Value,
    key: &str,
    cobot: &str,
    sections: &[&str],
    lists: &[&str],
) -> Option<(&'a mut toml::Table, String)> {
    let mut parts = key.split('.');
    let (Some(section), Some(list), Some(index)) = (parts.next(), parts.next(), parts.next())
    else {
        return None;
    };
    if !sections.contains(&section)
        || !lists.contains(&list)
        || index.parse::<usize>().is_err()
        || doc.get("cobot").and_then(|c| c.as_str()) != Some(cobot)
    {
        return None;
    }
    let table = doc
        .as_table_mut()?
        .entry(section)
        .or_insert_with(|| toml::Value::Table(Default::default()))
        .as_table_mut()?;
    (!table.contains_key(list)).then(|| (table, list.to_string()))
}

/// A serial arm's model override by index (`model.joints.1.length`,
/// `model.cvts.2.advantage`) on a world whose `[model]` lists none: the model
/// gets one empty entry per joint or CVT of the plant first (an empty entry takes
/// the plant's values), so that any index can be set.
fn model_entries(doc: &mut toml::Value, key: &str) {
    let list = key.split('.').nth(1).unwrap_or("");
    let count = doc.get(list).and_then(|l| l.as_array()).map_or(0, Vec::len);
    if let Some((model, list)) = missing_list(doc, key, "serial", &["model"], &["joints", "cvts"]) {
        let empty = (0..count)
            .map(|_| toml::Value::Table(Default::default()))
            .collect();
        model.insert(list, toml::Value::Array(empty));
    }
}

/// A per-wheel override (`plant.wheels.0.steering_offset`) on a Scooter world that
/// lists no wheels sets that field of the default wheel: the default geometry is
/// written into the document first, so that the other fields keep their defaults.
fn default_wheels(doc: &mut toml::Value, key: &str) {
    let plant = key.starts_with("plant.");
    if let Some((section, list)) =
        missing_list(doc, key, "scooter", &["plant", "model"], &["wheels"])
    {
        let wheels = crate::cobot::Scooter::default()
            .wheels
            .iter()
            .map(|w| {
                let mut t = toml::Table::new();
                // The model's wheels default to the plant's, field by field.
                if plant {
                    t.insert("x".into(), toml::Value::Float(w.x));
                    t.insert("y".into(), toml::Value::Float(w.y));
                }
                toml::Value::Table(t)
            })
            .collect();
        section.insert(list, toml::Value::Array(wheels));
    }
}

/// Sets `key` (dotted, array indices as numbers) to `value` (a TOML value; a bare
/// word is taken as a string) in the document, creating tables as needed. An index
/// one past the end of a list appends an entry.
fn apply_override(doc: &mut toml::Value, key: &str, value: &str) -> Result<(), String> {
    let parsed: toml::Value = match format!("v = {value}").parse::<toml::Table>() {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or(toml::Value::String(value.to_string())),
        Err(_) => toml::Value::String(value.to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = doc;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        let here = parts[..i].join(".");
        let fresh = || {
            if parts.get(i + 1).is_some_and(|p| p.parse::<usize>().is_ok()) {
                toml::Value::Array(Vec::new())
            } else {
                toml::Value::Table(Default::default())
            }
        };
        cur = match cur {
            toml::Value::Table(t) => {
                if last {
                    t.insert(part.to_string(), parsed);
                    return Ok(());
                }
                t.entry(part.to_string()).or_insert_with(fresh)
            }
            toml::Value::Array(a) => {
                let idx: usize = part
                    .parse()
                    .map_err(|_| format!("`{part}` is not an index: {here} is a list"))?;
                if idx > a.len() {
                    return Err(format!(
                        "index {idx} is out of range: {here} has {} entries",
                        a.len()
                    ));
                }
                if idx == a.len() {
                    a.push(if last { parsed.clone() } else { fresh() });
                }
                if last {
                    a[idx] = parsed;
                    return Ok(());
                }
                &mut a[idx]
            }
            _ => {
                return Err(format!(
                    "{here} is a single value; it has no field `{part}`"
                ))
            }
        };
    }
    Ok(())
}

/// Reads a world by path, or by bundled name when no such file exists.
pub fn load(name: &str, set: &[(String, String)]) -> Result<World, WorldError> {
    let path = Path::new(name);
    if !path.exists() {
        let stem = name.strip_suffix(".toml").unwrap_or(name);
        if let Some((n, text)) = bundled::WORLDS.iter().find(|(n, _)| *n == stem) {
            return World::from_text(&format!("<bundled {n}>"), text, set);
        }
    }
    World::load(path, set)
}
