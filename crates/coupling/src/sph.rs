//! The SPH path: the liquid and its walls, and the solids as moving boundary particles.
//!
//! Integration (kick–drift–kick as LAMMPS `fix sph`, with the density the sums see
//! extrapolated rather than taken at the half step), outer step Δt:
//!
//! ```text
//! first half:   v_est = v + Δt a       v += a Δt/2      x += v Δt
//!               ρ* = ρ + Δt (3/2 dρ/dt − 1/2 (dρ/dt)_before)   (see density_predictor)
//! forces:       a, dρ/dt ← SPH sums at the new positions and ρ*, with the fluid's v_est, the
//!               walls' velocity and the solids' DEM velocity (model §6: a solid's SPH
//!               velocity is its real velocity)
//! second half:  v += a Δt/2            ρ ← ρ + (Δt/2) (dρ/dt + new dρ/dt)
//! ```
//!
//! v_est, the velocity extrapolated to the end of the step, is the common WCSPH choice for the
//! velocity-dependent terms (viscosity, continuity), since v(t + Δt) is not known yet when the
//! forces are evaluated. Fluid positions move, and so do the particles of a moving wall, which
//! translate with it along the periodic x (x += U Δt; `sph.top_wall_particles: Translating`,
//! the default): the wall at rest and the moving one are then the same boundary, each in its
//! own frame, and plane Couette flow keeps its symmetry (see the README "Choices"). `Frozen`
//! keeps them where they were built (model §3). Wall and solid densities follow the continuity
//! equation, or are Shepard-extrapolated from the fluid (`sph.wall_density`).
//!
//! With translating walls the pair list is rebuilt by the shear-aware test of
//! [`PairList::needs_rebuild_in_shear`]: neighbours carried by the Couette flow close in by
//! at most about γ̇ t · reach/2, so a list lasts about U/(γ̇ reach) times longer than with
//! the plain test, which the fluid next to the moving wall trips after U t = skin.

use floc_core::scene::{
    DensityMethod, Hydrodynamics, Kernel as KernelChoice, Scene, SolidDensity, Sph, TopWallParticles,
    Viscosity, WallDensity, WallVelocity,
};
use floc_core::{DVec3, Derived, ParticleKind, ParticleStore, SimBox};
use floc_neighbour::{Departures, NeighbourError, PairCutoff, PairList, PlaneShear, PARALLEL_MIN};
use floc_sph::{
    compute_rates, extrapolate_boundary_of, rates_fluid_pass, rates_in_two_passes, rates_solid_pass,
    summation_density, viscous_moment, Boundary, Kernel, Lucy, SolidRepulsion, SphInput, SphPairs, SphParams,
    SphScratch, WendlandC2,
};
use rayon::prelude::*;

use crate::pair_reach::SKIN_PER_SUPPORT;
use crate::step_plan::StepPlan;

/// One particle's (index, ((v_est, v), x)) in the first half of the step.
type DriftItem<'a> = (usize, ((&'a mut DVec3, &'a mut DVec3), &'a mut DVec3));

/// The densities of a step from t to t + Δt, from ρ(t) = `rho`, its rate ρ̇(t) = `rate`
/// and the rate of the step before, ρ̇(t − Δt) = `previous` (kg/m³, kg/(m³·s), s):
///
/// ```text
/// half      = ρ(t) + (Δt/2) ρ̇(t)                          the step's end adds (Δt/2) ρ̇(t + Δt)
/// predicted = ρ(t) + Δt ((3/2) ρ̇(t) − (1/2) ρ̇(t − Δt))     the pressure of the sums at t + Δt
/// ```
///
/// The sums at t + Δt need a pressure before their own ρ̇(t + Δt) exists. Taking it at the
/// half-step density (the LAMMPS `fix sph` scheme) makes the pressure lag the motion by Δt/2,
/// which pumps energy into every acoustic mode: the amplification per step is
/// 1 + (ωΔt)²/4, and only the physical viscosity, which damps a mode of wavenumber k at
/// ν k²/2, holds it back, so the scheme is stable only while c0² Δt ≲ 2ν (5–6ν on the
/// lattice; model §6). The Adams–Bashforth extrapolation is second order in
/// Δt and adds no energy to a mode with ωΔt below about 0.75, whatever the viscosity. The
/// density integrated is unchanged: the trapezoidal rule over the step.
#[inline(always)]
pub fn density_predictor(rho: f64, rate: f64, previous: f64, dt: f64) -> (f64, f64) {
    (rho + rate * (0.5 * dt), rho + dt * (1.5 * rate - 0.5 * previous))
}

