//! How far the coupling's pair lists reach: the skin of the SPH list and the cutoff and skin
//! of the DEM list. The modules that build the lists (`sph`, `dem`) and the step plan that
//! refuses a periodic box they do not fit (a pair's nearest image must be unique) all read
//! them here, so neither side imports the other.

use floc_dem_contact::ContactLaw;

/// The SPH pair list's skin, as a fraction of the kernel support h: the list reaches
/// (1 + this) h, which must stay within half a periodic length (`step_plan` refuses a scene
/// where it does not).
pub(crate) const SKIN_PER_SUPPORT: f64 = 0.2;

/// The DEM pair list's cutoff and skin (m) for primaries of largest radius `rmax` (m): a
/// pair is listed out to contact, 2 rmax, plus the adhesive reach of `law` (JKR's |δ_c| at
/// the pair's effective radius rmax/2, zero for Hertz and DMT). Primaries move ~U Δt a step,
/// so a skin of half a radius keeps rebuilds to one in several sub-steps.
pub(crate) fn pair_cutoff_and_skin(law: &ContactLaw, rmax: f64) -> (f64, f64) {
    (2.0 * rmax + law.reach(rmax / 2.0), 0.5 * rmax)
}
