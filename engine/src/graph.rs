//! The runtime graph: a checked [`GraphFile`] bound to node types, on petgraph, in topological
//! order. Loading never panics and reports every problem it finds.

use crate::diagnostics::Diagnostic;
use crate::node::NodeType;
use crate::params::{ParamKind, ParamProblem, ParamValue, Params, PathRole};
use crate::registry::Registry;
use crate::schema::{self, GraphFile};
use crate::syntax::Span;
use petgraph::graph::{DiGraph, NodeIndex};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One node of a checked graph.
#[derive(Clone)]
pub struct GraphNode {
    /// Node id.
    pub id: String,
    /// Its type.
    pub ty: Arc<dyn NodeType>,
    /// Checked parameters (defaults filled in).
    pub params: Params,
    /// For each declared input, in declaration order: connected (node index, output index) pairs.
    pub inputs: Vec<(&'static str, Vec<(usize, usize)>)>,
    /// Paths (as written) of files this node reads.
    pub reads: Vec<String>,
    /// Paths (as written) of files this node writes.
    pub writes: Vec<String>,
}

/// A checked, acyclic graph ready to evaluate.
#[derive(Clone)]
pub struct Graph {
    /// Nodes in file order.
    pub nodes: Vec<GraphNode>,
    /// Evaluation order (a topological order of `nodes` indices; ties in file order).
    pub order: Vec<usize>,
    /// Directory that relative paths resolve against.
    pub dir: PathBuf,
    /// `dependants[i]`: nodes that read an output of node `i`.
    pub dependants: Vec<Vec<usize>>,
}

impl Graph {
    /// Index of the node `id`.
    pub fn index_of(&self, id: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n.id == id)
    }
    /// Absolute paths of every file the graph reads.
    pub fn input_files(&self) -> Vec<PathBuf> {
        self.nodes
            .iter()
            .flat_map(|n| n.reads.iter().map(|p| resolve(&self.dir, p)))
            .collect()
    }
    /// Absolute paths of every file the graph writes.
    pub fn output_files(&self) -> Vec<PathBuf> {
        self.nodes
            .iter()
            .flat_map(|n| n.writes.iter().map(|p| resolve(&self.dir, p)))
            .collect()
    }
}

/// Resolves `p` against `dir` unless absolute.
pub fn resolve(dir: &Path, p: &str) -> PathBuf {
    let pp = Path::new(p);
    if pp.is_absolute() {
        pp.to_path_buf()
    } else {
        dir.join(pp)
    }
}

/// A `--set NODE.PARAM=VALUE` override.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// Node id.
    pub node: String,
    /// Parameter name.
    pub param: String,
    /// Value text (RON; a bare word is taken as a string).
    pub value: String,
}

impl Override {
    /// Parses `NODE.PARAM=VALUE`.
    pub fn parse(s: &str) -> Result<Override, String> {
        let (lhs, value) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected NODE.PARAM=VALUE"))?;
        let (node, param) = lhs
            .split_once('.')
            .ok_or_else(|| format!("`{s}`: expected NODE.PARAM=VALUE"))?;
        if node.is_empty() || param.is_empty() {
            return Err(format!("`{s}`: expected NODE.PARAM=VALUE"));
        }
        Ok(Override {
            node: node.into(),
            param: param.into(),
            value: value.into(),
        })
    }
}

/// The result of loading: the graph if it has no errors, the file as read, and every problem.
pub struct Loaded {
    /// The checked graph, when there were no errors.
    pub graph: Option<Graph>,
    /// The file as read.
    pub file: GraphFile,
    /// Every problem found, errors and warnings, in source order.
    pub diagnostics: Vec<Diagnostic>,
    /// The source text.
    pub source: String,
    /// Display name of the file.
    pub file_name: String,
}

impl Loaded {
    /// True when any diagnostic is an error.
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
    /// Rendered diagnostics.
    pub fn render(&self, color: bool) -> String {
        crate::diagnostics::render(&self.diagnostics, &self.file_name, &self.source, color)
    }
}

