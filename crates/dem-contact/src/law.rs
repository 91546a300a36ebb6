//! The contact law of a pair type: normal model with hysteresis, viscoelastic damping,
//! Mindlin tangential friction with history, optional rolling resistance (model §4).
//!
//! Notation: R = R_i R_j/(R_i + R_j), m = m_i m_j/(m_i + m_j), δ = R_i + R_j − |r_ij|,
//! n = r_ij/|r_ij| (from i to j), E and G effective moduli (Pa), γ surface energy (J/m²).
//!
//! - normal damping  F_damp = −η_n v_n,  η_n = η_n0 · a · m   (η_n0 in 1/(m·s))
//! - tangential      F_t = −min(μ_t F_n0, |−k_t a ξ + F_t,damp|) t,  F_t,damp = −η_t v_t, η_t = η_n,
//!   F_n0 = |F_ne + 2 F_pull-off|; on slip ξ is rescaled so that the spring force k_t a |ξ|
//!   equals the cap. ξ accumulates v_t dt over the contact and is rotated into the current
//!   contact plane (its length kept) before each increment.
//! - rolling (optional)  M = −μ_r F_n0 R ω_roll/|ω_roll|, ω_roll the rolling part of ω_i − ω_j.
//! - torques use the lever from each centre to the contact plane (the radical plane of the two
//!   spheres, l_i + l_j = |r_ij|), so a pair conserves angular momentum exactly.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use std::f64::consts::PI;

use floc_core::scene::AdhesionModel;

use crate::dmt::{dmt_force, dmt_pull_off_force, dmt_zero_force_overlap};
use crate::hertz::{hertz_contact_radius, hertz_contact_time, hertz_force};
use crate::history::ContactState;
use crate::jkr::{
    jkr_critical_overlap, jkr_force_from_radius, jkr_force_from_scaled_root, jkr_length, jkr_pull_off_force,
    jkr_scaled_radius, jkr_scaled_root_from, jkr_zero_force_radius,
};
use crate::jkr_table::jkr_scaled_root_tabled;

/// Normal contact model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NormalModel {
    /// Hertz, no adhesion.
    Hertz,
    /// Hertz + DMT adhesion.
    Dmt,
    /// JKR with hysteresis.
    Jkr,
}

impl From<AdhesionModel> for NormalModel {
    /// The normal law a scene's `solids.adhesion` names.
    fn from(m: AdhesionModel) -> Self {
        match m {
            AdhesionModel::Hertz => NormalModel::Hertz,
            AdhesionModel::Dmt => NormalModel::Dmt,
            AdhesionModel::Jkr => NormalModel::Jkr,
        }
    }
}

/// Effective modulus E = [(1 − ν_i²)/E_i + (1 − ν_j²)/E_j]⁻¹ (Pa).
pub fn effective_modulus(e_i: f64, nu_i: f64, e_j: f64, nu_j: f64) -> f64 {
    1.0 / ((1.0 - nu_i * nu_i) / e_i + (1.0 - nu_j * nu_j) / e_j)
}

/// Effective shear modulus G = [2(2 − ν_i)(1 + ν_i)/E_i + 2(2 − ν_j)(1 + ν_j)/E_j]⁻¹ (Pa),
/// so that Mindlin's tangential stiffness is 8 G a.
pub fn effective_shear_modulus(e_i: f64, nu_i: f64, e_j: f64, nu_j: f64) -> f64 {
    1.0 / (2.0 * (2.0 - nu_i) * (1.0 + nu_i) / e_i + 2.0 * (2.0 - nu_j) * (1.0 + nu_j) / e_j)
}

