//! Cache behaviour, asserted by which nodes executed: edits re-run exactly their dependants,
//! identical upstream outputs stop the cascade, a second process reuses the disk cache, and
//! corrupt entries are recomputed.
#![allow(clippy::unwrap_used, clippy::expect_used)] // a failed setup should stop loudly

use montedoro_engine::testing::{ExecLog, toy_registry};
use montedoro_engine::{DiskStore, Engine, RunOptions, RunReport, Status, Store, load_str};
use std::path::Path;
use std::sync::Arc;

const BASE: &str = r#"(
    format: 1,
    nodes: {
        "a": (type: "Toy", params: {"value": 1.0}),
        "b": (type: "Toy", inputs: {"in": "a.out"}),
        "c": (type: "Toy", inputs: {"in": "b.out"}, params: {"value": 10.0}),
        "d": (type: "Toy", params: {"value": 5.0}),
        "e": (type: "Toy", inputs: {"in": "d.out"}),
        "f": (type: "ToyFloor", inputs: {"in": "a.out"}),
        "g": (type: "Toy", inputs: {"in": "f.out"}, params: {"value": 100.0}),
    },
)"#;

fn engine(dir: Option<&Path>) -> (Engine, ExecLog) {
    let (reg, log) = toy_registry();
    let store = dir.map(|d| Arc::new(DiskStore::open(d).unwrap()) as Arc<dyn Store>);
    (Engine::new(reg, store), log)
}

fn run(engine: &Engine, src: &str) -> RunReport {
    let loaded = load_str(src, "test.ron", Path::new("."), engine.registry(), &[]);
    assert!(!loaded.has_errors(), "{}", loaded.render(false));
    engine
        .run(loaded.graph.as_ref().unwrap(), &RunOptions::default())
        .unwrap()
        .0
}

fn value(r: &RunReport, id: &str) -> f64 {
    r.node(id).unwrap().outputs[0].summary["value"]
        .as_f64()
        .unwrap()
}

#[test]
fn first_run_computes_everything_then_nothing() {
    let (e, log) = engine(None);
    let r = run(&e, BASE);
    assert_eq!(log.take_sorted(), ["a", "b", "c", "d", "e", "f", "g"]);
    assert_eq!(value(&r, "c"), 11.0);
    let r = run(&e, BASE);
    assert!(log.take_sorted().is_empty());
    assert_eq!(r.ids_with(Status::Cached).len(), 7);
    assert_eq!(r.node("c").unwrap().cache, Some("memory"));
}

#[test]
fn edited_parameter_reruns_only_its_dependants() {
    let (e, log) = engine(None);
    run(&e, BASE);
    log.take_sorted();
    let r = run(&e, &BASE.replace("\"value\": 10.0", "\"value\": 20.0"));
    assert_eq!(log.take_sorted(), ["c"]);
    assert_eq!(value(&r, "c"), 21.0);
    // a feeds b → c and f → g; f floors, so 1.0 → 2.0 changes everything below a.
    run(&e, &BASE.replace("\"value\": 1.0", "\"value\": 2.0"));
    assert_eq!(log.take_sorted(), ["a", "b", "c", "f", "g"]);
}

#[test]
fn unrelated_edit_reruns_nothing() {
    let (e, log) = engine(None);
    run(&e, BASE);
    log.take_sorted();
    // Comments, formatting, node order and editor positions are not part of any key.
    let edited = BASE
        .replace("format: 1,", "format: 1, // reformatted\n")
        .replace(
            "(type: \"Toy\", params: {\"value\": 5.0})",
            "(\n type: \"Toy\",\n params: {\"value\": 5.0},\n position: (10.0, 20.0),\n)",
        );
    let r = run(&e, &edited);
    assert!(log.take_sorted().is_empty());
    assert_eq!(r.counts.cached, 7);
}

