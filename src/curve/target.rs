//! Target curves: the parametric shapes a tube's centerline is bent onto.
//!
//! A [`Target`] is written as a RON value (`Line()`, `Arc(radius: 4.0)`,
//! `Helix(radius: 2.0, pitch: 3.0)`, `Sine(amplitude: 1.0, wavelength: 6.0)`,
//! `Spline(points: [(0,0,0), (1,2,0), …])`, `Polyline(file: "c.txt")`,
//! `Source`, `Geodesic(from: Source, to: Helix(radius: 3.0, pitch: 4.0), t: 0.5)`).
//! Each curve is defined in a canonical space — it starts at the
//! origin heading along +x and first bends toward +y (a helix winds about an
//! axis parallel to +z's image, a sine oscillates in the xy plane) — and is
//! sampled uniformly in arc length to the requested length. [`place`] then
//! moves it rigidly so that its start point and start frame coincide with the
//! source's first cross section.
//!
//! A `Geodesic` is sampled from its two ends: each is sampled canonically
//! and turned so that its start frame is exactly (+x, +y), the path at `t`
//! is computed by [`super::geodesic`] (SRVF, respaced to the ends' spacing,
//! or Bishop curvatures), and the result is scaled to the ends' polyline
//! lengths interpolated, (1 − t) Lₐ + t L_b: the requested length up to
//! the ends' chord sampling error, and exactly the ends at t = 0 and 1.
//! Its canonical start normal is the ends' start frames interpolated along
//! the path (+y, turned by the path's rotation of `to` raised to the power
//! `t`), so that `t = 0` places exactly like `from` and `t = 1` exactly like
//! `to`. A `Source` end needs the source centerline in canonical space:
//! [`canonical_from_world`] builds it, and [`ResolvedTarget::canonical`]
//! takes it as an argument.

use super::geodesic;
use super::polyline;
use nalgebra::{Matrix3, Point3, UnitQuaternion, Vector3};
use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

/// A target curve, as written on the command line or in a scene.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub enum Target {
    /// A straight line.
    Line(),
    /// A circular arc of the given radius (wraps past a full circle if the tube is longer).
    Arc { radius: f64 },
    /// A right-handed helix (left-handed for negative pitch); `pitch` is the rise per turn.
    Helix { radius: f64, pitch: f64 },
    /// A planar sine y = amplitude · sin(2π x / wavelength).
    Sine { amplitude: f64, wavelength: f64 },
    /// A centripetal Catmull–Rom spline through the points, scaled to the target length.
    Spline { points: Vec<(f64, f64, f64)> },
    /// A polyline read from a text file (one `x y z` per line, `#` comments), scaled to the target length.
    Polyline { file: PathBuf },
    /// The source's own (modified) centerline: with no twist, the identity.
    Source,
    /// The curve a fraction `t ∈ [0, 1]` of the way from `from` to `to` along
    /// a shape-space geodesic (see [`super::geodesic`]); both ends are any
    /// target, `Source` included. `method` defaults to `Srvf`; `align`
    /// (default true) first turns `to` to best match `from` (SRVF: the best
    /// rotation; Bishop: the best start-normal phase).
    Geodesic {
        from: Box<Target>,
        to: Box<Target>,
        t: f64,
        #[serde(default)]
        method: GeodesicMethod,
        #[serde(default = "default_align")]
        align: bool,
    },
}

/// How a [`Target::Geodesic`] interpolates its two curves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
pub enum GeodesicMethod {
    /// Great circle between the square-root velocity functions (the elastic
    /// shape space of Srivastava et al. 2011): rotation invariant with
    /// `align`; keeps the total length, respaced to uniform samples.
    #[default]
    Srvf,
    /// Linear interpolation of the Bishop (rotation minimizing) curvatures
    /// k₁, k₂ along arc length: keeps arc length exactly, and never bends
    /// tighter than the tighter end at any arc length.
    Bishop,
}

fn default_align() -> bool {
    true
}

/// Canonical samples of a target: `#N` points starting at the origin, and
/// the canonical reference normal at the start (the direction the curve
/// first bends toward, or any perpendicular for a straight start).
#[derive(Clone, Debug)]
pub struct CanonicalCurve {
    pub points: Vec<Point3<f64>>,
    pub start_normal: Vector3<f64>,
}

