//! A small stable hash of files' text: FNV-1a, 64 bits, the same on every platform and
//! version (summary.json's `scene_file_fnv1a64`, a sweep case's identity).

/// FNV-1a, 64 bits, of `bytes`: offset basis 0xcbf29ce484222325, prime 0x100000001b3.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A scene file's hash as summary.json records it (`scene_file_fnv1a64`) and as a sweep names
/// a case by it: [`fnv1a64`] of the text, 16 lower-case hex digits. One function for both, so
/// that a sweep recognises the runs of its own scenes.
pub fn scene_hash(text: &str) -> String {
    format!("{:016x}", fnv1a64(text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_gives_the_published_test_vectors() {
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
        assert_eq!(scene_hash("a"), "af63dc4c8601ec8c");
    }
}
