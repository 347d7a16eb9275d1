//! Renderer tests (issue 5): analytic answers in the style of pbrt's
//! `integrators_test.cpp`, golden images with a per-channel tolerance, EXR
//! channels read back with the exr crate, determinism across thread counts,
//! and bad input as errors.
//!
//! Golden images live in `tests/data/golden/`; on a mismatch the actual and
//! diff images are written under `target/render_golden/`. Regenerate with
//! `UPDATE_GOLDEN=1 cargo test --release --test render` and review the diff.
//!
//! `cargo test --release --test render -- --ignored gallery` writes preview
//! PNGs of every kind of output to `out/render_check/` for a person to look at.

use nalgebra::{Point3, Vector3};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use tubemorph::output::image as out;
use tubemorph::render::{
    self, render, Camera, ColorMode, Filter, Image, LightRig, Material, Polyline, RenderError,
    RenderSettings,
};

// ---------------------------------------------------------------- meshes

struct Mesh {
    positions: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
}

/// UV sphere around `c`, poles on the z axis, outward counter-clockwise triangles.
fn uv_sphere(c: Point3<f64>, r: f64, rings: usize, segs: usize) -> Mesh {
    let mut p = vec![c + Vector3::new(0.0, 0.0, r)];
    for i in 1..rings {
        let th = PI * i as f64 / rings as f64;
        for j in 0..segs {
            let ph = 2.0 * PI * j as f64 / segs as f64;
            p.push(c + Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * r);
        }
    }
    p.push(c - Vector3::new(0.0, 0.0, r));
    let south = (p.len() - 1) as u32;
    let idx = |i: usize, j: usize| (1 + (i - 1) * segs + j % segs) as u32;
    let mut t = Vec::new();
    for j in 0..segs {
        t.push([0, idx(1, j), idx(1, j + 1)]);
        t.push([south, idx(rings - 1, j + 1), idx(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segs {
            t.push([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)]);
            t.push([idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    Mesh {
        positions: p,
        triangles: t,
    }
}

/// A deterministic hash in [-0.5, 0.5).
fn jitter(i: usize, salt: u64) -> f64 {
    let mut x = (i as u64) ^ salt.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^= x >> 31;
    (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

/// An `n × n` grid on z = 0 spanning [−s, s]², facing +z; inner vertices
/// moved by up to `jitter_frac` of a cell in x and y.
fn plane(n: usize, s: f64, jitter_frac: f64) -> Mesh {
    let mut p = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let mut x = -s + 2.0 * s * j as f64 / n as f64;
            let mut y = -s + 2.0 * s * i as f64 / n as f64;
            if i > 0 && i < n && j > 0 && j < n {
                let cell = 2.0 * s / n as f64;
                let k = i * (n + 1) + j;
                x += jitter(k, 1) * jitter_frac * cell;
                y += jitter(k, 2) * jitter_frac * cell;
            }
            p.push(Point3::new(x, y, 0.0));
        }
    }
    let mut t = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let a = (i * (n + 1) + j) as u32;
            let b = a + 1;
            let c = a + (n + 1) as u32;
            let d = c + 1;
            t.push([a, b, d]);
            t.push([a, d, c]);
        }
    }
    Mesh {
        positions: p,
        triangles: t,
    }
}

/// An open tube of radius `r` along `center(s)`, s ∈ [0, 1], outward normals.
fn tube(
    center: impl Fn(f64) -> Point3<f64>,
    r: impl Fn(f64) -> f64,
    segs: usize,
    rings: usize,
) -> Mesh {
    let mut p = Vec::new();
    for i in 0..=rings {
        let s = i as f64 / rings as f64;
        let c = center(s);
        let h = 1e-4;
        let tangent = (center((s + h).min(1.0)) - center((s - h).max(0.0))).normalize();
        let helper = if tangent.z.abs() < 0.9 {
            Vector3::z()
        } else {
            Vector3::x()
        };
        let u = tangent.cross(&helper).normalize();
        let v = tangent.cross(&u);
        for j in 0..segs {
            let a = 2.0 * PI * j as f64 / segs as f64;
            p.push(c + (u * a.cos() + v * a.sin()) * r(s));
        }
    }
    let mut t = Vec::new();
    for i in 0..rings {
        for j in 0..segs {
            let a = (i * segs + j) as u32;
            let b = (i * segs + (j + 1) % segs) as u32;
            let (c, d) = (a + segs as u32, b + segs as u32);
            t.push([a, b, d]);
            t.push([a, d, c]);
        }
    }
    Mesh {
        positions: p,
        triangles: t,
    }
}

/// A straight open tube along +z from 0 to `len`.
fn straight_tube(r: f64, len: f64, segs: usize, rings: usize) -> Mesh {
    tube(|s| Point3::new(0.0, 0.0, len * s), |_| r, segs, rings)
}

/// A bent, slightly bulging open tube: half a circle of radius 3 in the xy plane.
fn bent_tube(segs: usize, rings: usize) -> Mesh {
    tube(
        |s| {
            let a = PI * s;
            Point3::new(3.0 * a.cos(), 3.0 * a.sin(), 0.0)
        },
        |s| 0.8 * (1.0 + 0.2 * (4.0 * PI * s).sin()),
        segs,
        rings,
    )
}

fn render_mesh(m: &Mesh, cam: &Camera, s: &RenderSettings) -> Image {
    render(&m.positions, &m.triangles, None, &[], cam, s).expect("render")
}

fn settings(w: u32, h: u32, samples: u32) -> RenderSettings {
    RenderSettings {
        width: w,
        height: h,
        samples,
        background: [0.0; 4],
        ..RenderSettings::default()
    }
}

fn alpha_sum(img: &Image) -> f64 {
    img.rgba.iter().map(|p| f64::from(p[3])).sum()
}

/// The world-space ray through raster point (x, y) of a perspective camera.
fn ray(cam: &Camera, w: u32, h: u32, x: f64, y: f64) -> (Point3<f64>, Vector3<f64>) {
    let r = cam.camera_from_world().unwrap();
    let f = 0.5 * f64::from(h) / (0.5 * cam.fov_deg().unwrap().to_radians()).tan();
    let d_cam = Vector3::new(
        (x - 0.5 * f64::from(w)) / f,
        -(y - 0.5 * f64::from(h)) / f,
        -1.0,
    );
    (cam.eye, (r.transpose() * d_cam).normalize())
}

// ---------------------------------------------------------------- analytic

#[test]
fn sphere_covers_the_expected_pixel_count_under_perspective() {
    let (r, dist, fov) = (1.0, 6.0, 30.0);
    let sphere = uv_sphere(Point3::origin(), r, 128, 256);
    let cam = Camera::perspective(
        Point3::new(0.0, 0.0, dist),
        Point3::origin(),
        Vector3::y(),
        fov,
    );
    let (w, h) = (640, 480);
    let f = 0.5 * f64::from(h) / (0.5 * fov.to_radians()).tan();
    // The silhouette cone has half-angle asin(r/d); on the image plane a circle of radius f·tan.
    let radius_px = f * r / (dist * dist - r * r).sqrt();
    let expected = PI * radius_px * radius_px;
    // One sample per pixel: a pixel counts when its centre is covered.
    let img = render_mesh(&sphere, &cam, &settings(w, h, 1));
    let count = img.covered_pixels() as f64;
    assert!(
        (count / expected - 1.0).abs() < 0.01,
        "covered {count}, expected {expected:.0}"
    );
    // With 16 samples the coverage (alpha) integrates the disc area.
    let img = render_mesh(&sphere, &cam, &settings(w, h, 16));
    let area = alpha_sum(&img);
    assert!(
        (area / expected - 1.0).abs() < 0.005,
        "alpha sum {area}, expected {expected:.0}"
    );
}

#[test]
fn sphere_covers_pi_r_squared_under_orthographic() {
    let sphere = uv_sphere(Point3::new(0.3, -0.2, 0.0), 1.0, 96, 192);
    let cam = Camera::orthographic(
        Point3::new(0.3, -0.2, 10.0),
        Point3::new(0.3, -0.2, 0.0),
        Vector3::y(),
        3.0,
    );
    let img = render_mesh(&sphere, &cam, &settings(300, 300, 4));
    let radius_px = 100.0;
    let expected = PI * radius_px * radius_px;
    let area = alpha_sum(&img);
    assert!((area / expected - 1.0).abs() < 0.01, "{area} vs {expected}");
}

#[test]
fn depth_of_a_tilted_plane_is_exact() {
    let p = plane(8, 50.0, 0.3);
    let cam = Camera::perspective(
        Point3::new(1.0, -4.0, 5.0),
        Point3::new(0.0, 0.5, 0.0),
        Vector3::z(),
        50.0,
    );
    let (w, h) = (160, 120);
    for samples in [1, 4, 16] {
        let img = render_mesh(&p, &cam, &settings(w, h, samples));
        let mut worst: f64 = 0.0;
        for y in 0..h {
            for x in 0..w {
                let (o, d) = ray(&cam, w, h, f64::from(x) + 0.5, f64::from(y) + 0.5);
                let t = -o.z / d.z; // the plane z = 0
                let z = f64::from(img.depth[img.index(x, y)]);
                assert!(z.is_finite(), "pixel ({x}, {y}) not covered");
                worst = worst.max((z - t).abs() / t);
            }
        }
        assert!(
            worst < 2e-6,
            "{samples} spp: relative depth error {worst:e}"
        );
    }
}

#[test]
fn depth_of_a_plane_under_orthographic_is_the_eye_plane_distance() {
    let p = plane(4, 10.0, 0.0);
    let cam = Camera::orthographic(
        Point3::new(0.0, 0.0, 7.25),
        Point3::origin(),
        Vector3::y(),
        4.0,
    );
    let img = render_mesh(&p, &cam, &settings(64, 64, 4));
    assert!(
        img.depth.iter().all(|&z| z == 7.25),
        "{:?}",
        &img.depth[..4]
    );
    // Background depth is +inf.
    let empty = render(&[], &[], None, &[], &cam, &settings(8, 8, 4)).unwrap();
    assert!(empty.depth.iter().all(|&z| z == f32::INFINITY));
    assert!(empty.rgba.iter().all(|p| *p == [0.0; 4]));
}

#[test]
fn normals_of_a_sphere_point_outward() {
    let c = Point3::new(0.5, 0.0, -1.0);
    let sphere = uv_sphere(c, 1.5, 48, 96);
    let cam = Camera::perspective(Point3::new(2.0, 3.0, 6.0), c, Vector3::y(), 35.0);
    let (w, h) = (200, 150);
    let img = render_mesh(&sphere, &cam, &settings(w, h, 4));
    let mut n_checked = 0;
    for y in 0..h {
        for x in 0..w {
            let i = img.index(x, y);
            if !img.depth[i].is_finite() || img.rgba[i][3] < 1.0 {
                continue;
            }
            let (o, d) = ray(&cam, w, h, f64::from(x) + 0.5, f64::from(y) + 0.5);
            let hit = o + d * f64::from(img.depth[i]);
            let radial = (hit - c).normalize();
            let n = Vector3::new(
                f64::from(img.normal[i][0]),
                f64::from(img.normal[i][1]),
                f64::from(img.normal[i][2]),
            );
            assert!((n.norm() - 1.0).abs() < 1e-4);
            assert!(
                n.dot(&radial) > 0.995,
                "pixel ({x}, {y}): n·radial = {}",
                n.dot(&radial)
            );
            let rr = (hit - c).norm();
            // Facets lie inside the sphere by up to the sagitta (≈ 1.1e-3 r
            // here). At the silhouette, depth is not well defined: skip it.
            let interior = (x.max(1) - 1..=(x + 1).min(w - 1)).all(|xx| {
                (y.max(1) - 1..=(y + 1).min(h - 1)).all(|yy| img.rgba[img.index(xx, yy)][3] == 1.0)
            });
            assert!(
                !interior || rr < 1.5 * 1.001 && rr > 1.5 * 0.998,
                "pixel ({x}, {y}): radius {rr}"
            );
            n_checked += 1;
        }
    }
    assert!(n_checked > 5000, "{n_checked}");
}

#[test]
fn uniformly_lit_plane_is_flat_in_colour() {
    let p = plane(12, 20.0, 0.4);
    // Orthographic: the view vector is the same everywhere, so even the
    // specular term of the default rig is constant.
    let cam = Camera::orthographic(
        Point3::new(0.0, 0.0, 5.0),
        Point3::origin(),
        Vector3::new(0.3, 1.0, 0.0),
        6.0,
    );
    let s = settings(96, 64, 4);
    let img = render_mesh(&p, &cam, &s);
    assert_flat(&img);
    // Perspective without specular: Lambert + ambient is constant on a plane.
    let cam = Camera::perspective(
        Point3::new(0.5, -1.0, 4.0),
        Point3::origin(),
        Vector3::y(),
        60.0,
    );
    let s = RenderSettings {
        material: Material {
            specular: 0.0,
            ..Material::default()
        },
        filter: Filter::Tent,
        ..s
    };
    let img = render_mesh(&p, &cam, &s);
    assert_flat(&img);
    // Ambient only: exactly albedo × level.
    let s = RenderSettings {
        lights: LightRig::ambient_only(0.5),
        color_mode: ColorMode::Base([0.8, 0.4, 0.2]),
        ..s
    };
    let img = render_mesh(&p, &cam, &s);
    for px in &img.rgba {
        for (k, want) in [0.4f32, 0.2, 0.1, 1.0].into_iter().enumerate() {
            assert!((px[k] - want).abs() < 1e-6, "{px:?}");
        }
    }
}

fn assert_flat(img: &Image) {
    let first = img.rgba[0];
    assert!(first[3] == 1.0 && first[0] > 0.05, "{first:?}");
    for px in &img.rgba {
        for k in 0..4 {
            assert!(
                (px[k] - first[k]).abs() <= 1e-5 * first[k].max(1.0),
                "{px:?} vs {first:?}"
            );
        }
    }
}

#[test]
fn jittered_plane_is_watertight() {
    // Many small, irregular triangles: not one sample may see the background.
    // Jitter below ⅓ of a cell keeps every triangle the right way round.
    let p = plane(60, 1.0, 0.32);
    let cam = Camera::orthographic(
        Point3::new(0.0, 0.0, 3.0),
        Point3::origin(),
        Vector3::y(),
        1.45,
    );
    for (samples, filter) in [
        (1, Filter::Box),
        (4, Filter::Box),
        (16, Filter::Tent),
        (5, Filter::Box),
    ] {
        let s = RenderSettings {
            filter,
            ..settings(257, 193, samples)
        };
        let img = render_mesh(&p, &cam, &s);
        let holes = img.rgba.iter().filter(|px| px[3] != 1.0).count();
        assert_eq!(holes, 0, "{samples} spp {filter:?}");
    }
}

#[test]
fn inside_of_an_open_tube_is_shown_two_sided_and_culled_one_sided() {
    let t = straight_tube(1.0, 6.0, 64, 24);
    // On the axis, looking into the open end.
    let cam = Camera::perspective(
        Point3::new(0.0, 0.0, 9.0),
        Point3::new(0.0, 0.0, 3.0),
        Vector3::y(),
        40.0,
    );
    let (w, h) = (200, 200);
    let two = render_mesh(&t, &cam, &settings(w, h, 4));
    let one = render_mesh(
        &t,
        &cam,
        &RenderSettings {
            two_sided: false,
            ..settings(w, h, 4)
        },
    );
    // Radius of the near opening (z = 6, distance 3) and the far one (z = 0, distance 9).
    let f = 0.5 * f64::from(h) / (20f64.to_radians()).tan();
    let (near_px, far_px) = (f / 3.0, f / 9.0);
    let mut inside = 0;
    for y in 0..h {
        for x in 0..w {
            let (dx, dy) = (f64::from(x) + 0.5 - 100.0, f64::from(y) + 0.5 - 100.0);
            let rr = (dx * dx + dy * dy).sqrt();
            let i = two.index(x, y);
            if rr < far_px - 2.0 {
                // Through both openings: background in both.
                assert!(two.depth[i].is_infinite() && one.depth[i].is_infinite());
            } else if rr > far_px + 2.0 && rr < near_px - 2.0 {
                inside += 1;
                // The inner wall: seen two-sided, with normals towards the viewer.
                assert!(two.depth[i].is_finite(), "({x}, {y})");
                let (o, d) = ray(&cam, w, h, f64::from(x) + 0.5, f64::from(y) + 0.5);
                let n = Vector3::new(
                    f64::from(two.normal[i][0]),
                    f64::from(two.normal[i][1]),
                    f64::from(two.normal[i][2]),
                );
                assert!(n.dot(&d) < 0.0, "normal faces away at ({x}, {y})");
                let hit = o + d * f64::from(two.depth[i]);
                assert!(((hit.x * hit.x + hit.y * hit.y).sqrt() - 1.0).abs() < 0.01);
                assert!(two.rgba[i][0] > 0.01, "inside is black at ({x}, {y})");
                // Culled one-sided: nothing there.
                assert!(one.depth[i].is_infinite(), "({x}, {y})");
            }
        }
    }
    assert!(inside > 10000, "{inside}");
}

#[test]
fn overlay_lines_are_drawn_and_dimmed_behind_the_surface() {
    let p = plane(2, 1.0, 0.0);
    let cam = Camera::orthographic(
        Point3::new(0.0, 0.0, 5.0),
        Point3::origin(),
        Vector3::y(),
        4.0,
    );
    let s = RenderSettings {
        lights: LightRig::ambient_only(0.0),
        ..settings(100, 100, 4)
    };
    // A horizontal line at y = 0.5 world (pixel row 37.5), from x = -1.8 to 1.8,
    // in front of the plane for x < 0 and behind it for x > 0.
    let line = Polyline::new(
        vec![Point3::new(-1.8, 0.5, 1.0), Point3::new(1.8, 0.5, -1.0)],
        [1.0, 0.0, 0.0],
        false,
    );
    let img = render(&p.positions, &p.triangles, None, &[line], &cam, &s).unwrap();
    let at = |x: u32, y: u32| img.rgba[img.index(x, y)];
    // Visible part over the plane: full red. Row 37 is centred on the line.
    assert!((at(40, 37)[0] - 1.0).abs() < 1e-5, "{:?}", at(40, 37));
    // Hidden part behind the plane: hidden_opacity of red over black.
    let hidden = s.overlay.hidden_opacity;
    assert!((at(60, 37)[0] - hidden).abs() < 1e-5, "{:?}", at(60, 37));
    // Off the plane, nothing occludes the line.
    assert!((at(90, 37)[0] - 1.0).abs() < 1e-5, "{:?}", at(90, 37));
    // Two pixels away from the line: untouched.
    assert_eq!(at(40, 40)[0], 0.0);
    // The overlay does not change depth.
    assert_eq!(img.depth[img.index(90, 37)], f32::INFINITY);
}

#[test]
fn mean_curvature_mode_colours_a_torus_by_convexity() {
    // Torus: outer equator H > 0, inner equator H < 0.
    let (big, small) = (2.0, 0.6);
    let t = tube(
        |s| Point3::new(big * (2.0 * PI * s).cos(), big * (2.0 * PI * s).sin(), 0.0),
        |_| small,
        48,
        160,
    );
    let h = render::mean_curvature(&t.positions, &t.triangles);
    let (lo, hi) = render::curvature_range(&h);
    let expect_outer = (1.0 / small + 1.0 / (big + small)) / 2.0;
    let expect_inner = (1.0 / small - 1.0 / (big - small)) / 2.0;
    assert!(
        (f64::from(hi) - expect_outer).abs() < 0.05,
        "{hi} vs {expect_outer}"
    );
    assert!(
        (f64::from(lo) - expect_inner).abs() < 0.05,
        "{lo} vs {expect_inner}"
    );
    let cam = Camera::orthographic(
        Point3::new(0.0, 0.0, 10.0),
        Point3::origin(),
        Vector3::y(),
        6.0,
    );
    let s = RenderSettings {
        color_mode: ColorMode::MeanCurvature { range: None },
        lights: LightRig::ambient_only(1.0),
        ..settings(120, 120, 4)
    };
    let img = render_mesh(&t, &cam, &s);
    // Outer equator (x = 2.55 → pixel 111) is yellow-ish, inner (x = 1.45 → 89) purple-ish.
    let outer = img.rgba[img.index(110, 60)];
    let inner = img.rgba[img.index(89, 60)];
    assert!(outer[1] > 0.5 && outer[2] < 0.1, "{outer:?}");
    assert!(inner[2] > inner[1] && inner[1] < 0.1, "{inner:?}");
}

// ---------------------------------------------------------------- errors

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let m = plane(2, 1.0, 0.0);
    let cam = Camera::perspective(
        Point3::new(0.0, 0.0, 4.0),
        Point3::origin(),
        Vector3::y(),
        40.0,
    );
    let s = settings(16, 16, 4);
    let e = render(&m.positions, &[[0, 1, 99]], None, &[], &cam, &s).unwrap_err();
    assert!(
        matches!(
            e,
            RenderError::BadTriangle {
                triangle: 0,
                index: 99,
                ..
            }
        ),
        "{e}"
    );
    let mut nan = m.positions.clone();
    nan[3].y = f64::NAN;
    let e = render(&nan, &m.triangles, None, &[], &cam, &s).unwrap_err();
    assert!(
        matches!(e, RenderError::NonFiniteVertex { vertex: 3 }),
        "{e}"
    );
    let vc = RenderSettings {
        color_mode: ColorMode::VertexColors,
        ..s.clone()
    };
    let e = render(&m.positions, &m.triangles, None, &[], &cam, &vc).unwrap_err();
    assert!(matches!(e, RenderError::VertexColors { got: 0, .. }), "{e}");
    for bad in [
        RenderSettings {
            samples: 0,
            ..s.clone()
        },
        RenderSettings {
            samples: 65,
            ..s.clone()
        },
        RenderSettings {
            width: 0,
            ..s.clone()
        },
        RenderSettings {
            color_mode: ColorMode::MeanCurvature {
                range: Some((1.0, 1.0)),
            },
            ..s.clone()
        },
    ] {
        let e = render(&m.positions, &m.triangles, None, &[], &cam, &bad).unwrap_err();
        assert!(matches!(e, RenderError::Settings(_)), "{e}");
    }
    let same = Camera::perspective(Point3::origin(), Point3::origin(), Vector3::y(), 40.0);
    let e = render(&m.positions, &m.triangles, None, &[], &same, &s).unwrap_err();
    assert!(matches!(e, RenderError::Camera(_)), "{e}");
    let line = Polyline::new(
        vec![Point3::origin(), Point3::new(f64::INFINITY, 0.0, 0.0)],
        [1.0; 3],
        false,
    );
    let e = render(&m.positions, &m.triangles, None, &[line], &cam, &s).unwrap_err();
    assert!(
        matches!(
            e,
            RenderError::NonFiniteOverlay {
                polyline: 0,
                point: 1
            }
        ),
        "{e}"
    );
    // Vertex colours, right count: fine.
    let cols = vec![[0.2f32, 0.5, 0.9]; m.positions.len()];
    render(&m.positions, &m.triangles, Some(&cols), &[], &cam, &vc).unwrap();
}

#[test]
fn geometry_behind_and_around_the_camera_is_clipped() {
    // The eye inside a long tube, looking along it: triangles cross the near
    // plane and reach far outside the guard band.
    let t = straight_tube(1.0, 40.0, 32, 80);
    let cam = Camera::perspective(
        Point3::new(0.0, 0.2, 20.0),
        Point3::new(0.0, 0.0, 0.0),
        Vector3::y(),
        90.0,
    );
    let img = render_mesh(&t, &cam, &settings(120, 80, 4));
    // Every pixel but the far opening sees the wall.
    let covered = img.covered_pixels();
    assert!(covered > 120 * 80 * 9 / 10, "{covered}");
    assert!(img.rgba.iter().all(|p| p.iter().all(|x| x.is_finite())));
    // Looking away from everything: empty.
    let away = Camera::perspective(
        Point3::new(0.0, 0.0, 50.0),
        Point3::new(0.0, 0.0, 60.0),
        Vector3::y(),
        40.0,
    );
    assert_eq!(
        render_mesh(&t, &away, &settings(32, 32, 4)).covered_pixels(),
        0
    );
}

// ---------------------------------------------------------------- files

fn tmp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("render")
        .join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tube_scene(w: u32, h: u32) -> (Mesh, Camera, RenderSettings) {
    let t = bent_tube(48, 96);
    let (lo, hi) = render::bounds(&t.positions).unwrap();
    let cam = Camera::auto(
        lo,
        hi,
        Vector3::new(-0.2, -0.5, -1.0),
        Vector3::y(),
        35.0,
        f64::from(w) / f64::from(h),
        0.08,
    );
    (
        t,
        cam,
        RenderSettings {
            width: w,
            height: h,
            ..RenderSettings::default()
        },
    )
}

#[test]
fn exr_has_the_channels_and_values() {
    use exr::prelude::*;
    let (t, cam, s) = tube_scene(64, 40);
    let img = render_mesh(&t, &cam, &s);
    let path = tmp_dir("exr").join(out::frame_file_name("tube", 1, "exr"));
    assert!(path.ends_with("tube.0001.exr"));
    out::write_exr(&path, &img).unwrap();
    let read = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(&path)
        .unwrap();
    let layer = &read.layer_data;
    assert_eq!(layer.size, Vec2(64, 40));
    let names: Vec<String> = layer
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    let mut want = vec!["A", "B", "G", "N.X", "N.Y", "N.Z", "R", "Z"];
    want.sort();
    assert_eq!(names, want);
    for ch in &layer.channel_data.list {
        let name = ch.name.to_string();
        let vals: Vec<f32> = ch.sample_data.values_as_f32().collect();
        assert_eq!(vals.len(), 64 * 40);
        let is_half = matches!(ch.sample_data, FlatSamples::F16(_));
        let is_float = matches!(ch.sample_data, FlatSamples::F32(_));
        match name.as_str() {
            "R" | "G" | "B" | "A" => {
                assert!(is_half, "{name}");
                let k = ["R", "G", "B", "A"]
                    .iter()
                    .position(|n| *n == name)
                    .unwrap();
                for (v, p) in vals.iter().zip(&img.rgba_clear) {
                    assert!((v - p[k]).abs() <= 1e-3 * p[k].abs().max(1.0));
                }
            }
            "Z" => {
                assert!(is_float);
                assert_eq!(vals, img.depth);
                assert!(vals.iter().any(|z| z.is_infinite()) && vals.iter().any(|z| z.is_finite()));
            }
            _ => {
                assert!(is_float, "{name}");
                let k = ["N.X", "N.Y", "N.Z"]
                    .iter()
                    .position(|n| *n == name)
                    .unwrap();
                assert!(vals.iter().zip(&img.normal).all(|(v, n)| *v == n[k]));
            }
        }
    }
}

#[test]
fn same_bytes_whatever_the_thread_count() {
    let (t, cam, s) = tube_scene(200, 120);
    let overlay = vec![Polyline::new(
        (0..=50)
            .map(|i| {
                let a = PI * f64::from(i) / 50.0;
                Point3::new(3.0 * a.cos(), 3.0 * a.sin(), 0.0)
            })
            .collect(),
        [1.0, 0.1, 0.1],
        false,
    )];
    let variants = [
        s.clone(),
        RenderSettings {
            filter: Filter::Tent,
            samples: 16,
            color_mode: ColorMode::MeanCurvature { range: None },
            ..s.clone()
        },
    ];
    let dir = tmp_dir("determinism");
    for (v, s) in variants.iter().enumerate() {
        let mut outputs = Vec::new();
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let img = pool
                .install(|| render(&t.positions, &t.triangles, None, &overlay, &cam, s).unwrap());
            let exr = dir.join(format!("v{v}_t{threads}.exr"));
            let png = dir.join(format!("v{v}_t{threads}.png"));
            pool.install(|| {
                out::write_exr(&exr, &img).unwrap();
                out::write_png(&png, &img).unwrap();
            });
            outputs.push((
                img,
                std::fs::read(&exr).unwrap(),
                std::fs::read(&png).unwrap(),
            ));
        }
        let bits = |img: &Image| -> Vec<u32> {
            img.rgba
                .iter()
                .flatten()
                .chain(&img.depth)
                .chain(img.normal.iter().flatten())
                .map(|x| x.to_bits())
                .collect()
        };
        for o in &outputs[1..] {
            assert!(
                bits(&o.0) == bits(&outputs[0].0),
                "variant {v}: pixels differ"
            );
            assert!(o.1 == outputs[0].1, "variant {v}: EXR bytes differ");
            assert!(o.2 == outputs[0].2, "variant {v}: PNG bytes differ");
        }
    }
}

#[test]
fn contact_sheet_and_gif() {
    let (t, cam, s) = tube_scene(96, 54);
    let dir = tmp_dir("sheet");
    let mut pngs = Vec::new();
    let mut imgs = Vec::new();
    for f in 0..5 {
        let k = 1.0 + 0.1 * f64::from(f);
        let pos: Vec<Point3<f64>> = t
            .positions
            .iter()
            .map(|p| Point3::new(p.x * k, p.y, p.z))
            .collect();
        let img = render(&pos, &t.triangles, None, &[], &cam, &s).unwrap();
        let path = dir.join(out::frame_file_name("seq", f as usize + 1, "png"));
        out::write_png(&path, &img).unwrap();
        pngs.push(path);
        imgs.push(img);
    }
    let sheet = dir.join("seq.sheet.png");
    out::write_contact_sheet(&sheet, &pngs, 3).unwrap();
    let read = image::open(&sheet).unwrap();
    // 3 columns × 2 rows of 96 × 54 cells (thumbnails never upscale), 4-pixel gaps.
    assert_eq!((read.width(), read.height()), (3 * 100 + 4, 2 * 58 + 4));
    out::write_contact_sheet_images(&dir.join("seq.sheet2.png"), &imgs, 3).unwrap();
    assert_eq!(
        std::fs::read(&sheet).unwrap(),
        std::fs::read(dir.join("seq.sheet2.png")).unwrap()
    );
    let gif = dir.join("seq.gif");
    out::write_gif(&gif, &pngs, 12.0, 64).unwrap();
    let bytes = std::fs::read(&gif).unwrap();
    assert_eq!(&bytes[..6], b"GIF89a");
    let frames = gif_frames(&gif);
    assert_eq!(frames.len(), 5);
    assert_eq!(frames[0].dimensions(), (64, 36));
    // A missing frame is an error naming it.
    let e = out::write_contact_sheet(&sheet, &[dir.join("missing.png")], 2).unwrap_err();
    assert!(e.to_string().contains("missing.png"), "{e}");
    let (exr, png) = out::write_frame_files(&dir, "seq", 12, &imgs[0]).unwrap();
    assert!(exr.ends_with("seq.0012.exr") && exr.exists());
    assert!(png.ends_with("seq.0012.png") && png.exists());
    let e = out::write_image(&dir.join("x.jpg"), &imgs[0]).unwrap_err();
    assert!(e.to_string().contains("x.jpg"), "{e}");
}

fn gif_frames(path: &Path) -> Vec<image::RgbaImage> {
    use image::AnimationDecoder;
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    image::codecs::gif::GifDecoder::new(file)
        .unwrap()
        .into_frames()
        .map(|f| f.unwrap().into_buffer())
        .collect()
}

// ---------------------------------------------------------------- golden

/// Compare `img`'s preview with `tests/data/golden/<name>.png`: at most
/// `max_frac` of the pixels may differ by more than `tol` in any channel.
fn check_golden(name: &str, img: &Image, tol: u8, max_frac: f64) {
    let actual = out::to_rgba8(img);
    let golden_path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/golden")
        .join(format!("{name}.png"));
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        out::write_png(&golden_path, img).unwrap();
        return;
    }
    let golden = image::open(&golden_path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e} (run with UPDATE_GOLDEN=1 to create it)",
                golden_path.display()
            )
        })
        .to_rgba8();
    assert_eq!(golden.dimensions(), actual.dimensions(), "{name}: size");
    let mut diff = image::RgbaImage::new(actual.width(), actual.height());
    let mut bad = 0usize;
    let mut worst = 0u8;
    for ((a, g), d) in actual.pixels().zip(golden.pixels()).zip(diff.pixels_mut()) {
        let delta = (0..4).map(|k| a.0[k].abs_diff(g.0[k])).max().unwrap();
        worst = worst.max(delta);
        if delta > tol {
            bad += 1;
        }
        let v = delta.saturating_mul(8);
        d.0 = [
            v,
            if delta > tol { 0 } else { v },
            if delta > tol { 0 } else { v },
            255,
        ];
    }
    let frac = bad as f64 / (actual.width() * actual.height()) as f64;
    if frac > max_frac {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/render_golden");
        std::fs::create_dir_all(&dir).unwrap();
        actual.save(dir.join(format!("{name}.actual.png"))).unwrap();
        diff.save(dir.join(format!("{name}.diff.png"))).unwrap();
        panic!(
            "{name}: {bad} pixels ({:.2} %) differ by more than {tol} (worst {worst}); see {}",
            100.0 * frac,
            dir.display()
        );
    }
}