impl Target {
    /// Parse a RON value such as `Helix(radius: 2.0, pitch: 3.0)`; the bare names `Line` and `Source()` are accepted too.
    ///
    /// # Errors
    /// A message repeating the input and what RON found wrong.
    pub fn parse(text: &str) -> Result<Target, String> {
        let trimmed = text.trim();
        let normalized = match trimmed {
            "Line" => "Line()",
            "Source()" => "Source",
            other => other,
        };
        let target: Target = ron::from_str(normalized).map_err(|e| {
            format!(
                "error parsing target '{}': {} at column {} (expected e.g. Line(), Arc(radius: 4.0), Helix(radius: 2.0, pitch: 3.0), Sine(amplitude: 1.0, wavelength: 6.0), Spline(points: [(0,0,0), (1,1,0), (2,0,0)]), Polyline(file: \"curve.txt\"), Source, Geodesic(from: Source, to: Line(), t: 0.5))",
                crate::util::text::excerpt(text, 80),
                crate::util::text::excerpt(&e.code.to_string(), 120),
                e.span.start.col
            )
        })?;
        target.validate()?;
        Ok(target)
    }

    /// Check the parameters: finite, radii and wavelengths positive, enough spline points.
    ///
    /// # Errors
    /// A message naming the parameter.
    pub fn validate(&self) -> Result<(), String> {
        // Beyond ±1e12 (or below 1e-12 for a size) the sampled curves lose
        // all precision (a sine of amplitude 1e300 overflows).
        const MAX: f64 = 1e12;
        let num = crate::limits::num;
        let finite = |name: &str, v: f64| {
            if v.is_finite() && v.abs() <= MAX {
                Ok(())
            } else {
                Err(format!(
                    "target parameter {name} must be a finite number within ±1e12, got {}",
                    num(v)
                ))
            }
        };
        let positive = |name: &str, v: f64| {
            finite(name, v)?;
            if v >= 1e-12 {
                Ok(())
            } else {
                Err(format!(
                    "target parameter {name} must be at least 1e-12, got {}",
                    num(v)
                ))
            }
        };
        match self {
            Target::Line() | Target::Source | Target::Polyline { .. } => Ok(()),
            Target::Geodesic { from, to, t, .. } => {
                from.validate()
                    .map_err(|e| format!("Geodesic 'from': {e}"))?;
                to.validate().map_err(|e| format!("Geodesic 'to': {e}"))?;
                if (0.0..=1.0).contains(t) {
                    Ok(())
                } else {
                    Err(format!(
                        "Geodesic parameter t must be a number in [0, 1] (0 is 'from', 1 is 'to'), got {t}"
                    ))
                }
            }
            Target::Arc { radius } => positive("radius", *radius),
            Target::Helix { radius, pitch } => {
                positive("radius", *radius)?;
                finite("pitch", *pitch)
            }
            Target::Sine {
                amplitude,
                wavelength,
            } => {
                finite("amplitude", *amplitude)?;
                positive("wavelength", *wavelength)
            }
            Target::Spline { points } => {
                if points.len() < 2 {
                    return Err(format!(
                        "Spline needs at least 2 points, got {}",
                        points.len()
                    ));
                }
                for (i, p) in points.iter().enumerate() {
                    if ![p.0, p.1, p.2]
                        .iter()
                        .all(|c| c.is_finite() && c.abs() <= MAX)
                    {
                        return Err(format!("Spline point {i} must be finite, within ±1e12"));
                    }
                }
                Ok(())
            }
        }
    }

    /// Resolve a `Polyline(file)` relative to `base_dir` and read it into a `Spline`-like point list.
    /// Other targets are returned unchanged. The file must lie in
    /// `base_dir`'s folder tree (see [`crate::sandbox`]).
    ///
    /// # Errors
    /// The file could not be read or has a malformed line (named with its line number).
    pub fn load_files(&self, base_dir: &Path) -> Result<ResolvedTarget, String> {
        self.load_files_in(base_dir, &crate::sandbox::Sandbox::new())
    }

