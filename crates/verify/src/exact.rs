//! Exact solutions the cases compare against (docs/verification.md).

use std::f64::consts::PI;

/// Plane Couette start-up (case 3): top wall at y = h set to `u` at t = 0, fluid at rest,
/// u(y, t) = U y/H + Σ_{n≥1} 2U/(nπ) (−1)ⁿ sin(nπy/H) exp(−n²π²νt/H²)   (m/s).
pub fn couette_start_up(y: f64, t: f64, u: f64, h: f64, nu: f64) -> f64 {
    let mut s = u * y / h;
    for n in 1..400 {
        let nf = n as f64;
        let decay = (-nf * nf * PI * PI * nu * t / (h * h)).exp();
        if decay < 1e-18 {
            break;
        }
        s += 2.0 * u / (nf * PI) * (-1f64).powi(n) * (nf * PI * y / h).sin() * decay;
    }
    s
}

/// Poiseuille start-up from rest under body force `g` (case 4; Morris, Fox & Zhu 1997):
/// u(y, t) = g y (H − y)/(2ν) − Σ_{n≥0} 4gH²/(νπ³(2n+1)³) sin((2n+1)πy/H) exp(−(2n+1)²π²νt/H²).
pub fn poiseuille_start_up(y: f64, t: f64, g: f64, h: f64, nu: f64) -> f64 {
    let mut s = g * y * (h - y) / (2.0 * nu);
    for n in 0..200 {
        let k = (2 * n + 1) as f64;
        let decay = (-k * k * PI * PI * nu * t / (h * h)).exp();
        if decay < 1e-18 {
            break;
        }
        s -= 4.0 * g * h * h / (nu * PI.powi(3) * k.powi(3)) * (k * PI * y / h).sin() * decay;
    }
    s
}

