//! Evaluation: parallel scheduling in dependency order, cache lookups (memory, then disk), early
//! cutoff, failure isolation and cooperative cancellation.
//!
//! A node's key is blake3(node type id, implementation version, canonical parameters, content
//! hashes of the files it reads, output hashes of its inputs). Because keys use *output* hashes,
//! an upstream node that recomputes to identical bytes leaves every downstream key unchanged.

use crate::graph::{Graph, resolve};
use crate::node::{Caching, EvalContext, Inputs, NodeError, ProgressSink};
use crate::registry::Registry;
use crate::report::{Counts, NodeReport, OutputReport, RunReport, Status};
use crate::store::{Manifest, ManifestOutput, Store};
use crate::value::{DataType, Hash, ValueRef};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Instant, SystemTime};

/// Receives events while a graph runs (terminal progress, the editor).
pub trait Observer: Send + Sync {
    /// A node starts evaluating (not called for cache hits).
    fn started(&self, _id: &str) {}
    /// A node is done, whatever its status.
    fn finished(&self, _report: &NodeReport) {}
    /// Progress inside a long node.
    fn progress(&self, _id: &str, _fraction: f64, _message: &str) {}
}

struct ObserverSink<'a>(&'a dyn Observer);
impl ProgressSink for ObserverSink<'_> {
    fn progress(&self, node: &str, fraction: f64, message: &str) {
        self.0.progress(node, fraction, message);
    }
}

/// A cached node result.
struct Entry {
    outputs: Vec<(DataType, Hash, ValueRef)>,
    written: Vec<(PathBuf, Hash)>,
    metrics: serde_json::Map<String, serde_json::Value>,
}

/// Options of one run.
#[derive(Clone, Default)]
pub struct RunOptions {
    /// Worker threads (`None`: rayon's default, one per core).
    pub jobs: Option<usize>,
    /// Set to cancel the run; nodes not yet started are reported `cancelled`.
    pub cancel: Arc<AtomicBool>,
    /// Event receiver.
    pub observer: Option<Arc<dyn Observer>>,
    /// Label of the graph for the report.
    pub graph_name: String,
}

/// Runs graphs against a memory cache and an optional disk store. One engine lives as long as
/// a watch or editor session; its memory layer keeps the entries the latest run used.
pub struct Engine {
    registry: Registry,
    memory: Mutex<HashMap<Hash, Arc<Entry>>>,
    store: Option<Arc<dyn Store>>,
    file_memo: Mutex<HashMap<PathBuf, (u64, SystemTime, Hash)>>,
}

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The thread pool could not be built.
    #[error("could not start {0} worker threads")]
    ThreadPool(usize),
}

impl Engine {
    /// An engine with a registry and an optional disk store.
    pub fn new(registry: Registry, store: Option<Arc<dyn Store>>) -> Self {
        Self {
            registry,
            memory: Mutex::new(HashMap::new()),
            store,
            file_memo: Mutex::new(HashMap::new()),
        }
    }
    /// The registry.
    pub fn registry(&self) -> &Registry {
        &self.registry
    }
    /// Drops the memory layer (the disk layer stays).
    pub fn clear_memory(&self) {
        lock(&self.memory).clear();
    }

