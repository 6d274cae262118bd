//! A streaming STEP Part 21 (ISO 10303-21) writer: header, DATA section, entity instances and parameter
//! encoding (round-trip exact reals, escaped strings, enumerations, references, lists, typed parameters).
//!
//! Entities are written one at a time into a reusable line buffer and then to the underlying [`Write`], so a
//! file with millions of entities never builds one large string. Instance numbers are handed out in write order,
//! so the same calls give the same bytes.

use std::fmt::Write as _;
use std::io::Write;
use thiserror::Error;

/// A reference to a written entity instance (`#n`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Ref(pub u64);

/// What can go wrong while writing Part 21.
#[derive(Debug, Error)]
pub enum P21Error {
    /// Writing to the output failed.
    #[error("write failed: {0}")]
    Io(#[from] std::io::Error),
    /// A real parameter was NaN or infinite (Part 21 has no encoding for them).
    #[error("entity #{entity} ({name}) has a non-finite real parameter")]
    NonFinite {
        /// Instance number of the entity being written.
        entity: u64,
        /// Its entity name.
        name: String,
    },
}

/// The three header entities of a Part 21 file.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// FILE_DESCRIPTION.description (e.g. `ViewDefinition [DesignTransferView]`).
    pub description: Vec<String>,
    /// FILE_DESCRIPTION.implementation_level (`2;1`).
    pub implementation_level: String,
    /// FILE_NAME.name.
    pub name: String,
    /// FILE_NAME.time_stamp, fixed by the caller so output is reproducible.
    pub time_stamp: String,
    /// FILE_NAME.author.
    pub author: Vec<String>,
    /// FILE_NAME.organization.
    pub organization: Vec<String>,
    /// FILE_NAME.preprocessor_version.
    pub preprocessor_version: String,
    /// FILE_NAME.originating_system.
    pub originating_system: String,
    /// FILE_NAME.authorization.
    pub authorization: String,
    /// FILE_SCHEMA.schema_identifiers (e.g. `IFC4`).
    pub schema: Vec<String>,
}

impl Header {
    /// A header with Montedoro's fixed time stamp `1970-01-01T00:00:00` and the given file name and schema.
    pub fn new(name: &str, description: &str, schema: &str) -> Self {
        Self {
            description: vec![description.to_string()],
            implementation_level: "2;1".to_string(),
            name: name.to_string(),
            time_stamp: "1970-01-01T00:00:00".to_string(),
            author: vec![String::new()],
            organization: vec![String::new()],
            preprocessor_version: concat!("montedoro-exchange ", env!("CARGO_PKG_VERSION"))
                .to_string(),
            originating_system: "Montedoro".to_string(),
            authorization: String::new(),
            schema: vec![schema.to_string()],
        }
    }
}

/// Appends `v` to `out` in a Part 21 REAL form that parses back to exactly the same `f64`: the shortest
/// round-trip decimal digits, always with a `.`, exponent as `E` (`1.5`, `-2.`, `1.E-05`, `1.2345E+20`).
/// `-0.0` is written as `0.`. Non-finite values are the caller's to reject (they are written as `0.`).
pub fn format_real(out: &mut String, v: f64) {
    if !v.is_finite() || v == 0.0 {
        out.push_str("0.");
        return;
    }
    let start = out.len();
    let _ = write!(out, "{v:?}");
    // `{:?}` gives the shortest round-trip digits: `1.5`, `100.0`, `1e-5`, `1.5e-7`, `1e16`.
    if let Some(e) = out[start..].find('e') {
        let epos = start + e;
        let exp: String = out[epos + 1..].to_string();
        out.truncate(epos);
        if !out[start..].contains('.') {
            out.push('.');
        }
        let (sign, digits) = match exp.strip_prefix('-') {
            Some(d) => ('-', d),
            None => ('+', exp.as_str()),
        };
        out.push('E');
        out.push(sign);
        if digits.len() < 2 {
            out.push('0');
        }
        out.push_str(digits);
    } else if out[start..].ends_with(".0") {
        out.truncate(out.len() - 1);
    }
}

