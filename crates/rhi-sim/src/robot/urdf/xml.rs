//! A small scanner of the raw URDF text, for error messages only.
//!
//! urdf-rs (with RustyXML underneath) gives errors without a place: an unknown joint type
//! is serde's "unknown variant `bogus`" with no joint name or line, and a nesting error
//! ("unexpected end tag") carries no position. This scanner finds the element and line
//! so that [`crate::SimError::Urdf`] names them. It is not a parser: it only looks at
//! start and end tags (skipping comments, CDATA, processing instructions and
//! declarations) and reads their attributes; the robot itself is always built from what
//! urdf-rs parsed.

use std::collections::HashMap;

use super::{KNOWN_JOINT_TYPES, SUPPORTED_JOINT_TYPES, joint_element};

/// The first `<joint>` whose `type` is not a URDF joint type, as (element, reason) for a
/// [`crate::SimError::Urdf`]; `None` if every typed joint tag is known.
pub(super) fn unknown_joint_type(text: &str) -> Option<(String, String)> {
    for tag in scan_joint_tags(text) {
        if let (Some(kind), name) = (&tag.kind, &tag.name)
            && !KNOWN_JOINT_TYPES.contains(&kind.as_str())
        {
            return Some((
                joint_element(name.as_deref().unwrap_or("?")),
                format!(
                    "unknown joint type \"{kind}\" (line {}); expected one of {}",
                    tag.line,
                    SUPPORTED_JOINT_TYPES.join(", ")
                ),
            ));
        }
    }
    None
}

/// A `<joint …>` start tag found by [`scan_joint_tags`].
#[derive(Debug)]
struct JointTag {
    name: Option<String>,
    kind: Option<String>,
    line: usize,
}

/// The `<joint>` start tags of the text with their `name` and `type` attributes, outside
/// comments. Tags without `type` (the joints named inside `<transmission>`) come back
/// with `kind: None`.
fn scan_joint_tags(text: &str) -> Vec<JointTag> {
    let bytes = text.as_bytes();
    let mut tags = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if text[i..].starts_with("<!--") {
            i = text[i..].find("-->").map_or(bytes.len(), |end| i + end + 3);
            continue;
        }
        if text[i..].starts_with("<joint")
            && bytes
                .get(i + 6)
                .is_some_and(|&b| b.is_ascii_whitespace() || b == b'>' || b == b'/')
        {
            let line = 1 + text[..i].matches('\n').count();
            let (attrs, end) = tag_attributes(&text[i + 6..]);
            tags.push(JointTag {
                name: attrs.get("name").cloned(),
                kind: attrs.get("type").cloned(),
                line,
            });
            i += 6 + end;
            continue;
        }
        i += text[i..].chars().next().map_or(1, char::len_utf8);
    }
    tags
}

/// Attributes of a start tag whose name has been consumed; returns them and the byte
/// length up to and including the closing `>`.
fn tag_attributes(rest: &str) -> (HashMap<String, String>, usize) {
    let mut attrs = HashMap::new();
    let mut chars = rest.char_indices().peekable();
    let mut key = String::new();
    while let Some((pos, c)) = chars.next() {
        match c {
            '>' => return (attrs, pos + 1),
            '"' | '\'' => {
                let mut value = String::new();
                for (_, v) in chars.by_ref() {
                    if v == c {
                        break;
                    }
                    value.push(v);
                }
                attrs.insert(key.trim().trim_end_matches('=').trim().to_owned(), value);
                key.clear();
            }
            _ if c.is_whitespace() && key.trim().is_empty() => key.clear(),
            _ => key.push(c),
        }
    }
    (attrs, rest.len())
}

