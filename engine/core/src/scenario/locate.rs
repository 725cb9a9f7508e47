//! Maps a field path such as `robots[2].start` to a line and column in the
//! scenario text, so semantic errors point at the field like syntax errors do.

use toml::de::{DeTable, DeValue};

/// One step of a field path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Seg {
    /// A table key.
    Key(String),
    /// An array index, 0-based.
    Index(usize),
}

/// A path into the scenario document.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct FieldPath(pub Vec<Seg>);

impl FieldPath {
    /// The path of the whole document.
    pub fn root() -> Self {
        Self(Vec::new())
    }

    /// This path followed by the table key `k`.
    pub fn key(&self, k: &str) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Key(k.to_owned()));
        p
    }

    /// This path followed by the array index `i`.
    pub fn index(&self, i: usize) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Index(i));
        p
    }
}

impl std::fmt::Display for FieldPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut first = true;
        for seg in &self.0 {
            match seg {
                Seg::Key(k) if first => write!(f, "{k}")?,
                Seg::Key(k) => write!(f, ".{k}")?,
                Seg::Index(i) => write!(f, "[{i}]")?,
            }
            first = false;
        }
        if first {
            write!(f, "(top level)")?;
        }
        Ok(())
    }
}

/// 1-based line and column of byte `offset` in `text`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(offset, |nl| offset - nl - 1) + 1;
    (line, col)
}

/// Byte offset where the deepest existing prefix of `path` is written: the key
/// itself for a table entry, the element for an array index.
pub fn locate(text: &str, path: &FieldPath) -> usize {
    let Ok(doc) = DeTable::parse(text) else {
        return 0;
    };
    let mut offset = 0;
    let root = DeValue::Table(doc.into_inner());
    let mut value = &root;
    for seg in &path.0 {
        match (seg, value) {
            (Seg::Key(k), DeValue::Table(table)) => {
                let Some((key, v)) = table.iter().find(|(key, _)| key.get_ref() == k) else {
                    break;
                };
                offset = key.span().start;
                value = v.get_ref();
            }
            (Seg::Index(i), DeValue::Array(items)) => {
                let Some(item) = items.get(*i) else { break };
                offset = item.span().start;
                value = item.get_ref();
            }
            _ => break,
        }
    }
    offset
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "dt = 0.1\n\n[[robots]]\nstart = [1, 2]\n\n[[robots]]\nname = \"b\"\nstart = [3, 4]\nbehaviour = { type = \"x\", k = 2 }\n";

    #[test]
    fn finds_fields_in_arrays_of_tables() {
        let p = FieldPath::root().key("robots").index(1).key("start");
        assert_eq!(p.to_string(), "robots[1].start");
        assert_eq!(line_col(DOC, locate(DOC, &p)), (8, 1));
        let k = FieldPath::root().key("robots").index(1).key("behaviour").key("k");
        assert_eq!(line_col(DOC, locate(DOC, &k)), (9, 27));
        // A missing field falls back to its nearest existing parent.
        let missing = FieldPath::root().key("robots").index(0).key("goal");
        assert_eq!(line_col(DOC, locate(DOC, &missing)).0, 3);
    }
}
