//! A validated scene at one frame: every track evaluated ([`FrameParams`]),
//! the frame deformed through [`Rig::deform`], its render settings, and
//! what the report needs (keyframes, the `Path`'s `t`).

use super::*;

impl Scene {
    /// Load or generate the mesh.
    ///
    /// # Errors
    /// The loader's error for a mesh file.
    pub fn load_mesh(&self) -> Result<LoadedMesh, MeshError> {
        match &self.mesh {
            MeshSource::File(p) => crate::mesh::load_mesh_in(p, &self.sandbox),
            MeshSource::Builtin(b) => Ok(LoadedMesh {
                mesh: b.mesh(),
                path: PathBuf::from(format!("<built-in {}>", b.describe())),
                welded_from: None,
                notes: Vec::new(),
                attributes: Default::default(),
            }),
        }
    }

    /// Every track evaluated at `frame` (1-based).
    pub fn frame(&self, frame: usize) -> FrameParams {
        let f = frame as f64;
        let target = self.target.at(f);
        let resolved = target
            .resolve_with(&mut |file| {
                self.curve_files
                    .iter()
                    .find(|(f, _)| f == file)
                    .map(|(_, r)| r.clone())
                    .ok_or_else(|| format!("{} was not read with the scene", file.display()))
            })
            .expect("every Polyline file is read when the scene is loaded");
        FrameParams {
            frame,
            target,
            resolved,
            twist_degrees: self.twist.value_at(f),
            stretch: self.stretch.value_at(f),
            opening: self.unfold.as_ref().map(|u| u.opening.value_at(f)),
        }
    }

    /// The deformed centerline and frames of one frame (no vertex mapping: cheap).
    ///
    /// # Errors
    /// [`DeformError::Curve`] for a target that cannot be sampled.
    pub fn target_skeleton(
        &self,
        rig: &Rig,
        params: &FrameParams,
    ) -> Result<(Vec<Point3<f64>>, Vec<Frame>), DeformError> {
        let twist_rad = params.twist_degrees.to_radians();
        rig.target_skeleton(&params.resolved, &|a| twist_rad * a, params.stretch)
    }

    /// Deform the rig's mesh for one frame: new positions, the target
    /// skeleton and the fold check ([`Rig::deform`], the one deformation path).
    ///
    /// # Errors
    /// [`DeformError::Curve`] for a target that cannot be sampled.
    pub fn deform(&self, rig: &Rig, params: &FrameParams) -> Result<Deformed, DeformError> {
        let twist_rad = params.twist_degrees.to_radians();
        rig.deform(&params.resolved, &|a| twist_rad * a, params.stretch)
    }

    /// Render settings of the scene (lights, colour, image size, overlay
    /// style) at frame 1; `rest_curvature` is the fixed colour range used by
    /// `Curvature()` without an explicit range.
    pub fn render_settings(&self, rest_curvature: Option<(f32, f32)>) -> RenderSettings {
        self.render_settings_at(1, rest_curvature)
    }

    /// Render settings at `frame` (light intensities may be keyed).
    pub fn render_settings_at(
        &self,
        frame: usize,
        rest_curvature: Option<(f32, f32)>,
    ) -> RenderSettings {
        let f = frame as f64;
        let img = &self.image;
        let lights = match &self.lights {
            RawLights::KeyFillRim => LightRig::key_fill_rim(),
            RawLights::Ambient(level) => LightRig::ambient_only(*level as f32),
            RawLights::Custom(c) => LightRig {
                lights: c
                    .lights
                    .iter()
                    .map(|l| render::Light {
                        direction: Vector3::new(l.direction.0, l.direction.1, l.direction.2),
                        color: [l.color.0, l.color.1, l.color.2],
                        intensity: l.intensity.value_at(f) as f32,
                        space: match l.space {
                            raw::RawLightSpace::Camera => render::LightSpace::Camera,
                            raw::RawLightSpace::World => render::LightSpace::World,
                        },
                    })
                    .collect(),
                ambient: render::HemisphereAmbient {
                    sky: [c.sky.0, c.sky.1, c.sky.2],
                    ground: [c.ground.0, c.ground.1, c.ground.2],
                    up: Vector3::y(),
                    space: render::LightSpace::Camera,
                },
            },
        };
        let color_mode = match &self.color {
            RawColor::Clay => ColorMode::Base(render::CLAY),
            RawColor::Rgb(r, g, b) => ColorMode::Base([*r, *g, *b]),
            RawColor::Curvature(c) => ColorMode::MeanCurvature {
                range: c.range.or(rest_curvature),
            },
            RawColor::Normals => ColorMode::Normals,
        };
        RenderSettings {
            width: img.width,
            height: img.height,
            samples: img.samples,
            filter: match img.filter {
                raw::RawFilter::Box => render::Filter::Box,
                raw::RawFilter::Tent => render::Filter::Tent,
            },
            background: [
                img.background.0,
                img.background.1,
                img.background.2,
                img.background.3,
            ],
            color_mode,
            lights,
            material: self.material,
            two_sided: img.two_sided,
            overlay: render::OverlayStyle {
                width_px: self.overlay.width,
                ..render::OverlayStyle::default()
            },
        }
    }

    /// True when the camera frames each frame's own bounds instead of the sequence's.
    pub fn frames_each_frame(&self) -> bool {
        matches!(&self.camera, RawCamera::Auto(a) if a.framing == raw::Framing::Frame)
    }

    /// Whether a full render writes the shape-space panel: a `Geodesic`,
    /// `Path` or `Morph` target, or `outputs: (shape_space: true)`.
    pub fn wants_shape_space(&self) -> bool {
        self.outputs.shape_space || !self.target.is_plain()
    }

    /// The `Path` (or `Geodesic`) target's `t` at `frame` (0 at the first
    /// target, n − 1 at the last), `None` for other targets.
    pub fn path_t(&self, frame: usize) -> Option<f64> {
        match &self.target {
            SceneTarget::Path { through, t, .. } => Some(
                t.value_at(frame as f64)
                    .clamp(0.0, (through.len() - 1) as f64),
            ),
            // A `Geodesic` is a `Path` through its two ends.
            SceneTarget::Geodesic { t, .. } => Some(t.value_at(frame as f64).clamp(0.0, 1.0)),
            _ => None,
        }
    }

    /// The frames (within `1..=frames`, increasing) where any track of the
    /// scene (target parameters, `Path` t, `Morph` amount, twist, stretch,
    /// opening, camera) has a key: the keyframes the report labels.
    pub fn keyframes(&self) -> Vec<usize> {
        let mut tracks: Vec<&Track> = vec![&self.twist, &self.stretch];
        tracks.extend(self.target.params().into_iter().map(|(_, t)| t));
        if let Some(u) = &self.unfold {
            tracks.push(&u.opening);
        }
        if let RawCamera::Auto(a) = &self.camera {
            tracks.extend([&a.orbit, &a.elevation, &a.roll, &a.fov, &a.margin]);
        }
        let mut frames: Vec<usize> = tracks
            .iter()
            .filter(|t| !t.is_constant())
            .flat_map(|t| t.key_list().iter().map(|k| k.0))
            .filter(|f| f.is_finite() && *f >= 1.0 && *f <= self.frames as f64)
            .map(|f| f.round() as usize)
            .collect();
        frames.sort_unstable();
        frames.dedup();
        frames
    }
}
