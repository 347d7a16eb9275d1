//! Keyframe tracks: every numeric scene parameter is a constant or a list
//! of `(frame, value)` keys with an interpolation.
//!
//! In a scene a track is written as a number (`3.0`) or as
//! `Keys([(1, 6.0), (48, 1.5)], Smooth)`; the interpolation may be left out
//! (`Keys([(1, 0.0), (24, 90.0)])` is `Linear`). Frame times are frame
//! numbers (frame 1 is the first frame of the sequence, fractional times are
//! allowed) and must strictly increase.
//!
//! Before the first key a track holds the first value, after the last key
//! the last value. Between keys `k` and `k + 1`, with `u ∈ [0, 1]` the
//! fraction of the way from `t_k` to `t_{k+1}`:
//!
//! - `Step`: `v_k` (the value jumps at each key).
//! - `Linear`: `(1 − u) v_k + u v_{k+1}`.
//! - `EaseInOut`: `v_k + (v_{k+1} − v_k)(3u² − 2u³)`: each segment starts
//!   and stops with zero slope.
//! - `Smooth`: a C¹ piecewise cubic Hermite through the keys with the
//!   monotonicity-preserving slopes of Fritsch & Carlson (1980), "Monotone
//!   piecewise cubic interpolation" (the PCHIP weights of Fritsch & Butland
//!   for uneven spacing): interior slopes are a weighted harmonic mean of the
//!   neighbouring secant slopes, zero where the keys turn; the end slopes are
//!   zero, so the track is C¹ across the held ends too.
//!
//! Every mode stays within the range of the key values (no overshoot), so a
//! track whose keys are all positive is positive at every frame: the scene
//! validates parameter ranges on the keys alone.

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use std::fmt;

/// How a track interpolates between keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub enum Interpolation {
    /// Hold each key's value until the next key.
    Step,
    /// Straight lines between keys.
    Linear,
    /// C¹ monotone cubic through all keys (Fritsch–Carlson slopes).
    Smooth,
    /// Smoothstep on each segment: zero slope at every key.
    EaseInOut,
}

/// A scalar parameter over frames: a constant, or keys with an interpolation.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// `(frame, value)`, times strictly increasing, at least one key.
    keys: Vec<(f64, f64)>,
    interpolation: Interpolation,
    /// Hermite slopes at the keys (`Smooth` only; empty otherwise).
    slopes: Vec<f64>,
}

impl crate::curve::target::Param for Track {
    fn value_at(&self, frame: f64) -> f64 {
        Track::value_at(self, frame)
    }
}

impl Track {
    /// A track that is `value` at every frame.
    pub fn constant(value: f64) -> Track {
        Track {
            keys: vec![(0.0, value)],
            interpolation: Interpolation::Linear,
            slopes: Vec::new(),
        }
    }

    /// A keyframed track.
    ///
    /// # Errors
    /// A message naming the offending key when there are no keys, a time or
    /// value is not finite, or the times do not strictly increase.
    ///
    /// ```
    /// use tubemorph::scene::track::{Interpolation, Track};
    /// let t = Track::keys(vec![(1.0, 0.0), (11.0, 10.0)], Interpolation::Linear).unwrap();
    /// assert_eq!(t.value_at(6.0), 5.0);
    /// assert!(Track::keys(vec![(5.0, 0.0), (5.0, 1.0)], Interpolation::Linear).is_err());
    /// ```
    pub fn keys(keys: Vec<(f64, f64)>, interpolation: Interpolation) -> Result<Track, TrackError> {
        if keys.is_empty() {
            return Err(TrackError::NoKeys);
        }
        for (i, &(t, v)) in keys.iter().enumerate() {
            check_key(i, t, v, (i > 0).then(|| keys[i - 1].0))?;
        }
        let slopes = if interpolation == Interpolation::Smooth {
            monotone_slopes(&keys)
        } else {
            Vec::new()
        };
        Ok(Track {
            keys,
            interpolation,
            slopes,
        })
    }

    /// The keys, `(frame, value)`, times increasing (one key for a constant).
    pub fn key_list(&self) -> &[(f64, f64)] {
        &self.keys
    }

    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    /// True when the value is the same at every frame.
    pub fn is_constant(&self) -> bool {
        self.keys.iter().all(|k| k.1 == self.keys[0].1)
    }

    /// The smallest and largest key value: every frame's value lies between them.
    pub fn range(&self) -> (f64, f64) {
        self.keys
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), k| {
                (lo.min(k.1), hi.max(k.1))
            })
    }

    /// The value at `frame` (frame numbers as in the keys; fractional allowed).
    pub fn value_at(&self, frame: f64) -> f64 {
        let keys = &self.keys;
        let n = keys.len();
        if n == 1 || frame <= keys[0].0 {
            return keys[0].1;
        }
        if frame >= keys[n - 1].0 {
            return keys[n - 1].1;
        }
        // keys[k].0 < frame < keys[k + 1].0 (or frame == keys[k].0).
        let k = keys.partition_point(|key| key.0 <= frame) - 1;
        let ((t0, v0), (t1, v1)) = (keys[k], keys[k + 1]);
        let h = t1 - t0;
        let u = (frame - t0) / h;
        match self.interpolation {
            Interpolation::Step => v0,
            Interpolation::Linear => v0 + (v1 - v0) * u,
            Interpolation::EaseInOut => v0 + (v1 - v0) * u * u * (3.0 - 2.0 * u),
            Interpolation::Smooth => {
                let (m0, m1) = (self.slopes[k], self.slopes[k + 1]);
                let u2 = u * u;
                let u3 = u2 * u;
                let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
                let h10 = u3 - 2.0 * u2 + u;
                let h01 = -2.0 * u3 + 3.0 * u2;
                let h11 = u3 - u2;
                h00 * v0 + h10 * h * m0 + h01 * v1 + h11 * h * m1
            }
        }
    }
}

