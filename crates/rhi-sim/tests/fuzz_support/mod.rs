//! Mutations of a valid document driven by fuzz bytes, shared by the loaders' fuzz targets
//! (the URDF loader here, the study-file loader in rhi-experiment includes this file).
//!
//! Random bytes alone rarely get past a parser's first token, so a fuzz input is read as
//! a list of edits applied to a seed document (a valid study file, the UR5's URDF): each
//! edit is 4 bytes (operation, position high/low, argument). The first byte picks the
//! mode: below 32 the input is taken as raw text instead, so that both the lexer and the
//! deep checks are reached. Under `cargo test` bolero feeds random inputs for a bounded
//! time; under `cargo bolero test` the same target is coverage-guided (libFuzzer).

#![allow(dead_code)]

/// Tokens an edit may insert: numbers at and past every limit, non-finite values,
/// structure and the characters parsers trip on.
pub const TOKENS: &[&str] = &[
    "-1",
    "0",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "NaN",
    "18446744073709551615",
    "18446744073709551616",
    "-9223372036854775808",
    "1000000000000",
    "100000",
    "\"\"",
    "\"x\"",
    "[]",
    "[[a]]",
    "{}",
    "=",
    "\n",
    "\"",
    "'",
    "#",
    ".",
    "<",
    ">",
    "/>",
    "</joint>",
    "<link name=\"x\"/>",
    "&amp;",
    "\u{0}",
    "é",
    "\u{feff}",
];

/// The document a fuzz input describes: raw text, or `seed` with the input's edits.
pub fn document(seed: &str, input: &[u8]) -> String {
    match input.split_first() {
        None => seed.to_owned(),
        Some((&mode, rest)) if mode < 32 => String::from_utf8_lossy(rest).into_owned(),
        Some((_, rest)) => {
            let mut doc = seed.as_bytes().to_vec();
            for edit in rest.chunks_exact(4) {
                apply(
                    &mut doc,
                    edit[0],
                    u16::from_be_bytes([edit[1], edit[2]]),
                    edit[3],
                );
            }
            String::from_utf8_lossy(&doc).into_owned()
        }
    }
}

/// One edit at (a position scaled to) `pos` of `doc`.
pub fn apply(doc: &mut Vec<u8>, op: u8, pos: u16, arg: u8) {
    let len = doc.len();
    let at = if len == 0 {
        0
    } else {
        usize::from(pos) * len / usize::from(u16::MAX).max(1)
    }
    .min(len);
    match op % 6 {
        // Replace a byte by a printable one.
        0 if at < len => doc[at] = b' ' + arg % 95,
        // Insert a token.
        1 => {
            let token = TOKENS[usize::from(arg) % TOKENS.len()].as_bytes();
            doc.splice(at..at, token.iter().copied());
        }
        // Delete up to `arg` bytes.
        2 => {
            let end = (at + usize::from(arg) % 64).min(len);
            doc.drain(at..end);
        }
        // Duplicate the line holding `at`.
        3 => {
            let start = doc[..at]
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |i| i + 1);
            let end = doc[at..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(len, |i| at + i + 1);
            let line = doc[start..end].to_vec();
            doc.splice(start..start, line);
        }
        // Truncate (a file cut off by a crash).
        4 => doc.truncate(at),
        // Replace the digits of the number at or after `at` by a token.
        _ => {
            if let Some(start) = doc[at..]
                .iter()
                .position(u8::is_ascii_digit)
                .map(|i| at + i)
            {
                let end = doc[start..]
                    .iter()
                    .position(|b| !(b.is_ascii_digit() || *b == b'.' || *b == b'e'))
                    .map_or(doc.len(), |i| start + i);
                let token = TOKENS[usize::from(arg) % TOKENS.len()].as_bytes();
                doc.splice(start..end, token.iter().copied());
            }
        }
    }
}