/// Parameters of one contact type (solid–solid, or solid–wall).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactLaw {
    /// Normal model.
    pub model: NormalModel,
    /// Effective Young's modulus E, Pa.
    pub e_eff: f64,
    /// Surface energy γ, J/m² (ignored by Hertz).
    pub gamma: f64,
    /// Viscoelastic damping η_n0, 1/(m·s).
    pub damping: f64,
    /// Coulomb friction μ_t.
    pub friction: f64,
    /// Tangential stiffness k_t of F = −k_t a ξ, Pa (Mindlin: 8 G_eff).
    pub tangential_stiffness: f64,
    /// Rolling-resistance coefficient μ_r (0 = off).
    pub rolling_friction: f64,
    /// JKR scales precomputed for one effective radius (a monodisperse run): saves two cube
    /// roots per contact. `None`, or a radius other than the pair's, computes them per pair.
    pub jkr_reference: Option<JkrScale>,
}

/// JKR length ℓ and critical overlap δ_c for one effective radius.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JkrScale {
    /// Effective radius R, m.
    pub r_eff: f64,
    /// ℓ = (πγR²/E)^{1/3}, m.
    pub length: f64,
    /// δ_c, m.
    pub critical_overlap: f64,
    /// 1/ℓ, 1/m.
    pub inverse_length: f64,
    /// R/ℓ², the scaled overlap Δ per overlap δ, 1/m.
    pub scaled_overlap: f64,
}

impl JkrScale {
    /// The scales of a law at effective radius `r_eff`.
    pub fn new(e_eff: f64, r_eff: f64, gamma: f64) -> Self {
        let length = jkr_length(e_eff, r_eff, gamma);
        Self {
            r_eff,
            length,
            critical_overlap: jkr_critical_overlap(e_eff, r_eff, gamma),
            inverse_length: 1.0 / length,
            scaled_overlap: r_eff / (length * length),
        }
    }
}

/// The elastic normal part of a contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalContact {
    /// Elastic normal force F_ne, N (repulsion positive).
    pub force: f64,
    /// Contact radius a, m.
    pub contact_radius: f64,
    /// Newton steps the JKR contact radius took from the previous one, beyond the table (0
    /// from the table, the closed form or another law): the DEM's cost counters sum them.
    pub root_steps: u32,
}

/// What a pair exerts, for particle i (particle j receives −`force`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairForces {
    /// Force on i, N.
    pub force: DVec3,
    /// Torque on i, N·m.
    pub torque_i: DVec3,
    /// Torque on j, N·m.
    pub torque_j: DVec3,
    /// Elastic normal force, N (repulsion positive).
    pub normal_force: f64,
    /// Contact radius, m.
    pub contact_radius: f64,
    /// Newton steps of the JKR contact radius ([`NormalContact::root_steps`]).
    pub root_steps: u32,
}

/// Kinematics of one body at a contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    /// Velocity, m/s.
    pub velocity: DVec3,
    /// Angular velocity, rad/s.
    pub angular_velocity: DVec3,
    /// Radius, m (`f64::INFINITY` for a wall plane).
    pub radius: f64,
    /// Mass, kg (`f64::INFINITY` for a wall).
    pub mass: f64,
}

/// What a pair's contact law needs of the two bodies' radii and masses: computed per pair by
/// [`ContactLaw::pair_constants`], or once for a run whose primaries are all alike.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairConstants {
    /// R_i + R_j, m.
    pub radius_sum: f64,
    /// R_i² and R_j², m² (the levers to the radical plane).
    pub radius_squares: (f64, f64),
    /// Effective radius R = R_i R_j/(R_i + R_j), m.
    pub r_eff: f64,
    /// Effective mass m = m_i m_j/(m_i + m_j), kg.
    pub m_eff: f64,
    /// Pull-off force at R, N ([`ContactLaw::pull_off_force`]).
    pub pull_off: f64,
    /// The JKR scales at R (`None` for Hertz, DMT and γ = 0).
    pub jkr: Option<JkrScale>,
}

