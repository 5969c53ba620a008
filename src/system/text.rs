//! Which characters of a free text (the description, the file's own path) may reach
//! generated code, and how the others are written.
//!
//! Generated code puts such texts into comments, docstrings, XML and YAML. A line break of
//! any kind (`\n`, `\r`, U+0085, U+2028, U+2029) would end a comment and turn the rest of
//! the text into code; NUL, other control characters and non-characters make Python, XML
//! and YAML files invalid; bidirectional controls reorder how code is displayed ("Trojan
//! Source", refused by rustc and flagged by gcc). Only printable characters pass.

/// Whether `c` may appear in text copied into generated code: not a control character
/// (C0, DEL, C1), not a line or paragraph separator, not a bidirectional or other
/// invisible formatting control, not a non-character.
pub fn is_printable(c: char) -> bool {
    let u = u32::from(c);
    !(c.is_control()
        || matches!(u, 0x2028 | 0x2029)
        // Bidirectional marks, embeddings, overrides and isolates.
        || matches!(u, 0x061C | 0x200E | 0x200F | 0x202A..=0x202E | 0x2066..=0x2069)
        // Zero-width and invisible formatting characters, and the byte-order mark.
        || matches!(u, 0x200B..=0x200D | 0x2060..=0x2064 | 0xFEFF | 0x00AD)
        // Non-characters.
        || matches!(u, 0xFDD0..=0xFDEF)
        || (u & 0xFFFE) == 0xFFFE)
}

/// `text` with every character that is not [`is_printable`] written as `<U+XXXX>`, so the
/// result is one line of printable characters that still names what was there.
pub fn escaped(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if is_printable(c) {
            out.push(c);
        } else {
            out.push_str(&format!("<U+{:04X}>", u32::from(c)));
        }
    }
    out
}

/// The first character of `text` that is not printable, with its 1-based column.
pub fn first_unprintable(text: &str) -> Option<(usize, char)> {
    text.chars()
        .enumerate()
        .find(|(_, c)| !is_printable(*c))
        .map(|(i, c)| (i + 1, c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_breaks_controls_and_bidi_are_not_printable() {
        for c in [
            '\n',
            '\r',
            '\t',
            '\0',
            '\u{7f}',
            '\u{85}',
            '\u{2028}',
            '\u{2029}',
            '\u{202e}',
            '\u{2066}',
            '\u{200b}',
            '\u{feff}',
            '\u{fdd0}',
            '\u{fffe}',
            '\u{1ffff}',
        ] {
            assert!(!is_printable(c), "{c:?}");
        }
        for c in ['a', ' ', 'é', '—', '→', '"', '\\', '中', '😀'] {
            assert!(is_printable(c), "{c:?}");
        }
        assert_eq!(escaped("a\nb\u{2028}"), "a<U+000A>b<U+2028>");
        assert_eq!(first_unprintable("ab\u{202e}c"), Some((3, '\u{202e}')));
    }
}