    /// [`Target::load_files`] through `sandbox`, which may allow more folders.
    ///
    /// # Errors
    /// As [`Target::load_files`], and a file outside the sandbox.
    pub fn load_files_in(
        &self,
        base_dir: &Path,
        sandbox: &crate::sandbox::Sandbox,
    ) -> Result<ResolvedTarget, String> {
        match self {
            Target::Polyline { file } => {
                let path = sandbox.resolve(base_dir, file).map_err(|e| e.to_string())?;
                let points = read_polyline_file_in(&path, sandbox)?;
                if points.len() < 2 {
                    return Err(format!(
                        "{}: a polyline needs at least 2 points, found {}",
                        crate::util::text::printable(&path.display().to_string()),
                        points.len()
                    ));
                }
                Ok(ResolvedTarget::Points {
                    points,
                    smooth: false,
                })
            }
            Target::Spline { points } => Ok(ResolvedTarget::Points {
                points: points.iter().map(|p| Point3::new(p.0, p.1, p.2)).collect(),
                smooth: true,
            }),
            Target::Source => Ok(ResolvedTarget::Source),
            Target::Geodesic {
                from,
                to,
                t,
                method,
                align,
            } => Ok(ResolvedTarget::Geodesic {
                from: Box::new(from.load_files_in(base_dir, sandbox)?),
                to: Box::new(to.load_files_in(base_dir, sandbox)?),
                t: *t,
                method: *method,
                align: *align,
            }),
            other => Ok(ResolvedTarget::Analytic(other.clone())),
        }
    }
}

/// A target with its files read: ready to sample.
#[derive(Clone, Debug, PartialEq)]
pub enum ResolvedTarget {
    /// Line, Arc, Helix or Sine.
    Analytic(Target),
    /// Spline (`smooth`) or Polyline through points in canonical space.
    Points {
        points: Vec<Point3<f64>>,
        smooth: bool,
    },
    /// The source centerline.
    Source,
    /// A shape-space geodesic between two resolved targets.
    Geodesic {
        from: Box<ResolvedTarget>,
        to: Box<ResolvedTarget>,
        t: f64,
        method: GeodesicMethod,
        align: bool,
    },
}

impl ResolvedTarget {
    /// Whether sampling needs the source centerline (`Source`, or a `Geodesic` with a `Source` end).
    pub fn uses_source(&self) -> bool {
        match self {
            ResolvedTarget::Source => true,
            ResolvedTarget::Geodesic { from, to, .. } => from.uses_source() || to.uses_source(),
            _ => false,
        }
    }

