//! The graph file schema (its own type, separate from the runtime graph), its reading from
//! spanned RON with every structural problem collected, and canonical saving.
//!
//! ```ron
//! (
//!     format: 1,
//!     nodes: {
//!         "seed": (type: "Number", params: {"value": 2.0}),
//!         "double": (type: "Multiply", inputs: {"a": "seed.value", "b": "seed.value"}),
//!     },
//! )
//! ```
//! Canonical form: nodes in file order; within a node `type`, `params`, `inputs`, `position`,
//! with params and inputs sorted by name; floats in shortest round-trip form with a `.0` or
//! exponent; four-space indentation; trailing commas. The same graph always saves to the same bytes.

use crate::diagnostics::Diagnostic;
use crate::params::ParamValue;
use crate::syntax::{self, Ron, Span, Spanned};

/// The graph file format version this engine writes and reads.
pub const FORMAT_VERSION: i64 = 1;

/// A reference to an output port: `node.port`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortRef {
    /// Source node id.
    pub node: String,
    /// Output port name.
    pub port: String,
}

impl std::fmt::Display for PortRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}", self.node, self.port)
    }
}

/// One input connection list as written: a single reference or a list.
#[derive(Debug, Clone, PartialEq)]
pub struct InputDecl {
    /// Input port name.
    pub port: Spanned<String>,
    /// Referenced outputs.
    pub sources: Vec<Spanned<PortRef>>,
    /// Written as a list (`[...]`), even of one.
    pub as_list: bool,
}

/// One node as written.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeDecl {
    /// Node id (the map key).
    pub id: Spanned<String>,
    /// Node type id.
    pub type_id: Spanned<String>,
    /// Parameters as written.
    pub params: Vec<(Spanned<String>, Spanned<ParamValue>)>,
    /// Input connections as written.
    pub inputs: Vec<InputDecl>,
    /// Editor position, if any.
    pub position: Option<(f64, f64)>,
    /// Span of the whole node value.
    pub span: Span,
}

/// A graph file as written.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GraphFile {
    /// Format version.
    pub format: i64,
    /// Nodes in file order.
    pub nodes: Vec<NodeDecl>,
}

impl GraphFile {
    /// The node declared with `id`.
    pub fn node(&self, id: &str) -> Option<&NodeDecl> {
        self.nodes.iter().find(|n| n.id.value == id)
    }
    /// Mutable access to the node declared with `id`.
    pub fn node_mut(&mut self, id: &str) -> Option<&mut NodeDecl> {
        self.nodes.iter_mut().find(|n| n.id.value == id)
    }
}

/// Parses graph text into a [`GraphFile`], collecting every structural problem. The returned
/// file holds everything that could be read, even when there are errors.
pub fn parse_graph(src: &str) -> (GraphFile, Vec<Diagnostic>) {
    let mut diags = Vec::new();
    let root = match syntax::parse(src) {
        Ok(r) => r,
        Err(e) => {
            let help = if e.expected.starts_with("`,` or") {
                "is a `,` missing at the end of the previous value?".to_string()
            } else {
                "a graph file is `(format: 1, nodes: { \"id\": (type: \"…\", params: {…}, inputs: {…}), … })`".to_string()
            };
            diags.push(
                Diagnostic::error(
                    "syntax",
                    format!("RON syntax error: found {}", e.found),
                    e.span,
                    format!("expected {}", e.expected),
                )
                .with_help(help),
            );
            return (GraphFile::default(), diags);
        }
    };
    let mut file = GraphFile::default();
    let Ron::Struct { fields, .. } = &root.value else {
        diags.push(Diagnostic::error(
            "schema",
            "a graph file is a struct",
            root.span.clone(),
            format!(
                "expected `(format: 1, nodes: {{…}})`, found {}",
                root.value.kind()
            ),
        ));
        return (file, diags);
    };
    let mut saw_format = false;
    for (name, value) in fields {
        match name.value.as_str() {
            "format" => {
                saw_format = true;
                match value.value {
                    Ron::Int(v) if v == FORMAT_VERSION => file.format = v,
                    Ron::Int(v) => {
                        file.format = v;
                        diags.push(
                            Diagnostic::error(
                                "format-version",
                                format!("unsupported graph format {v}"),
                                value.span.clone(),
                                format!("this version of montedoro reads format {FORMAT_VERSION}"),
                            )
                            .with_help("upgrade montedoro, or convert the file"),
                        );
                    }
                    _ => diags.push(Diagnostic::error(
                        "schema",
                        "`format` must be an integer",
                        value.span.clone(),
                        format!("expected `{FORMAT_VERSION}`"),
                    )),
                }
            }
            "nodes" => read_nodes(src, value, &mut file, &mut diags),
            other => diags.push(
                Diagnostic::error(
                    "schema",
                    format!("unknown field `{other}`"),
                    name.span.clone(),
                    "not a graph file field",
                )
                .with_suggestion(crate::suggest::closest(other, ["format", "nodes"]))
                .with_help_if_none("a graph file has the fields `format` and `nodes`"),
            ),
        }
    }
    if !saw_format {
        diags.push(
            Diagnostic::error(
                "format-version",
                "missing `format`",
                root.span.start..root.span.start + 1,
                "the file does not say its format version",
            )
            .with_help(format!(
                "add `format: {FORMAT_VERSION},` as the first field"
            )),
        );
    }
    (file, diags)
}