#[test]
fn identical_upstream_output_stops_the_cascade() {
    let (e, log) = engine(None);
    let src = BASE.replace("\"value\": 1.0", "\"value\": 1.2");
    run(&e, &src);
    log.take_sorted();
    // floor(1.2) == floor(1.4): f recomputes to identical bytes, so g stays cached.
    let r = run(&e, &BASE.replace("\"value\": 1.0", "\"value\": 1.4"));
    assert_eq!(log.take_sorted(), ["a", "b", "c", "f"]);
    assert_eq!(r.node("g").unwrap().status, Status::Cached);
}

#[test]
fn second_process_on_the_same_cache_directory_executes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (e1, log1) = engine(Some(dir.path()));
    run(&e1, BASE);
    assert_eq!(log1.take_sorted().len(), 7);
    // A new engine is what a new process has: an empty memory layer over the same directory.
    let (e2, log2) = engine(Some(dir.path()));
    let r = run(&e2, BASE);
    assert!(log2.take_sorted().is_empty());
    assert!(
        r.nodes.iter().all(|n| n.cache == Some("disk")),
        "{:?}",
        r.one_line()
    );
    assert_eq!(value(&r, "c"), 11.0);
}

#[test]
fn corrupted_cache_entry_is_detected_and_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    let (e1, _) = engine(Some(dir.path()));
    let r1 = run(&e1, BASE);
    let hash = r1.node("c").unwrap().outputs[0].hash.clone();
    let obj = dir.path().join("objects").join(&hash[..2]).join(&hash);
    let mut bytes = std::fs::read(&obj).unwrap();
    bytes[0] ^= 0xff;
    std::fs::write(&obj, bytes).unwrap();
    let (e2, log2) = engine(Some(dir.path()));
    let r2 = run(&e2, BASE);
    assert_eq!(log2.take_sorted(), ["c"]);
    let c = r2.node("c").unwrap();
    assert_eq!(c.status, Status::Computed);
    assert!(
        c.warnings.iter().any(|w| w.contains("corrupt")),
        "{:?}",
        c.warnings
    );
    assert_eq!(value(&r2, "c"), 11.0);
    // And the entry is healthy again afterwards.
    let (e3, log3) = engine(Some(dir.path()));
    run(&e3, BASE);
    assert!(log3.take_sorted().is_empty());
}

#[test]
fn truncated_manifest_is_a_miss_not_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let (e1, _) = engine(Some(dir.path()));
    let r1 = run(&e1, BASE);
    let key = r1.node("a").unwrap().key.clone().unwrap();
    std::fs::write(
        dir.path().join("keys").join(&key[..2]).join(&key),
        b"montedoro-man",
    )
    .unwrap();
    let (e2, log2) = engine(Some(dir.path()));
    run(&e2, BASE);
    assert_eq!(log2.take_sorted(), ["a"]);
}

#[test]
fn failing_node_skips_dependants_and_siblings_still_run() {
    let (e, log) = engine(None);
    let src = BASE.replace(
        "\"b\": (type: \"Toy\", inputs:",
        "\"b\": (type: \"Toy\", params: {\"fail\": true}, inputs:",
    );
    let r = run(&e, &src);
    assert_eq!(log.take_sorted(), ["a", "b", "d", "e", "f", "g"]);
    assert_eq!(r.node("b").unwrap().status, Status::Failed);
    assert_eq!(r.node("c").unwrap().status, Status::Skipped);
    assert!(
        r.node("c")
            .unwrap()
            .error
            .as_deref()
            .unwrap_or("")
            .contains("\"b\"")
    );
    assert_eq!(r.node("e").unwrap().status, Status::Computed);
    assert!(!r.ok());
    // A failure is not cached: fixing nothing and re-running tries again.
    run(&e, &src);
    assert_eq!(log.take_sorted(), ["b"]);
}

#[test]
fn cancelled_run_reports_cancelled_and_caches_nothing_partial() {
    let (e, log) = engine(None);
    let loaded = load_str(BASE, "t.ron", Path::new("."), e.registry(), &[]);
    let opts = RunOptions::default();
    opts.cancel.store(true, std::sync::atomic::Ordering::SeqCst);
    let (r, _) = e.run(loaded.graph.as_ref().unwrap(), &opts).unwrap();
    assert_eq!(r.counts.cancelled, 7);
    assert!(log.take_sorted().is_empty());
    let r = run(&e, BASE);
    assert_eq!(r.counts.computed, 7);
}

