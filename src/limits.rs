//! Documented limits on every size a file or a user can set.
//!
//! Nothing is allocated from a count that has not been checked against one
//! of these (or against the bytes actually present in the file): a hostile
//! header cannot make tubemorph allocate gigabytes, and no user setting can
//! make it run for hours. Each limit is chosen so that the largest allowed
//! input still fits in a few GiB of memory and finishes; beyond it the input
//! is refused (exit 1) with one line that names the limit and what the input
//! would have cost. The README's "Hostile input" section repeats this table.
//!
//! | what | limit | why |
//! |---|---|---|
//! | a mesh file | [`MAX_MESH_FILE_BYTES`] (1 GiB) | read whole; parse structures are a few times the file |
//! | glTF buffers of one file, all together | [`MAX_GLTF_BUFFER_BYTES`] (1 GiB) | read whole |
//! | a scene, polyline or centerline file | [`MAX_TEXT_FILE_BYTES`] (64 MiB) | |
//! | vertices of a mesh (file or built-in) | [`MAX_VERTICES`] (2,097,152) | the rig of 1M vertices takes ~1.2 GB |
//! | triangles of a mesh | [`MAX_TRIANGLES`] (4,194,304) | twice the vertices, as in a closed tube |
//! | cross sections | [`MAX_SECTIONS`] (2000) | twice the paper's 1000; 4000 took 31 s on a 10k-vertex colon |
//! | smoothing iterations of Algorithm 1 | [`MAX_SMOOTHING_ITERATIONS`] (200) | the default is 60; 1000 took 88 s on the 10k-vertex HuBMAP colon |
//! | points of a polyline / centerline file | [`MAX_POLYLINE_POINTS`] (1,000,000) | |
//! | built-in tube: haustral folds, hose ribs | [`MAX_BUILTIN_FEATURES`] (10,000) | the colon's profile sums over its folds per vertex |
//! | image side | [`MAX_IMAGE_SIDE`] (16384) | |
//! | image pixels (width × height) | [`MAX_IMAGE_PIXELS`] (33,177,600 = 7680 × 4320) | 32 bytes per pixel in memory, plus the encoders |
//! | samples per pixel | [`MAX_SAMPLES`] (64) | |
//! | `stretch` | [`STRETCH_RANGE`] (0.001 to 1000) | a target 10³⁰⁰ times longer overflows |
//! | `twist` | [`MAX_TWIST_DEGREES`] (±10⁶ degrees) | |
//! | frames of a scene | [`MAX_FRAMES`] (1,000,000) | memory does not grow with frames, except the morph file |
//! | the morph-target GLB | [`MAX_GLB_BYTES`] (4 GiB − 1) | glTF's 32-bit length field; held in memory until written |
//! | thumbnails on a contact sheet | [`MAX_CONTACT_THUMBNAILS`] (1024) | longer sequences show every k-th frame |
//! | frames an automatic camera frames the sequence from | [`MAX_FRAMING_FRAMES`] (4096) | spread evenly over longer scenes |
//! | frames of a shape-space panel | [`MAX_SHAPE_SPACE_FRAMES`] (1000) | longer scenes get none (`shape_space: {skipped}`): the distance matrix grows with frames² |
//!
//! ```
//! use tubemorph::limits::{check_morph_glb, check_sections, MAX_SECTIONS};
//! assert!(check_sections(MAX_SECTIONS).is_ok());
//! let e = check_sections(100_000).unwrap_err();
//! assert!(e.to_string().contains("limit of 2000"), "{e}");
//! let e = check_morph_glb(20_000, 40_000, 1_000_000, true).unwrap_err();
//! assert!(e.to_string().contains("4 GiB"), "{e}");
//! ```

/// Largest mesh file read (OBJ, PLY, STL, OFF, glTF JSON, GLB).
pub const MAX_MESH_FILE_BYTES: u64 = 1 << 30;
/// Largest total of the external and embedded buffers of one glTF file.
pub const MAX_GLTF_BUFFER_BYTES: u64 = 1 << 30;
/// Largest scene, polyline or centerline file.
pub const MAX_TEXT_FILE_BYTES: u64 = 64 << 20;
/// Largest GLB or PC2 frame file `check` reads whole (PC2 files are read a
/// frame at a time and only need their header to match their size).
pub const MAX_CHECK_FILE_BYTES: u64 = 1 << 30;
/// Largest image file `check` decodes.
pub const MAX_IMAGE_FILE_BYTES: u64 = 1 << 30;

