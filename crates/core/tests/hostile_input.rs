//! The scene reader and the `--set` reader fed random and mutated input: every input gives a
//! scene or a clean error, never a panic (a panic fails the property). A few hundred cases
//! each, so that CI stays quick.

use floc_core::Scene;
use proptest::prelude::*;

/// Text a mutation may insert: numbers no scene should hold, and RON's punctuation.
const HOSTILE: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e308",
    "-1e308",
    "1e-308",
    "18446744073709551615",
    "4294967296",
    "340282366920938463463374607431768211456",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    "\"",
    "\\",
    ",",
    ":",
    "Some(",
    "None",
    "Count(4294967295)",
    "VolumeFraction(0.38)",
    "Steps(0)",
    "\u{0}",
    "é",
    "/*",
    "//",
    "#",
    "r#\"",
    "'",
];

/// One change to a text.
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

/// `text` with `changes` applied (positions taken modulo the length), as text (bytes that are
/// not UTF-8 replaced).
fn mutate(text: &str, changes: &[Mutation]) -> String {
    let mut b = text.as_bytes().to_vec();
    for m in changes {
        let at = |p: usize, b: &Vec<u8>| if b.is_empty() { 0 } else { p % (b.len() + 1) };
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
    String::from_utf8_lossy(&b).into_owned()
}

/// The scene texts the mutations start from: the reference cell as floc writes it, and the
/// shipped scene files.
fn bases() -> Vec<String> {
    vec![
        Scene::embedded_default().to_ron(),
        include_str!("../../../scenes/dem-box.ron").to_string(),
        include_str!("../../../scenes/dem-pair-jkr.ron").to_string(),
        include_str!("../../../scenes/couette.ron").to_string(),
        "(name: \"a\", solids: Some((amount: Count(3), placement: Explicit([(position: (1e-5, 2e-5, 3e-5), velocity: (0, 0, 0))]))))".to_string(),
    ]
}

/// Reads and validates `text`: any error is fine, a panic is not.
fn read_scene(text: &str) {
    if let Ok(scene) = Scene::from_ron(text) {
        let _ = scene.validate();
        let _ = scene.to_ron();
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn a_mutated_scene_file_is_read_or_refused(base in 0usize..5, changes in prop::collection::vec(mutation(), 1..5)) {
        read_scene(&mutate(&bases()[base], &changes));
    }

    #[test]
    fn random_text_is_read_or_refused_as_a_scene(text in "\\PC{0,200}") {
        read_scene(&text);
    }

    #[test]
    fn a_mutated_override_is_applied_or_refused(
        which in 0usize..8,
        changes in prop::collection::vec(mutation(), 0..4),
    ) {
        let valid = [
            "walls.top=Reynolds(50.0)",
            "solids.amount=Count(47)",
            "domain.size=(1e-4, 2e-4, 1e-4)",
            "output.snapshot_interval=Some(0.01)",
            "name=\"a \\\"quoted\\\" name\\u{e9}\"",
            "solids.placement=Explicit([(position: (1e-5, 2e-5, 3e-5), velocity: (0.0, 0.0, 0.0))])",
            "fluid=None",
            "sph.viscosity=MorrisAndArtificial(0.1)",
        ];
        let assignment = mutate(valid[which], &changes);
        if let Ok(scene) = Scene::default().with_override(&assignment) {
            let _ = scene.validate();
        }
    }

    #[test]
    fn any_name_reads_back_through_its_escapes(name in "\\PC{0,40}|[\"\\\\\n\t\r\0a-z]{0,20}") {
        let escaped: String = name
            .chars()
            .map(|c| match c {
                '"' => "\\\"".to_string(),
                '\\' => "\\\\".to_string(),
                '\n' => "\\n".to_string(),
                c if c.is_control() => format!("\\u{{{:x}}}", c as u32),
                c => c.to_string(),
            })
            .collect();
        let scene = Scene::default().with_override(&format!("name=\"{escaped}\"")).unwrap();
        prop_assert_eq!(scene.name, name);
    }

    #[test]
    fn random_text_is_applied_or_refused_as_an_override(key in "[a-z_.]{0,24}", value in "\\PC{0,80}") {
        if let Ok(scene) = Scene::default().with_override(&format!("{key}={value}")) {
            let _ = scene.validate();
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn values_nested_to_any_depth_are_read_or_refused(depth in 0usize..200_000, open in prop::sample::select(&["(", "[", "Some(", "Count("][..])) {
        let close = if open == "[" { "]" } else { ")" };
        let value = format!("{}1.0{}", open.repeat(depth), close.repeat(depth));
        let _ = Scene::default().with_override(&format!("domain.size={value}"));
        read_scene(&format!("(domain: (size: {value}))"));
    }
}
