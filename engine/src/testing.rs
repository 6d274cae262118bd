//! Toy node types for tests of the engine and of tools built on it: each logs its node id when it
//! executes, so tests can assert exactly which nodes ran.

use crate::builtin::FnNode;
use crate::node::{EvalContext, Inputs, NodeError, NodeSpec, NodeType, Outputs};
use crate::params::{ParamSpec, Params};
use crate::registry::Registry;
use crate::value::{DataType, Number};
use std::sync::{Arc, Mutex};

/// Execution log shared by the toy nodes of one registry.
#[derive(Clone, Default)]
pub struct ExecLog(Arc<Mutex<Vec<String>>>);

impl ExecLog {
    /// Takes the ids logged so far, sorted (parallel runs log in any order).
    pub fn take_sorted(&self) -> Vec<String> {
        let mut v = std::mem::take(&mut *self.0.lock().unwrap_or_else(|e| e.into_inner()));
        v.sort();
        v
    }
    fn push(&self, id: &str) {
        self.0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(id.to_string());
    }
}

struct Toy {
    spec: NodeSpec,
    log: ExecLog,
    f: fn(&Inputs, &Params) -> Result<f64, NodeError>,
}

impl NodeType for Toy {
    fn spec(&self) -> &NodeSpec {
        &self.spec
    }
    fn eval(
        &self,
        ctx: &mut EvalContext<'_>,
        inputs: &Inputs,
        params: &Params,
    ) -> Result<Outputs, NodeError> {
        self.log.push(ctx.node_id());
        let ms = params.f64("sleep_ms");
        if ms > 0.0 {
            let end = std::time::Instant::now() + std::time::Duration::from_secs_f64(ms / 1e3);
            while std::time::Instant::now() < end {
                ctx.check_cancelled()?;
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
        Ok(Outputs::new().with("out", Number((self.f)(inputs, params)?)))
    }
}

fn toy(
    id: &'static str,
    log: &ExecLog,
    multi: bool,
    f: fn(&Inputs, &Params) -> Result<f64, NodeError>,
) -> Arc<dyn NodeType> {
    let mut spec = NodeSpec::new(id, 1)
        .category("Test")
        .doc("Test node that logs its executions.")
        .param(ParamSpec::float(
            "value",
            0.0,
            -1e12,
            1e12,
            "A number the node adds. Default 0.",
        ))
        .param(ParamSpec::float(
            "sleep_ms",
            0.0,
            0.0,
            60_000.0,
            "Milliseconds to spend (checking cancellation). Default 0.",
        ))
        .param(ParamSpec::bool(
            "fail",
            false,
            "Fail instead of producing a value. Default false.",
        ))
        .output("out", DataType::NUMBER, "The result.");
    spec = if multi {
        let mut s = spec.multi_input("in", DataType::NUMBER, "Numbers to add (may be empty).");
        if let Some(i) = s.inputs.last_mut() {
            i.optional = true;
        }
        s
    } else {
        spec.optional_input("in", DataType::NUMBER, "A number to add.")
            .optional_input("in2", DataType::NUMBER, "Another number to add.")
    };
    Arc::new(Toy {
        spec,
        log: log.clone(),
        f,
    })
}

fn sum_inputs(i: &Inputs, p: &Params) -> Result<f64, NodeError> {
    if p.bool("fail") {
        return Err(NodeError::Failed("asked to fail".into()));
    }
    let mut s = p.f64("value");
    for port in ["in", "in2"] {
        for v in i.all::<Number>(port)? {
            s += v.0;
        }
    }
    Ok(s)
}

/// A registry with the built-ins plus `Toy` (adds its optional inputs `in`, `in2` and its
/// `value`), `ToyMulti` (adds every connection of `in`) and `ToyFloor` (floor of its inputs: a
/// node whose output often stays the same), all logging into the returned [`ExecLog`].
pub fn toy_registry() -> (Registry, ExecLog) {
    let log = ExecLog::default();
    let mut r = Registry::with_builtins();
    for t in [
        toy("Toy", &log, false, sum_inputs),
        toy("ToyMulti", &log, true, sum_inputs),
        toy("ToyFloor", &log, false, |i, p| {
            sum_inputs(i, p).map(f64::floor)
        }),
    ] {
        let _ = r.add(t);
    }
    let _ = FnNode::new; // FnNode is the route for real generic nodes; toys log, so they are separate.
    (r, log)
}
