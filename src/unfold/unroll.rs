//! The unrolling: a [`Slit`] and an opening in [0, 1] → the cut mesh's
//! positions, cheaply, once per animation frame (the map is in the
//! module's documentation, [`super`]).

use super::{clamp_opening, wrap, Slit};
use nalgebra::Point3;

/// The cut mesh's positions at `opening` (clamped to [0, 1]; NaN counts as
/// 0), `#V_out` = `#V + duplicated_vertices()`: the input's vertices first,
/// in their order, then the duplicates. `opening = 0` gives the straightened
/// positions exactly (duplicates on their originals); `opening = 1` the
/// wall on the half-cylinder of radius 2R, each vertex off it by its relief.
pub fn unfold_positions(slit: &Slit, opening: f64) -> Vec<Point3<f64>> {
    let o = clamp_opening(opening);
    if o == 0.0 {
        return slit
            .source
            .iter()
            .map(|&v| slit.straight[v as usize])
            .collect();
    }
    let (t, d, e) = (slit.frame.t, slit.bottom, slit.across);
    let r = slit.mean_radius;
    let shift = -d * (o * r);
    let k = o / (1.0 + o);
    slit.source
        .iter()
        .zip(&slit.beta)
        .map(|(&v, &beta)| {
            let v = v as usize;
            let c = &slit.coords[v];
            let beta0 = wrap(beta);
            // The vertex's radial direction, and the same turned by Δ = β′ − β about the axis.
            let w = d * beta0.cos() + e * beta0.sin();
            let (sin, cos) = (-beta * k).sin_cos();
            let turned = w * cos + t.cross(&w) * sin;
            let rho = c.rho + o * r * slit.push[v];
            slit.straight[v] + shift + turned * rho - w * c.rho
        })
        .collect()
}
