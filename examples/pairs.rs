//! List crossing face pairs of a mesh with how many vertices they share (a debugging aid).
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let m = tubemorph::mesh::load_mesh(std::path::Path::new(&path))
        .unwrap()
        .mesh;
    let pairs = tubemorph::mesh::intersect::intersecting_pairs(&m.positions, &m.triangles);
    let mut by = [0usize; 4];
    for &(f, g) in &pairs {
        let (a, b) = (m.triangles[f as usize], m.triangles[g as usize]);
        let s = a.iter().filter(|v| b.contains(v)).count();
        by[s] += 1;
    }
    println!("{} pairs, by shared vertices {:?}", pairs.len(), by);
    for &(f, g) in pairs.iter().take(5) {
        let (a, b) = (m.triangles[f as usize], m.triangles[g as usize]);
        let na = (m.positions[a[1] as usize] - m.positions[a[0] as usize])
            .cross(&(m.positions[a[2] as usize] - m.positions[a[0] as usize]))
            .normalize();
        let nb = (m.positions[b[1] as usize] - m.positions[b[0] as usize])
            .cross(&(m.positions[b[2] as usize] - m.positions[b[0] as usize]))
            .normalize();
        println!("{f} {a:?} {g} {b:?} dot {:.4}", na.dot(&nb));
    }
}
