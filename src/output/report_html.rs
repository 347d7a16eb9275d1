//! `report.html`: a render's `report.json` as a page to look at (issue 16).
//!
//! In: the report (the JSON value [`crate::sequence`] writes as
//! `report.json`, with `shape_space` when the render computed it), each
//! frame's target centerline (`None` without a shape-space panel) and
//! whether the frames have PNG previews. Out: one self-contained HTML
//! document — inline SVG and CSS and a few lines of inline script, nothing
//! fetched, so it opens from disk. It links only to files of the render
//! folder, by relative path: the contact sheet and `frames/<scene>.NNNN.png`.
//!
//! Panels: the frames (contact sheet, a viewer that shows the frame whose
//! thumbnail, point or number is clicked), the fold margin `1 − worst κ·r·cos θ` per
//! frame with the refusal line at 0, the arc length of the worst section,
//! new self-intersecting faces (audited frames), every track of the scene
//! against the frame number, per-frame timings and the rig build, and the
//! shape-space panel (MDS of the SRVF distances, distance from the start,
//! small centerline drawings).
//!
//! Every plotted point is `<circle class="pt SERIES [refused] [flagged]"
//! data-frame="k">` (`SERIES` = `margin`, `worst-at`, `faces`, `param`,
//! `timing`, `shape`, `shape-dist`), so a test can count them: `margin`,
//! `worst-at`, `shape` and `shape-dist` have one point per frame.

use nalgebra::{Matrix3, Point3, Vector3};
use serde_json::Value;
use std::fmt::Write;

/// Most frames a plot shows one by one; longer sequences show every k-th
/// frame (and every refused or flagged one).
pub const MAX_PLOTTED_FRAMES: usize = 5000;

/// Escape text for HTML content and attribute values.
pub(crate) fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c if c.is_control() => out.push('\u{fffd}'),
            c => out.push(c),
        }
    }
    out
}

/// A number for people: 4 significant digits, no exponent for ordinary sizes.
pub(crate) fn num(x: f64) -> String {
    if !x.is_finite() {
        return "–".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if !(1e-4..1e6).contains(&a) {
        return format!("{x:.3e}");
    }
    let digits = (3 - a.log10().floor() as i32).clamp(0, 8) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

/// Coordinates in the SVG, one decimal.
fn c(x: f64) -> String {
    format!("{:.1}", if x.is_finite() { x } else { 0.0 })
}

/// Up to about 5 round tick values covering `[lo, hi]`.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return vec![lo];
    }
    let raw = span / 4.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 5.0)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil();
    (0..12)
        .map(|i| (first + i as f64) * step)
        .take_while(|t| *t <= hi + step * 1e-9)
        .map(|t| if t.abs() < step * 1e-9 { 0.0 } else { t })
        .collect()
}

/// One plotted point.
pub(crate) struct Pt {
    pub(crate) frame: usize,
    pub(crate) y: f64,
    /// Extra classes (`refused`, `flagged`, …).
    pub(crate) class: &'static str,
    pub(crate) title: String,
}

/// One line of points in a plot.
pub(crate) struct Series {
    pub(crate) class: String,
    pub(crate) label: String,
    pub(crate) color: &'static str,
    pub(crate) points: Vec<Pt>,
    /// Extra attributes on each circle, e.g. ` data-track="twist"`.
    pub(crate) attrs: String,
}

/// A horizontal reference line.
pub(crate) struct HLine {
    pub(crate) y: f64,
    pub(crate) label: String,
    pub(crate) class: &'static str,
}

const W: f64 = 760.0;
const H: f64 = 210.0;
const ML: f64 = 58.0;
const MR: f64 = 14.0;
const MT: f64 = 14.0;
const MB: f64 = 30.0;

