//! Montedoro's node types: thin files that declare ports and parameters and call algorithms in
//! `montedoro-geom` (and siblings). [`registry`] is the one ordered list of every node type.

use montedoro_engine::Registry;

/// Every node type and value codec, in menu order: the engine's generic nodes first.
pub fn registry() -> Registry {
    Registry::with_builtins()
}
