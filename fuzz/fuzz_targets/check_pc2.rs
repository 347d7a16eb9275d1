#![no_main]
//! `check`'s PC2 reader.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match tubemorph::output::pc2::parse_pc2(data) {
        Ok(p) => assert!(p.frames.iter().all(|f| f.len() == p.vertex_count)),
        Err(e) => tubemorph_fuzz::check_message(&e.to_string()),
    }
});