#[test]
fn golden_tube_outside() {
    let (t, cam, s) = tube_scene(192, 108);
    check_golden("tube_outside", &render_mesh(&t, &cam, &s), 3, 0.002);
}

#[test]
fn golden_tube_inside_through_its_end() {
    let t = bent_tube(48, 96);
    // Standing off the first opening (at (3, 0, 0), axis along +y), looking in.
    let cam = Camera::perspective(
        Point3::new(3.3, -3.5, 0.4),
        Point3::new(2.9, 1.0, 0.0),
        Vector3::z(),
        40.0,
    );
    let s = RenderSettings {
        width: 192,
        height: 108,
        ..RenderSettings::default()
    };
    check_golden("tube_inside", &render_mesh(&t, &cam, &s), 3, 0.002);
}

#[test]
fn golden_tube_curvature_with_overlay() {
    let (t, cam, s) = tube_scene(192, 108);
    let s = RenderSettings {
        color_mode: ColorMode::MeanCurvature { range: None },
        ..s
    };
    let overlay = skeleton_like_overlay(&t, 48, 96);
    let img = render(&t.positions, &t.triangles, None, &overlay, &cam, &s).unwrap();
    check_golden("tube_curvature_overlay", &img, 3, 0.002);
}

/// A centerline and every 12th ring of `bent_tube(segs, rings)`, the rings
/// past the middle in red (as the RCC overlay would draw violating ones).
fn skeleton_like_overlay(t: &Mesh, segs: usize, rings: usize) -> Vec<Polyline> {
    let centre: Vec<Point3<f64>> = (0..=rings)
        .map(|i| {
            let ring = &t.positions[i * segs..(i + 1) * segs];
            Point3::from(ring.iter().map(|p| p.coords).sum::<Vector3<f64>>() / segs as f64)
        })
        .collect();
    let mut lines = vec![Polyline::new(centre, [1.0, 0.85, 0.1], false)];
    for i in (0..=rings).step_by(12) {
        let ring = t.positions[i * segs..(i + 1) * segs].to_vec();
        let color = if i > rings / 2 {
            [1.0, 0.05, 0.05]
        } else {
            [0.1, 0.7, 1.0]
        };
        lines.push(Polyline::new(ring, color, true));
    }
    lines
}

