//! Reading a dump frame by frame from any `BufRead`: the memory of one frame, whatever the
//! length of the series, and nothing in the file trusted for an allocation.

use std::io::{BufRead, Read};

use anyhow::{anyhow, bail, Context, Result};
use floc_core::{DVec3, SimBox};

use crate::Frame;

/// The columns read as numbers; any other column may hold words.
const NUMERIC: [&str; 14] = [
    "id", "type", "x", "y", "z", "xu", "yu", "zu", "xs", "ys", "zs", "radius", "diameter", "mass",
];

/// The longest line a dump may have, bytes: an atom line is a few hundred.
const MAX_LINE: u64 = 1 << 20;

/// Rows reserved ahead of reading them: `ITEM: NUMBER OF ATOMS` is not trusted for an
/// allocation (a damaged or hostile count would abort the process); the rows grow as they
/// are read.
const RESERVE_ROWS: usize = 1 << 16;

/// The frames of a dump, read one at a time from `input` (see [`crate::open_dump`]). Each
/// item is a frame or the error that ends the reading (naming the line); after an error the
/// iterator ends.
pub struct Frames<R> {
    input: R,
    line: String,
    /// The number of the line last read (1-based).
    number: usize,
    frames: usize,
    done: bool,
    /// Whether `input` is gunzipped (its read errors are the gzip's).
    gzip: bool,
}

impl<R: BufRead> Frames<R> {
    /// The frames of the dump text `input`.
    pub fn new(input: R) -> Self {
        Self {
            input,
            line: String::new(),
            number: 0,
            frames: 0,
            done: false,
            gzip: false,
        }
    }

    /// The frames of `input`, gunzipped text: its read errors say so.
    pub(crate) fn gunzipped(input: R) -> Self {
        Self {
            gzip: true,
            ..Self::new(input)
        }
    }

    /// The next line, trimmed, with its number; `None` at the end of the input.
    fn next_line(&mut self) -> Result<Option<(usize, &str)>> {
        self.line.clear();
        let read = (&mut self.input)
            .take(MAX_LINE)
            .read_line(&mut self.line)
            .map_err(|e| match e.kind() {
                _ if self.gzip => anyhow!("line {}: cannot unzip the dump (gzip): {e}", self.number + 1),
                std::io::ErrorKind::InvalidData => anyhow!(
                    "line {}: not text (a gzipped dump needs a name ending in .gz)",
                    self.number + 1
                ),
                _ => anyhow!("line {}: {e}", self.number + 1),
            })?;
        if read == 0 {
            return Ok(None);
        }
        self.number += 1;
        if read as u64 == MAX_LINE && !self.line.ends_with('\n') {
            bail!(
                "line {} is longer than {} MiB: not a dump",
                self.number,
                MAX_LINE >> 20
            );
        }
        Ok(Some((self.number, self.line.trim())))
    }

    /// The next line, which must be there: `what` was expected.
    fn expect(&mut self, what: &str) -> Result<(usize, String)> {
        match self.next_line()? {
            Some((k, l)) => Ok((k, l.to_string())),
            None => Err(anyhow!("the dump ends where {what} was expected")),
        }
    }