trait HelpIfNone {
    fn with_help_if_none(self, h: &str) -> Self;
}
impl HelpIfNone for Diagnostic {
    fn with_help_if_none(self, h: &str) -> Self {
        if self.help.is_none() {
            self.with_help(h)
        } else {
            self
        }
    }
}

fn read_nodes(_src: &str, value: &Spanned<Ron>, file: &mut GraphFile, diags: &mut Vec<Diagnostic>) {
    let Ron::Map(entries) = &value.value else {
        diags.push(Diagnostic::error(
            "schema",
            "`nodes` must be a map",
            value.span.clone(),
            format!(
                "expected `{{ \"id\": (…), … }}`, found {}",
                value.value.kind()
            ),
        ));
        return;
    };
    for (key, node) in entries {
        let Ron::Str(id) = &key.value else {
            diags.push(Diagnostic::error(
                "schema",
                "a node id must be a string",
                key.span.clone(),
                format!(
                    "expected a quoted id like \"slice\", found {}",
                    key.value.kind()
                ),
            ));
            continue;
        };
        let id_span = Spanned {
            value: id.clone(),
            span: key.span.clone(),
        };
        if id.is_empty() || id.contains(['.', ' ', '\t', '\n']) {
            diags.push(
                Diagnostic::error(
                    "bad-node-id",
                    format!("invalid node id \"{id}\""),
                    key.span.clone(),
                    "ids are non-empty and contain no `.` or spaces",
                )
                .with_help("use letters, digits, `_` or `-`, e.g. \"wall_north\""),
            );
        }
        if let Some(first) = file.nodes.iter().find(|n| n.id.value == *id) {
            diags.push(
                Diagnostic::error(
                    "duplicate-node-id",
                    format!("node id \"{id}\" is used twice"),
                    key.span.clone(),
                    "second declaration",
                )
                .with_related(first.id.span.clone(), "first declared here")
                .with_help("rename one of the nodes; references use ids, so each must be unique"),
            );
            continue;
        }
        if let Some(decl) = read_node(id_span, node, diags) {
            file.nodes.push(decl);
        }
    }
}

