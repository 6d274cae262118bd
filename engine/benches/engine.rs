//! Engine benchmarks: loading and checking a 1,000-node graph, re-running it fully cached (memory,
//! and disk in a fresh engine as a new process would), and hashing a 100 MB output against
//! blake3's own throughput.
#![allow(clippy::unwrap_used, clippy::expect_used)] // a failed setup should stop loudly

use montedoro_engine::{
    DiskStore, Engine, Hash, RunOptions, Store, load_str, testing::toy_registry,
};
use std::path::Path;
use std::sync::Arc;

fn main() {
    divan::main();
}

/// A layered graph: 1,000 nodes, each reading up to two nodes of the previous layer.
fn graph_text(n: usize) -> String {
    let mut s = String::from("(\n    format: 1,\n    nodes: {\n");
    for i in 0..n {
        if i < 20 {
            s.push_str(&format!(
                "        \"n{i}\": (type: \"Toy\", params: {{\"value\": {i}.0}}),\n"
            ));
        } else {
            s.push_str(&format!(
                "        \"n{i}\": (type: \"Toy\", params: {{\"value\": 1.0}}, inputs: {{\"in\": \"n{}.out\", \"in2\": \"n{}.out\"}}),\n",
                i - 20,
                i - 7 - (i % 13)
            ));
        }
    }
    s.push_str("    },\n)\n");
    s
}

#[divan::bench]
fn load_and_check_1000_nodes(b: divan::Bencher) {
    let (reg, _) = toy_registry();
    let text = graph_text(1000);
    b.bench(|| {
        let l = load_str(divan::black_box(&text), "g.ron", Path::new("."), &reg, &[]);
        assert!(l.graph.is_some());
        l
    });
}

#[divan::bench]
fn rerun_1000_nodes_memory_cached(b: divan::Bencher) {
    let (reg, _) = toy_registry();
    let g = load_str(&graph_text(1000), "g.ron", Path::new("."), &reg, &[])
        .graph
        .unwrap();
    let e = Engine::new(reg, None);
    let opts = RunOptions::default();
    e.run(&g, &opts).unwrap();
    b.bench(|| {
        let (r, _) = e.run(&g, &opts).unwrap();
        assert_eq!(r.counts.cached, 1000);
    });
}

#[divan::bench(sample_count = 20)]
fn rerun_1000_nodes_from_disk_new_engine(b: divan::Bencher) {
    let (reg, _) = toy_registry();
    let g = load_str(&graph_text(1000), "g.ron", Path::new("."), &reg, &[])
        .graph
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let store: Arc<dyn Store> = Arc::new(DiskStore::open(dir.path()).unwrap());
    Engine::new(reg.clone(), Some(store.clone()))
        .run(&g, &RunOptions::default())
        .unwrap();
    b.bench(|| {
        let e = Engine::new(reg.clone(), Some(store.clone()));
        let (r, _) = e.run(&g, &RunOptions::default()).unwrap();
        assert_eq!(r.counts.cached, 1000);
    });
}

const MB100: usize = 100 << 20;

#[divan::bench(sample_count = 10)]
fn hash_100mb_output_hash(b: divan::Bencher) {
    let data: Vec<u8> = (0..MB100).map(|i| (i * 31 % 251) as u8).collect();
    b.counter(divan::counter::BytesCount::new(MB100))
        .bench(|| Hash::of(divan::black_box(&data)));
}

#[divan::bench(sample_count = 10)]
fn hash_100mb_blake3_single_thread(b: divan::Bencher) {
    let data: Vec<u8> = (0..MB100).map(|i| (i * 31 % 251) as u8).collect();
    b.counter(divan::counter::BytesCount::new(MB100))
        .bench(|| blake3::hash(divan::black_box(&data)));
}
