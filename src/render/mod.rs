//! Stage 5b: a headless CPU rasterizer for any triangle mesh.
//!
//! Takes positions (f64, `#V`), triangles (`#F`), optional per-vertex
//! colours, overlay polylines, a [`Camera`] and [`RenderSettings`]; gives an
//! [`Image`] of linear, premultiplied RGBA plus per-pixel camera-space
//! distance and world-space normal, ready for
//! [`crate::output::image::write_exr`] / [`write_png`](crate::output::image::write_png).
//!
//! - [`camera`]: perspective / orthographic cameras, [`Camera::auto`] framing.
//! - `raster`: tiled, supersampled z-buffer rasterization (rayon), watertight
//!   fixed-point coverage, shading once per triangle per pixel.
//! - [`shade`]: key/fill/rim lights, hemisphere ambient, Lambert + GGX.
//! - [`colormap`]: mean curvature (cotangent Laplacian) and viridis.
//! - [`overlay`]: polylines drawn as depth-aware anti-aliased lines.
//!
//! Vertex normals are recomputed from the positions on every call (area
//! weighted), so deformed frames shade correctly. The output does not depend
//! on the number of rayon threads, bit for bit.
//!
//! ```
//! use nalgebra::{Point3, Vector3};
//! use tubemorph::render::{render, Camera, RenderSettings};
//!
//! let positions = [Point3::new(-1.0, -1.0, 0.0), Point3::new(1.0, -1.0, 0.0), Point3::new(0.0, 1.0, 0.0)];
//! let camera = Camera::perspective(Point3::new(0.0, 0.0, 5.0), Point3::origin(), Vector3::y(), 40.0);
//! let settings = RenderSettings { width: 64, height: 48, ..RenderSettings::default() };
//! let image = render(&positions, &[[0, 1, 2]], None, &[], &camera, &settings).unwrap();
//! let centre = (24 * 64 + 32) as usize;
//! assert!((image.depth[centre] - 5.0).abs() < 1e-3); // the eye is 5 units away
//! assert_eq!(image.depth[0], f32::INFINITY);
//! ```

pub mod camera;
pub mod colormap;
pub mod framing;
pub mod overlay;
mod raster;
pub mod shade;

pub use camera::{Camera, Projection, View};
pub use colormap::{curvature_range, mean_curvature, viridis};
pub use framing::{bounds, union_bounds};
pub use overlay::{OverlayStyle, Polyline};
pub use shade::{HemisphereAmbient, Light, LightRig, LightSpace, Material};

use nalgebra::Point3;

/// Errors from rendering and image output.
///
/// ```
/// use nalgebra::{Point3, Vector3};
/// use tubemorph::render::{render, Camera, RenderError, RenderSettings};
///
/// let positions = [Point3::origin(), Point3::new(1.0, 0.0, 0.0)];
/// let camera = Camera::perspective(Point3::new(0.0, 0.0, 5.0), Point3::origin(), Vector3::y(), 40.0);
/// let err = render(&positions, &[[0, 1, 7]], None, &[], &camera, &RenderSettings::default());
/// assert!(matches!(err, Err(RenderError::BadTriangle { triangle: 0, index: 7, .. })));
/// ```
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// A setting is out of range; the message repeats the value.
    #[error("invalid render settings: {0}")]
    Settings(String),
    /// The camera cannot form an image (eye on target, up along the view, …).
    #[error("invalid camera: {0}")]
    Camera(String),
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index}, but there are {vertices} vertices")]
    BadTriangle {
        triangle: usize,
        index: u32,
        vertices: usize,
    },
    /// A vertex position is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFiniteVertex { vertex: usize },
    /// An overlay point is NaN or infinite.
    #[error("overlay polyline {polyline}, point {point} has a non-finite coordinate")]
    NonFiniteOverlay { polyline: usize, point: usize },
    /// `ColorMode::VertexColors` without colours, or with the wrong count.
    #[error("vertex colours: expected {expected}, got {got}")]
    VertexColors { expected: usize, got: usize },
}

