//! Which vector unit the pair loops may use.
//!
//! Detected at run time, once per process. `FLOC_SIMD` in the environment narrows the choice
//! (for comparisons and tests): `scalar` turns every vector path off, `avx2` leaves the AVX2
//! paths on and turns the AVX-512 ones off. Every vector path gives the scalar path's
//! neighbours in the same order and sums that agree with its sums to round-off.

/// The value of `FLOC_SIMD`, read once.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn requested() -> Option<&'static str> {
    static REQUESTED: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    REQUESTED
        .get_or_init(|| std::env::var("FLOC_SIMD").ok())
        .as_deref()
}

/// Whether the AVX-512 pair loops and neighbour builds run: on x86-64 CPUs with AVX-512F and
/// POPCNT (every CPU with the first has the second), unless `FLOC_SIMD` is `scalar` or
/// `avx2`.
pub fn avx512_enabled() -> bool {
    static ENABLED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ENABLED.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            !matches!(requested(), Some("scalar" | "avx2"))
                && std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("popcnt")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}

/// Whether the AVX2 pair loops may run where the AVX-512 ones do not: on x86-64 CPUs with
/// AVX2, FMA and POPCNT (AMD Zen 1–3 and Intel cores without AVX-512 among them), unless
/// `FLOC_SIMD` is `scalar`.
pub fn avx2_enabled() -> bool {
    static ENABLED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ENABLED.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            requested() != Some("scalar")
                && std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
                && std::arch::is_x86_feature_detected!("popcnt")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}