#[derive(Clone, Copy, Debug)]
enum AnyKernel {
    Lucy(Lucy),
    Wendland(WendlandC2),
}

/// State of the SPH module.
#[derive(Clone, Debug)]
pub struct SphModule {
    kernel: AnyKernel,
    /// Fluid parameters of the sums.
    pub params: SphParams,
    /// Pair list over every particle (pairs without fluid are never used).
    pub pairs: PairList,
    /// The pairs of `pairs` with fluid, split by kind after every rebuild.
    sph_pairs: SphPairs,
    /// SPH force on every particle, N.
    pub force: Vec<DVec3>,
    /// Density rate of every particle, kg/(m³·s).
    pub density_rate: Vec<f64>,
    /// The density rate of the evaluation before the last, kg/(m³·s) (the predictor of
    /// [`density_predictor`] reads it).
    pub previous_density_rate: Vec<f64>,
    /// Each particle's density at the step's start plus half the step's first rate, kg/m³
    /// (scratch of a step, see [`density_predictor`]).
    density_half: Vec<f64>,
    /// Body force per unit mass on the fluid, m/s².
    pub body_force: DVec3,
    density_method: DensityMethod,
    wall_density: WallDensity,
    wall_velocity: WallVelocity,
    v_viscous: Vec<DVec3>,
    viscosity_correction: bool,
    pub(crate) moment: Vec<f64>,
    is_fluid: Vec<bool>,
    /// Whether each particle's density is integrated (continuity) rather than set by a sum.
    integrates: Vec<bool>,
    /// The wall particles.
    walls: Vec<usize>,
    /// Whether each particle drifts with its velocity in the first half: fluid, and the
    /// particles of a moving wall (which translate with it along the periodic x).
    drifts: Vec<bool>,
    /// The Couette flow of a moving top wall, which the pair list's rebuild test allows for.
    shear: Option<PlaneShear>,
    /// Time since the pair list was last built, s.
    pub(crate) pair_age: f64,
    /// Whether the solids in the sums have their density extrapolated from the fluid at
    /// every evaluation (`sph.solid_density: Extrapolated`) rather than integrated.
    extrapolates_solids: bool,
    solid_spin: bool,
    pub(crate) v_est: Vec<DVec3>,
    v_sum: Vec<DVec3>,
    scratch: SphScratch,
    /// The solids.
    solids: Vec<usize>,
    /// Masses of every particle, kg (constant), and positions of the fluid pass that runs
    /// while the solids move (see [`fluid_pass`](Self::fluid_pass)), m.
    pass_mass: Vec<f64>,
    pass_position: Vec<DVec3>,
    /// The solids' densities of the solid pass (by particle; scratch).
    solid_density: Vec<f64>,
    /// Fluid passes run while the solids moved: (kept, redone after the solids asked for a
    /// rebuild of the pair list).
    fluid_passes: (u64, u64),
}

