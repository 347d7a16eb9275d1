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
    let before = intersect::self_intersecting_faces(&m.positions, &m.triangles);
    {
        let loc = tubemorph::deform::sweep::SweepLocator::new(&rig.skeleton);
        let (cl, fr) = rig.target_skeleton(&t, &|_| 0.0, 1.0).unwrap();
        let mo = rig.section_motions(&cl, &fr);
        let n = cl.len();
        let mut sw = out.positions.clone();
        let mut unlocated = 0;
        for v in 0..m.positions.len() {
            if !rig.skeleton.in_tube[v] {
                continue;
            }
            match loc.locate(&m.positions[v]) {
                Some((i, w)) => {
                    let j = (i + 1).min(n - 1);
                    let c = rig.skeleton.centerline[i]
                        + (rig.skeleton.centerline[j] - rig.skeleton.centerline[i]) * w;
                    let c2 = cl[i] + (cl[j] - cl[i]) * w;
                    let q = mo[i]
                        .rotation
                        .try_slerp(&mo[j].rotation, w, 1e-12)
                        .unwrap_or(mo[i].rotation);
                    sw[v] = c2 + q * (m.positions[v] - c);
                }
                None => unlocated += 1,
            }
        }
        println!(
            "sweep: unlocated {unlocated}, new self-intersecting faces {}",
            intersect::new_self_intersecting_faces(&m.positions, &sw, &m.triangles)
        );
    }
    let after = intersect::self_intersecting_faces(&out.positions, &m.triangles);
    let region = rig.region_of_vertices();
    let mut fixed_seg = vec![None; m.positions.len()];
    for f in rig.fixed_vertices() {
        fixed_seg[f.vertex as usize] = Some(f.segment);
    }
    let idx = tubemorph::mesh::spatial::PointIndex::new(&rig.skeleton.centerline);
    let mut n_fixed = 0;
    let mut n_free = 0;
    let mut bad_assign = 0;
    let mut sections_hit = std::collections::BTreeMap::new();
    for f in 0..m.triangles.len() {
        if after[f] && !before[f] {
            for &v in &m.triangles[f] {
                let v = v as usize;
                let near = idx.nearest(&m.positions[v]).unwrap().0;
                *sections_hit.entry(near / 10 * 10).or_insert(0) += 1;
                match fixed_seg[v] {
                    Some(s) => {
                        n_fixed += 1;
                        if (s as i64 - near as i64).abs() > 3 {
                            bad_assign += 1;
                        }
                    }
                    None => n_free += 1,
                }
            }
        }
    }
    println!("new faces: corners fixed {n_fixed} free {n_free}; fixed assigned >3 sections from nearest centerline point: {bad_assign}");
    println!("by nearest section (bins of 10): {:?}", sections_hit);
    let s = &rig.skeleton;
    for (i, sec) in s.sections.iter().enumerate() {
        if sec.interpolated || sec.loop_points.len() < 3 {
            print!("{i}{} ", if sec.interpolated { "i" } else { "e" });
        }
    }
    println!();
    println!(
        "regions {} largest {}",
        rig.stats.regions, rig.stats.largest_region
    );
    let rest_pairs: std::collections::HashSet<(u32, u32)> =
        intersect::intersecting_pairs(&m.positions, &m.triangles)
            .into_iter()
            .collect();
    let centroid = |p: &[nalgebra::Point3<f64>], f: u32| {
        let t = m.triangles[f as usize];
        nalgebra::Point3::from(
            (p[t[0] as usize].coords + p[t[1] as usize].coords + p[t[2] as usize].coords) / 3.0,
        )
    };
    let r = rig.skeleton.stats.typical_radius;
    for (f, g) in intersect::intersecting_pairs(&out.positions, &m.triangles)
        .into_iter()
        .filter(|p| !rest_pairs.contains(p))
        .take(12)
    {
        let (cf, cg) = (centroid(&m.positions, f), centroid(&m.positions, g));
        let sf = idx.nearest(&cf).unwrap().0;
        let sg = idx.nearest(&cg).unwrap().0;
        let st = |f: u32| {
            m.triangles[f as usize]
                .iter()
                .map(|&v| match (fixed_seg[v as usize], region[v as usize]) {
                    (Some(_), _) => 'F',
                    (None, Some(_)) => 'u',
                    _ => 'r',
                })
                .collect::<String>()
        };
        for &v in m.triangles[f as usize]
            .iter()
            .chain(m.triangles[g as usize].iter())
        {
            if let Some(fv) = rig.fixed_vertices().iter().find(|x| x.vertex == v) {
                let sec = &rig.skeleton.sections[fv.segment as usize];
                print!(
                    "[v{v} seg {} w {:.2} off {:.2}] ",
                    fv.segment,
                    fv.weight,
                    (m.positions[v as usize] - sec.center).dot(&sec.normal) / rig.skeleton.spacing
                );
            } else {
                let sec = &rig.skeleton.sections[sf];
                print!(
                    "[v{v} free, plane offset from {sf}: {:.2}] ",
                    (m.positions[v as usize] - sec.center).dot(&sec.normal) / rig.skeleton.spacing
                );
            }
        }
        println!();
        println!("pair {f} {g}: rest distance {:.3} r, sections {sf} {sg}, status {} {}, regions {:?} {:?}", (cf - cg).norm() / r, st(f), st(g), m.triangles[f as usize].map(|v| region[v as usize]), m.triangles[g as usize].map(|v| region[v as usize]));
    }
}
#[allow(dead_code)]
pub fn pairs(path: &str) {}
