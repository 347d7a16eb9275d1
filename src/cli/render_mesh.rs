//! `tubemorph render-mesh MESH --out IMG.(exr|png)`: render one mesh file
//! with an automatic camera.
use anyhow::{bail, Context};
use nalgebra::Vector3;
use std::path::PathBuf;
use tubemorph::render::{self, Camera, ColorMode, Filter, RenderSettings, View};
use tubemorph::sandbox::Sandbox;

/// Render one mesh to an EXR or PNG image.
#[derive(clap::Args, Debug)]
pub struct RenderMeshArgs {
    /// The mesh file (.obj, .ply, .stl, .off, .gltf, .glb).
    pub mesh: PathBuf,
    /// Output image; .exr (linear RGBA, Z, N) or .png (tone-mapped sRGB preview).
    #[arg(long)]
    pub out: PathBuf,
    /// Image width in pixels.
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 720)]
    pub height: u32,
    /// Samples per pixel (1, 4, 16, … up to 64).
    #[arg(long, default_value_t = 4)]
    pub samples: u32,
    /// View direction: front, back, left, right, top, bottom, iso, or a
    /// direction "x,y,z" the camera looks along.
    #[arg(long, default_value = "iso")]
    pub view: String,
    /// Up vector "x,y,z" (default: the view's own).
    #[arg(long)]
    pub up: Option<String>,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 35.0)]
    pub fov: f64,
    /// Empty border around the mesh, as a fraction of the half frame.
    #[arg(long, default_value_t = 0.08)]
    pub margin: f64,
    /// Colour: base, curvature, normals, or a linear RGB albedo "r,g,b".
    #[arg(long, default_value = "base")]
    pub color: String,
    /// Fixed mean-curvature colour range "low,high" (with --color curvature).
    #[arg(long)]
    pub curvature_range: Option<String>,
    /// Pixel filter: box or tent.
    #[arg(long, default_value = "box")]
    pub filter: String,
    /// Background as linear "r,g,b,a".
    #[arg(long)]
    pub background: Option<String>,
    /// Cull back faces instead of shading them (open tubes look hollow).
    #[arg(long)]
    pub one_sided: bool,
}

fn parse_floats(what: &str, text: &str, n: usize) -> anyhow::Result<Vec<f64>> {
    let v: Result<Vec<f64>, _> = text.split(',').map(|s| s.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if v.len() == n && v.iter().all(|x| x.is_finite()) => Ok(v),
        _ => bail!("{what} '{text}': expected {n} comma-separated numbers"),
    }
}

fn parse_vector(what: &str, text: &str) -> anyhow::Result<Vector3<f64>> {
    let v = parse_floats(what, text, 3)?;
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// Run `render-mesh`.
pub fn run(args: &RenderMeshArgs, sandbox: &Sandbox) -> anyhow::Result<()> {
    if !(args.fov.is_finite() && args.fov > 0.0 && args.fov < 180.0) {
        bail!(
            "--fov must be a number of degrees in (0, 180), got {}",
            args.fov
        );
    }
    if !(args.margin.is_finite() && (0.0..1.0).contains(&args.margin)) {
        bail!("--margin must be a fraction in [0, 1), got {}", args.margin);
    }
    let (view_dir, default_up) = match View::parse(&args.view) {
        Some(v) => v.direction_and_up(),
        None => {
            let d = parse_vector("--view", &args.view).context(
                "--view must be front, back, left, right, top, bottom, iso or \"x,y,z\"",
            )?;
            if d.norm() == 0.0 {
                bail!("--view '{}': the direction is zero", args.view);
            }
            (d, Vector3::y())
        }
    };
    let up = match &args.up {
        Some(u) => parse_vector("--up", u)?,
        None => default_up,
    };
    let color_mode = match args.color.to_ascii_lowercase().as_str() {
        "base" => ColorMode::Base(render::CLAY),
        "curvature" => {
            let range = match &args.curvature_range {
                Some(r) => {
                    let v = parse_floats("--curvature-range", r, 2)?;
                    Some((v[0] as f32, v[1] as f32))
                }
                None => None,
            };
            ColorMode::MeanCurvature { range }
        }
        "normals" => ColorMode::Normals,
        other => {
            let v = parse_floats("--color", other, 3)
                .context("--color must be base, curvature, normals or \"r,g,b\"")?;
            ColorMode::Base([v[0] as f32, v[1] as f32, v[2] as f32])
        }
    };
    let filter = match args.filter.to_ascii_lowercase().as_str() {
        "box" => Filter::Box,
        "tent" => Filter::Tent,
        other => bail!("--filter '{other}': expected box or tent"),
    };
    let mut settings = RenderSettings {
        width: args.width,
        height: args.height,
        samples: args.samples,
        filter,
        color_mode,
        two_sided: !args.one_sided,
        ..RenderSettings::default()
    };
    if let Some(bg) = &args.background {
        let v = parse_floats("--background", bg, 4)?;
        settings.background = [v[0] as f32, v[1] as f32, v[2] as f32, v[3] as f32];
    }
    match args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png" | "exr") => {}
        _ => bail!(
            "{}: unsupported output format (expected .png or .exr)",
            args.out.display()
        ),
    }

    settings.validate()?;

    let loaded = tubemorph::mesh::load_mesh_in(&args.mesh, sandbox)?;
    // The welded surface: no shading crease or colour seam at UV seams.
    let weld =
        tubemorph::mesh::Weld::new(&loaded.mesh, tubemorph::mesh::weld::DEFAULT_WELD_TOLERANCE);
    let mesh = &weld.mesh;
    for note in &loaded.notes {
        super::note(&format!("{}: {note}", args.mesh.display()));
    }
    super::report::check_outputs(sandbox, &[("--out", Some(&args.out))])?;
    if mesh.positions().is_empty() {
        bail!("{}: the mesh has no vertices", args.mesh.display());
    }
    let aspect = f64::from(args.width.max(1)) / f64::from(args.height.max(1));
    let camera = Camera::auto_points(
        mesh.positions(),
        view_dir,
        up,
        args.fov,
        aspect,
        args.margin,
    );
    let image = render::render(
        mesh.positions(),
        mesh.triangles(),
        None,
        &[],
        &camera,
        &settings,
    )
    .with_context(|| format!("rendering {}", args.mesh.display()))?;
    tubemorph::output::image::write_image(&args.out, &image)
        .with_context(|| format!("writing {}", args.out.display()))?;
    Ok(())
}