impl SphModule {
    /// The SPH module of a validated scene with a fluid; evaluates the initial forces.
    pub fn new(
        scene: &Scene,
        derived: &Derived,
        plan: &StepPlan,
        p: &mut ParticleStore,
    ) -> Result<Self, NeighbourError> {
        let f = scene.fluid.as_ref().expect("SPH needs a fluid");
        let h = derived.support.expect("a fluid has a support");
        let (viscosity, beta) = match scene.sph.viscosity {
            Viscosity::Morris => (f.viscosity, 0.0),
            Viscosity::Artificial(b) => (0.0, b),
            Viscosity::MorrisAndArtificial(b) => (f.viscosity, b),
        };
        let kernel = match scene.sph.kernel {
            KernelChoice::Lucy => AnyKernel::Lucy(Lucy::new(h)),
            KernelChoice::WendlandC2 => AnyKernel::Wendland(WendlandC2::new(h)),
        };
        let n = p.len();
        let translating = scene.sph.top_wall_particles == TopWallParticles::Translating;
        // With the Stokes coupling the primaries are no part of the sums (the pair list still
        // holds them: the coupling finds each primary's fluid neighbours in it).
        let solids_in_sums = scene.hydrodynamics() == Hydrodynamics::BoundaryParticles
            && p.kind.contains(&ParticleKind::Solid);
        let mut sph = SphModule {
            kernel,
            params: SphParams {
                rest_density: f.density,
                sound_speed: derived.sound_speed.expect("a fluid has a sound speed"),
                viscosity,
                beta,
                density_diffusion: scene.sph.density_diffusion,
                repulsion: plan.repulsion.map(|r| SolidRepulsion {
                    stiffness: r.stiffness,
                    range: r.range,
                }),
            },
            pairs: PairList::new(SKIN_PER_SUPPORT * h),
            sph_pairs: if solids_in_sums {
                SphPairs::default()
            } else {
                SphPairs::without_solids()
            },
            force: vec![DVec3::ZERO; n],
            density_rate: vec![0.0; n],
            previous_density_rate: Vec::new(),
            density_half: Vec::new(),
            body_force: DVec3::from_array(f.body_force),
            density_method: scene.sph.density,
            wall_density: scene.sph.wall_density,
            wall_velocity: scene.sph.wall_velocity,
            v_viscous: Vec::new(),
            viscosity_correction: scene.sph.viscosity_correction,
            moment: Vec::new(),
            is_fluid: p.kind.iter().map(|&k| k == ParticleKind::Fluid).collect(),
            integrates: p
                .kind
                .iter()
                .map(|&k| integrates_density(&scene.sph, k))
                .collect(),
            walls: (0..n).filter(|&i| p.kind[i] == ParticleKind::Wall).collect(),
            drifts: (0..n)
                .map(|i| match p.kind[i] {
                    ParticleKind::Fluid => true,
                    ParticleKind::Wall => translating && p.velocity[i] != DVec3::ZERO,
                    ParticleKind::Solid => false,
                })
                .collect(),
            // Frozen top-wall particles stay U t behind the flow next to them: only the plain
            // half-skin test holds then.
            shear: plan.shear.filter(|_| translating),
            pair_age: 0.0,
            extrapolates_solids: solids_in_sums && scene.sph.solid_density == SolidDensity::Extrapolated,
            solid_spin: scene.dem.rotation && solids_in_sums,
            v_est: p.velocity.clone(),
            v_sum: Vec::with_capacity(n),
            scratch: SphScratch::default(),
            solids: (0..n).filter(|&i| p.kind[i] == ParticleKind::Solid).collect(),
            pass_mass: p.mass.clone(),
            pass_position: Vec::new(),
            solid_density: Vec::new(),
            fluid_passes: (0, 0),
        };
        sph.compute(&derived.sim_box, p, None)?;
        // The first step has no rate before its start: its predictor is Euler's.
        sph.previous_density_rate = sph.density_rate.clone();
        Ok(sph)
    }

    /// Fluid passes of the sums run while the solids moved (see
    /// [`fluid_pass_ready`](Self::fluid_pass_ready)): (kept, redone because the solids then
    /// asked for a rebuild of the pair list).
    pub fn fluid_passes(&self) -> (u64, u64) {
        self.fluid_passes
    }

    /// The offset of the kernel sum of this fluid's lattice once shear has slid its layers
    /// (see [`floc_sph::lattice::sheared_lattice_density_offset`]), for lattice `spacing` (m).
    pub fn sheared_lattice_density_offset(&self, spacing: [f64; 3]) -> f64 {
        match self.kernel {
            AnyKernel::Lucy(k) => floc_sph::lattice::sheared_lattice_density_offset(&k, spacing),
            AnyKernel::Wendland(k) => floc_sph::lattice::sheared_lattice_density_offset(&k, spacing),
        }
    }

    /// Kernel support h, m.
    pub fn support(&self) -> f64 {
        match self.kernel {
            AnyKernel::Lucy(k) => k.support(),
            AnyKernel::Wendland(k) => k.support(),
        }
    }

    /// The kernel W(r), 1/m³.
    pub fn kernel_value(&self, r: f64) -> f64 {
        match self.kernel {
            AnyKernel::Lucy(k) => k.value(r),
            AnyKernel::Wendland(k) => k.value(r),
        }
    }

    /// Rebuilds the pair list exactly as it was built at `reference` (a checkpoint).
    pub(crate) fn rebuild_pairs_at(&mut self, b: &SimBox, reference: &[DVec3]) -> Result<(), NeighbourError> {
        let h = self.support();
        let cutoff = SphCutoff {
            is_fluid: &self.is_fluid,
            h,
        };
        self.pairs.build(b, reference, h, cutoff)
    }

