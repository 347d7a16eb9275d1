#![no_main]
//! The gltf loader on arbitrary bytes.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    tubemorph_fuzz::fuzz_mesh("fuzz.gltf", data);
});
