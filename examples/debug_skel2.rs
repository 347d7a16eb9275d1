use tubemorph::mesh::{procedural, topology};
use tubemorph::skeleton::centerline;
fn main() {
    let tube = procedural::mitred_elbow(1.0, 5.0, 48, 120);
    let m = &tube.mesh;
    let adj = topology::vertex_adjacency(m);
    let members: Vec<usize> = (0..m.positions.len()).collect();
    let loops = topology::boundary_loops(m);
    println!("report {:?}", topology::analyze(m));
    let ends = centerline::find_ends(&m.positions, &adj, &members, &loops).unwrap();
    println!("ends {:?}", ends);
    let n = m.vertex_normals();
    let mut outward = 0;
    for (p, nn) in m.positions.iter().zip(&n) {
        if p.coords.dot(nn) > 0.0 {
            outward += 1;
        }
    }
    println!("normals pointing away from origin: {outward}/{}", n.len());
    match centerline::initial_centerline(&m.positions, &m.triangles, &n, &adj, &members, ends) {
        Ok(c) => println!("ok {}", c.points.len()),
        Err(e) => println!("{e}"),
    }
}