    /// SPH sums at the current positions: densities (summation or boundary extrapolation, if
    /// chosen), then forces and density rates.
    ///
    /// `moved` = (solid indices, their displacements over the step, Δt): the sums then see
    /// each solid at its mean velocity over the step rather than its velocity now. A primary
    /// in a stiff contact vibrates with a period of a few SPH steps (the contact time is
    /// 1.5 Δt in the reference cell); sampling that vibration once a step aliases it into the
    /// fluid's continuity density, which in an aggregate then drifts (measured: the mean fluid
    /// density of the reference cell rose to 1.035 ρ0 at t = 0.5 s once ⟨n⟩ passed 10, and
    /// the over-pressured fluid was pushed into the walls at t = 0.6 s). The mean velocity is
    /// the one the position change was made with; with it the mean fluid density no longer
    /// rises with aggregation (measured over 0.54 s from rest, and from a state with ⟨n⟩ = 6.5–9).
    pub fn compute(
        &mut self,
        b: &SimBox,
        p: &mut ParticleStore,
        moved: Option<(&[usize], &[DVec3], f64)>,
    ) -> Result<(), NeighbourError> {
        self.update_pairs(b, p)?;
        self.sum_velocities(p, moved);
        match self.kernel {
            AnyKernel::Lucy(k) => self.sums(&k, b, p),
            AnyKernel::Wendland(k) => self.sums(&k, b, p),
        }
        Ok(())
    }

    /// Rebuilds the pair list if the particles at `position` ask for it, and sorts it.
    fn update_pairs(&mut self, b: &SimBox, p: &ParticleStore) -> Result<(), NeighbourError> {
        let h = self.support();
        let cutoff = SphCutoff {
            is_fluid: &self.is_fluid,
            h,
        };
        let rebuilt = match &self.shear {
            Some(shear) => self
                .pairs
                .update_in_shear(b, &p.position, h, cutoff, shear, self.pair_age)?,
            None => self.pairs.update(b, &p.position, h, cutoff)?,
        };
        if rebuilt {
            self.pair_age = 0.0;
        }
        self.sph_pairs.sort(&self.pairs, &p.kind, b);
        Ok(())
    }

    /// The velocities of the sums (see [`compute`](Self::compute)).
    fn sum_velocities(&mut self, p: &ParticleStore, moved: Option<(&[usize], &[DVec3], f64)>) {
        let (is_fluid, v_est) = (&self.is_fluid, &self.v_est);
        let pick = |(i, &v): (usize, &DVec3)| if is_fluid[i] { v_est[i] } else { v };
        self.v_sum.clear();
        if p.len() >= PARALLEL_MIN {
            p.velocity
                .par_iter()
                .enumerate()
                .map(pick)
                .collect_into_vec(&mut self.v_sum);
        } else {
            self.v_sum.extend(p.velocity.iter().enumerate().map(pick));
        }
        self.solid_velocities(moved);
    }

    /// The solids' velocities of the sums: their mean velocity over the step where `moved`.
    fn solid_velocities(&mut self, moved: Option<(&[usize], &[DVec3], f64)>) {
        if let Some((solids, displacement, dt)) = moved {
            for (&i, &dx) in solids.iter().zip(displacement) {
                self.v_sum[i] = dx / dt;
            }
        }
    }

    fn sums<K: Kernel>(&mut self, k: &K, b: &SimBox, p: &mut ParticleStore) {
        if self.density_method == DensityMethod::Summation {
            let mut out = vec![0.0; p.len()];
            let input = SphInput::plain(b, &p.kind, &p.position, &self.v_sum, &p.mass, &p.density);
            summation_density(k, &input, &self.sph_pairs, &mut out);
            p.density = out;
        }
        self.extrapolate(
            k,
            b,
            (&p.kind, &p.position, &p.mass),
            &mut p.density,
            Boundary::All,
        );
        if self.viscosity_correction && self.params.viscosity > 0.0 && self.moment.len() != p.len() {
            // The sums take M of the previous evaluation (accumulated in its pair loop), one
            // step old: it changes by O(|v| Δt / h) ≈ 1e-3 a step. The first evaluation
            // computes it afresh.
            let mut input = store_input(b, p, self.solid_spin, inputs!(self));
            input.viscous_moment = None;
            let mut moment = Vec::new();
            viscous_moment(k, &input, &self.sph_pairs, &mut moment);
            self.moment = moment;
        }
        let input = store_input(b, p, self.solid_spin, inputs!(self));
        compute_rates(
            k,
            &self.params,
            &input,
            &self.sph_pairs,
            &mut self.scratch,
            &mut self.force,
            &mut self.density_rate,
        );
        self.keep_moment();
    }

