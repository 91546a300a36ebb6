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
//! `.gz` is read through gzip ([`read_dump_file`]).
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

use std::collections::HashMap;

use std::io::Read;
use std::path::Path;

use anyhow::{bail, Context, Result};
use floc_core::{DVec3, SimBox};

pub use aggregates::{frame_aggregates, FrameAggregates};

/// The columns read as numbers; any other column may hold words.
const NUMERIC: [&str; 14] = [
    "id", "type", "x", "y", "z", "xu", "yu", "zu", "xs", "ys", "zs", "radius", "diameter", "mass",
];

/// The text of a dump file, through gzip when its name ends in `.gz`.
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
    let mut lines = text.lines().enumerate().peekable();
    let mut frames = Vec::new();
    let mut next = |what: &str| -> Result<(usize, &str)> {
        lines
            .next()
            .map(|(k, l)| (k + 1, l.trim()))
            .with_context(|| format!("the dump ends where {what} was expected"))
    };
    loop {
        let (k, line) = match next("ITEM: TIMESTEP") {
            Ok(v) => v,
            Err(_) if !frames.is_empty() => break,
            Err(e) => return Err(e.context("empty dump")),
        };
        if line.is_empty() {
            continue;
        }
        let mut line = (k, line);
        let mut time = None;
        // What LAMMPS may write before the time step: its units and the time.
        loop {
            match line.1 {
                "ITEM: UNITS" => {
                    next("the unit style")?;
                }
                "ITEM: TIME" => {
                    let (k, t) = next("the time")?;
                    let v: f64 = t.parse().with_context(|| format!("line {k}: time `{t}`"))?;
                    if !v.is_finite() {
                        bail!("line {k}: time `{t}` is not a finite number");
                    }
                    time = Some(v);
                }
                _ => break,
            }
            line = next("ITEM: TIMESTEP")?;
        }
        let (k, line) = line;
        if line != "ITEM: TIMESTEP" {
            bail!("line {k}: expected `ITEM: TIMESTEP`, found `{line}`");
        }
        let (k, line) = next("the time step")?;
        let timestep: u64 = line
            .parse()
            .with_context(|| format!("line {k}: time step `{line}`"))?;
        let (k, line) = next("ITEM: NUMBER OF ATOMS")?;
        if line != "ITEM: NUMBER OF ATOMS" {
            bail!("line {k}: expected `ITEM: NUMBER OF ATOMS`, found `{line}`");
        }
        let (k, line) = next("the atom count")?;
        let n: usize = line
            .parse()
            .with_context(|| format!("line {k}: atom count `{line}`"))?;
        let (k, line) = next("ITEM: BOX BOUNDS")?;
        let flags: Vec<&str> = line
            .strip_prefix("ITEM: BOX BOUNDS")
            .with_context(|| format!("line {k}: expected `ITEM: BOX BOUNDS`, found `{line}`"))?
            .split_whitespace()
            .collect();
        if flags.iter().any(|f| matches!(*f, "xy" | "xz" | "yz")) {
            bail!("line {k}: triclinic boxes are not supported");
        }
        let periodic: [bool; 3] = match flags.len() {
            0 => [true; 3],
            3 => std::array::from_fn(|a| flags[a] == "pp"),
            _ => bail!("line {k}: expected three boundary flags, found {flags:?}"),
        };
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        for a in 0..3 {
            let (k, line) = next("a box bounds line")?;
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|t| t.parse::<f64>())
                .collect::<Result<_, _>>()
                .with_context(|| format!("line {k}: box bounds `{line}`"))?;
            if v.len() != 2 || v.iter().any(|x| !x.is_finite()) || v[1] <= v[0] {
                bail!("line {k}: box bounds must be `lo hi` with hi > lo, found `{line}`");
            }
            lo[a] = v[0];
            hi[a] = v[1];
        }
        let (k, line) = next("ITEM: ATOMS")?;
        let columns: Vec<String> = line
            .strip_prefix("ITEM: ATOMS")
            .with_context(|| format!("line {k}: expected `ITEM: ATOMS`, found `{line}`"))?
            .split_whitespace()
            .map(str::to_string)
            .collect();
        let numeric: Vec<bool> = columns.iter().map(|c| NUMERIC.contains(&c.as_str())).collect();
        let mut rows = Vec::with_capacity(n);
        for _ in 0..n {
            let (k, line) = next("an atom line")?;
            let v: Vec<f64> = line
                .split_whitespace()
                .enumerate()
                .map(|(c, t)| match t.parse::<f64>() {
                    Ok(v) => Ok(v),
                    // A word in a column not read as numbers (`element`): ignored.
                    Err(_) if !numeric.get(c).copied().unwrap_or(true) => Ok(f64::NAN),
                    Err(e) => Err(e),
                })
                .collect::<Result<_, _>>()
                .with_context(|| format!("line {k}: atom values `{line}`"))?;
            if v.len() != columns.len() {
                bail!("line {k}: {} values for {} columns", v.len(), columns.len());
            }
            rows.push(v);
        }
        frames.push(Frame {
            timestep,
            time,
            sim_box: SimBox::new(DVec3::from_array(lo), DVec3::from_array(hi), periodic),
            columns,
            rows,
        });
    }
    Ok(frames)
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