#[test]
fn cancellation_stops_a_long_node() {
    let (e, _) = engine(None);
    let src = BASE.replace("\"value\": 5.0", "\"value\": 5.0, \"sleep_ms\": 20000.0");
    let loaded = load_str(&src, "t.ron", Path::new("."), e.registry(), &[]);
    let opts = RunOptions::default();
    let c = opts.cancel.clone();
    let t = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(200));
        c.store(true, std::sync::atomic::Ordering::SeqCst);
    });
    let t0 = std::time::Instant::now();
    let (r, _) = e.run(loaded.graph.as_ref().unwrap(), &opts).unwrap();
    t.join().unwrap();
    assert!(t0.elapsed().as_secs_f64() < 10.0);
    assert_eq!(r.node("d").unwrap().status, Status::Cancelled);
    assert_eq!(r.node("e").unwrap().status, Status::Cancelled);
    assert_eq!(r.node("c").unwrap().status, Status::Computed);
}

#[test]
fn source_files_key_on_content_and_writers_rerun_when_their_file_goes() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("n.txt"), "1 2 3").unwrap();
    let src = r#"(format: 1, nodes: {
        "f": (type: "ReadFile", params: {"path": "n.txt"}),
        "p": (type: "ParseNumbers", inputs: {"file": "f.file"}),
        "s": (type: "ListSum", inputs: {"list": "p.list"}),
        "w": (type: "WriteText", params: {"path": "out/sum.txt"}, inputs: {"value": "s.sum"}),
    })"#;
    let (e, _) = engine(Some(&dir.path().join("cache")));
    let go = |e: &Engine| {
        let loaded = load_str(src, "t.ron", dir.path(), e.registry(), &[]);
        e.run(loaded.graph.as_ref().unwrap(), &RunOptions::default())
            .unwrap()
            .0
    };
    assert_eq!(go(&e).counts.computed, 4);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out/sum.txt")).unwrap(),
        "6\n"
    );
    // Rewriting the same bytes (new mtime) recomputes nothing: the content hash is unchanged.
    std::thread::sleep(std::time::Duration::from_millis(20));
    std::fs::write(dir.path().join("n.txt"), "1 2 3").unwrap();
    assert_eq!(go(&e).counts.cached, 4);
    // The writer's output disappearing makes the writer run again (and only it).
    std::fs::remove_file(dir.path().join("out/sum.txt")).unwrap();
    let r = go(&e);
    assert_eq!(r.ids_with(Status::Computed), ["w"]);
    assert!(dir.path().join("out/sum.txt").exists());
    // Changed content flows through.
    std::fs::write(dir.path().join("n.txt"), "1 2 3 4").unwrap();
    let r = go(&e);
    assert_eq!(r.ids_with(Status::Computed), ["f", "p", "s", "w"]);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out/sum.txt")).unwrap(),
        "10\n"
    );
    // A missing input file is a clear node error, not a panic.
    std::fs::remove_file(dir.path().join("n.txt")).unwrap();
    let r = go(&e);
    assert_eq!(r.node("f").unwrap().status, Status::Failed);
    assert!(
        r.node("f")
            .unwrap()
            .error
            .as_deref()
            .unwrap()
            .contains("n.txt")
    );
}

#[test]
fn two_engines_sharing_a_directory_concurrently_agree() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().to_path_buf();
    let threads: Vec<_> = (0..2)
        .map(|_| {
            let p = p.clone();
            std::thread::spawn(move || {
                let (e, _) = engine(Some(&p));
                run(&e, BASE)
            })
        })
        .collect();
    let reports: Vec<RunReport> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    assert_eq!(value(&reports[0], "c"), value(&reports[1], "c"));
    let (e, log) = engine(Some(&p));
    run(&e, BASE);
    assert!(log.take_sorted().is_empty());
}

