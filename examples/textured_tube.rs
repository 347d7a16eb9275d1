//! Write a textured tube as a glTF exporter would: split at one UV seam
//! along the tube and at its two cap islands, with TEXCOORD_0, COLOR_0 and a
//! material whose checker PNG is embedded. CI deforms it and checks the
//! result with the glTF validator and in Blender:
//!
//! `cargo run --release --example textured_tube -- out/ci/textured_tube.glb`
use tubemorph::mesh::exported::exported_tube;
use tubemorph::mesh::{procedural, Surface};
use tubemorph::output::write_surface;

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/textured_tube.glb".into());
    let tube = procedural::s_bend_bumpy(1.0, 5.0, 32, 160, true);
    let e = exported_tube(&tube);
    let n = e.mesh.positions().len();
    let surface = Surface::new(e.mesh.triangles().to_vec(), n, e.attributes, None);
    let path = std::path::PathBuf::from(path);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).expect("create the output folder");
    }
    write_surface(&path, &surface, e.mesh.positions()).expect("write the GLB");
    println!(
        "{}: {n} vertices ({} before the UV split)",
        path.display(),
        tube.mesh.positions().len()
    );
}
