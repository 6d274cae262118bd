//! The content-addressed disk layer of the cache, behind a small [`Store`] interface so a shared
//! store (an S3-compatible object store) can serve a team later.
//!
//! Layout of a store directory:
//! - `objects/ab/<hash>`: canonical bytes of one output value, named by their blake3 hash;
//! - `keys/ab/<key>`: a manifest naming the outputs (type and hash per port) and the files the
//!   node wrote, for one node key;
//! - `memo/ab/<hash of path>`: the (size, mtime, content hash) memo of an input file;
//! - `tmp/`: files being written; everything is written there and renamed into place, so a
//!   reader never sees half an entry, and two processes sharing the directory never corrupt it.
//!
//! Objects are verified against their name on every read. Manifests' modification times record
//! last use, for least-recently-used eviction by [`DiskStore::gc`].

use crate::value::Hash;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// One output port of a cached node.
#[derive(Debug, Clone, PartialEq)]
pub struct ManifestOutput {
    /// Port name.
    pub port: String,
    /// Data type name.
    pub data_type: String,
    /// Hash of the value's canonical bytes.
    pub hash: Hash,
}

/// What the cache knows about one node key.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Manifest {
    /// Node type id (informational).
    pub type_id: String,
    /// Outputs in declaration order.
    pub outputs: Vec<ManifestOutput>,
    /// Files the node wrote, with their content hashes.
    pub written: Vec<(PathBuf, Hash)>,
    /// Metrics the node recorded, as one line of JSON (empty for none).
    pub metrics: String,
}

impl Manifest {
    fn to_text(&self) -> String {
        let mut s = format!("montedoro-manifest 1\ntype {}\n", self.type_id);
        for o in &self.outputs {
            s.push_str(&format!("output {} {} {}\n", o.hash, o.data_type, o.port));
        }
        if !self.metrics.is_empty() {
            s.push_str(&format!("metrics {}\n", self.metrics.replace('\n', " ")));
        }
        for (p, h) in &self.written {
            s.push_str(&format!("wrote {} {}\n", h, p.display()));
        }
        s
    }
    fn from_text(t: &str) -> Option<Manifest> {
        let mut lines = t.lines();
        if lines.next()? != "montedoro-manifest 1" {
            return None;
        }
        let mut m = Manifest::default();
        for l in lines {
            let (tag, rest) = l.split_once(' ')?;
            match tag {
                "type" => m.type_id = rest.to_string(),
                "output" => {
                    let mut it = rest.splitn(3, ' ');
                    let hash = Hash::from_hex(it.next()?)?;
                    let data_type = it.next()?.to_string();
                    let port = it.next()?.to_string();
                    m.outputs.push(ManifestOutput {
                        port,
                        data_type,
                        hash,
                    });
                }
                "metrics" => m.metrics = rest.to_string(),
                "wrote" => {
                    let (h, p) = rest.split_once(' ')?;
                    m.written.push((PathBuf::from(p), Hash::from_hex(h)?));
                }
                _ => return None,
            }
        }
        Some(m)
    }
}

/// Why a stored object could not be used.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The object's bytes do not hash to its name: corrupt or truncated.
    #[error("cache object {hash} is corrupt (its contents hash to {actual})")]
    Corrupt {
        /// Expected hash.
        hash: Hash,
        /// Hash of what was read.
        actual: Hash,
    },
    /// An I/O error other than "not found".
    #[error("cache I/O error at {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

/// A content-addressed store of node outputs.
pub trait Store: Send + Sync {
    /// The manifest for `key`, if present and readable (a malformed one counts as absent).
    fn manifest(&self, key: &Hash) -> Option<Manifest>;
    /// Stores a manifest (atomically).
    fn put_manifest(&self, key: &Hash, m: &Manifest) -> Result<(), StoreError>;
    /// Removes a manifest (after its objects were found corrupt).
    fn remove_manifest(&self, key: &Hash);
    /// The bytes of object `hash`, verified; `Ok(None)` when absent.
    fn object(&self, hash: &Hash) -> Result<Option<Vec<u8>>, StoreError>;
    /// Whether object `hash` is present (unverified).
    fn has_object(&self, hash: &Hash) -> bool;
    /// Stores an object (atomically).
    fn put_object(&self, hash: &Hash, bytes: &[u8]) -> Result<(), StoreError>;
    /// Remembered content hash of an input file with this size and mtime.
    fn file_memo(&self, path: &Path, size: u64, mtime: SystemTime) -> Option<Hash>;
    /// Remembers an input file's content hash.
    fn put_file_memo(&self, path: &Path, size: u64, mtime: SystemTime, hash: &Hash);
}

/// A [`Store`] in a local directory.
pub struct DiskStore {
    root: PathBuf,
}

/// Numbers from [`DiskStore::stats`].
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct StoreStats {
    /// Manifests (cached node results).
    pub entries: usize,
    /// Stored output values.
    pub objects: usize,
    /// Bytes in objects.
    pub object_bytes: u64,
    /// Bytes in everything.
    pub total_bytes: u64,
}