impl ContactLaw {
    /// The constants of a pair of radii `r_i`, `r_j` (m) and masses `m_i`, `m_j` (kg).
    pub fn pair_constants(&self, (r_i, m_i): (f64, f64), (r_j, m_j): (f64, f64)) -> PairConstants {
        let r_eff = harmonic(r_i, r_j);
        PairConstants {
            radius_sum: r_i + r_j,
            radius_squares: (r_i * r_i, r_j * r_j),
            r_eff,
            m_eff: harmonic(m_i, m_j),
            pull_off: self.pull_off_force(r_eff),
            jkr: (self.model == NormalModel::Jkr && self.gamma > 0.0).then(|| self.jkr_scale(r_eff)),
        }
    }

    /// The JKR scales at effective radius `r_eff`: the precomputed ones where they are for it.
    #[inline]
    fn jkr_scale(&self, r_eff: f64) -> JkrScale {
        match self.jkr_reference {
            Some(s) if s.r_eff == r_eff => s,
            _ => JkrScale::new(self.e_eff, r_eff, self.gamma),
        }
    }

    /// Pull-off force magnitude at effective radius `r` (N): 0, 4πγR or 3πγR.
    pub fn pull_off_force(&self, r_eff: f64) -> f64 {
        match self.model {
            NormalModel::Hertz => 0.0,
            NormalModel::Dmt => dmt_pull_off_force(self.gamma, r_eff),
            NormalModel::Jkr => jkr_pull_off_force(self.gamma, r_eff),
        }
    }

    /// Contact radius a0 (m) at which the elastic normal force vanishes, at effective radius
    /// `r_eff` (m): JKR a0 = (9πγR²/E)^{1/3}, DMT a0 = √(R δ0) with δ0 = (3πγ√R/E)^{2/3},
    /// Hertz 0.
    pub fn zero_force_radius(&self, r_eff: f64) -> f64 {
        match self.model {
            NormalModel::Hertz => 0.0,
            NormalModel::Jkr => jkr_zero_force_radius(self.e_eff, r_eff, self.gamma),
            NormalModel::Dmt => {
                hertz_contact_radius(r_eff, dmt_zero_force_overlap(self.e_eff, r_eff, self.gamma))
            }
        }
    }

    /// Duration of a contact (s) of a pair of effective radius `r_eff` (m) and mass `m_eff`
    /// (kg) meeting at speed `v` (m/s), which the DEM step must resolve (model §6): the
    /// Hertz impact duration t_c = 2.868 (m²/(R E² v))^{1/5} or, with adhesion, the half
    /// period π√(m/k) of the normal stiffness k = 2 E a0 at the zero-force contact radius
    /// a0 ([`zero_force_radius`](Self::zero_force_radius)), whichever is shorter. An
    /// adhesive pair at rest in contact oscillates about a0, however slowly it met.
    pub fn contact_time(&self, r_eff: f64, m_eff: f64, v: f64) -> f64 {
        let hertz = hertz_contact_time(m_eff, r_eff, self.e_eff, v);
        let a0 = self.zero_force_radius(r_eff);
        if a0 <= 0.0 {
            return hertz;
        }
        let k = 2.0 * self.e_eff * a0;
        hertz.min(PI * (m_eff / k).sqrt())
    }

    /// Largest separation beyond touching at which a contact can persist (m): −δ_c for JKR,
    /// 0 otherwise. Neighbour cutoffs must reach R_i + R_j + this.
    pub fn reach(&self, r_eff: f64) -> f64 {
        match self.model {
            NormalModel::Jkr if self.gamma > 0.0 => -jkr_critical_overlap(self.e_eff, r_eff, self.gamma),
            _ => 0.0,
        }
    }