    /// Runs `graph`. Never panics on node failures: each failure is recorded on its node and
    /// its dependants are skipped; independent nodes still run.
    pub fn run(
        &self,
        graph: &Graph,
        opts: &RunOptions,
    ) -> Result<(RunReport, RunOutputs), RunError> {
        let t0 = Instant::now();
        let pool = match opts.jobs {
            Some(n) => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n.max(1))
                    .build()
                    .map_err(|_| RunError::ThreadPool(n))?,
            ),
            None => None,
        };
        let n = graph.nodes.len();
        let results: Vec<Mutex<Option<NodeResult>>> = (0..n).map(|_| Mutex::new(None)).collect();
        let remaining: Vec<AtomicUsize> = graph
            .nodes
            .iter()
            .map(|node| {
                let mut deps: Vec<usize> = node
                    .inputs
                    .iter()
                    .flat_map(|(_, c)| c.iter().map(|(s, _)| *s))
                    .collect();
                deps.sort_unstable();
                deps.dedup();
                AtomicUsize::new(deps.len())
            })
            .collect();
        let used: Mutex<HashSet<Hash>> = Mutex::new(HashSet::new());
        let ctx = RunCtx {
            engine: self,
            graph,
            opts,
            results: &results,
            remaining: &remaining,
            used: &used,
        };
        // The sources are fixed before anything runs: a node whose inputs finish while the
        // sources are being spawned is launched by its last input, and must not be launched a
        // second time here (that double-counted its dependants and left some never run).
        let sources: Vec<usize> = graph
            .order
            .iter()
            .copied()
            .filter(|&i| remaining[i].load(Ordering::SeqCst) == 0)
            .collect();
        let body = || {
            rayon::scope(|s| {
                for &i in &sources {
                    let ctx = &ctx;
                    s.spawn(move |s| ctx.launch(s, i));
                }
            })
        };
        match &pool {
            Some(p) => p.install(body),
            None => body(),
        }
        // Keep only what this run used, so a long watch session does not accumulate old outputs.
        let used = used.into_inner().unwrap_or_else(|e| e.into_inner());
        lock(&self.memory).retain(|k, _| used.contains(k));

        let mut nodes = Vec::with_capacity(n);
        let mut values = HashMap::new();
        let mut counts = Counts::default();
        for &i in &graph.order {
            let r = results[i].lock().unwrap_or_else(|e| e.into_inner()).take();
            let r = r.unwrap_or_else(|| NodeResult::not_run(graph, i, Status::Cancelled, None));
            match r.report.status {
                Status::Computed => counts.computed += 1,
                Status::Cached => counts.cached += 1,
                Status::Failed => counts.failed += 1,
                Status::Skipped => counts.skipped += 1,
                Status::Cancelled => counts.cancelled += 1,
            }
            if let Some(e) = &r.entry {
                let spec = graph.nodes[i].ty.spec();
                for (k, (_, _, v)) in e.outputs.iter().enumerate() {
                    values.insert(
                        (graph.nodes[i].id.clone(), spec.outputs[k].name.to_string()),
                        v.clone(),
                    );
                }
            }
            nodes.push(r.report);
        }
        let report = RunReport {
            graph: opts.graph_name.clone(),
            nodes,
            time_ms: ms(t0),
            counts,
        };
        Ok((report, RunOutputs { values }))
    }

    /// Content hash of an input file, through the (path, size, mtime) memo.
    fn file_hash(&self, path: &Path) -> Result<Hash, NodeError> {
        let err = |e: std::io::Error| NodeError::File {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let md = std::fs::metadata(path).map_err(err)?;
        let (size, mtime) = (md.len(), md.modified().unwrap_or(SystemTime::UNIX_EPOCH));
        if let Some((s, m, h)) = lock(&self.file_memo).get(path)
            && *s == size
            && *m == mtime
        {
            return Ok(*h);
        }
        if let Some(h) = self
            .store
            .as_ref()
            .and_then(|s| s.file_memo(path, size, mtime))
        {
            lock(&self.file_memo).insert(path.to_path_buf(), (size, mtime, h));
            return Ok(h);
        }
        let h = hash_file(path).map_err(err)?;
        lock(&self.file_memo).insert(path.to_path_buf(), (size, mtime, h));
        if let Some(s) = &self.store {
            s.put_file_memo(path, size, mtime, &h);
        }
        Ok(h)
    }

    /// A cached entry for `key`: memory first, then disk (verified, decoded).
    fn lookup(&self, key: &Hash, warnings: &mut Vec<String>) -> Option<(Arc<Entry>, &'static str)> {
        if let Some(e) = lock(&self.memory).get(key).cloned() {
            if self.written_files_intact(&e.written) {
                return Some((e, "memory"));
            }
            return None;
        }
        let store = self.store.as_ref()?;
        let m = store.manifest(key)?;
        let mut outputs = Vec::with_capacity(m.outputs.len());
        for o in &m.outputs {
            let codec = self.registry.codecs_by_name(&o.data_type)?;
            let bytes = match store.object(&o.hash) {
                Ok(Some(b)) => b,
                Ok(None) => return None,
                Err(e) => {
                    warnings.push(format!("{e}; recomputing"));
                    store.remove_manifest(key);
                    return None;
                }
            };
            match (codec.decode)(&bytes) {
                Ok(v) => outputs.push((codec.data_type, o.hash, v)),
                Err(e) => {
                    warnings.push(format!(
                        "cache object {} could not be decoded ({e}); recomputing",
                        o.hash
                    ));
                    store.remove_manifest(key);
                    return None;
                }
            }
        }
        if !self.written_files_intact(&m.written) {
            return None;
        }
        let metrics = serde_json::from_str(&m.metrics).unwrap_or_default();
        let e = Arc::new(Entry {
            outputs,
            written: m.written,
            metrics,
        });
        lock(&self.memory).insert(*key, e.clone());
        Some((e, "disk"))
    }

    fn written_files_intact(&self, written: &[(PathBuf, Hash)]) -> bool {
        written
            .iter()
            .all(|(p, h)| self.file_hash(p).map(|a| a == *h).unwrap_or(false))
    }

    fn store_entry(
        &self,
        key: &Hash,
        type_id: &str,
        ports: &[&str],
        e: &Arc<Entry>,
        warnings: &mut Vec<String>,
    ) {
        lock(&self.memory).insert(*key, e.clone());
        let Some(store) = &self.store else { return };
        // Values without a registered codec stay in memory only.
        if e.outputs
            .iter()
            .any(|(t, _, _)| self.registry.codec(*t).is_none())
        {
            return;
        }
        for (_, h, v) in &e.outputs {
            if !store.has_object(h)
                && let Err(err) = store.put_object(h, &v.encode())
            {
                warnings.push(format!("could not write the disk cache: {err}"));
                return;
            }
        }
        let m = Manifest {
            type_id: type_id.to_string(),
            outputs: e
                .outputs
                .iter()
                .zip(ports)
                .map(|((t, h, _), p)| ManifestOutput {
                    port: p.to_string(),
                    data_type: t.0.to_string(),
                    hash: *h,
                })
                .collect(),
            written: e.written.clone(),
            metrics: serde_json::Value::Object(e.metrics.clone()).to_string(),
        };
        if let Err(err) = store.put_manifest(key, &m) {
            warnings.push(format!("could not write the disk cache: {err}"));
        }
    }
}

