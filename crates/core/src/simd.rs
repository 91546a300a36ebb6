//! Which vector unit the pair loops may use.

/// Whether the AVX-512 pair loops and neighbour builds run: on x86-64 CPUs with AVX-512F and
/// POPCNT (every CPU with the first has the second; detected at run time, once per process),
/// unless the environment sets `FLOC_SIMD=scalar` (for comparisons). Every vector path gives
/// the scalar path's neighbours in the same order and sums that agree with its sums to
/// round-off.
pub fn avx512_enabled() -> bool {
    static ENABLED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ENABLED.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            std::env::var("FLOC_SIMD").as_deref() != Ok("scalar")
                && std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("popcnt")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}
