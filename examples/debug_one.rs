use tubemorph::mesh::{load_mesh, topology};
use tubemorph::skeleton::centerline;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let m = load_mesh(std::path::Path::new(&path)).unwrap().mesh;
    let adj = topology::vertex_adjacency(&m);
    let comps = topology::connected_components(&m);
    let members: Vec<usize> = (0..m.positions.len())
        .filter(|&v| comps.label[v] == 0)
        .collect();
    let loops = topology::boundary_loops(&m);
    println!("report {:?}", topology::analyze(&m));
    let ends = centerline::find_ends(&m.positions, &adj, &members, &loops).unwrap();
    println!("ends {:?}", ends);
    match centerline::initial_centerline(
        &m.positions,
        &m.triangles,
        &m.vertex_normals(),
        &adj,
        &members,
        ends,
    ) {
        Ok(c) => println!("ok {} r {}", c.points.len(), c.typical_radius),
        Err(e) => println!("{e}"),
    }
}
