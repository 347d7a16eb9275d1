//! `check.html`: `tubemorph check DIR --against GOLDEN` as a page (issue 16).
//!
//! In: one [`CheckFrame`] per compared frame (deviations, PSNR, the
//! problems that make it regress), the worst frames' images
//! ([`CheckImages`], PNG bytes, embedded as data URIs so the page does not
//! depend on where the two folders are) and a one-line description of the
//! settings. Out: one self-contained HTML document (inline SVG and CSS, no
//! script, nothing fetched): the verdict, the per-frame maximum and RMS
//! vertex deviation with the limit line, PSNR and differing pixels, and the
//! worst frames side by side (golden, checked, difference).
//!
//! Every plotted point is `<circle class="pt SERIES [regressed]"
//! data-frame="k">` (`SERIES` = `maxdev`, `rmsdev`, `psnr`, `diffpx`), one
//! per frame that has the value.

use super::report_html::{esc, frame_plot, num, ranges, HLine, Pt, Series, CSS};
use base64::Engine as _;
use std::fmt::Write as _;

/// One compared frame.
#[derive(Clone, Debug, Default)]
pub struct CheckFrame {
    pub frame: usize,
    /// Largest and RMS distance between corresponding vertices.
    pub max_dev: Option<f64>,
    pub rms_dev: Option<f64>,
    /// The deviation allowed (tolerance × the golden frame's diagonal).
    pub limit: Option<f64>,
    /// dB; infinite for identical images.
    pub psnr: Option<f64>,
    /// Fraction of pixels that differ by more than the pixel tolerance.
    pub diff_pixels: Option<f64>,
    /// Why it regressed (empty: it passed).
    pub problems: Vec<String>,
}

/// The images of one of the worst frames, as PNG files.
#[derive(Clone, Debug)]
pub struct CheckImages {
    pub frame: usize,
    pub golden: Vec<u8>,
    pub actual: Vec<u8>,
    /// |actual − golden| per channel, amplified.
    pub diff: Vec<u8>,
}

fn data_uri(png: &[u8]) -> String {
    format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(png)
    )
}

