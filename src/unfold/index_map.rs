//! The index map back to the input: a slit cut on the input welded by
//! exact position (copies at UV seams are one vertex of the cut) is
//! renumbered to the input's vertices. Takes the welded [`Slit`] and its
//! [`Weld`], gives the same slit in the input's numbering: a copy joins the
//! lip its own faces are on, and gets a duplicate only when its faces are
//! on both.

use super::Slit;
use crate::mesh::weld::Weld;

impl Slit {
    /// The welded slit (`self`, cut on `weld.mesh`) in the weld's input numbering.
    pub(super) fn in_input_numbering(self, weld: &Weld) -> Slit {
        let n_in = weld.input.positions.len();
        // The cut-surface vertex of each input face corner.
        let corner_output = |f: usize, k: usize| -> u32 {
            let i = weld.input.triangles[f][k];
            let w = weld.welded_of[i as usize];
            match weld.face_of[f] {
                Some(g) => {
                    let g = g as usize;
                    let j = (0..3)
                        .find(|&j| weld.mesh.triangles[g][j] == w)
                        .expect("a welded face has the welded vertices of its input faces");
                    self.triangles[g][j]
                }
                None => w,
            }
        };
        // Per input vertex: the cut vertex it is, and the other one if its faces use both.
        let mut primary: Vec<u32> = weld.welded_of.clone();
        let mut seen = vec![(false, false); n_in]; // (uses w itself, uses the duplicate of w)
        let mut other = vec![u32::MAX; n_in];
        for f in 0..weld.input.triangles.len() {
            for k in 0..3 {
                let i = weld.input.triangles[f][k] as usize;
                let o = corner_output(f, k);
                if o == weld.welded_of[i] {
                    seen[i].0 = true;
                } else {
                    seen[i].1 = true;
                    other[i] = o;
                }
            }
        }
        let mut source: Vec<u32> = (0..n_in as u32).collect();
        let mut welded_output: Vec<u32> = Vec::with_capacity(n_in);
        let mut index_map: Vec<Vec<u32>> = (0..n_in as u32).map(|v| vec![v]).collect();
        let mut duplicate = vec![u32::MAX; n_in];
        for i in 0..n_in {
            match seen[i] {
                (false, true) => primary[i] = other[i],
                (true, true) => {}
                _ => other[i] = u32::MAX,
            }
            welded_output.push(primary[i]);
        }
        for i in 0..n_in {
            if seen[i] == (true, true) {
                let k = source.len() as u32;
                source.push(i as u32);
                welded_output.push(other[i]);
                index_map[i].push(k);
                duplicate[i] = k;
            }
        }
        let triangles: Vec<[u32; 3]> = (0..weld.input.triangles.len())
            .map(|f| {
                let t = weld.input.triangles[f];
                [0, 1, 2].map(|k| {
                    let i = t[k];
                    if corner_output(f, k) == primary[i as usize] {
                        i
                    } else {
                        duplicate[i as usize]
                    }
                })
            })
            .collect();
        let slit_faces = weld
            .face_of
            .iter()
            .map(|g| g.is_some_and(|g| self.slit_faces[g as usize]))
            .collect();
        let beta = welded_output
            .iter()
            .map(|&o| self.beta[o as usize])
            .collect();
        Slit {
            straight: weld.input.positions.clone(),
            coords: weld.expand(&self.coords),
            triangles,
            source,
            index_map,
            beta,
            push: weld.expand(&self.push),
            slit_faces,
            welded_output,
            ..self
        }
    }
}
