//! Deterministic IFC GlobalIds: blake3 of a namespace and a path, cut to 128 bits and written in IFC's 22-character
//! base-64 form, so an unchanged model gets the same ids on every export.

/// The IFC base-64 alphabet (not RFC 4648's).
const ALPHABET: &[u8; 64] = b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$";

/// Encodes 128 bits as an IFC GlobalId: the top 2 bits as the first character, then 21 characters of 6 bits.
pub fn compress(bits: u128) -> String {
    let mut s = String::with_capacity(22);
    s.push(ALPHABET[(bits >> 126) as usize] as char);
    for i in 1..22 {
        let shift = 6 * (21 - i);
        s.push(ALPHABET[((bits >> shift) & 63) as usize] as char);
    }
    s
}

/// Decodes an IFC GlobalId back to its 128 bits (`None` if malformed).
pub fn expand(id: &str) -> Option<u128> {
    if id.len() != 22 {
        return None;
    }
    let mut v: u128 = 0;
    for (i, c) in id.bytes().enumerate() {
        let d = ALPHABET.iter().position(|&a| a == c)? as u128;
        if i == 0 && d > 3 {
            return None;
        }
        v = (v << 6) | d;
    }
    Some(v)
}

/// GlobalId for `path` inside `namespace` (the project name): the first 16 bytes of
/// `blake3(namespace ‖ 0x00 ‖ path)`, with the UUID version (8, custom) and variant bits set.
pub fn global_id(namespace: &str, path: &str) -> String {
    let mut h = blake3::Hasher::new();
    h.update(namespace.as_bytes());
    h.update(&[0]);
    h.update(path.as_bytes());
    let mut b = [0u8; 16];
    b.copy_from_slice(&h.finalize().as_bytes()[..16]);
    b[6] = (b[6] & 0x0f) | 0x80;
    b[8] = (b[8] & 0x3f) | 0x80;
    compress(u128::from_be_bytes(b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_values() {
        assert_eq!(compress(0), "0000000000000000000000");
        assert_eq!(compress(u128::MAX), "3$$$$$$$$$$$$$$$$$$$$$");
        // ifcopenshell.guid.compress("00000000000000000000000000000001") == "0000000000000000000001"
        assert_eq!(compress(1), "0000000000000000000001");
        assert_eq!(compress(64), "0000000000000000000010");
    }

    #[test]
    fn deterministic_and_distinct() {
        let a = global_id("Church", "element/0/wall");
        assert_eq!(a, global_id("Church", "element/0/wall"));
        assert_ne!(a, global_id("Church", "element/1/wall"));
        assert_ne!(a, global_id("Chapel", "element/0/wall"));
        assert_eq!(a.len(), 22);
        assert!(expand(&a).is_some());
    }

    proptest! {
        #[test]
        fn round_trip(hi in any::<u64>(), lo in any::<u64>()) {
            let v = ((hi as u128) << 64) | lo as u128;
            prop_assert_eq!(expand(&compress(v)), Some(v));
        }
    }
}
