//! Runtime values flowing between nodes, their data types and their canonical bytes.
//!
//! The engine never looks inside a value: it asks for its canonical bytes (hashed for the cache
//! key of downstream nodes, and stored by the disk cache) and, to read a cached value back, for
//! the decoder registered for its data type.

use std::any::Any;
use std::borrow::Cow;
use std::fmt;
use std::sync::Arc;

/// Name of a port or value type (`"Number"`, `"PointCloud"`…). Ports connect when their types are
/// equal or the input accepts [`DataType::ANY`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct DataType(pub &'static str);

impl DataType {
    /// Input type that accepts every value.
    pub const ANY: DataType = DataType("Any");
    /// A single `f64`.
    pub const NUMBER: DataType = DataType("Number");
    /// A list of `f64`.
    pub const NUMBER_LIST: DataType = DataType("NumberList");
    /// UTF-8 text.
    pub const TEXT: DataType = DataType("Text");
    /// The bytes of a file, with the path they came from.
    pub const FILE: DataType = DataType("File");

    /// Whether a value of type `from` may flow into a port of type `self`.
    pub fn accepts(self, from: DataType) -> bool {
        self == from || self == Self::ANY
    }
}

impl fmt::Debug for DataType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0)
    }
}

impl fmt::Display for DataType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0)
    }
}

/// A value produced by a node.
///
/// Invariant: `encode` is canonical — equal values give equal bytes (floats canonicalised, maps
/// ordered), and the registered decoder for `data_type()` turns those bytes back into an equal value.
pub trait Value: Any + Send + Sync + fmt::Debug {
    /// The value's data type.
    fn data_type(&self) -> DataType;
    /// Canonical bytes: hashed for cache keys and stored by the disk cache.
    fn encode(&self) -> Cow<'_, [u8]>;
    /// A short JSON summary for reports (counts, bounding boxes, metrics).
    fn summary(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
    /// For downcasting to the concrete type.
    fn as_any(&self) -> &dyn Any;
}

/// A shared, immutable value.
pub type ValueRef = Arc<dyn Value>;

/// Decoder of one data type's canonical bytes, registered beside node types.
#[derive(Clone, Copy)]
pub struct ValueCodec {
    /// The type this decoder reads.
    pub data_type: DataType,
    /// Turns canonical bytes back into a value; errors are plain messages (the bytes come from
    /// our own cache, already verified by hash, so an error means a format change or a bug).
    pub decode: fn(&[u8]) -> Result<ValueRef, String>,
}

/// The blake3 hash of some canonical bytes.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Hash(pub [u8; 32]);

impl Hash {
    /// Hash of `bytes`, multi-threaded for large inputs.
    pub fn of(bytes: &[u8]) -> Hash {
        // Below ~1 MiB the thread hand-off costs more than it saves.
        if bytes.len() > (1 << 20) {
            let mut h = blake3::Hasher::new();
            h.update_rayon(bytes);
            Hash(*h.finalize().as_bytes())
        } else {
            Hash(*blake3::hash(bytes).as_bytes())
        }
    }
    /// Lower-case hex.
    pub fn to_hex(&self) -> String {
        const DIGITS: &[u8; 16] = b"0123456789abcdef";
        let mut s = String::with_capacity(64);
        for b in self.0 {
            s.push(DIGITS[(b >> 4) as usize] as char);
            s.push(DIGITS[(b & 15) as usize] as char);
        }
        s
    }
    /// Parses 64 hex digits.
    pub fn from_hex(s: &str) -> Option<Hash> {
        if s.len() != 64 || !s.is_ascii() {
            return None;
        }
        let mut out = [0u8; 32];
        for (i, o) in out.iter_mut().enumerate() {
            *o = u8::from_str_radix(&s[2 * i..2 * i + 2], 16).ok()?;
        }
        Some(Hash(out))
    }
}

impl fmt::Debug for Hash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", &self.to_hex()[..12])
    }
}

impl fmt::Display for Hash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_hex())
    }
}

/// Canonical bit pattern of a float: `-0.0 → 0.0`, every NaN one pattern.
pub fn canonical_f64_bits(x: f64) -> u64 {
    if x.is_nan() {
        0x7ff8_0000_0000_0000
    } else if x == 0.0 {
        0
    } else {
        x.to_bits()
    }
}

