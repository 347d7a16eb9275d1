//! `tubemorph check DIR --against GOLDEN_DIR [--tol F] [--min-psnr DB]
//! [--max-diff-pixels F] [--pixel-tol N]`: frame-by-frame regression
//! between two render folders written by `tubemorph render`.
//!
//! Geometry: per frame, the maximum and RMS distance between corresponding
//! vertices, read from the frame files `mesh/<scene>.NNNN.glb` (or, when a
//! folder has none, from its `<scene>.pc2`). A frame regresses when the
//! maximum exceeds `--tol` × the golden frame's bounding-box diagonal, the
//! vertex counts differ, or the frame is missing.
//!
//! Images, where both folders have `frames/<scene>.NNNN.png` (else `.exr`):
//! PSNR over RGBA and the fraction of pixels where any channel differs by
//! more than `--pixel-tol` (8-bit steps; EXR values are clamped to [0, 1]
//! and scaled to 255 first). A frame regresses below `--min-psnr` or above
//! `--max-diff-pixels`.
//!
//! Prints one table row per frame; exits 1 if any frame regressed. Writes
//! the same as a page, `check.html` in DIR (or `--html PATH`): per-frame
//! deviation and PSNR plots with the regressed frames marked, and the worst
//! frames' images side by side with their difference
//! ([`tubemorph::output::check_html`]).
//!
//! Both folders may come from someone else: every file is read through a
//! sandbox rooted at its folder (a symbolic link out of it is refused), GLB
//! accessors are range-checked, PC2 headers must match the file's size and
//! are read a sample at a time, and EXR/PNG headers are checked against the
//! image limits before any pixels are decoded.

use anyhow::{bail, Context};
use nalgebra::Point3;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tubemorph::limits::MAX_IMAGE_FILE_BYTES;
use tubemorph::output::gltf::read_glb_positions_in;
use tubemorph::output::image::decode_rgba8;
use tubemorph::output::pc2::Pc2Reader;
use tubemorph::sandbox::Sandbox;

#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// The render folder to check.
    pub dir: PathBuf,
    /// The golden render folder to compare against.
    #[arg(long)]
    pub against: PathBuf,
    /// Largest allowed vertex deviation, as a fraction of the golden frame's bounding-box diagonal.
    #[arg(long, default_value_t = 1e-5, allow_negative_numbers = true)]
    pub tol: f64,
    /// Smallest allowed PSNR of a frame's image, in dB (≥ 0; `inf` accepts identical images only).
    #[arg(long, default_value_t = 40.0, allow_negative_numbers = true)]
    pub min_psnr: f64,
    /// Largest allowed fraction of differing pixels, in [0, 1].
    #[arg(long, default_value_t = 0.001, allow_negative_numbers = true)]
    pub max_diff_pixels: f64,
    /// A pixel differs when a channel changes by more than this many 8-bit steps.
    #[arg(long, default_value_t = 2)]
    pub pixel_tol: u8,
    /// Where to write the page (default: DIR/check.html).
    #[arg(long)]
    pub html: Option<PathBuf>,
}

/// Golden, checked and difference images of frame `k` (at most 320 pixels
/// wide, the difference ×4), as PNG files; `None` if either cannot be read.
fn worst_images(
    sandbox: &Sandbox,
    golden: &Path,
    actual: &Path,
    k: usize,
) -> Option<tubemorph::output::check_html::CheckImages> {
    let (gw, gh, g) = read_image(sandbox, golden).ok()?;
    let (aw, ah, a) = read_image(sandbox, actual).ok()?;
    let g = image::RgbaImage::from_raw(gw, gh, g)?;
    let a = image::RgbaImage::from_raw(aw, ah, a)?;
    let a = if (aw, ah) == (gw, gh) {
        a
    } else {
        image::imageops::resize(&a, gw, gh, image::imageops::FilterType::Triangle)
    };
    let diff = image::RgbaImage::from_fn(gw, gh, |x, y| {
        let (p, q) = (g.get_pixel(x, y).0, a.get_pixel(x, y).0);
        let d = |i: usize| (u16::from(p[i].abs_diff(q[i])) * 4).min(255) as u8;
        image::Rgba([d(0), d(1), d(2), 255])
    });
    let small = |img: &image::RgbaImage| -> Option<Vec<u8>> {
        let w = img.width().min(320);
        let h = ((u64::from(img.height()) * u64::from(w)) / u64::from(img.width().max(1))).max(1)
            as u32;
        let img = image::imageops::resize(img, w, h, image::imageops::FilterType::Triangle);
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).ok()?;
        Some(out.into_inner())
    };
    Some(tubemorph::output::check_html::CheckImages {
        frame: k,
        golden: small(&g)?,
        actual: small(&a)?,
        diff: small(&diff)?,
    })
}

