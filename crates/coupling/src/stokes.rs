//! `coupling.hydrodynamics: Stokes` (model §5b): the liquid's force on primaries smaller than
//! its resolution, and the reaction on the liquid.
//!
//! Once a step, at its end ([`LiquidExchange::exchange`]):
//!
//! ```text
//! reaction   the drag impulse J_k (and angular impulse L_k) each primary k took during the
//!            step goes to the fluid around it:  Δv_j = −J_k s_j/m_j  (+ the couple of −L_k),
//!            s_j = V_j W(|x_j − x_k|) / Σ V W, a partition of unity: momentum is exact
//! fit        the liquid at each primary for the next step: u0, ∇u by the linear
//!            least-squares fit of the fluid velocities around it (floc_sph::interpolate),
//!            less the disturbance the primaries' own reactions left in it (below)
//! ```
//!
//! **The primaries' own disturbance.** The reaction spread over the kernel's support drives
//! the fluid around the primary along with it: held at a force F, a primary would see the
//! liquid around it moving at −F/(6πμ a_s), a_s the radius of a sphere with the Stokes drag of
//! the smoothed reaction (a_s = 0.447 h for Lucy's kernel at h/Δx = 2.34: 11.6 µm in the
//! reference cell, where a/a_s = 0.26, so the drag would be 26 % low). It is a disturbance
//! of the discretisation, not of the flow at the primary's scale, which the Stokes drag
//! already holds. Each step the reaction changes the fit at primary i by Δu_i (computed
//! exactly: the fit of the reaction's velocity changes, which counts the reactions of all
//! primaries sharing fluid neighbours with it), and the liquid carries that change away; the
//! disturbance d_i still in the fit is followed as
//!
//! ```text
//! d_i ← q d_i + (1 − q) (τ_s/Δt) Δu_i,   q = e^{−Δt/τ_s},  τ_s = M_i/(6πμ a_s)
//! ```
//!
//! with M_i = (∂u_i/∂J)⁻¹ the mass through which an impulse J at the primary first changes its
//! fit. The first response to an impulse (d = Δu) and the steady one under a held force
//! (d = −F/(6πμ a_s)) are then exact; the primary sees u − w d and ∇u − w ∇d. The weight
//! w ≤ 1 bounds the correction's feedback on the drag ([`STABLE_FEEDBACK`]): a group of
//! primaries sharing one fluid neighbourhood and pushed together (against a wall, where the
//! liquid carries their disturbance away faster than the model does) would otherwise see its
//! slip amplified without bound once it holds about four; a lone primary and a pair keep the
//! full correction.
//!
//! During the DEM sub-steps of the next step ([`StokesDrag`]) each primary relaxes towards the
//! fitted velocity u0 with τ = m/(6πμa), and its spin towards ω/2 with τ_r = I/(8πμa³), both
//! integrated exactly ([`floc_hydro::Relaxation`]): τ ≈ 2 µs is far below the liquid's step,
//! which an explicit drag would bound. Between the primaries in the DEM pair list, and against
//! the walls, the squeeze film ([`floc_hydro::lubrication`]) acts as a force inside that
//! relaxation, taken implicitly from the gap's change over the sub-step, pair after pair in
//! list order (`DemModule::lubricate`).
//!
//! The primaries take no part in the SPH sums (`floc_sph::SphPairs::without_solids`); the
//! liquid feels them only through the reaction. At the solid fractions of the reference study
//! (≤ 1.6 % by volume) the volume they take from the liquid is left out.

use floc_core::{DVec3, ParticleKind, ParticleStore, SimBox};
use floc_hydro::{
    squeeze_film_resistance, stokes_relaxation_time, stokes_spin_relaxation_time, Lubrication, Relaxation,
};
use floc_sph::{linear_fits, LinearFit};
use glam::DMat3;

use crate::sph::SphModule;

