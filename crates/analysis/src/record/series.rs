//! timeseries.csv: one row per sample of a run, written as [`SeriesRow`]s and read back as a
//! [`TimeSeries`].

use std::path::Path;

use super::Window;

/// The time series' file name in a run folder.
pub const TIMESERIES_FILE: &str = "timeseries.csv";

/// The header floc writes (older files lack the last columns).
pub const TIMESERIES_HEADER: &str =
    "time_s,step,n_mean,n_star,rg_star,aggregates,largest,contacts,ke_fluid_j,ke_solid_j,ke_solid_rot_j,max_mach,u_x_mean_fluid_m_per_s,rho_fluid_mean_rel,rho_fluid_max_dev,wall_normal_spread";

/// The primaries' columns of a row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemColumns {
    /// ⟨n⟩.
    pub n_mean: f64,
    /// n* = ⟨n⟩/N.
    pub n_star: f64,
    /// R_g* = 2⟨R_g⟩/d.
    pub rg_star: f64,
    /// Number of aggregates.
    pub aggregates: usize,
    /// Size of the largest aggregate.
    pub largest: usize,
    /// Solid contacts.
    pub contacts: usize,
}

/// One sample as a row of [`TIMESERIES_HEADER`]'s columns (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeriesRow {
    /// Simulated time, s.
    pub time_s: f64,
    /// Outer step.
    pub step: u64,
    /// The primaries' columns (none without primaries: `nan` and zero counts).
    pub dem: Option<DemColumns>,
    /// Kinetic energy of the fluid, J (0 without one).
    pub ke_fluid_j: f64,
    /// Translational kinetic energy of the primaries, J.
    pub ke_solid_j: f64,
    /// Rotational kinetic energy of the primaries, J.
    pub ke_solid_rot_j: f64,
    /// Largest Mach number of a fluid particle (NaN without a fluid, as are the next three).
    pub max_mach: f64,
    /// Mean fluid x-velocity, m/s.
    pub u_x_mean_fluid_m_per_s: f64,
    /// Mean fluid ρ/ρ0 − 1.
    pub rho_fluid_mean_rel: f64,
    /// Largest |ρ/ρ0 − 1| of a fluid particle.
    pub rho_fluid_max_dev: f64,
    /// The primaries' wall-normal spread (NaN without walls).
    pub wall_normal_spread: f64,
}

impl SeriesRow {
    /// The row's line, without its newline.
    pub fn to_line(&self) -> String {
        let dem = match &self.dem {
            Some(d) => format!(
                "{:.6},{:.6e},{:.6},{},{},{}",
                d.n_mean, d.n_star, d.rg_star, d.aggregates, d.largest, d.contacts
            ),
            None => "nan,nan,nan,0,0,0".to_string(),
        };
        format!(
            "{:.9e},{},{dem},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}",
            self.time_s,
            self.step,
            self.ke_fluid_j,
            self.ke_solid_j,
            self.ke_solid_rot_j,
            self.max_mach,
            self.u_x_mean_fluid_m_per_s,
            self.rho_fluid_mean_rel,
            self.rho_fluid_max_dev,
            self.wall_normal_spread
        )
    }
}

/// A timeseries.csv read back: its column names and its rows, each field as written (digit
/// for digit). Blank lines are no rows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimeSeries {
    columns: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl TimeSeries {
    /// Reads a timeseries.csv's text: the first line names the columns.
    pub fn parse(text: &str) -> Self {
        let mut lines = text.lines();
        let columns = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(|c| c.trim().to_string())
            .collect();
        let rows = lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        Self { columns, rows }
    }

    /// Reads `dir/timeseries.csv`.
    pub fn read(dir: &Path) -> std::io::Result<Self> {
        Ok(Self::parse(&std::fs::read_to_string(dir.join(TIMESERIES_FILE))?))
    }

    /// The column names, in the file's order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The rows, each field as written.
    pub fn rows(&self) -> &[Vec<String>] {
        &self.rows
    }

    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// Column `name` of every row, `None` where a row's field is missing or not a number
    /// (`nan` reads as NaN); `None` without the column.
    pub fn values(&self, name: &str) -> Option<Vec<Option<f64>>> {
        let k = self.column(name)?;
        Some(self.rows.iter().map(|r| number(r, k)).collect())
    }

    /// Column `name` of the last row.
    pub fn last_value(&self, name: &str) -> Option<f64> {
        number(self.rows.last()?, self.column(name)?)
    }

    /// The rows whose `time_s` lies in `w` (its ends included); `None` without a `time_s`
    /// column.
    pub fn within(&self, w: &Window) -> Option<TimeSeries> {
        let k = self.column("time_s")?;
        Some(Self {
            columns: self.columns.clone(),
            rows: self
                .rows
                .iter()
                .filter(|r| number(r, k).is_some_and(|t| w.contains(t)))
                .cloned()
                .collect(),
        })
    }

    /// The columns of `names` that the series has, in that order (a row short of one gives
    /// it empty).
    pub fn select(&self, names: &[&str]) -> TimeSeries {
        let kept: Vec<usize> = names.iter().filter_map(|n| self.column(n)).collect();
        let pick = |fields: &[String]| -> Vec<String> {
            kept.iter()
                .map(|&k| fields.get(k).cloned().unwrap_or_default())
                .collect()
        };
        Self {
            columns: pick(&self.columns),
            rows: self.rows.iter().map(|r| pick(r)).collect(),
        }
    }

    /// The series as a timeseries.csv's text: the header, then a line a row.
    pub fn to_csv(&self) -> String {
        let mut out = self.columns.join(",");
        out.push('\n');
        for r in &self.rows {
            out.push_str(&r.join(","));
            out.push('\n');
        }
        out
    }
}

/// Field `k` of `row` as a number.
fn number(row: &[String], k: usize) -> Option<f64> {
    row.get(k)?.trim().parse().ok()
}
