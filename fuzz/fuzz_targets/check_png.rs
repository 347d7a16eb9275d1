#![no_main]
//! `check`'s PNG reader (image crate, with limits).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match tubemorph::output::image::decode_rgba8(std::path::Path::new("f.png"), data, false) {
        Ok((w, h, px)) => assert_eq!(px.len(), w as usize * h as usize * 4),
        Err(e) => tubemorph_fuzz::check_message(&e),
    }
});