/// Loads graph text. `dir` is where relative paths resolve; overrides apply on top of the file.
pub fn load_str(
    src: &str,
    file_name: &str,
    dir: &Path,
    registry: &Registry,
    overrides: &[Override],
) -> Loaded {
    let (mut file, mut diags) = schema::parse_graph(src);
    apply_overrides(&mut file, overrides, registry, &mut diags);
    let graph = if diags.iter().any(Diagnostic::is_error) && file.nodes.is_empty() {
        None
    } else {
        build(&file, dir, registry, &mut diags)
    };
    diags.sort_by_key(|d| d.span.start);
    let has_errors = diags.iter().any(Diagnostic::is_error);
    Loaded {
        graph: if has_errors { None } else { graph },
        file,
        diagnostics: diags,
        source: src.to_string(),
        file_name: file_name.to_string(),
    }
}

/// Loads a graph file from disk.
pub fn load_file(
    path: &Path,
    registry: &Registry,
    overrides: &[Override],
) -> std::io::Result<Loaded> {
    let bytes = std::fs::read(path)?;
    let src = String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let dir = if dir.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        dir
    };
    Ok(load_str(
        &src,
        &path.display().to_string(),
        &dir,
        registry,
        overrides,
    ))
}

fn apply_overrides(
    file: &mut GraphFile,
    overrides: &[Override],
    registry: &Registry,
    diags: &mut Vec<Diagnostic>,
) {
    use crate::syntax::{Ron, Spanned};
    for o in overrides {
        let ids: Vec<&str> = file.nodes.iter().map(|n| n.id.value.as_str()).collect();
        let suggestion = crate::suggest::closest(&o.node, ids.iter().copied());
        let Some(node) = file.node_mut(&o.node) else {
            diags.push(
                Diagnostic::error(
                    "bad-override",
                    format!(
                        "--set {}.{}: there is no node \"{}\"",
                        o.node, o.param, o.node
                    ),
                    0..0,
                    "in a --set option",
                )
                .with_suggestion(suggestion),
            );
            continue;
        };
        let parsed = match crate::syntax::parse(&o.value) {
            Ok(Spanned {
                value: Ron::Ident(w),
                ..
            }) => Some(ParamValue::Text(w)),
            Ok(v) => schema::to_param(&v),
            Err(_) => Some(ParamValue::Text(o.value.clone())),
        };
        let Some(value) = parsed else {
            diags.push(Diagnostic::error(
                "bad-override",
                format!(
                    "--set {}.{}: `{}` is not a parameter value",
                    o.node, o.param, o.value
                ),
                0..0,
                "in a --set option",
            ));
            continue;
        };
        // Keep the span of the value being replaced so later checks point somewhere useful.
        let span = node
            .params
            .iter()
            .find(|(k, _)| k.value == o.param)
            .map(|(_, v)| v.span.clone())
            .unwrap_or(node.type_id.span.clone());
        node.params.retain(|(k, _)| k.value != o.param);
        node.params.push((
            Spanned {
                value: o.param.clone(),
                span: span.clone(),
            },
            Spanned { value, span },
        ));
        let _ = registry;
    }
}

