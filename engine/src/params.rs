//! Node parameters: their declared kinds, defaults and ranges, and the values a graph gives them.

use std::collections::BTreeMap;
use std::fmt;

/// A parameter value as written in a graph file (after checking against its [`ParamSpec`]).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// A float (`0.25`); integers written where a float is expected are accepted.
    Float(f64),
    /// An integer (`3`).
    Int(i64),
    /// `true` / `false`.
    Bool(bool),
    /// A string; also paths and choices.
    Text(String),
    /// A list (`[0.0, 0.0, 1.0]`).
    List(Vec<ParamValue>),
}

impl ParamValue {
    /// The value as a float, when it is a number.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParamValue::Float(x) => Some(*x),
            ParamValue::Int(i) => Some(*i as f64),
            _ => None,
        }
    }
    /// Short name of the value's kind, for diagnostics.
    pub fn kind_name(&self) -> &'static str {
        match self {
            ParamValue::Float(_) => "a float",
            ParamValue::Int(_) => "an integer",
            ParamValue::Bool(_) => "a boolean",
            ParamValue::Text(_) => "a string",
            ParamValue::List(_) => "a list",
        }
    }
    /// Appends canonical bytes (tagged, floats canonicalised).
    pub fn encode_into(&self, out: &mut Vec<u8>) {
        match self {
            ParamValue::Float(x) => {
                out.push(1);
                out.extend_from_slice(&crate::value::canonical_f64_bits(*x).to_le_bytes());
            }
            ParamValue::Int(i) => {
                out.push(2);
                out.extend_from_slice(&i.to_le_bytes());
            }
            ParamValue::Bool(b) => out.extend_from_slice(&[3, *b as u8]),
            ParamValue::Text(s) => {
                out.push(4);
                out.extend_from_slice(&(s.len() as u64).to_le_bytes());
                out.extend_from_slice(s.as_bytes());
            }
            ParamValue::List(v) => {
                out.push(5);
                out.extend_from_slice(&(v.len() as u64).to_le_bytes());
                for x in v {
                    x.encode_into(out);
                }
            }
        }
    }
}

impl fmt::Display for ParamValue {
    /// Canonical RON spelling (floats always carry a `.` or exponent).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Float(x) => write!(f, "{}", crate::schema::format_float(*x)),
            ParamValue::Int(i) => write!(f, "{i}"),
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Text(s) => write!(f, "{}", crate::schema::quote(s)),
            ParamValue::List(v) => {
                f.write_str("[")?;
                for (i, x) in v.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{x}")?;
                }
                f.write_str("]")
            }
        }
    }
}

/// What a path parameter points at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathRole {
    /// A file the node reads: its contents are part of the cache key and watch mode watches it.
    Input,
    /// A file the node writes: watch mode ignores it; the cache checks it is still there.
    Output,
}

/// The kind of a parameter, with its default and range.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamKind {
    /// A float in `[min, max]`.
    Float {
        /// Default value.
        default: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// An integer in `[min, max]`.
    Int {
        /// Default value.
        default: i64,
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// A boolean.
    Bool {
        /// Default value.
        default: bool,
    },
    /// Free text.
    Text {
        /// Default value.
        default: String,
    },
    /// One of a fixed set of words.
    Choice {
        /// The allowed words.
        options: Vec<&'static str>,
        /// Default word.
        default: &'static str,
    },
    /// A file path, relative to the graph file. `default: None` makes the parameter required.
    Path {
        /// Whether the node reads or writes it.
        role: PathRole,
        /// Default path, if any.
        default: Option<String>,
    },
    /// A list of floats of a fixed length (`len: Some(3)` for a vector) or any length.
    Floats {
        /// Default value.
        default: Vec<f64>,
        /// Required length, if fixed.
        len: Option<usize>,
    },
}

/// A declared parameter of a node type.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    /// Name as written in graph files.
    pub name: &'static str,
    /// What the parameter does, its unit and its effect.
    pub doc: &'static str,
    /// Kind, default and range.
    pub kind: ParamKind,
}

