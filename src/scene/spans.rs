//! RON text → where each value of the scene sits. A pre-pass over the
//! token stream (comments, strings and raw strings skipped as tokens, not
//! searched) that walks the value tree and records, for every value, its
//! path — `target`, `target.from.radius`, `mesh[0]` (the first element of
//! `File("…")`), `twist[0][1][0]` — with the 1-based line and column of its
//! first token and, for a struct field, of the field's name. Errors found
//! after serde has read the records are placed with it: [`super::parse`]
//! asks for the path of what it checks, never for a word in the text.
//!
//! `Some(x)` is transparent (`x` gets the path). A call `Name(…)` whose
//! body starts with a list is a track's `Keys([…], …)` form, the one place
//! where `ron` does not look at the name; [`Spans::misnamed_track`] finds
//! such a call with another name (struct names and enum variants are
//! checked by `ron` and serde themselves).

use std::collections::HashMap;

/// A 1-based `(line, column)`; columns count characters.
pub(crate) type LineCol = (usize, usize);

/// Where one value sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Place {
    /// The field name, for a struct field.
    key: Option<LineCol>,
    /// The value's first token (inside `Some(…)`, the inner value's).
    value: LineCol,
}

/// `Name(` written in the text, with its path and place.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Call {
    name: String,
    at: LineCol,
    /// The body starts with `[`: the shape of `Keys([(frame, value), …])`.
    track_shaped: bool,
}

/// Every value's place in one scene text, by path.
#[derive(Clone, Debug, Default)]
pub(crate) struct Spans {
    places: HashMap<String, Place>,
    calls: Vec<Call>,
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Ident(String),
    /// A string, raw string, character, number or other literal.
    Atom,
    Punct(char),
}

/// The tokens of `text` with their places; comments and whitespace dropped.
fn tokens(text: &str) -> Vec<(Tok, LineCol)> {
    let c: Vec<char> = text.chars().collect();
    let n = c.len();
    let mut out = Vec::new();
    let (mut line, mut col) = (1usize, 1usize);
    let mut i = 0;
    // Advance over c[i..j], keeping line and column.
    let step = |i: &mut usize, j: usize, line: &mut usize, col: &mut usize| {
        for &ch in &c[*i..j.min(n)] {
            if ch == '\n' {
                *line += 1;
                *col = 1;
            } else {
                *col += 1;
            }
        }
        *i = j.min(n);
    };
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    while i < n {
        let at = (line, col);
        let ch = c[i];
        let j = if ch.is_whitespace() {
            i + 1
        } else if ch == '/' && c.get(i + 1) == Some(&'/') {
            (i..n).find(|&k| c[k] == '\n').unwrap_or(n)
        } else if ch == '/' && c.get(i + 1) == Some(&'*') {
            // RON block comments nest.
            let (mut k, mut depth) = (i + 2, 1usize);
            while k < n && depth > 0 {
                if c[k] == '/' && c.get(k + 1) == Some(&'*') {
                    depth += 1;
                    k += 2;
                } else if c[k] == '*' && c.get(k + 1) == Some(&'/') {
                    depth -= 1;
                    k += 2;
                } else {
                    k += 1;
                }
            }
            k
        } else if ch == '"' || ch == '\'' || (ch == 'b' && matches!(c.get(i + 1), Some('"' | '\'')))
        {
            let start = if ch == 'b' { i + 1 } else { i };
            let quote = c[start];
            let mut k = start + 1;
            while k < n && c[k] != quote {
                k += if c[k] == '\\' { 2 } else { 1 };
            }
            out.push((Tok::Atom, at));
            k + 1
        } else if ch == 'r' && matches!(c.get(i + 1), Some('"' | '#')) && {
            let hashes = c[i + 1..].iter().take_while(|&&h| h == '#').count();
            c.get(i + 1 + hashes) == Some(&'"')
        } {
            let hashes = c[i + 1..].iter().take_while(|&&h| h == '#').count();
            let mut k = i + 2 + hashes;
            while k < n
                && !(c[k] == '"'
                    && c[k + 1..]
                        .iter()
                        .take(hashes)
                        .filter(|&&h| h == '#')
                        .count()
                        == hashes)
            {
                k += 1;
            }
            out.push((Tok::Atom, at));
            k + 1 + hashes
        } else if ch.is_ascii_digit()
            || ((ch == '-' || ch == '+' || ch == '.')
                && c.get(i + 1)
                    .is_some_and(|d| d.is_ascii_digit() || *d == '.'))
        {
            let mut k = i + 1;
            while k < n
                && (ident(c[k])
                    || c[k] == '.'
                    || ((c[k] == '-' || c[k] == '+') && matches!(c[k - 1], 'e' | 'E')))
            {
                k += 1;
            }
            out.push((Tok::Atom, at));
            k
        } else if ident(ch) {
            let k = (i..n).find(|&k| !ident(c[k])).unwrap_or(n);
            // `r#name` is an identifier too.
            out.push((Tok::Ident(c[i..k].iter().collect()), at));
            k
        } else if ch == 'r' && c.get(i + 1) == Some(&'#') {
            let k = (i + 2..n).find(|&k| !ident(c[k])).unwrap_or(n);
            out.push((Tok::Ident(c[i + 2..k].iter().collect()), at));
            k
        } else {
            out.push((Tok::Punct(ch), at));
            i + 1
        };
        let next = j.max(i + 1);
        step(&mut i, next, &mut line, &mut col);
    }
    out
}

