//! Small text-parsing helpers shared by the text formats: a whitespace tokenizer that tracks
//! line numbers, number parsing, and shortest round-trip float output.

use std::io::Write;

/// Whitespace-separated tokens with 1-based line numbers. With `hash_comments`, `#` starts a
/// comment running to the end of the line.
pub(crate) struct Tokens<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: u64,
    hash_comments: bool,
}

impl<'a> Tokens<'a> {
    pub(crate) fn new(bytes: &'a [u8], first_line: u64, hash_comments: bool) -> Self {
        Tokens {
            bytes,
            pos: 0,
            line: first_line,
            hash_comments,
        }
    }
    /// Line of the next token (or of the end of input).
    pub(crate) fn line(&mut self) -> u64 {
        self.skip_space();
        self.line
    }
    fn skip_space(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            if b == b'\n' {
                self.line += 1;
                self.pos += 1;
            } else if b.is_ascii_whitespace() || b == 0 {
                self.pos += 1;
            } else if b == b'#' && self.hash_comments {
                while let Some(&c) = self.bytes.get(self.pos) {
                    if c == b'\n' {
                        break;
                    }
                    self.pos += 1;
                }
            } else {
                break;
            }
        }
    }
    /// The next token and its line.
    pub(crate) fn next_token(&mut self) -> Option<(&'a [u8], u64)> {
        self.skip_space();
        let start = self.pos;
        while let Some(&b) = self.bytes.get(self.pos) {
            if b.is_ascii_whitespace() || b == 0 || (b == b'#' && self.hash_comments) {
                break;
            }
            self.pos += 1;
        }
        (self.pos > start).then(|| (&self.bytes[start..self.pos], self.line))
    }
}

/// Parses a float token (`nan`/`inf` accepted; finiteness is the caller's check).
pub(crate) fn parse_f64(tok: &[u8]) -> Option<f64> {
    std::str::from_utf8(tok).ok()?.parse::<f64>().ok()
}

/// Parses an integer token; an integral float such as `3.0` or `1e3` is accepted too.
pub(crate) fn parse_i64(tok: &[u8]) -> Option<i64> {
    let s = std::str::from_utf8(tok).ok()?;
    if let Ok(v) = s.parse::<i64>() {
        return Some(v);
    }
    let f = s.parse::<f64>().ok()?;
    (f.fract() == 0.0 && f.abs() < 9.0e15).then_some(f as i64)
}

/// Writes `x` with the shortest decimal that parses back to the same `f64`.
pub(crate) fn write_f64(w: &mut impl Write, x: f64) -> std::io::Result<()> {
    if x == x.trunc() && x.abs() < 1e15 {
        // Integral values: no trailing ".0" needed; `-0.0` keeps its sign.
        if x == 0.0 && x.is_sign_negative() {
            return w.write_all(b"-0");
        }
        return write!(w, "{}", x as i64);
    }
    write!(w, "{x:?}")
}

/// Splits a byte buffer into lines (without `\n` and a trailing `\r`), numbered from 1.
pub(crate) fn lines(bytes: &[u8]) -> impl Iterator<Item = (u64, &[u8])> {
    bytes.split(|&b| b == b'\n').enumerate().map(|(i, l)| {
        let l = l.strip_suffix(b"\r").unwrap_or(l);
        (i as u64 + 1, l)
    })
}