fn build(
    file: &GraphFile,
    dir: &Path,
    registry: &Registry,
    diags: &mut Vec<Diagnostic>,
) -> Option<Graph> {
    let index: HashMap<&str, usize> = file
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.id.value.as_str(), i))
        .collect();
    let types: Vec<Option<Arc<dyn NodeType>>> = file
        .nodes
        .iter()
        .map(|n| {
            let t = registry.get(&n.type_id.value).cloned();
            if t.is_none() {
                diags.push(
                    Diagnostic::error(
                        "unknown-node-type",
                        format!("unknown node type \"{}\"", n.type_id.value),
                        n.type_id.span.clone(),
                        "no node type has this id",
                    )
                    .with_suggestion(registry.suggest(&n.type_id.value))
                    .with_help_if_absent("run `montedoro nodes` to list the node types"),
                );
            }
            t
        })
        .collect();

    let mut nodes = Vec::with_capacity(file.nodes.len());
    // Edges with the span of the reference that makes them, for cycle reporting.
    let mut edges: Vec<(usize, usize, Span)> = Vec::new();
    for (ni, decl) in file.nodes.iter().enumerate() {
        let Some(ty) = types[ni].clone() else {
            continue;
        };
        let spec = ty.spec();
        // Parameters.
        let mut values = BTreeMap::new();
        let mut reads = Vec::new();
        let mut writes = Vec::new();
        for (k, v) in &decl.params {
            let Some(ps) = spec.param_spec(&k.value) else {
                let names: Vec<&str> = spec.params.iter().map(|p| p.name).collect();
                diags.push(
                    Diagnostic::error(
                        "unknown-param",
                        format!("{} has no parameter `{}`", spec.id, k.value),
                        k.span.clone(),
                        "unknown parameter",
                    )
                    .with_suggestion(crate::suggest::closest(&k.value, names.iter().copied()))
                    .with_help_if_absent(&if names.is_empty() {
                        format!("{} takes no parameters", spec.id)
                    } else {
                        format!("{} takes: {}", spec.id, names.join(", "))
                    }),
                );
                continue;
            };
            match ps.check(&v.value) {
                Ok(val) => {
                    values.insert(ps.name, val);
                }
                Err(p) => diags.push(param_problem(spec.id, ps, &v.value, v.span.clone(), p)),
            }
        }
        for ps in &spec.params {
            if !values.contains_key(ps.name) {
                match ps.default_value() {
                    Some(d) => {
                        values.insert(ps.name, d);
                    }
                    None => diags.push(
                        Diagnostic::error(
                            "missing-param",
                            format!("node \"{}\" needs parameter `{}`", decl.id.value, ps.name),
                            decl.type_id.span.clone(),
                            format!("{} requires `{}`", spec.id, ps.name),
                        )
                        .with_help(format!(
                            "add `params: {{ \"{}\": … }}` ({}): {}",
                            ps.name,
                            ps.expected(),
                            ps.doc
                        )),
                    ),
                }
            }
            if let (ParamKind::Path { role, .. }, Some(ParamValue::Text(p))) =
                (&ps.kind, values.get(ps.name))
            {
                match role {
                    PathRole::Input => reads.push(p.clone()),
                    PathRole::Output => writes.push(p.clone()),
                }
            }
        }
        // Inputs.
        for i in &decl.inputs {
            if spec.input_spec(&i.port.value).is_none() {
                let names: Vec<&str> = spec.inputs.iter().map(|p| p.name).collect();
                diags.push(
                    Diagnostic::error(
                        "unknown-port",
                        format!("{} has no input `{}`", spec.id, i.port.value),
                        i.port.span.clone(),
                        "unknown input port",
                    )
                    .with_suggestion(crate::suggest::closest(
                        &i.port.value,
                        names.iter().copied(),
                    ))
                    .with_help_if_absent(&if names.is_empty() {
                        format!("{} has no inputs", spec.id)
                    } else {
                        format!("{} has inputs: {}", spec.id, names.join(", "))
                    }),
                );
            }
        }
        let mut inputs = Vec::with_capacity(spec.inputs.len());
        for is in &spec.inputs {
            let decl_in = decl.inputs.iter().find(|i| i.port.value == is.name);
            let mut conns = Vec::new();
            if let Some(d) = decl_in {
                if !is.multiple && d.sources.len() > 1 {
                    diags.push(
                        Diagnostic::error(
                            "too-many-connections",
                            format!(
                                "input `{}` of {} takes one connection, {} are given",
                                is.name,
                                spec.id,
                                d.sources.len()
                            ),
                            d.port.span.clone(),
                            "single input",
                        )
                        .with_help("keep one reference, or merge the values first"),
                    );
                }
                for r in &d.sources {
                    let Some(&src) = index.get(r.value.node.as_str()) else {
                        diags.push(
                            Diagnostic::error(
                                "dangling-reference",
                                format!("there is no node \"{}\"", r.value.node),
                                r.span.clone(),
                                "refers to a node that does not exist",
                            )
                            .with_suggestion(crate::suggest::closest(
                                &r.value.node,
                                index.keys().copied(),
                            )),
                        );
                        continue;
                    };
                    let Some(src_ty) = &types[src] else { continue };
                    let src_spec = src_ty.spec();
                    let Some(oi) = src_spec.output_index(&r.value.port) else {
                        let names: Vec<&str> = src_spec.outputs.iter().map(|o| o.name).collect();
                        diags.push(
                            Diagnostic::error(
                                "unknown-port",
                                format!(
                                    "node \"{}\" ({}) has no output `{}`",
                                    r.value.node, src_spec.id, r.value.port
                                ),
                                r.span.clone(),
                                "unknown output port",
                            )
                            .with_suggestion(crate::suggest::closest(
                                &r.value.port,
                                names.iter().copied(),
                            ))
                            .with_help_if_absent(&format!(
                                "{} has outputs: {}",
                                src_spec.id,
                                names.join(", ")
                            )),
                        );
                        continue;
                    };
                    let out_ty = src_spec.outputs[oi].ty;
                    if !is.ty.accepts(out_ty) {
                        diags.push(
                            Diagnostic::error(
                                "type-mismatch",
                                format!(
                                    "input `{}` of {} takes {}, but \"{}\" is {}",
                                    is.name, spec.id, is.ty, r.value, out_ty
                                ),
                                r.span.clone(),
                                format!("this is {out_ty}"),
                            )
                            .with_related(d.port.span.clone(), format!("expects {}", is.ty)),
                        );
                        continue;
                    }
                    edges.push((src, ni, r.span.clone()));
                    conns.push((src, oi));
                }
            } else if !is.optional {
                diags.push(
                    Diagnostic::error(
                        "missing-input",
                        format!(
                            "input `{}` of node \"{}\" is not connected",
                            is.name, decl.id.value
                        ),
                        decl.type_id.span.clone(),
                        format!("{} needs `{}` ({})", spec.id, is.name, is.ty),
                    )
                    .with_help(format!(
                        "add `inputs: {{ \"{}\": \"node.port\" }}`: {}",
                        is.name, is.doc
                    )),
                );
            }
            inputs.push((is.name, conns));
        }
        nodes.push((
            ni,
            GraphNode {
                id: decl.id.value.clone(),
                ty,
                params: Params::new(values),
                inputs,
                reads,
                writes,
            },
        ));
    }

    // Cycles.
    let mut dag: DiGraph<usize, ()> = DiGraph::new();
    let idx: Vec<NodeIndex> = (0..file.nodes.len()).map(|i| dag.add_node(i)).collect();
    for (a, b, _) in &edges {
        dag.add_edge(idx[*a], idx[*b], ());
    }
    for cycle in find_cycles(&dag) {
        let names: Vec<&str> = cycle
            .iter()
            .map(|&i| file.nodes[i].id.value.as_str())
            .collect();
        let mut chain = names.join(" → ");
        chain.push_str(" → ");
        chain.push_str(names[0]);
        let first = cycle[0];
        let mut d = Diagnostic::error(
            "cycle",
            format!("the graph has a cycle: {chain}"),
            file.nodes[first].id.span.clone(),
            "this node depends on itself",
        )
        .with_help("a graph must be acyclic: remove one of the connections in the cycle");
        for w in 0..cycle.len() {
            let (a, b) = (cycle[w], cycle[(w + 1) % cycle.len()]);
            if let Some((_, _, s)) = edges.iter().find(|(x, y, _)| *x == a && *y == b) {
                d = d.with_related(
                    s.clone(),
                    format!(
                        "\"{}\" reads \"{}\"",
                        file.nodes[b].id.value, file.nodes[a].id.value
                    ),
                );
            }
        }
        diags.push(d);
    }

    if diags.iter().any(Diagnostic::is_error) || nodes.len() != file.nodes.len() {
        return None;
    }
    let nodes: Vec<GraphNode> = nodes.into_iter().map(|(_, n)| n).collect();
    let mut dependants = vec![Vec::new(); nodes.len()];
    for (a, b, _) in &edges {
        if !dependants[*a].contains(b) {
            dependants[*a].push(*b);
        }
    }
    let order = topo_order(nodes.len(), &edges)?;
    Some(Graph {
        nodes,
        order,
        dir: dir.to_path_buf(),
        dependants,
    })
}

