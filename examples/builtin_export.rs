//! Write the built-in colon of `tests/data/scenes/unfold_small.ron` as an OBJ (a debugging aid).
fn main() {
    let c = tubemorph::scene::builtin::Colon {
        length: 40.0,
        radius: 1.2,
        haustra: 10,
        around: 32,
        rings: 160,
        capped: false,
        seed: 2,
        ..Default::default()
    };
    let m = c.mesh();
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "/tmp/colon_small.obj".into());
    let mut s = String::new();
    for p in &m.positions {
        s += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for t in &m.triangles {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(out, s).unwrap();
}
