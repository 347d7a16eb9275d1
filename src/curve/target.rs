//! Target curves: the parametric shapes a tube's centerline is bent onto.
//!
//! A [`Target`] is written as a RON value (`Line()`, `Arc(radius: 4.0)`,
//! `Helix(radius: 2.0, pitch: 3.0)`, `Sine(amplitude: 1.0, wavelength: 6.0)`,
//! `Spline(points: [(0,0,0), (1,2,0), …])`, `Polyline(file: "c.txt")`,
//! `Source`, `Geodesic(from: Source, to: Helix(radius: 3.0, pitch: 4.0), t: 0.5)`,
//! `Morph(from: Source, to: Line(), amount: 0.5)`, `Path(through: [Source,
//! Line(), Arc(radius: 4.0)], t: 1.5)`).
//!
//! One algebra for every stage: [`TargetSpec<P>`] is a target whose
//! parameters are numbers ([`Target`] = `TargetSpec<f64>`, the command
//! line's) or a scene's keyframed tracks; [`TargetSpec::at`] evaluates it
//! at a frame into a [`Target`]; [`Target::resolve_with`] (or
//! [`Target::load_files_in`]) reads its files once into a
//! [`ResolvedTarget`], whose [`ResolvedTarget::canonical`] samples it
//! (`Result<CanonicalCurve, CurveError>`); `Rig::deform` places and maps
//! it. A scene and the command line take the same targets.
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

/// A target curve whose numeric parameters are `P`: numbers ([`Target`],
/// what the command line takes and a frame's report shows) or keyframed
/// tracks (a scene's target, `TargetSpec<Track>`, evaluated per frame by
/// [`TargetSpec::at`]). The same variants everywhere: a scene and the
/// command line accept the same targets.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub enum TargetSpec<P> {
    /// A straight line.
    Line(),
    /// A circular arc of the given radius (wraps past a full circle if the tube is longer).
    Arc { radius: P },
    /// A right-handed helix (left-handed for negative pitch); `pitch` is the rise per turn.
    Helix { radius: P, pitch: P },
    /// A planar sine y = amplitude · sin(2π x / wavelength).
    Sine { amplitude: P, wavelength: P },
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
        from: Box<TargetSpec<P>>,
        to: Box<TargetSpec<P>>,
        t: P,
        #[serde(default)]
        method: GeodesicMethod,
        #[serde(default = "default_align")]
        align: bool,
    },
    /// A length-keeping blend from `from` (amount 0) to `to` (amount 1) of
    /// the two curves' Bishop turning and segment lengths
    /// ([`super::geodesic::morph_curves`]); the ends are plain targets.
    Morph {
        from: Box<TargetSpec<P>>,
        to: Box<TargetSpec<P>>,
        amount: P,
    },
    /// Geodesics through several plain targets in turn: `t` runs from 0
    /// (the first) to n − 1 (the last); at a given `t` it is the
    /// [`TargetSpec::Geodesic`] between its two neighbours.
    Path {
        through: Vec<TargetSpec<P>>,
        t: P,
        #[serde(default)]
        method: GeodesicMethod,
        #[serde(default = "default_align")]
        align: bool,
    },
}

/// A target with numbers for parameters.
pub type Target = TargetSpec<f64>;

/// A target parameter: a number, or anything with a value at each frame (a
/// scene's keyframed track).
pub trait Param {
    /// The value at `frame` (1-based, fractional between frames).
    fn value_at(&self, frame: f64) -> f64;
}

impl Param for f64 {
    fn value_at(&self, _frame: f64) -> f64 {
        *self
    }
}

