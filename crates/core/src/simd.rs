//! Which vector unit the pair loops may use.
//!
//! Detected at run time, once per process. `FLOC_SIMD` in the environment narrows the choice
//! (for comparisons and tests): `scalar` turns every vector path off, `avx2` leaves the AVX2
//! paths on and turns the AVX-512 ones off. Every vector path gives the scalar path's
//! neighbours in the same order and sums that agree with its sums to round-off.

/// The value of `FLOC_SIMD`, read once.
fn requested() -> Option<&'static str> {
    static REQUESTED: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    REQUESTED
        .get_or_init(|| std::env::var("FLOC_SIMD").ok())
        .as_deref()
}

/// Whether this CPU has what `unit`'s loops need, whatever `FLOC_SIMD` says: AVX-512F and
/// POPCNT (every CPU with the first has the second); AVX2, FMA and POPCNT.
fn cpu_has(unit: Unit) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        match unit {
            Unit::Scalar => true,
            Unit::Avx2 => has!("avx2") && has!("fma") && has!("popcnt"),
            Unit::Avx512 => has!("avx512f") && has!("popcnt"),
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        unit == Unit::Scalar
    }
}

/// Whether the AVX-512 pair loops and neighbour builds run: where the CPU has them, unless
/// `FLOC_SIMD` is `scalar` or `avx2`.
pub fn avx512_enabled() -> bool {
    static ENABLED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ENABLED.get_or_init(|| !matches!(requested(), Some("scalar" | "avx2")) && cpu_has(Unit::Avx512))
}

/// Whether the AVX2 pair loops may run where the AVX-512 ones do not: on x86-64 CPUs with
/// AVX2, FMA and POPCNT (AMD Zen 1–3 and Intel cores without AVX-512 among them), unless
/// `FLOC_SIMD` is `scalar`.
pub fn avx2_enabled() -> bool {
    static ENABLED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ENABLED.get_or_init(|| requested() != Some("scalar") && cpu_has(Unit::Avx2))
}

/// The vector units this CPU has, widest first, whatever `FLOC_SIMD` says: for the tests
/// that compare each with the scalar loops.
pub fn units_of_this_cpu() -> Vec<Unit> {
    [Unit::Avx512, Unit::Avx2]
        .into_iter()
        .filter(|&u| cpu_has(u))
        .collect()
}

/// A vector unit the pair loops can run in (a `u8` where it is a const parameter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// The scalar loops.
    Scalar,
    /// AVX2 lanes of four doubles (with FMA and POPCNT).
    Avx2,
    /// AVX-512 lanes of eight doubles.
    Avx512,
}

impl Unit {
    /// The widest unit of this CPU that [`avx512_enabled`] and [`avx2_enabled`] allow.
    pub fn of_this_cpu() -> Unit {
        if avx512_enabled() {
            Unit::Avx512
        } else if avx2_enabled() {
            Unit::Avx2
        } else {
            Unit::Scalar
        }
    }

    /// `avx512`, `avx2` or `scalar`.
    pub fn name(self) -> &'static str {
        match self {
            Unit::Scalar => "scalar",
            Unit::Avx2 => "avx2",
            Unit::Avx512 => "avx512",
        }
    }
}

/// The name of the widest vector unit the pair loops use on this CPU, as `summary.json`
/// reports it: the wall time depends on it, the results only to round-off.
pub fn unit_name() -> &'static str {
    Unit::of_this_cpu().name()
}

/// For each 4-bit mask of lanes, the `_mm256_permutevar8x32` indices that move the 32-bit
/// pieces of the kept lanes (`width` pieces a lane) to the front, in lane order: AVX2 has no
/// compress instruction, so its lanes are compressed by a permutation looked up from their
/// mask.
const fn compress_table(width: usize) -> [[i32; 8]; 16] {
    let mut table = [[0i32; 8]; 16];
    let mut mask = 0;
    while mask < 16 {
        let (mut kept, mut lane) = (0, 0);
        while lane < 4 {
            if mask & (1 << lane) != 0 {
                let mut w = 0;
                while w < width {
                    table[mask][kept * width + w] = (lane * width + w) as i32;
                    w += 1;
                }
                kept += 1;
            }
            lane += 1;
        }
        mask += 1;
    }
    table
}

/// The lane-compress permutations of four doubles (two 32-bit pieces a lane), by lane mask:
/// `compress_table(2)`.
pub static COMPRESS_4_F64: [[i32; 8]; 16] = compress_table(2);

/// The lane-compress permutations of four 32-bit integers, by lane mask: `compress_table(1)`.
pub static COMPRESS_4_U32: [[i32; 8]; 16] = compress_table(1);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compress_tables_move_the_kept_lanes_to_the_front_in_order() {
        for mask in 0..16usize {
            let kept: Vec<i32> = (0..4).filter(|l| mask & (1 << l) != 0).collect();
            for (k, &l) in kept.iter().enumerate() {
                assert_eq!(COMPRESS_4_U32[mask][k], l);
                assert_eq!(COMPRESS_4_F64[mask][2 * k..2 * k + 2], [2 * l, 2 * l + 1]);
            }
        }
    }
}
