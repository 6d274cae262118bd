//! A RON reader that keeps the byte span of every value, so that every diagnostic about a graph
//! file can point at the exact text. (The `ron` crate reports positions of syntax errors only;
//! type and reference errors need spans of values too.) It reads the RON used by graph files:
//! structs, tuples, lists, maps, strings (with escapes and raw strings), numbers, booleans,
//! identifiers, `Some`/`None`, comments and trailing commas.

use std::ops::Range;

/// Byte range in the source text.
pub type Span = Range<usize>;

/// A value with its span.
#[derive(Debug, Clone, PartialEq)]
pub struct Spanned<T> {
    /// The value.
    pub value: T,
    /// Where it was written.
    pub span: Span,
}

/// A RON value.
#[derive(Debug, Clone, PartialEq)]
pub enum Ron {
    /// `true` / `false`.
    Bool(bool),
    /// An integer literal.
    Int(i64),
    /// A float literal.
    Float(f64),
    /// A string literal.
    Str(String),
    /// A bare identifier (enum unit variant).
    Ident(String),
    /// `[a, b]`.
    List(Vec<Spanned<Ron>>),
    /// `{ k: v }`, in written order (duplicates kept so they can be reported).
    Map(Vec<(Spanned<Ron>, Spanned<Ron>)>),
    /// `Name(field: v, …)` or `(field: v, …)`.
    Struct {
        /// Struct name, if written.
        name: Option<String>,
        /// Fields in written order.
        fields: Vec<(Spanned<String>, Spanned<Ron>)>,
    },
    /// `Name(a, b)` or `(a, b)`; `()` is an empty tuple.
    Tuple {
        /// Tuple-struct name, if written.
        name: Option<String>,
        /// Items.
        items: Vec<Spanned<Ron>>,
    },
    /// `None`.
    None,
    /// `Some(v)`.
    Some(Box<Spanned<Ron>>),
}

impl Ron {
    /// A word for the kind of value, for diagnostics.
    pub fn kind(&self) -> &'static str {
        match self {
            Ron::Bool(_) => "a boolean",
            Ron::Int(_) => "an integer",
            Ron::Float(_) => "a float",
            Ron::Str(_) => "a string",
            Ron::Ident(_) => "an identifier",
            Ron::List(_) => "a list",
            Ron::Map(_) => "a map",
            Ron::Struct { .. } => "a struct",
            Ron::Tuple { .. } => "a tuple",
            Ron::None | Ron::Some(_) => "an option",
        }
    }
}

/// A syntax error: where, and what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntaxError {
    /// Where the parser stopped.
    pub span: Span,
    /// What it found.
    pub found: String,
    /// What it expected.
    pub expected: String,
}

/// Parses one RON value filling the whole input (comments and whitespace around it allowed).
pub fn parse(src: &str) -> Result<Spanned<Ron>, SyntaxError> {
    let mut p = Parser {
        src,
        b: src.as_bytes(),
        i: 0,
        depth: 0,
    };
    p.skip_ws()?;
    p.skip_attributes()?;
    let v = p.value()?;
    p.skip_ws()?;
    if p.i < p.b.len() {
        return Err(p.err_here("the end of the file"));
    }
    Ok(v)
}

struct Parser<'a> {
    src: &'a str,
    b: &'a [u8],
    i: usize,
    depth: usize,
}

/// Nesting limit: deeper input is refused instead of overflowing the stack.
const MAX_DEPTH: usize = 128;

impl<'a> Parser<'a> {
    fn err_here(&self, expected: &str) -> SyntaxError {
        let (found, len) = self.describe_here();
        SyntaxError {
            span: self.i..(self.i + len).min(self.b.len()),
            found,
            expected: expected.to_string(),
        }
    }

    fn describe_here(&self) -> (String, usize) {
        match self.src.get(self.i..).and_then(|s| s.chars().next()) {
            None => ("the end of the file".into(), 0),
            Some(c) if c.is_alphanumeric() || c == '_' => {
                let word: String = self.src[self.i..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                (format!("`{word}`"), word.len())
            }
            Some(c) => (format!("`{c}`"), c.len_utf8()),
        }
    }

    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }

    fn skip_ws(&mut self) -> Result<(), SyntaxError> {
        loop {
            match self.peek() {
                Some(b' ' | b'\t' | b'\n' | b'\r') => self.i += 1,
                Some(b'/') if self.b.get(self.i + 1) == Some(&b'/') => {
                    while let Some(c) = self.peek() {
                        if c == b'\n' {
                            break;
                        }
                        self.i += 1;
                    }
                }
                Some(b'/') if self.b.get(self.i + 1) == Some(&b'*') => {
                    let start = self.i;
                    self.i += 2;
                    let mut nest = 1;
                    while nest > 0 {
                        match (self.peek(), self.b.get(self.i + 1)) {
                            (None, _) => {
                                return Err(SyntaxError {
                                    span: start..start + 2,
                                    found: "a comment that never ends".into(),
                                    expected: "`*/` closing the comment".into(),
                                });
                            }
                            (Some(b'*'), Some(b'/')) => {
                                nest -= 1;
                                self.i += 2;
                            }
                            (Some(b'/'), Some(b'*')) => {
                                nest += 1;
                                self.i += 2;
                            }
                            _ => self.i += 1,
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    /// Skips `#![enable(...)]` attributes at the top of a file.
    fn skip_attributes(&mut self) -> Result<(), SyntaxError> {
        while self.peek() == Some(b'#') {
            while let Some(c) = self.peek() {
                self.i += 1;
                if c == b']' {
                    break;
                }
            }
            self.skip_ws()?;
        }
        Ok(())
    }

    fn expect(&mut self, c: u8, what: &str) -> Result<(), SyntaxError> {
        self.skip_ws()?;
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(self.err_here(what))
        }
    }

    fn value(&mut self) -> Result<Spanned<Ron>, SyntaxError> {
        self.skip_ws()?;
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.err_here("less deeply nested values"));
        }
        let start = self.i;
        let v = match self.peek() {
            None => Err(self.err_here("a value")),
            Some(b'"') => self.string().map(Ron::Str),
            Some(b'r') if matches!(self.b.get(self.i + 1), Some(b'"' | b'#')) => {
                self.raw_string().map(Ron::Str)
            }
            Some(b'[') => self.list(),
            Some(b'{') => self.map(),
            Some(b'(') => self.parens(None),
            Some(c) if c == b'-' || c == b'+' || c == b'.' || c.is_ascii_digit() => self.number(),
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => self.word(),
            Some(_) => Err(self.err_here("a value")),
        };
        self.depth -= 1;
        Ok(Spanned {
            value: v?,
            span: start..self.i,
        })
    }

    fn ident(&mut self) -> Option<String> {
        let start = self.i;
        // `r#type` raw identifiers.
        if self.b.get(self.i..self.i + 2) == Some(b"r#") {
            self.i += 2;
        }
        let id_start = self.i;
        while let Some(c) = self.peek() {
            if c.is_ascii_alphanumeric() || c == b'_' {
                self.i += 1;
            } else {
                break;
            }
        }
        if self.i == id_start {
            self.i = start;
            None
        } else {
            Some(self.src[id_start..self.i].to_string())
        }
    }

    fn word(&mut self) -> Result<Ron, SyntaxError> {
        let start = self.i;
        let w = self.ident().ok_or_else(|| self.err_here("a value"))?;
        match w.as_str() {
            "true" => return Ok(Ron::Bool(true)),
            "false" => return Ok(Ron::Bool(false)),
            "None" => return Ok(Ron::None),
            "inf" => return Ok(Ron::Float(f64::INFINITY)),
            "NaN" => return Ok(Ron::Float(f64::NAN)),
            _ => {}
        }
        let after = self.i;
        self.skip_ws()?;
        if self.peek() == Some(b'(') {
            if w == "Some" {
                self.i += 1;
                let v = self.value()?;
                self.skip_ws()?;
                if self.peek() == Some(b',') {
                    self.i += 1;
                }
                self.expect(b')', "`)` closing `Some(`")?;
                return Ok(Ron::Some(Box::new(v)));
            }
            return self.parens(Some(w));
        }
        self.i = after;
        let _ = start;
        Ok(Ron::Ident(w))
    }

    /// `( … )`: a struct when the first item is `ident:`, else a tuple.
    fn parens(&mut self, name: Option<String>) -> Result<Ron, SyntaxError> {
        self.expect(b'(', "`(`")?;
        self.skip_ws()?;
        // Look ahead for `ident :` (but not `::`).
        let save = self.i;
        let is_struct = match self.ident() {
            Some(_) => {
                self.skip_ws()?;
                let r = self.peek() == Some(b':');
                self.i = save;
                r
            }
            None => false,
        };
        if is_struct {
            let mut fields = Vec::new();
            loop {
                self.skip_ws()?;
                if self.peek() == Some(b')') {
                    self.i += 1;
                    break;
                }
                let fs = self.i;
                let f = self
                    .ident()
                    .ok_or_else(|| self.err_here("a field name or `)`"))?;
                let fspan = fs..self.i;
                self.expect(b':', "`:` after the field name")?;
                let v = self.value()?;
                fields.push((
                    Spanned {
                        value: f,
                        span: fspan,
                    },
                    v,
                ));
                self.skip_ws()?;
                match self.peek() {
                    Some(b',') => self.i += 1,
                    Some(b')') => {}
                    _ => return Err(self.err_here("`,` or `)`")),
                }
            }
            Ok(Ron::Struct { name, fields })
        } else {
            let mut items = Vec::new();
            loop {
                self.skip_ws()?;
                if self.peek() == Some(b')') {
                    self.i += 1;
                    break;
                }
                items.push(self.value()?);
                self.skip_ws()?;
                match self.peek() {
                    Some(b',') => self.i += 1,
                    Some(b')') => {}
                    _ => return Err(self.err_here("`,` or `)`")),
                }
            }
            Ok(Ron::Tuple { name, items })
        }
    }

    fn list(&mut self) -> Result<Ron, SyntaxError> {
        self.i += 1;
        let mut items = Vec::new();
        loop {
            self.skip_ws()?;
            if self.peek() == Some(b']') {
                self.i += 1;
                return Ok(Ron::List(items));
            }
            items.push(self.value()?);
            self.skip_ws()?;
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(b']') => {}
                _ => return Err(self.err_here("`,` or `]`")),
            }
        }
    }

    fn map(&mut self) -> Result<Ron, SyntaxError> {
        self.i += 1;
        let mut entries = Vec::new();
        loop {
            self.skip_ws()?;
            if self.peek() == Some(b'}') {
                self.i += 1;
                return Ok(Ron::Map(entries));
            }
            let k = self.value()?;
            self.expect(b':', "`:` after the map key")?;
            let v = self.value()?;
            entries.push((k, v));
            self.skip_ws()?;
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(b'}') => {}
                _ => return Err(self.err_here("`,` or `}`")),
            }
        }
    }

    fn string(&mut self) -> Result<String, SyntaxError> {
        let start = self.i;
        self.i += 1;
        let mut out = String::new();
        loop {
            let rest = &self.src[self.i..];
            let Some(c) = rest.chars().next() else {
                return Err(SyntaxError {
                    span: start..start + 1,
                    found: "a string that never ends".into(),
                    expected: "`\"` closing the string".into(),
                });
            };
            self.i += c.len_utf8();
            match c {
                '"' => return Ok(out),
                '\\' => {
                    let esc_start = self.i - 1;
                    let e = self.src[self.i..].chars().next();
                    self.i += e.map_or(0, char::len_utf8);
                    match e {
                        Some('n') => out.push('\n'),
                        Some('t') => out.push('\t'),
                        Some('r') => out.push('\r'),
                        Some('0') => out.push('\0'),
                        Some('\\') => out.push('\\'),
                        Some('"') => out.push('"'),
                        Some('\'') => out.push('\''),
                        Some('u') if self.peek() == Some(b'{') => {
                            let close = self.src[self.i..].find('}').map(|k| self.i + k);
                            let ch = close
                                .and_then(|c| {
                                    u32::from_str_radix(&self.src[self.i + 1..c], 16).ok()
                                })
                                .and_then(char::from_u32);
                            match (ch, close) {
                                (Some(ch), Some(c)) => {
                                    out.push(ch);
                                    self.i = c + 1;
                                }
                                _ => {
                                    return Err(SyntaxError {
                                        span: esc_start..self.i,
                                        found: "a bad unicode escape".into(),
                                        expected: "`\\u{XXXX}` with a valid code point".into(),
                                    });
                                }
                            }
                        }
                        _ => {
                            return Err(SyntaxError {
                                span: esc_start..self.i,
                                found: "an unknown escape".into(),
                                expected: "one of \\n \\t \\r \\0 \\\\ \\\" \\u{…}".into(),
                            });
                        }
                    }
                }
                c => out.push(c),
            }
        }
    }

    fn raw_string(&mut self) -> Result<String, SyntaxError> {
        let start = self.i;
        self.i += 1;
        let mut hashes = 0;
        while self.peek() == Some(b'#') {
            hashes += 1;
            self.i += 1;
        }
        if self.peek() != Some(b'"') {
            return Err(self.err_here("`\"` opening the raw string"));
        }
        self.i += 1;
        let close: String = std::iter::once('"')
            .chain(std::iter::repeat_n('#', hashes))
            .collect();
        match self.src[self.i..].find(&close) {
            Some(k) => {
                let s = self.src[self.i..self.i + k].to_string();
                self.i += k + close.len();
                Ok(s)
            }
            None => Err(SyntaxError {
                span: start..start + 1,
                found: "a raw string that never ends".into(),
                expected: format!("`{close}` closing the raw string"),
            }),
        }
    }

    fn number(&mut self) -> Result<Ron, SyntaxError> {
        let start = self.i;
        if matches!(self.peek(), Some(b'-' | b'+')) {
            self.i += 1;
        }
        if self.src[self.i..].starts_with("inf") {
            self.i += 3;
            let neg = self.b[start] == b'-';
            return Ok(Ron::Float(if neg {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            }));
        }
        let mut is_float = false;
        while let Some(c) = self.peek() {
            match c {
                b'0'..=b'9' | b'_' => self.i += 1,
                b'.' => {
                    is_float = true;
                    self.i += 1;
                }
                b'e' | b'E' => {
                    is_float = true;
                    self.i += 1;
                    if matches!(self.peek(), Some(b'-' | b'+')) {
                        self.i += 1;
                    }
                }
                _ => break,
            }
        }
        let text: String = self.src[start..self.i]
            .chars()
            .filter(|c| *c != '_')
            .collect();
        let bad = |s: &Self| SyntaxError {
            span: start..s.i.max(start + 1),
            found: format!("`{}`", &s.src[start..s.i.max(start + 1).min(s.src.len())]),
            expected: "a number".into(),
        };
        if is_float {
            text.parse::<f64>().map(Ron::Float).map_err(|_| bad(self))
        } else {
            text.parse::<i64>().map(Ron::Int).map_err(|_| bad(self))
        }
    }
}

/// 1-based line and column (in chars) of a byte offset.
pub fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = src.get(..offset).unwrap_or(src);
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_graph_like_text_with_spans() {
        let src =
            "// c\n(format: 1, nodes: {\"a\": (type: \"Number\", params: {\"value\": -2.5e1}),},)";
        let v = parse(src).unwrap();
        let Ron::Struct { fields, .. } = &v.value else {
            panic!("struct expected")
        };
        assert_eq!(fields[0].0.value, "format");
        assert_eq!(&src[fields[0].1.span.clone()], "1");
        let Ron::Map(nodes) = &fields[1].1.value else {
            panic!("map expected")
        };
        assert_eq!(nodes[0].0.value, Ron::Str("a".into()));
    }

    #[test]
    fn reports_position_of_syntax_errors() {
        let e = parse("(a: 1,\n b: )").unwrap_err();
        assert_eq!(line_col("(a: 1,\n b: )", e.span.start), (2, 5));
        assert!(parse("[").is_err());
        assert!(parse(&"[".repeat(10_000)).is_err());
        assert!(parse("\"abc").is_err());
    }
}
