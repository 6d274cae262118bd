//! Golden diagnostics: one invalid graph per error class under `graphs/invalid/`, each rendered
//! diagnostic snapshotted (`cargo insta review` after an intended change).

use std::path::Path;

#[test]
fn every_invalid_graph_gets_its_snapshotted_diagnostic() {
    let registry = montedoro_nodes::registry();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("graphs/invalid");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    assert!(files.len() >= 14, "one file per error class");
    for f in files {
        let name = f.file_stem().unwrap().to_string_lossy().into_owned();
        let src = std::fs::read_to_string(&f).unwrap();
        let loaded = montedoro_engine::load_str(
            &src,
            &format!("graphs/invalid/{name}.ron"),
            &dir,
            &registry,
            &[],
        );
        assert!(loaded.has_errors(), "{name} must not load");
        assert!(loaded.graph.is_none());
        let codes: Vec<&str> = loaded.diagnostics.iter().map(|d| d.code).collect();
        let rendered = format!("codes: {codes:?}\n\n{}", loaded.render(false));
        insta::assert_snapshot!(name, rendered);
    }
}

#[test]
fn diagnostics_name_line_and_column() {
    let registry = montedoro_nodes::registry();
    let src = "(format: 1, nodes: {\n  \"a\": (type: \"Nubmer\"),\n})";
    let loaded = montedoro_engine::load_str(src, "g.ron", Path::new("."), &registry, &[]);
    let d = &loaded.diagnostics[0];
    assert_eq!(d.code, "unknown-node-type");
    assert_eq!(d.line_col(src), (2, 15));
    assert_eq!(d.help.as_deref(), Some("did you mean `Number`?"));
}
