#![no_main]
//! `check`'s frame GLB reader, URIs resolved in the sandbox.
use libfuzzer_sys::fuzz_target;
use tubemorph::sandbox::Sandbox;

fuzz_target!(|data: &[u8]| {
    let f = tubemorph_fuzz::fixture();
    let sandbox = Sandbox::new();
    let r = tubemorph::output::gltf::glb_positions_from_bytes(&f.file("f.glb"), data, &sandbox);
    f.check_reads(&sandbox);
    if let Err(e) = r {
        tubemorph_fuzz::check_message(&e);
    }
});
