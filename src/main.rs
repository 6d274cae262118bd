//! The `montedoro` command line: run, watch, check, list nodes, draw graphs, manage the cache.

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use montedoro_engine::{
    DiskStore, Engine, Observer, Override, RunOptions, RunReport, Status, Store, load_file,
};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

const EXIT_HELP: &str = "Exit codes:
  0  success
  1  the graph ran but at least one node failed (its dependants were skipped)
  2  the graph file has errors (diagnostics printed)
  3  the command could not start (unreadable file, bad option, cache error)";

/// Dataflow node graphs that turn heritage surveys into BIM and FEM models.
#[derive(Parser)]
#[command(name = "montedoro", version, after_help = EXIT_HELP)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a graph once.
    #[command(after_help = EXIT_HELP)]
    Run {
        /// The graph file (RON).
        graph: PathBuf,
        #[command(flatten)]
        opts: RunArgs,
    },
    /// Run a graph, then again whenever the graph file or a file it reads changes.
    #[command(after_help = EXIT_HELP)]
    Watch {
        /// The graph file (RON).
        graph: PathBuf,
        #[command(flatten)]
        opts: RunArgs,
    },
    /// Load and type-check a graph; print every problem.
    #[command(after_help = EXIT_HELP)]
    Check {
        /// The graph file (RON).
        graph: PathBuf,
        /// Parameter overrides, as in `run`.
        #[arg(long = "set", value_name = "NODE.PARAM=VALUE")]
        set: Vec<String>,
    },
    /// List every node type with its ports, parameters, defaults and docs.
    Nodes {
        /// Machine-readable JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print the graph as Graphviz DOT.
    Dot {
        /// The graph file (RON).
        graph: PathBuf,
    },
    /// Inspect or shrink the disk cache.
    Cache {
        #[command(subcommand)]
        cmd: CacheCmd,
    },
    /// Open the node editor.
    Edit {
        /// The graph file (RON).
        graph: PathBuf,
    },
}

#[derive(Subcommand)]
enum CacheCmd {
    /// Entries and bytes in a cache directory.
    Stats {
        /// Cache directory (default: .montedoro-cache next to GRAPH, or in the current directory).
        #[arg(long)]
        cache: Option<PathBuf>,
        /// A graph whose default cache to use.
        graph: Option<PathBuf>,
    },
    /// Evict least-recently-used entries down to a size.
    Gc {
        /// Cache directory.
        #[arg(long)]
        cache: Option<PathBuf>,
        /// A graph whose default cache to use.
        graph: Option<PathBuf>,
        /// Target size in MiB (default: the configured limit).
        #[arg(long, default_value_t = 10 * 1024)]
        max_mib: u64,
    },
}

#[derive(Args, Clone)]
struct RunArgs {
    /// Override a parameter: `--set slice.spacing=0.2` (repeatable).
    #[arg(long = "set", value_name = "NODE.PARAM=VALUE")]
    set: Vec<String>,
    /// Cache directory (default: .montedoro-cache next to the graph file).
    #[arg(long, value_name = "DIR", conflicts_with = "no_cache")]
    cache: Option<PathBuf>,
    /// Do not read or write the disk cache (memory only).
    #[arg(long)]
    no_cache: bool,
    /// Disk cache size limit in MiB; least-recently-used entries are evicted after a run.
    #[arg(long, default_value_t = 10 * 1024, value_name = "MIB")]
    cache_max_mib: u64,
    /// Write a JSON report of every node (status, key, output hash, time, summary, warnings).
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Worker threads (default: one per core).
    #[arg(long, short = 'j', value_name = "N")]
    jobs: Option<usize>,
    /// Print less: only failures and the final line.
    #[arg(long, short = 'q')]
    quiet: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match real_main(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(3)
        }
    }
}

fn real_main(cli: Cli) -> Result<ExitCode> {
    match cli.cmd {
        Cmd::Run { graph, opts } => cmd_run(&graph, &opts),
        Cmd::Watch { graph, opts } => cmd_watch(&graph, &opts),
        Cmd::Check { graph, set } => cmd_check(&graph, &set),
        Cmd::Nodes { json } => cmd_nodes(json),
        Cmd::Dot { graph } => cmd_dot(&graph),
        Cmd::Cache { cmd } => cmd_cache(cmd),
        Cmd::Edit { graph } => {
            eprintln!(
                "The node editor is not part of this build yet. Edit {} by hand and run `montedoro watch {}` to see changes live.",
                graph.display(),
                graph.display()
            );
            Ok(ExitCode::from(3))
        }
    }
}

fn overrides(set: &[String]) -> Result<Vec<Override>> {
    set.iter()
        .map(|s| Override::parse(s).map_err(anyhow::Error::msg))
        .collect()
}

