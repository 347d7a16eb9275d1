use std::path::Path;
use tubemorph::curve::Target;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::{intersect, procedural};
use tubemorph::skeleton::SkeletonSettings;
fn main() {
    let (r, hr, pitch) = (0.5, 3.0, 4.0);
    let tube = procedural::helix_tube(r, hr, pitch, 1.25, 32, 500, false);
    let rig = Rig::build(
        &tube.mesh,
        &RigSettings {
            skeleton: SkeletonSettings {
                sections: Some(300),
                ..Default::default()
            },
            ..Default::default()
        },
    )
    .unwrap();
    println!("{:?}\n{:?}", rig.skeleton.stats, rig.stats);
    let t = Target::parse("Line()")
        .unwrap()
        .load_files(Path::new("."))
        .unwrap();
    let out = rig.deform(&t, &|_| 0.0, 1.0).unwrap();
    let flags = intersect::self_intersecting_faces(&out.positions, &tube.mesh.triangles);
    let bad: Vec<usize> = (0..flags.len()).filter(|&f| flags[f]).collect();
    println!("{} bad faces: {:?}", bad.len(), &bad[..bad.len().min(20)]);
    for &f in bad.iter().take(6) {
        let tri = tube.mesh.triangles[f];
        println!("face {f} ring {} ", tri[0] as usize / 32);
    }
    tubemorph::mesh::write_mesh(
        Path::new("out/helix_straight.obj"),
        &tube.mesh,
        &out.positions,
    )
    .unwrap();
}
#[allow(dead_code)]
fn unused() {}