    /// Canonical samples: `n ≥ 2` points uniformly spaced in arc length over `length`
    /// (for a `Geodesic` by SRVF, spaced like its ends: uniformly when they are).
    ///
    /// `source` is the source centerline in canonical space (see
    /// [`canonical_from_world`]); `Source` (alone or as a geodesic end)
    /// returns it scaled to `length` (resampled uniformly only if it does
    /// not have `n` points), and `None` without it. `None` also for a curve
    /// of zero length.
    pub fn canonical(
        &self,
        length: f64,
        n: usize,
        source: Option<&CanonicalCurve>,
    ) -> Option<CanonicalCurve> {
        let s_at = |i: usize| length * i as f64 / (n - 1) as f64;
        match self {
            ResolvedTarget::Source => {
                let src = source?;
                let pts = if src.points.len() == n {
                    src.points.clone()
                } else {
                    polyline::resample_uniform(&src.points, n)
                };
                let len = polyline::length(&pts);
                if len.is_nan() || len <= 0.0 {
                    return None;
                }
                Some(CanonicalCurve {
                    points: scaled_about_start(&pts, length / len),
                    start_normal: src.start_normal,
                })
            }
            ResolvedTarget::Geodesic {
                from,
                to,
                t,
                method,
                align,
            } => {
                let a = standardized(&from.canonical(length, n, source)?);
                let b = standardized(&to.canonical(length, n, source)?);
                let (points, to_rotation) = match method {
                    GeodesicMethod::Srvf => {
                        let path = geodesic::srvf_path(&a, &b, *t, *align);
                        (
                            geodesic::respace_between(&path.points, &a, &b, *t),
                            path.to_rotation,
                        )
                    }
                    GeodesicMethod::Bishop => {
                        let path = geodesic::bishop_path(&a, &b, *t, *align);
                        (path.points, path.to_rotation)
                    }
                };
                // The ends' sampled (polyline) lengths, interpolated: exactly
                // `from` at t = 0 and `to` at t = 1 (both `length` up to chord sampling error).
                let want = (1.0 - t) * polyline::length(&a) + t * polyline::length(&b);
                let len = polyline::length(&points);
                if len.is_nan() || len <= 0.0 {
                    return None;
                }
                Some(CanonicalCurve {
                    points: scaled_about_start(&points, want / len),
                    start_normal: UnitQuaternion::from_rotation_matrix(&to_rotation).powf(*t)
                        * Vector3::y(),
                })
            }
            ResolvedTarget::Analytic(Target::Line()) => Some(CanonicalCurve {
                points: (0..n).map(|i| Point3::new(s_at(i), 0.0, 0.0)).collect(),
                start_normal: Vector3::y(),
            }),
            ResolvedTarget::Analytic(Target::Arc { radius }) => {
                let r = *radius;
                Some(CanonicalCurve {
                    points: (0..n)
                        .map(|i| {
                            let a = s_at(i) / r;
                            Point3::new(r * a.sin(), r * (1.0 - a.cos()), 0.0)
                        })
                        .collect(),
                    start_normal: Vector3::y(),
                })
            }
            ResolvedTarget::Analytic(Target::Helix { radius, pitch }) => {
                // Raw helix (R cos a, R sin a, c a) has start tangent (0, R, c)/w and
                // start normal (−1, 0, 0); rotate it so those become +x and +y.
                let (r, c) = (*radius, *pitch / TAU);
                let w = (r * r + c * c).sqrt();
                let t0 = Vector3::new(0.0, r, c) / w;
                let n0 = Vector3::new(-1.0, 0.0, 0.0);
                let b0 = t0.cross(&n0);
                let canonical_from_raw =
                    Matrix3::from_rows(&[t0.transpose(), n0.transpose(), b0.transpose()]);
                Some(CanonicalCurve {
                    points: (0..n)
                        .map(|i| {
                            let a = s_at(i) / w;
                            let raw = Vector3::new(r * a.cos() - r, r * a.sin(), c * a);
                            Point3::from(canonical_from_raw * raw)
                        })
                        .collect(),
                    start_normal: Vector3::y(),
                })
            }
            ResolvedTarget::Analytic(Target::Sine {
                amplitude,
                wavelength,
            }) => {
                let (a, l) = (*amplitude, *wavelength);
                // Dense sampling in x, then uniform in arc length. Arc length ≥ x,
                // so x up to `length` always covers it.
                // At least 64 samples per wavelength (capped), so short wavelengths do not alias.
                let per_wave = (64.0 * length / l).ceil().min(2.0e6) as usize;
                let dense = (n * 16).max(1024).max(per_wave);
                let pts: Vec<Point3<f64>> = (0..=dense)
                    .map(|k| {
                        let x = length * k as f64 / dense as f64;
                        Point3::new(x, a * (TAU * x / l).sin(), 0.0)
                    })
                    .collect();
                let arc = polyline::arc_lengths(&pts);
                let points = (0..n)
                    .map(|i| polyline::point_at(&pts, &arc, s_at(i)))
                    .collect();
                let slope = a * TAU / l;
                let t0 = Vector3::new(1.0, slope, 0.0).normalize();
                Some(CanonicalCurve {
                    points,
                    start_normal: Vector3::z().cross(&t0),
                })
            }
            ResolvedTarget::Points { points, smooth } => {
                let dense = if *smooth && points.len() >= 3 {
                    polyline::catmull_rom(points, (4 * n / points.len()).clamp(8, 64))
                } else {
                    points.clone()
                };
                let raw_len = polyline::length(&dense);
                if raw_len <= 0.0 {
                    return None;
                }
                let scale = length / raw_len;
                let origin = dense[0];
                let scaled: Vec<Point3<f64>> = dense
                    .iter()
                    .map(|p| Point3::from((p - origin) * scale))
                    .collect();
                let pts = polyline::resample_uniform(&scaled, n);
                let t = polyline::tangents(&pts);
                let (k, nrm) = polyline::curvature(&pts);
                let window = (n / 20).max(2).min(n);
                let bend: Vector3<f64> = (0..window).map(|i| nrm[i] * k[i]).sum();
                let bend = bend - t[0] * t[0].dot(&bend);
                let start_normal = if bend.norm() * length > 1e-6 {
                    bend.normalize()
                } else {
                    super::frames::any_perpendicular(&t[0])
                };
                Some(CanonicalCurve {
                    points: pts,
                    start_normal,
                })
            }
            ResolvedTarget::Analytic(
                Target::Spline { .. }
                | Target::Polyline { .. }
                | Target::Source
                | Target::Geodesic { .. },
            ) => None,
        }
    }
}