/// Where a folder keeps its geometry.
enum Geometry {
    /// Frame number → GLB file.
    Frames(BTreeMap<usize, PathBuf>),
    /// A PC2 file: sample k is frame k + 1.
    Pc2(PathBuf),
}

/// Frame number → file, for `<prefix>.<digits>.<ext>` in `dir`.
fn numbered_files(dir: &Path, ext: &str) -> BTreeMap<usize, PathBuf> {
    let mut out = BTreeMap::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in entries.flatten() {
        let path = e.path();
        let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        if name.starts_with('.') {
            continue;
        }
        let Some(stem) = name.strip_suffix(&format!(".{ext}")) else {
            continue;
        };
        let Some((_, digits)) = stem.rsplit_once('.') else {
            continue;
        };
        if let Ok(k) = digits.parse::<usize>() {
            out.insert(k, path);
        }
    }
    out
}

fn geometry(dir: &Path) -> anyhow::Result<Option<Geometry>> {
    let frames = numbered_files(&dir.join("mesh"), "glb");
    if !frames.is_empty() {
        return Ok(Some(Geometry::Frames(frames)));
    }
    let mut pc2: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "pc2"))
        .collect();
    pc2.sort();
    match pc2.len() {
        0 => Ok(None),
        1 => Ok(Some(Geometry::Pc2(pc2.remove(0)))),
        _ => bail!(
            "{}: several .pc2 files and no mesh/ frames; cannot tell which to compare",
            dir.display()
        ),
    }
}

/// Positions of every frame, read lazily (a frame file or a PC2 sample at a time).
struct Source {
    geometry: Geometry,
    pc2: Option<Pc2Reader>,
    sandbox: Sandbox,
}

/// `path` (found by listing a folder) through `sandbox`: refused when it is
/// a link that leaves the folder.
fn inside(sandbox: &Sandbox, path: &Path) -> Result<PathBuf, String> {
    let dir = path.parent().unwrap_or(Path::new(""));
    let name = path.file_name().map(Path::new).unwrap_or(path);
    sandbox.resolve(dir, name).map_err(|e| e.to_string())
}

impl Source {
    fn open(dir: &Path, sandbox: &Sandbox) -> anyhow::Result<Option<Source>> {
        let Some(geometry) = geometry(dir)? else {
            return Ok(None);
        };
        let pc2 = match &geometry {
            Geometry::Pc2(p) => {
                let p = inside(sandbox, p).map_err(anyhow::Error::msg)?;
                Some(Pc2Reader::open(&p, sandbox).map_err(anyhow::Error::msg)?)
            }
            Geometry::Frames(_) => None,
        };
        Ok(Some(Source {
            geometry,
            pc2,
            sandbox: sandbox.clone(),
        }))
    }

    fn frames(&self) -> Vec<usize> {
        match (&self.geometry, &self.pc2) {
            (Geometry::Frames(m), _) => m.keys().copied().collect(),
            (_, Some(f)) => (1..=f.samples).collect(),
            _ => Vec::new(),
        }
    }