/// The walk over the tokens, filling a [`Spans`].
struct Walk<'t> {
    toks: &'t [(Tok, LineCol)],
    i: usize,
    spans: Spans,
}

impl Walk<'_> {
    fn peek(&self, k: usize) -> Option<&Tok> {
        self.toks.get(self.i + k).map(|t| &t.0)
    }

    fn punct(&self, k: usize, p: char) -> bool {
        self.peek(k) == Some(&Tok::Punct(p))
    }

    fn record(&mut self, path: &str, key: Option<LineCol>, value: LineCol) {
        let place = self
            .spans
            .places
            .entry(path.to_owned())
            .or_insert(Place { key, value });
        place.value = value;
        if key.is_some() {
            place.key = key;
        }
    }

    /// One value at `path`, whose field name (if any) is at `key`.
    fn value(&mut self, path: &str, key: Option<LineCol>) {
        let Some((tok, at)) = self.toks.get(self.i).cloned() else {
            return;
        };
        self.record(path, key, at);
        match tok {
            Tok::Ident(name) if self.punct(1, '(') => {
                self.i += 2;
                if name == "Some" {
                    self.value(path, key);
                    self.close(')');
                } else {
                    let track_shaped = self.punct(0, '[');
                    self.spans.calls.push(Call {
                        name,
                        at,
                        track_shaped,
                    });
                    self.body(path, ')');
                }
            }
            Tok::Punct('(') => {
                self.i += 1;
                self.body(path, ')');
            }
            Tok::Punct('[') => {
                self.i += 1;
                self.body(path, ']');
            }
            Tok::Punct('{') => {
                self.i += 1;
                self.map(path);
            }
            _ => self.i += 1,
        }
    }

    /// The inside of `(…)` or `[…]` up to `end`: named fields, or elements.
    fn body(&mut self, path: &str, end: char) {
        let named = end == ')' && matches!(self.peek(0), Some(Tok::Ident(_))) && self.punct(1, ':');
        let mut index = 0;
        while self.i < self.toks.len() && !self.punct(0, end) {
            if named {
                let (Tok::Ident(field), at) = self.toks[self.i].clone() else {
                    break;
                };
                self.i += 2; // the name and `:`
                let child = if path.is_empty() {
                    field
                } else {
                    format!("{path}.{field}")
                };
                self.value(&child, Some(at));
            } else {
                let child = format!("{path}[{index}]");
                self.value(&child, None);
                index += 1;
            }
            if self.punct(0, ',') {
                self.i += 1;
            } else if !self.punct(0, end) {
                // Not RON the walk understands: stop here (ron has read it).
                break;
            }
        }
        self.close(end);
    }

    /// `{key: value, …}`: each value at `path[k]`, the k-th entry.
    fn map(&mut self, path: &str) {
        let mut index = 0;
        while self.i < self.toks.len() && !self.punct(0, '}') {
            self.value(&format!("{path}{{{index}}}"), None);
            if self.punct(0, ':') {
                self.i += 1;
            }
            self.value(&format!("{path}[{index}]"), None);
            index += 1;
            if self.punct(0, ',') {
                self.i += 1;
            } else if !self.punct(0, '}') {
                break;
            }
        }
        self.close('}');
    }

    fn close(&mut self, end: char) {
        if self.punct(0, end) {
            self.i += 1;
        }
    }
}

