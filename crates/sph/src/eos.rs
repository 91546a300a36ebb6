//! Tait equation of state (model §3), exponent 7.
//!
//! ```text
//! p = (c0² ρ0 / 7) [ (ρ/ρ0)⁷ − 1 ]          c = c0 (ρ/ρ0)³  (local sound speed, √(dp/dρ))
//! ```
//! ρ, ρ0 in kg/m³, c0 in m/s, p in Pa.

/// Tait pressure (Pa).
#[inline]
pub fn tait_pressure(rho: f64, rho0: f64, c0: f64) -> f64 {
    let x = rho / rho0;
    let x2 = x * x;
    let x7 = x2 * x2 * x2 * x;
    c0 * c0 * rho0 / 7.0 * (x7 - 1.0)
}

/// Local sound speed √(dp/dρ) = c0 (ρ/ρ0)³ (m/s).
#[inline]
pub fn tait_sound_speed(rho: f64, rho0: f64, c0: f64) -> f64 {
    let x = rho / rho0;
    c0 * x * x * x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pressure_vanishes_at_rest_density_and_its_slope_is_c_squared() {
        assert_eq!(tait_pressure(1000.0, 1000.0, 1.0), 0.0);
        for rho in [900.0, 1000.0, 1100.0] {
            let h = 1e-4;
            let slope =
                (tait_pressure(rho + h, 1000.0, 2.0) - tait_pressure(rho - h, 1000.0, 2.0)) / (2.0 * h);
            let c = tait_sound_speed(rho, 1000.0, 2.0);
            assert!((slope - c * c).abs() < 1e-6 * c * c, "{slope} vs {}", c * c);
        }
    }
}