    fn positions(&self, frame: usize) -> Result<Option<Vec<Point3<f64>>>, String> {
        match (&self.geometry, &self.pc2) {
            (Geometry::Frames(m), _) => m
                .get(&frame)
                .map(|p| read_glb_positions_in(&inside(&self.sandbox, p)?, &self.sandbox))
                .transpose(),
            (_, Some(f)) if frame >= 1 && frame <= f.samples => {
                let v = f.frame(frame - 1).map_err(|e| e.to_string())?;
                Ok(Some(
                    v.iter()
                        .map(|p| Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
                        .collect(),
                ))
            }
            _ => Ok(None),
        }
    }

    fn describe(&self) -> String {
        match &self.geometry {
            Geometry::Frames(_) => "mesh/*.glb".into(),
            Geometry::Pc2(p) => p
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        }
    }
}

/// An image as 8-bit RGBA, read through `sandbox` and decoded with
/// [`decode_rgba8`] (sizes checked before pixels are decoded).
fn read_image(sandbox: &Sandbox, path: &Path) -> Result<(u32, u32, Vec<u8>), String> {
    let path = &inside(sandbox, path)?;
    let bytes = sandbox
        .read(path, MAX_IMAGE_FILE_BYTES)
        .map_err(|e| e.to_string())?;
    let exr = path.extension().is_some_and(|e| e == "exr");
    decode_rgba8(path, &bytes, exr)
}

/// PSNR in dB (∞ when equal) and the fraction of differing pixels.
fn compare_images(a: &[u8], b: &[u8], pixel_tol: u8) -> (f64, f64) {
    let mut se = 0.0f64;
    let mut differing = 0usize;
    for (pa, pb) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        let mut any = false;
        for (x, y) in pa.iter().zip(pb) {
            let d = x.abs_diff(*y);
            se += f64::from(d) * f64::from(d);
            any |= d > pixel_tol;
        }
        differing += usize::from(any);
    }
    let mse = se / a.len().max(1) as f64;
    let psnr = if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    };
    (psnr, differing as f64 / (a.len() / 4).max(1) as f64)
}

