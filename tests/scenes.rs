#[test]
fn dbg_morph() {
    use tubemorph::scene::Scene;
    let scene = Scene::load("scenes/colon_straighten.ron".as_ref()).unwrap();
    let p = tubemorph::sequence::prepare(scene).unwrap();
    for k in 1..4 {
        let params = p.scene.frame(k);
        let (c, f) = p.scene.target_skeleton(&p.rig, &params).unwrap();
        let bad = c
            .iter()
            .position(|q| !q.coords.iter().all(|x| x.is_finite()));
        let badf = f
            .iter()
            .position(|q| !q.t.iter().chain(q.u.iter()).all(|x| x.is_finite()));
        eprintln!(
            "frame {k}: {:?} bad pt {bad:?} bad frame {badf:?} n {}",
            params.target,
            c.len()
        );
        let (a, _) = p
            .rig
            .target_skeleton(
                &tubemorph::curve::target::ResolvedTarget::Source,
                &|_| 0.0,
                1.0,
            )
            .unwrap();
        eprintln!("src first {:?} {:?}", a[0], a[1]);
    }
}
