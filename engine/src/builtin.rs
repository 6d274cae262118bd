//! Generic nodes that make graphs useful without geometry: numbers, lists and files.

use crate::node::{EvalContext, Inputs, NodeError, NodeSpec, NodeType, Outputs};
use crate::params::{ParamSpec, Params};
use crate::value::{DataType, FileContents, Number, NumberList, Text};
use std::sync::Arc;

/// A node type made of a spec and a plain function (enough for small generic nodes).
pub struct FnNode {
    spec: NodeSpec,
    f: fn(&mut EvalContext<'_>, &Inputs, &Params) -> Result<Outputs, NodeError>,
}

impl FnNode {
    /// Wraps a spec and its evaluation function as a shareable node type.
    #[allow(clippy::new_ret_no_self)] // node types are always used behind `Arc<dyn NodeType>`
    pub fn new(
        spec: NodeSpec,
        f: fn(&mut EvalContext<'_>, &Inputs, &Params) -> Result<Outputs, NodeError>,
    ) -> Arc<dyn NodeType> {
        Arc::new(Self { spec, f })
    }
}

impl NodeType for FnNode {
    fn spec(&self) -> &NodeSpec {
        &self.spec
    }
    fn eval(
        &self,
        ctx: &mut EvalContext<'_>,
        inputs: &Inputs,
        params: &Params,
    ) -> Result<Outputs, NodeError> {
        (self.f)(ctx, inputs, params)
    }
}

/// The generic node types, in menu order.
pub fn node_types() -> Vec<Arc<dyn NodeType>> {
    vec![
        FnNode::new(
            NodeSpec::new("Number", 1)
                .category("Math")
                .doc("A constant number.")
                .param(ParamSpec::float("value", 0.0, f64::MIN, f64::MAX, "The number. Default 0."))
                .output("value", DataType::NUMBER, "The number."),
            |_, _, p| Ok(Outputs::new().with("value", Number(p.f64("value")))),
        ),
        FnNode::new(
            NodeSpec::new("Add", 1)
                .category("Math")
                .doc("a + b.")
                .input("a", DataType::NUMBER, "First term.")
                .input("b", DataType::NUMBER, "Second term.")
                .output("value", DataType::NUMBER, "The sum."),
            |_, i, _| Ok(Outputs::new().with("value", Number(i.get::<Number>("a")?.0 + i.get::<Number>("b")?.0))),
        ),
        FnNode::new(
            NodeSpec::new("Multiply", 1)
                .category("Math")
                .doc("a × b.")
                .input("a", DataType::NUMBER, "First factor.")
                .input("b", DataType::NUMBER, "Second factor.")
                .output("value", DataType::NUMBER, "The product."),
            |_, i, _| Ok(Outputs::new().with("value", Number(i.get::<Number>("a")?.0 * i.get::<Number>("b")?.0))),
        ),
        FnNode::new(
            NodeSpec::new("Round", 1)
                .category("Math")
                .doc("Rounds to a number of decimals. Useful to stop recomputation when small upstream changes do not matter.")
                .input("value", DataType::NUMBER, "The number to round.")
                .param(ParamSpec::int("decimals", 0, 0, 15, "Decimals kept. Default 0."))
                .output("value", DataType::NUMBER, "The rounded number."),
            |_, i, p| {
                let f = 10f64.powi(p.i64("decimals") as i32);
                Ok(Outputs::new().with("value", Number((i.get::<Number>("value")?.0 * f).round() / f)))
            },
        ),
        FnNode::new(
            NodeSpec::new("Sum", 1)
                .category("Math")
                .doc("Sum of every connected number, in connection order.")
                .multi_input("values", DataType::NUMBER, "Numbers to add.")
                .output("value", DataType::NUMBER, "The sum."),
            |_, i, _| Ok(Outputs::new().with("value", Number(i.all::<Number>("values")?.iter().map(|n| n.0).sum()))),
        ),
        FnNode::new(
            NodeSpec::new("Series", 1)
                .category("Lists")
                .doc("start, start + step, …, `count` numbers.")
                .param(ParamSpec::float("start", 0.0, f64::MIN, f64::MAX, "First number. Default 0."))
                .param(ParamSpec::float("step", 1.0, f64::MIN, f64::MAX, "Difference between neighbours. Default 1."))
                .param(ParamSpec::int("count", 10, 0, 100_000_000, "How many numbers. Default 10, range 0–10^8."))
                .output("list", DataType::NUMBER_LIST, "The numbers."),
            |_, _, p| {
                let (a, s) = (p.f64("start"), p.f64("step"));
                Ok(Outputs::new().with("list", NumberList((0..p.usize("count")).map(|k| a + s * k as f64).collect())))
            },
        ),
        FnNode::new(
            NodeSpec::new("ListSum", 1)
                .category("Lists")
                .doc("Sum and count of a list.")
                .input("list", DataType::NUMBER_LIST, "The list.")
                .output("sum", DataType::NUMBER, "Sum of the items.")
                .output("count", DataType::NUMBER, "Number of items."),
            |_, i, _| {
                let l = i.get::<NumberList>("list")?;
                Ok(Outputs::new().with("sum", Number(l.0.iter().sum())).with("count", Number(l.0.len() as f64)))
            },
        ),
        FnNode::new(
            NodeSpec::new("ReadFile", 1)
                .category("Input")
                .doc("Reads a file's bytes. Keyed on the file's contents: touching it without changing it recomputes nothing.")
                .param(ParamSpec::input_path("path", "File to read, relative to the graph file. Required."))
                .output("file", DataType::FILE, "The file's contents."),
            |ctx, _, p| {
                let path = ctx.resolve(p.str("path"));
                let bytes = std::fs::read(&path).map_err(|e| NodeError::File { path: path.clone(), message: e.to_string() })?;
                Ok(Outputs::new().with("file", FileContents { path, bytes }))
            },
        ),
        FnNode::new(
            NodeSpec::new("ParseNumbers", 1)
                .category("Input")
                .doc("Numbers from text separated by spaces, commas or new lines; `#` starts a comment.")
                .input("file", DataType::FILE, "Text to parse.")
                .output("list", DataType::NUMBER_LIST, "The numbers, in order."),
            |_, i, _| {
                let f = i.get::<FileContents>("file")?;
                let text = std::str::from_utf8(&f.bytes).map_err(|e| NodeError::Input(format!("{}: not UTF-8 text at byte {}", f.path.display(), e.valid_up_to())))?;
                let mut out = Vec::new();
                for (ln, line) in text.lines().enumerate() {
                    let line = line.split('#').next().unwrap_or("");
                    for w in line.split([' ', '\t', ',', ';']).filter(|w| !w.is_empty()) {
                        let x: f64 = w.parse().map_err(|_| NodeError::Input(format!("{}:{}: `{w}` is not a number", f.path.display(), ln + 1)))?;
                        out.push(x);
                    }
                }
                Ok(Outputs::new().with("list", NumberList(out)))
            },
        ),
        FnNode::new(
            NodeSpec::new("WriteText", 1)
                .category("Output")
                .doc("Writes a number, list or text to a file, one value a line (atomically: temporary file, then rename).")
                .input("value", DataType::ANY, "What to write (Number, NumberList or Text).")
                .param(ParamSpec::output_path("path", "out.txt", "Where to write, relative to the graph file. Default out.txt."))
                .output("text", DataType::TEXT, "What was written."),
            |ctx, i, p| {
                let v = i.raw("value").first().ok_or_else(|| NodeError::Contract("input `value` is not connected".into()))?;
                let text = if let Some(n) = crate::value::downcast::<Number>(v.as_ref()) {
                    format!("{}\n", n.0)
                } else if let Some(l) = crate::value::downcast::<NumberList>(v.as_ref()) {
                    l.0.iter().map(|x| format!("{x}\n")).collect()
                } else if let Some(t) = crate::value::downcast::<Text>(v.as_ref()) {
                    t.0.clone()
                } else {
                    return Err(NodeError::Input(format!("WriteText cannot write a {}", v.data_type())));
                };
                let path = ctx.resolve(p.str("path"));
                crate::fsutil::write_atomic(&path, text.as_bytes()).map_err(|e| NodeError::File { path: path.clone(), message: e.to_string() })?;
                ctx.wrote(path);
                Ok(Outputs::new().with("text", Text(text)))
            },
        ),
    ]
}