/// Downcasts a value to its concrete type.
pub fn downcast<T: Value>(v: &dyn Value) -> Option<&T> {
    v.as_any().downcast_ref::<T>()
}

// ---- The engine's own value types (numbers, text, files) -------------------------------------

/// A number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Number(pub f64);

impl Value for Number {
    fn data_type(&self) -> DataType {
        DataType::NUMBER
    }
    fn encode(&self) -> Cow<'_, [u8]> {
        Cow::Owned(canonical_f64_bits(self.0).to_le_bytes().to_vec())
    }
    fn summary(&self) -> serde_json::Value {
        serde_json::json!({ "value": self.0 })
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// A list of numbers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NumberList(pub Vec<f64>);

impl Value for NumberList {
    fn data_type(&self) -> DataType {
        DataType::NUMBER_LIST
    }
    fn encode(&self) -> Cow<'_, [u8]> {
        let mut out = Vec::with_capacity(self.0.len() * 8);
        for x in &self.0 {
            out.extend_from_slice(&canonical_f64_bits(*x).to_le_bytes());
        }
        Cow::Owned(out)
    }
    fn summary(&self) -> serde_json::Value {
        let head: Vec<f64> = self.0.iter().take(8).copied().collect();
        serde_json::json!({ "count": self.0.len(), "first": head })
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// Text.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Text(pub String);

impl Value for Text {
    fn data_type(&self) -> DataType {
        DataType::TEXT
    }
    fn encode(&self) -> Cow<'_, [u8]> {
        Cow::Borrowed(self.0.as_bytes())
    }
    fn summary(&self) -> serde_json::Value {
        let preview: String = self.0.chars().take(80).collect();
        serde_json::json!({ "chars": self.0.chars().count(), "preview": preview })
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The contents of a file. Its canonical bytes are the contents alone, so a file moved or renamed
/// with the same contents does not invalidate anything downstream.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FileContents {
    /// Path as resolved when read (informational; not part of the hash).
    pub path: std::path::PathBuf,
    /// The bytes.
    pub bytes: Vec<u8>,
}

impl Value for FileContents {
    fn data_type(&self) -> DataType {
        DataType::FILE
    }
    fn encode(&self) -> Cow<'_, [u8]> {
        Cow::Borrowed(&self.bytes)
    }
    fn summary(&self) -> serde_json::Value {
        serde_json::json!({ "bytes": self.bytes.len() })
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

fn decode_number(b: &[u8]) -> Result<ValueRef, String> {
    let a: [u8; 8] = b
        .try_into()
        .map_err(|_| "a number is 8 bytes".to_string())?;
    Ok(Arc::new(Number(f64::from_bits(u64::from_le_bytes(a)))))
}

fn decode_number_list(b: &[u8]) -> Result<ValueRef, String> {
    if !b.len().is_multiple_of(8) {
        return Err("a number list is a multiple of 8 bytes".into());
    }
    let v = b
        .chunks_exact(8)
        .map(|c| {
            let mut a = [0u8; 8];
            a.copy_from_slice(c);
            f64::from_bits(u64::from_le_bytes(a))
        })
        .collect();
    Ok(Arc::new(NumberList(v)))
}

fn decode_text(b: &[u8]) -> Result<ValueRef, String> {
    String::from_utf8(b.to_vec())
        .map(|s| Arc::new(Text(s)) as ValueRef)
        .map_err(|e| e.to_string())
}

fn decode_file(b: &[u8]) -> Result<ValueRef, String> {
    Ok(Arc::new(FileContents {
        path: Default::default(),
        bytes: b.to_vec(),
    }))
}

/// Codecs of the engine's own value types.
pub fn builtin_codecs() -> Vec<ValueCodec> {
    vec![
        ValueCodec {
            data_type: DataType::NUMBER,
            decode: decode_number,
        },
        ValueCodec {
            data_type: DataType::NUMBER_LIST,
            decode: decode_number_list,
        },
        ValueCodec {
            data_type: DataType::TEXT,
            decode: decode_text,
        },
        ValueCodec {
            data_type: DataType::FILE,
            decode: decode_file,
        },
    ]
}
