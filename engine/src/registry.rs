//! The registry of node types and value codecs: one explicit, ordered list.

use crate::node::NodeType;
use crate::value::{DataType, ValueCodec};
use std::collections::HashMap;
use std::sync::Arc;

/// Node types and value decoders known to a run.
#[derive(Clone, Default)]
pub struct Registry {
    types: Vec<Arc<dyn NodeType>>,
    by_id: HashMap<&'static str, usize>,
    codecs: HashMap<DataType, ValueCodec>,
}

/// A registration mistake (found by the registry test, never by users).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegistryError {
    /// Two node types share an id.
    #[error("node type id `{0}` is registered twice")]
    DuplicateId(&'static str),
}

impl Registry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }
    /// A registry with the engine's generic nodes and value codecs.
    pub fn with_builtins() -> Self {
        let mut r = Self::new();
        for c in crate::value::builtin_codecs() {
            r.add_codec(c);
        }
        for t in crate::builtin::node_types() {
            // Built-in ids are unique by construction (tested).
            let _ = r.add(t);
        }
        r
    }
    /// Registers a node type.
    pub fn add(&mut self, t: Arc<dyn NodeType>) -> Result<(), RegistryError> {
        let id = t.spec().id;
        if self.by_id.contains_key(id) {
            return Err(RegistryError::DuplicateId(id));
        }
        self.by_id.insert(id, self.types.len());
        self.types.push(t);
        Ok(())
    }
    /// Registers the decoder of a value type (needed to read it back from the disk cache).
    pub fn add_codec(&mut self, c: ValueCodec) {
        self.codecs.insert(c.data_type, c);
    }
    /// Node type by id.
    pub fn get(&self, id: &str) -> Option<&Arc<dyn NodeType>> {
        self.by_id.get(id).map(|&i| &self.types[i])
    }
    /// Every node type, in registration order.
    pub fn types(&self) -> &[Arc<dyn NodeType>] {
        &self.types
    }
    /// Decoder for a data type.
    pub fn codec(&self, ty: DataType) -> Option<&ValueCodec> {
        self.codecs.get(&ty)
    }
    /// Decoder for a data type given by name (as stored in cache manifests).
    pub fn codecs_by_name(&self, name: &str) -> Option<&ValueCodec> {
        self.codecs.values().find(|c| c.data_type.0 == name)
    }
    /// The registered id closest to `id` (for "did you mean").
    pub fn suggest(&self, id: &str) -> Option<String> {
        crate::suggest::closest(id, self.types.iter().map(|t| t.spec().id))
    }
}