/// How the mesh's albedo is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ColorMode {
    /// One linear-RGB albedo for the whole mesh.
    Base([f32; 3]),
    /// The `vertex_colors` passed to [`render`] (linear RGB, one per vertex).
    VertexColors,
    /// Signed mean curvature through viridis, over `range` (low, high) in
    /// 1/length; `None` picks the 2nd–98th percentile of this frame. Fix the
    /// range across a sequence to compare frames.
    MeanCurvature { range: Option<(f32, f32)> },
    /// Unlit world-space normals as a normal map (`½ n + ½`).
    Normals,
}

/// The default clay albedo.
pub const CLAY: [f32; 3] = [0.62, 0.45, 0.34];

/// Pixel reconstruction filter over the samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Filter {
    /// Each pixel averages its own samples.
    Box,
    /// A tent of radius one pixel: samples of the neighbouring pixels count
    /// with weight (1 − |dx|)(1 − |dy|). Softer edges, slightly blurrier.
    Tent,
}

/// Everything about a render except geometry and camera.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    /// Image size in pixels, 1..=16384 each, at most
    /// [`MAX_IMAGE_PIXELS`](crate::limits::MAX_IMAGE_PIXELS) in all.
    pub width: u32,
    pub height: u32,
    /// Samples per pixel, 1..=64 (1, 4, 16 are the usual choices).
    pub samples: u32,
    pub filter: Filter,
    /// Linear RGBA with straight alpha, seen where no surface is.
    pub background: [f32; 4],
    pub color_mode: ColorMode,
    pub lights: LightRig,
    pub material: Material,
    /// Rasterize back faces too, shaded with the normal turned to the viewer
    /// (shows the inside of an open tube). `false` culls them.
    pub two_sided: bool,
    pub overlay: OverlayStyle,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 1280,
            height: 720,
            samples: 4,
            filter: Filter::Box,
            background: [0.04, 0.045, 0.05, 1.0],
            color_mode: ColorMode::Base(CLAY),
            lights: LightRig::default(),
            material: Material::default(),
            two_sided: true,
            overlay: OverlayStyle::default(),
        }
    }
}

/// A rendered frame. Pixels are stored row by row from the top-left corner.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// Linear RGB premultiplied by alpha, and alpha, over the settings'
    /// background (what previews and contact sheets show), `width × height`.
    pub rgba: Vec<[f32; 4]>,
    /// The same frame over a transparent background: linear RGB
    /// premultiplied by coverage, and coverage as alpha (0 where no surface
    /// or overlay is, 1 where every sample hit one), `width × height`. What
    /// the EXR holds, so a compositor can lay it over a plate.
    pub rgba_clear: Vec<[f32; 4]>,
    /// Distance from the eye to the surface in world units (perspective; the
    /// distance from the eye plane for orthographic cameras), +∞ where no
    /// surface is. Taken from the triangle covering most of the pixel.
    pub depth: Vec<f32>,
    /// Unit world-space shading normal, turned towards the viewer; zero
    /// where no surface is.
    pub normal: Vec<[f32; 3]>,
    /// The camera as OpenEXR's standard attributes (row-vector matrices,
    /// `p' = p · M`): world → camera space (x right, y up, +z the viewing
    /// direction, origin at the eye) and world → NDC ((0, 0) the top-left,
    /// (1, 1) the bottom-right corner; divide by w, drop z).
    pub world_to_camera: [[f32; 4]; 4],
    pub world_to_ndc: [[f32; 4]; 4],
}

impl Image {
    /// Index of pixel `(x, y)` in the buffers.
    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width as usize + x as usize
    }

    /// Number of pixels with a surface (finite depth).
    pub fn covered_pixels(&self) -> usize {
        self.depth.iter().filter(|d| d.is_finite()).count()
    }
}

impl RenderSettings {
    /// Check the settings on their own (sizes, samples, ranges), as
    /// [`render`] does first; useful before loading a large mesh.
    ///
    /// # Errors
    /// [`RenderError::Settings`] repeating the offending value.
    pub fn validate(&self) -> Result<(), RenderError> {
        let s = self;
        crate::limits::check_image(s.width, s.height, s.samples)
            .map_err(|e| RenderError::Settings(e.to_string()))?;
        if s.background.iter().any(|x| !x.is_finite()) {
            return Err(RenderError::Settings(format!(
                "background {:?} must be finite",
                s.background
            )));
        }
        if let ColorMode::MeanCurvature {
            range: Some((lo, hi)),
        } = s.color_mode
        {
            if !(lo.is_finite() && hi.is_finite() && hi > lo) {
                return Err(RenderError::Settings(format!(
                    "curvature range ({lo}, {hi}) must be finite with low < high"
                )));
            }
        }
        if !(s.overlay.width_px.is_finite()
            && s.overlay.width_px >= 0.0
            && s.overlay.width_px <= 256.0)
        {
            return Err(RenderError::Settings(format!(
                "overlay width {} px must be in [0, 256]",
                s.overlay.width_px
            )));
        }
        Ok(())
    }
}

