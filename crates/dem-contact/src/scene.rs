//! The contact laws of a scene's primaries (`solids` of the scene model): between two
//! primaries, and between a primary and a wall plane. The one place a scene becomes a
//! [`ContactLaw`]; the stepper, the time-step bounds and `floc contact` all take it here.
//!
//! - effective moduli E = [(1 − ν²)/E_s + (1 − ν²)/E_w]⁻¹ ([`effective_modulus`]), E_w = E_s
//!   between primaries;
//! - tangential stiffness k_t = 8 G ([`effective_shear_modulus`]) unless the scene gives one;
//! - the wall contact is Hertz unless `solids.wall_contact.adhesion` (then the primaries'
//!   law and γ).

use floc_core::scene::Solids;

use crate::law::{effective_modulus, effective_shear_modulus, harmonic, ContactLaw, JkrScale, NormalModel};

/// The contact laws of a scene's primaries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaws {
    /// Primary–primary.
    pub pair: ContactLaw,
    /// Primary–wall, when the scene has walls and `solids.wall_contact.enabled`.
    pub wall: Option<ContactLaw>,
}

impl ContactLaws {
    /// The laws of `solids` with surface energy `gamma` (J/m², the scene's γ resolved: an
    /// adhesion number needs the fluid), and a wall law if `walls` (the scene has walls).
    ///
    /// The primaries are monodisperse (radius d/2), so the pair law carries the JKR scales of
    /// their effective radius, computed as a pair's is, harmonic(R, R) = R²/(2R) (which differs
    /// from R/2 in the last bit for many R, 3 µm among them: the law matches it exactly).
    pub fn new(solids: &Solids, gamma: f64, walls: bool) -> Self {
        let (e, nu) = (solids.young_modulus, solids.poisson_ratio);
        let model = NormalModel::from(solids.adhesion);
        let mut pair = ContactLaw {
            model,
            e_eff: effective_modulus(e, nu, e, nu),
            gamma,
            damping: solids.normal_damping,
            friction: solids.friction,
            tangential_stiffness: solids
                .tangential_stiffness
                .unwrap_or(8.0 * effective_shear_modulus(e, nu, e, nu)),
            rolling_friction: solids.rolling_friction,
            jkr_reference: None,
        };
        let wc = &solids.wall_contact;
        let wall = (walls && wc.enabled).then(|| {
            let ew = wc.young_modulus.unwrap_or(e);
            ContactLaw {
                model: if wc.adhesion { model } else { NormalModel::Hertz },
                e_eff: effective_modulus(e, nu, ew, nu),
                tangential_stiffness: solids
                    .tangential_stiffness
                    .unwrap_or(8.0 * effective_shear_modulus(e, nu, ew, nu)),
                ..pair
            }
        });
        if model == NormalModel::Jkr && gamma > 0.0 {
            let r = solids.diameter / 2.0;
            pair.jkr_reference = Some(JkrScale::new(pair.e_eff, harmonic(r, r), gamma));
        }
        Self { pair, wall }
    }
}
