//! Stokes drag and torque on a sphere of radius a in a locally linear flow (model §5b).
//!
//! ```text
//! F = 6πμa (u − v)            u the liquid's velocity at the centre, v the sphere's
//! T = 8πμa³ (ω/2 − Ω)         ω = ∇ × u the liquid's vorticity there, Ω the sphere's spin
//! ```
//!
//! Both hold in Stokes flow, at particle Reynolds numbers γ̇a²/ν ≪ 1 (≤ 0.034 on the
//! reference study's grid). In a linear flow u = u0 + G·r the Faxén corrections (a²/6) ∇²u
//! vanish, and the strain part of G exerts no net force or torque on an isolated sphere (it
//! gives a stresslet, which the liquid's own viscosity carries at the scale it resolves).

use glam::DVec3;
use std::f64::consts::PI;

/// Translational Stokes resistance ζ = 6πμa, N·s/m (`viscosity` μ in Pa·s, `radius` a in m).
#[inline]
pub fn stokes_drag_coefficient(viscosity: f64, radius: f64) -> f64 {
    6.0 * PI * viscosity * radius
}

/// Rotational Stokes resistance ζ_r = 8πμa³, N·m·s.
#[inline]
pub fn stokes_rotational_coefficient(viscosity: f64, radius: f64) -> f64 {
    8.0 * PI * viscosity * radius.powi(3)
}

/// Drag F = 6πμa (u − v) on a sphere moving at `velocity` v in liquid moving at
/// `liquid_velocity` u at its centre, N.
#[inline]
pub fn stokes_drag(viscosity: f64, radius: f64, liquid_velocity: DVec3, velocity: DVec3) -> DVec3 {
    stokes_drag_coefficient(viscosity, radius) * (liquid_velocity - velocity)
}

/// Torque T = 8πμa³ (ω/2 − Ω) on a sphere spinning at `spin` Ω in liquid of `vorticity` ω at
/// its centre, N·m.
#[inline]
pub fn stokes_torque(viscosity: f64, radius: f64, vorticity: DVec3, spin: DVec3) -> DVec3 {
    stokes_rotational_coefficient(viscosity, radius) * (0.5 * vorticity - spin)
}

/// Time τ = m/(6πμa) in which drag relaxes the velocity of a sphere of mass m towards the
/// liquid's, s (2 µs for a 6 µm primary of 1 000 kg/m³ in water: τ = 2ρp a²/(9μ)).
#[inline]
pub fn stokes_relaxation_time(mass: f64, viscosity: f64, radius: f64) -> f64 {
    mass / stokes_drag_coefficient(viscosity, radius)
}

/// Time I/(8πμa³) in which the torque relaxes the spin towards ω/2, s (for a solid sphere,
/// I = (2/5) m a², it is 0.3 of [`stokes_relaxation_time`]).
#[inline]
pub fn stokes_spin_relaxation_time(inertia: f64, viscosity: f64, radius: f64) -> f64 {
    inertia / stokes_rotational_coefficient(viscosity, radius)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drag_opposes_the_slip_and_torque_drives_the_spin_to_half_the_vorticity() {
        let (mu, a) = (1e-3, 3e-6);
        let f = stokes_drag(mu, a, DVec3::new(1e-3, 0.0, 0.0), DVec3::ZERO);
        assert!((f.x - 6.0 * PI * mu * a * 1e-3).abs() < 1e-24 && f.y == 0.0);
        // Simple shear u = γ̇ y x̂: ω = −γ̇ ẑ; a sphere spinning at −γ̇/2 feels no torque.
        let gdot = 375.0;
        let w = DVec3::new(0.0, 0.0, -gdot);
        assert_eq!(stokes_torque(mu, a, w, 0.5 * w), DVec3::ZERO);
        let held = stokes_torque(mu, a, w, DVec3::ZERO);
        assert!((held.z + 8.0 * PI * mu * a.powi(3) * gdot / 2.0).abs() < 1e-30);
    }

    #[test]
    fn the_relaxation_times_of_a_primary() {
        let (mu, a, rho): (f64, f64, f64) = (1e-3, 3e-6, 1000.0);
        let m = rho * 4.0 / 3.0 * PI * a.powi(3);
        let tau = stokes_relaxation_time(m, mu, a);
        assert!((tau - 2.0 * rho * a * a / (9.0 * mu)).abs() < 1e-18);
        let tau_r = stokes_spin_relaxation_time(0.4 * m * a * a, mu, a);
        assert!((tau_r / tau - 0.3).abs() < 1e-12);
    }
}
