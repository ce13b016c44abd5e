//! Which key a TOML parse error belongs to. `toml` reports a byte span and a message without
//! the key; the key is read back from the text: the table header above the span and the key
//! left of `=` on the span's line (or the nearest line above it that has one, for a value
//! that spans lines).

/// The dotted key (`model.spring_k`) at byte `offset` of `text`, or the table (`model`) when
/// the span is a table header; `None` before any key.
pub(crate) fn key_at(text: &str, offset: usize) -> Option<String> {
    let mut header = String::new();
    let mut key = None;
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        if start > offset {
            break;
        }
        let t = strip_comment(line).trim();
        if t.starts_with('[') {
            header = unquote(t.trim_matches(|c| c == '[' || c == ']'));
            key = Some(header.clone());
        } else if let Some((k, _)) = t.split_once('=') {
            let k = unquote(k);
            key = Some(if header.is_empty() {
                k
            } else {
                format!("{header}.{k}")
            });
        }
        start += line.len();
    }
    key
}

/// 1-based line of byte `offset`.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    1 + text[..offset.min(text.len())].matches('\n').count()
}

fn strip_comment(line: &str) -> &str {
    // a `#` inside a string is rare in a run config; keys never contain one
    match line.find('#') {
        Some(i) if !line[..i].contains('"') => &line[..i],
        _ => line,
    }
}

/// `a . "b c"` → `a.b c`.
fn unquote(key: &str) -> String {
    key.split('.')
        .map(|s| s.trim().trim_matches('"').trim_matches('\''))
        .collect::<Vec<_>>()
        .join(".")
}

/// Messages of this crate's own deserialisers that name their key, `model.hs_spring_k: …`,
/// split into the key and the rest.
pub(crate) fn split_keyed(message: &str) -> Option<(&str, &str)> {
    let (key, rest) = message.split_once(": ")?;
    let dotted = key.contains('.')
        && key
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '.');
    dotted.then_some((key, rest))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_key_is_read_from_the_header_and_the_line() {
        let text = "# run\n[system]\nn = 3\n\n[model] # coat\nspring_k = \"x\"\nmodel.cutoff = 1\n";
        let at = |s: &str| key_at(text, text.find(s).unwrap());
        assert_eq!(at("3").as_deref(), Some("system.n"));
        assert_eq!(at("\"x\"").as_deref(), Some("model.spring_k"));
        assert_eq!(at("[model]").as_deref(), Some("model"));
        assert_eq!(key_at(text, 0), None);
        let top = "model.spring_k = \"x\"\n[run]\nstrain = [\n 1,\n 2]\n";
        assert_eq!(key_at(top, 17).as_deref(), Some("model.spring_k"));
        assert_eq!(
            key_at(top, top.find('2').unwrap()).as_deref(),
            Some("run.strain")
        );
        assert_eq!(line_of(top, top.find('2').unwrap()), 5);
    }

    #[test]
    fn keyed_messages_are_split() {
        assert_eq!(
            split_keyed("model.hs_spring_k: a key of law"),
            Some(("model.hs_spring_k", "a key of law"))
        );
        assert_eq!(split_keyed("invalid type: string"), None);
    }
}
