//! Property tests on random DAGs: cycles are rejected, evaluation order respects every edge,
//! and results are identical with one thread and with many.

use montedoro_engine::testing::toy_registry;
use montedoro_engine::{Engine, RunOptions, load_str};
use proptest::prelude::*;
use std::path::Path;

/// Node count, edges (a, b) with a < b, file order, values.
type Dag = (usize, Vec<(usize, usize)>, Vec<usize>, Vec<i32>);

/// A random DAG: node i may read any node j < i (by a permutation, so file order is random).
fn dag() -> impl Strategy<Value = Dag> {
    (2usize..24).prop_flat_map(|n| {
        let edges = proptest::collection::vec((0..n, 0..n), 0..n * 2)
            .prop_map(|v| v.into_iter().filter(|(a, b)| a < b).collect::<Vec<_>>());
        let perm = Just((0..n).collect::<Vec<_>>()).prop_shuffle();
        let values = proptest::collection::vec(-50i32..50, n);
        (Just(n), edges, perm, values)
    })
}

fn graph_text(n: usize, edges: &[(usize, usize)], perm: &[usize], values: &[i32]) -> String {
    let mut s = String::from("(format: 1, nodes: {\n");
    for &i in perm.iter().take(n) {
        let ins: Vec<String> = edges
            .iter()
            .filter(|(_, b)| *b == i)
            .map(|(a, _)| format!("\"n{a}.out\""))
            .collect();
        s.push_str(&format!(
            "\"n{i}\": (type: \"ToyMulti\", params: {{\"value\": {}.5}}",
            values[i]
        ));
        if !ins.is_empty() {
            s.push_str(&format!(", inputs: {{\"in\": [{}]}}", ins.join(", ")));
        }
        s.push_str("),\n");
    }
    s.push_str("})");
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn order_respects_edges_and_threads_do_not_change_results((n, edges, perm, values) in dag()) {
        let (reg, _) = toy_registry();
        let mut edges = edges;
        edges.sort();
        edges.dedup();
        let src = graph_text(n, &edges, &perm, &values);
        let loaded = load_str(&src, "p.ron", Path::new("."), &reg, &[]);
        prop_assert!(!loaded.has_errors(), "{}", loaded.render(false));
        let g = loaded.graph.unwrap();
        let pos: Vec<usize> = {
            let mut p = vec![0; n];
            for (k, &i) in g.order.iter().enumerate() { p[i] = k; }
            p
        };
        for (a, b) in &edges {
            let ia = g.index_of(&format!("n{a}")).unwrap();
            let ib = g.index_of(&format!("n{b}")).unwrap();
            prop_assert!(pos[ia] < pos[ib], "n{a} must run before n{b}");
        }
        let hashes = |jobs| {
            let e = Engine::new(reg.clone(), None);
            let (r, _) = e.run(&g, &RunOptions { jobs: Some(jobs), ..Default::default() }).unwrap();
            r.nodes.iter().map(|n| (n.id.clone(), n.output_hash.clone(), n.key.clone())).collect::<Vec<_>>()
        };
        let one = hashes(1);
        prop_assert_eq!(&one, &hashes(4));
        prop_assert_eq!(one.len(), n);
    }

    #[test]
    fn any_back_edge_is_rejected_as_a_cycle((n, edges, perm, values) in dag(), pick in any::<prop::sample::Index>()) {
        let (reg, _) = toy_registry();
        let mut edges = edges;
        if edges.is_empty() { edges.push((0, n - 1)); }
        let (a, b) = edges[pick.index(edges.len())];
        // A path b → … is closed by an edge back to a: a cycle through a and b.
        edges.push((b, a));
        let mut text = String::from("(format: 1, nodes: {\n");
        for &i in perm.iter().take(n) {
            let ins: Vec<String> = edges.iter().filter(|(_, t)| *t == i).map(|(s, _)| format!("\"n{s}.out\"")).collect();
            text.push_str(&format!("\"n{i}\": (type: \"ToyMulti\", params: {{\"value\": {}.0}}", values[i]));
            if !ins.is_empty() { text.push_str(&format!(", inputs: {{\"in\": [{}]}}", ins.join(", "))); }
            text.push_str("),\n");
        }
        text.push_str("})");
        let loaded = load_str(&text, "p.ron", Path::new("."), &reg, &[]);
        prop_assert!(loaded.graph.is_none());
        let cyc: Vec<_> = loaded.diagnostics.iter().filter(|d| d.code == "cycle").collect();
        prop_assert!(!cyc.is_empty());
        prop_assert!(cyc.iter().any(|d| d.message.contains(&format!("n{a}")) && d.message.contains(&format!("n{b}"))), "{:?}", cyc);
    }
}

/// Many sources, each read by one node, all read by a last one. While the sources are being
/// spawned, finished ones already release their readers; a reader must still run exactly once
/// (launched twice, it counted its dependants down twice and the last node never ran).
#[test]
fn every_node_runs_once_when_inputs_finish_during_the_launch() {
    let (reg, _) = toy_registry();
    let width = 300;
    let mut src = String::from("(format: 1, nodes: {\n");
    // Sources first, so the readers come after all of them in the evaluation order.
    for i in 0..width {
        src.push_str(&format!(
            "\"s{i}\": (type: \"ToyMulti\", params: {{\"value\": {i}.5}}),\n"
        ));
    }
    for i in 0..width {
        src.push_str(&format!(
            "\"r{i}\": (type: \"ToyMulti\", params: {{\"value\": 1.5}}, inputs: {{\"in\": [\"s{i}.out\"]}}),\n"
        ));
    }
    let all: Vec<String> = (0..width).map(|i| format!("\"r{i}.out\"")).collect();
    src.push_str(&format!(
        "\"last\": (type: \"ToyMulti\", params: {{\"value\": 0.5}}, inputs: {{\"in\": [{}]}}),\n",
        all.join(", ")
    ));
    src.push_str("})");
    let loaded = load_str(&src, "wide.ron", Path::new("."), &reg, &[]);
    assert!(!loaded.has_errors(), "{}", loaded.render(false));
    let g = loaded.graph.unwrap();
    for _ in 0..20 {
        let e = Engine::new(reg.clone(), None);
        let (r, _) = e
            .run(
                &g,
                &RunOptions {
                    jobs: Some(4),
                    ..Default::default()
                },
            )
            .unwrap();
        let not_run: Vec<&str> = r
            .nodes
            .iter()
            .filter(|n| n.output_hash.is_none())
            .map(|n| n.id.as_str())
            .collect();
        assert!(not_run.is_empty(), "not run: {not_run:?}");
    }
}
