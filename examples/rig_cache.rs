//! Rig build against rig-cache load (issue 12): `cargo run --release
//! --example rig_cache -- AROUND RINGS [SECTIONS]` (200 500 300 ≈ 100k
//! vertices). Prints the median of 3 builds, the cache write, the median of
//! 5 loads, their ratio and the file size.
use std::time::Instant;
use tubemorph::deform::{cache, Rig, RigSettings};
use tubemorph::mesh::procedural;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse().expect("AROUND RINGS [SECTIONS]"))
        .collect();
    let (around, rings) = (a[0], a[1]);
    let tube = procedural::s_bend_bumpy(1.0, 12.0, around, rings, true);
    let mut settings = RigSettings::default();
    settings.skeleton.sections = a.get(2).copied();
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    let mut builds = Vec::new();
    let mut rig = None;
    for _ in 0..3 {
        let t = Instant::now();
        rig = Some(Rig::build(&tube.mesh, &settings).expect("a tube"));
        builds.push(ms(t));
    }
    let rig = rig.expect("built");
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("rig.bin");
    let t = Instant::now();
    let bytes = cache::save(&rig, &cache::rig_key(&tube.mesh, &settings), &path).expect("written");
    let write = ms(t);
    let loads: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            cache::load(&path, &tube.mesh, &settings).expect("loaded");
            ms(t)
        })
        .collect();
    let (build, load) = (median(builds), median(loads));
    println!(
        "{} vertices, {} sections: build {build:.0} ms, write {write:.0} ms, load {load:.0} ms ({:.1}% of the build), {:.1} MB",
        tube.mesh.positions().len(),
        rig.skeleton.sections.len(),
        100.0 * load / build,
        bytes as f64 / 1e6
    );
}
