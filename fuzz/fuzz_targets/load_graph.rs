//! Fuzz target: loading arbitrary bytes as a graph file never panics, and rendering its
//! diagnostics never panics either.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let registry = montedoro_engine::Registry::with_builtins();
    let loaded = montedoro_engine::load_str(&text, "fuzz.ron", std::path::Path::new("."), &registry, &[]);
    let _ = loaded.render(false);
    if loaded.graph.is_some() {
        let _ = montedoro_engine::schema::to_canonical_string(&loaded.file);
    }
});
