//! Text for messages: input quoted in an error stays one line and cannot
//! drive the terminal.

/// `s` with every control character escaped (`\n`, `\u{1b}`, …), so that a
/// message quoting a file name or file content stays one line and cannot
/// drive the terminal.
///
/// ```
/// assert_eq!(tubemorph::util::text::printable("a\u{1b}[2Jb\n"), "a\\u{1b}[2Jb\\n");
/// ```
pub fn printable(s: &str) -> String {
    if !s.chars().any(needs_escape) {
        return s.to_owned();
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if needs_escape(c) {
            out.extend(c.escape_debug());
        } else {
            out.push(c);
        }
    }
    out
}

fn needs_escape(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{2028}' | '\u{2029}' | '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

/// A short, escaped excerpt of input text for a message: at most
/// `max_chars` characters (then `…`), control characters escaped.
///
/// ```
/// assert_eq!(tubemorph::util::text::excerpt("root:x:0:0:root:/root:/bin/bash", 8), "root:x:0…");
/// assert_eq!(tubemorph::util::text::excerpt("1.5\u{7}", 8), "1.5\\u{7}");
/// ```
pub fn excerpt(s: &str, max_chars: usize) -> String {
    let mut chars = s.chars();
    let head: String = chars.by_ref().take(max_chars).collect();
    let more = chars.next().is_some();
    let mut out = printable(&head);
    if more {
        out.push('…');
    }
    out
}