/// What [`DiskStore::gc`] removed.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct GcReport {
    /// Manifests removed (least recently used first).
    pub entries_removed: usize,
    /// Objects removed (no longer referenced).
    pub objects_removed: usize,
    /// Bytes freed.
    pub bytes_freed: u64,
    /// Size after collection.
    pub bytes_after: u64,
}

fn shard(dir: &Path, name: &str) -> PathBuf {
    dir.join(&name[..2]).join(name)
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io {
        path: path.to_path_buf(),
        source,
    }
}

impl DiskStore {
    /// Opens (creating if needed) a store at `root`.
    pub fn open(root: &Path) -> Result<Self, StoreError> {
        for d in ["objects", "keys", "memo", "tmp"] {
            let p = root.join(d);
            fs::create_dir_all(&p).map_err(io_err(&p))?;
        }
        Ok(Self {
            root: root.to_path_buf(),
        })
    }
    /// The store's directory.
    pub fn root(&self) -> &Path {
        &self.root
    }
    fn object_path(&self, h: &Hash) -> PathBuf {
        shard(&self.root.join("objects"), &h.to_hex())
    }
    fn key_path(&self, h: &Hash) -> PathBuf {
        shard(&self.root.join("keys"), &h.to_hex())
    }
    fn memo_path(&self, path: &Path) -> PathBuf {
        let h = Hash::of(path.as_os_str().as_encoded_bytes());
        shard(&self.root.join("memo"), &h.to_hex())
    }

    /// Writes `bytes` to `dest` through a temporary file and a rename.
    fn write_atomic(&self, dest: &Path, bytes: &[u8]) -> Result<(), StoreError> {
        if let Some(parent) = dest.parent() {
            fs::create_dir_all(parent).map_err(io_err(parent))?;
        }
        let tmp_dir = self.root.join("tmp");
        fs::create_dir_all(&tmp_dir).map_err(io_err(&tmp_dir))?;
        let tmp = tmp_dir.join(format!(
            "{}-{}-{}",
            std::process::id(),
            std::thread::current()
                .name()
                .unwrap_or("t")
                .replace(['/', ' '], "_"),
            TMP_COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        ));
        let res = (|| {
            let mut f = fs::File::create(&tmp)?;
            // No fsync: every read verifies the object's hash (and a manifest's syntax), so a
            // file torn by a crash is recomputed rather than trusted, and runs stay fast.
            f.write_all(bytes)?;
            fs::rename(&tmp, dest)
        })();
        if res.is_err() {
            let _ = fs::remove_file(&tmp);
        }
        res.map_err(io_err(dest))
    }

    /// Counts entries and bytes.
    pub fn stats(&self) -> StoreStats {
        let mut s = StoreStats::default();
        for (_, size, _) in walk(&self.root.join("objects")) {
            s.objects += 1;
            s.object_bytes += size;
        }
        for (_, size, _) in walk(&self.root.join("keys")) {
            s.entries += 1;
            s.total_bytes += size;
        }
        s.total_bytes += s.object_bytes;
        for (_, size, _) in walk(&self.root.join("memo")) {
            s.total_bytes += size;
        }
        s
    }

    /// Evicts least-recently-used entries until objects take at most `max_bytes`, then removes
    /// objects no entry references and stale temporary files.
    pub fn gc(&self, max_bytes: u64) -> GcReport {
        let mut rep = GcReport::default();
        let objects: std::collections::HashMap<String, u64> = walk(&self.root.join("objects"))
            .into_iter()
            .map(|(p, s, _)| (file_name(&p), s))
            .collect();
        let mut entries: Vec<(SystemTime, PathBuf, Vec<String>, u64)> =
            walk(&self.root.join("keys"))
                .into_iter()
                .map(|(p, size, mtime)| {
                    let refs: Vec<String> = fs::read_to_string(&p)
                        .ok()
                        .and_then(|t| Manifest::from_text(&t))
                        .map(|m| m.outputs.iter().map(|o| o.hash.to_hex()).collect())
                        .unwrap_or_default();
                    (mtime, p, refs, size)
                })
                .collect();
        // Oldest use first; path breaks ties so the order is stable.
        entries.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut refcount: std::collections::HashMap<&str, usize> = Default::default();
        for (_, _, refs, _) in &entries {
            for r in refs {
                *refcount.entry(r.as_str()).or_default() += 1;
            }
        }
        let mut live: u64 = refcount.keys().filter_map(|h| objects.get(*h)).sum();
        let mut removed = vec![false; entries.len()];
        for (i, (_, path, refs, size)) in entries.iter().enumerate() {
            if live <= max_bytes {
                break;
            }
            if fs::remove_file(path).is_ok() {
                removed[i] = true;
                rep.entries_removed += 1;
                rep.bytes_freed += size;
                for r in refs {
                    if let Some(c) = refcount.get_mut(r.as_str()) {
                        *c -= 1;
                        if *c == 0 {
                            live -= objects.get(r).copied().unwrap_or(0);
                        }
                    }
                }
            }
        }
        for (name, size) in &objects {
            if refcount.get(name.as_str()).copied().unwrap_or(0) == 0 {
                let p = shard(&self.root.join("objects"), name);
                if name.len() >= 2 && fs::remove_file(&p).is_ok() {
                    rep.objects_removed += 1;
                    rep.bytes_freed += size;
                }
            }
        }
        let hour = std::time::Duration::from_secs(3600);
        for (p, _, mtime) in walk(&self.root.join("tmp")) {
            if mtime.elapsed().map(|e| e > hour).unwrap_or(false) {
                let _ = fs::remove_file(p);
            }
        }
        rep.bytes_after = self.stats().object_bytes;
        rep
    }
}