fn read_node(
    id: Spanned<String>,
    node: &Spanned<Ron>,
    diags: &mut Vec<Diagnostic>,
) -> Option<NodeDecl> {
    let Ron::Struct { fields, .. } = &node.value else {
        diags.push(Diagnostic::error(
            "schema",
            format!("node \"{}\" must be a struct", id.value),
            node.span.clone(),
            format!("expected `(type: \"…\", …)`, found {}", node.value.kind()),
        ));
        return None;
    };
    let mut type_id = None;
    let mut params = Vec::new();
    let mut inputs = Vec::new();
    let mut position = None;
    for (name, v) in fields {
        match name.value.as_str() {
            "type" => match &v.value {
                Ron::Str(s) | Ron::Ident(s) => {
                    type_id = Some(Spanned {
                        value: s.clone(),
                        span: v.span.clone(),
                    })
                }
                _ => diags.push(Diagnostic::error(
                    "schema",
                    "`type` must be a string",
                    v.span.clone(),
                    "expected a node type id like \"Slice\"",
                )),
            },
            "params" => read_params(v, &mut params, diags),
            "inputs" => read_inputs(v, &mut inputs, diags),
            "position" => match &v.value {
                Ron::Tuple { items, .. } if items.len() == 2 => {
                    let n = |r: &Spanned<Ron>| match r.value {
                        Ron::Float(x) => Some(x),
                        Ron::Int(i) => Some(i as f64),
                        _ => None,
                    };
                    match (n(&items[0]), n(&items[1])) {
                        (Some(x), Some(y)) if x.is_finite() && y.is_finite() => {
                            position = Some((x, y))
                        }
                        _ => diags.push(Diagnostic::error(
                            "schema",
                            "`position` must be two numbers",
                            v.span.clone(),
                            "expected `(x, y)`",
                        )),
                    }
                }
                _ => diags.push(Diagnostic::error(
                    "schema",
                    "`position` must be two numbers",
                    v.span.clone(),
                    "expected `(x, y)`",
                )),
            },
            other => diags.push(
                Diagnostic::error(
                    "schema",
                    format!("unknown node field `{other}`"),
                    name.span.clone(),
                    "not a node field",
                )
                .with_suggestion(crate::suggest::closest(
                    other,
                    ["type", "params", "inputs", "position"],
                ))
                .with_help_if_none(
                    "a node has the fields `type`, `params`, `inputs` and `position`",
                ),
            ),
        }
    }
    let Some(type_id) = type_id else {
        diags.push(
            Diagnostic::error(
                "schema",
                format!("node \"{}\" has no `type`", id.value),
                node.span.clone(),
                "missing `type: \"…\"`",
            )
            .with_help("run `montedoro nodes` to list the node types"),
        );
        return None;
    };
    Some(NodeDecl {
        id,
        type_id,
        params,
        inputs,
        position,
        span: node.span.clone(),
    })
}

/// The `name: value` entries of a map (`{"k": v}`) or an anonymous struct (`(k: v)`) called
/// `field`, reporting keys that are not names; `None` when `v` is neither.
fn named_entries<'a>(
    v: &'a Spanned<Ron>,
    field: &str,
    key_kind: &str,
    expected: &str,
    diags: &mut Vec<Diagnostic>,
) -> Option<Vec<(Spanned<String>, &'a Spanned<Ron>)>> {
    match &v.value {
        Ron::Map(entries) => Some(
            entries
                .iter()
                .filter_map(|(k, v)| match &k.value {
                    Ron::Str(s) | Ron::Ident(s) => Some((
                        Spanned {
                            value: s.clone(),
                            span: k.span.clone(),
                        },
                        v,
                    )),
                    _ => {
                        diags.push(Diagnostic::error(
                            "schema",
                            format!("{key_kind} must be a string"),
                            k.span.clone(),
                            "expected a quoted name",
                        ));
                        None
                    }
                })
                .collect(),
        ),
        Ron::Struct { name: None, fields } => {
            Some(fields.iter().map(|(k, v)| (k.clone(), v)).collect())
        }
        _ => {
            diags.push(Diagnostic::error(
                "schema",
                format!("`{field}` must be a map"),
                v.span.clone(),
                expected,
            ));
            None
        }
    }
}

