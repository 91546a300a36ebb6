//! Snapshot writers: LAMMPS `dump custom` text (OVITO reads it) and VTK PolyData `.vtp` (XML
//! with the arrays as base64-encoded binary appended data) with a `.pvd` collection (ParaView
//! reads it). Every file is written to a temporary name and then renamed, so a run killed
//! mid-write never leaves a half-written snapshot.
//!
//! Columns (dump) and arrays (VTK): id, type (1 fluid, 2 wall, 3 solid), x y z (m),
//! vx vy vz (m/s), radius (m), aggregate (1-based aggregate id of a primary, 0 for SPH particles).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

pub use crate::files::write_atomic;
use floc_core::ParticleKind;
use floc_coupling::World;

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

/// The standard base64 alphabet (RFC 4648 §4).
const BASE64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Appends the base64 (RFC 4648, padded with `=`) of `bytes` to `out`.
fn base64_into(out: &mut String, bytes: &[u8]) {
    out.reserve(bytes.len().div_ceil(3) * 4);
    let sextet = |v: u32, shift: u32| BASE64[((v >> shift) & 63) as usize] as char;
    let mut chunks = bytes.chunks_exact(3);
    for c in &mut chunks {
        let v = u32::from(c[0]) << 16 | u32::from(c[1]) << 8 | u32::from(c[2]);
        for shift in [18, 12, 6, 0] {
            out.push(sextet(v, shift));
        }
    }
    match *chunks.remainder() {
        [a] => {
            let v = u32::from(a) << 16;
            out.extend([sextet(v, 18), sextet(v, 12), '=', '=']);
        }
        [a, b] => {
            let v = u32::from(a) << 16 | u32::from(b) << 8;
            out.extend([sextet(v, 18), sextet(v, 12), sextet(v, 6), '=']);
        }
        _ => {}
    }
}

/// The `DataArray` elements of a VTK XML file in appended mode and their appended data:
/// each array is one base64 block of its byte count (UInt64, little-endian) followed by its
/// little-endian values, and its `offset` counts the base64 characters before its block.
struct Appended {
    xml: String,
    data: String,
}

impl Appended {
    /// Adds a `DataArray` with attributes `attrs` whose values `fill` pushes as little-endian
    /// bytes.
    fn array(&mut self, attrs: &str, fill: impl FnOnce(&mut Vec<u8>)) {
        let _ = writeln!(
            self.xml,
            "<DataArray {attrs} format=\"appended\" offset=\"{}\"/>",
            self.data.len()
        );
        let mut block = vec![0; 8];
        fill(&mut block);
        let count = (block.len() - 8) as u64;
        block[..8].copy_from_slice(&count.to_le_bytes());
        base64_into(&mut self.data, &block);
    }
}

fn le_f64(b: &mut Vec<u8>, values: impl IntoIterator<Item = f64>) {
    for x in values {
        b.extend_from_slice(&x.to_le_bytes());
    }
}

fn le_i64(b: &mut Vec<u8>, values: impl IntoIterator<Item = i64>) {
    for x in values {
        b.extend_from_slice(&x.to_le_bytes());
    }
}