fn validate(
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    vertex_colors: Option<&[[f32; 3]]>,
    overlay: &[Polyline],
    settings: &RenderSettings,
) -> Result<(), RenderError> {
    let s = settings;
    s.validate()?;
    if positions.len() > u32::MAX as usize || triangles.len() >= u32::MAX as usize {
        return Err(RenderError::Settings(format!(
            "{} vertices and {} triangles exceed the u32 index range",
            positions.len(),
            triangles.len()
        )));
    }
    if let Some(v) = positions
        .iter()
        .position(|p| p.coords.iter().any(|x| !x.is_finite()))
    {
        return Err(RenderError::NonFiniteVertex { vertex: v });
    }
    let nv = positions.len();
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&i) = tri.iter().find(|&&i| i as usize >= nv) {
            return Err(RenderError::BadTriangle {
                triangle: t,
                index: i,
                vertices: nv,
            });
        }
    }
    if matches!(s.color_mode, ColorMode::VertexColors) {
        let got = vertex_colors.map_or(0, <[_]>::len);
        if got != nv {
            return Err(RenderError::VertexColors { expected: nv, got });
        }
    }
    for (l, line) in overlay.iter().enumerate() {
        if let Some(p) = line
            .points
            .iter()
            .position(|p| p.coords.iter().any(|x| !x.is_finite()))
        {
            return Err(RenderError::NonFiniteOverlay {
                polyline: l,
                point: p,
            });
        }
    }
    Ok(())
}