    /// The boundary particles' densities and viscous velocities that are set by the fluid
    /// around them: the solids' density with `sph.solid_density: Extrapolated` (the default),
    /// the walls' with `sph.wall_density: Extrapolated`, the walls' viscous velocity with
    /// `sph.wall_velocity: Extrapolated`. Extrapolates those of the boundary particles `of`
    /// (both kinds in one call, which runs them side by side in a small cell with a worker
    /// awake: see `floc_sph::extrapolate_boundary`) into `density` and `v_viscous`.
    fn extrapolate<K: Kernel>(
        &mut self,
        k: &K,
        b: &SimBox,
        (kind, position, mass): (&[ParticleKind], &[DVec3], &[f64]),
        density: &mut Vec<f64>,
        of: Boundary,
    ) {
        let walls = self.wall_density == WallDensity::Extrapolated;
        // Solids whose density is integrated leave the call to the walls.
        let of = match of {
            Boundary::All if !self.extrapolates_solids => Boundary::Walls,
            of => of,
        };
        let extrapolate_density = match of {
            Boundary::All => self.extrapolates_solids || walls,
            Boundary::Walls => walls,
            Boundary::Solids => self.extrapolates_solids,
        };
        let extrapolate_velocity = self.wall_velocity == WallVelocity::Extrapolated && of != Boundary::Solids;
        if !extrapolate_density && !extrapolate_velocity {
            return;
        }
        let mut rho = Vec::new();
        if extrapolate_density {
            rho.clone_from(density);
        }
        let input = SphInput::plain(b, kind, position, &self.v_sum, mass, density);
        extrapolate_boundary_of(
            k,
            &input,
            &self.sph_pairs,
            extrapolate_density.then_some((self.params.rest_density, walls, &mut rho[..])),
            extrapolate_velocity.then_some(&mut self.v_viscous),
            of,
        );
        if extrapolate_density {
            *density = rho;
        }
    }

    /// After the rates: M of this evaluation for the next (with the viscosity correction).
    fn keep_moment(&mut self) {
        if self.viscosity_correction && self.params.viscosity > 0.0 {
            std::mem::swap(&mut self.moment, &mut self.scratch.moment);
        }
    }

    /// Begins this step's sums before the solids move, when they can take their fluid pass
    /// while the solids do (see [`fluid_pass`](Self::fluid_pass)): continuity densities,
    /// sums in two passes (`floc_sph::rates_in_two_passes`), M at hand, and a pair list that
    /// the fluid and walls alone do not ask to rebuild. Then takes the velocities of the
    /// sums (the solids' follow in [`solid_pass`](Self::solid_pass)) and a copy of the
    /// positions, and returns what the fluid and walls said of the list; None otherwise (and
    /// [`compute`](Self::compute) is for after the solids moved).
    pub fn fluid_pass_ready(&mut self, b: &SimBox, p: &ParticleStore) -> Option<FluidFirst> {
        let two_passes = match self.kernel {
            AnyKernel::Lucy(k) => rates_in_two_passes(&k),
            AnyKernel::Wendland(k) => rates_in_two_passes(&k),
        };
        let corrected = self.viscosity_correction && self.params.viscosity > 0.0;
        // With or without the solids in the sums: with the Stokes coupling the solid pass only
        // tests the pair list and unpacks the fluid pass's sums.
        if self.solids.is_empty()
            || !two_passes
            || self.density_method != DensityMethod::Continuity
            || (corrected && self.moment.len() != p.len())
            || self.sph_pairs.sorted_from() != self.pairs.builds()
        {
            return None;
        }
        let kind = &p.kind;
        let not_solid = |i: usize| kind[i] != ParticleKind::Solid;
        let flow = self.shear.as_ref().map(|s| (s, self.pair_age));
        // The plain test only where the flow's fails (it rarely does once the flow is set
        // up): the fluid and walls stay where they are while the solids move. A test that
        // fails for them fails for all (departures only spread as sets join).
        let from_flow = flow
            .map(|f| {
                self.pairs
                    .departures_from_flow_among(b, &p.position, f, not_solid)
            })
            .filter(|d| self.pairs.holds_in_flow(b, flow, d));
        let from_build = match from_flow {
            Some(_) => None,
            None => {
                let d = self.pairs.departures_from_build_among(b, &p.position, not_solid);
                if !self.pairs.holds_after_build(&d) {
                    return None;
                }
                Some(d)
            }
        };
        self.sum_velocities(p, None);
        self.pass_position.clone_from(&p.position);
        Some(FluidFirst {
            from_flow,
            from_build,
        })
    }

