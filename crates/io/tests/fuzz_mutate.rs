//! The byte mutations of the parser fuzzing, shared by `crates/io/tests/fuzz.rs` and
//! `crates/sim/tests/fuzz.rs` (which includes this file by path): `FUZZ_CASES` cases per
//! target (default 48), each a seed with up to 11 edits, or arbitrary bytes.

use proptest::prelude::*;

/// The proptest configuration of every fuzz target (`FUZZ_CASES`, default 48).
pub fn config() -> ProptestConfig {
    let cases = std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(48);
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// One edit of a byte string.
#[derive(Debug, Clone)]
enum Edit {
    Replace(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    /// Copies a slice of the input to another place (repeats keys, digits, brackets).
    Splice(usize, usize, usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Replace(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Insert(i, b)),
        any::<usize>().prop_map(Edit::Delete),
        (any::<usize>(), 0usize..64, any::<usize>()).prop_map(|(a, n, b)| Edit::Splice(a, n, b)),
    ];
    prop::collection::vec(edit, 1..12)
}

fn mutate(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut v = seed.to_vec();
    for e in edits {
        let n = v.len().max(1);
        match *e {
            Edit::Replace(i, b) if !v.is_empty() => v[i % n] = b,
            Edit::Insert(i, b) => v.insert(i % (v.len() + 1), b),
            Edit::Delete(i) if !v.is_empty() => {
                v.remove(i % n);
            }
            Edit::Splice(a, len, b) if !v.is_empty() => {
                let a = a % n;
                let piece: Vec<u8> = v[a..(a + len).min(v.len())].to_vec();
                let at = b % (v.len() + 1);
                v.splice(at..at, piece);
            }
            _ => {}
        }
    }
    v
}

/// Seeds mutated, or arbitrary bytes.
pub fn inputs(seed: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        3 => edits().prop_map(move |e| mutate(&seed, &e)),
        1 => prop::collection::vec(any::<u8>(), 0..256),
    ]
}
