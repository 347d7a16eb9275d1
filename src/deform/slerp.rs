//! One centerline segment's slerp between its end sections' rotations,
//! for the many swept vertices that lie in it: the rotation at a parameter
//! in [0, 1], what nalgebra's `try_slerp` gives to within a few units in
//! the last place.

use nalgebra::{Quaternion, UnitQuaternion, Vector4};

/// The slerp between two sections' rotations with what does not depend on
/// the parameter computed once: `at(t)` is `a.try_slerp(b, t, 1e-12)`
/// (nalgebra's shortest-path slerp, the same formula: the half angle's
/// cosine, arc cosine and sine are the same for every vertex of a segment;
/// adjacent sections turn by small angles, where the two sines that remain
/// are a short odd polynomial, [`sin_small`]; they are scaled by the half
/// angle's sine's reciprocal, where nalgebra divides: one rounding more).
pub(super) struct SegmentSlerp {
    from: Vector4<f64>,
    to: Vector4<f64>,
    /// `None`: the rotations are equal (`at` is `from`); `Some((hang, 1 / s_hang))` otherwise.
    half_angle: Option<(f64, f64)>,
    /// Antipodal within 1e-12: no slerp (`at` is `None`).
    undefined: bool,
}

impl SegmentSlerp {
    pub(super) fn new(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> Self {
        let from = a.coords;
        let to = if from.dot(&b.coords) < 0.0 {
            -b.coords
        } else {
            b.coords
        };
        let c_hang = from.dot(&to);
        if c_hang >= 1.0 {
            return Self {
                from,
                to,
                half_angle: None,
                undefined: false,
            };
        }
        let hang = c_hang.acos();
        let s_hang = (1.0 - c_hang * c_hang).sqrt();
        Self {
            from,
            to,
            half_angle: Some((hang, 1.0 / s_hang)),
            // nalgebra's `relative_eq!(s_hang, 0, epsilon = 1e-12)` for s_hang ≥ 0.
            undefined: s_hang <= 1e-12,
        }
    }

    #[inline]
    pub(super) fn at(&self, t: f64) -> Option<UnitQuaternion<f64>> {
        let Some((hang, inv_s_hang)) = self.half_angle else {
            return Some(UnitQuaternion::new_unchecked(Quaternion::from(self.from)));
        };
        if self.undefined {
            return None;
        }
        let (a, b) = ((1.0 - t) * hang, t * hang);
        let (sa, sb) = if hang <= SMALL {
            (sin_small(a), sin_small(b))
        } else {
            (a.sin(), b.sin())
        };
        let (ta, tb) = (sa * inv_s_hang, sb * inv_s_hang);
        let mut res = self.from.scale(ta);
        res.axpy(tb, &self.to, 1.0);
        Some(UnitQuaternion::new_unchecked(Quaternion::from(res)))
    }
}

/// Where [`sin_small`] holds to double precision.
const SMALL: f64 = 0.25;

/// sin x for |x| ≤ [`SMALL`]: the Taylor series to x¹¹ (the first term
/// left out, x¹³/13!, is below 1e-17·|x| there), a few times cheaper than
/// the library's sine, which reduces the argument first.
#[inline]
fn sin_small(x: f64) -> f64 {
    let x2 = x * x;
    x * (1.0
        + x2 * (-1.0 / 6.0
            + x2 * (1.0 / 120.0
                + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0 + x2 * (-1.0 / 39_916_800.0))))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::util::splitmix::SplitMix64;

    fn random_rotation(rng: &mut SplitMix64) -> UnitQuaternion<f64> {
        let mut u = || rng.uniform() * 2.0 - 1.0;
        UnitQuaternion::from_quaternion(Quaternion::new(u(), u(), u(), u()))
    }

    #[test]
    fn small_sine_is_the_sine() {
        for k in 0..=100_000 {
            let x = SMALL * k as f64 / 100_000.0;
            let (got, want) = (sin_small(x), x.sin());
            assert!(
                (got - want).abs() <= 2.0 * f64::EPSILON * want,
                "{x}: {got} vs {want}"
            );
            assert_eq!(sin_small(-x), -got);
        }
    }

    #[test]
    fn equals_nalgebra_slerp() {
        let mut rng = SplitMix64::new(7);
        let mut pairs = Vec::new();
        for _ in 0..2000 {
            let a = random_rotation(&mut rng);
            // Far apart, close (adjacent sections), equal, opposite signs, antipodal.
            let near = a * UnitQuaternion::from_scaled_axis(
                nalgebra::Vector3::new(1e-3, -2e-3, 5e-4) * rng.uniform(),
            );
            pairs.push((a, random_rotation(&mut rng)));
            pairs.push((a, near));
            pairs.push((a, a));
            pairs.push((a, UnitQuaternion::new_unchecked(-near.into_inner())));
        }
        let a = UnitQuaternion::identity();
        let b = UnitQuaternion::from_scaled_axis(nalgebra::Vector3::new(
            std::f64::consts::PI * 2.0,
            0.0,
            0.0,
        ));
        pairs.push((a, b));
        for (a, b) in pairs {
            let s = SegmentSlerp::new(&a, &b);
            for t in [0.0, 1e-9, 0.25, 0.5, 0.7310, 1.0 - 1e-9, 1.0] {
                let want = a.try_slerp(&b, t, 1e-12).map(|q| q.coords);
                let got = s.at(t).map(|q| q.coords);
                assert_eq!(want.is_some(), got.is_some(), "{a:?} {b:?} at {t}");
                if let (Some(w), Some(g)) = (want, got) {
                    assert!(
                        (w - g).amax() <= 4.0 * f64::EPSILON,
                        "{a:?} {b:?} at {t}: {w} vs {g}"
                    );
                }
            }
        }
    }
}
