//! Every dependency a package of the workspace declares is used by it: a `[dependencies]`
//! entry by its library or binary code (outside `#[cfg(test)]` modules), a
//! `[dev-dependencies]` entry by its tests, benchmarks or examples (or its test modules), a
//! `[build-dependencies]` entry by its build script. Each crate's name is looked for as a
//! path (`name::`, `use name`, `extern crate name`) in the package's Rust sources: a
//! dependency that no code names is reported, and so is a `[dependencies]` entry that only
//! the tests name (it belongs in `[dev-dependencies]`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Declared dependencies known to be unused, each to be dropped (none now). An entry that is
/// used again, or no longer declared, fails the test too, so that this list only shrinks.
const PENDING: &[(&str, &str, &str)] = &[];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The package folders of the workspace, relative to its root ("" for the root package).
fn packages() -> Vec<String> {
    let manifest = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
    let members = manifest
        .split("members = [")
        .nth(1)
        .and_then(|rest| rest.split(']').next())
        .expect("the workspace lists its members");
    let mut out = vec![String::new()];
    out.extend(
        members
            .split(',')
            .map(|m| m.trim().trim_matches('"').to_string())
            .filter(|m| !m.is_empty()),
    );
    out
}

/// The dependencies a manifest declares, by section (`dependencies`, `dev-dependencies`,
/// `build-dependencies`): the names as Cargo knows them.
fn declared(manifest: &str) -> BTreeMap<String, Vec<String>> {
    let mut out: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut section = String::new();
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            section = line.trim_matches(['[', ']']).to_string();
            continue;
        }
        if !["dependencies", "dev-dependencies", "build-dependencies"].contains(&section.as_str())
            || line.is_empty()
            || line.starts_with('#')
        {
            continue;
        }
        let name = line
            .split(['=', '.'])
            .next()
            .unwrap_or_default()
            .trim()
            .trim_matches('"');
        if !name.is_empty() {
            out.entry(section.clone()).or_default().push(name.to_string());
        }
    }
    out
}