/// The first nesting error of the XML text, as (element, problem): an element never
/// closed, or a closing tag that matches no open element. `None` if the tags balance.
pub(super) fn locate_xml_problem(text: &str) -> Option<(String, String)> {
    let line_of = |i: usize| 1 + text[..i].matches('\n').count();
    let describe = |name: &str, attr: &Option<String>, line: usize| match attr {
        Some(n) => format!("{name} \"{n}\" (line {line})"),
        None => format!("{name} (line {line})"),
    };
    let mut open: Vec<(String, Option<String>, usize)> = Vec::new();
    let mut i = 0;
    while let Some(lt) = text[i..].find('<') {
        let start = i + lt;
        let rest = &text[start..];
        let skip_to = |end: &str| rest.find(end).map_or(text.len(), |e| start + e + end.len());
        if rest.starts_with("<!--") {
            i = skip_to("-->");
        } else if rest.starts_with("<![CDATA[") {
            i = skip_to("]]>");
        } else if rest.starts_with("<?") {
            i = skip_to("?>");
        } else if rest.starts_with("<!") {
            i = skip_to(">");
        } else if let Some(closing) = rest.strip_prefix("</") {
            let name: String = closing
                .chars()
                .take_while(|c| !c.is_whitespace() && *c != '>')
                .collect();
            let line = line_of(start);
            match open.pop() {
                Some((open_name, _, _)) if open_name == name => {}
                Some((open_name, attr, open_line)) => {
                    return Some((
                        describe(&open_name, &attr, open_line),
                        format!("<{open_name}> is not closed before </{name}> at line {line}"),
                    ));
                }
                None => {
                    return Some((
                        format!("{name} (line {line})"),
                        format!("</{name}> at line {line} closes no open element"),
                    ));
                }
            }
            i = skip_to(">");
        } else {
            let name: String = rest[1..]
                .chars()
                .take_while(|c| !c.is_whitespace() && *c != '>' && *c != '/')
                .collect();
            let after = 1 + name.len();
            let (attrs, end) = tag_attributes(&rest[after..]);
            // `end` is one past the tag's `>`, or the end of the text when the tag is
            // never closed: strip the `>` only if there is one (slicing one byte before
            // the end could cut a multi-byte character; found by the URDF fuzz test).
            let tail = &rest[after..after + end];
            let tag_body = tail.strip_suffix('>').unwrap_or(tail);
            if !tag_body.trim_end().ends_with('/') {
                open.push((name, attrs.get("name").cloned(), line_of(start)));
            }
            i = start + after + end;
        }
    }
    open.pop().map(|(name, attr, line)| {
        (
            describe(&name, &attr, line),
            format!("<{name}> is never closed"),
        )
    })
}

/// The element named by a urdf-rs parse error: `line L, column C` when the XML parser
/// gives a position, else `robot`.
pub(super) fn locate_parse_error(message: &str) -> String {
    // RustyXML reports "… at L:C …"-style positions; take the first `digits:digits`.
    let bytes = message.as_bytes();
    for (i, w) in message.char_indices() {
        if w != ':' || i == 0 {
            continue;
        }
        let before: String = message[..i]
            .chars()
            .rev()
            .take_while(char::is_ascii_digit)
            .collect();
        let after: String = message[i + 1..]
            .chars()
            .take_while(char::is_ascii_digit)
            .collect();
        let starts_word = i
            .checked_sub(before.len() + 1)
            .is_none_or(|j| !bytes[j].is_ascii_alphanumeric());
        if !before.is_empty() && !after.is_empty() && starts_word {
            let line: String = before.chars().rev().collect();
            return format!("line {line}, column {after}");
        }
    }
    "robot".to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scanner_skips_comments_and_finds_types() {
        let text = "<robot>\n<!-- <joint name=\"c\" type=\"bogus\"> -->\n<joint name='a' type=\"revolute\" >\n<transmission><joint name=\"t\"/></transmission>\n<joint\n name=\"b\" type=\"bogus\"/>";
        let tags = scan_joint_tags(text);
        let summary: Vec<(Option<&str>, Option<&str>, usize)> = tags
            .iter()
            .map(|t| (t.name.as_deref(), t.kind.as_deref(), t.line))
            .collect();
        assert_eq!(
            summary,
            vec![
                (Some("a"), Some("revolute"), 3),
                (Some("t"), None, 4),
                (Some("b"), Some("bogus"), 5)
            ]
        );
    }

    #[test]
    fn xml_nesting_problems() {
        let unclosed = "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n<!-- <x> -->\n<link name=\"a\">\n<joint name=\"j\" type=\"fixed\"/>\n</robot>\n";
        let (element, problem) = locate_xml_problem(unclosed).unwrap();
        assert_eq!(element, "link \"a\" (line 4)");
        assert!(problem.contains("</robot> at line 6"), "{problem}");
        assert!(locate_xml_problem("<robot><link name='a'/><x a=\">\"></x></robot>").is_none());
        let (element, _) = locate_xml_problem("<robot></robot></extra>").unwrap();
        assert_eq!(element, "extra (line 1)");
        let (element, problem) = locate_xml_problem("<robot name=\"r\">").unwrap();
        assert_eq!(element, "robot \"r\" (line 1)");
        assert!(problem.contains("never closed"));
    }

    #[test]
    fn parse_error_positions() {
        assert_eq!(
            locate_parse_error("Malformed XML: 3:7 unexpected"),
            "line 3, column 7"
        );
        assert_eq!(locate_parse_error("missing field `parent`"), "robot");
    }
}
