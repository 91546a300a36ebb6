//! The sweep's grid: its cases, the presets and their validation, the scene text of each case
//! and the hash that is its identity.

use anyhow::{bail, Result};

/// The shear rate γ̇ = U/H = Re μ/(ρ H²) of the reference cell at `re`, 1/s (25 Re with its
/// water and H = 0.2 mm).
pub fn shear_rate(re: f64) -> f64 {
    let scene = floc_core::Scene::embedded_default();
    let f = scene.fluid.expect("the reference cell has a fluid");
    let h = scene.domain.size[1];
    re * f.viscosity / (f.density * h * h)
}

/// One case of the grid.
#[derive(Clone, Debug)]
pub struct Case {
    /// `floc` or `reference` (docs/model.md §9).
    pub settings: String,
    pub model: String,
    pub alpha: f64,
    pub re: f64,
    pub ad: f64,
    pub seed: u64,
}

impl Case {
    pub fn name(&self) -> String {
        format!(
            "{}{}-a{}-re{}-ad{:e}-s{}",
            settings_prefix(&self.settings),
            self.model,
            self.alpha,
            self.re,
            self.ad,
            self.seed
        )
    }

    pub fn primaries(&self) -> u32 {
        primaries_at(self.alpha)
    }
}

/// Primaries of the reference cell at the study's solid fraction α = 4.2 %.
const REFERENCE_PRIMARIES: f64 = 157.0;
const REFERENCE_ALPHA: f64 = 4.2;

/// Primaries in the reference cell at solid fraction `alpha` (%), in proportion to its 157
/// at 4.2 %.
pub(crate) fn primaries_at(alpha: f64) -> u32 {
    (REFERENCE_PRIMARIES * alpha / REFERENCE_ALPHA).round() as u32
}

/// The prefix of case names and table files of a settings bundle: none for floc's own, so
/// that a floc sweep keeps its names.
pub fn settings_prefix(settings: &str) -> &'static str {
    if settings == "reference" {
        "ref-"
    } else {
        ""
    }
}

/// Sweep settings.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Named settings, `floc` and/or `reference` (docs/model.md §9).
    pub settings: Vec<String>,
    pub re: Vec<f64>,
    pub ad: Vec<f64>,
    pub alpha: Vec<f64>,
    pub model: Vec<String>,
    pub seeds: u64,
    /// Simulated time per case, s (unless `strains` is given).
    pub time: f64,
    /// Shear strains γ̇ t per case instead of a time: the same number of strains at every Re.
    pub strains: Option<f64>,
    /// Stop a case once ⟨n⟩ is steady.
    pub until_steady: bool,
}

impl Grid {
    pub fn preset(name: &str) -> Result<Grid> {
        match name {
            // Reduced grid, 0.2 s per case: a few minutes on 2 cores.
            "quick" => Ok(Grid {
                settings: vec!["floc".into()],
                re: vec![1.5, 15.0],
                ad: vec![6e-5, 6e-4, 6e-3],
                alpha: vec![4.2],
                model: vec!["jkr".into()],
                seeds: 1,
                time: 0.2,
                strains: None,
                until_steady: false,
            }),
            // The reference study's grid, each case until steady, 1 000 shear strains at most
            // (docs/steady.md: the most adhesive Re 15 cell is steady after about 550).
            "paper" => Ok(Grid {
                settings: vec!["floc".into()],
                re: vec![1.5, 5.0, 15.0, 50.0, 150.0],
                ad: vec![6e-5, 2e-4, 6e-4, 2e-3, 6e-3],
                alpha: vec![1.2, 2.4, 4.2],
                model: vec!["jkr".into(), "dmt".into()],
                seeds: 1,
                time: 20.0,
                strains: Some(1000.0),
                until_steady: true,
            }),
            other => bail!("--preset {other}: unknown (quick or paper)"),
        }
    }