fn read_params(
    v: &Spanned<Ron>,
    out: &mut Vec<(Spanned<String>, Spanned<ParamValue>)>,
    diags: &mut Vec<Diagnostic>,
) {
    let Some(entries) = named_entries(
        v,
        "params",
        "a parameter name",
        "expected `{ \"name\": value, … }`",
        diags,
    ) else {
        return;
    };
    for (k, val) in entries {
        if let Some((first, _)) = out.iter().find(|(n, _)| n.value == k.value) {
            diags.push(
                Diagnostic::error(
                    "duplicate-param",
                    format!("parameter `{}` is given twice", k.value),
                    k.span.clone(),
                    "second value",
                )
                .with_related(first.span.clone(), "first given here"),
            );
            continue;
        }
        match to_param(val) {
            Some(p) => out.push((
                k,
                Spanned {
                    value: p,
                    span: val.span.clone(),
                },
            )),
            None => diags.push(Diagnostic::error(
                "param-type",
                format!("parameter `{}` has an unsupported value", k.value),
                val.span.clone(),
                format!(
                    "expected a number, boolean, string or list of numbers, found {}",
                    val.value.kind()
                ),
            )),
        }
    }
}

/// Converts a literal to a parameter value (`None` for structs, maps and the like).
pub fn to_param(v: &Spanned<Ron>) -> Option<ParamValue> {
    Some(match &v.value {
        Ron::Bool(b) => ParamValue::Bool(*b),
        Ron::Int(i) => ParamValue::Int(*i),
        Ron::Float(x) => ParamValue::Float(*x),
        Ron::Str(s) | Ron::Ident(s) => ParamValue::Text(s.clone()),
        Ron::List(items) | Ron::Tuple { name: None, items } => {
            ParamValue::List(items.iter().map(to_param).collect::<Option<_>>()?)
        }
        _ => return None,
    })
}

fn read_inputs(v: &Spanned<Ron>, out: &mut Vec<InputDecl>, diags: &mut Vec<Diagnostic>) {
    let Some(entries) = named_entries(
        v,
        "inputs",
        "an input name",
        "expected `{ \"port\": \"node.port\", … }`",
        diags,
    ) else {
        return;
    };
    for (port, val) in entries {
        if let Some(first) = out.iter().find(|i| i.port.value == port.value) {
            diags.push(
                Diagnostic::error(
                    "duplicate-input",
                    format!("input `{}` is connected twice", port.value),
                    port.span.clone(),
                    "second connection",
                )
                .with_related(first.port.span.clone(), "first connection")
                .with_help(
                    "to connect several outputs to one input, write a list: [\"a.out\", \"b.out\"]",
                ),
            );
            continue;
        }
        let (items, as_list): (Vec<&Spanned<Ron>>, bool) = match &val.value {
            Ron::List(items) => (items.iter().collect(), true),
            _ => (vec![val], false),
        };
        let mut sources = Vec::new();
        for it in items {
            match &it.value {
                Ron::Str(s) => match s.split_once('.') {
                    Some((n, p)) if !n.is_empty() && !p.is_empty() && !p.contains('.') => sources
                        .push(Spanned {
                            value: PortRef {
                                node: n.to_string(),
                                port: p.to_string(),
                            },
                            span: it.span.clone(),
                        }),
                    _ => diags.push(
                        Diagnostic::error(
                            "bad-reference",
                            format!("\"{s}\" is not a port reference"),
                            it.span.clone(),
                            "expected \"node.port\"",
                        )
                        .with_help(
                            "an input refers to another node's output as \"node_id.output_port\"",
                        ),
                    ),
                },
                _ => diags.push(Diagnostic::error(
                    "bad-reference",
                    "an input must refer to an output",
                    it.span.clone(),
                    format!("expected \"node.port\", found {}", it.value.kind()),
                )),
            }
        }
        out.push(InputDecl {
            port,
            sources,
            as_list,
        });
    }
}

// ---- Canonical writing --------------------------------------------------------------------

/// Shortest round-trip spelling of a float that RON reads back as a float.
pub fn format_float(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let x = if x == 0.0 { 0.0 } else { x };
    let s = format!("{x:?}");
    if s.contains(['.', 'e', 'E']) {
        s
    } else {
        format!("{s}.0")
    }
}

