//! Procedural tubes of several kinds × targets: new self-intersections and volume ratio.
//! `cargo run --release --example stress` (volume is only meaningful for capped tubes).
use nalgebra::{Point3, Vector3};
use std::path::Path;
use tubemorph::curve::Target;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::{intersect, procedural, TriMesh};
fn volume(p: &[Point3<f64>], t: &[[u32; 3]]) -> f64 {
    t.iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| p[i as usize].coords);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum::<f64>()
        .abs()
}
fn main() {
    let cases: Vec<(&str, TriMesh)> = vec![
        (
            "arc r1 R3 capped 64x300",
            procedural::arc_tube(1.0, 3.0, 2.5, 64, 300, true).mesh,
        ),
        (
            "arc r1 R1.6 open 48x300",
            procedural::arc_tube(1.0, 1.6, 3.0, 48, 300, false).mesh,
        ),
        (
            "coarse arc 8x40",
            procedural::arc_tube(1.0, 4.0, 2.0, 8, 40, true).mesh,
        ),
        (
            "helix r0.4 R2 p3 2turns",
            procedural::helix_tube(0.4, 2.0, 3.0, 2.0, 32, 600, true).mesh,
        ),
        (
            "s-bend bumpy",
            procedural::s_bend_bumpy(1.0, 4.0, 48, 400, true).mesh,
        ),
        (
            "straight bumpy open",
            procedural::straight_bumpy(1.0, 15.0, 48, 300, false).mesh,
        ),
        (
            "tapered arc",
            procedural::sweep_tube(
                &procedural::sample_curve(
                    &|a| Point3::new(8.0 * (a * 2.0).sin(), 8.0 * (1.0 - (a * 2.0).cos()), 0.0),
                    2000,
                ),
                &|s, _| 1.5 - 1.0 * s,
                48,
                300,
                true,
            )
            .mesh,
        ),
        (
            "tight arc R1.3 capped",
            procedural::arc_tube(1.0, 1.3, 2.5, 48, 300, true).mesh,
        ),
        (
            "elliptic arc",
            procedural::sweep_tube(
                &procedural::sample_curve(
                    &|a| Point3::new(6.0 * (a * 2.0).sin(), 6.0 * (1.0 - (a * 2.0).cos()), 0.0),
                    2000,
                ),
                &|_, th| 1.0 / ((th.cos() / 1.5).powi(2) + (th.sin() / 0.7).powi(2)).sqrt(),
                48,
                300,
                true,
            )
            .mesh,
        ),
        (
            "square bar straight",
            procedural::sweep_tube(
                &[Point3::origin(), Point3::new(12.0, 0.0, 0.0)],
                &|_, th| 1.0 / th.cos().abs().max(th.sin().abs()),
                4 * 12,
                200,
                true,
            )
            .mesh,
        ),
        ("jittered helix", {
            let mut m = procedural::helix_tube(0.5, 2.5, 3.0, 1.5, 40, 500, true).mesh;
            let mut st = 12345u64;
            for p in m.positions_mut() {
                for c in 0..3 {
                    st = st
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    p[c] += ((st >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.02;
                }
            }
            m
        }),
        ("mm far away arc", {
            let mut m = procedural::arc_tube(12.0, 60.0, 2.0, 48, 300, true).mesh;
            for p in m.positions_mut() {
                *p += Vector3::new(-250.0, 180.0, 1200.0);
            }
            m
        }),
    ];
    for (name, mesh) in cases {
        let t0 = std::time::Instant::now();
        let rig = match Rig::build(&mesh, &RigSettings::default()) {
            Ok(r) => r,
            Err(e) => {
                println!("{name}: RIG ERROR {e}");
                continue;
            }
        };
        let r = rig.skeleton.stats.typical_radius;
        let v0 = volume(mesh.positions(), mesh.triangles());
        let mut row = format!(
            "{name}: rig {:.0} ms, N {}, viol {}→{}, interp {}, fixed {}/{} |",
            t0.elapsed().as_secs_f64() * 1e3,
            rig.skeleton.sections.len(),
            rig.skeleton.stats.violating_sections_before,
            rig.skeleton.stats.violating_sections_after,
            rig.skeleton.stats.interpolated_sections,
            rig.stats.fixed_vertices,
            mesh.positions().len()
        );
        for text in [
            "Line()".to_string(),
            format!("Helix(radius: {}, pitch: {})", 3.0 * r, 5.0 * r),
            format!("Sine(amplitude: {}, wavelength: {})", 2.0 * r, 12.0 * r),
            "Source".to_string(),
        ] {
            let tgt = Target::parse(&text)
                .unwrap()
                .load_files(Path::new("."))
                .unwrap();
            let out = rig
                .deform(&tgt, &|a| if text == "Source" { a * 3.0 } else { 0.0 }, 1.0)
                .unwrap();
            let si = intersect::new_self_intersecting_faces(
                mesh.positions(),
                &out.positions,
                mesh.triangles(),
            );
            let vr = volume(&out.positions, mesh.triangles()) / v0;
            row += &format!(
                " {}: si {si} vol {:.4}{} |",
                text.split('(').next().unwrap(),
                vr,
                if out.safety.refused() { " REFUSED" } else { "" }
            );
        }
        println!("{row}");
    }
}
