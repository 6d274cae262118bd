//! Watch mode, for real: start `montedoro watch`, rewrite the graph in place and by rename, and
//! see exactly the expected nodes recompute; a broken save followed by a good one recovers.
#![allow(clippy::unwrap_used, clippy::expect_used)] // a test fails loudly on bad data by design

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

const GRAPH: &str = r#"(
    format: 1,
    nodes: {
        "f": (type: "ReadFile", params: {"path": "n.txt"}),
        "p": (type: "ParseNumbers", inputs: {"file": "f.file"}),
        "s": (type: "ListSum", inputs: {"list": "p.list"}),
        "k": (type: "Number", params: {"value": 2.0}),
        "m": (type: "Multiply", inputs: {"a": "s.sum", "b": "k.value"}),
        "w": (type: "WriteText", params: {"path": "out.txt"}, inputs: {"value": "m.value"}),
    },
)"#;

struct Watch {
    child: Child,
    lines: Receiver<String>,
}

impl Watch {
    fn start(dir: &Path) -> Watch {
        let mut child = Command::new(env!("CARGO_BIN_EXE_montedoro"))
            .args(["watch", "g.ron", "--cache", "cache"])
            .current_dir(dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let (tx, rx) = channel();
        let out = child.stdout.take().unwrap();
        let err = child.stderr.take().unwrap();
        let tx2 = tx.clone();
        std::thread::spawn(move || {
            BufReader::new(out)
                .lines()
                .map_while(Result::ok)
                .for_each(|l| drop(tx.send(l)))
        });
        std::thread::spawn(move || {
            BufReader::new(err)
                .lines()
                .map_while(Result::ok)
                .for_each(|l| drop(tx2.send(format!("stderr: {l}"))))
        });
        Watch { child, lines: rx }
    }
    /// Lines up to and including the next one that starts with `prefix`.
    fn until(&self, prefix: &str) -> Vec<String> {
        self.until_line(|l| l.starts_with(prefix), prefix)
    }
    /// Lines up to and including the next one that contains `part`.
    fn until_containing(&self, part: &str) -> Vec<String> {
        self.until_line(|l| l.contains(part), part)
    }
    fn until_line(&self, hit: impl Fn(&str) -> bool, what: &str) -> Vec<String> {
        let deadline = Instant::now() + Duration::from_secs(30);
        let mut seen = Vec::new();
        while Instant::now() < deadline {
            if let Ok(l) = self.lines.recv_timeout(Duration::from_millis(100)) {
                let found = hit(&l);
                seen.push(l);
                if found {
                    return seen;
                }
            }
        }
        panic!("no line with {what:?}; saw:\n{}", seen.join("\n"));
    }
    /// The `computed: …` line of the next finished run.
    fn next_run(&self) -> String {
        let lines = self.until("computed: ");
        lines.last().cloned().unwrap_or_default()
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn write_by_rename(path: &Path, text: &str) {
    let tmp = path.with_extension("ron.swp");
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

#[test]
fn watch_recomputes_exactly_what_changed() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("g.ron");
    std::fs::write(dir.path().join("n.txt"), "1 2 3").unwrap();
    std::fs::write(&g, GRAPH).unwrap();
    let w = Watch::start(dir.path());
    assert_eq!(
        w.next_run(),
        "computed: f, p, s, k, m, w; cached: -; failed: -; skipped: -"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.txt")).unwrap(),
        "12\n"
    );

    // In-place edit of a parameter: only it and its dependants.
    std::fs::write(&g, GRAPH.replace("\"value\": 2.0", "\"value\": 3.0")).unwrap();
    assert_eq!(
        w.next_run(),
        "computed: k, m, w; cached: f, p, s; failed: -; skipped: -"
    );

    // Editor-style save (temp file + rename) back to the first value: k and m come back from
    // the cache (content-addressed), and only the writer runs, because its file holds 18.
    write_by_rename(&g, GRAPH);
    assert_eq!(
        w.next_run(),
        "computed: w; cached: f, p, s, k, m; failed: -; skipped: -"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.txt")).unwrap(),
        "12\n"
    );

    // A source file the graph reads changes.
    std::fs::write(dir.path().join("n.txt"), "1 2 3 4").unwrap();
    assert_eq!(
        w.next_run(),
        "computed: f, p, s, m, w; cached: k; failed: -; skipped: -"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.txt")).unwrap(),
        "20\n"
    );

    // A broken save keeps the last results and says why; the next good save recovers.
    std::fs::write(&g, GRAPH.replace("\"value\": 2.0", "\"value\": 2.0,,")).unwrap();
    // The diagnostic goes to stderr and the status line to stdout: read by two threads, they
    // can arrive in either order.
    let mut lines = w.until("[graph has errors]");
    if !lines.iter().any(|l| l.contains("syntax")) {
        lines.extend(w.until_containing("syntax"));
    }
    assert!(lines.iter().any(|l| l.contains("syntax")), "{lines:?}");
    std::fs::write(&g, GRAPH.replace("\"value\": 2.0", "\"value\": 5.0")).unwrap();
    assert_eq!(
        w.next_run(),
        "computed: k, m, w; cached: f, p, s; failed: -; skipped: -"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.txt")).unwrap(),
        "50\n"
    );
}