/// A RON string literal.
pub fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Canonical text of a graph file.
pub fn to_canonical_string(g: &GraphFile) -> String {
    let mut s = String::new();
    s.push_str("(\n");
    s.push_str(&format!("    format: {},\n", g.format));
    s.push_str("    nodes: {\n");
    for n in &g.nodes {
        s.push_str(&format!("        {}: (\n", quote(&n.id.value)));
        s.push_str(&format!("            type: {},\n", quote(&n.type_id.value)));
        if !n.params.is_empty() {
            let mut ps: Vec<_> = n.params.iter().collect();
            ps.sort_by(|a, b| a.0.value.cmp(&b.0.value));
            s.push_str("            params: {\n");
            for (k, v) in ps {
                s.push_str(&format!(
                    "                {}: {},\n",
                    quote(&k.value),
                    v.value
                ));
            }
            s.push_str("            },\n");
        }
        if !n.inputs.is_empty() {
            let mut is: Vec<_> = n.inputs.iter().collect();
            is.sort_by(|a, b| a.port.value.cmp(&b.port.value));
            s.push_str("            inputs: {\n");
            for i in is {
                let refs: Vec<String> = i
                    .sources
                    .iter()
                    .map(|r| quote(&r.value.to_string()))
                    .collect();
                let v = if i.as_list || refs.len() != 1 {
                    format!("[{}]", refs.join(", "))
                } else {
                    refs[0].clone()
                };
                s.push_str(&format!(
                    "                {}: {},\n",
                    quote(&i.port.value),
                    v
                ));
            }
            s.push_str("            },\n");
        }
        if let Some((x, y)) = n.position {
            s.push_str(&format!(
                "            position: ({}, {}),\n",
                format_float(x),
                format_float(y)
            ));
        }
        s.push_str("        ),\n");
    }
    s.push_str("    },\n)\n");
    s
}

/// Serde mirror of the schema, used to prove that canonical output is plain RON that the `ron`
/// crate reads (see the round-trip tests).
pub mod serde_mirror {
    use std::collections::BTreeMap;

    /// A graph file as the `ron` crate sees it.
    #[derive(Debug, serde::Deserialize)]
    pub struct File {
        /// Format version.
        pub format: i64,
        /// Nodes by id.
        pub nodes: BTreeMap<String, Node>,
    }
    /// A node as the `ron` crate sees it.
    #[derive(Debug, serde::Deserialize)]
    pub struct Node {
        /// Type id.
        #[serde(rename = "type")]
        pub type_id: String,
        /// Parameters.
        #[serde(default)]
        pub params: BTreeMap<String, ron::Value>,
        /// Inputs.
        #[serde(default)]
        pub inputs: BTreeMap<String, ron::Value>,
        /// Editor position (absent: `(0, 0)`).
        #[serde(default)]
        pub position: (f64, f64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_text_is_stable_and_ron_readable() {
        let src = "(format: 1, nodes: {\"b\": (type: \"Add\", inputs: {\"b\": \"a.value\", \"a\": [\"a.value\"]}), \"a\": (type: \"Number\", params: {\"value\": 2}, position: (1, 2.5))})";
        let (g, d) = parse_graph(src);
        assert!(d.is_empty(), "{d:?}");
        let text = to_canonical_string(&g);
        let (g2, d2) = parse_graph(&text);
        assert!(d2.is_empty());
        assert_eq!(to_canonical_string(&g2), text);
        let mirror: serde_mirror::File = ron::from_str(&text).unwrap();
        assert_eq!(mirror.nodes["b"].type_id, "Add");
        assert!(
            text.find("\"b\": (").unwrap() < text.find("\"a\": (").unwrap(),
            "file order kept"
        );
    }

    #[test]
    fn floats_round_trip() {
        for x in [0.1, 1.0, -2.5e-12, 1e300, 123456789.125, -0.0] {
            let s = format_float(x);
            assert_eq!(s.parse::<f64>().unwrap(), if x == 0.0 { 0.0 } else { x });
            assert!(s.contains(['.', 'e']));
        }
    }
}