/// Most vertices in one mesh, from a file or built in.
pub const MAX_VERTICES: usize = 1 << 21;
/// Most triangles in one mesh.
pub const MAX_TRIANGLES: usize = 1 << 22;
/// Most cross sections (`--sections`, `skeleton: (sections: N)`).
pub const MAX_SECTIONS: usize = 2000;
/// Most smoothing iterations of Algorithm 1 (`max_iterations`).
pub const MAX_SMOOTHING_ITERATIONS: usize = 200;
/// Most points in a polyline or centerline file.
pub const MAX_POLYLINE_POINTS: usize = 1_000_000;
/// Most haustral folds of a built-in `Colon`, ribs of a built-in `Hose`.
pub const MAX_BUILTIN_FEATURES: usize = 10_000;

/// Largest image width or height.
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// Most pixels in one image (8K UHD).
pub const MAX_IMAGE_PIXELS: u64 = 7680 * 4320;
/// Most samples per pixel.
pub const MAX_SAMPLES: u32 = 64;
/// Bytes the renderer keeps per pixel (RGBA f32, depth f32, normal 3 × f32).
pub const IMAGE_BYTES_PER_PIXEL: u64 = 32;

/// Smallest and largest `stretch` (target length / source length).
pub const STRETCH_RANGE: (f64, f64) = (1e-3, 1e3);
/// Largest `twist` in degrees either way (about 2800 turns).
pub const MAX_TWIST_DEGREES: f64 = 1e6;

/// Most frames in a scene.
pub const MAX_FRAMES: usize = 1_000_000;
/// Largest GLB (the header's length is a u32).
pub const MAX_GLB_BYTES: u64 = u32::MAX as u64;
/// Most frames an automatic camera frames the whole sequence from (a
/// longer scene is framed from this many frames spread evenly over it).
pub const MAX_FRAMING_FRAMES: usize = 4096;
/// Most thumbnails on a contact sheet.
pub const MAX_CONTACT_THUMBNAILS: usize = 1024;
/// Most frames of a shape-space panel (`report.json` holds frames² distances).
pub const MAX_SHAPE_SPACE_FRAMES: usize = 1000;

/// A size over its limit: the message names the limit and the cost.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct LimitError(pub String);