/// The drag on the primaries during one outer step: the liquid each one sees, the
/// relaxations of a sub-step and the impulses the drag has given since the last exchange.
#[derive(Clone, Debug)]
pub struct StokesDrag {
    /// Dynamic viscosity μ of the liquid, Pa·s.
    pub viscosity: f64,
    /// The liquid at each primary (indices into `DemModule::solids`) for the step under way,
    /// fitted at its position at the step's start.
    pub liquid: Vec<LinearFit>,
    /// τ = m/(6πμa) and τ_r = I/(8πμa³) of each primary, s.
    pub relaxation_time: Vec<(f64, f64)>,
    /// The translational and rotational relaxations over one DEM sub-step of each primary.
    substep: Vec<(Relaxation, Relaxation)>,
    /// Drag impulse on each primary since the last exchange, N·s.
    pub impulse: Vec<DVec3>,
    /// Drag angular impulse on each primary since the last exchange, N·m·s.
    pub angular_impulse: Vec<DVec3>,
    /// The drag impulse and angular impulse of the last step, which the last exchange gave
    /// the fluid (their means over it are the liquid's force and torque on each primary).
    pub last_impulse: Vec<(DVec3, DVec3)>,
    /// The squeeze film between primaries and against the walls, with its gaps in metres
    /// (`Lubrication` in units of the radius, times the primaries' smallest radius).
    pub lubrication: Option<Lubrication>,
    /// The disturbance of the primaries' reactions still in each fit: velocity and gradient
    /// (see the module documentation; kept in checkpoints).
    pub disturbance: Vec<LinearFit>,
    /// 1/(6πμ a_s) of the liquid's steady response to a reaction held at a primary, s/kg.
    pub self_mobility: f64,
}

/// a_s/h for Lucy's kernel: the radius, over the kernel support, of the sphere whose Stokes
/// drag equals the liquid's steady response to a force spread by the kernel and sampled by the
/// fit at its centre (see the module documentation). Measured from a primary towed through
/// periodic cubes of 75 and 150 µm at h/Δx = 2.34 against Hasimoto's drag (verification case
/// 17b); at h/Δx = 3.0 the towed primary keeps Hasimoto's velocity to 0.2 % with it, so it
/// does not depend on the resolution.
pub const SELF_DISTURBANCE_RADIUS_LUCY: f64 = 0.447;

/// a_s/h for the Wendland C2 kernel, meant to be measured as [`SELF_DISTURBANCE_RADIUS_LUCY`]
/// (0.524 and 0.517 in the cubes at h/Δx = 2.34, 0.514 at 3.0). The full verification report's
/// Wendland cube (case 17b, L = 75 µm) runs 8.3 % faster than Hasimoto's velocity with it,
/// against 0.1–0.2 % for Lucy's: within the case's 10 %, but the measurement does not
/// reproduce and is to be redone before the Wendland kernel is used with this coupling.
pub const SELF_DISTURBANCE_RADIUS_WENDLAND: f64 = 0.518;

/// a_s/h of `kernel`.
pub fn self_disturbance_radius(kernel: floc_core::scene::Kernel) -> f64 {
    match kernel {
        floc_core::scene::Kernel::Lucy => SELF_DISTURBANCE_RADIUS_LUCY,
        floc_core::scene::Kernel::WendlandC2 => SELF_DISTURBANCE_RADIUS_WENDLAND,
    }
}

impl StokesDrag {
    /// The drag of primaries of `mass`, `radius` and `inertia` (kg, m, kg·m², one entry each)
    /// in a liquid of viscosity `viscosity` (Pa·s), sub-stepped at `substep` (s), with the
    /// film `lubrication` (gaps over the radius).
    pub fn new(
        viscosity: f64,
        (mass, radius, inertia): (&[f64], &[f64], &[f64]),
        substep: f64,
        lubrication: Option<Lubrication>,
        self_disturbance_radius: f64,
    ) -> Self {
        let n = mass.len();
        let relaxation_time: Vec<(f64, f64)> = (0..n)
            .map(|k| {
                (
                    stokes_relaxation_time(mass[k], viscosity, radius[k]),
                    stokes_spin_relaxation_time(inertia[k], viscosity, radius[k]),
                )
            })
            .collect();
        let a = radius.iter().copied().fold(f64::INFINITY, f64::min);
        StokesDrag {
            viscosity,
            liquid: vec![LinearFit::default(); n],
            substep: relaxation_time
                .iter()
                .map(|&(t, tr)| (Relaxation::new(substep, t), Relaxation::new(substep, tr)))
                .collect(),
            relaxation_time,
            impulse: vec![DVec3::ZERO; n],
            angular_impulse: vec![DVec3::ZERO; n],
            last_impulse: vec![(DVec3::ZERO, DVec3::ZERO); n],
            lubrication: lubrication.map(|l| Lubrication {
                min_gap: l.min_gap * a,
                range: l.range * a,
            }),
            disturbance: vec![LinearFit::default(); n],
            self_mobility: 1.0 / floc_hydro::stokes_drag_coefficient(viscosity, self_disturbance_radius),
        }
    }

