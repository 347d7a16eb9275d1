#![no_main]
//! The rig cache's payload decoder and checks: arbitrary payloads behind a
//! header with the right key and checksum (what a crafted file can reach),
//! and arbitrary whole files. Never a panic; a loaded rig deforms.
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;
use tubemorph::deform::{cache, RigSettings};
use tubemorph::mesh::{procedural, TriMesh};

fn mesh() -> &'static (TriMesh, [u8; 32]) {
    static M: OnceLock<(TriMesh, [u8; 32])> = OnceLock::new();
    M.get_or_init(|| {
        let m = procedural::arc_tube(0.5, 4.0, 1.5, 12, 40, false).mesh;
        let key = cache::rig_key(&m, &RigSettings::default());
        (m, key)
    })
}

fuzz_target!(|data: &[u8]| {
    let (m, key) = mesh();
    let settings = RigSettings::default();
    // A whole cache file (a seed from `tubemorph rig`) also gives its
    // payload, put behind this mesh's key: the decoder and checks then see
    // a real rig of another mesh, and the fuzzer's mutations of it.
    let payload = match data.strip_prefix(&cache::MAGIC[..]) {
        Some(rest) if rest.len() >= 6 => {
            let vlen = u16::from_le_bytes([rest[4], rest[5]]) as usize;
            rest.get(6 + vlen + 32 + 8 + 32..).unwrap_or(data)
        }
        _ => data,
    };
    for bytes in [cache::encode(payload, key), data.to_vec()] {
        if let Ok(rig) = cache::load_bytes(&bytes, m, &settings) {
            let line = tubemorph::curve::target::ResolvedTarget::Line;
            let _ = rig.deform(&line, &|_| 0.0, 1.0);
        }
    }
});