/// The viscosity whose Couette start-up fits the samples (y, u_x) at time `t` best: golden
/// section on the squared error, ν in [0.005, 3] × `nu_guess` (case 5).
pub fn fit_couette_viscosity(data: &[(f64, f64)], t: f64, u: f64, h: f64, nu_guess: f64) -> f64 {
    let err = |nu: f64| -> f64 {
        data.iter()
            .map(|&(y, v)| (v - couette_start_up(y, t, u, h, nu)).powi(2))
            .sum()
    };
    let (mut a, mut b) = (0.005 * nu_guess, 3.0 * nu_guess);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if err(c) < err(d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

/// Composite Simpson rule of `f` over [a, b] with `n` (even) intervals.
pub fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    (0..=n)
        .map(|i| {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * f(a + i as f64 * h)
        })
        .sum::<f64>()
        * h
        / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_meet_their_initial_and_final_states() {
        let (u, h, nu) = (0.01, 1e-4, 1e-6);
        // Couette: rest inside at t → 0, linear at t → ∞, the wall values always.
        assert!(couette_start_up(0.5 * h, 1e-9 * h * h / nu, u, h, nu).abs() < 2e-3 * u);
        assert!((couette_start_up(0.3 * h, 10.0 * h * h / nu, u, h, nu) - 0.3 * u).abs() < 1e-12);
        assert!((couette_start_up(h, 0.01 * h * h / nu, u, h, nu) - u).abs() < 1e-9);
        // Poiseuille: rest at t = 0 (to the truncation of the series), parabola at t → ∞.
        let g = 1.0;
        let peak = g * h * h / (8.0 * nu);
        assert!(poiseuille_start_up(0.5 * h, 0.0, g, h, nu).abs() < 1e-5 * peak);
        assert!((poiseuille_start_up(0.5 * h, 10.0 * h * h / nu, g, h, nu) - peak).abs() < 1e-12 * peak);
    }

    #[test]
    fn the_viscosity_fit_recovers_a_known_viscosity() {
        let (u, h, nu) = (0.01, 1e-4, 1.3e-6);
        let t = 0.1 * h * h / nu;
        let data: Vec<(f64, f64)> = (1..20)
            .map(|k| {
                let y = k as f64 * h / 20.0;
                (y, couette_start_up(y, t, u, h, nu))
            })
            .collect();
        let fit = fit_couette_viscosity(&data, t, u, h, 1e-6);
        assert!((fit / nu - 1.0).abs() < 1e-6, "{fit}");
    }

    #[test]
    fn simpson_is_exact_for_cubics_and_fourth_order_otherwise() {
        assert!((simpson(|x| x * x * x - x, 0.0, 2.0, 2) - 2.0).abs() < 1e-14);
        let e1 = (simpson(f64::exp, 0.0, 1.0, 8) - (1f64.exp() - 1.0)).abs();
        let e2 = (simpson(f64::exp, 0.0, 1.0, 16) - (1f64.exp() - 1.0)).abs();
        assert!((e1 / e2).log2() > 3.9, "{}", (e1 / e2).log2());
    }
}

/// Hasimoto's (1959) drag factor K of a simple cubic array of spheres of volume fraction
/// `phi` moving through the liquid at rest on average: F = 6πμa U / K,
/// K = 1 − 1.7601 φ^{1/3} + φ − 1.5593 φ² (to O(φ²); at φ = 2.7e-4, a sphere of 3 µm in a
/// 75 µm cube, K = 0.8868).
pub fn hasimoto_factor(phi: f64) -> f64 {
    1.0 - 1.7601 * phi.cbrt() + phi - 1.5593 * phi * phi
}

/// The regular part, at a point force of the sheet, of the flow of a square lattice (period L
/// along x and z) of point forces parallel to it in unbounded liquid, the sheet's mean flow
/// taken out: u = C F/(μ L) with C = −0.23278 (computed here by the difference of the
/// lattice sum and the integral of the in-plane Fourier transform of the Stokeslet,
/// (1/2μk)(1 − k_x²/2k²), under a factor e^{−εk}, extrapolated to ε → 0; the same method gives
/// Hasimoto's −1.7601 (4π/3)^{1/3}/(6π) for the cubic lattice).
pub const SHEET_IMAGE_COEFFICIENT: f64 = -0.23278;

/// Velocity per unit force of a sphere of radius `a` towed parallel to the walls at
/// mid-height through a channel of height `h` between no-slip walls, periodic with period `l`
/// along x and z, in liquid of viscosity `mu` (m/(N·s)):
/// 1/(6πμa) + h/(4μl²) + C/(μl). The second term is the mean flow the sheet of towed spheres
/// drives between the walls (its plane average, exact), the third the sheet's periodic images
/// ([`SHEET_IMAGE_COEFFICIENT`]); the walls' effect on the images decays as e^{−2π h/(2l)}
/// (2e-4 in the reference cell) and is left out.
pub fn towed_in_channel_mobility(mu: f64, a: f64, h: f64, l: f64) -> f64 {
    1.0 / (6.0 * std::f64::consts::PI * mu * a) + h / (4.0 * mu * l * l) + SHEET_IMAGE_COEFFICIENT / (mu * l)
}

/// The period of a full revolution of a rigid touching doublet of equal spheres in simple
/// shear at rate `gdot` under free-draining Stokes drag and torque on each sphere (no
/// hydrodynamic interaction between them): the torque balance gives
/// dφ/dt = −γ̇ (3 sin²φ + 2)/7, so γ̇T = 2 · 7π/√10 = 13.908 (Jeffery's period of the
/// doublet with the full interactions is 15.6/γ̇).
pub fn free_draining_doublet_period(gdot: f64) -> f64 {
    14.0 * std::f64::consts::PI / 10f64.sqrt() / gdot
}

/// The peak tension of that doublet, at 45° in the plane of shear: 3πμa²γ̇ (6.12πμa²γ̇ with
/// the interactions: Batchelor & Green 1972, Arp & Mason 1977), N.
pub fn free_draining_doublet_tension(mu: f64, a: f64, gdot: f64) -> f64 {
    3.0 * std::f64::consts::PI * mu * a * a * gdot
}

/// Time for two equal spheres of radius `a` pushed together along their line of centres by
/// opposite forces `f` to close their gap from `h0` to `h` under their own Stokes drags and
/// the squeeze film between them: dh/dt = −f/(3πμa + 6πμR²/h), R = a/2, so
/// t = [3πμa (h0 − h) + 6πμR² ln(h0/h)]/f (s). With the film alone (h ≪ a),
/// h = h0 exp(−f t/(6πμR²)).
pub fn pair_closing_time(mu: f64, a: f64, f: f64, h0: f64, h: f64) -> f64 {
    let r = a / 2.0;
    std::f64::consts::PI * mu * (3.0 * a * (h0 - h) + 6.0 * r * r * (h0 / h).ln()) / f
}

/// Time for a sphere of radius `a` pushed towards a plane wall by a force `f` to close its gap
/// from `h0` to `h` under its Stokes drag and the squeeze film (R = a):
/// t = [6πμa (h0 − h) + 6πμa² ln(h0/h)]/f (s).
pub fn wall_closing_time(mu: f64, a: f64, f: f64, h0: f64, h: f64) -> f64 {
    6.0 * std::f64::consts::PI * mu * a * ((h0 - h) + a * (h0 / h).ln()) / f
}

/// Smoluchowski's orthokinetic rate of collisions between `n` equal spheres of diameter `d`
/// in a volume `v` in simple shear, per unit strain: (2/3) d³ n²/v (the rate per unit volume
/// and time is (2/3) γ̇ d³ (n/v)²; 3.2 a strain for 157 primaries of 6 µm in the reference cell).
pub fn smoluchowski_collisions_per_strain(n: f64, d: f64, v: f64) -> f64 {
    2.0 / 3.0 * d.powi(3) * n * n / v
}

#[cfg(test)]
mod hydro_tests {
    use super::*;

    #[test]
    fn the_hydrodynamic_references() {
        assert!(
            (hasimoto_factor(4.0 / 3.0 * std::f64::consts::PI * (3.0f64 / 75.0).powi(3)) - 0.8868).abs()
                < 1e-4
        );
        // The free-draining period: the integral of dφ over the rate, by quadrature.
        let rate = |p: f64| (3.0 * p.sin().powi(2) + 2.0) / 7.0;
        let t = simpson(|p| 1.0 / rate(p), 0.0, 2.0 * std::f64::consts::PI, 2000);
        assert!((t - free_draining_doublet_period(1.0)).abs() < 1e-9);
        // The closing times: the film alone at small gaps.
        let (mu, a, f) = (1e-3, 3e-6, 1e-11);
        let t = pair_closing_time(mu, a, f, 0.02 * a, 0.01 * a);
        let film = 6.0 * std::f64::consts::PI * mu * (a / 2.0).powi(2) * 2f64.ln() / f;
        // The drag adds 3πμa·0.01a to the film's 6πμ(a/2)² ln 2: 2.9 %.
        assert!((t / film - 1.0 - 0.03 / 1.5 / 2f64.ln()).abs() < 1e-9);
        assert!(
            (smoluchowski_collisions_per_strain(157.0, 6e-6, 7.5e-5 * 7.5e-5 * 2e-4) - 3.155).abs() < 1e-3
        );
    }
}

/// Brenner's (1961) exact Stokes resistance of a sphere approaching a plane wall, in units of
/// 6πμa, at gap `h_over_a` = h/a: with cosh α = 1 + h/a,
/// λ = (4/3) sinh α Σ_{n≥1} n(n+1)/((2n−1)(2n+3)) [(2 sinh((2n+1)α) + (2n+1) sinh 2α) /
/// (4 sinh²((n+½)α) − (2n+1)² sinh²α) − 1] (a/h + ln(a/h)/5 + 0.971 as h → 0).
pub fn brenner_wall_factor(h_over_a: f64) -> f64 {
    let al = (1.0 + h_over_a).acosh();
    let mut sum = 0.0;
    for n in 1..2000 {
        let n = n as f64;
        let num = 2.0 * ((2.0 * n + 1.0) * al).sinh() + (2.0 * n + 1.0) * (2.0 * al).sinh();
        let den = 4.0 * ((n + 0.5) * al).sinh().powi(2) - (2.0 * n + 1.0).powi(2) * al.sinh().powi(2);
        let term = n * (n + 1.0) / ((2.0 * n - 1.0) * (2.0 * n + 3.0)) * (num / den - 1.0);
        sum += term;
        if term.abs() < 1e-16 * sum.abs() {
            break;
        }
    }
    4.0 / 3.0 * al.sinh() * sum
}

#[cfg(test)]
mod brenner_tests {
    #[test]
    fn brenner_meets_its_near_and_far_limits() {
        let b = super::brenner_wall_factor;
        assert!((b(0.01) - (100.0 + 0.2 * 100f64.ln() + 0.971)).abs() < 0.01);
        // Far from the wall: 1 + (9/8) a/l + (9/8 a/l)² …, l = a + h.
        let l: f64 = 21.0;
        assert!((b(20.0) - (1.0 + 9.0 / 8.0 / l + (9.0 / 8.0 / l).powi(2))).abs() < 2e-4);
    }
}
