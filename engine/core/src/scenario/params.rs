//! Parameters applied to a scenario's text: `defaults.behaviour.k_v = 2.0` or
//! `groups[1].count = 40`, as a branch from a snapshot or a sweep's axis
//! sets them. The result is scenario text again, so it is validated, stored in
//! recordings and replayed like any file.

use crate::error::{Issue, ScenarioIssues};

use super::locate::{FieldPath, Seg, line_col, locate};

/// Reads a parameter path such as `groups[0].behaviour.k`.
pub fn parse_path(path: &str) -> Result<FieldPath, String> {
    let mut segs = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty() || !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            return Err(format!(
                "`{path}` is not a parameter path (write keys joined by `.`, indexes as `[0]`)"
            ));
        }
        segs.push(Seg::Key(key.to_owned()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .filter(|_| rest.starts_with('['))
                .ok_or_else(|| format!("`{path}`: an index is written `[0]`"))?;
            let index: usize = rest[1..close]
                .parse()
                .map_err(|_| format!("`{path}`: `{}` is not an index", &rest[1..close]))?;
            segs.push(Seg::Index(index));
            rest = &rest[close + 1..];
        }
    }
    Ok(FieldPath(segs))
}

/// `text` with every `(path, value)` set, in order. A path may add a key to an
/// existing table (and the tables on the way to it), but an index must exist.
pub fn apply_parameters(text: &str, file: &str, params: &[(String, toml::Value)]) -> Result<String, ScenarioIssues> {
    let issue = |field: &str, offset: usize, message: String| {
        let (line, column) = line_col(text, offset);
        ScenarioIssues {
            file: file.to_owned(),
            issues: vec![Issue {
                field: field.to_owned(),
                line,
                column,
                message,
            }],
        }
    };
    let mut doc: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| issue("(file)", e.span().map_or(0, |s| s.start), e.message().to_owned()))?;
    for (path, value) in params {
        let parsed = parse_path(path).map_err(|m| issue(path, 0, m))?;
        set(&mut doc, &parsed, value.clone()).map_err(|m| issue(path, locate(text, &parsed), m))?;
    }
    Ok(toml::to_string(&doc).expect("a TOML table serialises"))
}

fn set(doc: &mut toml::Table, path: &FieldPath, value: toml::Value) -> Result<(), String> {
    let Some((last, parents)) = path.0.split_last() else {
        return Err("an empty parameter path".into());
    };
    let mut here = Here::Table(doc);
    for seg in parents {
        here = here.child(seg, true)?;
    }
    match (last, here) {
        (Seg::Key(k), Here::Table(t)) => {
            t.insert(k.clone(), value);
            Ok(())
        }
        (Seg::Index(i), Here::Array(a)) => match a.get_mut(*i) {
            Some(slot) => {
                *slot = value;
                Ok(())
            }
            None => Err(format!("index {i} is past the end (the list has {} entries)", a.len())),
        },
        (Seg::Key(k), Here::Array(_)) => Err(format!("`{k}` is a key, but this is a list: give an index")),
        (Seg::Index(i), Here::Table(_)) => Err(format!("[{i}] is an index, but this is a table, not a list")),
    }
}

/// Where a path has got to: a table or a list.
enum Here<'a> {
    Table(&'a mut toml::Table),
    Array(&'a mut Vec<toml::Value>),
}

impl<'a> Here<'a> {
    fn child(self, seg: &Seg, create: bool) -> Result<Here<'a>, String> {
        let value = match (self, seg) {
            (Here::Table(t), Seg::Key(k)) => {
                if create && !t.contains_key(k) {
                    t.insert(k.clone(), toml::Value::Table(toml::Table::new()));
                }
                t.get_mut(k).expect("present")
            }
            (Here::Array(a), Seg::Index(i)) => {
                let len = a.len();
                a.get_mut(*i)
                    .ok_or_else(|| format!("index {i} is past the end (the list has {len} entries)"))?
            }
            (Here::Array(_), Seg::Key(k)) => return Err(format!("`{k}` is a key, but this is a list: give an index")),
            (Here::Table(_), Seg::Index(i)) => return Err(format!("[{i}] is an index, but this is a table")),
        };
        match value {
            toml::Value::Table(t) => Ok(Here::Table(t)),
            toml::Value::Array(a) => Ok(Here::Array(a)),
            other => Err(format!("goes inside a {}, which holds no fields", other.type_str())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"x\"\n[defaults]\nmax_speed = 1.0\n[[groups]]\ncount = 3\n[[groups]]\ncount = 4\n";

    #[test]
    fn sets_existing_and_new_keys_and_list_entries() {
        let out = apply_parameters(
            TEXT,
            "x.toml",
            &[
                ("groups[1].count".into(), toml::Value::Integer(9)),
                ("defaults.behaviour.k_v".into(), toml::Value::Float(2.5)),
            ],
        )
        .unwrap();
        let doc: toml::Table = out.parse().unwrap();
        assert_eq!(doc["groups"][1]["count"].as_integer(), Some(9));
        assert_eq!(doc["groups"][0]["count"].as_integer(), Some(3));
        assert_eq!(doc["defaults"]["behaviour"]["k_v"].as_float(), Some(2.5));
    }

    #[test]
    fn a_missing_index_or_a_path_through_a_number_is_a_located_issue() {
        let past = apply_parameters(TEXT, "x.toml", &[("groups[5].count".into(), toml::Value::Integer(1))]);
        let issue = &past.unwrap_err().issues[0];
        assert_eq!(issue.field, "groups[5].count");
        assert!(issue.message.contains("past the end"), "{}", issue.message);
        assert_eq!(issue.line, 4, "points at the groups list");
        let through = apply_parameters(
            TEXT,
            "x.toml",
            &[("defaults.max_speed.x".into(), toml::Value::Integer(1))],
        );
        assert!(through.unwrap_err().issues[0].message.contains("holds no fields"));
        assert!(parse_path("a..b").is_err() && parse_path("a[x]").is_err() && parse_path("a[1").is_err());
    }
}