    /// The fluid pass of this step's sums, after [`fluid_pass_ready`](Self::fluid_pass_ready)
    /// said yes: the walls' extrapolations and `floc_sph::rates_fluid_pass`. Reads nothing of
    /// the solids, and of the particles only their kinds and densities (`density`: the walls'
    /// are set here if extrapolated), so that it can run while the solids move.
    pub fn fluid_pass(&mut self, b: &SimBox, kind: &[ParticleKind], density: &mut Vec<f64>) {
        let position = std::mem::take(&mut self.pass_position);
        let mass = std::mem::take(&mut self.pass_mass);
        match self.kernel {
            AnyKernel::Lucy(k) => self.fluid_pass_of(&k, b, (kind, &position, &mass), density),
            AnyKernel::Wendland(k) => self.fluid_pass_of(&k, b, (kind, &position, &mass), density),
        }
        (self.pass_position, self.pass_mass) = (position, mass);
    }

    fn fluid_pass_of<K: Kernel>(
        &mut self,
        k: &K,
        b: &SimBox,
        (kind, position, mass): (&[ParticleKind], &[DVec3], &[f64]),
        density: &mut Vec<f64>,
    ) {
        self.extrapolate(k, b, (kind, position, mass), density, Boundary::Walls);
        let input = rates_input(b, (kind, position, mass, density), None, inputs!(self));
        rates_fluid_pass(k, &self.params, &input, &self.sph_pairs, &mut self.scratch);
    }

    /// Ends this step's sums after the solids moved (to their displacement `moved`, see
    /// [`compute`](Self::compute)), with what the fluid and walls said of the list in
    /// [`fluid_pass_ready`](Self::fluid_pass_ready): if the solids ask for a rebuild, the
    /// whole of [`compute`](Self::compute); else the solids' velocities, then
    /// `floc_sph::rates_solid_pass`, whose solid rows also extrapolate the solids' densities
    /// from the neighbours they gather. Either way the same sums and densities as
    /// [`compute`](Self::compute) after the solids moved, bit for bit.
    pub fn solid_pass(
        &mut self,
        b: &SimBox,
        p: &mut ParticleStore,
        moved: Option<(&[usize], &[DVec3], f64)>,
        fluid: FluidFirst,
    ) -> Result<(), NeighbourError> {
        // The rebuild test of every particle: that of the fluid and walls, then the solids'.
        let kind = &p.kind;
        let not_solid = |i: usize| kind[i] != ParticleKind::Solid;
        let flow = self.shear.as_ref().map(|s| (s, self.pair_age));
        let (pairs, solids) = (&self.pairs, &self.solids[..]);
        let flow_holds = fluid.from_flow.zip(flow).is_some_and(|(d, f)| {
            let all = d.merge(pairs.departures_from_flow_of(b, &p.position, f, solids));
            pairs.holds_in_flow(b, flow, &all)
        });
        let rebuild = !flow_holds && {
            let d = fluid
                .from_build
                .unwrap_or_else(|| pairs.departures_from_build_among(b, &p.position, not_solid));
            !pairs.holds_after_build(&d.merge(pairs.departures_from_build_of(b, &p.position, solids)))
        };
        if rebuild {
            self.fluid_passes.1 += 1;
            return self.compute(b, p, moved);
        }
        self.fluid_passes.0 += 1;
        for &i in &self.solids {
            self.v_sum[i] = p.velocity[i];
        }
        self.solid_velocities(moved);
        match self.kernel {
            AnyKernel::Lucy(k) => self.solid_pass_of(&k, b, p),
            AnyKernel::Wendland(k) => self.solid_pass_of(&k, b, p),
        }
        Ok(())
    }

