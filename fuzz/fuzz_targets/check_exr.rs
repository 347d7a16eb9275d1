#![no_main]
//! `check`'s EXR reader (header checked before pixels are decoded).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match tubemorph::output::image::decode_rgba8(std::path::Path::new("f.exr"), data, true) {
        Ok((w, h, px)) => assert_eq!(px.len(), w as usize * h as usize * 4),
        Err(e) => tubemorph_fuzz::check_message(&e),
    }
});
