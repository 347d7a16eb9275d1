//! What the timing binaries share: process CPU time and peak memory from
//! `/proc/self`, and the arguments after cargo's own (`cargo bench` passes
//! `--bench` to every bench binary).

/// CPU seconds this process has used (user + system), from /proc/self/stat.
#[allow(dead_code)]
pub fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit_once(')')
        .map_or(vec![], |(_, rest)| rest.split_whitespace().collect());
    let tick = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (tick(11) + tick(12)) / 100.0
}

/// This process's peak resident memory so far, in MB (`VmHWM`).
#[allow(dead_code)]
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The command-line arguments that are not flags (cargo bench adds `--bench`).
#[allow(dead_code)]
pub fn plain_args() -> Vec<String> {
    std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect()
}

/// A scene's text (as the file `name`) prepared and rendered into a
/// temporary folder, which is removed after: the prepared scene, the
/// render's summary and the preparation's seconds.
#[allow(dead_code)]
pub fn render_in_temp(
    text: &str,
    name: &str,
    images: bool,
) -> (
    tubemorph::sequence::Prepared,
    tubemorph::sequence::Summary,
    f64,
) {
    let scene =
        tubemorph::scene::Scene::parse(text, std::path::Path::new(name)).expect("bench scene");
    let out = std::env::temp_dir().join(format!("tubemorph-bench-{}", std::process::id()));
    let t = std::time::Instant::now();
    let prepared = tubemorph::sequence::prepare(scene).expect("rig");
    let prepare_s = t.elapsed().as_secs_f64();
    let options = tubemorph::sequence::RenderOptions {
        out_dir: out.clone(),
        range: None,
        images,
        shard: None,
    };
    let summary = prepared.render(&options, &mut |_| {}).expect("render");
    let _ = std::fs::remove_dir_all(&out);
    (prepared, summary, prepare_s)
}
