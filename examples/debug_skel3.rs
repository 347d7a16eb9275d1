use tubemorph::mesh::{procedural, spatial::PointIndex};
use tubemorph::skeleton::centerline::shrink_ball;
fn main() {
    let tube = procedural::mitred_elbow(1.0, 5.0, 48, 120);
    let m = &tube.mesh;
    let n = m.vertex_normals();
    let idx = PointIndex::new(&m.positions);
    for v in [
        0usize,
        10,
        48 * 30 + 5,
        48 * 100,
        48 * 119 + 3,
        48 * 130,
        48 * 200 + 7,
    ] {
        let p = m.positions[v];
        let inward = -n[v];
        let r = shrink_ball(&idx, &m.positions, v, &p, &inward, 4.0);
        println!(
            "v {v} p {:.3?} n {:.3?} -> {:?}",
            p,
            n[v],
            r.map(|(c, r)| (c, r))
        );
    }
}