/// A number for a message: `1e300` rather than its 301 digits.
pub fn num(v: f64) -> String {
    if v.is_finite() && v != 0.0 && !(1e-6..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// `bytes` as a short human-readable size (`1.5 GiB`, `12 MiB`, `900 B`).
pub fn human_bytes(bytes: u128) -> String {
    const UNITS: [&str; 6] = ["KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    if bytes < 1024 {
        return format!("{bytes} B");
    }
    let mut v = bytes as f64 / 1024.0;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    if v >= 100.0 {
        format!("{v:.0} {}", UNITS[unit])
    } else {
        format!("{v:.1} {}", UNITS[unit])
    }
}

/// Check a vertex and triangle count against [`MAX_VERTICES`] / [`MAX_TRIANGLES`].
///
/// # Errors
/// A [`LimitError`] naming `what` (e.g. the file) and the counts.
pub fn check_mesh_size(what: &str, vertices: u64, triangles: u64) -> Result<(), LimitError> {
    if vertices > MAX_VERTICES as u64 {
        return Err(LimitError(format!(
            "{what} has {vertices} vertices, more than the limit of {MAX_VERTICES} \
             (about {} of memory for the rig)",
            human_bytes(vertices as u128 * 1200)
        )));
    }
    if triangles > MAX_TRIANGLES as u64 {
        return Err(LimitError(format!(
            "{what} has {triangles} triangles, more than the limit of {MAX_TRIANGLES}"
        )));
    }
    Ok(())
}

/// Check `--sections` / `sections:` against [`MAX_SECTIONS`].
///
/// # Errors
/// A [`LimitError`] repeating the value.
pub fn check_sections(n: usize) -> Result<(), LimitError> {
    if n > MAX_SECTIONS {
        return Err(LimitError(format!(
            "{n} cross sections is more than the limit of {MAX_SECTIONS} \
             (each is a plane cut through the mesh, re-cut by every smoothing iteration)"
        )));
    }
    Ok(())
}

/// Check `max_iterations` against [`MAX_SMOOTHING_ITERATIONS`].
///
/// # Errors
/// A [`LimitError`] repeating the value.
pub fn check_iterations(n: usize) -> Result<(), LimitError> {
    if n > MAX_SMOOTHING_ITERATIONS {
        return Err(LimitError(format!(
            "max_iterations {n} is more than the limit of {MAX_SMOOTHING_ITERATIONS} \
             (each iteration re-cuts the violating cross sections)"
        )));
    }
    Ok(())
}

/// Check an image size and sample count.
///
/// # Errors
/// A [`LimitError`] naming the size and the memory it would take.
pub fn check_image(width: u32, height: u32, samples: u32) -> Result<(), LimitError> {
    if width == 0 || height == 0 || width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
        return Err(LimitError(format!(
            "image size {width}×{height} must be 1..={MAX_IMAGE_SIDE} on each side"
        )));
    }
    let pixels = u64::from(width) * u64::from(height);
    if pixels > MAX_IMAGE_PIXELS {
        return Err(LimitError(format!(
            "image size {width}×{height} is {pixels} pixels, more than the limit of \
             {MAX_IMAGE_PIXELS} (7680×4320); it would take {} of memory",
            human_bytes(u128::from(pixels) * u128::from(IMAGE_BYTES_PER_PIXEL))
        )));
    }
    if samples == 0 || samples > MAX_SAMPLES {
        return Err(LimitError(format!(
            "samples {samples} must be 1..={MAX_SAMPLES}"
        )));
    }
    Ok(())
}

/// Check a stretch factor against [`STRETCH_RANGE`].
///
/// # Errors
/// A [`LimitError`] repeating the value.
pub fn check_stretch(stretch: f64) -> Result<(), LimitError> {
    let (lo, hi) = STRETCH_RANGE;
    if stretch.is_finite() && (lo..=hi).contains(&stretch) {
        Ok(())
    } else {
        Err(LimitError(format!(
            "stretch must be a number from {lo} to {hi}, got {}",
            num(stretch)
        )))
    }
}

/// Size in bytes of the morph-target GLB of `frames` frames of `vertices`
/// vertices and `triangles` triangles (normals as well when `normals`): the
/// rest mesh, 12 bytes per vertex per frame for the position deltas (24
/// with normal deltas), the `frames²` STEP weights, and a JSON allowance.
pub fn morph_glb_bytes(vertices: u64, triangles: u64, frames: u64, normals: bool) -> u128 {
    let (v, t, f) = (
        u128::from(vertices),
        u128::from(triangles),
        u128::from(frames),
    );
    let per_frame = v * if normals { 24 } else { 12 };
    let rest = v * 24 + t * 12;
    let json = 4096 + f * 400;
    rest + f * per_frame + f * f * 4 + f * 4 + json
}

/// Refuse a morph GLB that would pass [`MAX_GLB_BYTES`].
///
/// # Errors
/// A [`LimitError`] with the size it would have.
pub fn check_morph_glb(
    vertices: usize,
    triangles: usize,
    frames: usize,
    normals: bool,
) -> Result<(), LimitError> {
    let bytes = morph_glb_bytes(vertices as u64, triangles as u64, frames as u64, normals);
    if bytes > u128::from(MAX_GLB_BYTES) {
        return Err(LimitError(format!(
            "the morph-target GLB of {frames} frames × {vertices} vertices would be {}, \
             over glTF's 4 GiB limit (and held in memory until written); turn it off with \
             outputs: (morph: false){}, or render fewer frames (the frame GLBs and the PC2 \
             have no such limit)",
            human_bytes(bytes),
            if normals {
                " or halve it with morph_normals: false"
            } else {
                ""
            }
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_well() {
        assert_eq!(human_bytes(900), "900 B");
        assert_eq!(human_bytes(1536), "1.5 KiB");
        assert_eq!(human_bytes(3 << 30), "3.0 GiB");
    }

    #[test]
    fn limits_refuse_just_past_the_maximum() {
        assert!(check_sections(MAX_SECTIONS).is_ok());
        assert!(check_sections(MAX_SECTIONS + 1).is_err());
        assert!(check_iterations(MAX_SMOOTHING_ITERATIONS).is_ok());
        assert!(check_iterations(MAX_SMOOTHING_ITERATIONS + 1).is_err());
        assert!(check_image(7680, 4320, 64).is_ok());
        let e = check_image(16384, 16384, 4).unwrap_err().to_string();
        assert!(e.contains("8.0 GiB"), "{e}");
        assert!(check_image(640, 360, 65).is_err());
        assert!(check_mesh_size("m", MAX_VERTICES as u64, 10).is_ok());
        assert!(check_mesh_size("m", MAX_VERTICES as u64 + 1, 10).is_err());
    }

    #[test]
    fn the_morph_glb_limit_is_4_gib() {
        // The demo: 20k vertices × 48 frames is small.
        assert!(check_morph_glb(20_162, 40_320, 48, true).is_ok());
        let e = check_morph_glb(20_162, 40_320, 1_000_000, true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("4 GiB") && e.contains("morph: false"), "{e}");
        // 100k vertices × 480 frames with normals (1.2 GB) is allowed.
        assert!(check_morph_glb(102_402, 204_800, 480, true).is_ok());
    }
}