/// A frame-number plot: x from 1 to `frames`, points joined in frame order;
/// y values below `floor` are drawn on the bottom edge (class `clipped`),
/// with their value in the point's title. Keyframes get faint vertical lines.
pub(crate) fn frame_plot(
    id: &str,
    frames: usize,
    series: &[Series],
    hlines: &[HLine],
    keyframes: &[usize],
    floor: Option<f64>,
) -> String {
    let ys = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.y))
        .chain(hlines.iter().map(|h| h.y))
        .filter(|y| y.is_finite());
    let (mut lo, mut hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), y| {
        (l.min(y), h.max(y))
    });
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    if let Some(f) = floor {
        lo = lo.max(f);
        hi = hi.max(lo);
    }
    if hi - lo < 1e-12 * hi.abs().max(1.0) {
        let pad = if hi == 0.0 { 1.0 } else { 0.1 * hi.abs() };
        // Not below the floor (counts stay at or above 0).
        let down = floor.map_or(pad, |f| pad.min(lo - f).max(0.0));
        (lo, hi) = (lo - down, hi + pad);
    } else {
        let pad = 0.06 * (hi - lo);
        (lo, hi) = (if floor.is_some() { lo } else { lo - pad }, hi + pad);
    }
    let x = |f: usize| {
        if frames <= 1 {
            ML + 0.5 * (W - ML - MR)
        } else {
            ML + (f as f64 - 1.0) / (frames as f64 - 1.0) * (W - ML - MR)
        }
    };
    let y = |v: f64| MT + (hi - v.clamp(lo, hi)) / (hi - lo) * (H - MT - MB);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg class="plot" id="{id}" viewBox="0 0 {W} {H}" width="{W}" height="{H}" role="img">"#
    );
    let _ = write!(
        s,
        r#"<rect class="frame-bg" x="{ML}" y="{MT}" width="{}" height="{}"/>"#,
        W - ML - MR,
        H - MT - MB
    );
    for t in ticks(lo, hi) {
        let _ = write!(
            s,
            r#"<line class="grid" x1="{ML}" x2="{}" y1="{yy}" y2="{yy}"/><text class="tick" x="{}" y="{}" text-anchor="end">{}</text>"#,
            W - MR,
            ML - 5.0,
            c(y(t) + 4.0),
            num(t),
            yy = c(y(t)),
        );
    }
    for k in keyframes {
        let _ = write!(
            s,
            r#"<line class="key" x1="{xx}" x2="{xx}" y1="{MT}" y2="{}"/>"#,
            H - MB,
            xx = c(x(*k))
        );
    }
    let mut xt: Vec<usize> = ticks(1.0, frames.max(1) as f64)
        .iter()
        .filter(|t| (*t - t.round()).abs() < 1e-9 && **t >= 1.0)
        .map(|t| t.round() as usize)
        .collect();
    // The first and last frames, unless a tick sits right beside them.
    let near = |xt: &[usize], f: usize| xt.iter().any(|&t| (x(t) - x(f)).abs() < 24.0);
    for f in [1, frames.max(1)] {
        if !xt.contains(&f) && !near(&xt, f) {
            xt.push(f);
        }
    }
    for f in xt {
        {
            let _ = write!(
                s,
                r#"<text class="tick" x="{}" y="{}" text-anchor="middle">{f}</text>"#,
                c(x(f)),
                H - MB + 15.0
            );
        }
    }
    let _ = write!(
        s,
        r#"<text class="axis" x="{}" y="{}" text-anchor="middle">frame</text>"#,
        c(ML + 0.5 * (W - ML - MR)),
        H - 3.0
    );
    for h in hlines {
        let _ = write!(
            s,
            r#"<line class="{}" x1="{ML}" x2="{}" y1="{yy}" y2="{yy}"/><text class="hlabel" x="{}" y="{}" text-anchor="end">{}</text>"#,
            h.class,
            W - MR,
            W - MR - 4.0,
            c(y(h.y) - 4.0),
            esc(&h.label),
            yy = c(y(h.y)),
        );
    }
    for se in series {
        let path: Vec<String> = se
            .points
            .iter()
            .filter(|p| p.y.is_finite())
            .map(|p| format!("{},{}", c(x(p.frame)), c(y(p.y))))
            .collect();
        if path.len() > 1 {
            let _ = write!(
                s,
                r#"<polyline class="line {}" fill="none" stroke="{}" points="{}"/>"#,
                esc(&se.class),
                se.color,
                path.join(" ")
            );
        }
        for p in se.points.iter().filter(|p| p.y.is_finite()) {
            let clipped = floor.is_some_and(|f| p.y < f);
            let _ = write!(
                s,
                r#"<circle class="pt {}{}{}{}" data-frame="{}"{} cx="{}" cy="{}" r="3.2" fill="{}"><title>{}</title></circle>"#,
                esc(&se.class),
                if p.class.is_empty() { "" } else { " " },
                p.class,
                if clipped { " clipped" } else { "" },
                p.frame,
                se.attrs,
                c(x(p.frame)),
                c(y(p.y)),
                se.color,
                esc(&p.title)
            );
        }
    }
    s.push_str("</svg>");
    if series.len() > 1 {
        s.push_str(r#"<div class="legend">"#);
        for se in series {
            let _ = write!(
                s,
                r#"<span><i style="background:{}"></i>{}</span>"#,
                se.color,
                esc(&se.label)
            );
        }
        s.push_str("</div>");
    }
    s
}

/// Numeric leaves of a JSON value as `(dotted.path, value)`; arrays are skipped
/// (spline points), as are strings and booleans.
fn numeric_leaves(prefix: &str, v: &Value, out: &mut Vec<(String, f64)>) {
    match v {
        Value::Number(n) => {
            if let Some(x) = n.as_f64() {
                out.push((prefix.to_owned(), x));
            }
        }
        Value::Object(m) => {
            for (k, v) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                numeric_leaves(&p, v, out);
            }
        }
        _ => {}
    }
}

/// Every track of the report's frames, in first-seen order: the target's
/// numeric parameters (`target.Helix.radius`, …), `path_t`, `twist_degrees`,
/// `stretch`, `opening`; `None` where a frame lacks one.
fn tracks(frames: &[Value]) -> Vec<(String, Vec<Option<f64>>)> {
    let mut names: Vec<String> = Vec::new();
    let mut rows: Vec<Vec<(String, f64)>> = Vec::new();
    for f in frames {
        let mut leaves = Vec::new();
        numeric_leaves("target", &f["target"], &mut leaves);
        for k in ["path_t", "twist_degrees", "stretch", "opening"] {
            if let Some(x) = f[k].as_f64() {
                leaves.push((k.to_owned(), x));
            }
        }
        for (n, _) in &leaves {
            if !names.contains(n) {
                names.push(n.clone());
            }
        }
        rows.push(leaves);
    }
    names
        .into_iter()
        .map(|n| {
            let vals = rows
                .iter()
                .map(|r| r.iter().find(|(k, _)| *k == n).map(|(_, x)| *x))
                .collect();
            (n, vals)
        })
        .collect()
}

