//! Node types: their declaration (ports, parameters, version) and their evaluation interface.

use crate::params::{ParamSpec, Params};
use crate::value::{DataType, Value, ValueRef, downcast};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A declared input port.
#[derive(Debug, Clone, PartialEq)]
pub struct InputSpec {
    /// Port name as written in graph files.
    pub name: &'static str,
    /// Accepted type.
    pub ty: DataType,
    /// What the input is for.
    pub doc: &'static str,
    /// May stay unconnected.
    pub optional: bool,
    /// Accepts a list of connections (`["a.out", "b.out"]`), in the order written.
    pub multiple: bool,
}

/// A declared output port.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSpec {
    /// Port name as written in references (`node.port`).
    pub name: &'static str,
    /// Produced type.
    pub ty: DataType,
    /// What the output is.
    pub doc: &'static str,
}

/// Whether a node's outputs may be cached.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Caching {
    /// Same key, same output: cache in memory and on disk.
    Pure,
    /// Runs every time (clocks, network, anything not a function of its key).
    Never,
}

/// The declaration of a node type.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSpec {
    /// Stable id written in graph files; never changes once published.
    pub id: &'static str,
    /// Human name (may change).
    pub display_name: &'static str,
    /// Implementation version: bump whenever outputs for the same inputs change.
    pub version: u32,
    /// Menu category (`"Input"`, `"Cloud"`, `"Mesh"`, `"Validation"`…).
    pub category: &'static str,
    /// What the node does.
    pub doc: &'static str,
    /// Inputs in declaration order.
    pub inputs: Vec<InputSpec>,
    /// Outputs in declaration order.
    pub outputs: Vec<OutputSpec>,
    /// Parameters in declaration order.
    pub params: Vec<ParamSpec>,
    /// Cache policy.
    pub caching: Caching,
}

impl NodeSpec {
    /// Starts a declaration.
    pub fn new(id: &'static str, version: u32) -> Self {
        Self {
            id,
            display_name: id,
            version,
            category: "General",
            doc: "",
            inputs: Vec::new(),
            outputs: Vec::new(),
            params: Vec::new(),
            caching: Caching::Pure,
        }
    }
    /// Sets the display name.
    pub fn name(mut self, n: &'static str) -> Self {
        self.display_name = n;
        self
    }
    /// Sets the category.
    pub fn category(mut self, c: &'static str) -> Self {
        self.category = c;
        self
    }
    /// Sets the documentation.
    pub fn doc(mut self, d: &'static str) -> Self {
        self.doc = d;
        self
    }
    /// Adds a required single input.
    pub fn input(mut self, name: &'static str, ty: DataType, doc: &'static str) -> Self {
        self.inputs.push(InputSpec {
            name,
            ty,
            doc,
            optional: false,
            multiple: false,
        });
        self
    }
    /// Adds an optional single input.
    pub fn optional_input(mut self, name: &'static str, ty: DataType, doc: &'static str) -> Self {
        self.inputs.push(InputSpec {
            name,
            ty,
            doc,
            optional: true,
            multiple: false,
        });
        self
    }
    /// Adds an input taking a list of connections (at least one).
    pub fn multi_input(mut self, name: &'static str, ty: DataType, doc: &'static str) -> Self {
        self.inputs.push(InputSpec {
            name,
            ty,
            doc,
            optional: false,
            multiple: true,
        });
        self
    }
    /// Adds an output.
    pub fn output(mut self, name: &'static str, ty: DataType, doc: &'static str) -> Self {
        self.outputs.push(OutputSpec { name, ty, doc });
        self
    }
    /// Adds a parameter.
    pub fn param(mut self, p: ParamSpec) -> Self {
        self.params.push(p);
        self
    }
    /// Marks the node uncacheable.
    pub fn uncacheable(mut self) -> Self {
        self.caching = Caching::Never;
        self
    }
    /// Input port by name.
    pub fn input_spec(&self, name: &str) -> Option<&InputSpec> {
        self.inputs.iter().find(|i| i.name == name)
    }
    /// Output port index by name.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|o| o.name == name)
    }
    /// Parameter by name.
    pub fn param_spec(&self, name: &str) -> Option<&ParamSpec> {
        self.params.iter().find(|p| p.name == name)
    }
}

/// What a node evaluation can fail with. Nodes map their algorithm errors into these.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NodeError {
    /// Bad input data (a malformed file, an empty cloud where points are needed…).
    #[error("{0}")]
    Input(String),
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The algorithm could not produce a result.
    #[error("{0}")]
    Failed(String),
    /// The run was cancelled while this node was working.
    #[error("cancelled")]
    Cancelled,
    /// The engine found a bug in the node (missing or mistyped output).
    #[error("node implementation error: {0}")]
    Contract(String),
}

/// Progress and warning sink for one node evaluation.
pub trait ProgressSink: Send + Sync {
    /// `fraction` in `[0, 1]` of the node's work is done.
    fn progress(&self, node: &str, fraction: f64, message: &str);
}

/// Everything a node may use while evaluating besides its inputs and parameters.
pub struct EvalContext<'a> {
    pub(crate) node_id: &'a str,
    pub(crate) graph_dir: &'a Path,
    pub(crate) cancel: &'a AtomicBool,
    pub(crate) sink: Option<&'a dyn ProgressSink>,
    pub(crate) warnings: Vec<String>,
    pub(crate) written: Vec<PathBuf>,
    pub(crate) metrics: serde_json::Map<String, serde_json::Value>,
}

