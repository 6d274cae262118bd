//! Montedoro's dataflow engine: graph files (RON) and their diagnostics, typed node
//! declarations, checked runtime graphs, parallel evaluation with a content-hash cache (memory
//! and disk), and watch mode. It knows nothing of geometry, egui or scan formats: node crates
//! register their node types and value codecs in a [`Registry`].

pub mod builtin;
pub mod diagnostics;
pub mod eval;
pub mod fsutil;
pub mod graph;
pub mod node;
pub mod params;
pub mod registry;
pub mod report;
pub mod schema;
pub mod store;
pub mod suggest;
pub mod syntax;
pub mod testing;
pub mod value;
pub mod watch;

pub use diagnostics::{Diagnostic, Severity};
pub use eval::{Engine, Observer, RunOptions, RunOutputs};
pub use graph::{Graph, Loaded, Override, load_file, load_str};
pub use node::{Caching, EvalContext, Inputs, NodeError, NodeSpec, NodeType, Outputs};
pub use params::{ParamKind, ParamSpec, ParamValue, Params, PathRole};
pub use registry::Registry;
pub use report::{NodeReport, RunReport, Status};
pub use store::{DiskStore, Store};
pub use value::{DataType, Hash, Value, ValueCodec, ValueRef};