/// Two axes of the plane that holds most of the points (PCA of all of them).
fn drawing_plane(curves: &[Vec<Point3<f64>>]) -> (Vector3<f64>, Vector3<f64>) {
    let pts: Vec<Vector3<f64>> = curves
        .iter()
        .flat_map(|c| {
            let n = c.len().max(1) as f64;
            let m = c.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
            c.iter().map(move |p| p.coords - m)
        })
        .filter(|v| v.iter().all(|x| x.is_finite()))
        .collect();
    let cov: Matrix3<f64> = pts.iter().map(|v| v * v.transpose()).sum();
    let e = nalgebra::SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
    let u = e.eigenvectors.column(order[0]).into_owned();
    let v = e.eigenvectors.column(order[1]).into_owned();
    if u.iter().all(|x| x.is_finite()) && v.iter().all(|x| x.is_finite()) && u.norm() > 0.5 {
        (u, v)
    } else {
        (Vector3::x(), Vector3::y())
    }
}

/// The page for `report` (see the module docs). `centerlines`: each frame's
/// target centerline, for the drawings of the shape-space panel;
/// `frame_pngs`: whether `frames/<scene>.NNNN.png` exist for written frames.
pub fn report_html(
    report: &Value,
    centerlines: Option<&[Vec<Point3<f64>>]>,
    frame_pngs: bool,
) -> String {
    page(report, centerlines, frame_pngs, Page::Report)
}