/// The values produced by a run, by (node id, output port).
pub struct RunOutputs {
    values: HashMap<(String, String), ValueRef>,
}

impl RunOutputs {
    /// The value of `node.port`, if the node produced it.
    pub fn get(&self, node: &str, port: &str) -> Option<&ValueRef> {
        self.values.get(&(node.to_string(), port.to_string()))
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn hash_file(path: &Path) -> std::io::Result<Hash> {
    let mut h = blake3::Hasher::new();
    let f = std::fs::File::open(path)?;
    let len = f.metadata()?.len();
    if len > (16 << 20) {
        h.update_mmap_rayon(path)?;
    } else {
        h.update_reader(f)?;
    }
    Ok(Hash(*h.finalize().as_bytes()))
}

struct NodeResult {
    report: NodeReport,
    entry: Option<Arc<Entry>>,
}

impl NodeResult {
    fn not_run(graph: &Graph, i: usize, status: Status, why: Option<String>) -> Self {
        let node = &graph.nodes[i];
        NodeResult {
            report: NodeReport {
                id: node.id.clone(),
                type_id: node.ty.spec().id.to_string(),
                status,
                key: None,
                output_hash: None,
                time_ms: 0.0,
                cache: None,
                outputs: Vec::new(),
                metrics: Default::default(),
                warnings: Vec::new(),
                error: why,
                files_written: Vec::new(),
            },
            entry: None,
        }
    }
}

struct RunCtx<'a> {
    engine: &'a Engine,
    graph: &'a Graph,
    opts: &'a RunOptions,
    results: &'a [Mutex<Option<NodeResult>>],
    remaining: &'a [AtomicUsize],
    used: &'a Mutex<HashSet<Hash>>,
}

impl<'a> RunCtx<'a> {
    fn launch<'s>(&'s self, s: &rayon::Scope<'s>, i: usize) {
        let r = self.evaluate(i);
        if let Some(o) = &self.opts.observer {
            o.finished(&r.report);
        }
        *lock(&self.results[i]) = Some(r);
        for &j in &self.graph.dependants[i] {
            if self.remaining[j].fetch_sub(1, Ordering::SeqCst) == 1 {
                s.spawn(move |s| self.launch(s, j));
            }
        }
    }

