//! LAMMPS `dump custom` text: reading (for `floc analyse`, ours or anyone's), and the
//! aggregates of a frame read ([`frame_aggregates`]).
//!
//! A frame is `ITEM: TIMESTEP`, `ITEM: NUMBER OF ATOMS`, `ITEM: BOX BOUNDS` with the boundary
//! flags (`pp` periodic, `ff`/`fs`/`fm`/`ss`/`sm` bounded) and one `lo hi` line per axis, then
//! `ITEM: ATOMS` with the column names. Before `ITEM: TIMESTEP` a frame may have what LAMMPS
//! writes with `dump_modify units yes time yes`: `ITEM: UNITS` (its style, ignored) and
//! `ITEM: TIME` (the simulated time). Positions come from `x y z`, unwrapped `xu yu zu` or
//! scaled `xs ys zs`; sizes from `radius` or `diameter`; `mass`, `id`, `type` are optional.
//! Other columns may hold words (`element`): they are ignored. A file whose name ends in
//! `.gz` is read through gzip. [`open_dump`] reads a file frame by frame ([`Frames`]), so a
//! series of any length takes the memory of one frame.
//!
//! Nothing in a file is trusted: `ITEM: NUMBER OF ATOMS` sizes no allocation (the rows grow
//! as they are read), a line longer than 1 MiB ends the reading, and a `nan` or `inf` in a
//! column read as numbers (a position, a size, a mass, an id or a type: LAMMPS writes them
//! after a run blew up) is refused naming the line, the column and the value. Every fault is
//! an error naming the line, never a panic.
//!
//! ```
//! let text = "ITEM: TIME\n0.5\nITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n2\n\
//!             ITEM: BOX BOUNDS pp ff pp\n0 10\n0 10\n0 10\n\
//!             ITEM: ATOMS id type xs ys zs diameter\n1 3 0.1 0.5 0.5 2\n2 3 0.9 0.5 0.5 2\n";
//! let frames = floc_dump::read_dump(text).unwrap();
//! let f = &frames[0];
//! assert_eq!((f.timestep, f.time), (100, Some(0.5)));
//! assert_eq!(f.sim_box.periodic, [true, false, true]);
//! // Scaled positions become box coordinates; sizes come as radii.
//! assert!((f.positions().unwrap()[1].x - 9.0).abs() < 1e-12);
//! assert_eq!(f.radii().unwrap(), vec![1.0, 1.0]);
//! ```

mod aggregates;
mod frames;

use std::collections::HashMap;

use std::io::{BufRead, Read};
use std::path::Path;

use anyhow::{bail, Context, Result};
use floc_core::{DVec3, SimBox};

pub use aggregates::{frame_aggregates, FrameAggregates};
pub use frames::Frames;

/// The text of a dump file, through gzip when its name ends in `.gz` (the whole file in
/// memory: [`open_dump`] reads it frame by frame instead).
pub fn read_dump_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read dump {}", path.display()))?;
    if path.extension().is_some_and(|e| e == "gz") {
        let mut text = String::new();
        flate2::read::MultiGzDecoder::new(&bytes[..])
            .read_to_string(&mut text)
            .with_context(|| format!("cannot unzip dump {} (gzip)", path.display()))?;
        Ok(text)
    } else {
        String::from_utf8(bytes).with_context(|| {
            format!(
                "dump {} is not text (a gzipped dump needs a name ending in .gz)",
                path.display()
            )
        })
    }
}

/// The frames of the dump file `path`, read one at a time (through gzip when its name ends
/// in `.gz`): a series of any length is measured in the memory of one frame.
pub fn open_dump(path: &Path) -> Result<Frames<Box<dyn BufRead>>> {
    let file = std::fs::File::open(path).with_context(|| format!("cannot read dump {}", path.display()))?;
    let file = std::io::BufReader::new(file);
    if path.extension().is_some_and(|e| e == "gz") {
        let unzipped = std::io::BufReader::new(flate2::bufread::MultiGzDecoder::new(file));
        Ok(Frames::gunzipped(Box::new(unzipped)))
    } else {
        Ok(Frames::new(Box::new(file)))
    }
}

/// One frame of a dump.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Time step of the frame.
    pub timestep: u64,
    /// Simulated time of the frame (`ITEM: TIME`), if the dump has it.
    pub time: Option<f64>,
    /// Box and periodicity.
    pub sim_box: SimBox,
    /// Column names, in file order.
    pub columns: Vec<String>,
    /// Per-atom values, row by row, in column order.
    pub rows: Vec<Vec<f64>>,
}

impl Frame {
    /// Index of a column, if present.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// The values of one column.
    pub fn values(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.column(name)?;
        Some(self.rows.iter().map(|r| r[c]).collect())
    }

    /// Atom positions in box coordinates, wrapped along periodic axes.
    pub fn positions(&self) -> Result<Vec<DVec3>> {
        let l = self.sim_box.lengths();
        let pick = |names: [&str; 3]| -> Option<[usize; 3]> {
            Some([
                self.column(names[0])?,
                self.column(names[1])?,
                self.column(names[2])?,
            ])
        };
        let (cols, scaled) = if let Some(c) = pick(["x", "y", "z"]) {
            (c, false)
        } else if let Some(c) = pick(["xu", "yu", "zu"]) {
            (c, false)
        } else if let Some(c) = pick(["xs", "ys", "zs"]) {
            (c, true)
        } else {
            bail!(
                "the dump has no position columns (x y z, xu yu zu or xs ys zs): {:?}",
                self.columns
            )
        };
        Ok(self
            .rows
            .iter()
            .map(|r| {
                let p = DVec3::new(r[cols[0]], r[cols[1]], r[cols[2]]);
                let p = if scaled { self.sim_box.lo + p * l } else { p };
                self.sim_box.wrap(p)
            })
            .collect())
    }

    /// Atom radii from `radius` or `diameter`.
    pub fn radii(&self) -> Result<Vec<f64>> {
        if let Some(r) = self.values("radius") {
            Ok(r)
        } else if let Some(d) = self.values("diameter") {
            Ok(d.into_iter().map(|d| d / 2.0).collect())
        } else {
            bail!(
                "the dump has no `radius` or `diameter` column: {:?}",
                self.columns
            )
        }
    }
}

/// Parses every frame of a dump. Errors name the line.
pub fn read_dump(text: &str) -> Result<Vec<Frame>> {
    Frames::new(text.as_bytes()).collect()
}

/// Indices of the atoms that count as primaries: radius > 0 and, if `types` is not empty,
/// of one of those types.
pub fn solid_atoms(frame: &Frame, types: &[u32]) -> Result<Vec<usize>> {
    let radii = frame.radii()?;
    let ty = frame.values("type");
    if !types.is_empty() && ty.is_none() {
        bail!("--type needs a `type` column in the dump");
    }
    let wanted: HashMap<u32, ()> = types.iter().map(|&t| (t, ())).collect();
    Ok((0..frame.rows.len())
        .filter(|&i| radii[i] > 0.0)
        .filter(|&i| types.is_empty() || wanted.contains_key(&(ty.as_ref().unwrap()[i] as u32)))
        .collect())
}