#[test]
fn gc_evicts_least_recently_used_first() {
    let dir = tempfile::tempdir().unwrap();
    let store = DiskStore::open(dir.path()).unwrap();
    let (e, _) = engine(Some(dir.path()));
    let old = run(
        &e,
        "(format: 1, nodes: {\"x\": (type: \"Toy\", params: {\"value\": 1.0})})",
    );
    std::thread::sleep(std::time::Duration::from_millis(30));
    let new = run(
        &e,
        "(format: 1, nodes: {\"y\": (type: \"Toy\", params: {\"value\": 2.0})})",
    );
    assert_eq!(store.stats().entries, 2);
    // Room for one 8-byte number: the older entry goes.
    let rep = store.gc(8);
    assert_eq!(rep.entries_removed, 1);
    assert_eq!(rep.objects_removed, 1);
    let key = |r: &RunReport, id: &str| r.node(id).unwrap().key.clone().unwrap();
    let k = key(&old, "x");
    assert!(!dir.path().join("keys").join(&k[..2]).join(&k).exists());
    let k = key(&new, "y");
    assert!(dir.path().join("keys").join(&k[..2]).join(&k).exists());
}

#[test]
fn uncacheable_nodes_run_every_time() {
    use montedoro_engine::{
        DataType, EvalContext, Inputs, NodeError, NodeSpec, NodeType, Outputs, Params,
        value::Number,
    };
    struct Clock(NodeSpec, std::sync::atomic::AtomicUsize);
    impl NodeType for Clock {
        fn spec(&self) -> &NodeSpec {
            &self.0
        }
        fn eval(
            &self,
            _: &mut EvalContext<'_>,
            _: &Inputs,
            _: &Params,
        ) -> Result<Outputs, NodeError> {
            let n = self.1.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            Ok(Outputs::new().with("out", Number((n % 2) as f64 * 0.0)))
        }
    }
    let (mut reg, log) = toy_registry();
    reg.add(Arc::new(Clock(
        NodeSpec::new("Clock", 1)
            .output("out", DataType::NUMBER, "time")
            .uncacheable(),
        Default::default(),
    )))
    .unwrap();
    let e = Engine::new(reg, None);
    let src = "(format: 1, nodes: {\"t\": (type: \"Clock\"), \"u\": (type: \"Toy\", inputs: {\"in\": \"t.out\"})})";
    run(&e, src);
    let r = run(&e, src);
    assert_eq!(r.node("t").unwrap().status, Status::Computed);
    // Its output is identical, so the dependant stays cached (early cutoff).
    assert_eq!(r.node("u").unwrap().status, Status::Cached);
    assert_eq!(log.take_sorted(), ["u"]);
}

#[test]
fn loading_arbitrary_text_never_panics() {
    use proptest::prelude::*;
    let (reg, _) = toy_registry();
    let seeds = [
        BASE,
        "(format: 1, nodes: {})",
        "(format: 1, nodes: {\"a\": (type: \"Toy\", inputs: {\"in\": [\"a.out\"]})})",
    ];
    let mut runner = proptest::test_runner::TestRunner::new(proptest::test_runner::Config {
        cases: 400,
        ..Default::default()
    });
    runner
        .run(
            &(
                0usize..3,
                proptest::collection::vec(
                    (any::<prop::sample::Index>(), any::<u8>(), 0u8..3),
                    0..12,
                ),
            ),
            |(s, edits)| {
                let mut bytes = seeds[s].as_bytes().to_vec();
                for (at, b, op) in edits {
                    let i = at.index(bytes.len().max(1)).min(bytes.len());
                    match op {
                        0 if i < bytes.len() => bytes[i] = b,
                        1 => bytes.insert(i, b),
                        _ => bytes.truncate(i),
                    }
                }
                let text = String::from_utf8_lossy(&bytes);
                let l = load_str(&text, "fuzz.ron", Path::new("."), &reg, &[]);
                let _ = l.render(false);
                Ok(())
            },
        )
        .unwrap();
}
