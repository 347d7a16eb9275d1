//! glTF writers. PLACEHOLDER — implemented by the output work.
use nalgebra::Point3;

/// A GLB holding one triangle mesh (positions as f32, recomputed normals, u32 indices).
pub fn mesh_glb_bytes(_positions: &[Point3<f64>], _triangles: &[[u32; 3]]) -> Vec<u8> {
    unimplemented!()
}