/// `timings.html`: the header of [`report_html`] and the timing panels
/// (per-frame stages, the whole render, the rig build). They live on their
/// own page so that `report.html` depends only on what was rendered: two
/// renders of a scene — or a farm's shards merged — give the same
/// `report.html`, and only this page and `report.json`'s `timings_ms` differ.
pub fn timings_html(report: &Value) -> String {
    page(report, None, false, Page::Timings)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Page {
    Report,
    Timings,
}

fn page(
    report: &Value,
    centerlines: Option<&[Vec<Point3<f64>>]>,
    frame_pngs: bool,
    which: Page,
) -> String {
    let empty = Vec::new();
    let all_frames = report["frames"].as_array().unwrap_or(&empty);
    // A long sequence plots every k-th frame (and every refused or flagged
    // one), so the page stays a few MB.
    let every = all_frames.len().div_ceil(MAX_PLOTTED_FRAMES).max(1);
    let thinned: Vec<Value>;
    let frames: &[Value] = if every > 1 {
        thinned = all_frames
            .iter()
            .enumerate()
            .filter(|(i, f)| {
                i % every == 0
                    || i + 1 == all_frames.len()
                    || f["refused"].as_bool() == Some(true)
                    || f["rcc"].as_str().is_some_and(|r| r != "ok")
            })
            .map(|(_, f)| f.clone())
            .collect();
        &thinned
    } else {
        all_frames
    };
    let frames = &frames[..frames.len().min(4 * MAX_PLOTTED_FRAMES)];
    let n = report["frame_count"]
        .as_u64()
        .map_or(frames.len(), |x| x as usize)
        .max(
            frames
                .iter()
                .filter_map(|f| f["frame"].as_u64())
                .max()
                .unwrap_or(0) as usize,
        )
        .max(1);
    let scene = report["scene"].as_str().unwrap_or("scene");
    let list = |k: &str| -> Vec<usize> {
        report[k]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|x| x.as_u64().map(|x| x as usize))
                    .collect()
            })
            .unwrap_or_default()
    };
    let (refused, flagged) = (list("refused_frames"), list("flagged_frames"));
    let keyframes = list("keyframes");
    let frame_of = |f: &Value| f["frame"].as_u64().unwrap_or(0) as usize;
    let mark = |f: &Value| -> &'static str {
        if f["refused"].as_bool() == Some(true) {
            "refused"
        } else if f["rcc"].as_str().is_some_and(|r| r != "ok") {
            "flagged"
        } else {
            ""
        }
    };
    let status = |f: &Value| match mark(f) {
        "refused" => " (refused)",
        "flagged" => " (violates, written)",
        _ => "",
    };

    let mut body = String::new();
    // Header and verdict.
    let mut verdict = if !refused.is_empty() {
        format!(
            "<p class=\"verdict bad\">{} of {} frames refused (they would fold): {}. Nothing was written for them, nor the single-file outputs.</p>",
            refused.len(),
            n,
            ranges(&refused)
        )
    } else if !flagged.is_empty() {
        format!(
            "<p class=\"verdict warn\">{} frames violate the fold condition and were written anyway (allow_folding): {}.</p>",
            flagged.len(),
            ranges(&flagged)
        )
    } else {
        format!("<p class=\"verdict ok\">All {n} frames pass the fold check.</p>")
    };
    if every > 1 {
        let _ = write!(
            verdict,
            "<p class=\"note\">{} frames: the plots show one frame in {every}, and every refused or flagged one.</p>",
            all_frames.len()
        );
    }
    let _ = write!(
        body,
        "<header><h1>{}</h1><p class=\"meta\">{} · mesh {} · {} vertices, {} faces · {} frames at {} fps · skeleton {} sections, length {}</p>{verdict}</header>",
        esc(scene),
        esc(report["scene_file"].as_str().unwrap_or("")),
        esc(report["mesh"].as_str().unwrap_or("")),
        report["vertices"],
        report["faces"],
        n,
        num(report["fps"].as_f64().unwrap_or(0.0)),
        report["skeleton"]["sections"],
        num(report["skeleton"]["centerline_length"].as_f64().unwrap_or(f64::NAN)),
    );
    let header_len = body.len();

    // Frames: contact sheet and viewer.
    let sheet = format!("{scene}_contact.png");
    let has_sheet = report["sequence_files"]
        .as_array()
        .is_some_and(|a| a.iter().any(|x| x.as_str() == Some(&sheet)));
    body.push_str("<section id=\"frames\"><h2>Frames</h2>");
    if has_sheet {
        let cs = &report["contact_sheet"];
        let _ = write!(
            body,
            r#"<img class="sheet" id="sheet" src="{}" alt="contact sheet" data-columns="{}" data-thumbnails="{}" data-every="{}">"#,
            esc(&urlencoding::encode(&sheet)),
            cs["columns"].as_u64().unwrap_or(0),
            cs["thumbnails"].as_u64().unwrap_or(0),
            cs["every"].as_u64().unwrap_or(1),
        );
    } else {
        body.push_str(
            "<p class=\"note\">No contact sheet (no images, or frames were refused).</p>",
        );
    }
    body.push_str(r#"<div class="chips">"#);
    for f in frames {
        let k = frame_of(f);
        let _ = write!(
            body,
            r#"<button class="chip {}" data-frame="{k}">{k}</button>"#,
            mark(f)
        );
    }
    body.push_str(r#"</div><figure id="viewer"><img id="viewer-img" alt=""><figcaption id="viewer-cap">Click a frame number or a plotted point.</figcaption></figure></section>"#);

    // Fold margin.
    let margin: Vec<Pt> = frames
        .iter()
        .map(|f| {
            let w = f["worst_rcc"].as_f64().unwrap_or(f64::NAN);
            Pt {
                frame: frame_of(f),
                y: 1.0 - w,
                class: mark(f),
                title: format!(
                    "frame {}: margin {} (κ·r·cos θ = {}) at arc length {}{}",
                    frame_of(f),
                    num(1.0 - w),
                    num(w),
                    num(f["worst_rcc_at"].as_f64().unwrap_or(f64::NAN)),
                    status(f)
                ),
            }
        })
        .collect();
    body.push_str("<section id=\"margin\"><h2>Fold margin</h2><p class=\"note\">1 − worst κ·r·cos θ over the tube's sections (the relative curvature condition holds above 0). Red: refused; orange: violates but written; values below −1 are drawn on the bottom edge.</p>");
    body.push_str(&frame_plot(
        "plot-margin",
        n,
        &[Series {
            class: "margin".into(),
            label: "fold margin".into(),
            color: "#2b6cb0",
            points: margin,
            attrs: String::new(),
        }],
        &[HLine {
            y: 0.0,
            label: "refusal threshold".into(),
            class: "threshold",
        }],
        &keyframes,
        Some(-1.0),
    ));
    let length = report["skeleton"]["centerline_length"].as_f64();
    let at: Vec<Pt> = frames
        .iter()
        .map(|f| Pt {
            frame: frame_of(f),
            y: f["worst_rcc_at"].as_f64().unwrap_or(f64::NAN),
            class: mark(f),
            title: format!(
                "frame {}: worst section at arc length {}{}",
                frame_of(f),
                num(f["worst_rcc_at"].as_f64().unwrap_or(f64::NAN)),
                status(f)
            ),
        })
        .collect();
    body.push_str("<h3>Arc length of the worst section</h3>");
    let ends: Vec<HLine> = length
        .map(|l| {
            vec![
                HLine {
                    y: 0.0,
                    label: "start".into(),
                    class: "ref",
                },
                HLine {
                    y: l,
                    label: "end".into(),
                    class: "ref",
                },
            ]
        })
        .unwrap_or_default();
    body.push_str(&frame_plot(
        "plot-worst-at",
        n,
        &[Series {
            class: "worst-at".into(),
            label: "arc length".into(),
            color: "#6b46c1",
            points: at,
            attrs: String::new(),
        }],
        &ends,
        &keyframes,
        None,
    ));
    body.push_str("</section>");

    // Self-intersections.
    body.push_str("<section><h2>New self-intersecting faces</h2>");
    let faces: Vec<Pt> = frames
        .iter()
        .filter_map(|f| {
            f["new_self_intersecting_faces"].as_f64().map(|x| Pt {
                frame: frame_of(f),
                y: x,
                class: mark(f),
                title: format!(
                    "frame {}: {} new crossing faces{}",
                    frame_of(f),
                    x,
                    status(f)
                ),
            })
        })
        .collect();
    if faces.is_empty() {
        body.push_str("<p class=\"note\">Not audited (outputs: (self_intersections: false)).</p>");
    } else {
        let _ = write!(
            body,
            "<p class=\"note\">Faces that cross in the frame but not at rest; {} of {} frames audited.</p>",
            faces.len(),
            frames.len()
        );
        body.push_str(&frame_plot(
            "plot-faces",
            n,
            &[Series {
                class: "faces".into(),
                label: "new faces".into(),
                color: "#c05621",
                points: faces,
                attrs: String::new(),
            }],
            &[],
            &keyframes,
            Some(0.0),
        ));
    }
    body.push_str("</section>");

    // Parameters.
    body.push_str("<section id=\"parameters\"><h2>Parameters</h2>");
    let mut constants = Vec::new();
    let has_path_t = frames.iter().any(|f| f["path_t"].is_number());
    for (name, vals) in tracks(frames) {
        if has_path_t && name == "target.Geodesic.t" {
            // The t within the current piece of a Path: path_t says it better.
            continue;
        }
        let finite: Vec<f64> = vals.iter().flatten().copied().collect();
        let varies = finite.iter().any(|x| *x != finite[0]);
        if !varies {
            constants.push((name, finite.first().copied().unwrap_or(f64::NAN)));
            continue;
        }
        let pts = frames
            .iter()
            .zip(&vals)
            .filter_map(|(f, v)| {
                v.map(|y| Pt {
                    frame: frame_of(f),
                    y,
                    class: mark(f),
                    title: format!("frame {}: {name} = {}{}", frame_of(f), num(y), status(f)),
                })
            })
            .collect();
        let _ = write!(body, "<h3>{}</h3>", esc(&name));
        body.push_str(&frame_plot(
            &format!("plot-param-{}", slug(&name)),
            n,
            &[Series {
                class: "param".into(),
                label: name.clone(),
                color: "#2f855a",
                points: pts,
                attrs: format!(r#" data-track="{}""#, esc(&name)),
            }],
            &[],
            &keyframes,
            None,
        ));
    }
    if !constants.is_empty() {
        body.push_str("<table class=\"kv\"><caption>Constant over the sequence</caption>");
        for (k, v) in constants {
            let _ = write!(body, "<tr><th>{}</th><td>{}</td></tr>", esc(&k), num(v));
        }
        body.push_str("</table>");
    }
    if !keyframes.is_empty() {
        let _ = write!(
            body,
            "<p class=\"note\">Keyframes (faint vertical lines): {}.</p>",
            ranges(&keyframes)
        );
    }
    body.push_str("</section>");

    // Timings: on their own page (see [`timings_html`]).
    body.push_str(
        "<section id=\"timings\"><h2>Timings</h2><p class=\"note\">Timings change from run to run, so they are on their own page: <a href=\"timings.html\">timings.html</a>.</p></section>",
    );
    let mut timing = String::new();
    timing.push_str(
        "<section id=\"timings\"><h2>Timings</h2><p class=\"note\">Per frame, ms, on its worker thread.</p>",
    );
    let stage = |key: &'static str, color: &'static str| Series {
        class: format!("timing {key}"),
        label: key.replace('_', " "),
        color,
        points: frames
            .iter()
            .map(|f| {
                let y = f["timings_ms"][key].as_f64().unwrap_or(f64::NAN);
                Pt {
                    frame: frame_of(f),
                    y,
                    class: mark(f),
                    title: format!("frame {}: {key} {} ms", frame_of(f), num(y)),
                }
            })
            .collect(),
        attrs: format!(r#" data-stage="{key}""#),
    };
    let mut stages = vec![
        stage("deform", "#2b6cb0"),
        stage("render", "#c53030"),
        stage("write", "#2f855a"),
    ];
    if frames.iter().any(|f| {
        f["timings_ms"]["self_intersection_audit"]
            .as_f64()
            .unwrap_or(0.0)
            > 0.0
    }) {
        stages.push(stage("self_intersection_audit", "#b7791f"));
    }
    timing.push_str(&frame_plot("plot-timings", n, &stages, &[], &[], None));
    timing.push_str(&bars(
        "Whole render, ms",
        &report["timings_ms"],
        "timings-total",
    ));
    timing.push_str(&bars(
        "Rig build, ms",
        &report["rig"]["timings_ms"],
        "timings-rig",
    ));
    timing.push_str("</section>");

    // Shape space.
    if let Some(ss) = report.get("shape_space").filter(|v| v.is_object()) {
        body.push_str(&shape_panel(
            ss,
            all_frames,
            &keyframes,
            n,
            centerlines,
            &mark,
        ));
    }

    let png_prefix = if frame_pngs {
        format!("frames/{}.", urlencoding::encode(scene))
    } else {
        String::new()
    };
    let refused_attr: Vec<String> = refused.iter().map(|k| k.to_string()).collect();
    let (body, title) = match which {
        Page::Report => (body, "report"),
        Page::Timings => (
            format!(
                "{}<p class=\"note\">The rest of the report: <a href=\"report.html\">report.html</a>.</p>{timing}",
                &body[..header_len]
            ),
            "timings",
        ),
    };
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>{} — tubemorph {title}</title><style>{CSS}</style></head><body data-png-prefix=\"{}\" data-refused=\"{}\">{body}<footer>Written by tubemorph from report.json.</footer><script>{JS}</script></body></html>\n",
        esc(scene),
        esc(&png_prefix),
        refused_attr.join(" "),
    )
}

/// The shape-space panel: MDS scatter, distance from the start, drawings.
fn shape_panel(
    ss: &Value,
    frames: &[Value],
    keyframes: &[usize],
    n: usize,
    centerlines: Option<&[Vec<Point3<f64>>]>,
    mark: &dyn Fn(&Value) -> &'static str,
) -> String {
    let mut s = String::from("<section id=\"shape-space\"><h2>Shape space</h2>");
    let path_length = ss["path_length"].as_f64().unwrap_or(f64::NAN);
    let from_start: Vec<f64> = ss["from_start"]
        .as_array()
        .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
        .unwrap_or_default();
    let end = from_start.last().copied().unwrap_or(f64::NAN);
    let _ = write!(
        s,
        "<p class=\"note\">Each frame's target centerline as a point: the rotation-aligned SRVF (elastic) distance between every pair of frames, in radians on the sphere of unit-length curves, laid out in 2D by classical MDS. Path length (the sum of consecutive distances) <b id=\"path-length\">{}</b>; the last frame is {} from the first{}.</p>",
        num(path_length),
        num(end),
        if end.is_finite() && path_length > 0.0 {
            format!(" ({} of the path length; 1 when the frames walk one geodesic)", num(end / path_length))
        } else {
            String::new()
        }
    );
    let emb: Vec<[f64; 2]> = ss["embedding"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|p| {
                    [
                        p[0].as_f64().unwrap_or(f64::NAN),
                        p[1].as_f64().unwrap_or(f64::NAN),
                    ]
                })
                .collect()
        })
        .unwrap_or_default();
    // Scatter with equal axes.
    let (sw, sh, m) = (520.0, 360.0, 28.0);
    let fin = emb.iter().filter(|p| p[0].is_finite() && p[1].is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in fin {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-9);
    let scale = ((sw - 2.0 * m) / span).min((sh - 2.0 * m) / span);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let px = |p: &[f64; 2]| {
        (
            sw / 2.0 + (p[0] - cx) * scale,
            sh / 2.0 - (p[1] - cy) * scale,
        )
    };
    let _ = write!(
        s,
        r#"<svg class="plot" id="plot-shape" viewBox="0 0 {sw} {sh}" width="{sw}" height="{sh}" role="img"><rect class="frame-bg" x="0" y="0" width="{sw}" height="{sh}"/>"#
    );
    let line: Vec<String> = emb
        .iter()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .map(|p| {
            let (a, b) = px(p);
            format!("{},{}", c(a), c(b))
        })
        .collect();
    let _ = write!(
        s,
        r##"<polyline class="line shape" fill="none" stroke="#999" points="{}"/>"##,
        line.join(" ")
    );
    let labelled = |k: usize| k == 1 || k == n || keyframes.contains(&k);
    for (i, (f, p)) in frames.iter().zip(&emb).enumerate() {
        let k = f["frame"].as_u64().unwrap_or(0) as usize;
        let (a, b) = px(p);
        let t = (i as f64) / ((frames.len().max(2) - 1) as f64);
        let colour = format!(
            "rgb({},{},{})",
            (40.0 + 200.0 * t) as u8,
            (90.0 + 40.0 * (1.0 - t)) as u8,
            (220.0 - 180.0 * t) as u8
        );
        let _ = write!(
            s,
            r#"<circle class="pt shape{}{}" data-frame="{k}" cx="{}" cy="{}" r="4" fill="{colour}"><title>frame {k}: {} from the start</title></circle>"#,
            if mark(f).is_empty() { "" } else { " " },
            mark(f),
            c(a),
            c(b),
            num(from_start.get(i).copied().unwrap_or(f64::NAN)),
        );
        if labelled(k) {
            let _ = write!(
                s,
                r#"<text class="label" data-frame="{k}" x="{}" y="{}">{}</text>"#,
                c(a + 6.0),
                c(b - 6.0),
                if k == 1 {
                    "1 start".to_owned()
                } else if k == n {
                    format!("{k} end")
                } else {
                    k.to_string()
                }
            );
        }
    }
    s.push_str("</svg>");
    let pts: Vec<Pt> = frames
        .iter()
        .zip(&from_start)
        .map(|(f, &d)| {
            let k = f["frame"].as_u64().unwrap_or(0) as usize;
            Pt {
                frame: k,
                y: d,
                class: mark(f),
                title: format!("frame {k}: {} from frame 1", num(d)),
            }
        })
        .collect();
    s.push_str("<h3>Distance from the start</h3>");
    s.push_str(&frame_plot(
        "plot-shape-dist",
        n,
        &[Series {
            class: "shape-dist".into(),
            label: "distance from frame 1".into(),
            color: "#805ad5",
            points: pts,
            attrs: String::new(),
        }],
        &[],
        keyframes,
        None,
    ));
    if let Some(curves) = centerlines.filter(|c| !c.is_empty()) {
        s.push_str("<h3>Centerlines</h3><div class=\"strip\">");
        let (u, v) = drawing_plane(curves);
        let steps = curves.len().min(12);
        let mut picks: Vec<usize> = (0..steps)
            .map(|i| {
                if steps <= 1 {
                    0
                } else {
                    i * (curves.len() - 1) / (steps - 1)
                }
            })
            .collect();
        picks.dedup();
        for i in picks {
            let curve = &curves[i];
            let k = frames
                .get(i)
                .and_then(|f| f["frame"].as_u64())
                .unwrap_or(i as u64 + 1);
            let pts: Vec<(f64, f64)> = curve
                .iter()
                .map(|p| (p.coords.dot(&u), -p.coords.dot(&v)))
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .collect();
            let (mut a0, mut a1, mut b0, mut b1) = (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            );
            for &(a, b) in &pts {
                a0 = a0.min(a);
                a1 = a1.max(a);
                b0 = b0.min(b);
                b1 = b1.max(b);
            }
            let span = (a1 - a0).max(b1 - b0).max(1e-12);
            let sc = 80.0 / span;
            let (ca, cb) = (0.5 * (a0 + a1), 0.5 * (b0 + b1));
            let d: Vec<String> = pts
                .iter()
                .map(|&(a, b)| format!("{},{}", c(50.0 + (a - ca) * sc), c(50.0 + (b - cb) * sc)))
                .collect();
            let _ = write!(
                s,
                r##"<figure class="curve" data-frame="{k}"><svg viewBox="0 0 100 100" width="100" height="100"><polyline fill="none" stroke="#2d3748" stroke-width="1.6" points="{}"/></svg><figcaption>{k}</figcaption></figure>"##,
                d.join(" ")
            );
        }
        s.push_str("</div><p class=\"note\">Drawn in the plane that holds most of all frames' curves, each scaled to fit; the polylines are in centerlines.json.</p>");
    }
    s.push_str("</section>");
    s
}

/// A table of named numbers with proportional bars.
fn bars(caption: &str, v: &Value, id: &str) -> String {
    let Some(m) = v.as_object() else {
        return String::new();
    };
    let items: Vec<(&String, f64)> = m
        .iter()
        .filter_map(|(k, x)| x.as_f64().filter(|x| x.is_finite()).map(|x| (k, x)))
        .collect();
    if items.is_empty() {
        return String::new();
    }
    let max = items.iter().map(|x| x.1).fold(0.0, f64::max).max(1e-9);
    let mut s = format!(
        "<table class=\"bars\" id=\"{id}\"><caption>{}</caption>",
        esc(caption)
    );
    for (k, x) in items {
        let _ = write!(
            s,
            r#"<tr><th>{}</th><td class="num">{}</td><td class="bar"><i style="width:{:.1}%"></i></td></tr>"#,
            esc(&k.replace('_', " ")),
            num(x),
            100.0 * x.max(0.0) / max
        );
    }
    s.push_str("</table>");
    s
}

/// `1-3, 7, 9-10` from increasing frame numbers.
pub fn ranges(frames: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < frames.len() {
        let mut j = i;
        while j + 1 < frames.len() && frames[j + 1] == frames[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            frames[i].to_string()
        } else {
            format!("{}-{}", frames[i], frames[j])
        });
        i = j + 1;
    }
    parts.join(", ")
}