    /// Reads one frame; `None` at the end of a dump that had frames.
    fn frame(&mut self) -> Result<Option<Frame>> {
        // Blank lines between frames.
        let had_frames = self.frames > 0;
        let (mut k, mut line) = loop {
            match self.next_line()? {
                None if had_frames => return Ok(None),
                None => bail!("empty dump: the dump ends where ITEM: TIMESTEP was expected"),
                Some((_, "")) => continue,
                Some((k, l)) => break (k, l.to_string()),
            }
        };
        let mut time = None;
        // What LAMMPS may write before the time step: its units and the time.
        loop {
            match line.as_str() {
                "ITEM: UNITS" => {
                    self.expect("the unit style")?;
                }
                "ITEM: TIME" => {
                    let (k, t) = self.expect("the time")?;
                    let v: f64 = t.parse().with_context(|| format!("line {k}: time `{t}`"))?;
                    if !v.is_finite() {
                        bail!("line {k}: time `{t}` is not a finite number");
                    }
                    time = Some(v);
                }
                _ => break,
            }
            (k, line) = self.expect("ITEM: TIMESTEP")?;
        }
        if line != "ITEM: TIMESTEP" {
            bail!("line {k}: expected `ITEM: TIMESTEP`, found `{line}`");
        }
        let (k, line) = self.expect("the time step")?;
        let timestep: u64 = line
            .parse()
            .with_context(|| format!("line {k}: time step `{line}`"))?;
        let (k, line) = self.expect("ITEM: NUMBER OF ATOMS")?;
        if line != "ITEM: NUMBER OF ATOMS" {
            bail!("line {k}: expected `ITEM: NUMBER OF ATOMS`, found `{line}`");
        }
        let (k, line) = self.expect("the atom count")?;
        let n: u64 = line
            .parse()
            .with_context(|| format!("line {k}: atom count `{line}`"))?;
        let (k, line) = self.expect("ITEM: BOX BOUNDS")?;
        let flags: Vec<String> = line
            .strip_prefix("ITEM: BOX BOUNDS")
            .with_context(|| format!("line {k}: expected `ITEM: BOX BOUNDS`, found `{line}`"))?
            .split_whitespace()
            .map(str::to_string)
            .collect();
        if flags.iter().any(|f| matches!(f.as_str(), "xy" | "xz" | "yz")) {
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
            let (k, line) = self.expect("a box bounds line")?;
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|t| t.parse::<f64>())
                .collect::<Result<_, _>>()
                .with_context(|| format!("line {k}: box bounds `{line}`"))?;
            if v.len() != 2 || v.iter().any(|x| !x.is_finite()) || v[1] <= v[0] || !(v[1] - v[0]).is_finite()
            {
                bail!("line {k}: box bounds must be `lo hi`, finite, with hi > lo, found `{line}`");
            }
            lo[a] = v[0];
            hi[a] = v[1];
        }
        let (k, line) = self.expect("ITEM: ATOMS")?;
        let columns: Vec<String> = line
            .strip_prefix("ITEM: ATOMS")
            .with_context(|| format!("line {k}: expected `ITEM: ATOMS`, found `{line}`"))?
            .split_whitespace()
            .map(str::to_string)
            .collect();
        let numeric: Vec<bool> = columns.iter().map(|c| NUMERIC.contains(&c.as_str())).collect();
        let mut rows = Vec::with_capacity((n as usize).min(RESERVE_ROWS));
        for _ in 0..n {
            let (k, line) = match self.next_line()? {
                Some((k, l)) => (k, l),
                None => bail!(
                    "the dump ends where an atom line was expected ({} of the {n} atoms of \
                     the frame at time step {timestep} read)",
                    rows.len()
                ),
            };
            let count = line.split_whitespace().count();
            if count != columns.len() {
                bail!("line {k}: {count} values for {} columns", columns.len());
            }
            let mut v = Vec::with_capacity(columns.len());
            for (c, t) in line.split_whitespace().enumerate() {
                let read = numeric[c];
                match t.parse::<f64>() {
                    // A number that no position, size or mass can be: LAMMPS writes `nan`
                    // and `inf` after a run blew up.
                    Ok(x) if read && !x.is_finite() => bail!(
                        "line {k}: `{}` = {t} is not a finite number (a dump written after \
                         the run blew up?)",
                        columns[c]
                    ),
                    Ok(x) => v.push(x),
                    // A word in a column not read as numbers (`element`): ignored.
                    Err(_) if !read => v.push(f64::NAN),
                    Err(e) => {
                        return Err(anyhow!(e)).with_context(|| format!("line {k}: atom values `{line}`"))
                    }
                }
            }
            rows.push(v);
        }
        self.frames += 1;
        Ok(Some(Frame {
            timestep,
            time,
            sim_box: SimBox::new(DVec3::from_array(lo), DVec3::from_array(hi), periodic),
            columns,
            rows,
        }))
    }
}

impl<R: BufRead> Iterator for Frames<R> {
    type Item = Result<Frame>;

    fn next(&mut self) -> Option<Result<Frame>> {
        if self.done {
            return None;
        }
        let item = self.frame().transpose();
        if !matches!(item, Some(Ok(_))) {
            self.done = true;
        }
        item
    }
}
