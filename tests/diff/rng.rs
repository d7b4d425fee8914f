//! `rng` (gpu/src/rng.rs, shaders/lib/rng.wgsl): the shared counter-based stream, bit-exact golden vectors.
use super::*;

#[test]
fn rng_golden_vectors_on_the_gpu() {
    let Some(ctx) = gpu() else { return };
    let keys: Vec<[u32; 4]> = (0..1000u32)
        .map(|i| [i.wrapping_mul(2654435761), i, i / 7, i % 13])
        .chain([[0, 0, 0, 0], [0, 0, 1, 0], [u32::MAX; 4]])
        .collect();
    let got = stages::rng_probe(&ctx, &keys).unwrap();
    for (k, g) in keys.iter().zip(&got) {
        assert_eq!(*g, hash_u32(k[0], k[1], k[2], k[3]), "pcg4d{k:?}");
    }
    // the independent transcription's values (rng.rs GOLDEN; a 4-aligned dimension is lane 0)
    assert_eq!(got[1000], 0x0f02f829);
    assert_eq!(got[1001], 0x2eda6c9d);
}