/// A list of keys that is not a track (`key` counts from 1).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrackError {
    #[error("Keys needs at least one (frame, value) key")]
    NoKeys,
    #[error("key {key} ({frame}, {value}): frame and value must be finite numbers")]
    NotFinite { key: usize, frame: f64, value: f64 },
    #[error("key {key} is at frame {frame}, not after the previous key at frame {previous}: key frames must strictly increase")]
    NotIncreasing {
        key: usize,
        frame: f64,
        previous: f64,
    },
}

fn check_key(i: usize, t: f64, v: f64, previous: Option<f64>) -> Result<(), TrackError> {
    if !t.is_finite() || !v.is_finite() {
        return Err(TrackError::NotFinite {
            key: i + 1,
            frame: t,
            value: v,
        });
    }
    if let Some(p) = previous {
        if t <= p {
            return Err(TrackError::NotIncreasing {
                key: i + 1,
                frame: t,
                previous: p,
            });
        }
    }
    Ok(())
}

/// Fritsch–Carlson / PCHIP slopes with zero end slopes.
fn monotone_slopes(keys: &[(f64, f64)]) -> Vec<f64> {
    let n = keys.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    let h: Vec<f64> = keys.windows(2).map(|w| w[1].0 - w[0].0).collect();
    let d: Vec<f64> = keys
        .windows(2)
        .zip(&h)
        .map(|(w, h)| (w[1].1 - w[0].1) / h)
        .collect();
    for k in 1..n - 1 {
        let (d0, d1) = (d[k - 1], d[k]);
        if d0 * d1 > 0.0 {
            let w1 = 2.0 * h[k] + h[k - 1];
            let w2 = h[k] + 2.0 * h[k - 1];
            m[k] = (w1 + w2) / (w1 / d0 + w2 / d1);
        }
    }
    m
}

/// The key list of `Keys([...])`, checked key by key as it is read, so that
/// a scene error points at the offending key.
struct KeyList(Vec<(f64, f64)>);

impl<'de> serde::Deserialize<'de> for KeyList {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = KeyList;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a list of (frame, value) keys")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<KeyList, A::Error> {
                let mut keys: Vec<(f64, f64)> = Vec::new();
                while let Some((t, v)) = seq.next_element::<(f64, f64)>()? {
                    check_key(keys.len(), t, v, keys.last().map(|k| k.0))
                        .map_err(de::Error::custom)?;
                    keys.push((t, v));
                }
                Ok(KeyList(keys))
            }
        }
        d.deserialize_seq(V)
    }
}

const EXPECTING: &str =
    "a number or Keys([(frame, value), ...], Step | Linear | Smooth | EaseInOut)";

impl<'de> serde::Deserialize<'de> for Track {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Track;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(EXPECTING)
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Track, E> {
                if v.is_finite() {
                    Ok(Track::constant(v))
                } else {
                    Err(E::custom(format!("expected a finite number, got {v}")))
                }
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Track, E> {
                Ok(Track::constant(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Track, E> {
                Ok(Track::constant(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Track, A::Error> {
                let keys: KeyList = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::custom(format!("expected {EXPECTING}")))?;
                let interpolation: Interpolation =
                    seq.next_element()?.unwrap_or(Interpolation::Linear);
                if seq.next_element::<de::IgnoredAny>()?.is_some() {
                    return Err(de::Error::custom(format!(
                        "too many arguments: expected {EXPECTING}"
                    )));
                }
                Track::keys(keys.0, interpolation).map_err(de::Error::custom)
            }
        }
        d.deserialize_any(V)
    }
}

impl serde::Serialize for Track {
    /// A constant as a number, keys as `{"keys": [[t, v], ...], "interpolation": "Smooth"}`.
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        if self.keys.len() == 1 {
            return s.serialize_f64(self.keys[0].1);
        }
        let mut st = s.serialize_struct("Keys", 2)?;
        st.serialize_field("keys", &self.keys)?;
        st.serialize_field("interpolation", &self.interpolation)?;
        st.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_slopes_vanish_at_turning_keys() {
        let t = Track::keys(
            vec![(0.0, 0.0), (1.0, 1.0), (2.0, 0.0)],
            Interpolation::Smooth,
        )
        .unwrap();
        assert_eq!(t.slopes, vec![0.0, 0.0, 0.0]);
        let t = Track::keys(
            vec![(0.0, 0.0), (1.0, 1.0), (3.0, 2.0)],
            Interpolation::Smooth,
        )
        .unwrap();
        assert!(t.slopes[1] > 0.0);
    }
}
