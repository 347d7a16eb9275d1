//! Scene text → validated [`Scene`]: RON parsed into the raw records of
//! [`super::raw`] (serde, with their positions), each field checked and
//! turned into its validated form (tracks, the target algebra, the mesh
//! source, the rig settings), then every frame checked ([`super::validate`]).

use super::*;

use super::spans::{LineCol, Spans};

/// One scene text being parsed: where it came from, how the files it names
/// are read, and where each of its values sits ([`Spans`], recorded from
/// the tokens, so that an error found after serde has read the records is
/// placed at the value it is about).
struct Parsing<'a> {
    path: &'a Path,
    sandbox: &'a Sandbox,
    /// The scene file's folder: the files it names are relative to it.
    base: PathBuf,
    spans: Spans,
}

impl Parsing<'_> {
    /// An error at `at` (`None`: the start of the file).
    fn at(&self, at: Option<LineCol>, message: String) -> SceneError {
        let (line, column) = at.unwrap_or((1, 1));
        SceneError::At {
            path: self.path.to_path_buf(),
            line,
            column,
            message,
        }
    }

    /// The RON text read into the raw records, and the places of its values.
    fn read(text: &str) -> Result<(RawScene, Spans), (LineCol, String)> {
        let options = ron::Options::default().with_default_extension(
            ron::extensions::Extensions::IMPLICIT_SOME
                | ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES,
        );
        let raw: RawScene = options.from_str(text).map_err(|e| {
            (
                (e.span.start.line, e.span.start.col),
                crate::util::text::excerpt(&e.code.to_string(), 200),
            )
        })?;
        let spans = Spans::of(text);
        if let Some((name, at)) = spans.misnamed_track() {
            return Err((
                at,
                format!("unknown name `{name}` (a track is a number or Keys([(frame, value), ...], Linear))"),
            ));
        }
        Ok((raw, spans))
    }

    /// A file the scene names at `path_in_scene` (its value is the string
    /// literal): inside the scene's folder tree (or an allowed folder).
    fn resolve(&self, p: &str, what: &str, path_in_scene: &str) -> Result<PathBuf, SceneError> {
        self.sandbox.resolve(&self.base, Path::new(p)).map_err(|e| {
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
            self.at(self.spans.value(path_in_scene), message)
        })
    }

    /// `name:`, or the file's stem when the scene has no name.
    fn name(&self, raw: &RawScene) -> Result<String, SceneError> {
        match &raw.name {
            Some(n) => Ok(n.clone()),
            None => {
                let stem = self
                    .path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                raw::check_scene_name(&stem).map_err(|e| {
                    self.at(None, format!("{e}; give the scene a name: (name: \"...\")"))
                })?;
                Ok(stem)
            }
        }
    }

    /// `mesh:`: a file (resolved) or a built-in tube (within its size limits).
    fn mesh(&self, raw: &RawScene) -> Result<MeshSource, SceneError> {
        let mesh = match &raw.mesh {
            raw::RawMesh::File(f) => MeshSource::File(self.resolve(f, "mesh file", "mesh[0]")?),
            raw::RawMesh::Snake(p) => MeshSource::Builtin(Builtin::Snake(p.clone())),
            raw::RawMesh::Colon(p) => MeshSource::Builtin(Builtin::Colon(p.clone())),
            raw::RawMesh::Cuboid(p) => MeshSource::Builtin(Builtin::Cuboid(p.clone())),
            raw::RawMesh::Hose(p) => MeshSource::Builtin(Builtin::Hose(p.clone())),
        };
        if let MeshSource::Builtin(b) = &mesh {
            b.check_size()
                .map_err(|e| self.at(self.spans.key("mesh"), e))?;
        }
        Ok(mesh)
    }

    /// `skeleton:` → the rig's settings (the centerline file read).
    fn rig(&self, raw: &RawScene) -> Result<RigSettings, SceneError> {
        let sk = &raw.skeleton;
        let centerline = match &sk.centerline {
            Some(f) => {
                let at = "skeleton.centerline";
                let p = self.resolve(f, "skeleton centerline", at)?;
                Some(read_polyline_file_in(&p, self.sandbox).map_err(|e| {
                    self.at(self.spans.value(at), format!("skeleton centerline: {e}"))
                })?)
            }
            None => None,
        };
        let to_point = |p: (f64, f64, f64)| Point3::new(p.0, p.1, p.2);
        Ok(RigSettings {
            skeleton: crate::skeleton::SkeletonSettings {
                sections: sk.sections,
                ends: sk.ends.map(|(a, b)| [to_point(a), to_point(b)]),
                centerline,
                max_iterations: sk.max_iterations,
                weld_tolerance: sk.weld_tolerance,
            },
            epsilon_factor: sk.epsilon_factor,
            ..RigSettings::default()
        })
    }

    /// A plain target (not a Morph, Geodesic or Path) at `at` in the scene:
    /// its files read once into `curve_files`.
    fn plain(
        &self,
        t: &RawTarget,
        at: &str,
        curve_files: &mut Vec<(PathBuf, ResolvedTarget)>,
    ) -> Result<SceneTarget, SceneError> {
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
                    .load_files_in(&self.base, self.sandbox)
                    .map_err(|e| self.at(self.spans.value(at), e))?;
                SceneTarget::Spline {
                    points: points.clone(),
                }
            }
            RawTarget::Polyline { file } => {
                let file = PathBuf::from(file);
                let target = Target::Polyline { file: file.clone() };
                if !curve_files.iter().any(|(f, _)| *f == file) {
                    let resolved = target
                        .load_files_in(&self.base, self.sandbox)
                        .map_err(|e| {
                            self.at(
                                self.spans.value(&format!("{at}.file")),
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
    }

    /// `target:` → the scene's target, and the curve files it reads.
    fn target(
        &self,
        raw: &RawScene,
    ) -> Result<(SceneTarget, Vec<(PathBuf, ResolvedTarget)>), SceneError> {
        let mut files = Vec::new();
        let target = match &raw.target {
            RawTarget::Morph { from, to, amount } => SceneTarget::Morph {
                from: Box::new(self.plain(from, "target.from", &mut files)?),
                to: Box::new(self.plain(to, "target.to", &mut files)?),
                amount: amount.clone(),
            },
            RawTarget::Geodesic {
                from,
                to,
                t,
                method,
                align,
            } => SceneTarget::Geodesic {
                from: Box::new(self.plain(from, "target.from", &mut files)?),
                to: Box::new(self.plain(to, "target.to", &mut files)?),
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
                    return Err(self.at(
                        self.spans.value("target"),
                        format!(
                            "Path t must stay in [0, {n}] (0 is the first target, {n} the last)"
                        ),
                    ));
                }
                let mut plain = Vec::with_capacity(through.len());
                for (k, t) in through.iter().enumerate() {
                    plain.push(self.plain(t, &format!("target.through[{k}]"), &mut files)?);
                }
                SceneTarget::Path {
                    through: plain,
                    t: t.clone(),
                    method: *method,
                    align: *align,
                }
            }
            other => self.plain(other, "target", &mut files)?,
        };
        Ok((target, files))
    }

    /// `unfold:` checked against the target (straight wherever it opens),
    /// and `view: Unfold` only in an unfolding scene.
    fn unfold(&self, raw: &RawScene, target: &SceneTarget) -> Result<Option<Unfold>, SceneError> {
        let unfold = match &raw.unfold {
            Some(u) => {
                super::validate::check_straight_when_open(raw, target, &u.opening).map_err(
                    |(name, message)| {
                        self.at(
                            self.spans.key(name).or_else(|| self.spans.key("unfold")),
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
                    return Err(self.at(
                        self.spans.value("camera.view"),
                        "view: Unfold looks into the opened tube of an unfolding scene; add unfold: (opening: …) or choose another view".into(),
                    ));
                }
            }
        }
        Ok(unfold)
    }

    /// Where the fields that frames are checked against sit (`(0, 0)`: absent).
    fn locations(&self) -> SceneLocations {
        let field_at = |name: &str| self.spans.key(name).unwrap_or((0, 0));
        SceneLocations {
            target: field_at("target"),
            camera: field_at("camera"),
            twist: field_at("twist"),
            stretch: field_at("stretch"),
            mesh: field_at("mesh"),
        }
    }
}

impl Scene {
    /// [`Scene::parse`] with the files it names resolved through `sandbox`.
    ///
    /// # Errors
    /// As [`Scene::parse`]; a file outside the sandbox is an error at its literal.
    pub fn parse_in(text: &str, path: &Path, sandbox: &Sandbox) -> Result<Scene, SceneError> {
        let (raw, spans) =
            Parsing::read(text).map_err(|((line, column), message)| SceneError::At {
                path: path.to_path_buf(),
                line,
                column,
                message,
            })?;
        let p = Parsing {
            path,
            sandbox,
            base: path.parent().unwrap_or(Path::new("")).to_path_buf(),
            spans,
        };
        let name = p.name(&raw)?;
        let mesh = p.mesh(&raw)?;
        let rig = p.rig(&raw)?;
        let (target, curve_files) = p.target(&raw)?;
        let unfold = p.unfold(&raw, &target)?;
        let m = &raw.material;
        let material = render::Material {
            roughness: m.roughness,
            specular: m.specular,
            back_face: m.back_face,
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
            locations: p.locations(),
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
            p.at(
                p.spans.key("image").or_else(|| p.spans.key("material")),
                e.to_string(),
            )
        })?;
        Ok(scene)
    }
}