impl<P: Param> TargetSpec<P> {
    /// The target at `frame`: every parameter evaluated; a `Path` becomes
    /// the `Geodesic` between the two targets its `t` lies between.
    pub fn at(&self, frame: f64) -> Target {
        let v = |p: &P| p.value_at(frame);
        match self {
            TargetSpec::Line() => Target::Line(),
            TargetSpec::Arc { radius } => Target::Arc { radius: v(radius) },
            TargetSpec::Helix { radius, pitch } => Target::Helix {
                radius: v(radius),
                pitch: v(pitch),
            },
            TargetSpec::Sine {
                amplitude,
                wavelength,
            } => Target::Sine {
                amplitude: v(amplitude),
                wavelength: v(wavelength),
            },
            TargetSpec::Spline { points } => Target::Spline {
                points: points.clone(),
            },
            TargetSpec::Polyline { file } => Target::Polyline { file: file.clone() },
            TargetSpec::Source => Target::Source,
            TargetSpec::Geodesic {
                from,
                to,
                t,
                method,
                align,
            } => Target::Geodesic {
                from: Box::new(from.at(frame)),
                to: Box::new(to.at(frame)),
                t: v(t),
                method: *method,
                align: *align,
            },
            TargetSpec::Morph { from, to, amount } => Target::Morph {
                from: Box::new(from.at(frame)),
                to: Box::new(to.at(frame)),
                amount: v(amount),
            },
            TargetSpec::Path {
                through,
                t,
                method,
                align,
            } => {
                let n = through.len().saturating_sub(1).max(1);
                let tv = v(t).clamp(0.0, n as f64);
                let k = (tv.floor() as usize).min(n - 1);
                let end = |i: usize| Box::new(through[i.min(through.len() - 1)].at(frame));
                Target::Geodesic {
                    from: end(k),
                    to: end(k + 1),
                    t: tv - k as f64,
                    method: *method,
                    align: *align,
                }
            }
        }
    }

    /// The plain targets this one is made of (itself, or the ends of a
    /// `Geodesic`, `Morph` or `Path`), in order.
    pub fn ends(&self) -> Vec<&TargetSpec<P>> {
        match self {
            TargetSpec::Geodesic { from, to, .. } | TargetSpec::Morph { from, to, .. } => {
                vec![&**from, &**to]
            }
            TargetSpec::Path { through, .. } => through.iter().collect(),
            plain => vec![plain],
        }
    }

    /// Every parameter, with its name (`radius`, `t`, `amount`, …), ends included.
    pub fn params(&self) -> Vec<(&'static str, &P)> {
        match self {
            TargetSpec::Arc { radius } => vec![("radius", radius)],
            TargetSpec::Helix { radius, pitch } => vec![("radius", radius), ("pitch", pitch)],
            TargetSpec::Sine {
                amplitude,
                wavelength,
            } => vec![("amplitude", amplitude), ("wavelength", wavelength)],
            TargetSpec::Line()
            | TargetSpec::Spline { .. }
            | TargetSpec::Polyline { .. }
            | TargetSpec::Source => Vec::new(),
            TargetSpec::Geodesic { from, to, t, .. } => {
                let mut v = vec![("t", t)];
                v.extend(from.params());
                v.extend(to.params());
                v
            }
            TargetSpec::Morph { from, to, amount } => {
                let mut v = vec![("amount", amount)];
                v.extend(from.params());
                v.extend(to.params());
                v
            }
            TargetSpec::Path { through, t, .. } => {
                let mut v = vec![("t", t)];
                v.extend(through.iter().flat_map(|e| e.params()));
                v
            }
        }
    }

    /// Whether it is one curve (not a `Geodesic`, `Morph` or `Path` of curves).
    pub fn is_plain(&self) -> bool {
        !matches!(
            self,
            TargetSpec::Geodesic { .. } | TargetSpec::Morph { .. } | TargetSpec::Path { .. }
        )
    }
}