    /// The liquid's velocity that primary `k` sees through the step: the fit's u0 at its
    /// start, m/s. (Following the fitted gradient along the path would change it by
    /// ∇u · (x − x0), of relative size γ̇Δt ≈ 1e-3 a step, and would make a primary that
    /// coasts through the step in one move differ from one that takes the sub-steps.)
    #[inline]
    pub fn liquid_velocity(&self, k: usize) -> DVec3 {
        self.liquid[k].velocity
    }

    /// The spin the liquid drives primary `k` towards: half its vorticity, rad/s.
    #[inline]
    pub fn liquid_spin(&self, k: usize) -> DVec3 {
        0.5 * self.liquid[k].vorticity()
    }

    /// Moves primary `k` (mass `m`, inertia `inertia`) at `x` by a drift of `t` seconds under
    /// the drag: its velocity `v` and, with `rotation`, its spin `w` relax exactly towards the
    /// liquid's plus `bias` (the relaxations `r` over `t`; a constant force per mass g held
    /// through the drift makes the bias g τ). Adds the impulses to the primary's (`bias`
    /// included); returns the displacement, m.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn drift(
        &self,
        (k, bias): (usize, DVec3),
        (v, w): (&mut DVec3, &mut DVec3),
        (m, inertia): (f64, f64),
        (r, r_spin): (Relaxation, Relaxation),
        t: f64,
        rotation: bool,
        (impulse, angular): (&mut DVec3, &mut DVec3),
    ) -> DVec3 {
        let u = self.liquid_velocity(k) + bias;
        let dx = r.displacement(*v, u, t);
        let v1 = r.velocity(*v, u);
        *impulse += (v1 - *v) * m;
        *v = v1;
        if rotation {
            let w1 = r_spin.velocity(*w, self.liquid_spin(k));
            *angular += (w1 - *w) * inertia;
            *w = w1;
        }
        dx
    }

    /// The relaxations of primary `k` over one sub-step.
    #[inline]
    pub fn substep_relaxation(&self, k: usize) -> (Relaxation, Relaxation) {
        self.substep[k]
    }

    /// The relaxations of primary `k` over `t` seconds.
    #[inline]
    pub fn relaxation_over(&self, k: usize, t: f64) -> (Relaxation, Relaxation) {
        let (tau, tau_r) = self.relaxation_time[k];
        (Relaxation::new(t, tau), Relaxation::new(t, tau_r))
    }

    /// The film's resistance between two spheres of effective radius `r_eff` at surface gap
    /// `gap` (m), N·s/m; 0 without lubrication or beyond its range.
    #[inline]
    pub fn film_resistance(&self, r_eff: f64, gap: f64) -> f64 {
        match self.lubrication {
            Some(l) => squeeze_film_resistance(self.viscosity, r_eff, gap, l.min_gap, l.range),
            None => 0.0,
        }
    }

    /// The film's range (m; 0 without lubrication).
    pub fn film_range(&self) -> f64 {
        self.lubrication.map_or(0.0, |l| l.range)
    }
}

/// The largest feedback of the disturbance correction on the drag (see `LiquidExchange::fit`):
/// the slip it can add per unit slip, summed over the primaries sharing a fluid
/// neighbourhood. Below 1 the correction is stable whatever the liquid does with the
/// disturbance; 0.8 leaves a lone primary (0.26 in the reference cell) and a touching pair
/// (0.50) their full correction.
pub const STABLE_FEEDBACK: f64 = 0.8;

/// Primaries from which their fits run on the rayon pool.
const FIT_PARALLEL_MIN: usize = 64;

/// The exchange between the liquid and the primaries at the end of each outer step (see the
/// module documentation): the fluid candidates of each primary from the SPH pair list, and
/// scratch.
#[derive(Clone, Debug, Default)]
pub struct LiquidExchange {
    /// Fluid particles listed with each primary in the SPH pair list (compressed rows, in
    /// list order), and the list build they were taken from.
    offsets: Vec<u32>,
    candidates: Vec<u32>,
    built_from: u64,
    /// Index into the primaries of each particle (u32::MAX for the others).
    primary_of: Vec<u32>,
    /// Scratch: every primary's fluid neighbours within the support (index, offset from the
    /// primary, weight V W), primary k's at `near[near_start[k]..near_start[k + 1]]`.
    near: Vec<(u32, DVec3, f64)>,
    near_start: Vec<usize>,
    /// Scratch: Σ V W over primary k's `near`.
    near_total: Vec<f64>,
    /// Scratch: the velocity change the reactions gave each particle this exchange (zero
    /// between exchanges), and the particles it touched.
    kick: Vec<DVec3>,
    /// Scratch: Σ_k s_kj of every fluid particle j, the shares of the primaries' reactions it
    /// takes (zero between exchanges; `kicked` lists none of its own, `shared` does).
    shares: Vec<f64>,
    shared: Vec<u32>,
    kicked: Vec<u32>,
}