/// The Rust files under `dir` (not under `target/`, nor under another package's folder).
fn rust_files(dir: &Path, skip: &[PathBuf], out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n == "target" || n == ".git") || skip.contains(&p) {
                continue;
            }
            rust_files(&p, skip, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// A file's code and its test code: the part after the first `#[cfg(test)]` line is taken
/// for the tests (floc keeps its unit tests at the end of each file).
fn split_tests(text: &str) -> (&str, &str) {
    match text.find("\n#[cfg(test)]") {
        Some(k) => text.split_at(k),
        None => (text, ""),
    }
}

/// `code` without its line comments (doc comments included): a crate named in prose is not
/// a use of it.
fn without_comments(code: &str) -> String {
    code.lines()
        .map(|l| l.split("//").next().unwrap_or_default())
        .collect::<Vec<_>>()
        .join("\n")
}

/// Whether `code` names the crate `krate` (its name with `_` for `-`) as a path, outside
/// comments.
fn names(code: &str, krate: &str) -> bool {
    let code = &without_comments(code);
    let krate = krate.replace('-', "_");
    let bytes = code.as_bytes();
    let mut from = 0;
    while let Some(k) = code[from..].find(&krate) {
        let at = from + k;
        from = at + krate.len();
        let before = at.checked_sub(1).map(|i| bytes[i]);
        let after = &code[from..];
        let boundary = before.is_none_or(|b| !(b.is_ascii_alphanumeric() || b == b'_' || b == b':'));
        if !boundary {
            continue;
        }
        let prefix = &code[..at];
        let used = after.starts_with("::")
            || prefix.ends_with("use ")
            || prefix.ends_with("extern crate ")
            || (prefix.trim_end().ends_with("use") && after.trim_start().starts_with("::"));
        if used {
            return true;
        }
    }
    false
}

#[test]
fn every_declared_dependency_is_used_where_it_is_declared() {
    let all = packages();
    let mut problems = Vec::new();
    let mut pending_seen = Vec::new();
    for pkg in &all {
        let dir = root().join(pkg);
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
        // The root package's folder holds the others: skip theirs.
        let skip: Vec<PathBuf> = all
            .iter()
            .filter(|p| !p.is_empty() && p != &pkg)
            .map(|p| root().join(p))
            .collect();
        let (mut code, mut tests, mut build) = (String::new(), String::new(), String::new());
        let mut files = Vec::new();
        rust_files(&dir, &skip, &mut files);
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            let rel = f.strip_prefix(&dir).unwrap();
            let first = rel
                .components()
                .next()
                .map(|c| c.as_os_str().to_string_lossy().into_owned());
            match first.as_deref() {
                Some("build.rs") => build.push_str(&text),
                Some("src") => {
                    let (c, t) = split_tests(&text);
                    code.push_str(c);
                    tests.push_str(t);
                }
                _ => tests.push_str(&text),
            }
        }
        for (section, deps) in declared(&manifest) {
            for dep in deps {
                let pending = PENDING.contains(&(pkg.as_str(), section.as_str(), dep.as_str()));
                let used = match section.as_str() {
                    "dependencies" => names(&code, &dep),
                    "build-dependencies" => names(&build, &dep),
                    _ => names(&tests, &dep) || names(&code, &dep),
                };
                let where_ = if pkg.is_empty() {
                    "the root package"
                } else {
                    pkg.as_str()
                };
                if pending {
                    pending_seen.push((pkg.clone(), section.clone(), dep.clone()));
                    if used {
                        problems.push(format!(
                            "{where_}: [{section}] {dep} is used now: drop it from PENDING in tests/dependencies.rs"
                        ));
                    }
                } else if !used && section == "dependencies" && names(&tests, &dep) {
                    problems.push(format!(
                        "{where_}: [{section}] {dep} is used only by tests: move it to [dev-dependencies]"
                    ));
                } else if !used {
                    problems.push(format!(
                        "{where_}: [{section}] {dep} is declared but no code uses it: remove it"
                    ));
                }
            }
        }
    }
    for (pkg, section, dep) in PENDING {
        if !pending_seen
            .iter()
            .any(|(p, s, d)| p == pkg && s == section && d == dep)
        {
            problems.push(format!(
                "{pkg}: [{section}] {dep} is no longer declared: drop it from PENDING in tests/dependencies.rs"
            ));
        }
    }
    assert!(
        problems.is_empty(),
        "unused dependencies:\n  {}",
        problems.join("\n  ")
    );
}

#[test]
fn the_check_sees_a_crate_named_in_code_and_not_one_named_in_prose() {
    assert!(names("use glam::DVec3;", "glam"));
    assert!(names("let v = glam::DVec3::ZERO;", "glam"));
    assert!(names("use floc_core::{Scene};", "floc-core"));
    assert!(names("extern crate flate2;", "flate2"));
    assert!(!names("// glam vectors, see floc_core", "glam"));
    assert!(!names("/// (`floc_sph::lattice`, the density ...)", "floc-sph"));
    assert!(!names("use my_glam::X;", "glam"));
    assert!(!names("floc_core_extra::x()", "floc-core"));
    let (code, tests) = split_tests("use a::b;\n#[cfg(test)]\nmod tests { use c::d; }");
    assert!(names(code, "a") && !names(code, "c") && names(tests, "c"));
    let d = declared("[dependencies]\nglam.workspace = true\nresvg = { version = \"0.45\" }\n# x\n[dev-dependencies]\nproptest = \"1\"\n[lints]\nworkspace = true\n");
    assert_eq!(d["dependencies"], ["glam", "resvg"]);
    assert_eq!(d["dev-dependencies"], ["proptest"]);
    assert_eq!(d.len(), 2);
}