/// The VTK PolyData (`.vtp`) text of the world now: XML with the arrays as base64 appended
/// binary data (VTK file format 1.0, UInt64 headers, little-endian).
pub fn vtk_polydata(world: &World) -> String {
    let p = &world.particles;
    let agg = aggregate_ids(world);
    let n = p.len();
    let mut a = Appended {
        xml: String::with_capacity(2048),
        // 92 bytes a point in eight arrays, each with its 8-byte header.
        data: String::with_capacity((92 * n + 64).div_ceil(3) * 4 + 32),
    };
    a.xml.push_str("<Points>\n");
    a.array("type=\"Float64\" NumberOfComponents=\"3\"", |b| {
        le_f64(b, p.position.iter().flat_map(|x| x.to_array()))
    });
    a.xml.push_str("</Points>\n<Verts>\n");
    a.array("type=\"Int64\" Name=\"connectivity\"", |b| le_i64(b, 0..n as i64));
    a.array("type=\"Int64\" Name=\"offsets\"", |b| le_i64(b, 1..=n as i64));
    a.xml
        .push_str("</Verts>\n<PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    a.array(
        "type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\"",
        |b| le_f64(b, p.velocity.iter().flat_map(|v| v.to_array())),
    );
    a.array("type=\"Float64\" Name=\"radius\"", |b| {
        le_f64(b, p.radius.iter().copied())
    });
    a.array("type=\"Int32\" Name=\"type\"", |b| {
        for &k in &p.kind {
            b.extend_from_slice(&i32::from(type_id(k)).to_le_bytes());
        }
    });
    a.array("type=\"Int64\" Name=\"id\"", |b| {
        le_i64(b, p.id.iter().map(|&id| id as i64))
    });
    a.array("type=\"Int64\" Name=\"aggregate\"", |b| {
        le_i64(b, agg.iter().map(|&g| g as i64))
    });
    a.xml.push_str("</PointData>\n");

    let mut s = String::with_capacity(a.xml.len() + a.data.len() + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">");
    s.push_str(&a.xml);
    s.push_str("</Piece>\n</PolyData>\n<AppendedData encoding=\"base64\">\n_");
    s.push_str(&a.data);
    s.push_str("\n</AppendedData>\n</VTKFile>\n");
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

#[cfg(test)]
mod tests {
    use super::*;
    use floc_core::Scene;

    #[test]
    fn base64_gives_the_rfc_4648_test_vectors() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (plain, encoded) in cases {
            let mut s = String::new();
            base64_into(&mut s, plain.as_bytes());
            assert_eq!(s, encoded, "{plain:?}");
        }
        // Every sextet value once, and bytes with the high bit set.
        let bytes: Vec<u8> = (0..16u32)
            .flat_map(|j| {
                let s = 4 * j;
                let v = s << 18 | (s + 1) << 12 | (s + 2) << 6 | (s + 3);
                v.to_be_bytes()[1..].to_vec()
            })
            .collect();
        let mut s = String::new();
        base64_into(&mut s, &bytes);
        assert_eq!(s, std::str::from_utf8(BASE64).unwrap());
        assert_eq!(decode64(&s), bytes);
    }

    /// Base64 decoding by the alphabet's ranges (RFC 4648 §4), apart from the writer's table.
    /// Only the last quartet may be padded.
    fn decode64(text: &str) -> Vec<u8> {
        let value = |c: u8| -> u32 {
            u32::from(match c {
                b'A'..=b'Z' => c - b'A',
                b'a'..=b'z' => c - b'a' + 26,
                b'0'..=b'9' => c - b'0' + 52,
                b'+' => 62,
                b'/' => 63,
                _ => panic!("not a base64 character: {:?}", c as char),
            })
        };
        assert_eq!(text.len() % 4, 0, "base64 of {} characters", text.len());
        let quartets: Vec<&[u8]> = text.as_bytes().chunks(4).collect();
        let mut out = Vec::with_capacity(text.len() / 4 * 3);
        for (k, q) in quartets.iter().enumerate() {
            let pad = q.iter().rev().take_while(|&&c| c == b'=').count();
            assert!(pad <= 2, "quartet {k} is padding only");
            assert!(
                pad == 0 || k + 1 == quartets.len(),
                "padding inside, at quartet {k}"
            );
            let mut v = 0;
            for (i, &c) in q[..4 - pad].iter().enumerate() {
                v |= value(c) << (18 - 6 * i);
            }
            out.extend_from_slice(&v.to_be_bytes()[1..4 - pad]);
        }
        out
    }

    /// The value of attribute `name` in the XML start tag `tag`.
    fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
        let key = format!(" {name}=\"");
        let at = tag.find(&key)? + key.len();
        Some(&tag[at..at + tag[at..].find('"')?])
    }

    /// One array read back from a `.vtp`: its type, components and decoded values (bytes).
    struct Array {
        name: String,
        ty: String,
        components: usize,
        bytes: Vec<u8>,
    }

    /// Reads every `DataArray` of a base64 appended `.vtp` back, checking that each is in
    /// appended format and that its header byte count equals its size from `NumberOfPoints`.
    fn read_vtp(text: &str) -> (usize, Vec<Array>) {
        let root = &text[text.find("<VTKFile ").expect("VTKFile element")..];
        let root = &root[..root.find('>').unwrap()];
        assert_eq!(attr(root, "type"), Some("PolyData"));
        assert_eq!(attr(root, "byte_order"), Some("LittleEndian"));
        assert_eq!(attr(root, "header_type"), Some("UInt64"));
        let n: usize = attr(text, "NumberOfPoints").unwrap().parse().unwrap();
        let open = "<AppendedData encoding=\"base64\">";
        let start = text.find(open).expect("base64 AppendedData") + open.len();
        let data = text[start..].trim_start();
        let data = data.strip_prefix('_').expect("appended data starts with _");
        let data = data[..data.find("</AppendedData>").unwrap()].trim_end();
        // The tags, in file order, with their offsets; each array's base64 runs to the next
        // offset (or to the end of the data).
        let tags: Vec<&str> = text[..start]
            .match_indices("<DataArray ")
            .map(|(i, _)| &text[i..i + text[i..].find('>').unwrap()])
            .collect();
        let mut offsets: Vec<usize> = tags
            .iter()
            .map(|t| {
                assert_eq!(attr(t, "format"), Some("appended"), "{t}");
                attr(t, "offset").expect("offset").parse().unwrap()
            })
            .collect();
        offsets.push(data.len());
        offsets.sort();
        let mut arrays = Vec::new();
        for t in tags {
            let off: usize = attr(t, "offset").unwrap().parse().unwrap();
            let end = offsets[offsets.partition_point(|&o| o <= off)];
            let block = decode64(&data[off..end]);
            let header = u64::from_le_bytes(block[..8].try_into().unwrap());
            let ty = attr(t, "type").unwrap().to_string();
            let components: usize = attr(t, "NumberOfComponents").map_or(1, |c| c.parse().unwrap());
            let size = match ty.as_str() {
                "Float64" | "Int64" => 8,
                "Int32" => 4,
                other => panic!("unexpected type {other}"),
            };
            let name = attr(t, "Name").unwrap_or("(points)").to_string();
            assert_eq!(
                header as usize,
                n * components * size,
                "{name}: header byte count"
            );
            assert_eq!(block.len() - 8, n * components * size, "{name}: decoded bytes");
            arrays.push(Array {
                name,
                ty,
                components,
                bytes: block[8..].to_vec(),
            });
        }
        (n, arrays)
    }

    fn f64s(b: &[u8]) -> Vec<u64> {
        b.chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()).to_bits())
            .collect()
    }

    fn i64s(b: &[u8]) -> Vec<i64> {
        b.chunks(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    /// A snapshot of a small coupled world, written as a run writes it and read back by a
    /// decoder of its own: every array, name, type and component count of the ASCII writer,
    /// and every value to the bit.
    #[test]
    fn vtk_snapshot_reads_back_bit_for_bit_from_base64_appended_data() {
        let scene = Scene::embedded_default()
            .with_override("solids.amount=Count(12)")
            .unwrap();
        let mut world = World::new(&scene).unwrap();
        for _ in 0..3 {
            world.step().unwrap();
        }
        let p = &world.particles;
        let bits3 = |v: &[glam::DVec3]| -> Vec<u64> {
            v.iter().flat_map(|x| x.to_array()).map(f64::to_bits).collect()
        };
        assert!(
            p.velocity.iter().any(|v| v.x != 0.0 && v.y != 0.0),
            "a world at rest"
        );
        let kinds: Vec<i64> = p.kind.iter().map(|&k| i64::from(type_id(k))).collect();
        assert!(
            [1, 2, 3].iter().all(|k| kinds.contains(k)),
            "fluid, wall and solids"
        );

        let out = std::env::temp_dir().join(format!("floc-snapshot-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let mut snaps = Snapshots::new(&out, false, true).unwrap();
        snaps.write(&world).unwrap();
        let name = format!("snap.{:09}.vtp", world.step_count());
        let text = std::fs::read_to_string(out.join("snapshots").join(&name)).unwrap();
        let pvd = std::fs::read_to_string(out.join("snapshots.pvd")).unwrap();
        assert!(pvd.contains(&format!("file=\"snapshots/{name}\"")), "{pvd}");
        std::fs::remove_dir_all(&out).unwrap();

        let (n, arrays) = read_vtp(&text);
        assert_eq!(n, p.len());
        let layout: Vec<(&str, &str, usize)> = arrays
            .iter()
            .map(|a| (a.name.as_str(), a.ty.as_str(), a.components))
            .collect();
        assert_eq!(
            layout,
            [
                ("(points)", "Float64", 3),
                ("connectivity", "Int64", 1),
                ("offsets", "Int64", 1),
                ("velocity", "Float64", 3),
                ("radius", "Float64", 1),
                ("type", "Int32", 1),
                ("id", "Int64", 1),
                ("aggregate", "Int64", 1),
            ]
        );
        let get = |name: &str| &arrays.iter().find(|a| a.name == name).unwrap().bytes;
        assert_eq!(f64s(get("(points)")), bits3(&p.position));
        assert_eq!(f64s(get("velocity")), bits3(&p.velocity));
        let radius: Vec<u64> = p.radius.iter().map(|r| r.to_bits()).collect();
        assert_eq!(f64s(get("radius")), radius);
        let types: Vec<i64> = get("type")
            .chunks(4)
            .map(|c| i64::from(i32::from_le_bytes(c.try_into().unwrap())))
            .collect();
        assert_eq!(types, kinds);
        let ids: Vec<i64> = p.id.iter().map(|&i| i as i64).collect();
        assert_eq!(i64s(get("id")), ids);
        assert_eq!(i64s(get("connectivity")), (0..n as i64).collect::<Vec<_>>());
        assert_eq!(i64s(get("offsets")), (1..=n as i64).collect::<Vec<_>>());
        let agg = i64s(get("aggregate"));
        let solid_aggs: Vec<i64> = (0..n).filter(|&i| kinds[i] == 3).map(|i| agg[i]).collect();
        assert!(solid_aggs.len() == 12 && solid_aggs.iter().all(|&a| (1..=12).contains(&a)));
        assert!((0..n).all(|i| (kinds[i] == 3) == (agg[i] != 0)));
    }
}
