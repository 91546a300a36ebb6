//! The DEM path: contact forces over a pair list of the solids, velocity-Verlet integration
//! with rotation, sub-stepped inside the outer step.
//!
//! Integration (per DEM sub-step of length h, for every primary):
//!
//! ```text
//! v += (F/m) h/2,  ω += (T/I) h/2        (I = 2/5 m R², solid sphere)
//! x += v h  (wrapped)
//! F, T ← contacts at the new positions with the half-step velocities (+ external force)
//! v += (F/m) h/2,  ω += (T/I) h/2
//! ```
//!
//! Forces on each primary are summed in the fixed order of the pair list, so a run does not
//! depend on the thread count.

use floc_analysis::{find_aggregates, summarize, wall_normal_spread, Summary};
use floc_core::scene::{Hydrodynamics, Scene};
use floc_core::{DVec3, Derived, ParticleKind, ParticleStore, SimBox};
use floc_dem_contact::{Body, ContactHistory, ContactLaw, ContactState, PairConstants, WallPlane, WALL_BASE};
use floc_neighbour::{NeighbourError, PairList, PlaneShear, DEM_PARALLEL_MIN};
use std::cmp::Ordering;

use crate::pair_reach::pair_cutoff_and_skin;
use crate::step_plan::StepPlan;
use crate::stokes::StokesDrag;

/// Number of row chunks of the contact loop from [`DEM_PARALLEL_MIN`] pairs on.
const CHUNKS: usize = 8;

/// One contact's share for one primary: (index into `solids`, force N, torque N·m).
type Contribution = (u32, DVec3, DVec3);

/// The rebuild test that vouches for the pair list through the current outer step (see
/// [`DemModule::keep_or_rebuild_list`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ListTest {
    /// Every primary within half the skin of where the list was built.
    HalfSkin,
    /// Every primary within the flow budget of its build position carried by the Couette
    /// flow ([`PlaneShear`], the test of [`PairList::needs_rebuild_in_shear`]).
    Flow,
}

/// What the contact loop did, summed over the force evaluations since the run began (one a
/// sub-step, and the first; kept in checkpoints): the counts a cost per contact is read against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ContactCounts {
    /// Contact-force evaluations.
    pub evaluations: u64,
    /// Listed primary pairs visited (each one a distance test).
    pub listed_pairs: u64,
    /// Primary pairs in contact after the evaluation (JKR contacts in tension included).
    pub touching: u64,
    /// Primary–wall contacts.
    pub wall_contacts: u64,
    /// Newton steps of the JKR contact radii (`NormalContact::root_steps`).
    pub jkr_root_steps: u64,
}

impl ContactCounts {
    /// Each count per evaluation (zero before the first): listed pairs, touching pairs,
    /// wall contacts, JKR Newton steps.
    pub fn per_evaluation(&self) -> [f64; 4] {
        let n = self.evaluations.max(1) as f64;
        [
            self.listed_pairs,
            self.touching,
            self.wall_contacts,
            self.jkr_root_steps,
        ]
        .map(|c| c as f64 / n)
    }
}

/// State of the DEM module.
#[derive(Clone, Debug)]
pub struct DemModule {
    /// Store indices of the primaries.
    pub solids: Vec<usize>,
    /// Solid–solid contact law.
    pub law: ContactLaw,
    /// The law's constants of every pair when all primaries have one radius and one mass
    /// (the builder's monodisperse primaries): computed once, not per contact.
    pair_constants: Option<PairConstants>,
    /// Wall planes (empty without walls or with wall contact off).
    pub walls: Vec<WallPlane>,
    /// Contact histories.
    pub history: ContactHistory,
    /// Pair list over the primaries (indices into `solids`).
    pub pairs: PairList,
    /// The Couette flow of a moving top wall, which the pair list's rebuild test allows for:
    /// primaries carried by it stay neighbours for about U/(γ̇ reach) times longer than they
    /// stay within half the skin of where they were.
    shear: Option<PlaneShear>,
    /// Time since the pair list was built, s.
    pub(crate) pair_age: f64,
    /// The test that vouches for the list through this outer step, and whether every
    /// primary's path fits it (else each is tested on its own, see `choose_coasting`).
    list_test: ListTest,
    list_fits_all: bool,
    /// Largest centre distance at which two primaries interact (by contact or, with the
    /// Stokes coupling, by their squeeze film), m: the pair list's cutoff.
    pub cutoff: f64,
    /// Largest centre distance at which two primaries can touch (JKR reach included), m.
    contact_cutoff: f64,
    /// Contact force on each primary, N.
    pub force: Vec<DVec3>,
    /// Contact torque on each primary, N·m.
    pub torque: Vec<DVec3>,
    /// Impulse of the solid–wall contacts since it was last taken, N·s.
    pub wall_impulse: DVec3,
    /// Solid–wall contact force of the last evaluation (total), N.
    pub wall_force: DVec3,
    /// Angular velocity of each primary when the fluid torque was last evaluated, rad/s.
    pub spin_at_evaluation: Vec<DVec3>,
    /// Displacement of each primary over the sub-steps of the current outer step, m (reset
    /// by [`DemModule::substeps_of_step`]).
    pub step_displacement: Vec<DVec3>,
    /// Moment of inertia of each primary, kg·m².
    pub inertia: Vec<f64>,
    /// Half a sub-step over each primary's mass and moment of inertia, s/kg and s/(kg·m²):
    /// the kicks' factors, divided once rather than twice a sub-step.
    half_kick: Vec<(f64, f64)>,
    /// Contact reach of each primary against the walls (the walls share one law), m.
    wall_reach: Vec<f64>,
    /// The gap within which a primary interacts with a wall (contact or squeeze film), m.
    wall_list_reach: Vec<f64>,
    /// The liquid's drag on the primaries (`coupling.hydrodynamics: Stokes` with a fluid).
    pub stokes: Option<StokesDrag>,
    /// Scratch: each primary's displacement over the sub-step under way (the squeeze films
    /// read it; zero for primaries that do not take the sub-steps).
    substep_dx: Vec<DVec3>,
    /// The constant force on each primary (`solids.body_force` times its mass, plus its own
    /// `force` of an explicit placement), N; empty when all are zero.
    external: Vec<DVec3>,
    /// Whether each primary is held in place (`held` of an explicit placement): it neither
    /// moves nor turns. Empty when none is.
    held: Vec<bool>,
    /// Scratch: the contact contributions of each chunk of the pair loop.
    contributions: Vec<Vec<Contribution>>,
    /// The primaries (indices into `solids`) that may touch a wall before the pair list is
    /// rebuilt: within their wall reach plus the skin of a wall when the list was last
    /// built. Every other primary's wall slots are empty.
    near_wall: Vec<u32>,
    /// Whether each primary may touch something before the next rebuild: it has a neighbour
    /// in the pair list or is in `near_wall`.
    may_touch: Vec<bool>,
    /// The pair list's rows with a neighbour (most rows of a dispersed suspension have none).
    listed_rows: Vec<u32>,
    /// [`PairList::builds`] when `near_wall`, `may_touch` and `listed_rows` were found (0 =
    /// never).
    near_wall_build: u64,
    /// The primaries that coast through the current outer step (see
    /// [`DemModule::substeps_of_step`]), and the others, which are sub-stepped.
    coasting: Vec<u32>,
    stepped: Vec<u32>,
    /// Whether primaries may coast (see `choose_coasting`; on by default). Off, every primary
    /// takes every sub-step: the plain scheme, kept to check the other against.
    pub coast: bool,
    /// Primary-steps coasted since the run began (kept in checkpoints), and steps in which a
    /// rebuild brought the coasting primaries back to the sub-steps (since the module was made).
    pub coasted: u64,
    /// See `coasted`.
    pub catch_ups: u64,
    /// Outer steps taken by the DEM since the run began (kept in checkpoints).
    pub outer_steps: u64,
    /// What the contact loop did since the run began (kept in checkpoints).
    pub counts: ContactCounts,
    /// The store range of the primaries when they are contiguous in it (as the builder lays
    /// them out): the sub-step loops then run on slices, in parallel for many primaries.
    contiguous: Option<std::ops::Range<usize>>,
    /// Whether primaries rotate.
    pub rotation: bool,
    /// Sub-step length, s.
    pub substep: f64,
    /// Sub-steps per outer step.
    pub substeps: u32,
    /// Height of the channel between the walls (bottom wall at y = 0), m; None without walls.
    channel_height: Option<f64>,
    positions: Vec<DVec3>,
}