/// Appends `s` as a Part 21 string literal (with quotes): `'` doubled, `\` doubled, characters outside printable
/// ASCII as `\X2\hhhh…\X0\` runs (UTF-16 code units of the Basic Multilingual Plane) or `\X4\hhhhhhhh…\X0\`
/// (other planes).
pub fn format_string(out: &mut String, s: &str) {
    out.push('\'');
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\'' => out.push_str("''"),
            '\\' => out.push_str("\\\\"),
            ' '..='~' => out.push(c),
            _ => {
                let wide = (c as u32) > 0xFFFF;
                out.push_str(if wide { "\\X4\\" } else { "\\X2\\" });
                let _ = if wide {
                    write!(out, "{:08X}", c as u32)
                } else {
                    write!(out, "{:04X}", c as u32)
                };
                while let Some(&n) = chars.peek() {
                    let n_wide = (n as u32) > 0xFFFF;
                    if (' '..='~').contains(&n) || n_wide != wide {
                        break;
                    }
                    let _ = if wide {
                        write!(out, "{:08X}", n as u32)
                    } else {
                        write!(out, "{:04X}", n as u32)
                    };
                    chars.next();
                }
                out.push_str("\\X0\\");
            }
        }
    }
    out.push('\'');
}

/// Parameter encoder for one entity instance: every call appends one parameter, separated by commas; lists and
/// typed parameters nest.
pub struct Params<'a> {
    out: &'a mut String,
    first: bool,
    bad_real: &'a mut bool,
    sink: &'a mut dyn Write,
    io_error: &'a mut Option<std::io::Error>,
}

/// Entity text beyond this many bytes is passed on to the output while the entity is still being written, so
/// one huge list (a million-point coordinate list) never sits in memory as one string.
const FLUSH_AT: usize = 1 << 16;