    fn evaluate(&self, i: usize) -> NodeResult {
        let t0 = Instant::now();
        let g = self.graph;
        let node = &g.nodes[i];
        let spec = node.ty.spec();
        if self.opts.cancel.load(Ordering::SeqCst) {
            return NodeResult::not_run(g, i, Status::Cancelled, None);
        }
        // Gather inputs; skip if any source did not produce outputs.
        let mut ports = Vec::with_capacity(node.inputs.len());
        let mut input_hashes: Vec<(&str, Vec<Hash>)> = Vec::with_capacity(node.inputs.len());
        for (name, conns) in &node.inputs {
            let mut vals = Vec::with_capacity(conns.len());
            let mut hashes = Vec::with_capacity(conns.len());
            for &(src, out) in conns {
                let guard = lock(&self.results[src]);
                let entry = guard.as_ref().and_then(|r| r.entry.clone());
                match entry {
                    Some(e) => {
                        vals.push(e.outputs[out].2.clone());
                        hashes.push(e.outputs[out].1);
                    }
                    None => {
                        let status = guard.as_ref().map(|r| r.report.status);
                        drop(guard);
                        if status == Some(Status::Cancelled) {
                            return NodeResult::not_run(g, i, Status::Cancelled, None);
                        }
                        let why = format!(
                            "input `{name}` comes from \"{}\", which {}",
                            g.nodes[src].id,
                            match status {
                                Some(Status::Failed) => "failed",
                                _ => "was skipped",
                            }
                        );
                        return NodeResult::not_run(g, i, Status::Skipped, Some(why));
                    }
                }
            }
            ports.push((*name, vals));
            input_hashes.push((name, hashes));
        }
        let mut warnings = Vec::new();
        let fail = |status: Status, e: String, key: Option<Hash>, warnings: Vec<String>| {
            let mut r = NodeResult::not_run(g, i, status, Some(e));
            r.report.key = key.map(|k| k.to_hex());
            r.report.time_ms = ms(t0);
            r.report.warnings = warnings;
            r
        };
        // Key.
        let mut kh = blake3::Hasher::new();
        kh.update(b"montedoro-key-v1\0");
        kh.update(spec.id.as_bytes());
        kh.update(&[0]);
        kh.update(&spec.version.to_le_bytes());
        kh.update(&node.params.encode());
        for p in &node.reads {
            match self.engine.file_hash(&resolve(&g.dir, p)) {
                Ok(h) => {
                    kh.update(&h.0);
                }
                Err(e) => return fail(Status::Failed, e.to_string(), None, warnings),
            }
        }
        for (name, hashes) in &input_hashes {
            kh.update(name.as_bytes());
            kh.update(&(hashes.len() as u64).to_le_bytes());
            for h in hashes {
                kh.update(&h.0);
            }
        }
        let key = Hash(*kh.finalize().as_bytes());

        if spec.caching == Caching::Pure
            && let Some((e, from)) = self.engine.lookup(&key, &mut warnings)
        {
            lock(self.used).insert(key);
            let mut r = self.success(i, key, e, Status::Cached, warnings, t0);
            r.report.cache = Some(from);
            return r;
        }
        if let Some(o) = &self.opts.observer {
            o.started(&node.id);
        }
        let sink = self.opts.observer.as_deref().map(ObserverSink);
        let mut ctx = EvalContext {
            node_id: &node.id,
            graph_dir: &g.dir,
            cancel: &self.opts.cancel,
            sink: sink.as_ref().map(|s| s as &dyn ProgressSink),
            warnings: Vec::new(),
            written: Vec::new(),
            metrics: Default::default(),
        };
        let inputs = Inputs { ports };
        // A panicking node is a bug, but it must not take the run (or a watch session) down.
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            node.ty.eval(&mut ctx, &inputs, &node.params)
        }));
        warnings.append(&mut ctx.warnings);
        let outputs = match result {
            Ok(Ok(o)) => o,
            Ok(Err(NodeError::Cancelled)) => {
                return fail(Status::Cancelled, "cancelled".into(), Some(key), warnings);
            }
            Ok(Err(e)) => return fail(Status::Failed, e.to_string(), Some(key), warnings),
            Err(p) => {
                let msg = p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                return fail(
                    Status::Failed,
                    format!("internal error in {} (please report): {msg}", spec.id),
                    Some(key),
                    warnings,
                );
            }
        };
        // Check the node kept its contract, and hash each output once.
        let mut values = Vec::with_capacity(spec.outputs.len());
        for os in &spec.outputs {
            let Some(v) = outputs.get(os.name) else {
                return fail(
                    Status::Failed,
                    format!(
                        "node implementation error: output `{}` was not produced",
                        os.name
                    ),
                    Some(key),
                    warnings,
                );
            };
            if v.data_type() != os.ty {
                return fail(
                    Status::Failed,
                    format!(
                        "node implementation error: output `{}` is {} instead of {}",
                        os.name,
                        v.data_type(),
                        os.ty
                    ),
                    Some(key),
                    warnings,
                );
            }
            values.push((os.ty, Hash::of(&v.encode()), v.clone()));
        }
        let mut written = Vec::new();
        for p in &ctx.written {
            match self.engine.file_hash(p) {
                Ok(h) => written.push((p.clone(), h)),
                Err(e) => warnings.push(format!(
                    "wrote {} but cannot read it back: {e}",
                    p.display()
                )),
            }
        }
        let metrics = std::mem::take(&mut ctx.metrics);
        let e = Arc::new(Entry {
            outputs: values,
            written,
            metrics,
        });
        if spec.caching == Caching::Pure {
            let output_names: Vec<&str> = spec.outputs.iter().map(|o| o.name).collect();
            self.engine
                .store_entry(&key, spec.id, &output_names, &e, &mut warnings);
            lock(self.used).insert(key);
        }
        self.success(i, key, e, Status::Computed, warnings, t0)
    }

    fn success(
        &self,
        i: usize,
        key: Hash,
        e: Arc<Entry>,
        status: Status,
        warnings: Vec<String>,
        t0: Instant,
    ) -> NodeResult {
        let node = &self.graph.nodes[i];
        let spec = node.ty.spec();
        let mut oh = blake3::Hasher::new();
        let outputs = e
            .outputs
            .iter()
            .zip(&spec.outputs)
            .map(|((t, h, v), os)| {
                oh.update(&h.0);
                OutputReport {
                    port: os.name.to_string(),
                    data_type: t.0.to_string(),
                    hash: h.to_hex(),
                    summary: v.summary(),
                }
            })
            .collect();
        let files_written = e
            .written
            .iter()
            .map(|(p, _)| p.display().to_string())
            .collect();
        NodeResult {
            report: NodeReport {
                id: node.id.clone(),
                type_id: spec.id.to_string(),
                status,
                key: Some(key.to_hex()),
                output_hash: Some(Hash(*oh.finalize().as_bytes()).to_hex()),
                time_ms: ms(t0),
                cache: None,
                outputs,
                metrics: e.metrics.clone(),
                warnings,
                error: None,
                files_written,
            },
            entry: Some(e),
        }
    }
}