impl LiquidExchange {
    /// Gives the fluid the reaction of the drag impulses in `drag` (which it then clears),
    /// then fits the liquid at every primary of `solids` (store indices) for the next step.
    /// The fluid's velocities in `p` change by the reaction; momentum is exact.
    ///
    /// `dt` is the outer step, s (the disturbance of the reactions decays over it).
    pub fn exchange(
        &mut self,
        sph: &SphModule,
        drag: &mut StokesDrag,
        solids: &[usize],
        (b, dt): (&SimBox, f64),
        p: &mut ParticleStore,
    ) {
        self.find_candidates(sph, solids, p);
        let h = sph.support();
        self.gather(sph, b, solids, p);
        self.kick.resize(p.len(), DVec3::ZERO);
        for k in 0..solids.len() {
            let (j, l) = (drag.impulse[k], drag.angular_impulse[k]);
            drag.last_impulse[k] = (j, l);
            if j == DVec3::ZERO && l == DVec3::ZERO {
                continue;
            }
            let near = &self.near[self.near_start[k]..self.near_start[k + 1]];
            give_reaction(near, -j, -l, p, (&mut self.kick, &mut self.kicked));
            drag.impulse[k] = DVec3::ZERO;
            drag.angular_impulse[k] = DVec3::ZERO;
        }
        // Each primary's fit reads the fluid only: in parallel for many primaries.
        let fit_one = |k: usize| self.fit(k, solids[k], drag, (h, dt), p);
        let fits: Vec<(LinearFit, LinearFit)> = if solids.len() >= FIT_PARALLEL_MIN {
            use rayon::prelude::*;
            (0..solids.len())
                .into_par_iter()
                .with_min_len(32)
                .map(fit_one)
                .collect()
        } else {
            (0..solids.len()).map(fit_one).collect()
        };
        for (k, (liquid, disturbance)) in fits.into_iter().enumerate() {
            drag.liquid[k] = liquid;
            drag.disturbance[k] = disturbance;
        }
        for &f in &self.kicked {
            self.kick[f as usize] = DVec3::ZERO;
        }
        self.kicked.clear();
    }

    /// The liquid primary `k` (store index `i`) sees for the next step, and the disturbance
    /// of the reactions still in its fit (see the module documentation), from its gathered
    /// neighbours; `h` the support, `dt` the outer step.
    fn fit(
        &self,
        k: usize,
        i: usize,
        drag: &StokesDrag,
        (h, dt): (f64, f64),
        p: &ParticleStore,
    ) -> (LinearFit, LinearFit) {
        let near = &self.near[self.near_start[k]..self.near_start[k + 1]];
        let total = self.near_total[k];
        // In one fit: the liquid's velocity; the response to an impulse at the primary, 1/M_i,
        // the fit of the changes s_j/m_j that a unit impulse gives the neighbours; and the
        // change the reactions gave the fit this step.
        // Also the response to unit impulses at every primary sharing its fluid (the fit of
        // Σ_k s_kj/m_j), from which the feedback of the correction is bounded (below).
        let (v, kick, shares) = (&p.velocity, &self.kick, &self.shares);
        let items = near.iter().map(|&(f, r, w)| {
            let (u, dv) = (v[f as usize], kick[f as usize]);
            let m = p.mass[f as usize];
            let (unit, all) = (w / total / m, shares[f as usize] / m);
            (r, [u.x, u.y, u.z, unit, dv.x, dv.y, dv.z, all], w)
        });
        // A primary with no fluid around it (none within the support) feels no drag: its own
        // velocity is the liquid's it sees.
        let Some(c) = linear_fits(items, h) else {
            let alone = LinearFit {
                velocity: p.velocity[i],
                gradient: DMat3::ZERO,
            };
            return (alone, LinearFit::default());
        };
        let fit = LinearFit::from_components(&c);
        let per_mass = c[3].0;
        let mut d = drag.disturbance[k];
        if per_mass > 0.0 {
            let tau = drag.self_mobility / per_mass;
            let q = (-dt / tau).exp();
            let gain = -(-dt / tau).exp_m1() * tau / dt;
            let added = LinearFit::from_components(&[c[4], c[5], c[6]]);
            d.velocity = d.velocity * q + added.velocity * gain;
            d.gradient = d.gradient * q + added.gradient * gain;
        }
        // The correction feeds back on the drag: a primary's reaction enters its own fit and
        // those of the primaries sharing its fluid. Where the liquid carries the disturbance
        // away faster than the model says (against a wall), the removed disturbance exceeds
        // the real one, and a group of n primaries moving together would see its slip
        // amplified by 1/(1 − n a/a_s): unstable from n ≈ 4. The correction is therefore
        // scaled so that the disturbance it can remove per unit slip, (a/a_s) × (the fits'
        // response to unit impulses at all sharing primaries over that to its own), stays at
        // most STABLE_FEEDBACK: in full for a lone primary or a pair, partly for a cluster of
        // more than about three within the support, whose collective disturbance the liquid
        // then partly keeps.
        let (tau, _) = drag.relaxation_time[k];
        let feedback = drag.self_mobility * (p.mass[i] / tau) * (c[7].0 / per_mass.max(f64::MIN_POSITIVE));
        let weight = if feedback > STABLE_FEEDBACK {
            STABLE_FEEDBACK / feedback
        } else {
            1.0
        };
        let liquid = LinearFit {
            velocity: fit.velocity - d.velocity * weight,
            gradient: fit.gradient - d.gradient * weight,
        };
        (liquid, d)
    }

