//! Every shipped graph loads without errors, saves canonically, and reloads equal; canonical
//! text is plain RON that the `ron` crate reads.
#![allow(clippy::unwrap_used, clippy::expect_used)] // a failed setup should stop loudly

use montedoro_engine::schema::{parse_graph, serde_mirror, to_canonical_string};
use std::path::{Path, PathBuf};

fn shipped_graphs() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_graph_loads_saves_canonically_and_reloads_equal() {
    let registry = montedoro_nodes::registry();
    let graphs = shipped_graphs();
    assert!(!graphs.is_empty());
    for path in graphs {
        let loaded = montedoro_engine::load_file(&path, &registry, &[]).unwrap();
        assert!(!loaded.has_errors(), "{}", loaded.render(false));
        let text = to_canonical_string(&loaded.file);
        let (again, diags) = parse_graph(&text);
        assert!(
            diags.is_empty(),
            "{}: canonical text must parse: {diags:?}",
            path.display()
        );
        assert_eq!(
            to_canonical_string(&again),
            text,
            "{}: saving is canonical",
            path.display()
        );
        // Same graph, semantically: ids, types, params and connections.
        assert_eq!(again.nodes.len(), loaded.file.nodes.len());
        for (a, b) in again.nodes.iter().zip(&loaded.file.nodes) {
            assert_eq!(a.id.value, b.id.value);
            assert_eq!(a.type_id.value, b.type_id.value);
            let mut pa: Vec<_> = a
                .params
                .iter()
                .map(|(k, v)| (k.value.clone(), v.value.to_string()))
                .collect();
            let mut pb: Vec<_> = b
                .params
                .iter()
                .map(|(k, v)| (k.value.clone(), v.value.to_string()))
                .collect();
            pa.sort();
            pb.sort();
            assert_eq!(pa, pb);
            let refs = |n: &montedoro_engine::schema::NodeDecl| {
                let mut r: Vec<(String, Vec<String>)> = n
                    .inputs
                    .iter()
                    .map(|i| {
                        (
                            i.port.value.clone(),
                            i.sources.iter().map(|s| s.value.to_string()).collect(),
                        )
                    })
                    .collect();
                r.sort();
                r
            };
            assert_eq!(refs(a), refs(b));
        }
        let reloaded = montedoro_engine::load_str(
            &text,
            "canonical.ron",
            path.parent().unwrap(),
            &registry,
            &[],
        );
        assert!(!reloaded.has_errors(), "{}", reloaded.render(false));
        let mirror: serde_mirror::File = ron::from_str(&text).unwrap_or_else(|e| {
            panic!("{}: ron crate rejects canonical text: {e}", path.display())
        });
        assert_eq!(mirror.nodes.len(), loaded.file.nodes.len());
    }
}
