//! Exact integration of a velocity relaxing towards a target (the drag of [`crate::drag`]):
//!
//! ```text
//! dv/dt = (u − v)/τ,  dx/dt = v     over a step h, u constant:
//! v(h) = u + (v − u) e^{−h/τ}
//! x(h) = x + u h + (v − u) τ (1 − e^{−h/τ})
//! ```
//!
//! The velocity never overshoots u, whatever h/τ, so a drag much faster than the step needs
//! no bound on the step. Split with the contact kicks (kick h/2, relax and drift h, kick h/2),
//! a constant force f per mass held by the drag gives the exact terminal slip f τ and mean
//! velocity over the step; the velocity at the step's ends is off by (h/τ)²/12 of the slip.

use glam::DVec3;

/// The factors of a relaxation over one step: e^{−h/τ} and τ (1 − e^{−h/τ}).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Relaxation {
    /// e^{−h/τ}: the part of the slip v − u left after the step.
    pub decay: f64,
    /// τ (1 − e^{−h/τ}), s: the distance the initial slip carries the body, per unit slip.
    pub reach: f64,
}

impl Relaxation {
    /// The relaxation over a step `h` with relaxation time `tau` (s); `tau` = ∞ (no drag)
    /// gives the plain drift (decay 1, reach h).
    #[inline]
    pub fn new(h: f64, tau: f64) -> Self {
        if tau.is_infinite() {
            return Relaxation { decay: 1.0, reach: h };
        }
        let x = -h / tau;
        // 1 − e^{−h/τ} without the cancellation of a small h/τ.
        Relaxation {
            decay: x.exp(),
            reach: -tau * x.exp_m1(),
        }
    }

    /// The velocity after the step, u + (v − u) e^{−h/τ}.
    #[inline]
    pub fn velocity(&self, v: DVec3, target: DVec3) -> DVec3 {
        target + (v - target) * self.decay
    }

    /// The displacement over the step (`h` its length, s): u h + (v − u) τ (1 − e^{−h/τ}).
    #[inline]
    pub fn displacement(&self, v: DVec3, target: DVec3, h: f64) -> DVec3 {
        target * h + (v - target) * self.reach
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exact_solution_and_its_limits() {
        let (h, tau) = (1e-7, 2e-6);
        let r = Relaxation::new(h, tau);
        let (v, u) = (DVec3::new(1e-3, 0.0, 0.0), DVec3::new(0.0, 2e-4, 0.0));
        let v1 = r.velocity(v, u);
        let want = u + (v - u) * (-h / tau).exp();
        assert!((v1 - want).length() < 1e-18);
        // x(h) by the integral of v(t), from a fine trapezoid (its error ~ (h/nτ)²/12).
        let n = 10_000;
        let mut x = DVec3::ZERO;
        for k in 0..n {
            let (t0, t1) = (k as f64 * h / n as f64, (k + 1) as f64 * h / n as f64);
            let vt = |t: f64| u + (v - u) * (-t / tau).exp();
            x += (vt(t0) + vt(t1)) * (0.5 * (t1 - t0));
        }
        assert!((r.displacement(v, u, h) - x).length() < 1e-10 * x.length());
        // Composes: two half steps are one step.
        let half = Relaxation::new(0.5 * h, tau);
        let v_half = half.velocity(v, u);
        let x2 = half.displacement(v, u, 0.5 * h) + half.displacement(v_half, u, 0.5 * h);
        assert!((half.velocity(v_half, u) - v1).length() < 1e-18);
        assert!((x2 - r.displacement(v, u, h)).length() < 1e-12 * x.length());
        // A step far beyond τ lands on the target and never overshoots it.
        let long = Relaxation::new(1.0, tau);
        assert_eq!(long.velocity(v, u), u);
        // No drag: a drift.
        let none = Relaxation::new(h, f64::INFINITY);
        assert_eq!((none.velocity(v, u), none.displacement(v, u, h)), (v, v * h));
    }

    #[test]
    fn a_held_force_meets_the_terminal_slip_in_the_split_step() {
        // kick h/2, relax h, kick h/2 with a constant force per mass f: the slip at the
        // step's end tends to f τ (h/2τ) coth(h/2τ), its mean over the step to f τ exactly.
        let (h, tau, f) = (2e-7, 2e-6, 3.0);
        let r = Relaxation::new(h, tau);
        let (mut v, u) = (DVec3::ZERO, DVec3::ZERO);
        let mut mean = DVec3::ZERO;
        for _ in 0..2000 {
            v.x += f * h / 2.0;
            mean = r.displacement(v, u, h) / h;
            v = r.velocity(v, u);
            v.x += f * h / 2.0;
        }
        let x = h / (2.0 * tau);
        assert!((v.x / (f * tau) - x / x.tanh()).abs() < 1e-12);
        assert!((mean.x / (f * tau) - 1.0).abs() < 1e-12);
    }
}
