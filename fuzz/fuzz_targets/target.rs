#![no_main]
//! `--target` RON values, with `Polyline(file: …)` resolved in the sandbox.
use libfuzzer_sys::fuzz_target;
use tubemorph::curve::Target;
use tubemorph::sandbox::Sandbox;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let f = tubemorph_fuzz::fixture();
    match Target::parse(text) {
        Ok(t) => {
            let sandbox = Sandbox::new();
            if let Err(e) = t.load_files_in(tubemorph_fuzz::inside(), &sandbox) {
                tubemorph_fuzz::check_message(&e);
            }
            f.check_reads(&sandbox);
        }
        Err(e) => tubemorph_fuzz::check_message(&e.to_string()),
    }
});