    /// Elastic normal contact at overlap `delta`, given whether the pair was touching; `None`
    /// when there is no contact (then the pair's history is to be cleared).
    #[inline]
    pub fn normal_contact(&self, r_eff: f64, delta: f64, touching: bool) -> Option<NormalContact> {
        match self.model {
            NormalModel::Hertz => (delta > 0.0).then(|| NormalContact {
                force: hertz_force(self.e_eff, r_eff, delta),
                contact_radius: hertz_contact_radius(r_eff, delta),
                root_steps: 0,
            }),
            NormalModel::Dmt => (delta >= 0.0).then(|| NormalContact {
                force: dmt_force(self.e_eff, r_eff, self.gamma, delta),
                contact_radius: hertz_contact_radius(r_eff, delta),
                root_steps: 0,
            }),
            NormalModel::Jkr => {
                if self.gamma <= 0.0 {
                    return (delta > 0.0).then(|| NormalContact {
                        force: hertz_force(self.e_eff, r_eff, delta),
                        contact_radius: hertz_contact_radius(r_eff, delta),
                        root_steps: 0,
                    });
                }
                let scale = self.jkr_scale(r_eff);
                let holds = if touching {
                    delta >= scale.critical_overlap
                } else {
                    delta >= 0.0
                };
                holds.then(|| {
                    let l = scale.length;
                    let a = l * jkr_scaled_radius(delta * r_eff / (l * l));
                    NormalContact {
                        force: jkr_force_from_radius(self.e_eff, r_eff, self.gamma, a),
                        contact_radius: a,
                        root_steps: 0,
                    }
                })
            }
        }
    }

    /// [`normal_contact`](Self::normal_contact) for a pair with history, as the stepper calls
    /// it: the JKR contact radius comes from the universal table
    /// ([`jkr_scaled_root_tabled`]: no root, no division); beyond it by Newton's method from
    /// the previous radius (`state.contact_radius`), and the closed form is the fallback.
    #[inline(always)]
    pub fn normal_contact_from(&self, r_eff: f64, delta: f64, state: &ContactState) -> Option<NormalContact> {
        if self.model != NormalModel::Jkr || self.gamma <= 0.0 {
            return self.normal_contact(r_eff, delta, state.touching);
        }
        self.jkr_contact_from(self.jkr_scale(r_eff), r_eff, delta, state)
    }

    /// [`normal_contact_from`](Self::normal_contact_from) of a JKR law with γ > 0, its
    /// scales at R given.
    #[inline(always)]
    fn jkr_contact_from(
        &self,
        scale: JkrScale,
        r_eff: f64,
        delta: f64,
        state: &ContactState,
    ) -> Option<NormalContact> {
        let holds = if state.touching {
            delta >= scale.critical_overlap
        } else {
            delta >= 0.0
        };
        if !holds {
            return None;
        }
        // Scaled: Δ = δ R/ℓ², A = a/ℓ = s², and the force in s (no root, no division).
        let d = delta * scale.scaled_overlap;
        let (s, root_steps) = match jkr_scaled_root_tabled(d) {
            Some(s) => (s, 0),
            None => {
                let from_previous = (state.touching && state.contact_radius > 0.0)
                    .then(|| jkr_scaled_root_from(d, state.contact_radius * scale.inverse_length))
                    .flatten();
                from_previous.unwrap_or_else(|| (jkr_scaled_radius(d).sqrt(), 0))
            }
        };
        Some(NormalContact {
            force: jkr_force_from_scaled_root(self.gamma, r_eff, s),
            contact_radius: scale.length * (s * s),
            root_steps,
        })
    }

    /// Full contact of bodies i and j with `r_ij = x_j − x_i` (minimum image), over a step
    /// `dt` (s) that advances the tangential history in `state`. Returns zero forces and
    /// clears `state` when the pair is not in contact.
    #[inline(always)]
    pub fn pair_forces(
        &self,
        state: &mut ContactState,
        r_ij: DVec3,
        bi: &Body,
        bj: &Body,
        dt: f64,
    ) -> PairForces {
        let c = self.pair_constants((bi.radius, bi.mass), (bj.radius, bj.mass));
        self.pair_forces_with(&c, state, r_ij, bi, bj, dt)
    }