/// Move canonical points rigidly so the curve starts at `start` with tangent
/// `start_tangent` and bends first toward `reference_normal`.
///
/// The canonical start tangent is the discrete tangent of `curve.points`, so
/// the placed curve's first tangent equals `start_tangent` to rounding.
pub fn place(
    curve: &CanonicalCurve,
    start: Point3<f64>,
    start_tangent: Vector3<f64>,
    reference_normal: Vector3<f64>,
) -> Vec<Point3<f64>> {
    let tc = polyline::tangents(&curve.points)[0];
    let from =
        super::frames::Frame::from_tangent_normal(tc, orthogonal_or_any(&tc, curve.start_normal));
    let to = super::frames::Frame::from_tangent_normal(
        start_tangent,
        orthogonal_or_any(&start_tangent, reference_normal),
    );
    let to_from_canonical = to.matrix() * from.matrix().transpose();
    let origin = curve.points[0];
    curve
        .points
        .iter()
        .map(|p| start + to_from_canonical * (p - origin))
        .collect()
}

/// The inverse of [`place`]: express world `points` (`#N`, e.g. the source
/// centerline) in canonical space, starting at the origin with its start
/// tangent `start_tangent` on +x and `reference_normal` (projected
/// orthogonal to it) on +y. The result's `start_normal` is +y, so `place`
/// with the same `points[0]`, `start_tangent` and `reference_normal` gives
/// `points` back (to rounding when `start_tangent` is the discrete tangent
/// of `points`, as the skeleton's tangents are).
pub fn canonical_from_world(
    points: &[Point3<f64>],
    start_tangent: Vector3<f64>,
    reference_normal: Vector3<f64>,
) -> CanonicalCurve {
    let world_from_canonical = super::frames::Frame::from_tangent_normal(
        start_tangent,
        orthogonal_or_any(&start_tangent, reference_normal),
    )
    .matrix();
    let canonical_from_world = world_from_canonical.transpose();
    let origin = points.first().copied().unwrap_or_else(Point3::origin);
    CanonicalCurve {
        points: points
            .iter()
            .map(|p| Point3::from(canonical_from_world * (p - origin)))
            .collect(),
        start_normal: Vector3::y(),
    }
}

/// Canonical points turned about the origin so that their start frame (discrete
/// start tangent, `start_normal`) is exactly (+x, +y).
fn standardized(curve: &CanonicalCurve) -> Vec<Point3<f64>> {
    let tc = polyline::tangents(&curve.points)[0];
    let frame =
        super::frames::Frame::from_tangent_normal(tc, orthogonal_or_any(&tc, curve.start_normal));
    let canonical_from_curve = frame.matrix().transpose();
    let origin = curve.points[0];
    curve
        .points
        .iter()
        .map(|p| Point3::from(canonical_from_curve * (p - origin)))
        .collect()
}

fn scaled_about_start(points: &[Point3<f64>], scale: f64) -> Vec<Point3<f64>> {
    let origin = points[0];
    points
        .iter()
        .map(|p| Point3::from((p - origin) * scale))
        .collect()
}

fn orthogonal_or_any(t: &Vector3<f64>, n: Vector3<f64>) -> Vector3<f64> {
    let p = n - t * t.dot(&n);
    if p.norm() > 1e-9 {
        p.normalize()
    } else {
        super::frames::any_perpendicular(t)
    }
}

/// Read a polyline text file: one point per line as `x y z` (spaces, tabs or
/// commas), blank lines and `#` comments ignored.
///
/// # Errors
/// The file cannot be read, or a line does not hold three finite numbers.
pub fn read_polyline_file(path: &Path) -> Result<Vec<Point3<f64>>, String> {
    read_polyline_file_in(path, &crate::sandbox::Sandbox::new())
}