    /// The fluid candidates of each primary, from the SPH pair list's last build.
    fn find_candidates(&mut self, sph: &SphModule, solids: &[usize], p: &ParticleStore) {
        let list = &sph.pairs;
        if self.built_from == list.builds() && self.offsets.len() == solids.len() + 1 {
            return;
        }
        if self.primary_of.len() != p.len() {
            self.primary_of = vec![u32::MAX; p.len()];
            for (k, &i) in solids.iter().enumerate() {
                self.primary_of[i] = k as u32;
            }
        }
        let kind = &p.kind;
        let primary_of = &self.primary_of;
        let pairs = (0..list.rows()).flat_map(|r| {
            let (i, js) = list.row(r);
            js.iter().filter_map(move |&j| {
                let j = j as usize;
                match (kind[i], kind[j]) {
                    (ParticleKind::Solid, ParticleKind::Fluid) => Some((primary_of[i], j as u32)),
                    (ParticleKind::Fluid, ParticleKind::Solid) => Some((primary_of[j], i as u32)),
                    _ => None,
                }
            })
        });
        let mut counts = vec![0u32; solids.len()];
        for (k, _) in pairs.clone() {
            counts[k as usize] += 1;
        }
        self.offsets.clear();
        self.offsets.push(0);
        let mut total = 0;
        for &c in &counts {
            total += c;
            self.offsets.push(total);
        }
        self.candidates.clear();
        self.candidates.resize(total as usize, 0);
        let mut next: Vec<u32> = self.offsets[..solids.len()].to_vec();
        for (k, f) in pairs {
            self.candidates[next[k as usize] as usize] = f;
            next[k as usize] += 1;
        }
        self.built_from = list.builds();
    }

    /// The fluid neighbours of every primary (store indices `solids`) within the support,
    /// with their offsets from it and weights V_j W(|r_j|), into `near` (their sum into
    /// `near_total`), and the shares of the reactions every fluid particle takes, into `shares`.
    fn gather(&mut self, sph: &SphModule, b: &SimBox, solids: &[usize], p: &ParticleStore) {
        let h2 = sph.support().powi(2);
        self.near.clear();
        self.near_start.clear();
        self.near_total.clear();
        for &f in &self.shared {
            self.shares[f as usize] = 0.0;
        }
        self.shared.clear();
        self.shares.resize(p.len(), 0.0);
        for (k, &i) in solids.iter().enumerate() {
            let start = self.near.len();
            self.near_start.push(start);
            let xi = p.position[i];
            let range = self.offsets[k] as usize..self.offsets[k + 1] as usize;
            for &f in &self.candidates[range] {
                let r = b.separation(xi, p.position[f as usize]);
                let r2 = r.length_squared();
                if r2 < h2 {
                    let volume = p.mass[f as usize] / p.density[f as usize];
                    self.near.push((f, r, volume * sph.kernel_value(r2.sqrt())));
                }
            }
            let total: f64 = self.near[start..].iter().map(|n| n.2).sum();
            self.near_total.push(total);
            if total > 0.0 {
                for &(f, _, w) in &self.near[start..] {
                    if self.shares[f as usize] == 0.0 {
                        self.shared.push(f);
                    }
                    self.shares[f as usize] += w / total;
                }
            }
        }
        self.near_start.push(self.near.len());
    }
}