impl<'a> EvalContext<'a> {
    /// A context for running a node outside an engine run (tests, benchmarks).
    pub fn detached(node_id: &'a str, graph_dir: &'a Path, cancel: &'a AtomicBool) -> Self {
        Self {
            node_id,
            graph_dir,
            cancel,
            sink: None,
            warnings: Vec::new(),
            written: Vec::new(),
            metrics: Default::default(),
        }
    }
    /// The id of the node being evaluated.
    pub fn node_id(&self) -> &str {
        self.node_id
    }
    /// Resolves a path parameter against the graph file's directory.
    pub fn resolve(&self, path: &str) -> PathBuf {
        let p = Path::new(path);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.graph_dir.join(p)
        }
    }
    /// True when the run has been cancelled; long loops should check it and return
    /// [`NodeError::Cancelled`].
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
    /// `Err(Cancelled)` when cancelled, for `?` in loops.
    pub fn check_cancelled(&self) -> Result<(), NodeError> {
        if self.is_cancelled() {
            Err(NodeError::Cancelled)
        } else {
            Ok(())
        }
    }
    /// Reports progress of long work.
    pub fn progress(&self, fraction: f64, message: &str) {
        if let Some(s) = self.sink {
            s.progress(self.node_id, fraction.clamp(0.0, 1.0), message);
        }
    }
    /// Records a warning shown in the report and on the terminal.
    pub fn warn(&mut self, message: impl Into<String>) {
        self.warnings.push(message.into());
    }
    /// Records that the node wrote `path` (so the cache can check the file is still there and
    /// watch mode ignores it).
    pub fn wrote(&mut self, path: PathBuf) {
        self.written.push(path);
    }
    /// Adds a metric to the node's report entry (e.g. C2M statistics).
    pub fn metric(&mut self, key: &str, value: serde_json::Value) {
        self.metrics.insert(key.to_string(), value);
    }
    /// The warnings recorded so far.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }
}

/// The values connected to a node's inputs.
pub struct Inputs {
    pub(crate) ports: Vec<(&'static str, Vec<ValueRef>)>,
}

impl Inputs {
    /// Builds inputs by hand (tests, benchmarks).
    pub fn new(ports: Vec<(&'static str, Vec<ValueRef>)>) -> Self {
        Self { ports }
    }
    fn values(&self, port: &str) -> &[ValueRef] {
        self.ports
            .iter()
            .find(|(n, _)| *n == port)
            .map(|(_, v)| v.as_slice())
            .unwrap_or(&[])
    }
    /// The single value on `port`, downcast to `T`.
    pub fn get<T: Value>(&self, port: &str) -> Result<&T, NodeError> {
        self.opt(port)?
            .ok_or_else(|| NodeError::Contract(format!("input `{port}` is not connected")))
    }
    /// The value on an optional port, if connected.
    pub fn opt<T: Value>(&self, port: &str) -> Result<Option<&T>, NodeError> {
        match self.values(port).first() {
            None => Ok(None),
            Some(v) => downcast::<T>(v.as_ref()).map(Some).ok_or_else(|| {
                NodeError::Contract(format!("input `{port}` carries a {}", v.data_type()))
            }),
        }
    }
    /// Every value on a multi-input `port`, in connection order.
    pub fn all<T: Value>(&self, port: &str) -> Result<Vec<&T>, NodeError> {
        self.values(port)
            .iter()
            .map(|v| {
                downcast::<T>(v.as_ref()).ok_or_else(|| {
                    NodeError::Contract(format!("input `{port}` carries a {}", v.data_type()))
                })
            })
            .collect()
    }
    /// The untyped values on `port`.
    pub fn raw(&self, port: &str) -> &[ValueRef] {
        self.values(port)
    }
}

/// The values a node produced, one per declared output.
#[derive(Default)]
pub struct Outputs {
    pub(crate) values: Vec<(&'static str, ValueRef)>,
}

impl Outputs {
    /// No outputs yet.
    pub fn new() -> Self {
        Self::default()
    }
    /// Adds the value of output `port`.
    pub fn with(mut self, port: &'static str, v: impl Value) -> Self {
        self.values.push((port, Arc::new(v)));
        self
    }
    /// Adds an already shared value.
    pub fn with_ref(mut self, port: &'static str, v: ValueRef) -> Self {
        self.values.push((port, v));
        self
    }
    /// The value of `port`, if set.
    pub fn get(&self, port: &str) -> Option<&ValueRef> {
        self.values.iter().find(|(n, _)| *n == port).map(|(_, v)| v)
    }
}

/// A node type: its declaration and its evaluation.
pub trait NodeType: Send + Sync + 'static {
    /// The declaration (built once; cheap to call).
    fn spec(&self) -> &NodeSpec;
    /// Computes the outputs from inputs and parameters. Must be deterministic for
    /// [`Caching::Pure`] nodes: same inputs and parameters, same output bytes, whatever the
    /// thread count.
    fn eval(
        &self,
        ctx: &mut EvalContext<'_>,
        inputs: &Inputs,
        params: &Params,
    ) -> Result<Outputs, NodeError>;
}