fn default_cache_dir(graph: &Path) -> PathBuf {
    let dir = graph
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    dir.join(".montedoro-cache")
}

fn open_store(graph: &Path, opts: &RunArgs) -> Result<Option<Arc<DiskStore>>> {
    if opts.no_cache {
        return Ok(None);
    }
    let dir = opts
        .cache
        .clone()
        .unwrap_or_else(|| default_cache_dir(graph));
    Ok(Some(Arc::new(DiskStore::open(&dir).with_context(
        || format!("cannot open the cache at {}", dir.display()),
    )?)))
}

fn color() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
}

fn load(graph: &Path, set: &[String]) -> Result<Result<montedoro_engine::Graph, ExitCode>> {
    let registry = montedoro_nodes::registry();
    let loaded = load_file(graph, &registry, &overrides(set)?)
        .with_context(|| format!("cannot read {}", graph.display()))?;
    if !loaded.diagnostics.is_empty() {
        eprint!("{}", loaded.render(color()));
    }
    match loaded.graph {
        Some(g) if !loaded.has_errors() => Ok(Ok(g)),
        _ => {
            let n = loaded.diagnostics.iter().filter(|d| d.is_error()).count();
            eprintln!(
                "{}: {n} error{} — the graph was not run",
                graph.display(),
                if n == 1 { "" } else { "s" }
            );
            Ok(Err(ExitCode::from(2)))
        }
    }
}

/// Terminal progress: one bar over the graph's nodes, naming what is running.
struct TermProgress {
    bar: ProgressBar,
}

impl Observer for TermProgress {
    fn started(&self, id: &str) {
        self.bar.set_message(id.to_string());
    }
    fn finished(&self, r: &montedoro_engine::NodeReport) {
        self.bar.inc(1);
        if r.status == Status::Failed {
            self.bar.println(format!(
                "  failed  {} ({}): {}",
                r.id,
                r.type_id,
                r.error.clone().unwrap_or_default()
            ));
        }
    }
    fn progress(&self, id: &str, fraction: f64, message: &str) {
        self.bar
            .set_message(format!("{id}: {:.0}% {message}", fraction * 100.0));
    }
}

fn print_report(report: &RunReport, quiet: bool) {
    if !quiet {
        for n in &report.nodes {
            let status = format!("{:?}", n.status).to_lowercase();
            let mut facts: Vec<String> = Vec::new();
            for o in &n.outputs {
                facts.extend(scalar_facts(&o.summary));
            }
            if let Some(c2m) = n.metrics.get("c2m").and_then(|m| m.get("signed")) {
                let g = |k: &str| {
                    c2m.get(k)
                        .and_then(serde_json::Value::as_f64)
                        .unwrap_or(f64::NAN)
                };
                facts = vec![format!(
                    "C2M n={} mean={:.4} std={:.4} max={:.4} p95|d|={:.4} m",
                    c2m.get("count")
                        .and_then(serde_json::Value::as_u64)
                        .unwrap_or(0),
                    g("mean"),
                    g("std"),
                    g("max"),
                    g("p95")
                )];
            }
            println!(
                "{status:>9}  {:<22} {:<24} {:>9.1} ms  {}",
                n.id,
                n.type_id,
                n.time_ms,
                facts.join(" ")
            );
            for w in &n.warnings {
                println!("           warning: {w}");
            }
            if let Some(e) = &n.error {
                println!(
                    "           {}: {e}",
                    if n.status == Status::Skipped {
                        "skipped"
                    } else {
                        "error"
                    }
                );
            }
            if let Some(serde_json::Value::String(t)) = n.metrics.get("table") {
                for line in t.lines() {
                    println!("           {line}");
                }
            }
            for f in &n.files_written {
                println!("           wrote {f}");
            }
        }
    }
    if quiet {
        for n in report.nodes.iter().filter(|n| n.status == Status::Failed) {
            println!(
                "failed {} ({}): {}",
                n.id,
                n.type_id,
                n.error.clone().unwrap_or_default()
            );
        }
    }
    println!("{}", report.one_line());
}

/// `key=value` for the top-level numbers and short strings of a summary.
fn scalar_facts(v: &serde_json::Value) -> Vec<String> {
    let Some(map) = v.as_object() else {
        return Vec::new();
    };
    map.iter()
        .filter_map(|(k, v)| match v {
            serde_json::Value::Number(n) if n.as_f64() != Some(0.0) || k == "value" => {
                Some(format!("{k}={n}"))
            }
            serde_json::Value::String(s) if s.len() < 40 && !s.is_empty() => {
                Some(format!("{k}={s}"))
            }
            serde_json::Value::Bool(b) => Some(format!("{k}={b}")),
            _ => None,
        })
        .take(6)
        .collect()
}