    /// The solid pass proper: the solids' densities where they are extrapolated (as
    /// `extrapolate(…, Boundary::Solids)` gives it, taken by the solid rows from the
    /// neighbours they gather anyway) and the solid rows.
    fn solid_pass_of<K: Kernel>(&mut self, k: &K, b: &SimBox, p: &mut ParticleStore) {
        let extrapolates = self.extrapolates_solids;
        let mut density = std::mem::take(&mut self.solid_density);
        if extrapolates {
            density.resize(p.len(), 0.0);
        }
        let input = store_input(b, p, self.solid_spin, inputs!(self));
        rates_solid_pass(
            k,
            &self.params,
            &input,
            &self.sph_pairs,
            &mut self.scratch,
            &self.solids,
            (&mut self.force, &mut self.density_rate),
            extrapolates.then_some(&mut density),
        );
        if extrapolates {
            for &i in &self.solids {
                p.density[i] = density[i];
            }
        }
        self.solid_density = density;
        self.keep_moment();
    }

    /// First half of the step: fluid kick and drift, and the densities at which the sums of
    /// the step's end are taken (see [`density_predictor`]).
    pub fn first_half(&mut self, b: &SimBox, p: &mut ParticleStore, dt: f64) {
        let (force, body) = (&self.force, self.body_force);
        let (is_fluid, mass) = (&self.is_fluid, &p.mass);
        let drifts = &self.drifts;
        self.pair_age += dt;
        let one = |(i, ((v_est, v), x)): DriftItem| {
            if is_fluid[i] {
                let a = force[i] / mass[i] + body;
                *v_est = *v + a * dt;
                *v += a * (0.5 * dt);
            }
            if drifts[i] {
                *x = b.wrap(*x + *v * dt);
            }
        };
        let (v_est, v, x) = (&mut self.v_est, &mut p.velocity, &mut p.position);
        if v.len() >= PARALLEL_MIN {
            v_est
                .par_iter_mut()
                .zip(v.par_iter_mut())
                .zip(x.par_iter_mut())
                .enumerate()
                .for_each(one);
        } else {
            v_est
                .iter_mut()
                .zip(v.iter_mut())
                .zip(x.iter_mut())
                .enumerate()
                .for_each(one);
        }
        let (integrates, rate) = (&self.integrates, &self.density_rate);
        let (half, previous) = (&mut self.density_half, &mut self.previous_density_rate);
        half.resize(rate.len(), 0.0);
        let one = |(i, ((rho, half), previous)): (usize, ((&mut f64, &mut f64), &mut f64))| {
            if integrates[i] {
                (*half, *rho) = density_predictor(*rho, rate[i], *previous, dt);
            }
            *previous = rate[i];
        };
        let rho = &mut p.density;
        if rho.len() >= PARALLEL_MIN {
            rho.par_iter_mut()
                .zip(half.par_iter_mut())
                .zip(previous.par_iter_mut())
                .enumerate()
                .for_each(one);
        } else {
            rho.iter_mut()
                .zip(half.iter_mut())
                .zip(previous.iter_mut())
                .enumerate()
                .for_each(one);
        }
    }

    /// Second half of the step: fluid kick, and the densities of the step's end,
    /// ρ(t + Δt) = ρ(t) + (Δt/2) (ρ̇(t) + ρ̇(t + Δt)).
    pub fn second_half(&mut self, p: &mut ParticleStore, dt: f64) {
        let (force, rate, body) = (&self.force, &self.density_rate, self.body_force);
        let (is_fluid, integrates, mass) = (&self.is_fluid, &self.integrates, &p.mass);
        let half = &self.density_half;
        let one = |(i, (v, rho)): (usize, (&mut DVec3, &mut f64))| {
            if is_fluid[i] {
                *v += (force[i] / mass[i] + body) * (0.5 * dt);
            }
            if integrates[i] {
                *rho = half[i] + rate[i] * (0.5 * dt);
            }
        };
        let (v, rho) = (&mut p.velocity, &mut p.density);
        if v.len() >= PARALLEL_MIN {
            v.par_iter_mut().zip(rho.par_iter_mut()).enumerate().for_each(one);
        } else {
            v.iter_mut().zip(rho.iter_mut()).enumerate().for_each(one);
        }
    }

    /// Torque of the fluid on every particle (non-zero on rotating solids only), N·m.
    pub fn torque(&self) -> &[DVec3] {
        &self.scratch.torque
    }

    /// Spin stiffness K of the fluid torque on every solid (see `floc_sph::SphScratch`), N·m·s.
    pub fn spin_stiffness(&self) -> &[f64] {
        &self.scratch.spin_stiffness
    }

    pub(crate) fn set_torque(&mut self, torque: Vec<DVec3>, stiffness: Vec<f64>) {
        self.scratch.torque = torque;
        self.scratch.spin_stiffness = stiffness;
    }

