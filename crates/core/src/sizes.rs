//! How large a scene may be: its particle counts, multiplied with checked arithmetic, and the
//! cell grid of its primaries' neighbour search, each against a bound that names why it is
//! there. A scene beyond one is refused, naming the key, the value and the bound, instead of
//! wrapping round in the multiplication or aborting in an allocation.

use crate::derived::{Counts, Lattice};
use crate::error::SceneError;
use crate::scene::Scene;
use crate::sim_box::SimBox;

/// The most particles a scene may have: the vector pair loops index particles in 32-bit
/// lanes, four index words to a particle (`i32::MAX / 4`).
pub const MAX_PARTICLES: usize = (i32::MAX / 4) as usize;

/// The most cells the primaries' neighbour grid may have (cells one diameter wide over the
/// box): its cell starts are 32-bit, 512 MiB of them at this bound, and a pair-list build
/// visits every cell.
pub const MAX_DEM_CELLS: u64 = 1 << 27;

/// The particle counts of a scene with the fluid `lattice` (`None`: no fluid), `wall_layers`
/// layers per wall and `solids` primaries, each product checked: refused beyond
/// [`MAX_PARTICLES`] (or beyond what the machine's integers hold), naming the key that sets it.
pub fn particle_counts(
    lattice: Option<&Lattice>,
    wall_layers: u32,
    solids: usize,
) -> Result<Counts, SceneError> {
    let too_many = |key: &str, value: String, what: String| {
        SceneError::invalid(
            key,
            value,
            format!(
                "{what}: a scene may have at most {MAX_PARTICLES} particles (the vector pair \
                 loops index them in 32-bit lanes)"
            ),
        )
    };
    let (fluid, wall) = match lattice {
        Some(lat) => {
            let [nx, ny, nz] = lat.cells.map(u128::from);
            let fluid = nx * ny * nz;
            let wall = 2 * u128::from(wall_layers) * nx * nz;
            let spacing = format!("{:.4e} m", lat.spacing.iter().cloned().fold(0.0, f64::max));
            if fluid > MAX_PARTICLES as u128 {
                return Err(too_many(
                    "fluid.spacing",
                    spacing,
                    format!("the lattice is {nx} × {ny} × {nz} = {fluid} fluid particles"),
                ));
            }
            if fluid + wall > MAX_PARTICLES as u128 {
                return Err(too_many(
                    "fluid.spacing",
                    spacing,
                    format!(
                        "{fluid} fluid particles and {wall} wall particles ({wall_layers} \
                         layers of {nx} × {nz} per wall)"
                    ),
                ));
            }
            (fluid as usize, wall as usize)
        }
        None => (0, 0),
    };
    let total = fluid as u128 + wall as u128 + solids as u128;
    if total > MAX_PARTICLES as u128 {
        return Err(too_many(
            "solids.amount",
            format!("{solids} primaries"),
            format!("with {fluid} fluid and {wall} wall particles, {total} in all"),
        ));
    }
    Ok(Counts {
        fluid,
        wall,
        solid: solids,
        total: total as usize,
    })
}

/// Refuses a scene whose primaries' neighbour grid, cells one diameter wide over `sim_box`,
/// would have more than [`MAX_DEM_CELLS`] cells: a few primaries in a large box.
pub fn check_dem_grid(scene: &Scene, sim_box: &SimBox) -> Result<(), SceneError> {
    let Some(so) = &scene.solids else {
        return Ok(());
    };
    let d = so.diameter;
    let len = sim_box.lengths().to_array();
    let per_axis = len.map(|l| (l / d).floor().clamp(1.0, 1e30));
    let cells = per_axis.iter().product::<f64>();
    if cells > MAX_DEM_CELLS as f64 {
        return Err(SceneError::invalid(
            "solids.diameter",
            d,
            format!(
                "the primaries' neighbour grid over the box ({:.3e} × {:.3e} × {:.3e} m, \
                 domain.size) in cells of one diameter would have {:.3e} cells, more than \
                 {MAX_DEM_CELLS}: a larger diameter or a smaller box",
                len[0], len[1], len[2], cells
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_multiplied_without_wrapping() {
        let lat = |n: u32| Lattice {
            cells: [n; 3],
            spacing: [1e-6; 3],
        };
        // 1e7 cells per axis: 1e21 particles, which a 64-bit product wraps round.
        let e = particle_counts(Some(&lat(10_000_000)), 3, 0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`fluid.spacing`")
                && e.contains("10000000 × 10000000 × 10000000 = 1000000000000000000000")
                && e.contains(&MAX_PARTICLES.to_string()),
            "{e}"
        );
        // 800³ fluid fits; its walls do not.
        let e = particle_counts(Some(&lat(800)), 64, 0).unwrap_err().to_string();
        assert!(
            e.contains("512000000 fluid particles and 81920000 wall particles"),
            "{e}"
        );
        let e = particle_counts(None, 0, usize::MAX).unwrap_err().to_string();
        assert!(e.contains("`solids.amount`"), "{e}");
        let c = particle_counts(Some(&lat(10)), 2, 5).unwrap();
        assert_eq!((c.fluid, c.wall, c.solid, c.total), (1000, 400, 5, 1405));
    }
}