impl ParamSpec {
    /// A float parameter with a default and an inclusive range.
    pub fn float(name: &'static str, default: f64, min: f64, max: f64, doc: &'static str) -> Self {
        Self {
            name,
            doc,
            kind: ParamKind::Float { default, min, max },
        }
    }
    /// An integer parameter with a default and an inclusive range.
    pub fn int(name: &'static str, default: i64, min: i64, max: i64, doc: &'static str) -> Self {
        Self {
            name,
            doc,
            kind: ParamKind::Int { default, min, max },
        }
    }
    /// A boolean parameter.
    pub fn bool(name: &'static str, default: bool, doc: &'static str) -> Self {
        Self {
            name,
            doc,
            kind: ParamKind::Bool { default },
        }
    }
    /// A text parameter.
    pub fn text(name: &'static str, default: &str, doc: &'static str) -> Self {
        Self {
            name,
            doc,
            kind: ParamKind::Text {
                default: default.to_string(),
            },
        }
    }
    /// A choice among words.
    pub fn choice(
        name: &'static str,
        options: &[&'static str],
        default: &'static str,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            doc,
            kind: ParamKind::Choice {
                options: options.to_vec(),
                default,
            },
        }
    }
    /// A required path the node reads.
    pub fn input_path(name: &'static str, doc: &'static str) -> Self {
        Self {
            name,
            doc,
            kind: ParamKind::Path {
                role: PathRole::Input,
                default: None,
            },
        }
    }
    /// A path the node writes, with a default.
    pub fn output_path(name: &'static str, default: &str, doc: &'static str) -> Self {
        Self {
            name,
            doc,
            kind: ParamKind::Path {
                role: PathRole::Output,
                default: Some(default.to_string()),
            },
        }
    }
    /// A fixed-length float vector (e.g. a 3D direction).
    pub fn floats(
        name: &'static str,
        default: &[f64],
        len: Option<usize>,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            doc,
            kind: ParamKind::Floats {
                default: default.to_vec(),
                len,
            },
        }
    }

    /// The default value, or `None` for a required parameter.
    pub fn default_value(&self) -> Option<ParamValue> {
        Some(match &self.kind {
            ParamKind::Float { default, .. } => ParamValue::Float(*default),
            ParamKind::Int { default, .. } => ParamValue::Int(*default),
            ParamKind::Bool { default } => ParamValue::Bool(*default),
            ParamKind::Text { default } => ParamValue::Text(default.clone()),
            ParamKind::Choice { default, .. } => ParamValue::Text(default.to_string()),
            ParamKind::Path { default, .. } => ParamValue::Text(default.clone()?),
            ParamKind::Floats { default, .. } => {
                ParamValue::List(default.iter().map(|x| ParamValue::Float(*x)).collect())
            }
        })
    }

    /// Short description of what is expected, for diagnostics.
    pub fn expected(&self) -> String {
        match &self.kind {
            ParamKind::Float { min, max, .. } => {
                let unbounded = |x: f64| x.is_infinite() || x.abs() == f64::MAX;
                match (unbounded(*min), unbounded(*max)) {
                    (true, true) => "a number".into(),
                    (false, true) => format!("a number ≥ {}", fmt_num(*min)),
                    (true, false) => format!("a number ≤ {}", fmt_num(*max)),
                    (false, false) => format!("a number in [{}, {}]", fmt_num(*min), fmt_num(*max)),
                }
            }
            ParamKind::Int { min, max, .. } => format!("an integer in [{min}, {max}]"),
            ParamKind::Bool { .. } => "`true` or `false`".into(),
            ParamKind::Text { .. } => "a string".into(),
            ParamKind::Choice { options, .. } => {
                format!(
                    "one of {}",
                    options
                        .iter()
                        .map(|o| format!("\"{o}\""))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
            ParamKind::Path { .. } => "a file path (a string, relative to the graph file)".into(),
            ParamKind::Floats { len: Some(n), .. } => format!("a list of {n} numbers"),
            ParamKind::Floats { len: None, .. } => "a list of numbers".into(),
        }
    }

    /// Checks and normalises a value (integers become floats where floats are expected).
    pub fn check(&self, v: &ParamValue) -> Result<ParamValue, ParamProblem> {
        let finite = |x: f64| {
            if x.is_finite() {
                Ok(x)
            } else {
                Err(ParamProblem::NotFinite)
            }
        };
        match (&self.kind, v) {
            (ParamKind::Float { min, max, .. }, v) if v.as_f64().is_some() => {
                let x = finite(v.as_f64().unwrap_or(f64::NAN))?;
                if x < *min || x > *max {
                    return Err(ParamProblem::OutOfRange);
                }
                Ok(ParamValue::Float(x))
            }
            (ParamKind::Int { min, max, .. }, ParamValue::Int(i)) => {
                if i < min || i > max {
                    return Err(ParamProblem::OutOfRange);
                }
                Ok(ParamValue::Int(*i))
            }
            (ParamKind::Bool { .. }, ParamValue::Bool(b)) => Ok(ParamValue::Bool(*b)),
            (ParamKind::Text { .. }, ParamValue::Text(s)) => Ok(ParamValue::Text(s.clone())),
            (ParamKind::Path { .. }, ParamValue::Text(s)) => {
                if s.trim().is_empty() {
                    Err(ParamProblem::EmptyPath)
                } else {
                    Ok(ParamValue::Text(s.clone()))
                }
            }
            (ParamKind::Choice { options, .. }, ParamValue::Text(s)) => {
                if options.contains(&s.as_str()) {
                    Ok(ParamValue::Text(s.clone()))
                } else {
                    Err(ParamProblem::NotAnOption {
                        suggestion: crate::suggest::closest(s, options.iter().copied()),
                    })
                }
            }
            (ParamKind::Floats { len, .. }, ParamValue::List(items)) => {
                let mut out = Vec::with_capacity(items.len());
                for it in items {
                    let x = it.as_f64().ok_or(ParamProblem::WrongType)?;
                    out.push(ParamValue::Float(finite(x)?));
                }
                match len {
                    Some(n) if *n != out.len() => Err(ParamProblem::WrongLength {
                        expected: *n,
                        found: out.len(),
                    }),
                    _ => Ok(ParamValue::List(out)),
                }
            }
            _ => Err(ParamProblem::WrongType),
        }
    }
}

fn fmt_num(x: f64) -> String {
    if x == f64::INFINITY {
        "inf".into()
    } else if x == f64::NEG_INFINITY {
        "-inf".into()
    } else {
        crate::schema::format_float(x)
    }
}

/// Why a parameter value was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamProblem {
    /// Wrong kind of value.
    WrongType,
    /// Outside the declared range.
    OutOfRange,
    /// NaN or infinite.
    NotFinite,
    /// A list of the wrong length.
    WrongLength {
        /// Required length.
        expected: usize,
        /// Given length.
        found: usize,
    },
    /// A choice that is not among the options.
    NotAnOption {
        /// The closest option, if any is close.
        suggestion: Option<String>,
    },
    /// An empty path.
    EmptyPath,
}

