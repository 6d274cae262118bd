//! Watch mode: re-run a graph when the graph file or any file it reads changes.
//!
//! Files are watched through their parent directories, so editors that save by writing a
//! temporary file and renaming it over the original are seen. Events are debounced; a change
//! during a run cancels it and starts a new one. A broken save keeps the last good results (the
//! engine's memory cache) and reports the diagnostics; the next good save recovers.

use crate::eval::{Engine, RunOptions};
use crate::graph::{Override, load_file};
use crate::report::RunReport;
use notify_debouncer_full::notify::RecursiveMode;
use notify_debouncer_full::{DebounceEventResult, new_debouncer};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

/// What watch mode tells its caller.
pub enum WatchEvent<'a> {
    /// A run is starting (`n` counts runs from 1); `changed` lists the files that triggered it.
    RunStarted {
        /// Run number.
        n: usize,
        /// Changed files (empty for the first run).
        changed: &'a [PathBuf],
    },
    /// A run finished (possibly cancelled by a newer change).
    RunFinished {
        /// Run number.
        n: usize,
        /// Its report.
        report: &'a RunReport,
    },
    /// The graph file has errors; the previous results are kept.
    LoadFailed {
        /// Rendered diagnostics.
        rendered: String,
    },
    /// The graph file could not be read at all.
    ReadFailed {
        /// The error.
        message: String,
    },
    /// A watcher error (e.g. a directory disappeared).
    WatchError {
        /// The error.
        message: String,
    },
}

/// Watch-mode settings.
#[derive(Clone)]
pub struct WatchOptions {
    /// `--set` overrides.
    pub overrides: Vec<Override>,
    /// Worker threads.
    pub jobs: Option<usize>,
    /// Quiet time before a burst of file events triggers a run.
    pub debounce: Duration,
    /// Directories whose changes are ignored (the cache).
    pub ignore_dirs: Vec<PathBuf>,
    /// Colour in rendered diagnostics.
    pub color: bool,
}

/// Why watch mode stopped.
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    /// The file watcher could not start.
    #[error("cannot watch files: {0}")]
    Notify(String),
}

enum Msg {
    Fs(DebounceEventResult),
    Done(usize, RunReport),
}

fn absolute(p: &Path) -> PathBuf {
    let p = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(p)
    };
    // Canonicalise the directory (it exists); the file itself may be mid-rename.
    match (p.parent(), p.file_name()) {
        (Some(d), Some(f)) => d.canonicalize().unwrap_or_else(|_| d.to_path_buf()).join(f),
        _ => p,
    }
}

/// Runs until `stop` is set, calling `on_event` for everything worth telling.
pub fn watch(
    engine: Arc<Engine>,
    graph_path: &Path,
    opts: &WatchOptions,
    stop: Arc<AtomicBool>,
    mut on_event: impl FnMut(WatchEvent<'_>),
) -> Result<(), WatchError> {
    let graph_path = absolute(graph_path);
    let (tx, rx) = mpsc::channel::<Msg>();
    let fs_tx = tx.clone();
    let mut debouncer = new_debouncer(opts.debounce, None, move |r: DebounceEventResult| {
        let _ = fs_tx.send(Msg::Fs(r));
    })
    .map_err(|e| WatchError::Notify(e.to_string()))?;

    let mut watched_files: BTreeSet<PathBuf> = BTreeSet::new();
    let mut watched_dirs: BTreeSet<PathBuf> = BTreeSet::new();
    let mut ignored: BTreeSet<PathBuf> = BTreeSet::new();
    let ignore_dirs: Vec<PathBuf> = opts
        .ignore_dirs
        .iter()
        .map(|d| d.canonicalize().unwrap_or_else(|_| d.clone()))
        .collect();
    let mut run_no = 0usize;
    let mut running: Option<(usize, Arc<AtomicBool>)> = None;
    let mut pending: Option<Vec<PathBuf>> = Some(Vec::new());

    loop {
        if stop.load(Ordering::SeqCst) {
            if let Some((_, c)) = &running {
                c.store(true, Ordering::SeqCst);
            }
            return Ok(());
        }
        // Start a run when one is pending and none is in flight.
        if running.is_none()
            && let Some(changed) = pending.take()
        {
            let mut files = BTreeSet::from([graph_path.clone()]);
            match load_file(&graph_path, engine.registry(), &opts.overrides) {
                Err(e) => on_event(WatchEvent::ReadFailed {
                    message: format!("{}: {e}", graph_path.display()),
                }),
                Ok(loaded) => {
                    if loaded.has_errors() || loaded.graph.is_none() {
                        on_event(WatchEvent::LoadFailed {
                            rendered: loaded.render(opts.color),
                        });
                        // Keep watching what the last good graph read, plus the graph file.
                        files.extend(watched_files.iter().cloned());
                    } else if let Some(graph) = loaded.graph {
                        files.extend(graph.input_files().iter().map(|p| absolute(p)));
                        ignored = graph.output_files().iter().map(|p| absolute(p)).collect();
                        run_no += 1;
                        on_event(WatchEvent::RunStarted {
                            n: run_no,
                            changed: &changed,
                        });
                        let cancel = Arc::new(AtomicBool::new(false));
                        running = Some((run_no, cancel.clone()));
                        let (engine, tx, n, jobs) = (engine.clone(), tx.clone(), run_no, opts.jobs);
                        let name = graph_path.display().to_string();
                        std::thread::spawn(move || {
                            let ro = RunOptions {
                                jobs,
                                cancel,
                                observer: None,
                                graph_name: name,
                            };
                            if let Ok((report, _)) = engine.run(&graph, &ro) {
                                let _ = tx.send(Msg::Done(n, report));
                            }
                        });
                    }
                }
            }
            // (Re)watch the parent directories of every file of interest.
            let dirs: BTreeSet<PathBuf> = files
                .iter()
                .filter_map(|f| f.parent().map(Path::to_path_buf))
                .collect();
            for d in dirs.difference(&watched_dirs) {
                if let Err(e) = debouncer.watch(d, RecursiveMode::NonRecursive) {
                    on_event(WatchEvent::WatchError {
                        message: format!("{}: {e}", d.display()),
                    });
                }
            }
            for d in watched_dirs.difference(&dirs) {
                let _ = debouncer.unwatch(d);
            }
            watched_dirs = dirs;
            watched_files = files;
        }
        match rx.recv_timeout(Duration::from_millis(100)) {
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => return Ok(()),
            Ok(Msg::Done(n, report)) => {
                if running.as_ref().map(|(r, _)| *r) == Some(n) {
                    running = None;
                }
                on_event(WatchEvent::RunFinished { n, report: &report });
            }
            Ok(Msg::Fs(Err(errs))) => {
                for e in errs {
                    on_event(WatchEvent::WatchError {
                        message: e.to_string(),
                    });
                }
            }
            Ok(Msg::Fs(Ok(events))) => {
                let mut changed: Vec<PathBuf> = Vec::new();
                for ev in events {
                    for p in &ev.event.paths {
                        let p = absolute(p);
                        if ignored.contains(&p) || ignore_dirs.iter().any(|d| p.starts_with(d)) {
                            continue;
                        }
                        if watched_files.contains(&p) && !changed.contains(&p) {
                            changed.push(p);
                        }
                    }
                }
                if !changed.is_empty() {
                    if let Some((_, c)) = &running {
                        c.store(true, Ordering::SeqCst);
                    }
                    pending.get_or_insert_with(Vec::new).extend(changed);
                }
            }
        }
    }
}
