//! The registry is one ordered list; this walks it: unique stable ids, every port and parameter
//! documented, defaults inside their ranges, and every node evaluates on default parameters with
//! empty inputs (and with no inputs) without panicking.

use montedoro_engine::value::{FileContents, Number, NumberList, Text};
use montedoro_engine::{DataType, EvalContext, Inputs, ParamValue, Params, ValueRef};
use montedoro_geom::{Mesh, PointCloud};
use montedoro_nodes::values::{CloudValue, MESH, MeshValue, POINT_CLOUD, REPORT, ReportValue};
use std::collections::{BTreeMap, HashSet};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

fn empty_value(t: DataType) -> ValueRef {
    match t {
        POINT_CLOUD => Arc::new(CloudValue(PointCloud::default())),
        MESH => Arc::new(MeshValue(Mesh::default())),
        REPORT => Arc::new(ReportValue(serde_json::json!({}))),
        DataType::NUMBER_LIST => Arc::new(NumberList(vec![])),
        DataType::TEXT => Arc::new(Text(String::new())),
        DataType::FILE => Arc::new(FileContents::default()),
        _ => Arc::new(Number(0.0)),
    }
}

#[test]
fn ids_unique_and_everything_documented() {
    let r = montedoro_nodes::registry();
    let mut ids = HashSet::new();
    assert!(r.types().len() >= 20);
    for t in r.types() {
        let s = t.spec();
        assert!(ids.insert(s.id), "duplicate node id {}", s.id);
        assert!(!s.doc.is_empty(), "{} has no doc", s.id);
        assert!(
            s.id.chars().all(|c| c.is_ascii_alphanumeric()),
            "{}: ids are plain words",
            s.id
        );
        for i in &s.inputs {
            assert!(!i.doc.is_empty(), "{}.{} input undocumented", s.id, i.name);
            assert!(
                r.codec(i.ty).is_some() || i.ty == DataType::ANY,
                "{}.{}: type {} has no codec",
                s.id,
                i.name,
                i.ty
            );
        }
        for o in &s.outputs {
            assert!(!o.doc.is_empty(), "{}.{} output undocumented", s.id, o.name);
            assert!(
                r.codec(o.ty).is_some(),
                "{}.{}: type {} has no codec, so it cannot reach the disk cache",
                s.id,
                o.name,
                o.ty
            );
        }
        let mut names = HashSet::new();
        for p in &s.params {
            assert!(names.insert(p.name), "{}: parameter {} twice", s.id, p.name);
            assert!(
                !p.doc.is_empty(),
                "{}.{} parameter undocumented",
                s.id,
                p.name
            );
            if let Some(d) = p.default_value() {
                assert_eq!(
                    p.check(&d).map(|_| ()),
                    Ok(()),
                    "{}.{}: default {d} outside its range",
                    s.id,
                    p.name
                );
            }
        }
    }
}

#[test]
fn every_node_survives_default_params_and_empty_inputs() {
    let r = montedoro_nodes::registry();
    let dir = tempfile::tempdir().unwrap();
    let cancel = AtomicBool::new(false);
    for t in r.types() {
        let s = t.spec();
        if s.id == "SyntheticStatue" || s.id == "SyntheticChurch" {
            continue; // evaluated at small sizes in the scene tests; defaults are large on purpose
        }
        let mut values = BTreeMap::new();
        for p in &s.params {
            values.insert(
                p.name,
                p.default_value()
                    .unwrap_or(ParamValue::Text("does-not-exist.ply".into())),
            );
        }
        let params = Params::new(values);
        for inputs in [
            Inputs::new(
                s.inputs
                    .iter()
                    .map(|i| (i.name, vec![empty_value(i.ty)]))
                    .collect(),
            ),
            Inputs::new(Vec::new()),
        ] {
            let mut ctx = EvalContext::detached("n", dir.path(), &cancel);
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                t.eval(&mut ctx, &inputs, &params)
            }));
            assert!(r.is_ok(), "{} panicked on defaults with empty inputs", s.id);
        }
    }
}
