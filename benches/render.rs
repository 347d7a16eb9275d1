//! Render benchmark: a bent 100k-triangle open tube at 1280×720, 4 samples.
//!
//! A plain timing loop (no criterion): `cargo bench --bench render`.
//! Prints milliseconds per frame (median and best of the timed frames).

use nalgebra::{Point3, Vector3};
use std::f64::consts::PI;
use std::time::Instant;
use tubemorph::render::{render, Camera, ColorMode, Filter, Polyline, RenderSettings};

/// An open tube of radius `r` around a quarter circle of radius 6,
/// `segs` around × `rings` along: 2 · segs · rings triangles.
fn bent_tube(r: f64, segs: usize, rings: usize) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let mut p = Vec::with_capacity(segs * (rings + 1));
    for i in 0..=rings {
        let s = 0.5 * PI * i as f64 / rings as f64;
        let c = Point3::new(6.0 * s.cos(), 6.0 * s.sin(), 0.0);
        let radial = Vector3::new(s.cos(), s.sin(), 0.0);
        let rr = r * (1.0 + 0.15 * (6.0 * s).sin());
        for j in 0..segs {
            let a = 2.0 * PI * j as f64 / segs as f64;
            p.push(c + (radial * a.cos() + Vector3::z() * a.sin()) * rr);
        }
    }
    let mut t = Vec::with_capacity(2 * segs * rings);
    for i in 0..rings {
        for j in 0..segs {
            let a = (i * segs + j) as u32;
            let b = (i * segs + (j + 1) % segs) as u32;
            let (c, d) = (a + segs as u32, b + segs as u32);
            // (radial, z) turns against the arc's tangent: this winding faces outward.
            t.push([a, d, b]);
            t.push([a, c, d]);
        }
    }
    (p, t)
}

fn time(label: &str, frames: usize, mut f: impl FnMut()) {
    f(); // warm up
    let mut ms: Vec<f64> = (0..frames)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    println!(
        "{label:<44} median {:7.1} ms/frame   best {:7.1} ms   ({} frames)",
        ms[ms.len() / 2],
        ms[0],
        frames
    );
}

fn main() {
    // As `tubemorph render` does when it writes images (see `tubemorph::util::memory`).
    tubemorph::util::memory::keep_freed_memory();
    let (positions, triangles) = bent_tube(1.0, 250, 200);
    let (lo, hi) = tubemorph::render::bounds(&positions).unwrap();
    let camera = Camera::auto(
        lo,
        hi,
        Vector3::new(-0.3, -0.4, -1.0),
        Vector3::y(),
        35.0,
        1280.0 / 720.0,
        0.08,
    );
    println!(
        "render: {} triangles, {} vertices, 1280×720, {} rayon threads",
        triangles.len(),
        positions.len(),
        rayon::current_num_threads()
    );
    let base = RenderSettings {
        width: 1280,
        height: 720,
        samples: 4,
        ..RenderSettings::default()
    };
    let frames = 15;
    let run = |s: &RenderSettings, overlay: &[Polyline]| {
        let img = render(&positions, &triangles, None, overlay, &camera, s).unwrap();
        std::hint::black_box(img);
    };
    time("base colour, 4 spp, box", frames, || run(&base, &[]));
    let s = RenderSettings {
        samples: 1,
        ..base.clone()
    };
    time("base colour, 1 spp, box", frames, || run(&s, &[]));
    let s = RenderSettings {
        samples: 16,
        ..base.clone()
    };
    time("base colour, 16 spp, box", frames, || run(&s, &[]));
    let s = RenderSettings {
        filter: Filter::Tent,
        ..base.clone()
    };
    time("base colour, 4 spp, tent", frames, || run(&s, &[]));
    let s = RenderSettings {
        color_mode: ColorMode::MeanCurvature { range: None },
        ..base.clone()
    };
    time("mean curvature, 4 spp, box", frames, || run(&s, &[]));
    let centre: Vec<Point3<f64>> = (0..=300)
        .map(|i| {
            let s = 0.5 * PI * i as f64 / 300.0;
            Point3::new(6.0 * s.cos(), 6.0 * s.sin(), 0.0)
        })
        .collect();
    let mut overlay = vec![Polyline::new(centre, [1.0, 0.8, 0.1], false)];
    for k in 0..=40 {
        let i = k * 5;
        let ring: Vec<Point3<f64>> = (0..250).map(|j| positions[i * 250 + j]).collect();
        overlay.push(Polyline::new(ring, [0.1, 0.6, 1.0], true));
    }
    time("base colour + overlay (41 loops), 4 spp", frames, || {
        run(&base, &overlay)
    });
    // Close-up: the tube fills most of the frame (more pixels to shade).
    let close = Camera {
        eye: camera.target + (camera.eye - camera.target) * 0.4,
        ..camera
    };
    let img = render(&positions, &triangles, None, &[], &close, &base).unwrap();
    let label = format!(
        "close-up ({:.0} % covered), 4 spp, box",
        100.0 * img.covered_pixels() as f64 / (1280.0 * 720.0)
    );
    time(&label, frames, || {
        std::hint::black_box(render(&positions, &triangles, None, &[], &close, &base).unwrap());
    });
    // Writers (in memory, no disk): EXR encoding and the PNG preview.
    let img = render(&positions, &triangles, None, &[], &camera, &base).unwrap();
    println!(
        "(the tube covers {:.0} % of the frame)",
        100.0 * img.covered_pixels() as f64 / (1280.0 * 720.0)
    );
    if let Some(p) = std::env::var_os("RENDER_BENCH_PNG") {
        tubemorph::output::image::write_png(std::path::Path::new(&p), &img).unwrap();
    }
    // Each EXR compression, on this thread (as a sequence's frames are
    // written) and on the exr crate's own threads; then the PNG levels.
    use tubemorph::output::image::{
        encode_exr_with, to_rgba8, write_rgba8_png_with, ExrCompression, ImageEncoding,
        PngCompression,
    };
    let path = std::path::Path::new("bench.exr");
    for exr in [
        ExrCompression::None,
        ExrCompression::Rle,
        ExrCompression::Zips,
        ExrCompression::Zip,
        ExrCompression::Piz,
    ] {
        for exr_threads in [false, true] {
            let encoding = ImageEncoding {
                exr,
                exr_threads,
                ..ImageEncoding::default()
            };
            let size = encode_exr_with(&img, path, &encoding).unwrap().len();
            let label = format!(
                "EXR {exr:?}{}: {:.2} MB",
                if exr_threads { ", own threads" } else { "" },
                size as f64 / 1e6
            );
            time(&label, 5, || {
                std::hint::black_box(encode_exr_with(&img, path, &encoding).unwrap());
            });
        }
    }
    time("preview (tone map + sRGB, 8 bits)", 5, || {
        std::hint::black_box(to_rgba8(&img));
    });
    let rgba = to_rgba8(&img);
    let dir = std::env::temp_dir();
    for png in [
        PngCompression::Fast,
        PngCompression::Balanced,
        PngCompression::Best,
    ] {
        let file = dir.join(format!("tubemorph-bench-{}.png", std::process::id()));
        write_rgba8_png_with(&file, &rgba, png).unwrap();
        let size = std::fs::metadata(&file).map_or(0, |m| m.len());
        time(
            &format!("PNG {png:?} (file): {:.2} MB", size as f64 / 1e6),
            5,
            || {
                write_rgba8_png_with(&file, &rgba, png).unwrap();
            },
        );
        let _ = std::fs::remove_file(&file);
    }
}