/// The checked parameters of one node: every declared parameter has a value.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Params {
    values: BTreeMap<&'static str, ParamValue>,
}

impl Params {
    /// Builds from checked values.
    pub fn new(values: BTreeMap<&'static str, ParamValue>) -> Self {
        Self { values }
    }
    /// The raw value of `name`.
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.values.get(name)
    }
    /// Float parameter (integers widen). Missing or mistyped gives `NaN`, which a node must not
    /// see: load-time checking guarantees presence and type.
    pub fn f64(&self, name: &str) -> f64 {
        self.get(name)
            .and_then(ParamValue::as_f64)
            .unwrap_or(f64::NAN)
    }
    /// Integer parameter (0 when absent; load-time checking guarantees presence).
    pub fn i64(&self, name: &str) -> i64 {
        match self.get(name) {
            Some(ParamValue::Int(i)) => *i,
            Some(ParamValue::Float(x)) => *x as i64,
            _ => 0,
        }
    }
    /// Integer parameter as a `usize` (negative clamps to 0).
    pub fn usize(&self, name: &str) -> usize {
        self.i64(name).max(0) as usize
    }
    /// Boolean parameter.
    pub fn bool(&self, name: &str) -> bool {
        matches!(self.get(name), Some(ParamValue::Bool(true)))
    }
    /// Text, choice or path parameter.
    pub fn str(&self, name: &str) -> &str {
        match self.get(name) {
            Some(ParamValue::Text(s)) => s,
            _ => "",
        }
    }
    /// Float-list parameter.
    pub fn floats(&self, name: &str) -> Vec<f64> {
        match self.get(name) {
            Some(ParamValue::List(v)) => v.iter().filter_map(ParamValue::as_f64).collect(),
            _ => Vec::new(),
        }
    }
    /// Float list of length 3 as an array (zeros when malformed; checking guarantees the length).
    pub fn vec3(&self, name: &str) -> [f64; 3] {
        let v = self.floats(name);
        [
            v.first().copied().unwrap_or(0.0),
            v.get(1).copied().unwrap_or(0.0),
            v.get(2).copied().unwrap_or(0.0),
        ]
    }
    /// All values, ordered by name.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &ParamValue)> {
        self.values.iter().map(|(k, v)| (*k, v))
    }
    /// Canonical bytes (ordered by name).
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for (k, v) in &self.values {
            out.extend_from_slice(&(k.len() as u64).to_le_bytes());
            out.extend_from_slice(k.as_bytes());
            v.encode_into(&mut out);
        }
        out
    }
}
