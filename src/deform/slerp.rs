//! One centerline segment's slerp between its end sections' rotations,
//! for the many swept vertices that lie in it: the rotation at a parameter
//! in [0, 1], bit for bit what nalgebra's `try_slerp` gives.

use nalgebra::{Quaternion, UnitQuaternion, Vector4};

/// The slerp between two sections' rotations with what does not depend on
/// the parameter computed once: `at(t)` is, bit for bit,
/// `a.try_slerp(b, t, 1e-12)` (nalgebra's shortest-path slerp: the half
/// angle's cosine, arc cosine and sine are the same for every vertex of a
/// segment, so each vertex pays two sines instead of a dot product, an arc
/// cosine, a square root and two sines).
pub(super) struct SegmentSlerp {
    from: Vector4<f64>,
    to: Vector4<f64>,
    /// `None`: the rotations are equal (`at` is `from`); `Some((hang, s_hang))` otherwise.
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
            half_angle: Some((hang, s_hang)),
            // nalgebra's `relative_eq!(s_hang, 0, epsilon = 1e-12)` for s_hang ≥ 0.
            undefined: s_hang <= 1e-12,
        }
    }

    pub(super) fn at(&self, t: f64) -> Option<UnitQuaternion<f64>> {
        let Some((hang, s_hang)) = self.half_angle else {
            return Some(UnitQuaternion::new_unchecked(Quaternion::from(self.from)));
        };
        if self.undefined {
            return None;
        }
        let ta = ((1.0 - t) * hang).sin() / s_hang;
        let tb = (t * hang).sin() / s_hang;
        let mut res = self.from.scale(ta);
        res.axpy(tb, &self.to, 1.0);
        Some(UnitQuaternion::new_unchecked(Quaternion::from(res)))
    }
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
    fn equals_nalgebra_slerp_bit_for_bit() {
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
                assert_eq!(
                    want.map(|v| v.map(f64::to_bits)),
                    got.map(|v| v.map(f64::to_bits)),
                    "{a:?} {b:?} at {t}"
                );
            }
        }
    }
}
