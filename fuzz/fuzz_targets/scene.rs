#![no_main]
//! The scene parser: RON text → validated scene, files it names resolved
//! through the sandbox, then a few frames evaluated.
use libfuzzer_sys::fuzz_target;
use tubemorph::sandbox::Sandbox;
use tubemorph::scene::Scene;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let f = tubemorph_fuzz::fixture();
    let sandbox = Sandbox::new();
    let result = Scene::parse_in(text, &f.file("fuzz.ron"), &sandbox);
    f.check_reads(&sandbox);
    match result {
        Ok(scene) => {
            for k in [1, 2, scene.frames / 2, scene.frames] {
                if (1..=scene.frames).contains(&k) {
                    let p = scene.frame(k);
                    let _ = p.target_json();
                    let _ = scene.render_settings_at(k, None);
                }
            }
        }
        Err(e) => tubemorph_fuzz::check_message(&e.to_string()),
    }
});
