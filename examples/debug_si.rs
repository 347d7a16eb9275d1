use std::path::Path;
use tubemorph::curve::Target;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::{intersect, load_mesh};
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let target = std::env::args().nth(2).unwrap_or("Line()".into());
    let m = load_mesh(Path::new(&path)).unwrap().mesh;
    let rig = Rig::build(&m, &RigSettings::default()).unwrap();
    let t = Target::parse(&target)
        .unwrap()
        .load_files(Path::new("."))
        .unwrap();
    let out = rig.deform(&t, &|_| 0.0, 1.0).unwrap();
    let region = rig.region_of_vertices();
    let mut fixed_seg = vec![None; m.positions.len()];
    for f in rig.fixed_vertices() {
        fixed_seg[f.vertex as usize] = Some(f.segment);
    }
    let rest_pairs: std::collections::HashSet<(u32, u32)> =
        intersect::intersecting_pairs(&m.positions, &m.triangles)
            .into_iter()
            .collect();
    let idx = tubemorph::mesh::spatial::PointIndex::new(&rig.skeleton.centerline);
    let centroid = |p: &[nalgebra::Point3<f64>], f: u32| {
        let t = m.triangles[f as usize];
        nalgebra::Point3::from(
            (p[t[0] as usize].coords + p[t[1] as usize].coords + p[t[2] as usize].coords) / 3.0,
        )
    };
    let r = rig.skeleton.stats.typical_radius;
    let mut kinds = std::collections::BTreeMap::new();
    let mut near_interp = 0;
    let mut total = 0;
    for (f, g) in intersect::intersecting_pairs(&out.positions, &m.triangles)
        .into_iter()
        .filter(|p| !rest_pairs.contains(p))
    {
        let st = |f: u32| {
            let mut v: Vec<char> = m.triangles[f as usize]
                .iter()
                .map(|&v| match (fixed_seg[v as usize], region[v as usize]) {
                    (Some(_), _) => 'F',
                    (None, Some(_)) => 'u',
                    _ => 'r',
                })
                .collect();
            v.sort();
            v.into_iter().collect::<String>()
        };
        let (cf, cg) = (centroid(&m.positions, f), centroid(&m.positions, g));
        let sf = idx.nearest(&cf).unwrap().0;
        let sg = idx.nearest(&cg).unwrap().0;
        let far = if sf.abs_diff(sg) > 5 { "far" } else { "near" };
        let mut a = [st(f), st(g)];
        a.sort();
        *kinds
            .entry(format!("{} {} {}", a[0], a[1], far))
            .or_insert(0) += 1;
        total += 1;
        let interp = |s: usize| {
            (s.saturating_sub(3)..(s + 4).min(rig.skeleton.sections.len()))
                .any(|i| rig.skeleton.sections[i].interpolated)
        };
        if interp(sf) || interp(sg) {
            near_interp += 1;
        }
        let _ = (r, cg);
    }
    println!("{path}: {total} new pairs, {near_interp} within 3 sections of an interpolated one; kinds {kinds:?}");
    println!(
        "regions {} largest {} fixed {}",
        rig.stats.regions, rig.stats.largest_region, rig.stats.fixed_vertices
    );
}