fn write_report(path: &Path, report: &RunReport) -> Result<()> {
    let json = serde_json::to_vec_pretty(report)?;
    montedoro_engine::fsutil::write_atomic(path, &json)
        .with_context(|| format!("cannot write the report {}", path.display()))
}

fn exit_for(report: &RunReport) -> ExitCode {
    if report.ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn cmd_run(graph_path: &Path, opts: &RunArgs) -> Result<ExitCode> {
    let graph = match load(graph_path, &opts.set)? {
        Ok(g) => g,
        Err(code) => return Ok(code),
    };
    let store = open_store(graph_path, opts)?;
    let engine = Engine::new(
        montedoro_nodes::registry(),
        store.clone().map(|s| s as Arc<dyn Store>),
    );
    let bar = ProgressBar::new(graph.nodes.len() as u64);
    if std::io::stderr().is_terminal() && !opts.quiet {
        bar.set_style(
            ProgressStyle::with_template("{spinner} [{bar:30}] {pos}/{len} {wide_msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    let ro = RunOptions {
        jobs: opts.jobs,
        cancel: Arc::new(AtomicBool::new(false)),
        observer: Some(Arc::new(TermProgress { bar: bar.clone() })),
        graph_name: graph_path.display().to_string(),
    };
    let (report, _) = engine.run(&graph, &ro)?;
    bar.finish_and_clear();
    print_report(&report, opts.quiet);
    if let Some(p) = &opts.report {
        write_report(p, &report)?;
    }
    if let Some(s) = &store
        && s.stats().object_bytes > opts.cache_max_mib << 20
    {
        s.gc(opts.cache_max_mib << 20);
    }
    Ok(exit_for(&report))
}

fn cmd_watch(graph_path: &Path, opts: &RunArgs) -> Result<ExitCode> {
    use montedoro_engine::watch::{WatchEvent, WatchOptions, watch};
    let store = open_store(graph_path, opts)?;
    let cache_dir = store.as_ref().map(|s| s.root().to_path_buf());
    let engine = Arc::new(Engine::new(
        montedoro_nodes::registry(),
        store.map(|s| s as Arc<dyn Store>),
    ));
    let wopts = WatchOptions {
        overrides: overrides(&opts.set)?,
        jobs: opts.jobs,
        debounce: std::time::Duration::from_millis(150),
        ignore_dirs: cache_dir.into_iter().collect(),
        color: color(),
    };
    println!("watching {} (Ctrl-C to stop)", graph_path.display());
    let stop = Arc::new(AtomicBool::new(false));
    let report_path = opts.report.clone();
    let quiet = opts.quiet;
    watch(engine, graph_path, &wopts, stop, |ev| match ev {
        WatchEvent::RunStarted { n, changed } => {
            let names: Vec<String> = changed.iter().map(|p| p.display().to_string()).collect();
            if names.is_empty() {
                println!("[run {n}] starting");
            } else {
                println!("[run {n}] changed: {}", names.join(", "));
            }
        }
        WatchEvent::RunFinished { n, report } => {
            print_report(report, quiet);
            println!("[run {n}] done in {:.1} ms", report.time_ms);
            if let Some(p) = &report_path
                && let Err(e) = write_report(p, report)
            {
                eprintln!("error: {e:#}");
            }
        }
        WatchEvent::LoadFailed { rendered } => {
            eprint!("{rendered}");
            println!("[graph has errors] keeping the last good results; waiting for the next save");
        }
        WatchEvent::ReadFailed { message } => println!("[cannot read graph] {message}"),
        WatchEvent::WatchError { message } => eprintln!("watch error: {message}"),
    })?;
    Ok(ExitCode::SUCCESS)
}

fn cmd_check(graph_path: &Path, set: &[String]) -> Result<ExitCode> {
    match load(graph_path, set)? {
        Ok(g) => {
            println!("{}: ok ({} nodes)", graph_path.display(), g.nodes.len());
            Ok(ExitCode::SUCCESS)
        }
        Err(code) => Ok(code),
    }
}

fn cmd_nodes(json: bool) -> Result<ExitCode> {
    use montedoro_engine::ParamKind;
    let registry = montedoro_nodes::registry();
    let mut list = Vec::new();
    for t in registry.types() {
        let s = t.spec();
        let params: Vec<serde_json::Value> = s
            .params
            .iter()
            .map(|p| {
                let (kind, range) = match &p.kind {
                    ParamKind::Float { min, max, .. } => ("float", serde_json::json!([min, max])),
                    ParamKind::Int { min, max, .. } => ("int", serde_json::json!([min, max])),
                    ParamKind::Bool { .. } => ("bool", serde_json::Value::Null),
                    ParamKind::Text { .. } => ("text", serde_json::Value::Null),
                    ParamKind::Choice { options, .. } => ("choice", serde_json::json!(options)),
                    ParamKind::Path { role, .. } => (
                        if *role == montedoro_engine::PathRole::Input {
                            "input_path"
                        } else {
                            "output_path"
                        },
                        serde_json::Value::Null,
                    ),
                    ParamKind::Floats { len, .. } => ("floats", serde_json::json!(len)),
                };
                serde_json::json!({
                    "name": p.name, "kind": kind, "range": range,
                    "default": p.default_value().map(|v| v.to_string()), "doc": p.doc,
                })
            })
            .collect();
        list.push(serde_json::json!({
            "id": s.id, "name": s.display_name, "version": s.version, "category": s.category, "doc": s.doc,
            "cacheable": s.caching == montedoro_engine::Caching::Pure,
            "inputs": s.inputs.iter().map(|i| serde_json::json!({"name": i.name, "type": i.ty.0, "optional": i.optional, "multiple": i.multiple, "doc": i.doc})).collect::<Vec<_>>(),
            "outputs": s.outputs.iter().map(|o| serde_json::json!({"name": o.name, "type": o.ty.0, "doc": o.doc})).collect::<Vec<_>>(),
            "params": params,
        }));
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&list)?);
        return Ok(ExitCode::SUCCESS);
    }
    for t in registry.types() {
        let s = t.spec();
        println!("{} (v{}, {}) — {}", s.id, s.version, s.category, s.doc);
        for i in &s.inputs {
            let tag = if i.multiple {
                " (list)"
            } else if i.optional {
                " (optional)"
            } else {
                ""
            };
            println!("  in  {}: {}{} — {}", i.name, i.ty, tag, i.doc);
        }
        for o in &s.outputs {
            println!("  out {}: {} — {}", o.name, o.ty, o.doc);
        }
        for p in &s.params {
            let d = p
                .default_value()
                .map(|v| v.to_string())
                .unwrap_or_else(|| "required".into());
            println!("  param {} = {}  ({}) — {}", p.name, d, p.expected(), p.doc);
        }
        println!();
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_dot(graph_path: &Path) -> Result<ExitCode> {
    let graph = match load(graph_path, &[])? {
        Ok(g) => g,
        Err(code) => return Ok(code),
    };
    let esc = |s: &str| s.replace('\\', "\\\\").replace('"', "\\\"");
    println!("digraph montedoro {{\n  rankdir=LR;\n  node [shape=box, style=rounded];");
    for n in &graph.nodes {
        println!(
            "  \"{}\" [label=\"{}\\n{}\"];",
            esc(&n.id),
            esc(&n.id),
            esc(n.ty.spec().id)
        );
    }
    for n in &graph.nodes {
        for (port, conns) in &n.inputs {
            for (src, out) in conns {
                let s = &graph.nodes[*src];
                println!(
                    "  \"{}\" -> \"{}\" [label=\"{} → {}\"];",
                    esc(&s.id),
                    esc(&n.id),
                    esc(s.ty.spec().outputs[*out].name),
                    esc(port)
                );
            }
        }
    }
    println!("}}");
    Ok(ExitCode::SUCCESS)
}

fn cmd_cache(cmd: CacheCmd) -> Result<ExitCode> {
    let dir = |cache: Option<PathBuf>, graph: Option<PathBuf>| {
        cache.unwrap_or_else(|| {
            graph
                .map(|g| default_cache_dir(&g))
                .unwrap_or_else(|| PathBuf::from(".montedoro-cache"))
        })
    };
    match cmd {
        CacheCmd::Stats { cache, graph } => {
            let d = dir(cache, graph);
            let s = DiskStore::open(&d)
                .with_context(|| format!("cannot open the cache at {}", d.display()))?
                .stats();
            println!(
                "{}: {} entries, {} objects, {:.1} MiB in objects, {:.1} MiB in all",
                d.display(),
                s.entries,
                s.objects,
                s.object_bytes as f64 / 1048576.0,
                s.total_bytes as f64 / 1048576.0
            );
        }
        CacheCmd::Gc {
            cache,
            graph,
            max_mib,
        } => {
            let d = dir(cache, graph);
            let r = DiskStore::open(&d)
                .with_context(|| format!("cannot open the cache at {}", d.display()))?
                .gc(max_mib << 20);
            println!(
                "{}: removed {} entries and {} objects, freed {:.1} MiB, {:.1} MiB left",
                d.display(),
                r.entries_removed,
                r.objects_removed,
                r.bytes_freed as f64 / 1048576.0,
                r.bytes_after as f64 / 1048576.0
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
