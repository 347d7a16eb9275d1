//! Skeleton of the built-in corrugated hose at a given number of vertices around.
use tubemorph::skeleton::{extract_skeleton, SkeletonSettings};
fn main() {
    let around: usize = std::env::args()
        .nth(1)
        .and_then(|x| x.parse().ok())
        .unwrap_or(40);
    let mesh = tubemorph::scene::builtin::Hose {
        around,
        ..Default::default()
    }
    .mesh();
    let s = extract_skeleton(&mesh, &SkeletonSettings::default()).unwrap();
    println!(
        "around {around}: length {:.2} r {:.3} viol {} interp {}",
        s.length(),
        s.stats.typical_radius,
        s.stats.violating_sections_before,
        s.stats.interpolated_sections
    );
}
