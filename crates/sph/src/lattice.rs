//! The density a kernel sum gives a fluid lattice once plane shear has slid its layers.
//!
//! floc starts the fluid on a rectangular lattice. Plane shear slides each layer along x
//! past its neighbours, so after a few strains the layers sit at every registry, and the
//! kernel sum Σ_j m_j W(r_ij), which the continuity density follows, differs from that of the
//! aligned lattice by a fixed fraction: a shift of the mean fluid density that no flow causes
//! and no pressure restores. Measured: the reference cell's mean density settles about
//! 1.7e-3 below ρ0 in slow shear (Lucy, h/Δx = 2.34), as this sum predicts.

use crate::kernel::Kernel;

/// Relative change of the kernel sum of a particle of a lattice with spacings `spacing` (m)
/// when every layer normal to y is slid along x by an independent offset, averaged over the
/// offsets, against the aligned lattice: ⟨Σ W⟩_sheared / Σ W_aligned − 1 (dimensionless).
/// The average takes 256 sets of offsets from a fixed low-discrepancy sequence, so the result
/// is deterministic.
pub fn sheared_lattice_density_offset<K: Kernel>(kernel: &K, spacing: [f64; 3]) -> f64 {
    let h = kernel.support();
    let [dx, dy, dz] = spacing;
    let (nx, ny, nz) = (
        (h / dx).ceil() as i64 + 1,
        (h / dy).ceil() as i64,
        (h / dz).ceil() as i64,
    );
    let sum = |shift: &dyn Fn(i64) -> f64| -> f64 {
        let mut s = 0.0;
        for k in -ny..=ny {
            let (y, off) = (k as f64 * dy, shift(k));
            for l in -nz..=nz {
                let z = l as f64 * dz;
                for i in -nx..=nx {
                    let x = i as f64 * dx + off;
                    s += kernel.value((x * x + y * y + z * z).sqrt());
                }
            }
        }
        s
    };
    let aligned = sum(&|_| 0.0);
    // Offsets of layer k in sample n: the fractional part of (n + 1) α_k with α_k the
    // fractional parts of square roots of primes (a Weyl sequence per layer).
    const SAMPLES: usize = 256;
    let primes = [
        2.0_f64, 3.0, 5.0, 7.0, 11.0, 13.0, 17.0, 19.0, 23.0, 29.0, 31.0, 37.0,
    ];
    let mut mean = 0.0;
    for n in 0..SAMPLES {
        let shift = |k: i64| -> f64 {
            if k == 0 {
                return 0.0;
            }
            let a = primes[(k + ny) as usize % primes.len()].sqrt().fract();
            ((n as f64 + 1.0) * a + 0.37 * k as f64).fract() * dx
        };
        mean += sum(&shift);
    }
    mean / SAMPLES as f64 / aligned - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::Lucy;

    #[test]
    fn a_sheared_reference_lattice_sums_to_less_than_the_aligned_one() {
        // The reference cell: Lucy, h = 2.6e-5 m, spacings (1.0714, 1.1111, 1.0714)e-5 m. A
        // brute-force average over 2 000 random registries gave −1.71e-3 (standard deviation
        // of one registry 0.85e-3, so 4e-5 for the mean); the quasi-random 256 must agree
        // within 1e-4.
        let offset = sheared_lattice_density_offset(&Lucy::new(2.6e-5), [1.0714e-5, 1.1111e-5, 1.0714e-5]);
        assert!((offset + 1.71e-3).abs() < 1e-4, "{offset}");
        // A finer lattice (h/Δx = 4) is smoother: a smaller offset (1.0e-4).
        let fine = sheared_lattice_density_offset(&Lucy::new(2.6e-5), [6.5e-6; 3]);
        assert!(fine.abs() < 0.5 * offset.abs(), "{fine} against {offset}");
    }
}