    pub fn validate(&self) -> Result<()> {
        for (key, list) in [("--re", &self.re), ("--ad", &self.ad), ("--alpha", &self.alpha)] {
            if list.is_empty() {
                bail!("{key}: the list is empty");
            }
            if let Some(v) = list.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                bail!("{key}: {v} must be > 0");
            }
        }
        if let Some(a) = self.alpha.iter().find(|&&a| primaries_at(a) < 2) {
            let n = primaries_at(*a);
            // The smallest α that rounds to 2 primaries, rounded up to four decimals.
            let least = (1.5 * REFERENCE_ALPHA / REFERENCE_PRIMARIES * 1e4).ceil() / 1e4;
            bail!(
                "--alpha: {a} % gives {n} {} in the reference cell (157 at 4.2 %); an \
                 agglomeration case needs at least 2, so α must be at least {least} %",
                if n == 1 { "primary" } else { "primaries" }
            );
        }
        if self.model.is_empty() {
            bail!("--model: the list is empty");
        }
        if self.settings.is_empty() {
            bail!("--settings: the list is empty");
        }
        if let Some(m) = self
            .settings
            .iter()
            .find(|m| !matches!(m.as_str(), "floc" | "reference"))
        {
            bail!("--settings: unknown settings `{m}` (floc or reference)");
        }
        if let Some(m) = self
            .model
            .iter()
            .find(|m| !matches!(m.as_str(), "jkr" | "dmt" | "hertz"))
        {
            bail!("--model: unknown model `{m}` (jkr, dmt or hertz)");
        }
        if self.seeds == 0 {
            bail!("--seeds: must be at least 1");
        }
        if !self.time.is_finite() || self.time <= 0.0 {
            bail!("--time: {} must be > 0 s", self.time);
        }
        if let Some(n) = self.strains {
            if !n.is_finite() || n <= 0.0 {
                bail!("--strains: {n} must be > 0");
            }
        }
        Ok(())
    }

    /// Refuses the grid if any of its cases' scenes is invalid (as `floc check` would), naming
    /// the case and the key, before a sweep runs or schedules any. Seeds do not change a
    /// scene's validity, so one seed a grid point is checked.
    pub fn validate_scenes(&self) -> Result<()> {
        for c in self.cases().iter().filter(|c| c.seed == 1) {
            let text = scene_text(c, self);
            let scene = floc_core::Scene::from_ron(&text)
                .map_err(|e| anyhow::anyhow!("case {}: its scene does not parse: {e}", c.name()))?;
            if let Err(e) = floc_coupling::validate(&scene) {
                bail!("case {}: {e}", c.name());
            }
        }
        Ok(())
    }

    /// Simulated time of a case at `re`, s: `time`, or `strains` / γ̇ with γ̇ = U/H =
    /// Re μ/(ρ H²) in the reference cell.
    pub fn case_time(&self, re: f64) -> f64 {
        match self.strains {
            Some(n) => n / shear_rate(re),
            None => self.time,
        }
    }

    pub fn cases(&self) -> Vec<Case> {
        let mut v = Vec::new();
        for settings in &self.settings {
            for model in &self.model {
                for &alpha in &self.alpha {
                    for &re in &self.re {
                        for &ad in &self.ad {
                            for seed in 1..=self.seeds {
                                v.push(Case {
                                    settings: settings.clone(),
                                    model: model.clone(),
                                    alpha,
                                    re,
                                    ad,
                                    seed,
                                });
                            }
                        }
                    }
                }
            }
        }
        v
    }
}

pub(crate) fn scene_text(c: &Case, g: &Grid) -> String {
    let model = match c.model.as_str() {
        "jkr" => "Jkr",
        "dmt" => "Dmt",
        _ => "Hertz",
    };
    let (settings, sph, solids_extra) = if c.settings == "reference" {
        (
            "    // The reference study's setup as literally as floc runs it (docs/model.md §9).\n    settings: Reference,\n",
            "    sph: (sound_speed: Fixed(1.0), top_wall_particles: Frozen, wall_velocity: Prescribed),\n".to_string(),
            format!(", young_modulus: {:e}", reference_young_modulus(c)),
        )
    } else {
        (
            "",
            "    // c0 = 10 U_max keeps Ma = 0.1 at every Re (the reference c0 = 1 m/s gives Ma 0.75 at Re 150).\n    sph: (sound_speed: MachFactor(10.0)),\n    // The liquid's force on a primary: Stokes drag, torque and lubrication (docs/model.md §5b).\n    coupling: (hydrodynamics: Some(Stokes)),\n".to_string(),
            String::new(),
        )
    };
    format!(
        "// Sweep case {name}: written by `cargo xtask sweep`; rerun with `floc run` on this file.\n(\n    name: \"{name}\",\n    seed: {seed},\n{settings}    walls: Some((top: Reynolds({re:?}))),\n    solids: Some((amount: Count({n}), adhesion: {model}, surface_energy: AdhesionNumber({ad:e}){solids_extra})),\n{sph}    time: (end: Time({t:?}), until_steady: {us}),\n    output: (sample_interval: {si:e}, checkpoint_interval: Some({ci:e})),\n)\n",
        name = c.name(),
        seed = 1000 + c.seed,
        re = c.re,
        n = c.primaries(),
        ad = c.ad,
        t = g.case_time(c.re),
        us = g.until_steady,
        // A sample per strain over 1 000 strains; 200 samples a case of a given time.
        si = g.case_time(c.re) / g.strains.map_or(200.0, |n| n.max(200.0)),
        ci = g.case_time(c.re) / 10.0,
    )
}