/// An id-safe version of a track name.
fn slug(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect()
}

pub(crate) const CSS: &str = r#"
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",sans-serif;margin:0 auto;max-width:800px;padding:12px 18px;color:#1a202c;background:#fff}
h1{font-size:22px;margin:6px 0}h2{font-size:17px;margin:22px 0 6px;border-bottom:1px solid #e2e8f0}h3{font-size:14px;margin:12px 0 2px}
.meta,.note{color:#4a5568;margin:4px 0}.verdict{padding:6px 10px;border-radius:4px;font-weight:600}
.verdict.ok{background:#e6fffa;color:#234e52}.verdict.warn{background:#fffaf0;color:#7b341e}.verdict.bad{background:#fff5f5;color:#822727}
svg.plot{display:block;max-width:100%;height:auto}.frame-bg{fill:#fafafa;stroke:#cbd5e0}
.grid{stroke:#e2e8f0}.key{stroke:#b2c5dd;stroke-dasharray:2 3}.tick,.axis,.hlabel,.label{font-size:11px;fill:#4a5568}
.label{fill:#1a202c;font-weight:600}.threshold{stroke:#c53030;stroke-width:1.5;stroke-dasharray:6 3}.ref{stroke:#a0aec0;stroke-dasharray:3 3}
.line{stroke-width:1.4;opacity:.7}.pt{cursor:pointer;stroke:#fff;stroke-width:.8}
.pt.flagged{fill:#dd6b20;stroke:#7b341e;stroke-width:1.5}.pt.refused{fill:#e53e3e;stroke:#742a2a;stroke-width:1.8}
.pt.selected{stroke:#000;stroke-width:2.5}
.legend span{margin-right:14px;font-size:12px}.legend i{display:inline-block;width:10px;height:10px;margin-right:4px;border-radius:2px}
.sheet{max-width:100%;display:block;border:1px solid #cbd5e0}
.chips{display:flex;flex-wrap:wrap;gap:3px;margin:8px 0}.chip{font:11px monospace;padding:1px 5px;border:1px solid #cbd5e0;background:#f7fafc;border-radius:3px;cursor:pointer}
.chip.refused{background:#fed7d7;border-color:#e53e3e}.chip.flagged{background:#feebc8;border-color:#dd6b20}.chip.selected{background:#2b6cb0;color:#fff}
#viewer{margin:6px 0}#viewer img{max-width:100%;display:none;border:1px solid #cbd5e0}#viewer figcaption{color:#4a5568}
table{border-collapse:collapse;margin:8px 0}caption{text-align:left;font-weight:600;padding:2px 0}th,td{padding:1px 8px 1px 0;text-align:left;font-weight:normal}
td.num{text-align:right;font-variant-numeric:tabular-nums}td.bar{width:260px}td.bar i{display:block;height:9px;background:#90cdf4}
.strip{display:flex;flex-wrap:wrap;gap:4px}.curve{margin:0;text-align:center;font-size:11px;color:#4a5568;border:1px solid #e2e8f0;cursor:pointer}
footer{margin:24px 0 8px;color:#a0aec0;font-size:12px}
"#;

/// Clicking anything with `data-frame` shows that frame's PNG in the viewer.
const JS: &str = r#"
(function(){
var prefix=document.body.getAttribute('data-png-prefix');
var refused=(document.body.getAttribute('data-refused')||'').split(' ').filter(Boolean);
var img=document.getElementById('viewer-img'),cap=document.getElementById('viewer-cap');
function pad(k){var s=String(k);while(s.length<4){s='0'+s;}return s;}
function show(k){
  document.querySelectorAll('.selected').forEach(function(e){e.classList.remove('selected');});
  document.querySelectorAll('[data-frame="'+k+'"]').forEach(function(e){e.classList.add('selected');});
  if(refused.indexOf(String(k))>=0){img.style.display='none';img.removeAttribute('src');cap.textContent='Frame '+k+' was refused: it would fold, so no files were written for it.';return;}
  if(!prefix){img.style.display='none';cap.textContent='Frame '+k+': rendered without PNG previews.';return;}
  var src=prefix+pad(k)+'.png';img.src=src;img.style.display='block';cap.textContent='Frame '+k+' ('+src+')';
}
document.addEventListener('click',function(ev){
  var t=ev.target;
  if(t&&t.id==='sheet'){
    var cols=+t.getAttribute('data-columns'),count=+t.getAttribute('data-thumbnails'),every=+t.getAttribute('data-every')||1;
    if(cols>0&&count>0){var rows=Math.ceil(count/cols),r=t.getBoundingClientRect();
      var i=Math.floor((ev.clientY-r.top)/r.height*rows)*cols+Math.floor((ev.clientX-r.left)/r.width*cols);
      if(i>=0&&i<count){show(String(1+i*every));}}
    return;
  }while(t&&t.getAttribute&&!t.getAttribute('data-frame')){t=t.parentNode;}
  if(t&&t.getAttribute){show(t.getAttribute('data-frame'));}
});
})();
"#;

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn frame(k: usize, worst: f64, refused: bool) -> Value {
        json!({
            "frame": k, "target": {"Arc": {"radius": 10.0 / k as f64}}, "twist_degrees": 0.0,
            "stretch": 1.0, "rcc": if worst >= 1.0 { "violated" } else { "ok" },
            "worst_rcc": worst, "worst_rcc_at": 1.5, "refused": refused,
            "new_self_intersecting_faces": 0,
            "timings_ms": {"deform": 1.0, "render": 0.0, "write": 0.5, "self_intersection_audit": 0.2}
        })
    }

    /// `data-frame` of every circle whose classes include all of `classes`.
    fn points<'a>(html: &'a str, classes: &[&str]) -> Vec<&'a str> {
        html.split("<circle class=\"")
            .skip(1)
            .filter(|c| {
                let cls: Vec<&str> = c[..c.find('"').unwrap()].split(' ').collect();
                classes.iter().all(|k| cls.contains(k))
            })
            .map(|c| {
                let at = c.find("data-frame=\"").unwrap() + 12;
                &c[at..at + c[at..].find('"').unwrap()]
            })
            .collect()
    }

    #[test]
    fn one_point_per_frame_and_refused_marked() {
        let report = json!({
            "scene": "a<b", "frame_count": 4, "refused_frames": [3, 4], "flagged_frames": [],
            "frames": [frame(1, 0.1, false), frame(2, 0.5, false), frame(3, 30.0, true), frame(4, 2.0, true)],
            "timings_ms": {"rig": 3.0}, "rig": {"timings_ms": {"skeleton": 1.0}},
            "skeleton": {"sections": 10, "centerline_length": 8.0},
            "shape_space": {"path_length": 1.0, "from_start": [0.0, 0.2, 0.5, 1.0],
                            "embedding": [[0.0, 0.0], [0.1, 0.0], [0.3, 0.1], [0.5, 0.0]]},
        });
        let html = report_html(&report, None, true);
        for class in ["margin", "worst-at", "faces", "shape", "shape-dist"] {
            assert_eq!(points(&html, &[class]).len(), 4, "{class}");
            assert_eq!(points(&html, &[class, "refused"]), ["3", "4"], "{class}");
        }
        assert_eq!(points(&html, &["param"]).len(), 4); // the radius varies
        assert!(html.contains("a&lt;b") && !html.contains("a<b"));
        assert!(!html.contains("http"));
        // Frame 3 (margin −29) is clipped to the bottom edge, frame 4 (−1) is not.
        assert_eq!(html.matches(" clipped\"").count(), 1);
    }

    #[test]
    fn long_sequences_are_thinned_but_keep_refused_frames() {
        let n = 3 * MAX_PLOTTED_FRAMES + 7;
        let frames: Vec<Value> = (1..=n)
            .map(|k| frame(k, if k == 7 { 30.0 } else { 0.1 }, k == 7))
            .collect();
        let report =
            json!({"scene": "long", "frame_count": n, "refused_frames": [7], "frames": frames});
        let html = report_html(&report, None, true);
        let pts = points(&html, &["margin"]);
        assert!(pts.len() <= MAX_PLOTTED_FRAMES + 2, "{}", pts.len());
        assert!(
            pts.contains(&"7") && pts.contains(&"1") && pts.last() == Some(&n.to_string().as_str())
        );
        assert_eq!(points(&html, &["margin", "refused"]), ["7"]);
        assert!(html.len() < 40_000_000, "{}", html.len());
    }

    #[test]
    fn bad_reports_do_not_panic() {
        for r in [
            json!(null),
            json!({}),
            json!({"frames": [1, "x", null]}),
            json!({"frames": [{"frame": 1}], "shape_space": {"embedding": [[null]]}}),
        ] {
            let html = report_html(&r, Some(&[vec![], vec![Point3::origin()]]), false);
            assert!(html.starts_with("<!DOCTYPE html>"));
        }
    }

    #[test]
    fn helpers() {
        assert_eq!(ranges(&[1, 2, 3, 7, 9, 10]), "1-3, 7, 9-10");
        assert_eq!(num(0.12345), "0.1235");
        assert_eq!(num(1234.0), "1234");
        assert_eq!(
            ticks(0.0, 1.0),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        assert_eq!(ticks(-3.0, 7.0), vec![-2.0, 0.0, 2.0, 4.0, 6.0]);
    }
}