// ---------------------------------------------------------------- CLI

#[test]
fn cli_render_mesh_refuses_an_unknown_output_format() {
    let dir = tmp_dir("cli_bad");
    let obj = dir.join("m.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tubemorph"))
        .args(["render-mesh"])
        .arg(&obj)
        .arg("--out")
        .arg(dir.join("m.jpg"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("m.jpg") && !err.contains("panicked"), "{err}");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tubemorph"))
        .args(["render-mesh"])
        .arg(&obj)
        .args(["--samples", "0", "--out"])
        .arg(dir.join("m.png"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// Needs the mesh loader (`tubemorph::mesh::load_mesh`).
#[test]
fn cli_render_mesh_writes_png_and_exr() {
    let dir = tmp_dir("cli");
    let t = bent_tube(24, 48);
    let mut obj = String::new();
    for p in &t.positions {
        obj += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for f in &t.triangles {
        obj += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    let path = dir.join("tube.obj");
    std::fs::write(&path, obj).unwrap();
    for (ext, extra) in [
        ("png", vec!["--color", "curvature"]),
        ("exr", vec!["--view", "front"]),
    ] {
        let img = dir.join(format!("tube.{ext}"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_tubemorph"))
            .arg("render-mesh")
            .arg(&path)
            .arg("--out")
            .arg(&img)
            .args(["--width", "160", "--height", "90", "--samples", "4"])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&img).unwrap();
        assert!(bytes.len() > 100);
    }
    let png = image::open(dir.join("tube.png")).unwrap();
    assert_eq!((png.width(), png.height()), (160, 90));
}

// ---------------------------------------------------------------- gallery

/// Preview PNGs of every kind of output, for a person to look at.
#[test]
#[ignore = "writes out/render_check/ for visual review"]
fn gallery() {
    let dir = std::env::var_os("RENDER_CHECK_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("out/render_check"));
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (640, 360);
    let t = bent_tube(96, 192);
    let (lo, hi) = render::bounds(&t.positions).unwrap();
    let aspect = f64::from(w) / f64::from(h);
    let cam = Camera::auto(
        lo,
        hi,
        Vector3::new(-0.2, -0.5, -1.0),
        Vector3::y(),
        35.0,
        aspect,
        0.08,
    );
    let base = RenderSettings {
        width: w,
        height: h,
        ..RenderSettings::default()
    };
    let save = |name: &str, img: &Image| out::write_png(&dir.join(name), img).unwrap();
    let outside = render_mesh(&t, &cam, &base);
    save("tube_outside.png", &outside);
    // 4× nearest-neighbour zoom of the lower left end, to inspect edges.
    let crop = image::imageops::crop_imm(&out::to_rgba8(&outside), 100, 200, 160, 100).to_image();
    image::imageops::resize(&crop, 640, 400, image::imageops::FilterType::Nearest)
        .save(dir.join("zoom_edges.png"))
        .unwrap();
    let inside = Camera::perspective(
        Point3::new(3.3, -3.5, 0.4),
        Point3::new(2.9, 1.0, 0.0),
        Vector3::z(),
        40.0,
    );
    save("tube_inside.png", &render_mesh(&t, &inside, &base));
    save(
        "tube_inside_one_sided.png",
        &render_mesh(
            &t,
            &inside,
            &RenderSettings {
                two_sided: false,
                ..base.clone()
            },
        ),
    );
    let curv = RenderSettings {
        color_mode: ColorMode::MeanCurvature { range: None },
        ..base.clone()
    };
    save("tube_curvature.png", &render_mesh(&t, &cam, &curv));
    let overlay = skeleton_like_overlay(&t, 96, 192);
    save(
        "tube_overlay.png",
        &render(&t.positions, &t.triangles, None, &overlay, &cam, &base).unwrap(),
    );
    save(
        "tube_normals.png",
        &render_mesh(
            &t,
            &cam,
            &RenderSettings {
                color_mode: ColorMode::Normals,
                ..base.clone()
            },
        ),
    );
    let sphere = uv_sphere(Point3::origin(), 1.0, 48, 96);
    let scam = Camera::perspective(
        Point3::new(0.0, 0.0, 4.0),
        Point3::origin(),
        Vector3::y(),
        40.0,
    );
    save("sphere.png", &render_mesh(&sphere, &scam, &base));
    save(
        "sphere_tent_16spp.png",
        &render_mesh(
            &sphere,
            &scam,
            &RenderSettings {
                samples: 16,
                filter: Filter::Tent,
                ..base.clone()
            },
        ),
    );
    // A sequence: the tube straightening, same camera for all frames.
    let mut frames = Vec::new();
    let mut seq_lo = lo;
    let mut seq_hi = hi;
    let seq: Vec<Vec<Point3<f64>>> = (0..8)
        .map(|f| {
            let k = f64::from(f) / 7.0;
            t.positions
                .iter()
                .map(|p| Point3::new(p.x * (1.0 + 0.6 * k), p.y * (1.0 - 0.5 * k), p.z))
                .collect()
        })
        .collect();
    for pos in &seq {
        let (a, b) = render::bounds(pos).unwrap();
        seq_lo = seq_lo.inf(&a);
        seq_hi = seq_hi.sup(&b);
    }
    let seq_cam = Camera::auto(
        seq_lo,
        seq_hi,
        Vector3::new(0.0, -0.3, -1.0),
        Vector3::y(),
        35.0,
        aspect,
        0.08,
    );
    for (f, pos) in seq.iter().enumerate() {
        let img = render(pos, &t.triangles, None, &[], &seq_cam, &curv).unwrap();
        let p = dir.join(out::frame_file_name("seq", f + 1, "png"));
        out::write_png(&p, &img).unwrap();
        out::write_exr(&dir.join(out::frame_file_name("seq", f + 1, "exr")), &img).unwrap();
        frames.push(p);
    }
    out::write_contact_sheet(&dir.join("seq.contact.png"), &frames, 4).unwrap();
    out::write_gif(&dir.join("seq.gif"), &frames, 8.0, 320).unwrap();
    // What the GIF holds: its first and last frames.
    let gif = gif_frames(&dir.join("seq.gif"));
    gif[0].save(dir.join("seq.gif.first.png")).unwrap();
    gif[gif.len() - 1]
        .save(dir.join("seq.gif.last.png"))
        .unwrap();
    // What the EXR holds, read back with the exr crate: Z (near white, far
    // black, background red) and N (½ n + ½) side by side.
    exr_channels_png(&dir.join("seq.0001.exr"), &dir.join("seq.0001.exr.z_n.png"));
}

fn exr_channels_png(exr_path: &Path, png: &Path) {
    use exr::prelude::*;
    let read = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(exr_path)
        .unwrap();
    let layer = &read.layer_data;
    let (w, h) = (layer.size.0 as u32, layer.size.1 as u32);
    let channel = |name: &str| -> Vec<f32> {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .unwrap()
            .sample_data
            .values_as_f32()
            .collect()
    };
    let z = channel("Z");
    let n = [channel("N.X"), channel("N.Y"), channel("N.Z")];
    let finite: Vec<f32> = z.iter().copied().filter(|v| v.is_finite()).collect();
    let lo = finite.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = finite.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut img = image::RgbaImage::new(2 * w, h);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let zc = if z[i].is_finite() {
                let t = 1.0 - (z[i] - lo) / (hi - lo).max(1e-6);
                let g = (255.0 * t) as u8;
                [g, g, g, 255]
            } else {
                [120, 0, 0, 255]
            };
            img.put_pixel(x, y, image::Rgba(zc));
            let c = [0, 1, 2].map(|k| ((0.5 * n[k][i] + 0.5) * 255.0) as u8);
            img.put_pixel(w + x, y, image::Rgba([c[0], c[1], c[2], 255]));
        }
    }
    img.save(png).unwrap();
}

// ------------------------------------------------------- compositing (issue 13)

/// The EXR layer is the frame over nothing: alpha is coverage (0 on the
/// background whatever its colour), colour premultiplied by it, and the
/// preview is that layer laid over the background.
#[test]
fn exr_alpha_is_coverage_and_the_background_goes_only_into_previews() {
    let sphere = uv_sphere(Point3::origin(), 1.0, 64, 128);
    let cam = Camera::perspective(
        Point3::new(0.0, 0.0, 6.0),
        Point3::origin(),
        Vector3::y(),
        30.0,
    );
    let s = RenderSettings {
        background: [0.2, 0.3, 0.4, 1.0],
        ..settings(160, 120, 4)
    };
    let img = render_mesh(&sphere, &cam, &s);
    let n = img.rgba.len();
    let clear: Vec<_> = img.rgba_clear.iter().collect();
    let empty = clear.iter().filter(|p| p[3] == 0.0).count();
    let full = clear.iter().filter(|p| p[3] == 1.0).count();
    assert!(
        empty > n / 2 && full > n / 20,
        "{empty} empty, {full} full of {n}"
    );
    for (i, (c, p)) in img.rgba_clear.iter().zip(&img.rgba).enumerate() {
        if c[3] == 0.0 {
            assert_eq!(c[..3], [0.0; 3], "colour where nothing is, pixel {i}");
            assert!(!img.depth[i].is_finite());
        }
        // Over the opaque background: alpha 1 and colour c + (1 − a)·bg.
        assert!((p[3] - 1.0).abs() < 1e-6);
        for k in 0..3 {
            assert!((p[k] - (c[k] + (1.0 - c[3]) * s.background[k])).abs() < 1e-5);
        }
    }
    // The same coverage as a render over a transparent background.
    let transparent = render_mesh(&sphere, &cam, &settings(160, 120, 4));
    assert_eq!(transparent.rgba_clear, img.rgba_clear);

    // Read back: A is the coverage, not 1 everywhere.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.exr");
    out::write_exr(&path, &img).unwrap();
    let read = exr::prelude::read_first_rgba_layer_from_file(
        &path,
        |res, _| vec![[0.0f32; 4]; res.width() * res.height()],
        |px: &mut Vec<[f32; 4]>, pos, (r, g, b, a): (f32, f32, f32, f32)| {
            px[pos.y() * 160 + pos.x()] = [r, g, b, a]
        },
    )
    .unwrap();
    let alpha: Vec<f32> = read
        .layer_data
        .channel_data
        .pixels
        .iter()
        .map(|p| p[3])
        .collect();
    let coverage = alpha.iter().filter(|&&a| a > 0.0).count();
    assert!(
        coverage > 0 && coverage < n / 2,
        "{coverage} of {n} covered in the EXR"
    );
}

/// The header's camera projects the world onto the image as rendered: the
/// sphere's centre lands on the centre of its silhouette, camera-space z is
/// the distance along the view axis.
#[test]
fn exr_camera_matrices_project_like_the_renderer() {
    let c = Point3::new(0.7, -0.4, 0.2);
    let sphere = uv_sphere(c, 0.5, 48, 96);
    let eye = Point3::new(1.0, 2.0, 7.0);
    let cam = Camera::perspective(eye, Point3::origin(), Vector3::y(), 35.0);
    let (w, h) = (200u32, 150u32);
    let img = render_mesh(&sphere, &cam, &settings(w, h, 1));
    let times = |p: [f64; 4], m: &[[f32; 4]; 4]| {
        [0, 1, 2, 3].map(|j| (0..4).map(|i| p[i] * f64::from(m[i][j])).sum::<f64>())
    };
    let q = times([c.x, c.y, c.z, 1.0], &img.world_to_ndc);
    let (x, y) = (q[0] / q[3] * f64::from(w), q[1] / q[3] * f64::from(h));
    // Centroid of the silhouette.
    let (mut sx, mut sy, mut m) = (0.0, 0.0, 0.0);
    for py in 0..h {
        for px in 0..w {
            if img.rgba_clear[img.index(px, py)][3] > 0.0 {
                sx += f64::from(px) + 0.5;
                sy += f64::from(py) + 0.5;
                m += 1.0;
            }
        }
    }
    assert!(m > 100.0);
    assert!(
        (sx / m - x).abs() < 1.0 && (sy / m - y).abs() < 1.0,
        "projected ({x:.2}, {y:.2}), silhouette ({:.2}, {:.2})",
        sx / m,
        sy / m
    );
    let k = times([c.x, c.y, c.z, 1.0], &img.world_to_camera);
    let ahead = (Point3::origin() - eye).normalize();
    assert!(
        (k[2] - (c - eye).dot(&ahead)).abs() < 1e-5,
        "camera z {}",
        k[2]
    );
}
