//! Content hashes (BLAKE3, hex) of files, bytes and canonical JSON.

use std::io::Read;
use std::path::Path;

pub fn bytes(b: &[u8]) -> String {
    blake3::hash(b).to_hex().to_string()
}

pub fn file(path: &Path) -> std::io::Result<String> {
    let mut f = std::fs::File::open(path)?;
    let mut h = blake3::Hasher::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().to_hex().to_string())
}

/// Hash of a JSON value in canonical form (object keys sorted; serde_json's map is ordered
/// by key unless `preserve_order` is on, which this workspace does not enable).
pub fn json(v: &serde_json::Value) -> String {
    bytes(serde_json::to_string(v).expect("json serialises").as_bytes())
}

/// Hash of several labelled parts, order-sensitive.
pub fn parts<'a>(items: impl IntoIterator<Item = (&'a str, &'a str)>) -> String {
    let mut h = blake3::Hasher::new();
    for (k, v) in items {
        h.update(&(k.len() as u64).to_le_bytes());
        h.update(k.as_bytes());
        h.update(&(v.len() as u64).to_le_bytes());
        h.update(v.as_bytes());
    }
    h.finalize().to_hex().to_string()
}
