//! Scene text → validated [`Scene`]: RON parsed into the raw records of
//! [`super::raw`] (serde, with their positions), each field checked and
//! turned into its validated form (tracks, the target algebra, the mesh
//! source, the rig settings), then every frame checked ([`super::validate`]).

use super::*;

/// 1-based line and column of byte `offset` in `text` (columns count characters).
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

impl Scene {
    /// [`Scene::parse`] with the files it names resolved through `sandbox`.
    ///
    /// # Errors
    /// As [`Scene::parse`]; a file outside the sandbox is an error at its literal.
    pub fn parse_in(text: &str, path: &Path, sandbox: &Sandbox) -> Result<Scene, SceneError> {
        let at = |offset: usize, message: String| {
            let (line, column) = line_col(text, offset);
            SceneError::At {
                path: path.to_path_buf(),
                line,
                column,
                message,
            }
        };
        // Where a string literal sits in the text, for errors found after parsing.
        let literal = |s: &str, fallback: &str| {
            text.find(&format!("{s:?}"))
                .or_else(|| text.find(fallback))
                .unwrap_or(0)
        };
        let options = ron::Options::default().with_default_extension(
            ron::extensions::Extensions::IMPLICIT_SOME
                | ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES,
        );
        let raw: RawScene = options.from_str(text).map_err(|e| SceneError::At {
            path: path.to_path_buf(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: crate::util::text::excerpt(&e.code.to_string(), 200),
        })?;
        if let Some((offset, name)) = raw::check_call_names(text) {
            return Err(at(
                offset,
                format!("unknown name `{name}` (a track is a number or Keys([(frame, value), ...], Linear))"),
            ));
        }
        let base = path.parent().unwrap_or(Path::new("")).to_path_buf();
        // A file the scene names: inside its folder tree (or an allowed folder).
        let resolve = |p: &str, what: &str, fallback: &str| {
            sandbox.resolve(&base, Path::new(p)).map_err(|e| {
                let message = match e {
                    crate::sandbox::ReadError::Io { path: looked, error }
                        if error.kind() == std::io::ErrorKind::NotFound =>
                    {
                        format!(
                            "{what} '{}' not found (looked for {}; paths are relative to the scene file)",
                            crate::util::text::excerpt(p, 80),
                            crate::util::text::printable(&looked.display().to_string())
                        )
                    }
                    crate::sandbox::ReadError::Io { error, .. } => format!(
                        "{what} '{}': {error}",
                        crate::util::text::excerpt(p, 80)
                    ),
                    crate::sandbox::ReadError::Refused { reason, .. } => format!(
                        "{what} '{}': {reason}",
                        crate::util::text::excerpt(p, 80)
                    ),
                };
                at(literal(p, fallback), message)
            })
        };

        let name = match &raw.name {
            Some(n) => n.clone(),
            None => {
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                raw::check_scene_name(&stem)
                    .map_err(|e| at(0, format!("{e}; give the scene a name: (name: \"...\")")))?;
                stem
            }
        };

        let mesh = match &raw.mesh {
            raw::RawMesh::File(f) => MeshSource::File(resolve(f, "mesh file", "File(")?),
            raw::RawMesh::Snake(p) => MeshSource::Builtin(Builtin::Snake(p.clone())),
            raw::RawMesh::Colon(p) => MeshSource::Builtin(Builtin::Colon(p.clone())),
            raw::RawMesh::Cuboid(p) => MeshSource::Builtin(Builtin::Cuboid(p.clone())),
            raw::RawMesh::Hose(p) => MeshSource::Builtin(Builtin::Hose(p.clone())),
        };

        if let MeshSource::Builtin(b) = &mesh {
            b.check_size().map_err(|e| {
                at(
                    raw::find_identifier(text, "mesh", Some(1), true).unwrap_or(0),
                    e,
                )
            })?;
        }

        let sk = &raw.skeleton;
        let centerline = match &sk.centerline {
            Some(f) => {
                let p = resolve(f, "skeleton centerline", "centerline")?;
                Some(read_polyline_file_in(&p, sandbox).map_err(|e| {
                    at(
                        literal(f, "centerline"),
                        format!("skeleton centerline: {e}"),
                    )
                })?)
            }
            None => None,
        };
        let to_point = |p: (f64, f64, f64)| Point3::new(p.0, p.1, p.2);
        let rig = RigSettings {
            skeleton: crate::skeleton::SkeletonSettings {
                sections: sk.sections,
                ends: sk.ends.map(|(a, b)| [to_point(a), to_point(b)]),
                centerline,
                max_iterations: sk.max_iterations,
                weld_tolerance: sk.weld_tolerance,
            },
            epsilon_factor: sk.epsilon_factor,
            ..RigSettings::default()
        };

        let mut curve_files: Vec<(PathBuf, ResolvedTarget)> = Vec::new();
        let mut plain = |t: &RawTarget| -> Result<SceneTarget, SceneError> {
            Ok(match t {
                RawTarget::Line() => SceneTarget::Line(),
                RawTarget::Arc { radius } => SceneTarget::Arc {
                    radius: radius.clone(),
                },
                RawTarget::Helix { radius, pitch } => SceneTarget::Helix {
                    radius: radius.clone(),
                    pitch: pitch.clone(),
                },
                RawTarget::Sine {
                    amplitude,
                    wavelength,
                } => SceneTarget::Sine {
                    amplitude: amplitude.clone(),
                    wavelength: wavelength.clone(),
                },
                RawTarget::Spline { points } => {
                    let target = Target::Spline {
                        points: points.clone(),
                    };
                    target
                        .load_files_in(&base, sandbox)
                        .map_err(|e| at(literal("Spline", "Spline"), e))?;
                    SceneTarget::Spline {
                        points: points.clone(),
                    }
                }
                RawTarget::Polyline { file } => {
                    let file = PathBuf::from(file);
                    let target = Target::Polyline { file: file.clone() };
                    if !curve_files.iter().any(|(f, _)| *f == file) {
                        let resolved = target.load_files_in(&base, sandbox).map_err(|e| {
                            at(
                                literal(&file.to_string_lossy(), "Polyline"),
                                format!("target polyline: {e}"),
                            )
                        })?;
                        curve_files.push((file.clone(), resolved));
                    }
                    SceneTarget::Polyline { file }
                }
                RawTarget::Source => SceneTarget::Source,
                RawTarget::Morph { .. } | RawTarget::Geodesic { .. } | RawTarget::Path { .. } => {
                    unreachable!("nested Morph, Geodesic or Path is rejected while parsing")
                }
            })
        };
        let target = match &raw.target {
            RawTarget::Morph { from, to, amount } => SceneTarget::Morph {
                from: Box::new(plain(from)?),
                to: Box::new(plain(to)?),
                amount: amount.clone(),
            },
            RawTarget::Geodesic {
                from,
                to,
                t,
                method,
                align,
            } => SceneTarget::Geodesic {
                from: Box::new(plain(from)?),
                to: Box::new(plain(to)?),
                t: t.clone(),
                method: *method,
                align: *align,
            },
            RawTarget::Path {
                through,
                t,
                method,
                align,
            } => {
                let n = through.len() as f64 - 1.0;
                let (lo, hi) = t.range();
                if lo < 0.0 || hi > n {
                    return Err(at(
                        raw::find_identifier(text, "Path", None, false).unwrap_or(0),
                        format!(
                            "Path t must stay in [0, {n}] (0 is the first target, {n} the last)"
                        ),
                    ));
                }
                SceneTarget::Path {
                    through: through.iter().map(&mut plain).collect::<Result<_, _>>()?,
                    t: t.clone(),
                    method: *method,
                    align: *align,
                }
            }
            other => plain(other)?,
        };
        let unfold = match &raw.unfold {
            Some(u) => {
                let field = |name: &str| raw::find_identifier(text, name, Some(1), true);
                super::validate::check_straight_when_open(&raw, &target, &u.opening).map_err(
                    |(name, message)| {
                        at(
                            field(name).or_else(|| field("unfold")).unwrap_or(0),
                            message,
                        )
                    },
                )?;
                Some(Unfold {
                    opening: u.opening.clone(),
                    slit: match u.slit {
                        raw::RawSlit::LeastCurvature => SlitChoice::LeastCurvature,
                        raw::RawSlit::Degrees(d) => SlitChoice::Degrees(d),
                    },
                })
            }
            None => None,
        };
        if unfold.is_none() {
            if let RawCamera::Auto(a) = &raw.camera {
                if a.view == raw::RawView::Unfold {
                    return Err(at(
                        raw::find_identifier(text, "Unfold", None, false).unwrap_or(0),
                        "view: Unfold looks into the opened tube of an unfolding scene; add unfold: (opening: …) or choose another view".into(),
                    ));
                }
            }
        }

        let m = &raw.material;
        let material = render::Material {
            roughness: m.roughness,
            specular: m.specular,
            back_face: m.back_face,
        };
        let field_at = |name: &str| {
            raw::find_identifier(text, name, Some(1), true).map_or((0, 0), |o| line_col(text, o))
        };
        let locations = SceneLocations {
            target: field_at("target"),
            camera: field_at("camera"),
            twist: field_at("twist"),
            stretch: field_at("stretch"),
            mesh: field_at("mesh"),
        };
        let scene = Scene {
            name,
            path: path.to_path_buf(),
            mesh,
            rig,
            frames: raw.frames,
            fps: raw.fps,
            target,
            curve_files,
            twist: raw.twist,
            stretch: raw.stretch,
            allow_folding: raw.allow_folding,
            camera: raw.camera,
            lights: raw.lights,
            color: raw.color,
            material,
            image: raw.image,
            overlay: raw.overlay,
            outputs: raw.outputs,
            unfold,
            sandbox: sandbox.clone(),
            locations,
        };
        scene.check_frames().map_err(|(field, message)| {
            let (line, column) = field;
            SceneError::At {
                path: path.to_path_buf(),
                line,
                column,
                message,
            }
        })?;
        scene.render_settings(None).validate().map_err(|e| {
            at(
                text.find("image")
                    .or_else(|| text.find("material"))
                    .unwrap_or(0),
                e.to_string(),
            )
        })?;
        Ok(scene)
    }
}