    /// [`pair_forces`](Self::pair_forces) with the pair's constants `c` given (the bodies'
    /// radii and masses are read from them only).
    #[inline(always)]
    pub fn pair_forces_with(
        &self,
        c: &PairConstants,
        state: &mut ContactState,
        r_ij: DVec3,
        bi: &Body,
        bj: &Body,
        dt: f64,
    ) -> PairForces {
        let r = r_ij.length();
        let delta = c.radius_sum - r;
        let r_eff = c.r_eff;
        let contact = match c.jkr {
            Some(scale) => self.jkr_contact_from(scale, r_eff, delta, state),
            None => self.normal_contact(r_eff, delta, state.touching),
        };
        let Some(normal) = contact else {
            *state = ContactState::default();
            return PairForces::default();
        };
        state.touching = true;
        state.contact_radius = normal.contact_radius;
        let inv_r = 1.0 / r;
        let n = r_ij * inv_r;
        // Levers to the radical plane (for a wall, j is infinite: the plane itself).
        let (ri2, rj2) = c.radius_squares;
        let l_i = if rj2.is_finite() {
            (r * r + ri2 - rj2) * (0.5 * inv_r)
        } else {
            r
        };
        let l_j = if rj2.is_finite() { r - l_i } else { 0.0 };
        self.forces_at(
            state,
            normal,
            n,
            (l_i, l_j),
            (r_eff, c.m_eff, c.pull_off),
            bi,
            bj,
            dt,
        )
    }

    /// Contact forces given the geometry (unit normal `n` from i to j, levers `l_i`, `l_j`)
    /// and the pair's effective radius (m), effective mass (kg) and pull-off force (N).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn forces_at(
        &self,
        state: &mut ContactState,
        normal: NormalContact,
        n: DVec3,
        (l_i, l_j): (f64, f64),
        (r_eff, m_eff, pull_off): (f64, f64, f64),
        bi: &Body,
        bj: &Body,
        dt: f64,
    ) -> PairForces {
        let a = normal.contact_radius;
        let v_rel =
            bi.velocity - bj.velocity + (bi.angular_velocity * l_i + bj.angular_velocity * l_j).cross(n);
        let v_n = v_rel.dot(n);
        let eta = self.damping * a * m_eff;
        let mut force = -(normal.force + eta * v_n) * n;

        // Mindlin tangential spring with history.
        let v_t = v_rel - v_n * n;
        let mut xi = state.xi;
        let len2 = xi.length_squared();
        if len2 > 0.0 {
            // Rotate into the plane keeping the length: one square root, of the length ratio.
            let in_plane = xi - xi.dot(n) * n;
            let l2 = in_plane.length_squared();
            xi = if l2 > 0.0 {
                in_plane * (len2 / l2).sqrt()
            } else {
                DVec3::ZERO
            };
        }
        xi += v_t * dt;
        let k = self.tangential_stiffness * a;
        let trial = -k * xi - eta * v_t;
        let f_n0 = (normal.force + 2.0 * pull_off).abs();
        let cap = self.friction * f_n0;
        let t_mag2 = trial.length_squared();
        let f_t = if t_mag2 > cap * cap {
            let f = trial * (cap / t_mag2.sqrt());
            xi = if k > 0.0 { -f / k } else { DVec3::ZERO };
            f
        } else {
            trial
        };
        state.xi = xi;
        force += f_t;
        let mut torque_i = (n * l_i).cross(f_t);
        let mut torque_j = (n * l_j).cross(f_t);
        if self.rolling_friction > 0.0 {
            let w = bi.angular_velocity - bj.angular_velocity;
            let w_roll = w - w.dot(n) * n;
            let wl = w_roll.length();
            if wl > 0.0 {
                let m = -self.rolling_friction * f_n0 * r_eff * (w_roll / wl);
                torque_i += m;
                torque_j -= m;
            }
        }
        PairForces {
            force,
            torque_i,
            torque_j,
            normal_force: normal.force,
            contact_radius: a,
            root_steps: normal.root_steps,
        }
    }
}

/// x y/(x + y), with an infinite partner giving x (a wall).
#[inline]
pub fn harmonic(x: f64, y: f64) -> f64 {
    if y.is_infinite() {
        x
    } else if x.is_infinite() {
        y
    } else {
        x * y / (x + y)
    }
}