/// Gives the fluid particles `near` (index, offset from the primary, weight) the impulse
/// `impulse` (N·s) in shares s_j = w_j/Σw, and the angular impulse `angular` (N·m·s) as a
/// couple of impulses s_j A × r̃_j about their weighted centre (r̃_j = r_j − Σ s r, so that
/// it carries no net momentum), A = M⁻¹ `angular`, M = Σ s_j (|r̃_j|² I − r̃_j r̃_jᵀ). Without
/// fluid neighbours nothing is given (the primary then felt no drag either).
///
/// Each particle's velocity change is added to `kick` too (`kicked` lists the particles).
fn give_reaction(
    near: &[(u32, DVec3, f64)],
    impulse: DVec3,
    angular: DVec3,
    p: &mut ParticleStore,
    (kick, kicked): (&mut [DVec3], &mut Vec<u32>),
) {
    let total: f64 = near.iter().map(|n| n.2).sum();
    if total <= 0.0 {
        return;
    }
    let inv = 1.0 / total;
    let centre: DVec3 = near.iter().map(|&(_, r, w)| r * (w * inv)).sum();
    let mut moment = DMat3::ZERO;
    for &(_, r, w) in near {
        let s = w * inv;
        let q = r - centre;
        moment += (DMat3::from_diagonal(DVec3::splat(q.length_squared())) - outer(q, q)) * s;
    }
    // A couple needs neighbours spread in three dimensions; else only the impulse is given.
    let couple =
        if angular != DVec3::ZERO && moment.determinant().abs() > 1e-12 * moment.col(0).length().powi(3) {
            moment.inverse() * angular
        } else {
            DVec3::ZERO
        };
    for &(f, r, w) in near {
        let s = w * inv;
        let dv = (impulse * s + couple.cross(r - centre) * s) / p.mass[f as usize];
        p.velocity[f as usize] += dv;
        if kick[f as usize] == DVec3::ZERO {
            kicked.push(f);
        }
        kick[f as usize] += dv;
    }
}

/// The outer product a bᵀ.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reaction_carries_the_impulse_and_the_angular_impulse() {
        let mut p = ParticleStore::default();
        let mut near = Vec::new();
        let mut k = 0u32;
        for i in -2..=2 {
            for j in -2..=2 {
                for l in -2..=2 {
                    let r = DVec3::new(i as f64, j as f64 + 0.3, l as f64) * 1e-5;
                    if r.length() < 2.6e-5 {
                        p.push(floc_core::Particle {
                            kind: ParticleKind::Fluid,
                            position: r,
                            velocity: DVec3::ZERO,
                            mass: 1.4e-12 * (1.0 + 0.1 * i as f64),
                            radius: 0.0,
                            density: 1000.0,
                        });
                        near.push((k, r, 1.0 - r.length() / 2.6e-5));
                        k += 1;
                    }
                }
            }
        }
        let (j, l) = (DVec3::new(1e-16, -2e-17, 3e-17), DVec3::new(2e-22, 5e-23, -1e-22));
        let mut kick = vec![DVec3::ZERO; p.len()];
        give_reaction(&near, j, l, &mut p, (&mut kick, &mut Vec::new()));
        assert_eq!(kick, p.velocity);
        let momentum: DVec3 = (0..p.len()).map(|i| p.velocity[i] * p.mass[i]).sum();
        assert!((momentum - j).length() < 1e-12 * j.length(), "{momentum:?}");
        let angular: DVec3 = (0..p.len())
            .map(|i| p.position[i].cross(p.velocity[i] * p.mass[i]))
            .sum();
        // About the origin (the primary): the impulse's own moment, (Σ s r) × J, plus the couple.
        let total: f64 = near.iter().map(|n| n.2).sum();
        let centre: DVec3 = near.iter().map(|&(_, r, w)| r * (w / total)).sum();
        let want = centre.cross(j) + l;
        assert!(
            (angular - want).length() < 1e-10 * l.length(),
            "{angular:?} against {want:?}"
        );
    }
}
