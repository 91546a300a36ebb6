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