/// [`read_polyline_file`], read through `sandbox` (which records the file).
/// Only regular files of at most [`crate::limits::MAX_TEXT_FILE_BYTES`],
/// with at most [`crate::limits::MAX_POLYLINE_POINTS`] points. A bad line
/// is reported by its number and field, never quoted, so that naming an
/// unrelated file does not echo its contents.
///
/// # Errors
/// A message naming the file (and line).
pub fn read_polyline_file_in(
    path: &Path,
    sandbox: &crate::sandbox::Sandbox,
) -> Result<Vec<Point3<f64>>, String> {
    use crate::limits::MAX_TEXT_FILE_BYTES;
    let bytes = sandbox
        .read(path, MAX_TEXT_FILE_BYTES)
        .map_err(|e| e.to_string())?;
    parse_polyline(&String::from_utf8_lossy(&bytes), path)
}

/// Parse polyline text (one `x y z` per line, `,` also separates, `#`
/// comments) read from `path` (for messages), as [`read_polyline_file_in`].
///
/// # Errors
/// A message naming the file and line.
pub fn parse_polyline(text: &str, path: &Path) -> Result<Vec<Point3<f64>>, String> {
    use crate::limits::MAX_POLYLINE_POINTS;
    let shown = crate::util::text::printable(&path.display().to_string());
    let mut points = Vec::new();
    for (lineno, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        let nums: Vec<Option<f64>> = fields.iter().map(|s| s.parse::<f64>().ok()).collect();
        let bad = |what: String| format!("{shown}:{}: {what}", lineno + 1);
        if let Some(k) = nums.iter().position(Option::is_none) {
            return Err(bad(format!(
                "expected three numbers 'x y z'; field {} is not a number",
                k + 1
            )));
        }
        if fields.len() != 3 {
            return Err(bad(format!(
                "expected three numbers 'x y z', found {}",
                fields.len()
            )));
        }
        let v: Vec<f64> = nums.into_iter().flatten().collect();
        if !v.iter().all(|x| x.is_finite()) {
            return Err(bad("a coordinate is not finite".into()));
        }
        if points.len() >= MAX_POLYLINE_POINTS {
            return Err(format!(
                "{shown}: more than {MAX_POLYLINE_POINTS} points, the limit for a polyline"
            ));
        }
        points.push(Point3::new(v[0], v[1], v[2]));
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_contract_examples() {
        assert_eq!(Target::parse("Line()").unwrap(), Target::Line());
        assert_eq!(Target::parse("Line").unwrap(), Target::Line());
        assert_eq!(Target::parse("Source").unwrap(), Target::Source);
        assert_eq!(
            Target::parse("Arc(radius: 4.0)").unwrap(),
            Target::Arc { radius: 4.0 }
        );
        assert_eq!(
            Target::parse("Helix(radius: 2.0, pitch: 3.0)").unwrap(),
            Target::Helix {
                radius: 2.0,
                pitch: 3.0
            }
        );
        assert!(Target::parse("Sine(amplitude: 1.0, wavelength: 6.0)").is_ok());
        assert!(Target::parse("Spline(points: [(0,0,0), (1,1,0), (2,0,0)])").is_ok());
    }

    #[test]
    fn rejects_bad_targets_with_the_input_in_the_message() {
        let e = Target::parse("Helx(radius: 2.0)").unwrap_err();
        assert!(e.contains("Helx"), "{e}");
        assert!(Target::parse("Arc(radius: -1.0)")
            .unwrap_err()
            .contains("radius"));
        assert!(Target::parse("Arc(radius: 1.0, bogus: 2)").is_err());
    }

    #[test]
    fn canonical_curves_are_arc_length_uniform() {
        for t in [
            Target::Line(),
            Target::Arc { radius: 2.0 },
            Target::Helix {
                radius: 1.5,
                pitch: 2.0,
            },
            Target::Sine {
                amplitude: 1.0,
                wavelength: 4.0,
            },
            Target::Spline {
                points: vec![(0.0, 0.0, 0.0), (1.0, 2.0, 0.0), (3.0, 1.0, 1.0)],
            },
        ] {
            let c = t
                .load_files(Path::new("."))
                .unwrap()
                .canonical(10.0, 201, None)
                .unwrap();
            assert_eq!(c.points.len(), 201);
            let total = polyline::length(&c.points);
            assert!((total - 10.0).abs() < 0.01, "{t:?}: {total}");
            let h = 10.0 / 200.0;
            for w in c.points.windows(2) {
                assert!(((w[1] - w[0]).norm() - h).abs() < 0.02 * h, "{t:?}");
            }
            let t0 = polyline::tangents(&c.points)[0];
            if !matches!(t, Target::Sine { .. } | Target::Spline { .. }) {
                assert!((t0 - Vector3::x()).norm() < 1e-3, "{t:?} {t0}");
            }
        }
    }

    #[test]
    fn placed_curve_starts_at_the_source_frame() {
        let c = Target::Arc { radius: 3.0 }
            .load_files(Path::new("."))
            .unwrap()
            .canonical(5.0, 101, None)
            .unwrap();
        let start = Point3::new(1.0, 2.0, 3.0);
        let t = Vector3::new(0.0, 0.0, 1.0);
        let u = Vector3::new(1.0, 0.0, 0.0);
        let p = place(&c, start, t, u);
        assert_eq!(p[0], start);
        let t0 = polyline::tangents(&p)[0];
        assert!((t0 - t).norm() < 1e-9);
        // The arc bends toward +u: its centre is at start + 3u.
        let centre = start + u * 3.0;
        for q in &p {
            assert!(((q - centre).norm() - 3.0).abs() < 1e-3);
        }
    }

    #[test]
    fn canonical_from_world_inverts_place() {
        let world: Vec<Point3<f64>> = (0..120)
            .map(|i| {
                let a = i as f64 * 0.05;
                Point3::new(1.0 + a.cos() * 2.0, -3.0 + a * 0.7, 0.5 + (2.0 * a).sin())
            })
            .collect();
        let t0 = polyline::tangents(&world)[0];
        let reference = Vector3::new(0.3, 0.2, 1.0);
        let c = canonical_from_world(&world, t0, reference);
        assert_eq!(c.points[0], Point3::origin());
        assert!((polyline::tangents(&c.points)[0] - Vector3::x()).norm() < 1e-12);
        let back = place(&c, world[0], t0, reference);
        for (p, q) in back.iter().zip(&world) {
            assert!((p - q).norm() < 1e-12);
        }
        // Source returns it (scaled to the requested length); it needs it.
        let len = polyline::length(&world);
        let s = ResolvedTarget::Source
            .canonical(2.0 * len, world.len(), Some(&c))
            .unwrap();
        assert!((polyline::length(&s.points) - 2.0 * len).abs() < 1e-12 * len);
        assert!(ResolvedTarget::Source.canonical(len, 10, None).is_none());
    }

    #[test]
    fn geodesic_targets_parse_validate_and_resolve() {
        let t = Target::parse("Geodesic(from: Source, to: Helix(radius: 3.0, pitch: 4.0), t: 0.5)")
            .unwrap();
        let Target::Geodesic { method, align, .. } = &t else {
            panic!("{t:?}")
        };
        assert_eq!((*method, *align), (GeodesicMethod::Srvf, true));
        let r = t.load_files(Path::new(".")).unwrap();
        assert!(r.uses_source());
        assert!(matches!(
            r,
            ResolvedTarget::Geodesic { ref from, ref to, t: 0.5, .. }
                if **from == ResolvedTarget::Source
                    && matches!(**to, ResolvedTarget::Analytic(Target::Helix { .. }))
        ));
        let e = Target::parse("Geodesic(from: Source, to: Line(), t: 2.0)").unwrap_err();
        assert!(e.contains("[0, 1]") && e.contains('2'), "{e}");
        let e = Target::parse(
            "Geodesic(from: Sine(amplitude: 1.0, wavelength: 0.0), to: Line(), t: 0.5)",
        )
        .unwrap_err();
        assert!(e.contains("'from'") && e.contains("wavelength"), "{e}");
        // A Polyline end is read relative to the base directory like any other.
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("c.txt"), "0 0 0\n1 0 0\n2 1 0\n").unwrap();
        let g = Target::parse(
            "Geodesic(from: Line(), to: Polyline(file: \"c.txt\"), t: 0.5, method: Bishop)",
        )
        .unwrap()
        .load_files(dir.path())
        .unwrap();
        let c = g.canonical(3.0, 31, None).unwrap();
        assert_eq!(c.points.len(), 31);
        assert!(Target::parse(
            "Geodesic(from: Line(), to: Polyline(file: \"missing.txt\"), t: 0.5)"
        )
        .unwrap()
        .load_files(dir.path())
        .unwrap_err()
        .contains("missing.txt"));
    }
}
