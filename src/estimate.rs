//! What a run will cost before it starts: its steps and shear strains, its memory and a
//! rough wall time (`floc check`, and the warnings `floc run` gives first).

use floc_core::scene::End;
use floc_core::{Counts, Derived, Scene};

/// Particle-steps per second of the reference cell (1 333 particles, 330 770 steps to 1 s in
/// 4.4 minutes on two cores of an AMD EPYC with the AVX2 pair loops): the rate the wall-time
/// estimate assumes. Other machines, thread counts and scenes (a dry or crowded one) differ.
pub const PARTICLE_STEPS_PER_S: f64 = 1.67e6;

/// Peak memory of a run beyond its particles, bytes (the binary, the thread pool, buffers).
const BASE_BYTES: f64 = 6.0e6;
/// Memory per fluid or wall particle, bytes: its state, its SPH pairs and sums.
const FLUID_BYTES: f64 = 900.0;
/// Memory per primary, bytes: its state as a boundary particle of the fluid, its DEM pairs,
/// contacts and sub-step state.
const SOLID_BYTES: f64 = 2400.0;

/// The peak memory of a run of `counts` particles, bytes: measured (peak resident set of `floc
/// run`) from 1.6 thousand to 97 thousand particles, within about 10 %.
pub fn memory_bytes(counts: &Counts) -> f64 {
    BASE_BYTES + FLUID_BYTES * (counts.fluid + counts.wall) as f64 + SOLID_BYTES * counts.solid as f64
}

/// The total step count of a run that ends at `end` with time step `dt` (as `floc run`
/// counts it for `time.end`).
pub fn steps_of(end: &End, dt: f64) -> u64 {
    match *end {
        End::Steps(n) => n,
        End::Time(t) => ((t / dt) - 1e-9).ceil().max(1.0) as u64,
    }
}

/// The shear strains γ̇ t = U t / H of `time` seconds of `scene`, with a moving top wall.
pub fn strains(scene: &Scene, derived: &Derived, time: f64) -> Option<f64> {
    let u = derived.top_velocity.abs();
    (scene.walls.is_some() && u > 0.0).then(|| u * time / scene.domain.size[1])
}

/// The wall time of `steps` steps of `counts` particles at [`PARTICLE_STEPS_PER_S`], s.
pub fn wall_seconds(counts: &Counts, steps: u64) -> f64 {
    counts.total as f64 * steps as f64 / PARTICLE_STEPS_PER_S
}

/// `seconds` as hours, minutes and seconds: `1:02:03`, `4:05` (m:ss), `7 s`.
pub fn hms(seconds: f64) -> String {
    if !seconds.is_finite() || seconds < 0.0 {
        return "?".into();
    }
    let s = seconds.round() as u64;
    let (h, m, s) = (s / 3600, (s / 60) % 60, s % 60);
    if h > 0 {
        format!("{h}:{m:02}:{s:02}")
    } else if m > 0 {
        format!("{m}:{s:02}")
    } else {
        format!("{s} s")
    }
}

/// `bytes` in MB or GB (decimal), to two significant figures or more.
pub fn size(bytes: f64) -> String {
    if bytes >= 1e9 {
        format!("{:.1} GB", bytes / 1e9)
    } else {
        format!("{:.0} MB", (bytes / 1e6).max(1.0))
    }
}

/// This machine's memory, bytes (`MemTotal` of /proc/meminfo), where it can be read.
pub fn machine_memory() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// A warning when a run of `counts` particles needs more memory than this machine has.
pub fn memory_warning(counts: &Counts) -> Option<String> {
    let need = memory_bytes(counts);
    let have = machine_memory()?;
    (need > have).then(|| {
        format!(
            "the run needs about {} of memory ({} particles), more than this machine's {}",
            size(need),
            counts.total,
            size(have)
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_read_as_hours_minutes_and_seconds() {
        assert_eq!(hms(7.4), "7 s");
        assert_eq!(hms(65.0), "1:05");
        assert_eq!(hms(3723.0), "1:02:03");
        assert_eq!(hms(100.0 * 3600.0), "100:00:00");
        assert_eq!(hms(f64::INFINITY), "?");
    }

    #[test]
    fn the_reference_cell_needs_a_few_megabytes() {
        let d = Scene::embedded_default().validate().unwrap();
        let m = memory_bytes(&d.counts);
        // Measured: 7.5 MB peak for 1 594 particles (418 primaries); the reference cell has
        // 1 333 (157).
        assert!((6e6..1e7).contains(&m), "{m}");
        assert_eq!(size(m), "7 MB");
    }
}