/// Why a target cannot be sampled.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CurveError {
    /// The curve (or its scaling) has no length.
    #[error("the target curve has zero length")]
    ZeroLength,
    /// `Source` sampled without the source centerline (a caller bug).
    #[error("the target needs the source centerline (internal error: please report it)")]
    NoSource,
    /// Sample `sample` of `of` is not a finite point.
    #[error("the target curve is not finite (sample {sample} of {of})")]
    NotFinite { sample: usize, of: usize },
    /// The curve's points or frames are not finite at a frame's parameters.
    #[error("the target curve is not finite there (is a parameter too large?)")]
    NotFiniteThere,
    /// The length asked for is out of reach of the tube's radius.
    #[error("the target length {length:.3e} is out of reach for a tube of radius {radius:.3e}")]
    LengthOutOfReach { length: f64, radius: f64 },
    /// Consecutive samples collapse at arc length `at` (a bend far tighter than the tube).
    #[error("the target curve degenerates at s = {at:.4}: its samples collapse (a bend radius far below the tube radius?)")]
    Collapses { at: f64 },
    /// `samples` points give a polyline of length `got` where `want` was asked for.
    #[error("the target curve cannot be sampled at {samples} points: their polyline is {got:.4e} long where {want:.4e} was asked for (it bends far more tightly than the spacing {spacing:.3e})")]
    Undersampled {
        samples: usize,
        got: f64,
        want: f64,
        spacing: f64,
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

/// A target that cannot be used, with the parameter, index or end it is about.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TargetError {
    /// The RON text does not parse (`input` and `message` are short, escaped excerpts).
    #[error("error parsing target '{input}': {message} at column {column} (expected e.g. Line(), Arc(radius: 4.0), Helix(radius: 2.0, pitch: 3.0), Sine(amplitude: 1.0, wavelength: 6.0), Spline(points: [(0,0,0), (1,1,0), (2,0,0)]), Polyline(file: \"curve.txt\"), Source, Geodesic(from: Source, to: Line(), t: 0.5), Morph(from: Source, to: Line(), amount: 0.5), Path(through: [Source, Line(), Arc(radius: 4.0)], t: 1.5))")]
    Parse {
        input: String,
        message: String,
        column: usize,
    },
    /// A parameter that is not finite or beyond ±1e12.
    #[error("target parameter {name} must be a finite number within ±1e12, got {}", crate::limits::num(*value))]
    NotFinite { name: &'static str, value: f64 },
    /// A size below 1e-12.
    #[error("target parameter {name} must be at least 1e-12, got {}", crate::limits::num(*value))]
    TooSmall { name: &'static str, value: f64 },
    /// A `Geodesic` t or `Morph` amount outside [0, 1].
    #[error("{of} {} must be a number in [0, 1] (0 is 'from', 1 is 'to'), got {value}", if *of == "Geodesic" { "parameter t" } else { "amount" })]
    Fraction { of: &'static str, value: f64 },
    /// A `Path` t outside [0, n − 1].
    #[error("Path t must be a number in [0, {last}] (0 is the first target, {last} the last), got {value}")]
    PathT { value: f64, last: f64 },
    /// A `Path` through fewer than two targets.
    #[error("Path needs at least 2 targets to go through, got {0}")]
    PathTargets(usize),
    /// A `Spline` of fewer than two points.
    #[error("Spline needs at least 2 points, got {0}")]
    SplinePoints(usize),
    /// A `Spline` point that is not finite or beyond ±1e12.
    #[error("Spline point {0} must be finite, within ±1e12")]
    SplinePoint(usize),
    /// A `Morph` or `Path` end that is itself a `Geodesic`, `Morph` or `Path` (`end` from 1).
    #[error("{of} end {end} must be a plain target (Line, Arc, Helix, Sine, Spline, Polyline or Source), not a Geodesic, Morph or Path")]
    NotPlainEnd { of: &'static str, end: usize },
    /// What is wrong with one end (`end` from 1; a `Geodesic`'s 1 = 'from', 2 = 'to').
    #[error("{}: {error}", end_name(of, *end))]
    End {
        of: &'static str,
        end: usize,
        error: Box<TargetError>,
    },
}

fn end_name(of: &str, end: usize) -> String {
    match (of, end) {
        ("Geodesic", 1) => "Geodesic 'from'".into(),
        ("Geodesic", _) => "Geodesic 'to'".into(),
        _ => format!("{of} end {end}"),
    }
}

impl Target {
    /// Parse a RON value such as `Helix(radius: 2.0, pitch: 3.0)`; the bare names `Line` and `Source()` are accepted too.
    ///
    /// # Errors
    /// [`TargetError::Parse`] repeating the input and what RON found wrong,
    /// or what [`Target::validate`] finds.
    pub fn parse(text: &str) -> Result<Target, TargetError> {
        let trimmed = text.trim();
        let normalized = match trimmed {
            "Line" => "Line()",
            "Source()" => "Source",
            other => other,
        };
        let target: Target = ron::from_str(normalized).map_err(|e| TargetError::Parse {
            input: crate::util::text::excerpt(text, 80),
            message: crate::util::text::excerpt(&e.code.to_string(), 120),
            column: e.span.start.col,
        })?;
        target.validate()?;
        Ok(target)
    }

    /// Check the parameters: finite, radii and wavelengths positive, enough
    /// spline points, fractions in range, `Morph` and `Path` ends plain.
    ///
    /// # Errors
    /// The [`TargetError`] naming the parameter (and end).
    pub fn validate(&self) -> Result<(), TargetError> {
        // Beyond ±1e12 (or below 1e-12 for a size) the sampled curves lose
        // all precision (a sine of amplitude 1e300 overflows).
        const MAX: f64 = 1e12;
        let finite = |name: &'static str, value: f64| {
            if value.is_finite() && value.abs() <= MAX {
                Ok(())
            } else {
                Err(TargetError::NotFinite { name, value })
            }
        };
        let positive = |name: &'static str, value: f64| {
            finite(name, value)?;
            if value >= 1e-12 {
                Ok(())
            } else {
                Err(TargetError::TooSmall { name, value })
            }
        };
        let ends = |of: &'static str, ends: &[&Target], plain: bool| -> Result<(), TargetError> {
            for (i, e) in ends.iter().enumerate() {
                if plain && !e.is_plain() {
                    return Err(TargetError::NotPlainEnd { of, end: i + 1 });
                }
                e.validate().map_err(|error| TargetError::End {
                    of,
                    end: i + 1,
                    error: Box::new(error),
                })?;
            }
            Ok(())
        };
        let fraction = |of: &'static str, value: f64| {
            if (0.0..=1.0).contains(&value) {
                Ok(())
            } else {
                Err(TargetError::Fraction { of, value })
            }
        };
        match self {
            Target::Line() | Target::Source | Target::Polyline { .. } => Ok(()),
            Target::Morph { from, to, amount } => {
                ends("Morph", &[from, to], true)?;
                fraction("Morph", *amount)
            }
            Target::Path { through, t, .. } => {
                if through.len() < 2 {
                    return Err(TargetError::PathTargets(through.len()));
                }
                ends("Path", &through.iter().collect::<Vec<_>>(), true)?;
                let last = (through.len() - 1) as f64;
                if (0.0..=last).contains(t) {
                    Ok(())
                } else {
                    Err(TargetError::PathT { value: *t, last })
                }
            }
            Target::Geodesic { from, to, t, .. } => {
                ends("Geodesic", &[from, to], false)?;
                fraction("Geodesic", *t)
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
                    return Err(TargetError::SplinePoints(points.len()));
                }
                match points.iter().position(|p| {
                    ![p.0, p.1, p.2]
                        .iter()
                        .all(|c| c.is_finite() && c.abs() <= MAX)
                }) {
                    Some(i) => Err(TargetError::SplinePoint(i)),
                    None => Ok(()),
                }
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
        self.resolve_with(&mut |file| {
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
        })
    }

    /// The sampler of this target, with `curve_file` giving each
    /// `Polyline` file's points (a scene reads its files once, then resolves
    /// every frame's target from what it read). A `Morph` at amount 0 or 1
    /// is its end; a `Path` is the `Geodesic` at its `t`.
    ///
    /// # Errors
    /// What `curve_file` returns.
    pub fn resolve_with(
        &self,
        curve_file: &mut dyn FnMut(&Path) -> Result<ResolvedTarget, String>,
    ) -> Result<ResolvedTarget, String> {
        Ok(match self {
            Target::Line() => ResolvedTarget::Line,
            Target::Arc { radius } => ResolvedTarget::Arc { radius: *radius },
            Target::Helix { radius, pitch } => ResolvedTarget::Helix {
                radius: *radius,
                pitch: *pitch,
            },
            Target::Sine {
                amplitude,
                wavelength,
            } => ResolvedTarget::Sine {
                amplitude: *amplitude,
                wavelength: *wavelength,
            },
            Target::Spline { points } => ResolvedTarget::Points {
                points: points.iter().map(|p| Point3::new(p.0, p.1, p.2)).collect(),
                smooth: true,
            },
            Target::Polyline { file } => curve_file(file)?,
            Target::Source => ResolvedTarget::Source,
            Target::Geodesic {
                from,
                to,
                t,
                method,
                align,
            } => ResolvedTarget::Geodesic {
                from: Box::new(from.resolve_with(curve_file)?),
                to: Box::new(to.resolve_with(curve_file)?),
                t: *t,
                method: *method,
                align: *align,
            },
            Target::Morph { from, to, amount } => {
                if *amount <= 0.0 {
                    from.resolve_with(curve_file)?
                } else if *amount >= 1.0 {
                    to.resolve_with(curve_file)?
                } else {
                    ResolvedTarget::Morph {
                        from: Box::new(from.resolve_with(curve_file)?),
                        to: Box::new(to.resolve_with(curve_file)?),
                        amount: *amount,
                    }
                }
            }
            Target::Path { .. } => self.at(0.0).resolve_with(curve_file)?,
        })
    }
}

/// A target with its files read: ready to sample.
#[derive(Clone, Debug, PartialEq)]
pub enum ResolvedTarget {
    Line,
    Arc {
        radius: f64,
    },
    Helix {
        radius: f64,
        pitch: f64,
    },
    Sine {
        amplitude: f64,
        wavelength: f64,
    },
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
    /// A morph part way (`0 < amount < 1`) between two resolved targets.
    Morph {
        from: Box<ResolvedTarget>,
        to: Box<ResolvedTarget>,
        amount: f64,
    },
}

impl ResolvedTarget {
    /// Whether sampling needs the source centerline (`Source`, or a `Geodesic` with a `Source` end).
    pub fn uses_source(&self) -> bool {
        match self {
            ResolvedTarget::Source => true,
            ResolvedTarget::Geodesic { from, to, .. } | ResolvedTarget::Morph { from, to, .. } => {
                from.uses_source() || to.uses_source()
            }
            _ => false,
        }
    }

    /// Canonical samples: `n ≥ 2` points uniformly spaced in arc length over `length`
    /// (for a `Geodesic` by SRVF, spaced like its ends: uniformly when they are).
    ///
    /// `source` is the source centerline in canonical space (see
    /// [`canonical_from_world`]); `Source` (alone or as a geodesic end)
    /// returns it scaled to `length` (resampled uniformly only if it does
    /// not have `n` points). A `Morph` blends its ends' canonical curves,
    /// both turned to start along +x bending toward +y.
    ///
    /// # Errors
    /// [`CurveError::NoSource`] for `Source` without `source`,
    /// [`CurveError::ZeroLength`] for a curve of zero length.
    pub fn canonical(
        &self,
        length: f64,
        n: usize,
        source: Option<&CanonicalCurve>,
    ) -> Result<CanonicalCurve, CurveError> {
        match self {
            ResolvedTarget::Source => source_curve(source.ok_or(CurveError::NoSource)?, length, n),
            ResolvedTarget::Geodesic {
                from,
                to,
                t,
                method,
                align,
            } => {
                let a = standardized(&from.canonical(length, n, source)?);
                let b = standardized(&to.canonical(length, n, source)?);
                geodesic_curve(&a, &b, *t, *method, *align)
            }
            ResolvedTarget::Morph { from, to, amount } => {
                let a = standardized(&from.canonical(length, n, source)?);
                let b = standardized(&to.canonical(length, n, source)?);
                Ok(CanonicalCurve {
                    points: geodesic::morph_curves(&a, &b, *amount, Vector3::y()),
                    start_normal: Vector3::y(),
                })
            }
            ResolvedTarget::Line => Ok(line_curve(length, n)),
            ResolvedTarget::Arc { radius } => Ok(arc_curve(*radius, length, n)),
            ResolvedTarget::Helix { radius, pitch } => Ok(helix_curve(*radius, *pitch, length, n)),
            ResolvedTarget::Sine {
                amplitude,
                wavelength,
            } => Ok(sine_curve(*amplitude, *wavelength, length, n)),
            ResolvedTarget::Points { points, smooth } => points_curve(points, *smooth, length, n),
        }
    }
}

/// Arc length of sample `i` of `n` spaced uniformly over `length`.
fn arc_at(length: f64, n: usize, i: usize) -> f64 {
    length * i as f64 / (n - 1) as f64
}

/// `Source`: the source centerline (canonical) scaled to `length`, resampled
/// uniformly only if it does not have `n` points.
fn source_curve(src: &CanonicalCurve, length: f64, n: usize) -> Result<CanonicalCurve, CurveError> {
    let pts = if src.points.len() == n {
        src.points.clone()
    } else {
        polyline::resample_uniform(&src.points, n)
    };
    let len = polyline::length(&pts);
    if len.is_nan() || len <= 0.0 {
        return Err(CurveError::ZeroLength);
    }
    Ok(CanonicalCurve {
        points: scaled_about_start(&pts, length / len),
        start_normal: src.start_normal,
    })
}

/// `Geodesic` at `t` between the standardized ends `a` and `b`, its length
/// the ends' sampled lengths interpolated.
fn geodesic_curve(
    a: &[Point3<f64>],
    b: &[Point3<f64>],
    t: f64,
    method: GeodesicMethod,
    align: bool,
) -> Result<CanonicalCurve, CurveError> {
    let (points, to_rotation) = match method {
        GeodesicMethod::Srvf => {
            let path = geodesic::srvf_path(a, b, t, align);
            (
                geodesic::respace_between(&path.points, a, b, t),
                path.to_rotation,
            )
        }
        GeodesicMethod::Bishop => {
            let path = geodesic::bishop_path(a, b, t, align);
            (path.points, path.to_rotation)
        }
    };
    // The ends' sampled (polyline) lengths, interpolated: exactly
    // `from` at t = 0 and `to` at t = 1 (both `length` up to chord sampling error).
    let want = (1.0 - t) * polyline::length(a) + t * polyline::length(b);
    let len = polyline::length(&points);
    if len.is_nan() || len <= 0.0 {
        return Err(CurveError::ZeroLength);
    }
    Ok(CanonicalCurve {
        points: scaled_about_start(&points, want / len),
        start_normal: UnitQuaternion::from_rotation_matrix(&to_rotation).powf(t) * Vector3::y(),
    })
}

/// `Line`: along +x.
fn line_curve(length: f64, n: usize) -> CanonicalCurve {
    CanonicalCurve {
        points: (0..n)
            .map(|i| Point3::new(arc_at(length, n, i), 0.0, 0.0))
            .collect(),
        start_normal: Vector3::y(),
    }
}

/// `Arc` of radius `r`: from +x bending toward +y.
fn arc_curve(r: f64, length: f64, n: usize) -> CanonicalCurve {
    CanonicalCurve {
        points: (0..n)
            .map(|i| {
                let a = arc_at(length, n, i) / r;
                Point3::new(r * a.sin(), r * (1.0 - a.cos()), 0.0)
            })
            .collect(),
        start_normal: Vector3::y(),
    }
}

/// `Helix` of `radius` and `pitch`, turned to start along +x toward +y.
fn helix_curve(radius: f64, pitch: f64, length: f64, n: usize) -> CanonicalCurve {
    // Raw helix (R cos a, R sin a, c a) has start tangent (0, R, c)/w and
    // start normal (−1, 0, 0); rotate it so those become +x and +y.
    let (r, c) = (radius, pitch / TAU);
    let w = (r * r + c * c).sqrt();
    let t0 = Vector3::new(0.0, r, c) / w;
    let n0 = Vector3::new(-1.0, 0.0, 0.0);
    let b0 = t0.cross(&n0);
    let canonical_from_raw = Matrix3::from_rows(&[t0.transpose(), n0.transpose(), b0.transpose()]);
    CanonicalCurve {
        points: (0..n)
            .map(|i| {
                let a = arc_at(length, n, i) / w;
                let raw = Vector3::new(r * a.cos() - r, r * a.sin(), c * a);
                Point3::from(canonical_from_raw * raw)
            })
            .collect(),
        start_normal: Vector3::y(),
    }
}

/// `Sine` of `amplitude` and `wavelength` along +x, sampled uniformly in arc length.
fn sine_curve(amplitude: f64, wavelength: f64, length: f64, n: usize) -> CanonicalCurve {
    let (a, l) = (amplitude, wavelength);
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
        .map(|i| polyline::point_at(&pts, &arc, arc_at(length, n, i)))
        .collect();
    let slope = a * TAU / l;
    let t0 = Vector3::new(1.0, slope, 0.0).normalize();
    CanonicalCurve {
        points,
        start_normal: Vector3::z().cross(&t0),
    }
}

/// `Spline` / `Polyline` points (Catmull-Rom through them when `smooth`),
/// scaled to `length` and resampled; the start normal is where the first
/// twentieth bends (any perpendicular when it is straight).
fn points_curve(
    points: &[Point3<f64>],
    smooth: bool,
    length: f64,
    n: usize,
) -> Result<CanonicalCurve, CurveError> {
    let dense = if smooth && points.len() >= 3 {
        polyline::catmull_rom(points, (4 * n / points.len()).clamp(8, 64))
    } else {
        points.to_vec()
    };
    let raw_len = polyline::length(&dense);
    if raw_len.is_nan() || raw_len <= 0.0 {
        return Err(CurveError::ZeroLength);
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
    Ok(CanonicalCurve {
        points: pts,
        start_normal,
    })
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
        let e = Target::parse("Helx(radius: 2.0)").unwrap_err().to_string();
        assert!(e.contains("Helx"), "{e}");
        // The error carries the parameter and its value.
        let e = Target::parse("Arc(radius: -1.0)").unwrap_err();
        assert_eq!(
            e,
            TargetError::TooSmall {
                name: "radius",
                value: -1.0
            }
        );
        assert!(e.to_string().contains("radius"));
        let e =
            Target::parse("Morph(from: Line(), to: Arc(radius: 0.0), amount: 0.5)").unwrap_err();
        assert!(
            matches!(
                &e,
                TargetError::End { of: "Morph", end: 2, error } if matches!(**error, TargetError::TooSmall { name: "radius", .. })
            ),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "Morph end 2: target parameter radius must be at least 1e-12, got 0"
        );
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
        assert_eq!(
            ResolvedTarget::Source.canonical(len, 10, None).err(),
            Some(CurveError::NoSource)
        );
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
                    && matches!(**to, ResolvedTarget::Helix { .. })
        ));
        let e = Target::parse("Geodesic(from: Source, to: Line(), t: 2.0)")
            .unwrap_err()
            .to_string();
        assert!(e.contains("[0, 1]") && e.contains('2'), "{e}");
        let e = Target::parse(
            "Geodesic(from: Sine(amplitude: 1.0, wavelength: 0.0), to: Line(), t: 0.5)",
        )
        .unwrap_err()
        .to_string();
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