/// Aggregate measures of the primaries at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct DemSample {
    /// Summary measures.
    pub summary: Summary,
    /// Aggregate id (0-based, in order of the smallest member) of every primary, in store order of `solids`.
    pub aggregate_of: Vec<usize>,
    /// Translational kinetic energy of the primaries, J.
    pub kinetic_energy: f64,
    /// Rotational kinetic energy of the primaries, J.
    pub rotational_energy: f64,
    /// Solid–solid contacts.
    pub contacts: usize,
    /// The primaries' root-mean-square distance from the mid-plane over the channel height
    /// ([`wall_normal_spread`]); None without walls.
    pub wall_normal_spread: Option<f64>,
}

fn solids_spin(p: &ParticleStore, n: usize) -> Vec<DVec3> {
    let s: Vec<DVec3> = p
        .indices_of(ParticleKind::Solid)
        .into_iter()
        .map(|i| p.angular_velocity[i])
        .collect();
    debug_assert_eq!(s.len(), n);
    s
}

impl DemModule {
    /// The DEM module of a validated scene with solids, stepped as `plan` says (its sub-steps,
    /// its contact laws and shear flow), over the built particles.
    pub fn new(
        scene: &Scene,
        derived: &Derived,
        plan: &StepPlan,
        particles: &ParticleStore,
    ) -> Result<Self, NeighbourError> {
        let so = scene.solids.as_ref().expect("DEM needs solids");
        let laws = plan
            .contact_laws
            .expect("a plan with solids has their contact laws");
        let law = laws.pair;
        let solids = particles.indices_of(ParticleKind::Solid);
        let rmax = solids.iter().map(|&i| particles.radius[i]).fold(0.0, f64::max);
        let mut walls = Vec::new();
        if let Some(wall_law) = laws.wall {
            let h = scene.domain.size[1];
            let top = DVec3::new(derived.top_velocity, 0.0, 0.0);
            walls.push(WallPlane::new(DVec3::ZERO, DVec3::Y, DVec3::ZERO, wall_law));
            walls.push(WallPlane::new(DVec3::new(0.0, h, 0.0), -DVec3::Y, top, wall_law));
        }
        let (cutoff, skin) = pair_cutoff_and_skin(&law, rmax);
        let inertia = solids
            .iter()
            .map(|&i| 0.4 * particles.mass[i] * particles.radius[i].powi(2))
            .collect();
        let wall_reach: Vec<f64> = match walls.first() {
            Some(w) => solids.iter().map(|&i| w.law.reach(particles.radius[i])).collect(),
            None => Vec::new(),
        };
        let n = solids.len();
        let substeps = plan.dem_substeps.max(1);
        let inertia: Vec<f64> = inertia;
        let stokes = match (&scene.fluid, scene.hydrodynamics()) {
            (Some(f), Hydrodynamics::Stokes) => {
                let mass: Vec<f64> = solids.iter().map(|&i| particles.mass[i]).collect();
                let radius: Vec<f64> = solids.iter().map(|&i| particles.radius[i]).collect();
                let c = &scene.coupling;
                let film = c.lubrication.then_some(floc_hydro::Lubrication {
                    min_gap: c.lubrication_min_gap,
                    range: c.lubrication_range,
                });
                let h = derived.support.expect("a fluid has a support");
                Some(StokesDrag::new(
                    f.viscosity,
                    (&mass, &radius, &inertia),
                    plan.dt / substeps as f64,
                    film,
                    crate::stokes::self_disturbance_radius(scene.sph.kernel) * h,
                ))
            }
            _ => None,
        };
        let film = stokes.as_ref().map_or(0.0, |s| s.film_range());
        let contact_cutoff = cutoff;
        let cutoff = cutoff.max(2.0 * rmax + film);
        let wall_list_reach = wall_reach.iter().map(|&r| r.max(film)).collect();
        let body_force = DVec3::from_array(so.body_force);
        let explicit = match &so.placement {
            floc_core::scene::Placement::Explicit(list) => &list[..],
            floc_core::scene::Placement::Random => &[],
        };
        let mut external: Vec<DVec3> = solids
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                body_force * particles.mass[i]
                    + explicit
                        .get(k)
                        .map_or(DVec3::ZERO, |e| DVec3::from_array(e.force))
            })
            .collect();
        if external.iter().all(|&f| f == DVec3::ZERO) {
            external.clear();
        }
        let held: Vec<bool> = match explicit.iter().any(|e| e.held) {
            true => explicit.iter().map(|e| e.held).collect(),
            false => Vec::new(),
        };
        let alike = |i: usize| (particles.radius[i], particles.mass[i]);
        let pair_constants = match solids.first() {
            Some(&first) if solids.iter().all(|&i| alike(i) == alike(first)) => {
                Some(law.pair_constants(alike(first), alike(first)))
            }
            _ => None,
        };
        let mut dem = DemModule {
            solids,
            law,
            pair_constants,
            walls,
            history: ContactHistory::default(),
            pairs: PairList::new(skin),
            shear: plan.shear,
            pair_age: 0.0,
            list_test: ListTest::HalfSkin,
            list_fits_all: false,
            cutoff,
            contact_cutoff,
            force: vec![DVec3::ZERO; n],
            torque: vec![DVec3::ZERO; n],
            wall_impulse: DVec3::ZERO,
            wall_force: DVec3::ZERO,
            spin_at_evaluation: solids_spin(particles, n),
            step_displacement: vec![DVec3::ZERO; n],
            half_kick: Vec::new(),
            inertia,
            wall_reach,
            wall_list_reach,
            stokes,
            substep_dx: Vec::new(),
            external,
            held,
            contributions: Vec::new(),
            near_wall: Vec::new(),
            may_touch: Vec::new(),
            listed_rows: Vec::new(),
            near_wall_build: 0,
            coasting: Vec::new(),
            stepped: Vec::new(),
            coast: true,
            coasted: 0,
            catch_ups: 0,
            outer_steps: 0,
            counts: ContactCounts::default(),
            contiguous: None,
            rotation: scene.dem.rotation,
            substep: plan.dt / substeps as f64,
            substeps,
            channel_height: scene.walls.as_ref().map(|_| scene.domain.size[1]),
            positions: Vec::with_capacity(n),
        };
        let kick = 0.5 * dem.substep;
        dem.half_kick = (dem.solids.iter().zip(&dem.inertia))
            .map(|(&i, &inertia)| (kick / particles.mass[i], kick / inertia))
            .collect();
        if let (Some(&first), Some(&last)) = (dem.solids.first(), dem.solids.last()) {
            if last + 1 - first == n {
                dem.contiguous = Some(first..last + 1);
            }
        }
        dem.compute_forces(&derived.sim_box, particles, 0.0)?;
        Ok(dem)
    }

    /// Contact forces and torques at the current positions and velocities, advancing each
    /// contact's tangential history by `dt` (0 for an initial evaluation).
    pub fn compute_forces(&mut self, b: &SimBox, p: &ParticleStore, dt: f64) -> Result<(), NeighbourError> {
        self.evaluate(b, p, dt, None)
    }

    /// [`compute_forces`](Self::compute_forces); with `only` = Some(primaries), for those
    /// alone: the caller guarantees that the pair list needs no rebuild and that every other
    /// primary has no neighbour in it and is far from the walls (its force stays zero).
    fn evaluate(
        &mut self,
        b: &SimBox,
        p: &ParticleStore,
        dt: f64,
        only: Option<&[u32]>,
    ) -> Result<(), NeighbourError> {
        let cutoff = self.cutoff;
        match only {
            Some(only) => {
                for &k in only {
                    let k = k as usize;
                    self.positions[k] = p.position[self.solids[k]];
                    self.force[k] = self.external.get(k).copied().unwrap_or(DVec3::ZERO);
                    self.torque[k] = DVec3::ZERO;
                }
            }
            None => {
                self.positions.clear();
                match &self.contiguous {
                    Some(range) => self.positions.extend_from_slice(&p.position[range.clone()]),
                    None => self.positions.extend(self.solids.iter().map(|&i| p.position[i])),
                }
                let rebuilt = match &self.shear {
                    Some(shear) => self.pairs.update_in_shear(
                        b,
                        &self.positions,
                        cutoff,
                        |_, _| cutoff,
                        shear,
                        self.pair_age,
                    )?,
                    None => self.pairs.update(b, &self.positions, cutoff, |_, _| cutoff)?,
                };
                if rebuilt {
                    self.pair_age = 0.0;
                }
                match self.external.is_empty() {
                    true => self.force.iter_mut().for_each(|f| *f = DVec3::ZERO),
                    false => self.force.copy_from_slice(&self.external),
                }
                self.torque.iter_mut().for_each(|t| *t = DVec3::ZERO);
            }
        }
        self.sync_to_list(p);
        let DemModule {
            solids,
            law,
            walls,
            history,
            pairs,
            force,
            torque,
            positions,
            wall_force,
            wall_reach,
            contributions,
            near_wall,
            listed_rows,
            contact_cutoff,
            counts,
            pair_constants,
            ..
        } = self;
        *wall_force = DVec3::ZERO;
        let solids: &[usize] = solids;
        let body = |k: usize| {
            let i = solids[k];
            Body {
                velocity: p.velocity[i],
                angular_velocity: p.angular_velocity[i],
                radius: p.radius[i],
                mass: p.mass[i],
            }
        };
        // Pair contacts, in row chunks on the rayon pool from DEM_PARALLEL_MIN pairs.
        let rows = pairs.rows();
        let slot = pairs.len();
        let ctx = ContactRows {
            law: &*law,
            constants: pair_constants.as_ref(),
            pairs: &*pairs,
            sim_box: b,
            positions: &*positions,
            cutoff: *contact_cutoff,
            dt,
        };
        let pair_slots = &mut history.slots_mut()[..slot];
        counts.evaluations += 1;
        counts.listed_pairs += slot as u64;
        if slot < DEM_PARALLEL_MIN {
            // Row by row in list order, the empty ones skipped.
            for &r in listed_rows.iter() {
                let r = r as usize;
                let slots = &mut pair_slots[ctx.pairs.row_start(r)..ctx.pairs.row_start(r + 1)];
                let (touching, root_steps) = ctx.run(&body, r..r + 1, slots, |k, f, t| {
                    force[k] += f;
                    torque[k] += t;
                });
                counts.touching += touching;
                counts.jkr_root_steps += root_steps;
            }
        } else {
            // Each chunk lists its contacts' contributions in pair order; applied chunk after
            // chunk, every primary receives them in the order of the serial loop above, so
            // the sums are the same for any chunking and thread count.
            use rayon::prelude::*;
            let mut pieces = Vec::with_capacity(CHUNKS);
            let mut rest = pair_slots;
            for c in 0..CHUNKS {
                let (r0, r1) = (c * rows / CHUNKS, (c + 1) * rows / CHUNKS);
                let (piece, tail) = rest.split_at_mut(ctx.pairs.row_start(r1) - ctx.pairs.row_start(r0));
                pieces.push((r0..r1, piece));
                rest = tail;
            }
            contributions.resize_with(CHUNKS, Vec::new);
            let (touching, root_steps) = pieces
                .into_par_iter()
                .zip(contributions.par_iter_mut())
                .map(|((range, slots), out)| {
                    out.clear();
                    ctx.run(&body, range, slots, |k, f, t| out.push((k as u32, f, t)))
                })
                .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
            counts.touching += touching;
            counts.jkr_root_steps += root_steps;
            for list in contributions.iter() {
                for &(k, f, t) in list {
                    force[k as usize] += f;
                    torque[k as usize] += t;
                }
            }
        }
        for &k in near_wall.iter() {
            let (k, i) = (k as usize, solids[k as usize]);
            for (w, wall) in walls.iter().enumerate() {
                let idx = slot + k * walls.len() + w;
                if wall.gap(p.position[i], p.radius[i]) > wall_reach[k] {
                    history.clear_slot(idx);
                    continue;
                }
                let mut state = history.slot(idx);
                let f = wall.contact_within(&mut state, p.position[i], &body(k), dt, wall_reach[k]);
                history.set_slot(idx, state);
                if state.touching {
                    force[k] += f.force;
                    torque[k] += f.torque_i;
                    *wall_force += f.force;
                    counts.wall_contacts += 1;
                    counts.jkr_root_steps += f.root_steps as u64;
                }
            }
        }
        Ok(())
    }

    /// Brings what follows the pair list up to its last build: the contact histories (slots
    /// re-keyed to the new pairs), the primaries near a wall and those that may touch
    /// something. Does nothing if they already follow it.
    fn sync_to_list(&mut self, p: &ParticleStore) {
        let DemModule {
            solids,
            walls,
            history,
            pairs,
            wall_list_reach,
            near_wall,
            may_touch,
            listed_rows,
            near_wall_build,
            ..
        } = self;
        if !history.is_aligned_to(pairs.builds()) {
            let id = |k: usize| p.id[solids[k]];
            let pair_keys = (0..pairs.rows()).flat_map(|r| {
                let (a, js) = pairs.row(r);
                js.iter()
                    .map(move |&j| ContactHistory::key(id(a), id(j as usize)))
            });
            let n_walls = walls.len() as u64;
            let wall_keys = solids
                .iter()
                .flat_map(|&i| (0..n_walls).map(move |w| (p.id[i], WALL_BASE + w)));
            history.align(pairs.builds(), pair_keys.chain(wall_keys));
        }
        if *near_wall_build == pairs.builds() {
            return;
        }
        // Most primaries are far from both walls: only those that may reach one before the
        // next rebuild are tested, and the slots of the others emptied. Found from the
        // positions of the list's build (a resumed run finds the same): every primary stays
        // within half the skin of them along y until the next rebuild (the flow's test allows
        // no more, the Couette flow being along x).
        let slot = pairs.len();
        let margin = pairs.skin();
        let x0 = pairs.reference_positions();
        near_wall.clear();
        for (k, &i) in solids.iter().enumerate() {
            let near = walls
                .iter()
                .any(|w| w.gap(x0[k], p.radius[i]) <= wall_list_reach[k] + margin);
            if near {
                near_wall.push(k as u32);
            } else {
                for w in 0..walls.len() {
                    history.clear_slot(slot + k * walls.len() + w);
                }
            }
        }
        may_touch.clear();
        may_touch.resize(solids.len(), false);
        for &k in near_wall.iter() {
            may_touch[k as usize] = true;
        }
        for (a, j) in pairs.pairs() {
            may_touch[a] = true;
            may_touch[j] = true;
        }
        listed_rows.clear();
        listed_rows.extend((0..pairs.rows() as u32).filter(|&r| !pairs.row(r as usize).1.is_empty()));
        *near_wall_build = pairs.builds();
    }

    /// Advances the primaries by one sub-step of length `h` (velocity Verlet, see module doc),
    /// adding their displacement to `step_displacement`.
    ///
    /// Only the `stepped` primaries move; should one of them move so far that the pair list
    /// needs a rebuild (`done` sub-steps before this one), the coasting ones are first brought
    /// to this sub-step and every primary is sub-stepped from then on.
    fn substep_once(
        &mut self,
        b: &SimBox,
        p: &mut ParticleStore,
        h: f64,
        done: u32,
    ) -> Result<(), NeighbourError> {
        self.wall_impulse += self.wall_force * (0.5 * h);
        debug_assert!(h == self.substep);
        if self.stokes.is_some() {
            // Kick, drag and drift together, then the squeeze films (see `crate::stokes`).
            self.move_primaries(b, p, None);
            self.drift_in_liquid(b, p, h);
            self.lubricate(b, p, h);
        } else {
            self.move_primaries(b, p, Some(h));
        }
        self.pair_age += h;
        if !self.coasting.is_empty() && self.stepped_need_rebuild(b, p) {
            self.catch_ups += 1;
            self.coasted -= self.coasting.len() as u64;
            self.coast(b, p, (done + 1) as f64 * h);
            self.coasting.clear();
            self.stepped.clear();
            let held = &self.held;
            self.stepped.extend(
                (0..self.solids.len() as u32).filter(|&k| !held.get(k as usize).copied().unwrap_or(false)),
            );
        }
        if self.coasting.is_empty() {
            self.evaluate(b, p, h, None)?;
        } else {
            let stepped = std::mem::take(&mut self.stepped);
            let r = self.evaluate(b, p, h, Some(&stepped));
            self.stepped = stepped;
            r?;
        }
        self.wall_impulse += self.wall_force * (0.5 * h);
        self.move_primaries(b, p, None);
        Ok(())
    }

    /// Whether a stepped primary fails the test that vouches for the list through this step:
    /// it has moved more than half the skin since the list was built (the test of
    /// [`PairList::needs_rebuild`]), or departed from the flow by more than its budget.
    fn stepped_need_rebuild(&self, b: &SimBox, p: &ParticleStore) -> bool {
        match (self.list_test, &self.shear) {
            (ListTest::Flow, Some(shear)) => {
                let budget = self.pairs.flow_budget(shear, self.pair_age);
                // A used-up (or NaN) budget fails every primary.
                let limit = if budget >= 0.0 { budget * budget } else { -1.0 };
                self.stepped.iter().any(|&k| {
                    let (k, x) = (k as usize, p.position[self.solids[k as usize]]);
                    // NaN fails too.
                    let departure = self
                        .pairs
                        .departure_from_flow_squared(b, k, x, shear, self.pair_age);
                    !matches!(
                        departure.partial_cmp(&limit),
                        Some(Ordering::Less | Ordering::Equal)
                    )
                })
            }
            _ => self.stepped.iter().any(|&k| {
                let k = k as usize;
                self.pairs
                    .moved_beyond_half_skin(b, k, p.position[self.solids[k]])
            }),
        }
    }

    /// Whether primary `k`, moving at its velocity from now to the end of the step (`t`
    /// seconds), stays within 0.9 of the allowance of `test` at the end of the step at both
    /// ends, and so (its departure being convex in time, the allowance falling) throughout.
    /// NaN fails.
    ///
    /// Under the liquid's drag the path is x + u s + (v − u) τ (1 − e^{−s/τ}): it lies in the
    /// parallelogram spanned by u t and (v − u) τ (1 − e^{−t/τ}), whose four corners are
    /// tested instead (the departure being affine in position and time, and the allowance
    /// convex, the path then fits).
    fn path_fits(&self, b: &SimBox, p: &ParticleStore, k: usize, test: ListTest, t: f64) -> bool {
        let i = self.solids[k];
        let now = p.position[i];
        let (age, later) = (self.pair_age, self.pair_age + t);
        let mut points = [(now, age); 4];
        let ends = match &self.stokes {
            None => {
                points[1] = (now + p.velocity[i] * t, later);
                &points[..2]
            }
            Some(st) => {
                let f = self.external.get(k).copied().unwrap_or(DVec3::ZERO);
                let u = st.liquid_velocity(k) + f * (st.relaxation_time[k].0 / p.mass[i]);
                let slip = (p.velocity[i] - u) * st.relaxation_over(k, t).0.reach;
                points[1] = (now + slip, age);
                points[2] = (now + u * t, later);
                points[3] = (now + u * t + slip, later);
                &points[..]
            }
        };
        match (test, &self.shear) {
            (ListTest::HalfSkin, _) => {
                let x0 = self.pairs.reference_positions()[k];
                let limit = (0.45 * self.pairs.skin()).powi(2);
                ends.iter()
                    .all(|&(x, _)| b.min_image(x - x0).length_squared() <= limit)
            }
            (ListTest::Flow, Some(shear)) => {
                // The allowance falls with the list's age: its value at the end of the step
                // holds throughout, for both ends.
                let allowed = 0.9 * self.pairs.flow_budget(shear, self.pair_age + t);
                ends.iter().all(|&(x, age)| {
                    // Squared, as the half-skin test: no root per primary.
                    allowed >= 0.0
                        && self.pairs.departure_from_flow_squared(b, k, x, shear, age) <= allowed * allowed
                })
            }
            (ListTest::Flow, None) => false,
        }
    }

    /// Picks the test that vouches for the pair list through this outer step: the half-skin
    /// test if every primary's path to the end of the step (at its velocity now) fits it, else
    /// the flow's. If neither fits, rebuilds the list now, before anything moved, rather than
    /// during the sub-steps, where a rebuild brings every coasting primary back to them for
    /// the rest of the step.
    fn keep_or_rebuild_list(&mut self, b: &SimBox, p: &ParticleStore) -> Result<(), NeighbourError> {
        let t = self.substeps as f64 * self.substep;
        let n = self.solids.len();
        let all_fit = |dem: &Self, test| (0..n).all(|k| dem.path_fits(b, p, k, test, t));
        let fits = |dem: &Self| {
            if all_fit(dem, ListTest::HalfSkin) {
                Some(ListTest::HalfSkin)
            } else if dem.shear.is_some() && all_fit(dem, ListTest::Flow) {
                Some(ListTest::Flow)
            } else {
                None
            }
        };
        let (test, all) = match fits(self) {
            Some(test) => (test, true),
            None => {
                self.positions.clear();
                self.positions.extend(self.solids.iter().map(|&i| p.position[i]));
                let cutoff = self.cutoff;
                self.pairs.build(b, &self.positions, cutoff, |_, _| cutoff)?;
                self.pair_age = 0.0;
                // A primary too fast for either: the half-skin test, primary by primary.
                fits(self).map_or((ListTest::HalfSkin, false), |test| (test, true))
            }
        };
        (self.list_test, self.list_fits_all) = (test, all);
        Ok(())
    }

    /// Moves every coasting primary by its whole displacement over this step: v t, or under
    /// the liquid's drag the exact relaxation over t (velocity and spin with it).
    fn coast(&mut self, b: &SimBox, p: &mut ParticleStore, t: f64) {
        for &k in &self.coasting {
            let (k, i) = (k as usize, self.solids[k as usize]);
            let dx = match &mut self.stokes {
                None => p.velocity[i] * t,
                Some(st) => {
                    // A constant force f shifts the velocity the drag relaxes to by f τ/m; its
                    // own impulse f t is no part of the drag's.
                    let (mut impulse, mut angular) = (st.impulse[k], st.angular_impulse[k]);
                    let f = self.external.get(k).copied().unwrap_or(DVec3::ZERO);
                    let bias = f * (st.relaxation_time[k].0 / p.mass[i]);
                    let dx = st.drift(
                        (k, bias),
                        (&mut p.velocity[i], &mut p.angular_velocity[i]),
                        (p.mass[i], self.inertia[k]),
                        st.relaxation_over(k, t),
                        t,
                        self.rotation,
                        (&mut impulse, &mut angular),
                    );
                    impulse -= f * t;
                    (st.impulse[k], st.angular_impulse[k]) = (impulse, angular);
                    dx
                }
            };
            self.step_displacement[k] = dx;
            p.position[i] = b.wrap(p.position[i] + dx);
        }
    }

    /// Moves every stepped primary by one sub-step `h` under the liquid's drag (see
    /// [`StokesDrag::drift`]), adding the displacement to `step_displacement`.
    fn drift_in_liquid(&mut self, b: &SimBox, p: &mut ParticleStore, h: f64) {
        let Some(st) = &mut self.stokes else {
            return;
        };
        // The impulses are moved out (not copied) while the rest of the drag is read.
        let (mut impulse, mut angular) = (
            std::mem::take(&mut st.impulse),
            std::mem::take(&mut st.angular_impulse),
        );
        let st = &*st;
        let (inertia, rotation) = (&self.inertia, self.rotation);
        self.substep_dx.resize(self.solids.len(), DVec3::ZERO);
        // Primary k: (velocity, spin), (position, displacement over the step and over this
        // sub-step), its impulses, its mass.
        type Moving<'a> = (
            (&'a mut DVec3, &'a mut DVec3),
            (&'a mut DVec3, &'a mut DVec3, &'a mut DVec3),
        );
        let one = |k: usize, ((v, w), (x, d, s)): Moving, (j, l): (&mut DVec3, &mut DVec3), m: f64| {
            let r = st.substep_relaxation(k);
            let dx = st.drift((k, DVec3::ZERO), (v, w), (m, inertia[k]), r, h, rotation, (j, l));
            *d += dx;
            *s = dx;
            *x = b.wrap(*x + dx);
        };
        match self.contiguous.clone() {
            Some(range)
                if self.stepped.len() == self.solids.len() && self.solids.len() >= DEM_PARALLEL_MIN =>
            {
                use rayon::prelude::*;
                p.velocity[range.clone()]
                    .par_iter_mut()
                    .zip(p.angular_velocity[range.clone()].par_iter_mut())
                    .zip(p.position[range.clone()].par_iter_mut())
                    .zip(self.step_displacement.par_iter_mut())
                    .zip(self.substep_dx.par_iter_mut())
                    .zip(impulse.par_iter_mut().zip(angular.par_iter_mut()))
                    .zip(p.mass[range].par_iter())
                    .enumerate()
                    .with_min_len(256)
                    .for_each(|(k, (((((vw, x), d), s), j), &m))| one(k, ((vw.0, vw.1), (x, d, s)), j, m));
            }
            _ => {
                for &k in &self.stepped {
                    let (k, i) = (k as usize, self.solids[k as usize]);
                    let moving = (
                        (&mut p.velocity[i], &mut p.angular_velocity[i]),
                        (
                            &mut p.position[i],
                            &mut self.step_displacement[k],
                            &mut self.substep_dx[k],
                        ),
                    );
                    one(k, moving, (&mut impulse[k], &mut angular[k]), p.mass[i]);
                }
            }
        }
        let st = self.stokes.as_mut().expect("checked above");
        (st.impulse, st.angular_impulse) = (impulse, angular);
    }

    /// The squeeze films over the sub-step `h` just drifted (see `crate::stokes`): between the
    /// listed pairs of primaries not in contact, then between the primaries near a wall and
    /// that wall, pair after pair in list order.
    ///
    /// A film is stiffer than the sub-step can follow (its time m/ζ_f falls to 4e-8 s at a gap
    /// of a/100) and must not stop the pair against the forces that push it: it acts as a force
    /// f within the drag's exact relaxation, taken implicitly from the gap's change over the
    /// step. The relaxation with a constant force f added moves a primary by
    /// (f/ζ)(h − τ(1 − e^{−h/τ})) more and changes its velocity by (f/ζ)(1 − e^{−h/τ}); the gap
    /// then changes by W = W0 − f k, k = Σ (1/ζ)(h − τ(1 − e^{−h/τ})) over the pair, and
    /// f = ζ_f W/h gives f = ζ_f W0/(h + ζ_f k): the quasi-static mobility of the pair,
    /// 1/(1 + ζ_f Σ 1/ζ), when the drag relaxes within the sub-step, and the film's own
    /// damping when it does not. A held primary is a partner of infinite resistance. The part
    /// of f h that the drag did not pass on to the primary's momentum is drag too, so the
    /// impulses the fluid receives keep momentum exact; a film against a wall adds f h to the
    /// walls' impulse.
    fn lubricate(&mut self, b: &SimBox, p: &mut ParticleStore, h: f64) {
        let Some(st) = &mut self.stokes else {
            return;
        };
        if st.lubrication.is_none() {
            return;
        }
        let (solids, pairs, history, held) = (&self.solids, &self.pairs, &self.history, &self.held);
        let dx = &mut self.substep_dx;
        let is_held = |k: usize| held.get(k).copied().unwrap_or(false);
        // 1/ζ, h − τ(1 − e^{−h/τ}) and 1 − e^{−h/τ} of primary k (mass m): how a force moves it
        // over the sub-step.
        let response = |st: &StokesDrag, k: usize, m: f64| {
            if is_held(k) {
                return (0.0, 0.0, 0.0);
            }
            let tau = st.relaxation_time[k].0;
            let r = st.substep_relaxation(k).0;
            (tau / m, h - r.reach, 1.0 - r.decay)
        };
        // Gives primary k the film force f (N) over the sub-step.
        let push = |st: &mut StokesDrag, dx: &mut [DVec3], p: &mut ParticleStore, k: usize, f: DVec3| {
            let i = solids[k];
            let (mobility, shift, kick) = response(st, k, p.mass[i]);
            if mobility == 0.0 {
                return;
            }
            let (dxk, dv) = (f * (mobility * shift), f * (mobility * kick));
            dx[k] += dxk;
            p.position[i] = b.wrap(p.position[i] + dxk);
            p.velocity[i] += dv;
            st.impulse[k] += dv * p.mass[i] - f * h;
        };
        for &r in &self.listed_rows {
            let r = r as usize;
            let (a, js) = pairs.row(r);
            for (n, &j) in js.iter().enumerate() {
                let j = j as usize;
                if history.slot(pairs.row_start(r) + n).touching {
                    continue;
                }
                let (ia, ij) = (solids[a], solids[j]);
                // The gap and the line of centres at the sub-step's start.
                let start = b.separation(p.position[ia] - dx[a], p.position[ij] - dx[j]);
                let dist = start.length();
                let (ra, rj) = (p.radius[ia], p.radius[ij]);
                let zeta = st.film_resistance(ra * rj / (ra + rj), dist - ra - rj);
                if zeta == 0.0 {
                    continue;
                }
                let normal = start / dist;
                let w0 = (dx[j] - dx[a]).dot(normal);
                let (ma, ha, _) = response(st, a, p.mass[ia]);
                let (mj, hj, _) = response(st, j, p.mass[ij]);
                let f = zeta * w0 / (h + zeta * (ma * ha + mj * hj));
                push(st, dx, p, a, normal * f);
                push(st, dx, p, j, normal * -f);
            }
        }
        let slot = pairs.len();
        for &k in &self.near_wall {
            let (k, i) = (k as usize, solids[k as usize]);
            for (w, wall) in self.walls.iter().enumerate() {
                if is_held(k) || history.slot(slot + k * self.walls.len() + w).touching {
                    continue;
                }
                let a = p.radius[i];
                let zeta = st.film_resistance(a, wall.gap(p.position[i] - dx[k], a));
                if zeta == 0.0 {
                    continue;
                }
                let normal = wall.shape.normal;
                let w0 = dx[k].dot(normal);
                let (m, shift, _) = response(st, k, p.mass[i]);
                let f = -zeta * w0 / (h + zeta * m * shift);
                push(st, dx, p, k, normal * f);
                self.wall_impulse += normal * (f * h);
            }
        }
    }

    /// Splits the primaries into those that coast through this step and those that are
    /// sub-stepped. A primary coasts when the pair list lists it with no other, it is far from
    /// the walls (see `near_wall`), and moving at its velocity to the end of the step keeps it
    /// within 0.9 of the allowance of the step's list test (see `keep_or_rebuild_list`; 0.45
    /// skin of where the list was built for the half-skin test): then no contact force can act
    /// on it before the list is rebuilt, so its velocity and spin stay as they are and its
    /// sub-steps would only add up v h. In a dispersed suspension that is most primaries.
    fn choose_coasting(&mut self, b: &SimBox, p: &ParticleStore) {
        let n = self.solids.len();
        self.sync_to_list(p);
        self.coasting.clear();
        self.stepped.clear();
        let t = self.substeps as f64 * self.substep;
        // A dry primary under a constant force does not move in a straight line: it takes the
        // sub-steps. A held one does neither.
        let may_coast = self.coast && (self.external.is_empty() || self.stokes.is_some());
        for k in 0..n {
            if self.is_held(k) {
                continue;
            }
            let fits = self.list_fits_all || self.path_fits(b, p, k, self.list_test, t);
            if may_coast && !self.may_touch[k] && fits {
                self.coasting.push(k as u32);
            } else {
                self.stepped.push(k as u32);
            }
        }
    }

    /// Kicks every stepped primary with its contact force and torque over half a sub-step,
    /// then, with `drift` = Some(h), moves it by v h (adding that to `step_displacement`). On
    /// slices of the store, in parallel, when many contiguous primaries are all stepped; the
    /// same arithmetic either way.
    fn move_primaries(&mut self, b: &SimBox, p: &mut ParticleStore, drift: Option<f64>) {
        use rayon::prelude::*;
        let (force, torque, half_kick, rotation) =
            (&self.force, &self.torque, &self.half_kick, self.rotation);
        let one = |k: usize, v: &mut DVec3, w: &mut DVec3, x: &mut DVec3, d: &mut DVec3| {
            let (per_mass, per_inertia) = half_kick[k];
            *v += force[k] * per_mass;
            if rotation {
                *w += torque[k] * per_inertia;
            }
            if let Some(h) = drift {
                let dx = *v * h;
                *d += dx;
                *x = b.wrap(*x + dx);
            }
        };
        match self.contiguous.clone() {
            Some(range)
                if self.stepped.len() == self.solids.len() && self.solids.len() >= DEM_PARALLEL_MIN =>
            {
                p.velocity[range.clone()]
                    .par_iter_mut()
                    .zip(p.angular_velocity[range.clone()].par_iter_mut())
                    .zip(p.position[range].par_iter_mut())
                    .zip(self.step_displacement.par_iter_mut())
                    .enumerate()
                    .with_min_len(256)
                    .for_each(|(k, (((v, w), x), d))| one(k, v, w, x, d));
            }
            _ => {
                for &k in &self.stepped {
                    let (k, i) = (k as usize, self.solids[k as usize]);
                    one(
                        k,
                        &mut p.velocity[i],
                        &mut p.angular_velocity[i],
                        &mut p.position[i],
                        &mut self.step_displacement[k],
                    );
                }
            }
        }
    }

    /// The `substeps` sub-steps of one outer step; afterwards `step_displacement` holds each
    /// primary's displacement over the step.
    ///
    /// Primaries that no contact can reach during the step coast through it in one move (see
    /// `choose_coasting`); the others take the sub-steps.
    pub fn substeps_of_step(&mut self, b: &SimBox, p: &mut ParticleStore) -> Result<(), NeighbourError> {
        self.step_displacement.iter_mut().for_each(|d| *d = DVec3::ZERO);
        let h = self.substep;
        self.keep_or_rebuild_list(b, p)?;
        self.choose_coasting(b, p);
        self.coasted += self.coasting.len() as u64;
        self.outer_steps += 1;
        for s in 0..self.substeps {
            self.substep_once(b, p, h, s)?;
        }
        let t = self.substeps as f64 * h;
        self.coast(b, p, t);
        self.coasting.clear();
        self.drag_on_held(p, t);
        Ok(())
    }

    /// Whether primary `k` (an index into `solids`) is held in place (`held` of an explicit
    /// placement).
    #[inline]
    pub fn is_held(&self, k: usize) -> bool {
        self.held.get(k).copied().unwrap_or(false)
    }

    /// The liquid's drag on the held primaries over an outer step `t`: with the primary held
    /// at rest the drag is 6πμa u and the torque 8πμa³ ω/2 throughout, their impulses those
    /// times t.
    fn drag_on_held(&mut self, p: &ParticleStore, t: f64) {
        let Some(st) = &mut self.stokes else {
            return;
        };
        for (k, &held) in self.held.iter().enumerate() {
            if held {
                let i = self.solids[k];
                let (tau, tau_r) = st.relaxation_time[k];
                let u = st.liquid_velocity(k);
                st.impulse[k] += u * (p.mass[i] * t / tau);
                if self.rotation {
                    let spin = st.liquid_spin(k);
                    st.angular_impulse[k] += spin * (self.inertia[k] * t / tau_r);
                }
            }
        }
    }

    /// Time since the pair list was built, s.
    pub fn pair_age(&self) -> f64 {
        self.pair_age
    }

    /// The share of primary-steps that coasted since the run began (0 before a step).
    pub fn coasted_fraction(&self) -> f64 {
        let all = self.outer_steps * self.solids.len() as u64;
        if all == 0 {
            0.0
        } else {
            self.coasted as f64 / all as f64
        }
    }

    /// Solid–solid contacts as pairs of indices into `solids` (JKR contacts in tension included).
    pub fn contact_pairs(&self, p: &ParticleStore) -> Vec<(usize, usize)> {
        let index_of: std::collections::HashMap<u64, usize> = self
            .solids
            .iter()
            .enumerate()
            .map(|(k, &i)| (p.id[i], k))
            .collect();
        self.history
            .sorted()
            .into_iter()
            .filter(|(key, s)| s.touching && key.1 < WALL_BASE)
            .filter_map(|(key, _)| Some((*index_of.get(&key.0)?, *index_of.get(&key.1)?)))
            .collect()
    }

    /// Aggregate measures and energies of the primaries now.
    pub fn sample(&self, b: &SimBox, p: &ParticleStore) -> DemSample {
        let x: Vec<DVec3> = self.solids.iter().map(|&i| p.position[i]).collect();
        let r: Vec<f64> = self.solids.iter().map(|&i| p.radius[i]).collect();
        let m: Vec<f64> = self.solids.iter().map(|&i| p.mass[i]).collect();
        let contacts = self.contact_pairs(p);
        let aggs = find_aggregates(b, &x, &r, &m, &contacts);
        let mut aggregate_of = vec![0; x.len()];
        for (k, a) in aggs.iter().enumerate() {
            for &i in &a.members {
                aggregate_of[i] = k;
            }
        }
        let d = if r.is_empty() {
            1.0
        } else {
            2.0 * r.iter().sum::<f64>() / r.len() as f64
        };
        let summary = summarize(&aggs, d);
        let kinetic_energy = self
            .solids
            .iter()
            .map(|&i| 0.5 * p.mass[i] * p.velocity[i].length_squared())
            .sum();
        let rotational_energy = self
            .solids
            .iter()
            .zip(&self.inertia)
            .map(|(&i, &inertia)| 0.5 * inertia * p.angular_velocity[i].length_squared())
            .sum();
        DemSample {
            summary,
            aggregate_of,
            kinetic_energy,
            rotational_energy,
            contacts: contacts.len(),
            wall_normal_spread: self
                .channel_height
                .map(|h| wall_normal_spread(x.iter().map(|x| x.y), h)),
        }
    }
}