/// The page (see the module docs). `dir`, `against`: the two folders, for
/// the title; `settings`: the tolerances in words.
pub fn check_html(
    dir: &str,
    against: &str,
    settings: &str,
    frames: &[CheckFrame],
    worst: &[CheckImages],
) -> String {
    let n = frames.iter().map(|f| f.frame).max().unwrap_or(1).max(1);
    let bad: Vec<usize> = frames
        .iter()
        .filter(|f| !f.problems.is_empty())
        .map(|f| f.frame)
        .collect();
    let mark = |f: &CheckFrame| {
        if f.problems.is_empty() {
            ""
        } else {
            "regressed"
        }
    };
    let status = |f: &CheckFrame| {
        if f.problems.is_empty() {
            String::new()
        } else {
            format!(" — REGRESSED: {}", f.problems.join("; "))
        }
    };
    let mut body = String::new();
    let verdict = if bad.is_empty() {
        format!(
            "<p class=\"verdict ok\">ok: all {} frames match.</p>",
            frames.len()
        )
    } else {
        format!(
            "<p class=\"verdict bad\" id=\"verdict\">{} of {} frames regressed: {}.</p>",
            bad.len(),
            frames.len(),
            ranges(&bad)
        )
    };
    let _ = write!(
        body,
        "<header><h1>check</h1><p class=\"meta\">{} against {}<br>{}</p>{verdict}</header>",
        esc(dir),
        esc(against),
        esc(settings)
    );
    let series = |class: &str,
                  label: &str,
                  color: &'static str,
                  value: &dyn Fn(&CheckFrame) -> Option<f64>,
                  unit: &str| Series {
        class: class.into(),
        label: label.into(),
        color,
        points: frames
            .iter()
            .filter_map(|f| {
                value(f).map(|y| Pt {
                    frame: f.frame,
                    y,
                    class: mark(f),
                    title: format!("frame {}: {label} {}{unit}{}", f.frame, num(y), status(f)),
                })
            })
            .collect(),
        attrs: String::new(),
    };
    let geometry = frames.iter().any(|f| f.max_dev.is_some());
    if geometry {
        body.push_str("<section><h2>Vertex deviation</h2><p class=\"note\">Largest and RMS distance between corresponding vertices; red: regressed.</p>");
        let limit = frames
            .iter()
            .filter_map(|f| f.limit)
            .fold(f64::NAN, f64::max);
        let hl: Vec<HLine> = if limit.is_finite() {
            vec![HLine {
                y: limit,
                label: format!("limit {}", num(limit)),
                class: "threshold",
            }]
        } else {
            Vec::new()
        };
        body.push_str(&frame_plot(
            "plot-maxdev",
            n,
            &[
                series("maxdev", "max deviation", "#c53030", &|f| f.max_dev, ""),
                series("rmsdev", "RMS deviation", "#2b6cb0", &|f| f.rms_dev, ""),
            ],
            &hl,
            &[],
            None,
        ));
        body.push_str("</section>");
    }
    if frames.iter().any(|f| f.psnr.is_some()) {
        body.push_str("<section><h2>Images</h2><p class=\"note\">PSNR over RGBA (identical images are drawn at 100 dB) and the share of differing pixels.</p>");
        body.push_str("<h3>PSNR, dB</h3>");
        body.push_str(&frame_plot(
            "plot-psnr",
            n,
            &[series(
                "psnr",
                "PSNR",
                "#2f855a",
                &|f| {
                    f.psnr
                        .map(|p| if p.is_finite() { p.min(100.0) } else { 100.0 })
                },
                " dB",
            )],
            &[],
            &[],
            None,
        ));
        body.push_str("<h3>Differing pixels, %</h3>");
        body.push_str(&frame_plot(
            "plot-diffpx",
            n,
            &[series(
                "diffpx",
                "differing pixels %",
                "#b7791f",
                &|f| f.diff_pixels.map(|x| 100.0 * x),
                " %",
            )],
            &[],
            &[],
            None,
        ));
        body.push_str("</section>");
    }
    body.push_str("<section><h2>Worst frames</h2>");
    if worst.is_empty() {
        body.push_str("<p class=\"note\">No images to show.</p>");
    }
    for w in worst {
        let f = frames.iter().find(|f| f.frame == w.frame);
        let _ = write!(
            body,
            "<div class=\"worst {}\" data-frame=\"{}\"><h3>frame {}{}</h3><div class=\"trio\"><figure><img src=\"{}\" alt=\"golden\"><figcaption>golden</figcaption></figure><figure><img src=\"{}\" alt=\"checked\"><figcaption>checked</figcaption></figure><figure><img src=\"{}\" alt=\"difference\"><figcaption>difference ×4</figcaption></figure></div></div>",
            f.map_or("", mark),
            w.frame,
            w.frame,
            esc(&f.map(status).unwrap_or_default()),
            data_uri(&w.golden),
            data_uri(&w.actual),
            data_uri(&w.diff),
        );
    }
    body.push_str("</section>");
    body.push_str("<section><h2>Frames</h2><table class=\"kv\"><tr><th>frame</th><th>max dev</th><th>RMS dev</th><th>PSNR dB</th><th>diff px %</th><th>status</th></tr>");
    let o = |v: Option<f64>| v.map_or_else(|| "–".into(), num);
    for f in frames {
        let _ = write!(
            body,
            "<tr class=\"{}\" data-frame=\"{}\"><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            mark(f),
            f.frame,
            f.frame,
            o(f.max_dev),
            o(f.rms_dev),
            f.psnr.map_or_else(|| "–".into(), |p| if p.is_finite() { num(p) } else { "inf".into() }),
            o(f.diff_pixels.map(|x| 100.0 * x)),
            if f.problems.is_empty() { "ok".to_owned() } else { esc(&f.problems.join("; ")) }
        );
    }
    body.push_str("</table></section>");
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>tubemorph check</title><style>{CSS}.trio{{display:flex;gap:6px}}.trio figure{{margin:0;flex:1}}.trio img{{width:100%;border:1px solid #cbd5e0}}tr.regressed td{{background:#fff5f5}}.pt.regressed{{fill:#e53e3e;stroke:#742a2a;stroke-width:1.8}}.worst.regressed h3{{color:#822727}}</style></head><body>{body}<footer>Written by tubemorph check.</footer></body></html>\n"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regressed_frames_are_marked() {
        let frames: Vec<CheckFrame> = (1..=5)
            .map(|k| CheckFrame {
                frame: k,
                max_dev: Some(if k == 2 { 0.5 } else { 0.0 }),
                rms_dev: Some(0.0),
                limit: Some(1e-5),
                psnr: Some(f64::INFINITY),
                diff_pixels: Some(0.0),
                problems: if k == 2 {
                    vec!["vertex deviation <big>".into()]
                } else {
                    vec![]
                },
            })
            .collect();
        let html = check_html("a", "b", "tol", &frames, &[]);
        assert_eq!(html.matches("<circle class=\"pt maxdev").count(), 5);
        assert_eq!(
            html.matches("<circle class=\"pt maxdev regressed\" data-frame=\"2\"")
                .count(),
            1
        );
        assert_eq!(html.matches("regressed\" data-frame").count(), 5); // maxdev, rmsdev, psnr, diffpx, row
        assert!(!html.contains("<big>") && !html.contains("http"));
        assert!(check_html("", "", "", &[], &[]).contains("all 0 frames"));
    }
}
