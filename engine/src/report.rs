//! What a run reports: per node status, key, output hash, time, summary and warnings.

use serde::Serialize;

/// How a node's outputs were obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Evaluated in this run.
    Computed,
    /// Taken from the memory or disk cache.
    Cached,
    /// Evaluation failed; see `error`.
    Failed,
    /// Not evaluated because an input failed or was skipped.
    Skipped,
    /// Not evaluated because the run was cancelled.
    Cancelled,
}

/// One output port of a node in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OutputReport {
    /// Port name.
    pub port: String,
    /// Data type.
    pub data_type: String,
    /// Hash of the value's canonical bytes (hex).
    pub hash: String,
    /// Summary of the value (counts, bounding box, metrics).
    pub summary: serde_json::Value,
}

/// One node in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeReport {
    /// Node id.
    pub id: String,
    /// Node type id.
    #[serde(rename = "type")]
    pub type_id: String,
    /// Status.
    pub status: Status,
    /// Cache key (hex), when it could be computed.
    pub key: Option<String>,
    /// Hash of all output hashes (hex), when there are outputs.
    pub output_hash: Option<String>,
    /// Wall time spent on this node, in milliseconds (evaluation or cache read).
    pub time_ms: f64,
    /// Where a cached result came from (`memory` or `disk`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cache: Option<&'static str>,
    /// Outputs.
    pub outputs: Vec<OutputReport>,
    /// Metrics the node recorded (C2M statistics, counts…).
    #[serde(skip_serializing_if = "serde_json::Map::is_empty")]
    pub metrics: serde_json::Map<String, serde_json::Value>,
    /// Warnings.
    pub warnings: Vec<String>,
    /// Error message for failed nodes; for skipped ones, which input failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Files the node wrote.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub files_written: Vec<String>,
}

/// A whole run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// Graph file.
    pub graph: String,
    /// Nodes in evaluation order.
    pub nodes: Vec<NodeReport>,
    /// Wall time of the run in milliseconds.
    pub time_ms: f64,
    /// Counts by status.
    pub counts: Counts,
}

/// Counts of nodes by status.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Counts {
    /// Computed nodes.
    pub computed: usize,
    /// Cached nodes.
    pub cached: usize,
    /// Failed nodes.
    pub failed: usize,
    /// Skipped nodes.
    pub skipped: usize,
    /// Cancelled nodes.
    pub cancelled: usize,
}

impl RunReport {
    /// The entry of node `id`.
    pub fn node(&self, id: &str) -> Option<&NodeReport> {
        self.nodes.iter().find(|n| n.id == id)
    }
    /// Ids of nodes with `status`, in evaluation order.
    pub fn ids_with(&self, status: Status) -> Vec<&str> {
        self.nodes
            .iter()
            .filter(|n| n.status == status)
            .map(|n| n.id.as_str())
            .collect()
    }
    /// True when no node failed and the run was not cancelled.
    pub fn ok(&self) -> bool {
        self.counts.failed == 0 && self.counts.skipped == 0 && self.counts.cancelled == 0
    }
    /// One line: `computed: a, b; cached: c; failed: -; skipped: -`.
    pub fn one_line(&self) -> String {
        let f = |s| {
            let v = self.ids_with(s);
            if v.is_empty() {
                "-".to_string()
            } else {
                v.join(", ")
            }
        };
        let mut line = format!(
            "computed: {}; cached: {}; failed: {}; skipped: {}",
            f(Status::Computed),
            f(Status::Cached),
            f(Status::Failed),
            f(Status::Skipped)
        );
        if self.counts.cancelled > 0 {
            line.push_str(&format!("; cancelled: {}", f(Status::Cancelled)));
        }
        line
    }
}
