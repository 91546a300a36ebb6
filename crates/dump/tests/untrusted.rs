//! Dumps of anyone's, damaged or hostile: every one gives a clean error naming the line, never
//! a panic or an abort, and a series is read frame by frame.

use std::io::{BufRead, BufReader, Read};

use floc_dump::{frame_aggregates, read_dump, Frames};
use proptest::prelude::*;

const HEAD: &str = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\nITEM: ATOMS id type x y z radius\n";

fn err(text: &str) -> String {
    format!("{:#}", read_dump(text).unwrap_err())
}

#[test]
fn an_atom_count_beyond_the_file_is_not_trusted_for_an_allocation() {
    // A count of 2^64 − 1 (or 1e18) with two atom lines: an allocation of that many rows
    // would overflow or abort; the reader finds the file short instead.
    for count in ["18446744073709551615", "1000000000000000000"] {
        let text =
            HEAD.replace("ATOMS\n2\n", &format!("ATOMS\n{count}\n")) + "1 1 1 1 1 0.5\n2 1 2 2 2 0.5\n";
        let e = err(&text);
        assert!(
            e.contains("the dump ends where an atom line was expected") && e.contains("2 of the"),
            "{e}"
        );
    }
    let e = err(&HEAD.replace("ATOMS\n2\n", "ATOMS\n-3\n"));
    assert!(e.contains("line 4: atom count `-3`"), "{e}");
}

#[test]
fn nan_and_infinite_positions_radii_and_masses_are_refused_naming_the_column() {
    for (row, column, value) in [
        ("2 1 nan 2 2 0.5", "x", "nan"),
        ("2 1 2 -nan 2 0.5", "y", "-nan"),
        ("2 1 2 2 inf 0.5", "z", "inf"),
        ("2 1 2 2 2 NaN", "radius", "NaN"),
        ("2 1 2 2 2 -inf", "radius", "-inf"),
    ] {
        let text = format!("{HEAD}1 1 1 1 1 0.5\n{row}\n");
        let e = err(&text);
        assert!(
            e.contains(&format!("line 11: `{column}` = {value} is not a finite number")),
            "{row}: {e}"
        );
    }
    // A column that is not read (a velocity) may hold what it likes.
    let text = HEAD.replace("radius\n", "radius vx\n") + "1 1 1 1 1 0.5 nan\n2 1 2 2 2 0.5 inf\n";
    assert_eq!(read_dump(&text).unwrap()[0].rows.len(), 2);
    let text = HEAD.replace("radius\n", "mass radius\n") + "1 1 1 1 1 inf 0.5\n2 1 2 2 2 1 0.5\n";
    assert!(err(&text).contains("`mass` = inf"), "{}", err(&text));
}

#[test]
fn damaged_lines_give_errors_not_panics() {
    let cases = [
        (
            format!("{HEAD}1 1 1 1 1 0.5 7 8\n2 1 2 2 2 0.5\n"),
            "line 10: 8 values for 6 columns",
        ),
        (format!("{HEAD}1 1 1 1\n"), "line 10: 4 values for 6 columns"),
        (
            HEAD.replace("0 10\n0 10\n0 10", "0 10\n-1e308 1e308\n0 10"),
            "line 7: box bounds must be",
        ),
        (
            HEAD.replace("0 10\n0 10\n0 10", "0 10\n0 nan\n0 10"),
            "line 7: box bounds must be",
        ),
        (HEAD.replace("pp pp pp", "pp pp"), "expected three boundary flags"),
        (
            "ITEM: TIME\ninf\n".to_string(),
            "line 2: time `inf` is not a finite number",
        ),
        (String::new(), "empty dump"),
        ("\n\n".to_string(), "empty dump"),
    ];
    for (text, want) in cases {
        let e = err(&text);
        assert!(e.contains(want), "want `{want}`, got: {e}");
    }
    // Bytes that are not text.
    let e = format!(
        "{:#}",
        Frames::new(&b"ITEM: TIMESTEP\n\xff\xfe\n"[..])
            .collect::<Result<Vec<_>, _>>()
            .unwrap_err()
    );
    assert!(e.contains("line 2: not text"), "{e}");
}

#[test]
fn a_dilute_frame_in_a_huge_box_is_measured() {
    // Two primaries of 0.1 µm in a box of 1 m: their contact reach gives 5e6 cells per axis.
    let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n\
                ITEM: ATOMS id type x y z radius\n1 3 0.5 0.5 0.5 1e-7\n2 3 0.5000002 0.5 0.5 1e-7\n3 3 0.1 0.9 0.2 1e-7\n";
    let frame = &read_dump(text).unwrap()[0];
    let m = frame_aggregates(frame, &[], 0.02).unwrap();
    assert_eq!((m.contacts, m.summary.aggregates, m.summary.largest), (1, 2, 2));
}

/// Endless dump text: frame after frame of two atoms, made as it is read.
struct Endless {
    frame: u64,
    pending: Vec<u8>,
    at: usize,
}

impl Read for Endless {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.at == self.pending.len() {
            self.pending = format!("ITEM: TIME\n{}\n{HEAD}1 3 1 1 1 0.5\n2 3 2 1 1 0.5\n", self.frame)
                .replace("TIMESTEP\n0\n", &format!("TIMESTEP\n{}\n", self.frame * 10))
                .into_bytes();
            self.at = 0;
            self.frame += 1;
        }
        let n = buf.len().min(self.pending.len() - self.at);
        buf[..n].copy_from_slice(&self.pending[self.at..self.at + n]);
        self.at += n;
        Ok(n)
    }
}