/// Kahn's algorithm; ties broken by file order so the order is stable.
fn topo_order(n: usize, edges: &[(usize, usize, Span)]) -> Option<Vec<usize>> {
    let mut indeg = vec![0usize; n];
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (a, b, _) in edges {
        indeg[*b] += 1;
        out[*a].push(*b);
    }
    let mut ready: std::collections::BTreeSet<usize> = (0..n).filter(|&i| indeg[i] == 0).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(&i) = ready.iter().next() {
        ready.remove(&i);
        order.push(i);
        for &j in &out[i] {
            indeg[j] -= 1;
            if indeg[j] == 0 {
                ready.insert(j);
            }
        }
    }
    (order.len() == n).then_some(order)
}

/// One cycle (as a node sequence) per strongly connected component that has one.
fn find_cycles(dag: &DiGraph<usize, ()>) -> Vec<Vec<usize>> {
    let mut cycles = Vec::new();
    for scc in petgraph::algo::tarjan_scc(dag) {
        let self_loop = scc.len() == 1 && dag.contains_edge(scc[0], scc[0]);
        if scc.len() < 2 && !self_loop {
            continue;
        }
        let members: std::collections::HashSet<NodeIndex> = scc.iter().copied().collect();
        let start = *scc.iter().min_by_key(|i| dag[**i]).unwrap_or(&scc[0]);
        // Walk from the start inside the component until we come back (BFS for the shortest cycle).
        let mut prev: HashMap<NodeIndex, NodeIndex> = HashMap::new();
        let mut queue = std::collections::VecDeque::from([start]);
        let mut found = None;
        'bfs: while let Some(u) = queue.pop_front() {
            let mut next: Vec<NodeIndex> =
                dag.neighbors(u).filter(|v| members.contains(v)).collect();
            next.sort_by_key(|v| dag[*v]);
            for v in next {
                if v == start {
                    found = Some(u);
                    break 'bfs;
                }
                if let std::collections::hash_map::Entry::Vacant(e) = prev.entry(v) {
                    e.insert(u);
                    queue.push_back(v);
                }
            }
        }
        if let Some(last) = found {
            let mut path = vec![last];
            let mut cur = last;
            while cur != start {
                match prev.get(&cur) {
                    Some(&p) => {
                        path.push(p);
                        cur = p;
                    }
                    None => break,
                }
            }
            path.reverse();
            cycles.push(path.into_iter().map(|i| dag[i]).collect());
        }
    }
    cycles.sort();
    cycles
}

