//! Finding the line of a key in a world file, so that every problem names its
//! file, line and key.

use toml::de::{DeTable, DeValue};

/// Line numbers (1-based) of dotted key paths (`plant.wheels.1.x`) in a TOML text.
pub struct Locator<'a> {
    text: &'a str,
    root: Option<toml::Spanned<DeTable<'a>>>,
}

impl<'a> Locator<'a> {
    pub fn new(text: &'a str) -> Self {
        Locator {
            text,
            root: DeTable::parse(text).ok(),
        }
    }

    pub fn line_of_offset(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())]
            .bytes()
            .filter(|&b| b == b'\n')
            .count()
            + 1
    }

    /// The line of the deepest part of `key` present in the file, and whether the
    /// whole key was found.
    pub fn line(&self, key: &str) -> Option<(usize, bool)> {
        let root = self.root.as_ref()?;
        let mut table: Option<&DeTable<'a>> = Some(root.get_ref());
        let mut value: Option<&DeValue<'a>> = None;
        let mut best: Option<usize> = None;
        let mut complete = true;
        for part in key.split('.').filter(|p| !p.is_empty()) {
            let next = if let Some(t) = table {
                t.iter()
                    .find(|(k, _)| k.get_ref().as_ref() == part)
                    .map(|(k, v)| (k.span().start, v))
            } else if let Some(DeValue::Array(a)) = value {
                part.parse::<usize>()
                    .ok()
                    .and_then(|i| a.get(i))
                    .map(|v| (v.span().start, v))
            } else {
                None
            };
            match next {
                Some((offset, v)) => {
                    best = Some(offset);
                    match v.get_ref() {
                        DeValue::Table(t) => {
                            table = Some(t);
                            value = None;
                        }
                        other => {
                            table = None;
                            value = Some(other);
                        }
                    }
                }
                None => {
                    complete = false;
                    break;
                }
            }
        }
        best.map(|o| (self.line_of_offset(o), complete))
    }
}