#[test]
fn a_series_is_read_frame_by_frame() {
    // A series without an end: each frame comes as soon as it is read, which a reader that
    // holds the whole text first could never give.
    let input: Box<dyn BufRead> = Box::new(BufReader::new(Endless {
        frame: 0,
        pending: Vec::new(),
        at: 0,
    }));
    let frames: Vec<_> = Frames::new(input).take(1000).map(|f| f.unwrap()).collect();
    assert_eq!(frames.len(), 1000);
    assert_eq!((frames[999].timestep, frames[999].time), (9990, Some(999.0)));
}

/// Text a mutation may insert: what a damaged or hostile dump may hold.
const HOSTILE: &[&str] = &[
    "nan",
    "-nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-320",
    "0",
    "-1",
    "18446744073709551615",
    "18446744073709551616",
    "ITEM: TIMESTEP\n",
    "ITEM: NUMBER OF ATOMS\n",
    "ITEM: BOX BOUNDS xy xz yz\n",
    "ITEM: ATOMS",
    " diameter",
    " mass",
    " element",
    " xs ys zs",
    "ITEM: TIME\n",
    "ITEM: UNITS\n",
    "\n",
    " ",
    "\t",
    "\r",
];

#[derive(Clone, Debug)]
enum Mutation {
    Truncate(usize),
    Delete(usize, usize),
    Byte(usize, u8),
    Insert(usize, &'static str),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), 1usize..40).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Mutation::Byte(a, b)),
        (any::<usize>(), prop::sample::select(HOSTILE)).prop_map(|(a, t)| Mutation::Insert(a, t)),
    ]
}

fn mutate(text: &[u8], changes: &[Mutation]) -> Vec<u8> {
    let mut b = text.to_vec();
    for m in changes {
        let at = |p: usize, b: &Vec<u8>| p % (b.len() + 1);
        match *m {
            Mutation::Truncate(p) => b.truncate(at(p, &b)),
            Mutation::Delete(p, n) => {
                let p = at(p, &b);
                let end = (p + n).min(b.len());
                b.drain(p..end);
            }
            Mutation::Byte(p, v) => {
                if !b.is_empty() {
                    let p = p % b.len();
                    b[p] = v;
                }
            }
            Mutation::Insert(p, t) => {
                let p = at(p, &b);
                b.splice(p..p, t.bytes());
            }
        }
    }
    b
}

/// Reads every frame of `bytes` and measures the frames read: errors are fine, a panic is not.
fn read_and_measure(bytes: &[u8]) {
    for frame in Frames::new(bytes) {
        match frame {
            Ok(f) => {
                let _ = f.positions();
                let _ = f.radii();
                for types in [&[][..], &[3][..]] {
                    let _ = frame_aggregates(&f, types, 0.02);
                }
            }
            Err(_) => break,
        }
    }
}

/// Two frames as LAMMPS and floc write them: units, time, word columns, scaled positions.
const VALID: &str = "ITEM: UNITS\nsi\nITEM: TIME\n0.5\nITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n3\n\
ITEM: BOX BOUNDS pp ff pp\n0 1e-4\n0 2e-4\n0 1e-4\nITEM: ATOMS id type element xs ys zs diameter mass\n\
1 3 Si 0.1 0.5 0.5 6e-6 1e-13\n2 3 Si 0.13 0.5 0.5 6e-6 1e-13\n3 1 O 0.9 0.1 0.2 0 0\n\
ITEM: TIMESTEP\n200\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp ff pp\n0 1e-4\n0 2e-4\n0 1e-4\n\
ITEM: ATOMS id type x y z radius\n1 3 1e-5 1e-4 5e-5 3e-6\n2 3 9.9e-5 1e-4 5e-5 3e-6\n";

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn a_mutated_dump_is_read_or_refused(changes in prop::collection::vec(mutation(), 1..6)) {
        read_and_measure(&mutate(VALID.as_bytes(), &changes));
    }

    #[test]
    fn random_bytes_are_read_or_refused_as_a_dump(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        read_and_measure(&bytes);
    }

    #[test]
    fn a_dump_of_random_numbers_is_read_or_refused(
        count in prop_oneof![3 => Just(None), 1 => "[0-9]{1,20}".prop_map(Some)],
        bounds in prop::collection::vec(prop_oneof![3 => -1e-3f64..1e-3, 1 => any::<f64>()], 6),
        atoms in prop::collection::vec(
            prop::collection::vec(prop_oneof![1 => any::<f64>(), 2 => -1e-3f64..1e-3, 2 => 0f64..1e-5, 1 => Just(3.0)], 5),
            0..12,
        ),
    ) {
        let count = count.unwrap_or_else(|| atoms.len().to_string());
        let mut text = format!(
            "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{count}\nITEM: BOX BOUNDS pp ff pp\n{} {}\n{} {}\n{} {}\nITEM: ATOMS type x y z radius\n",
            bounds[0], bounds[1], bounds[2], bounds[3], bounds[4], bounds[5]
        );
        for a in &atoms {
            text.push_str(&format!("{} {} {} {} {}\n", a[0], a[1], a[2], a[3], a[4]));
        }
        read_and_measure(text.as_bytes());
    }
}