fn param_problem(
    type_id: &str,
    ps: &crate::params::ParamSpec,
    v: &ParamValue,
    span: Span,
    p: ParamProblem,
) -> Diagnostic {
    let (code, msg, label) = match &p {
        ParamProblem::OutOfRange => (
            "param-range",
            format!(
                "parameter `{}` of {} is out of range: {}",
                ps.name, type_id, v
            ),
            format!("expected {}", ps.expected()),
        ),
        ParamProblem::WrongType => (
            "param-type",
            format!("parameter `{}` of {} has the wrong type", ps.name, type_id),
            format!("expected {}, found {}", ps.expected(), v.kind_name()),
        ),
        ParamProblem::NotFinite => (
            "param-range",
            format!(
                "parameter `{}` of {} is not a finite number",
                ps.name, type_id
            ),
            format!("expected {}", ps.expected()),
        ),
        ParamProblem::WrongLength { expected, found } => (
            "param-type",
            format!(
                "parameter `{}` of {} needs {} values, {} given",
                ps.name, type_id, expected, found
            ),
            format!("expected {}", ps.expected()),
        ),
        ParamProblem::NotAnOption { .. } => (
            "param-choice",
            format!("parameter `{}` of {} has no option {}", ps.name, type_id, v),
            format!("expected {}", ps.expected()),
        ),
        ParamProblem::EmptyPath => (
            "param-type",
            format!("parameter `{}` of {} is an empty path", ps.name, type_id),
            "expected a file path".to_string(),
        ),
    };
    let d = Diagnostic::error(code, msg, span, label);
    match p {
        ParamProblem::NotAnOption { suggestion } => d.with_suggestion(suggestion),
        _ => d.with_help(format!("`{}`: {}", ps.name, ps.doc)),
    }
}

trait HelpIfAbsent {
    fn with_help_if_absent(self, h: &str) -> Self;
}
impl HelpIfAbsent for Diagnostic {
    fn with_help_if_absent(self, h: &str) -> Self {
        if self.help.is_none() {
            self.with_help(h)
        } else {
            self
        }
    }
}