impl<'a> Params<'a> {
    fn sep(&mut self) {
        if self.out.len() >= FLUSH_AT && self.io_error.is_none() {
            if let Err(e) = self.sink.write_all(self.out.as_bytes()) {
                *self.io_error = Some(e);
            }
            self.out.clear();
        }
        if !self.first {
            self.out.push(',');
        }
        self.first = false;
    }
    fn nested(&mut self, f: impl FnOnce(&mut Params<'_>)) {
        let mut p = Params {
            out: self.out,
            first: true,
            bad_real: self.bad_real,
            sink: self.sink,
            io_error: self.io_error,
        };
        f(&mut p);
    }
    /// An INTEGER.
    pub fn int(&mut self, v: i64) -> &mut Self {
        self.sep();
        let _ = write!(self.out, "{v}");
        self
    }
    /// A REAL (round-trip exact; non-finite values make the entity fail with [`P21Error::NonFinite`]).
    pub fn real(&mut self, v: f64) -> &mut Self {
        self.sep();
        if !v.is_finite() {
            *self.bad_real = true;
        }
        format_real(self.out, v);
        self
    }
    /// A REAL written with at most `decimals` digits after the point (trailing zeros dropped): parses back
    /// within half a unit of the last digit. For coordinates whose resolution the caller has chosen.
    pub fn real_fixed(&mut self, v: f64, decimals: usize) -> &mut Self {
        self.sep();
        if !v.is_finite() {
            *self.bad_real = true;
            self.out.push_str("0.");
            return self;
        }
        let start = self.out.len();
        let _ = write!(self.out, "{v:.decimals$}");
        if self.out[start..].contains('.') {
            while self.out.ends_with('0') {
                self.out.pop();
            }
        } else {
            self.out.push('.');
        }
        if &self.out[start..] == "-0." {
            self.out.replace_range(start.., "0.");
        }
        self
    }
    /// A STRING.
    pub fn string(&mut self, s: &str) -> &mut Self {
        self.sep();
        format_string(self.out, s);
        self
    }
    /// A STRING, or `$` when `None`.
    pub fn opt_string(&mut self, s: Option<&str>) -> &mut Self {
        match s {
            Some(s) => self.string(s),
            None => self.unset(),
        }
    }
    /// An ENUMERATION value, given without dots (`enumeration("T")` writes `.T.`).
    pub fn enumeration(&mut self, v: &str) -> &mut Self {
        self.sep();
        self.out.push('.');
        self.out.push_str(v);
        self.out.push('.');
        self
    }
    /// A BOOLEAN/LOGICAL as `.T.` / `.F.`.
    pub fn boolean(&mut self, v: bool) -> &mut Self {
        self.enumeration(if v { "T" } else { "F" })
    }
    /// An entity instance reference `#n`.
    pub fn reference(&mut self, r: Ref) -> &mut Self {
        self.sep();
        let _ = write!(self.out, "#{}", r.0);
        self
    }
    /// `$`: an unset optional attribute.
    pub fn unset(&mut self) -> &mut Self {
        self.sep();
        self.out.push('$');
        self
    }
    /// `*`: a derived (or redeclared) attribute.
    pub fn derived(&mut self) -> &mut Self {
        self.sep();
        self.out.push('*');
        self
    }
    /// A list `( … )` whose items `f` writes.
    pub fn list(&mut self, f: impl FnOnce(&mut Params<'_>)) -> &mut Self {
        self.sep();
        self.out.push('(');
        self.nested(f);
        self.out.push(')');
        self
    }
    /// A typed parameter `NAME( … )`, e.g. `IFCLABEL('x')` or `LENGTH_MEASURE(1.E-07)`.
    pub fn typed(&mut self, name: &str, f: impl FnOnce(&mut Params<'_>)) -> &mut Self {
        self.sep();
        self.out.push_str(name);
        self.out.push('(');
        self.nested(f);
        self.out.push(')');
        self
    }
    /// A list of references.
    pub fn refs(&mut self, rs: &[Ref]) -> &mut Self {
        self.list(|p| {
            for &r in rs {
                p.reference(r);
            }
        })
    }
    /// A list of reals.
    pub fn reals(&mut self, vs: &[f64]) -> &mut Self {
        self.list(|p| {
            for &v in vs {
                p.real(v);
            }
        })
    }
    /// A list of integers.
    pub fn ints(&mut self, vs: impl IntoIterator<Item = i64>) -> &mut Self {
        self.list(|p| {
            for v in vs {
                p.int(v);
            }
        })
    }
    /// One partial entity `NAME( … )` of a complex entity instance (no separating comma; write the partials in
    /// alphabetical order as Part 21 requires).
    pub fn partial(&mut self, name: &str, f: impl FnOnce(&mut Params<'_>)) -> &mut Self {
        self.out.push_str(name);
        self.out.push('(');
        self.nested(f);
        self.out.push(')');
        self
    }
}

/// Streams a Part 21 exchange structure to `W`.
pub struct P21Writer<W: Write> {
    w: W,
    next: u64,
    line: String,
    count: u64,
}

impl<W: Write> P21Writer<W> {
    /// Writes `ISO-10303-21;` and the header, and opens the DATA section.
    pub fn new(mut w: W, header: &Header) -> Result<Self, P21Error> {
        let mut s = String::new();
        s.push_str("ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(");
        let strings = |s: &mut String, v: &[String]| {
            s.push('(');
            for (i, x) in v.iter().enumerate() {
                if i > 0 {
                    s.push(',');
                }
                format_string(s, x);
            }
            s.push(')');
        };
        strings(&mut s, &header.description);
        s.push(',');
        format_string(&mut s, &header.implementation_level);
        s.push_str(");\nFILE_NAME(");
        format_string(&mut s, &header.name);
        s.push(',');
        format_string(&mut s, &header.time_stamp);
        s.push(',');
        strings(&mut s, &header.author);
        s.push(',');
        strings(&mut s, &header.organization);
        s.push(',');
        format_string(&mut s, &header.preprocessor_version);
        s.push(',');
        format_string(&mut s, &header.originating_system);
        s.push(',');
        format_string(&mut s, &header.authorization);
        s.push_str(");\nFILE_SCHEMA(");
        strings(&mut s, &header.schema);
        s.push_str(");\nENDSEC;\nDATA;\n");
        w.write_all(s.as_bytes())?;
        Ok(Self {
            w,
            next: 1,
            line: String::with_capacity(256),
            count: 0,
        })
    }

    /// The reference the next entity will get.
    pub fn peek_ref(&self) -> Ref {
        Ref(self.next)
    }

    /// Number of entity instances written so far.
    pub fn count(&self) -> u64 {
        self.count
    }

    fn emit(
        &mut self,
        name: &str,
        f: impl FnOnce(&mut Params<'_>),
        complex: bool,
    ) -> Result<Ref, P21Error> {
        let id = self.next;
        self.line.clear();
        let _ = write!(self.line, "#{id}=");
        if complex {
            self.line.push('(');
        } else {
            self.line.push_str(name);
            self.line.push('(');
        }
        let mut bad = false;
        let mut io_error = None;
        {
            let mut p = Params {
                out: &mut self.line,
                first: true,
                bad_real: &mut bad,
                sink: &mut self.w,
                io_error: &mut io_error,
            };
            f(&mut p);
        }
        self.line.push_str(");\n");
        if let Some(e) = io_error {
            return Err(P21Error::Io(e));
        }
        if bad {
            return Err(P21Error::NonFinite {
                entity: id,
                name: name.to_string(),
            });
        }
        self.w.write_all(self.line.as_bytes())?;
        self.next += 1;
        self.count += 1;
        Ok(Ref(id))
    }

    /// Writes `#n=NAME(params);` and returns `#n`. On an error the output is incomplete (a long entity may have
    /// been written in part) and must be discarded, as the atomic exporters do.
    pub fn entity(&mut self, name: &str, f: impl FnOnce(&mut Params<'_>)) -> Result<Ref, P21Error> {
        self.emit(name, f, false)
    }

    /// Writes a complex entity instance `#n=(A(…)B(…)…);` whose partials `f` writes with [`Params::partial`].
    /// `name` is used only in error messages.
    pub fn complex(
        &mut self,
        name: &str,
        f: impl FnOnce(&mut Params<'_>),
    ) -> Result<Ref, P21Error> {
        self.emit(name, f, true)
    }

    /// Closes the DATA section and the file, and returns the underlying writer (flushed).
    pub fn finish(mut self) -> Result<W, P21Error> {
        self.w.write_all(b"ENDSEC;\nEND-ISO-10303-21;\n")?;
        self.w.flush()?;
        Ok(self.w)
    }
}

/// Runs `write` into `path` atomically (temporary file, then rename), keeping the writer's own
/// error apart from I/O: `as_io` turns the writer's I/O error variant back into an
/// `std::io::Error` and leaves other errors as they are. The outer `Err` is an I/O failure.
pub fn export_atomic<R, E>(
    path: &std::path::Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> Result<R, E>,
    as_io: impl FnOnce(E) -> Result<std::io::Error, E>,
) -> Result<Result<R, E>, std::io::Error> {
    let mut result = None;
    let io = montedoro_geom::io::atomic::write_atomic(path, |w| match write(w) {
        Ok(r) => {
            result = Some(Ok(r));
            Ok(())
        }
        Err(e) => match as_io(e) {
            Ok(io) => Err(io),
            Err(e) => {
                result = Some(Err(e));
                Err(std::io::Error::other("export failed"))
            }
        },
    });
    match (io, result) {
        (_, Some(Err(e))) => Ok(Err(e)),
        (Err(source), _) => Err(source),
        (Ok(()), Some(Ok(r))) => Ok(Ok(r)),
        (Ok(()), None) => Err(std::io::Error::other("the writer produced no report")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn real(v: f64) -> String {
        let mut s = String::new();
        format_real(&mut s, v);
        s
    }

    /// Parses a Part 21 REAL the way a reader would (Rust's parser accepts `1.E-05` and `2.`).
    fn parse(s: &str) -> f64 {
        s.parse::<f64>().unwrap_or(f64::NAN)
    }

    #[test]
    fn reals_have_a_dot_and_part21_exponent() {
        assert_eq!(real(1.5), "1.5");
        assert_eq!(real(100.0), "100.");
        assert_eq!(real(-2.0), "-2.");
        assert_eq!(real(0.0), "0.");
        assert_eq!(real(-0.0), "0.");
        assert_eq!(real(1e-5), "1.E-05");
        assert_eq!(real(-1.5e-7), "-1.5E-07");
        assert_eq!(real(1.2345e20), "1.2345E+20");
        assert_eq!(real(0.1), "0.1");
        assert_eq!(real(1e300), "1.E+300");
    }

    proptest! {
        #[test]
        fn reals_round_trip_exactly(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            prop_assume!(v.is_finite());
            let s = real(v);
            prop_assert!(s.contains('.'));
            prop_assert!(!s.contains('e'));
            let back = parse(&s);
            prop_assert_eq!(back, if v == 0.0 { 0.0 } else { v });
        }

        #[test]
        fn strings_are_printable_ascii_and_decode_back(s in "\\PC{0,20}") {
            let mut out = String::new();
            format_string(&mut out, &s);
            prop_assert!(out.bytes().all(|b| (0x20..=0x7e).contains(&b)));
            prop_assert_eq!(decode(&out), s);
        }
    }

    /// Minimal Part 21 string decoder for the tests.
    fn decode(lit: &str) -> String {
        let b = &lit[1..lit.len() - 1];
        let mut out = String::new();
        let mut i = 0;
        let bytes = b.as_bytes();
        while i < bytes.len() {
            if b[i..].starts_with("''") {
                out.push('\'');
                i += 2;
            } else if b[i..].starts_with("\\\\") {
                out.push('\\');
                i += 2;
            } else if b[i..].starts_with("\\X2\\") || b[i..].starts_with("\\X4\\") {
                let w = if b[i..].starts_with("\\X2\\") { 4 } else { 8 };
                i += 4;
                while !b[i..].starts_with("\\X0\\") {
                    let c = u32::from_str_radix(&b[i..i + w], 16).unwrap_or(0);
                    out.push(char::from_u32(c).unwrap_or('?'));
                    i += w;
                }
                i += 4;
            } else {
                out.push(bytes[i] as char);
                i += 1;
            }
        }
        out
    }

    #[test]
    fn strings_escape_quotes_backslashes_and_unicode() {
        let mut s = String::new();
        format_string(&mut s, "l'arco \\ Santa Maria è ü 😀");
        assert_eq!(
            s,
            "'l''arco \\\\ Santa Maria \\X2\\00E8\\X0\\ \\X2\\00FC\\X0\\ \\X4\\0001F600\\X0\\'"
        );
        let mut s = String::new();
        format_string(&mut s, "àé");
        assert_eq!(s, "'\\X2\\00E000E9\\X0\\'");
    }

    #[test]
    fn entities_are_numbered_in_order_and_lists_nest() {
        let mut w = P21Writer::new(Vec::new(), &Header::new("t", "d", "IFC4"))
            .unwrap_or_else(|e| panic!("{e}"));
        let a = w.entity("IFCCARTESIANPOINT", |p| {
            p.reals(&[0.0, 1.5, -2.0]);
        });
        let a = a.unwrap_or_else(|e| panic!("{e}"));
        let b = w
            .entity("X", |p| {
                p.reference(a)
                    .unset()
                    .derived()
                    .boolean(true)
                    .typed("IFCLABEL", |p| {
                        p.string("x");
                    })
                    .list(|p| {
                        p.ints([1, 2]).ints([3]);
                    });
            })
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((a, b), (Ref(1), Ref(2)));
        let c = w.complex("C", |p| {
            p.partial("A", |_| {}).partial("B", |p| {
                p.int(3);
            });
        });
        assert_eq!(c.ok(), Some(Ref(3)));
        assert!(matches!(
            w.entity("BAD", |p| {
                p.real(f64::NAN);
            }),
            Err(P21Error::NonFinite { entity: 4, .. })
        ));
        // A failed entity does not consume its number.
        assert_eq!(w.peek_ref(), Ref(4));
        let out = String::from_utf8(w.finish().unwrap_or_default()).unwrap_or_default();
        assert!(out.starts_with("ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('d'),'2;1');\nFILE_NAME('t','1970-01-01T00:00:00',"));
        assert!(out.contains(
            "FILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n#1=IFCCARTESIANPOINT((0.,1.5,-2.));\n"
        ));
        assert!(out.contains("#2=X(#1,$,*,.T.,IFCLABEL('x'),((1,2),(3)));\n#3=(A()B(3));\nENDSEC;\nEND-ISO-10303-21;\n"));
    }
}