impl Spans {
    /// The places of every value in `text` (RON that `ron` has read).
    pub(crate) fn of(text: &str) -> Spans {
        let toks = tokens(text);
        let mut walk = Walk {
            toks: &toks,
            i: 0,
            spans: Spans::default(),
        };
        walk.value("", None);
        walk.spans
    }

    /// Where the value at `path` starts.
    pub(crate) fn value(&self, path: &str) -> Option<LineCol> {
        self.places.get(path).map(|p| p.value)
    }

    /// Where the field name of the value at `path` is.
    pub(crate) fn key(&self, path: &str) -> Option<LineCol> {
        self.places.get(path).and_then(|p| p.key)
    }

    /// The first track written `Name([…], …)` with a name other than
    /// `Keys`: its name and place.
    pub(crate) fn misnamed_track(&self) -> Option<(&str, LineCol)> {
        self.calls
            .iter()
            .find(|c| c.track_shaped && c.name != "Keys")
            .map(|c| (c.name.as_str(), c.at))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_name_fields_elements_and_calls() {
        let text = "Scene(\n  // target: Arc(radius: 9)\n  mesh: File(\"a.obj\"),\n  target: Morph(from: Arc(radius: 2.5), to: Line(), amount: 0.5),\n  twist: Keys([(1, 0), (24, -9e-1)], Linear),\n  skeleton: (centerline: Some(r#\"c\\\".txt\"#), ends: ((0, 0, 0), (1, 1, 1))),\n  /* a /* nested */ comment */ stretch: 1.0,\n)";
        let s = Spans::of(text);
        assert_eq!(s.value(""), Some((1, 1)));
        assert_eq!(s.key("mesh"), Some((3, 3)));
        assert_eq!(s.value("mesh"), Some((3, 9)));
        assert_eq!(s.value("mesh[0]"), Some((3, 14)));
        assert_eq!(s.key("target"), Some((4, 3)));
        assert_eq!(s.value("target.from"), Some((4, 23)));
        assert_eq!(s.value("target.from.radius"), Some((4, 35)));
        assert_eq!(s.key("target.amount"), Some((4, 53)));
        assert_eq!(s.value("twist[0][1][1]"), Some((5, 29)));
        assert_eq!(s.value("twist[1]"), Some((5, 38)));
        assert_eq!(s.value("skeleton.centerline"), Some((6, 31)));
        assert_eq!(s.value("skeleton.ends[1][2]"), Some((6, 71)));
        assert_eq!(s.key("stretch"), Some((7, 32)));
        assert_eq!(s.value("stretch"), Some((7, 41)));
        assert_eq!(s.value("target.radius"), None);
        assert_eq!(s.misnamed_track(), None);
    }

    #[test]
    fn a_track_with_another_name_is_found_where_it_is() {
        let text = "Scene(name: \"Key([\", // Key([(1, 0)])\n  twist: Keys([(1, 0)]), stretch: Key([(1, 1)]))";
        assert_eq!(Spans::of(text).misnamed_track(), Some(("Key", (2, 35))));
    }
}
