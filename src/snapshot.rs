//! Snapshot writers: LAMMPS `dump custom` text (OVITO reads it) and VTK PolyData `.vtp` with a
//! `.pvd` collection (ParaView reads it). Every file is written to a temporary name and then
//! renamed, so a run killed mid-write never leaves a half-written snapshot.
//!
//! Columns (dump) and arrays (VTK): id, type (1 fluid, 2 wall, 3 solid), x y z (m),
//! vx vy vz (m/s), radius (m), aggregate (1-based aggregate id of a primary, 0 for SPH particles).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use floc_core::ParticleKind;
use floc_coupling::World;

/// Writes `text` to `path` atomically (temporary file, then rename).
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
}

fn type_id(k: ParticleKind) -> u8 {
    match k {
        ParticleKind::Fluid => 1,
        ParticleKind::Wall => 2,
        ParticleKind::Solid => 3,
    }
}

/// Aggregate id (1-based) of every particle, 0 for SPH particles.
fn aggregate_ids(world: &World) -> Vec<usize> {
    let mut ids = vec![0; world.particles.len()];
    if let Some(dem) = &world.dem {
        let sample = dem.sample(&world.derived.sim_box, &world.particles);
        for (k, &i) in dem.solids.iter().enumerate() {
            ids[i] = sample.aggregate_of[k] + 1;
        }
    }
    ids
}

/// The LAMMPS `dump custom` text of the world now (one frame), with the time before the time
/// step as LAMMPS writes it (`ITEM: TIME`, `dump_modify time yes`).
pub fn lammps_dump(world: &World) -> String {
    let p = &world.particles;
    let b = &world.derived.sim_box;
    let agg = aggregate_ids(world);
    let flag = |a: usize| if b.periodic[a] { "pp" } else { "ff" };
    let mut s = String::with_capacity(120 * p.len() + 256);
    let _ = writeln!(
        s,
        "ITEM: TIME\n{:.16e}\nITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}",
        world.time(),
        world.step_count(),
        p.len()
    );
    let _ = writeln!(s, "ITEM: BOX BOUNDS {} {} {}", flag(0), flag(1), flag(2));
    for (lo, hi) in [(b.lo.x, b.hi.x), (b.lo.y, b.hi.y), (b.lo.z, b.hi.z)] {
        let _ = writeln!(s, "{lo:.16e} {hi:.16e}");
    }
    let _ = writeln!(s, "ITEM: ATOMS id type x y z vx vy vz radius aggregate");
    for i in 0..p.len() {
        let (x, v) = (p.position[i], p.velocity[i]);
        let _ = writeln!(
            s,
            "{} {} {:.16e} {:.16e} {:.16e} {:.16e} {:.16e} {:.16e} {:.16e} {}",
            p.id[i],
            type_id(p.kind[i]),
            x.x,
            x.y,
            x.z,
            v.x,
            v.y,
            v.z,
            p.radius[i],
            agg[i]
        );
    }
    s
}

/// The VTK PolyData (ASCII `.vtp`) text of the world now.
pub fn vtk_polydata(world: &World) -> String {
    let p = &world.particles;
    let agg = aggregate_ids(world);
    let n = p.len();
    let mut s = String::with_capacity(160 * n + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n<PolyData>\n");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">");
    s.push_str("<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for x in &p.position {
        let _ = writeln!(s, "{:e} {:e} {:e}", x.x, x.y, x.z);
    }
    s.push_str("</DataArray>\n</Points>\n<Verts>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for i in 0..n {
        let _ = write!(s, "{i} ");
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for i in 0..n {
        let _ = write!(s, "{} ", i + 1);
    }
    s.push_str("\n</DataArray>\n</Verts>\n<PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    s.push_str("<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for v in &p.velocity {
        let _ = writeln!(s, "{:e} {:e} {:e}", v.x, v.y, v.z);
    }
    s.push_str("</DataArray>\n<DataArray type=\"Float64\" Name=\"radius\" format=\"ascii\">\n");
    for r in &p.radius {
        let _ = write!(s, "{r:e} ");
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Int32\" Name=\"type\" format=\"ascii\">\n");
    for k in &p.kind {
        let _ = write!(s, "{} ", type_id(*k));
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Int64\" Name=\"id\" format=\"ascii\">\n");
    for id in &p.id {
        let _ = write!(s, "{id} ");
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Int64\" Name=\"aggregate\" format=\"ascii\">\n");
    for a in &agg {
        let _ = write!(s, "{a} ");
    }
    s.push_str("\n</DataArray>\n</PointData>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    s
}

/// Snapshots of a run folder.
pub struct Snapshots {
    dir: PathBuf,
    pvd: PathBuf,
    lammps: bool,
    vtk: bool,
    frames: Vec<(f64, String)>,
}

impl Snapshots {
    /// Snapshots into `out/snapshots/` (and `out/snapshots.pvd`).
    pub fn new(out: &Path, lammps: bool, vtk: bool) -> Result<Self> {
        let dir = out.join("snapshots");
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        Ok(Self {
            dir,
            pvd: out.join("snapshots.pvd"),
            lammps,
            vtk,
            frames: Vec::new(),
        })
    }

    /// Frames already written (a resumed run keeps listing them in the `.pvd`).
    pub fn with_frames(mut self, frames: Vec<(f64, String)>) -> Self {
        self.frames = frames;
        self
    }

    /// The `.pvd` frames so far.
    pub fn frames(&self) -> &[(f64, String)] {
        &self.frames
    }

    /// Writes the snapshot of the world now.
    pub fn write(&mut self, world: &World) -> Result<()> {
        let step = world.step_count();
        if self.lammps {
            write_atomic(
                &self.dir.join(format!("dump.{step:09}.lammpstrj")),
                &lammps_dump(world),
            )?;
        }
        if self.vtk {
            let name = format!("snap.{step:09}.vtp");
            write_atomic(&self.dir.join(&name), &vtk_polydata(world))?;
            self.frames.retain(|f| f.1 != format!("snapshots/{name}"));
            self.frames.push((world.time(), format!("snapshots/{name}")));
            let mut pvd = String::from(
                "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n",
            );
            for (t, file) in &self.frames {
                let _ = writeln!(
                    pvd,
                    "<DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{file}\"/>"
                );
            }
            pvd.push_str("</Collection>\n</VTKFile>\n");
            write_atomic(&self.pvd, &pvd)?;
        }
        Ok(())
    }
}
