#![no_main]
//! Polyline / centerline files.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match tubemorph::curve::target::parse_polyline(&text, std::path::Path::new("c.txt")) {
        Ok(p) => assert!(p.len() <= tubemorph::limits::MAX_POLYLINE_POINTS),
        Err(e) => tubemorph_fuzz::check_message(&e),
    }
});
