//! `cargo xtask sweep | verify | bench`: studies built on the `floc` binary.
//!
//! Each subcommand lands with its issue; until then it says so and exits non-zero.

use anyhow::{bail, Result};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("sweep") | Some("verify") | Some("bench") => {
            bail!(
                "`cargo xtask {}` is not implemented yet (see the open issues)",
                args[0]
            )
        }
        _ => {
            eprintln!("usage: cargo xtask <sweep|verify|bench> [options]");
            std::process::exit(2)
        }
    }
}