static TMP_COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Every file below `dir` (one or two levels), with size and mtime.
fn walk(dir: &Path) -> Vec<(PathBuf, u64, SystemTime)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = fs::read_dir(&d) else { continue };
        for e in rd.flatten() {
            let Ok(md) = e.metadata() else { continue };
            if md.is_dir() {
                stack.push(e.path());
            } else {
                out.push((
                    e.path(),
                    md.len(),
                    md.modified().unwrap_or(SystemTime::UNIX_EPOCH),
                ));
            }
        }
    }
    out.sort();
    out
}

fn mtime_nanos(t: SystemTime) -> u128 {
    t.duration_since(SystemTime::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0)
}

impl Store for DiskStore {
    fn manifest(&self, key: &Hash) -> Option<Manifest> {
        let p = self.key_path(key);
        let text = fs::read_to_string(&p).ok()?;
        let m = Manifest::from_text(&text)?;
        // Record the use for LRU eviction; failure only makes eviction less accurate.
        if let Ok(f) = fs::File::options().append(true).open(&p) {
            let _ = f.set_modified(SystemTime::now());
        }
        Some(m)
    }
    fn put_manifest(&self, key: &Hash, m: &Manifest) -> Result<(), StoreError> {
        self.write_atomic(&self.key_path(key), m.to_text().as_bytes())
    }
    fn remove_manifest(&self, key: &Hash) {
        let _ = fs::remove_file(self.key_path(key));
    }
    fn object(&self, hash: &Hash) -> Result<Option<Vec<u8>>, StoreError> {
        let p = self.object_path(hash);
        let bytes = match fs::read(&p) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(StoreError::Io { path: p, source: e }),
        };
        let actual = Hash::of(&bytes);
        if actual != *hash {
            // Remove it so the recomputed value can be stored again.
            let _ = fs::remove_file(&p);
            return Err(StoreError::Corrupt {
                hash: *hash,
                actual,
            });
        }
        Ok(Some(bytes))
    }
    fn has_object(&self, hash: &Hash) -> bool {
        self.object_path(hash).exists()
    }
    fn put_object(&self, hash: &Hash, bytes: &[u8]) -> Result<(), StoreError> {
        if self.has_object(hash) {
            return Ok(());
        }
        self.write_atomic(&self.object_path(hash), bytes)
    }
    fn file_memo(&self, path: &Path, size: u64, mtime: SystemTime) -> Option<Hash> {
        let t = fs::read_to_string(self.memo_path(path)).ok()?;
        let mut it = t.split_whitespace();
        let s: u64 = it.next()?.parse().ok()?;
        let m: u128 = it.next()?.parse().ok()?;
        let h = Hash::from_hex(it.next()?)?;
        (s == size && m == mtime_nanos(mtime)).then_some(h)
    }
    fn put_file_memo(&self, path: &Path, size: u64, mtime: SystemTime, hash: &Hash) {
        let text = format!("{size} {} {hash}\n", mtime_nanos(mtime));
        let _ = self.write_atomic(&self.memo_path(path), text.as_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manifest_text_round_trip() {
        let m = Manifest {
            type_id: "X".into(),
            outputs: vec![ManifestOutput {
                port: "out".into(),
                data_type: "Number".into(),
                hash: Hash::of(b"a"),
            }],
            written: vec![(PathBuf::from("/tmp/a b.ifc"), Hash::of(b"b"))],
            metrics: "{\"mean\":1.5}".into(),
        };
        assert_eq!(Manifest::from_text(&m.to_text()), Some(m));
        assert_eq!(Manifest::from_text("garbage"), None);
    }

    #[test]
    fn corrupt_object_is_detected_and_removed() {
        let d = tempfile::tempdir().unwrap();
        let s = DiskStore::open(d.path()).unwrap();
        let h = Hash::of(b"hello");
        s.put_object(&h, b"hello").unwrap();
        assert_eq!(s.object(&h).unwrap().as_deref(), Some(&b"hello"[..]));
        fs::write(s.object_path(&h), b"hellp").unwrap();
        assert!(matches!(s.object(&h), Err(StoreError::Corrupt { .. })));
        assert!(s.object(&h).unwrap().is_none(), "corrupt object removed");
    }
}