/// The solids' Young's modulus the reference settings give case `c` (it depends on the wall
/// speed, so on Re: docs/model.md §9), from floc-core's own rule.
fn reference_young_modulus(c: &Case) -> f64 {
    let mut scene = floc_core::Scene::embedded_default();
    scene.walls.as_mut().unwrap().top = floc_core::scene::TopWall::Reynolds(c.re);
    let solids = scene.solids.as_mut().unwrap();
    solids.amount = floc_core::scene::Amount::Count(c.primaries());
    floc_coupling::settings::apply(&scene, floc_core::Settings::Reference)
        .ok()
        .and_then(|s| s.solids.map(|s| s.young_modulus))
        // No decade holds: the case's own validation will say why.
        .unwrap_or(floc_core::settings::REFERENCE_YOUNG_MODULUS)
}

/// A case's identity: the hash of its whole scene text, the one `floc run` records.
pub(crate) use floc_core::scene_hash;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_grids_are_refused_with_the_key() {
        let mut g = Grid::preset("quick").unwrap();
        g.model = vec!["sticky".into()];
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("unknown model `sticky`"));
        let mut g = Grid::preset("quick").unwrap();
        g.re = vec![15.0, 0.0];
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--re: 0 must be > 0"));
        let mut g = Grid::preset("quick").unwrap();
        g.ad.clear();
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--ad: the list is empty"));
        let mut g = Grid::preset("quick").unwrap();
        g.alpha = vec![4.2, 0.02];
        let e = g.validate().unwrap_err().to_string();
        assert!(
            e.contains("--alpha: 0.02 % gives 1 primary in") && e.contains("at least 0.0402 %"),
            "{e}"
        );
        g.alpha = vec![0.0402];
        g.validate().expect("two primaries");
        // A grid point whose scene is invalid is refused before anything runs, naming the case
        // and the key: at Ad 1e5 a JKR contact holds to 63 µm, beyond half the 75 µm box.
        let mut g = Grid::preset("quick").unwrap();
        g.validate_scenes().expect("the quick grid's scenes are valid");
        g.ad = vec![6e-4, 1e5];
        let e = g.validate_scenes().unwrap_err().to_string();
        assert!(
            e.contains("case jkr-a4.2-re1.5-ad1e5-s1") && e.contains("`solids.surface_energy`"),
            "{e}"
        );
        assert!(Grid::preset("huge").is_err());
        assert_eq!(Grid::preset("paper").unwrap().cases().len(), 5 * 5 * 3 * 2);
    }

    #[test]
    fn every_reference_case_of_the_paper_grid_is_a_valid_reference_scene() {
        let mut grid = Grid::preset("paper").unwrap();
        grid.settings = vec!["floc".into(), "reference".into()];
        let cases = grid.cases();
        assert_eq!(cases.len(), 2 * 150);
        for c in cases.iter().filter(|c| c.ad == 6e-3 && c.model == "jkr") {
            let scene = floc_core::Scene::from_ron(&scene_text(c, &grid)).unwrap();
            let (d, plan) = floc_coupling::validate(&scene).unwrap_or_else(|e| panic!("{}: {e}", c.name()));
            if c.settings == "reference" {
                assert!(c.name().starts_with("ref-"));
                assert_eq!(scene.settings, floc_core::Settings::Reference);
                assert!(plan.wall_impact_overlap.unwrap() <= 0.5, "{}", c.name());
            } else {
                assert_eq!(scene.settings, floc_core::Settings::Floc);
                assert!((d.mach.unwrap() - 0.1).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn a_strain_count_gives_every_re_the_same_shear_strain() {
        let mut grid = Grid::preset("paper").unwrap();
        assert_eq!(grid.strains, Some(1000.0));
        for c in grid.cases().iter().filter(|c| c.ad == 6e-3 && c.model == "jkr") {
            let scene = floc_core::Scene::from_ron(&scene_text(c, &grid)).unwrap();
            let d = scene.validate().unwrap();
            let floc_core::scene::End::Time(t) = scene.time.end else {
                panic!("not a time")
            };
            let strain = t * d.top_velocity / scene.domain.size[1];
            assert!((strain - 1000.0).abs() < 1e-6, "{}: {strain}", c.name());
            assert!(scene.time.until_steady);
        }
        // The reference cell: γ̇ = 25 Re per second.
        assert!((grid.case_time(15.0) - 1000.0 / 375.0).abs() < 1e-12);
        grid.strains = None;
        assert_eq!(grid.case_time(15.0), grid.time);
    }
}