/// What the contact loop over pair-list rows reads.
#[derive(Clone, Copy)]
struct ContactRows<'a> {
    law: &'a ContactLaw,
    constants: Option<&'a PairConstants>,
    pairs: &'a PairList,
    sim_box: &'a SimBox,
    positions: &'a [DVec3],
    cutoff: f64,
    dt: f64,
}

impl ContactRows<'_> {
    /// The contacts of rows `range` (their history slots in `slots`, in list order): each
    /// touching pair hands `add(primary, force, torque)` its two shares, in pair order.
    /// Returns the pairs touching and the JKR Newton steps taken.
    #[inline]
    fn run(
        &self,
        body: &impl Fn(usize) -> Body,
        range: std::ops::Range<usize>,
        slots: &mut [ContactState],
        mut add: impl FnMut(usize, DVec3, DVec3),
    ) -> (u64, u64) {
        let ContactRows {
            law,
            constants,
            pairs,
            sim_box,
            positions,
            cutoff,
            dt,
        } = *self;
        let (mut k, mut touching, mut root_steps) = (0, 0, 0);
        for r in range {
            let (a, js) = pairs.row(r);
            // Most rows of a dispersed suspension are empty: no body to load for them.
            if js.is_empty() {
                continue;
            }
            let ba = body(a);
            for &j in js {
                let state = &mut slots[k];
                k += 1;
                let j = j as usize;
                let rij = sim_box.separation(positions[a], positions[j]);
                // Pairs beyond contact range (JKR reach included) hold no contact.
                if rij.length_squared() > cutoff * cutoff {
                    if state.touching {
                        *state = ContactState::default();
                    }
                    continue;
                }
                let f = match constants {
                    Some(c) => law.pair_forces_with(c, state, rij, &ba, &body(j), dt),
                    None => law.pair_forces(state, rij, &ba, &body(j), dt),
                };
                if state.touching {
                    add(a, f.force, f.torque_i);
                    add(j, -f.force, f.torque_j);
                    touching += 1;
                    root_steps += f.root_steps as u64;
                } else {
                    *state = ContactState::default();
                }
            }
        }
        (touching, root_steps)
    }
}
