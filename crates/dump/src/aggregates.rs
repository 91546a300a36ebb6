//! The aggregates of one dump frame: its primaries' contacts by distance, their connected
//! aggregates and the frame's summary — what `floc analyse` reports and `xtask shapes` reads.

use anyhow::{bail, Result};
use floc_analysis::{contacts_by_distance, find_aggregates, summarize, Aggregate, Summary};
use floc_core::DVec3;

use crate::{solid_atoms, Frame};

/// The aggregates of one frame.
pub struct FrameAggregates {
    /// n*, R_g*, regime, shape and fractal dimension of the frame.
    pub summary: Summary,
    /// The aggregates; their `members` index [`FrameAggregates::ids`].
    pub aggregates: Vec<Aggregate>,
    /// The dump ids of the primaries, in the order the aggregates index them (1, 2, … for a
    /// dump without an `id` column).
    pub ids: Vec<u64>,
    /// The primaries' positions, m, in the same order.
    pub positions: Vec<DVec3>,
    /// The primaries' radii, m, in the same order.
    pub radii: Vec<f64>,
    /// Mean primary diameter, m.
    pub diameter: f64,
    /// Number of contacts found.
    pub contacts: usize,
}

/// Measures the primaries of `frame` (radius > 0, and of `types` unless empty): two are in
/// contact when their centres are at most (R_i + R_j)(1 + `tolerance`) apart at the minimum
/// image. Masses come from the `mass` column, else ∝ R³ (one density).
///
/// ```
/// let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS pp ff pp\n\
///             0 10\n0 10\n0 10\nITEM: ATOMS id type x y z radius\n\
///             1 3 0.5 5 5 1\n2 3 9.5 5 5 1\n3 3 5 5 5 1\n";
/// let frame = &floc_dump::read_dump(text).unwrap()[0];
/// let m = floc_dump::frame_aggregates(frame, &[3], 1e-6).unwrap();
/// // 1 and 2 touch across the periodic x boundary; 3 is alone.
/// assert_eq!((m.contacts, m.aggregates.len()), (1, 2));
/// assert_eq!(m.summary.largest, 2);
/// ```
pub fn frame_aggregates(frame: &Frame, types: &[u32], tolerance: f64) -> Result<FrameAggregates> {
    let atoms = solid_atoms(frame, types)?;
    if atoms.is_empty() {
        bail!(
            "no primaries (atoms with radius > 0{})",
            if types.is_empty() {
                ""
            } else {
                " of the given types"
            }
        );
    }
    let all_x = frame.positions()?;
    let all_r = frame.radii()?;
    let x: Vec<_> = atoms.iter().map(|&i| all_x[i]).collect();
    let r: Vec<f64> = atoms.iter().map(|&i| all_r[i]).collect();
    let m: Vec<f64> = match frame.values("mass") {
        Some(m) => atoms.iter().map(|&i| m[i]).collect(),
        None => r.iter().map(|r| r * r * r).collect(),
    };
    let ids: Vec<u64> = match frame.values("id") {
        Some(id) => atoms.iter().map(|&i| id[i] as u64).collect(),
        None => atoms.iter().map(|&i| (i + 1) as u64).collect(),
    };
    let contacts = contacts_by_distance(&frame.sim_box, &x, &r, tolerance);
    let aggregates = find_aggregates(&frame.sim_box, &x, &r, &m, &contacts);
    let diameter = 2.0 * r.iter().sum::<f64>() / r.len() as f64;
    let summary = summarize(&aggregates, diameter);
    Ok(FrameAggregates {
        summary,
        aggregates,
        ids,
        positions: x,
        radii: r,
        diameter,
        contacts: contacts.len(),
    })
}