    /// Total SPH force on the wall particles, N (minus the force the walls exert on the rest).
    pub fn wall_force(&self) -> DVec3 {
        self.walls.iter().map(|&i| self.force[i]).sum()
    }

    /// Largest fluid speed divided by c0.
    pub fn max_mach(&self, p: &ParticleStore) -> f64 {
        let vmax = (0..p.len())
            .filter(|&i| self.is_fluid[i])
            .map(|i| p.velocity[i].length())
            .fold(0.0, f64::max);
        vmax / self.params.sound_speed
    }

    /// Kinetic energy of the fluid, J.
    pub fn kinetic_energy(&self, p: &ParticleStore) -> f64 {
        (0..p.len())
            .filter(|&i| self.is_fluid[i])
            .map(|i| 0.5 * p.mass[i] * p.velocity[i].length_squared())
            .sum()
    }
}

/// The cutoff of the SPH pair list: the support h for a pair with fluid, none for the others
/// (which have no SPH term); every pair of a fluid particle has h.
struct SphCutoff<'a> {
    is_fluid: &'a [bool],
    h: f64,
}

impl PairCutoff for SphCutoff<'_> {
    #[inline]
    fn cutoff(&self, i: usize, j: usize) -> f64 {
        if self.is_fluid[i] || self.is_fluid[j] {
            self.h
        } else {
            0.0
        }
    }

    #[inline]
    fn whole_row(&self, i: usize) -> bool {
        self.is_fluid[i]
    }
}

/// What the fluid and walls measured for the pair list's rebuild tests before the solids
/// moved (see [`SphModule::fluid_pass_ready`]): their departures from the flow if the flow's
/// test held for them, else their displacements, for which the plain test held.
#[derive(Clone, Copy, Debug)]
pub struct FluidFirst {
    from_flow: Option<Departures>,
    from_build: Option<Departures>,
}

/// What the rates' input takes from a `SphModule`: the velocities of the sums, the walls'
/// viscous velocity (if extrapolated) and M (with the viscosity correction). A macro, so
/// that it borrows those fields alone.
macro_rules! inputs {
    ($m:expr) => {
        (
            &$m.v_sum[..],
            ($m.wall_velocity == WallVelocity::Extrapolated).then_some(&$m.v_viscous[..]),
            ($m.viscosity_correction && $m.params.viscosity > 0.0).then_some(&$m.moment[..]),
        )
    };
}
use inputs;

/// The input of the rates: the particles' (kinds, positions, masses, densities), the solids'
/// (radii, angular velocities) if they spin, and the module's (velocities of the sums, the
/// walls' viscous velocity, M; see `SphModule::inputs`).
fn rates_input<'a>(
    b: &'a SimBox,
    (kind, position, mass, density): (&'a [ParticleKind], &'a [DVec3], &'a [f64], &'a [f64]),
    spin: Option<(&'a [f64], &'a [DVec3])>,
    (v, viscous, moment): (&'a [DVec3], Option<&'a [DVec3]>, Option<&'a [f64]>),
) -> SphInput<'a> {
    let mut input = SphInput::plain(b, kind, position, v, mass, density);
    if let Some(vv) = viscous {
        input.viscous_velocity = vv;
    }
    input.solid_spin = spin;
    input.viscous_moment = moment;
    input
}

/// [`rates_input`] of every particle of `p`, with the solids' spin if `spin`.
fn store_input<'a>(
    b: &'a SimBox,
    p: &'a ParticleStore,
    spin: bool,
    module: (&'a [DVec3], Option<&'a [DVec3]>, Option<&'a [f64]>),
) -> SphInput<'a> {
    let spin = spin.then_some((&p.radius[..], &p.angular_velocity[..]));
    rates_input(b, (&p.kind, &p.position, &p.mass, &p.density), spin, module)
}

/// Whether a particle of kind `kind` has its density integrated (continuity) rather than set
/// by a sum or an extrapolation.
fn integrates_density(sph: &Sph, kind: ParticleKind) -> bool {
    match (sph.density, kind) {
        (DensityMethod::Summation, _) => false,
        (DensityMethod::Continuity, ParticleKind::Fluid) => true,
        (DensityMethod::Continuity, ParticleKind::Solid) => sph.solid_density == SolidDensity::Continuity,
        (DensityMethod::Continuity, ParticleKind::Wall) => sph.wall_density == WallDensity::Continuity,
    }
}