/// `check.html` (see the module docs); a page that cannot be written is a
/// warning, not a failed check.
fn write_page(
    args: &CheckArgs,
    sandbox: &Sandbox,
    rows: &[Row],
    golden_images: &BTreeMap<usize, PathBuf>,
    actual_images: &BTreeMap<usize, PathBuf>,
    text: &str,
) {
    use tubemorph::output::check_html::{check_html, CheckFrame};
    let frames: Vec<CheckFrame> = rows
        .iter()
        .map(|r| CheckFrame {
            frame: r.frame,
            max_dev: r.max_dev,
            rms_dev: r.rms_dev,
            limit: r.limit,
            psnr: r.psnr,
            diff_pixels: r.diff_pixels,
            problems: r.problems.clone(),
        })
        .collect();
    // The worst frames: up to 3 regressed ones with images, lowest PSNR
    // first (else the largest deviation); none regressed, the lowest PSNR
    // below infinity, if any.
    let score = |r: &Row| (r.psnr.unwrap_or(f64::INFINITY), -r.max_dev.unwrap_or(0.0));
    let mut order: Vec<&Row> = rows
        .iter()
        .filter(|r| golden_images.contains_key(&r.frame) && actual_images.contains_key(&r.frame))
        .collect();
    order.sort_by(|a, b| {
        score(a)
            .partial_cmp(&score(b))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let regressed: Vec<&Row> = order
        .iter()
        .copied()
        .filter(|r| !r.problems.is_empty())
        .collect();
    let picks: Vec<&Row> = if regressed.is_empty() {
        order
            .into_iter()
            .filter(|r| r.psnr.is_some_and(f64::is_finite))
            .take(1)
            .collect()
    } else {
        regressed.into_iter().take(3).collect()
    };
    let worst: Vec<_> = picks
        .iter()
        .filter_map(|r| {
            worst_images(
                sandbox,
                &golden_images[&r.frame],
                &actual_images[&r.frame],
                r.frame,
            )
        })
        .collect();
    let settings = text.lines().next().unwrap_or("");
    let page = check_html(
        &args.dir.display().to_string(),
        &args.against.display().to_string(),
        settings,
        &frames,
        &worst,
    );
    let path = args
        .html
        .clone()
        .unwrap_or_else(|| args.dir.join("check.html"));
    if path.extension().is_none_or(|e| e != "html") {
        // Never a frame file of either folder.
        eprintln!(
            "tubemorph: warning: check: --html {}: the page's name must end in .html; not written",
            tubemorph::util::text::printable(&path.display().to_string())
        );
        return;
    }
    if let Err(e) = tubemorph::output::atomic::write_atomic(&path, page.as_bytes()) {
        eprintln!(
            "tubemorph: warning: check: {}: {e}",
            tubemorph::util::text::printable(&path.display().to_string())
        );
    }
}

#[derive(Default)]
struct Row {
    frame: usize,
    max_dev: Option<f64>,
    rms_dev: Option<f64>,
    limit: Option<f64>,
    psnr: Option<f64>,
    diff_pixels: Option<f64>,
    problems: Vec<String>,
}

fn image_paths(dir: &Path) -> BTreeMap<usize, PathBuf> {
    let frames = dir.join("frames");
    let png = numbered_files(&frames, "png");
    if png.is_empty() {
        numbered_files(&frames, "exr")
    } else {
        png
    }
}

pub fn run(args: &CheckArgs, sandbox: &Sandbox) -> anyhow::Result<ExitCode> {
    for d in [&args.dir, &args.against] {
        if !d.is_dir() {
            bail!("{}: not a folder", d.display());
        }
    }
    if !(args.tol.is_finite() && args.tol >= 0.0) {
        bail!("--tol must be a non-negative number, got {}", args.tol);
    }
    if args.min_psnr.is_nan() || args.min_psnr < 0.0 {
        bail!(
            "--min-psnr must be a non-negative number of dB (or inf), got {}",
            args.min_psnr
        );
    }
    if !(args.max_diff_pixels.is_finite() && (0.0..=1.0).contains(&args.max_diff_pixels)) {
        bail!(
            "--max-diff-pixels must be a fraction in [0, 1], got {}",
            args.max_diff_pixels
        );
    }
    let golden = Source::open(&args.against, sandbox)?;
    let actual = Source::open(&args.dir, sandbox)?;
    let golden_images = image_paths(&args.against);
    let actual_images = image_paths(&args.dir);
    if golden.is_none() && golden_images.is_empty() {
        bail!(
            "{}: no frames to compare against (no mesh/*.glb, no .pc2, no frames/*.png or .exr)",
            args.against.display()
        );
    }
    let mut frames: Vec<usize> = golden.as_ref().map_or_else(Vec::new, Source::frames);
    frames.extend(golden_images.keys().copied());
    frames.sort_unstable();
    frames.dedup();

    let rows: Vec<Row> = frames
        .par_iter()
        .map(|&k| {
            let mut row = Row {
                frame: k,
                ..Row::default()
            };
            if let Some(g) = &golden {
                match g.positions(k) {
                    Ok(Some(gp)) => match actual.as_ref().map(|a| a.positions(k)).transpose() {
                        Err(e) => row.problems.push(e),
                        Ok(None) | Ok(Some(None)) => row.problems.push("geometry missing".into()),
                        Ok(Some(Some(ap))) if ap.len() != gp.len() => {
                            row.problems
                                .push(format!("{} vertices, golden {}", ap.len(), gp.len()))
                        }
                        Ok(Some(Some(ap))) => {
                            let (mut max, mut sum) = (0.0f64, 0.0f64);
                            for (a, b) in ap.iter().zip(&gp) {
                                let d = (a - b).norm_squared();
                                max = max.max(d);
                                sum += d;
                            }
                            let diag = tubemorph::render::bounds(&gp)
                                .map_or(0.0, |(lo, hi)| (hi - lo).norm());
                            let (max, rms) = (max.sqrt(), (sum / gp.len().max(1) as f64).sqrt());
                            let limit = args.tol * diag;
                            if max > limit {
                                row.problems
                                    .push(format!("vertex deviation {max:.3e} > {limit:.3e}"));
                            }
                            row.max_dev = Some(max);
                            row.rms_dev = Some(rms);
                            row.limit = Some(limit);
                        }
                    },
                    Ok(None) => {}
                    Err(e) => row.problems.push(format!("golden: {e}")),
                }
            }
            if let Some(gi) = golden_images.get(&k) {
                match (
                    read_image(sandbox, gi),
                    actual_images.get(&k).map(|p| read_image(sandbox, p)),
                ) {
                    (Err(e), _) => row.problems.push(format!("golden: {e}")),
                    (_, None) => row.problems.push("image missing".into()),
                    (_, Some(Err(e))) => row.problems.push(e),
                    (Ok(g), Some(Ok(a))) if (g.0, g.1) != (a.0, a.1) => row
                        .problems
                        .push(format!("image {}×{}, golden {}×{}", a.0, a.1, g.0, g.1)),
                    (Ok(g), Some(Ok(a))) => {
                        let (psnr, diff) = compare_images(&a.2, &g.2, args.pixel_tol);
                        if psnr < args.min_psnr {
                            row.problems
                                .push(format!("PSNR {psnr:.1} dB < {:.1}", args.min_psnr));
                        }
                        if diff > args.max_diff_pixels {
                            row.problems.push(format!(
                                "{:.3} % pixels differ > {:.3} %",
                                diff * 100.0,
                                args.max_diff_pixels * 100.0
                            ));
                        }
                        row.psnr = Some(psnr);
                        row.diff_pixels = Some(diff);
                    }
                }
            }
            row
        })
        .collect();

    use std::fmt::Write as _;
    let mut text = String::new();
    let _ = writeln!(
        text,
        "checking {} against {} ({} frames; geometry from {}; tol {:e} × bbox diagonal, PSNR ≥ {} dB, ≤ {} % pixels off by > {})",
        tubemorph::util::text::printable(&args.dir.display().to_string()),
        tubemorph::util::text::printable(&args.against.display().to_string()),
        frames.len(),
        tubemorph::util::text::printable(
            &golden
                .as_ref()
                .map_or_else(|| "nothing".into(), Source::describe)
        ),
        args.tol,
        args.min_psnr,
        args.max_diff_pixels * 100.0,
        args.pixel_tol
    );
    let _ = writeln!(
        text,
        "{:>6}  {:>10}  {:>10}  {:>10}  {:>8}  {:>9}  status",
        "frame", "max dev", "rms dev", "limit", "PSNR dB", "diff px %"
    );
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or_else(|| "-".into(), f);
    let mut bad = Vec::new();
    for r in &rows {
        let status = if r.problems.is_empty() {
            "ok".to_owned()
        } else {
            bad.push(r.frame);
            format!(
                "REGRESSED: {}",
                tubemorph::util::text::printable(&r.problems.join("; "))
            )
        };
        let _ = writeln!(
            text,
            "{:>6}  {:>10}  {:>10}  {:>10}  {:>8}  {:>9}  {status}",
            r.frame,
            opt(r.max_dev, &|v| format!("{v:.3e}")),
            opt(r.rms_dev, &|v| format!("{v:.3e}")),
            opt(r.limit, &|v| format!("{v:.3e}")),
            opt(r.psnr, &|v| if v.is_finite() {
                format!("{v:.2}")
            } else {
                "inf".into()
            }),
            opt(r.diff_pixels, &|v| format!("{:.4}", v * 100.0)),
        );
    }
    let extra: Vec<usize> = actual
        .as_ref()
        .map_or_else(Vec::new, Source::frames)
        .into_iter()
        .filter(|k| frames.binary_search(k).is_err())
        .collect();
    if !extra.is_empty() {
        let _ = writeln!(
            text,
            "note: {} frames not in the golden folder are not compared",
            extra.len()
        );
    }
    if bad.is_empty() {
        let _ = writeln!(text, "ok: {} frames match", rows.len());
    }
    write_page(args, sandbox, &rows, &golden_images, &actual_images, &text);
    {
        use std::io::Write as _;
        // A closed pipe (`| head`) is not an error worth a panic.
        let _ = std::io::stdout().lock().write_all(text.as_bytes());
    }
    if bad.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "tubemorph: check: {} of {} frames regressed: {}",
            bad.len(),
            rows.len(),
            bad.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        );
        Ok(ExitCode::from(1))
    }
}