/// Render one mesh (plus overlay lines) from `camera` into an [`Image`].
///
/// `positions`: one per vertex, `#V`; `triangles`: vertex indices, `#F`,
/// counter-clockwise seen from outside for outward normals (only the sign of
/// mean curvature and the culled side when `two_sided` is off depend on it);
/// `vertex_colors`: linear RGB, `#V`, used by [`ColorMode::VertexColors`];
/// `overlay`: polylines drawn over the mesh. The aspect ratio of the image
/// is `width / height`; the camera's field of view is vertical.
///
/// # Errors
/// [`RenderError::Settings`], [`RenderError::Camera`],
/// [`RenderError::BadTriangle`], [`RenderError::NonFiniteVertex`],
/// [`RenderError::NonFiniteOverlay`] and [`RenderError::VertexColors`]
/// name what is wrong; nothing is rendered then.
pub fn render(
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    vertex_colors: Option<&[[f32; 3]]>,
    overlay: &[Polyline],
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<Image, RenderError> {
    validate(positions, triangles, vertex_colors, overlay, settings)?;
    let camera_from_world = camera.camera_from_world()?;
    let (w, h) = (settings.width as i32, settings.height as i32);
    let proj = match camera.projection {
        Projection::Perspective { fov_y_deg } => camera::Proj {
            perspective: true,
            cx: 0.5 * f64::from(w),
            cy: 0.5 * f64::from(h),
            f: 0.5 * f64::from(h) / (0.5 * fov_y_deg.to_radians()).tan(),
        },
        Projection::Orthographic { height } => camera::Proj {
            perspective: false,
            cx: 0.5 * f64::from(w),
            cy: 0.5 * f64::from(h),
            f: f64::from(h) / height,
        },
    };
    let bg = settings.background;
    let target = raster::Target {
        width: w,
        height: h,
        filter: settings.filter,
        offsets: raster::sample_offsets(settings.samples),
        near: camera.near,
        two_sided: settings.two_sided,
        // Rendered over nothing: coverage; the background is laid under it after.
        background: [0.0; 4],
    };
    let bg_premultiplied = [bg[0] * bg[3], bg[1] * bg[3], bg[2] * bg[3], bg[3]];

    let (cam64, cam32) = raster::to_camera(positions, &camera_from_world, &camera.eye);
    let cam_nrm = raster::vertex_normals(&cam64, triangles);
    let albedo = match settings.color_mode {
        ColorMode::Base(c) => raster::Albedo::Constant(c),
        ColorMode::VertexColors => {
            raster::Albedo::PerVertex(vertex_colors.unwrap_or_default().to_vec())
        }
        ColorMode::MeanCurvature { range } => {
            raster::Albedo::PerVertex(colormap::curvature_colors(positions, triangles, range))
        }
        ColorMode::Normals => raster::Albedo::Normals,
    };
    let r = camera_from_world;
    let world_from_camera = [0, 1, 2].map(|row| [0, 1, 2].map(|c| r[(row, c)] as f32));
    let shade_data = raster::ShadeData {
        triangles,
        cam_pos: cam32,
        cam_nrm,
        albedo,
        shader: shade::Shader::new(&settings.lights, &settings.material, &camera_from_world),
        world_from_camera,
        proj,
    };

    let tris = raster::setup_triangles(&target, &proj, &shade_data.cam_pos, &cam64, triangles);
    let tri_bins = raster::Bins::new(w, h, tris.entries.iter().map(|e| e.bbox), target.apron());
    let segments = overlay::setup_segments(
        overlay,
        &camera_from_world,
        &camera.eye,
        &proj,
        camera.near,
        0.5 * settings.overlay.width_px,
    );
    let seg_bins = raster::Bins::new(w, h, segments.iter().map(|s| s.bbox), 0);
    let npix = settings.width as usize * settings.height as usize;
    let (world_to_camera, world_to_ndc) = exr_camera(
        &camera_from_world,
        &camera.eye,
        &proj,
        settings.width,
        settings.height,
    );
    let mut image = Image {
        width: settings.width,
        height: settings.height,
        rgba: vec![[0.0; 4]; npix],
        rgba_clear: vec![target.background; npix],
        depth: vec![f32::INFINITY; npix],
        normal: vec![[0.0; 3]; npix],
        world_to_camera,
        world_to_ndc,
    };
    raster::render_tiles(
        &target,
        &tris,
        &tri_bins,
        &shade_data,
        &segments,
        &seg_bins,
        &settings.overlay,
        &mut image.rgba_clear,
        &mut image.depth,
        &mut image.normal,
        // The background under the frame.
        (&mut image.rgba, bg_premultiplied),
    );
    Ok(image)
}

/// OpenEXR's `worldToCamera` and `worldToNDC` for a camera (row-vector
/// convention). Our camera space looks along −z; OpenEXR's along +z.
fn exr_camera(
    camera_from_world: &nalgebra::Matrix3<f64>,
    eye: &Point3<f64>,
    proj: &camera::Proj,
    width: u32,
    height: u32,
) -> ([[f32; 4]; 4], [[f32; 4]; 4]) {
    use nalgebra::Matrix4;
    let flip = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, -1.0));
    let a = flip * camera_from_world;
    let b = -(a * eye.coords);
    let mut view = Matrix4::<f64>::identity();
    view.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
    view.fixed_view_mut::<3, 1>(0, 3).copy_from(&b);
    // Raster (X, Y) = (cx ± f·x/z) in pixels, NDC = raster / size.
    let (w, h) = (f64::from(width), f64::from(height));
    let (fx, fy) = (proj.f / w, proj.f / h);
    let (ox, oy) = (proj.cx / w, proj.cy / h);
    let ndc = if proj.perspective {
        Matrix4::new(
            fx, 0.0, ox, 0.0, //
            0.0, -fy, oy, 0.0, //
            0.0, 0.0, 1.0, 0.0, //
            0.0, 0.0, 1.0, 0.0,
        )
    } else {
        Matrix4::new(
            fx, 0.0, 0.0, ox, //
            0.0, -fy, 0.0, oy, //
            0.0, 0.0, 1.0, 0.0, //
            0.0, 0.0, 0.0, 1.0,
        )
    } * view;
    // Column-vector matrices to OpenEXR's rows: the transpose.
    let rows = |m: &Matrix4<f64>| [0, 1, 2, 3].map(|i| [0, 1, 2, 3].map(|j| m[(j, i)] as f32));
    (rows(&view), rows(&ndc))
}
