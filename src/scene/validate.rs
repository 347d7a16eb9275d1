//! The checks of a parsed scene that look at every frame: stretch, twist
//! and the target's parameters in range, a `LookAt` camera that can form an
//! image, and an unfolding scene straight wherever it opens.

use super::*;

impl Scene {
    /// Checks of every frame that need no mesh: the stretch stays in
    /// [`crate::limits::STRETCH_RANGE`], the twist within
    /// [`crate::limits::MAX_TWIST_DEGREES`], and a `LookAt` camera can form
    /// an image (eye off its target, up not along the view). Errors carry
    /// the field's `(line, column)`.
    pub(super) fn check_frames(&self) -> Result<(), ((usize, usize), String)> {
        let loc = |at: (usize, usize)| if at == (0, 0) { (1, 1) } else { at };
        for k in 1..=self.frames {
            let f = k as f64;
            let stretch = self.stretch.value_at(f);
            crate::limits::check_stretch(stretch)
                .map_err(|e| (loc(self.locations.stretch), format!("frame {k}: {e}")))?;
            let twist = self.twist.value_at(f);
            if !(twist.is_finite() && twist.abs() <= crate::limits::MAX_TWIST_DEGREES) {
                return Err((
                    loc(self.locations.twist),
                    format!(
                        "frame {k}: twist must be finite and within ±{} degrees, got {}",
                        crate::limits::num(crate::limits::MAX_TWIST_DEGREES),
                        crate::limits::num(twist)
                    ),
                ));
            }
            for t in self.target.ends() {
                // A target without tracks (spline, polyline, source) is the same every frame.
                if t.params().is_empty() && k > 1 {
                    continue;
                }
                t.at(f)
                    .validate()
                    .map_err(|e| (loc(self.locations.target), format!("frame {k}: {e}")))?;
            }
            if let RawCamera::LookAt(_) = &self.camera {
                self.camera(k, &[], None)
                    .camera_from_world()
                    .map_err(|e| (loc(self.locations.camera), format!("frame {k}: {e}")))?;
            }
        }
        Ok(())
    }
}

/// Frames where `opening > 0` must show the tube straightened onto `Line()`
/// with no twist and stretch 1 (the tube the slit was cut in). `Err((field, message))`.
pub(super) fn check_straight_when_open(
    raw: &RawScene,
    target: &SceneTarget,
    opening: &Track,
) -> Result<(), (&'static str, String)> {
    const TOL: f64 = 1e-9;
    for k in 1..=raw.frames {
        let f = k as f64;
        let o = opening.value_at(f);
        if o <= 0.0 {
            continue;
        }
        let why = |what: String| {
            format!(
                "frame {k}: unfold opens the tube there (opening {o}), so it must be straight: {what}"
            )
        };
        let line = SceneTarget::Line();
        match target {
            SceneTarget::Line() => {}
            SceneTarget::Geodesic { .. } | SceneTarget::Path { .. } => {
                return Err((
                    "target",
                    why("a Geodesic or Path target is not straight; use Line() or a Morph(…, to: Line(), …) where the tube opens".into()),
                ))
            }
            SceneTarget::Morph { from, to, amount } => {
                let a = amount.value_at(f);
                let to_line = **to == line && a >= 1.0 - TOL;
                let from_line = **from == line && a <= TOL;
                if !(to_line || from_line) {
                    let what = if **to == line {
                        format!("the Morph amount is {a}, not 1")
                    } else if **from == line {
                        format!("the Morph amount is {a}, not 0 (its from is Line())")
                    } else {
                        "neither end of the Morph is Line()".into()
                    };
                    return Err(("target", why(what)));
                }
            }
            _ => {
                return Err((
                    "target",
                    why("the target must be Line(), or a Morph(…, to: Line(), amount: …) that reaches 1 where opening > 0".into()),
                ))
            }
        }
        let twist = raw.twist.value_at(f);
        if twist.abs() > TOL {
            return Err(("twist", why(format!("twist is {twist}°, not 0"))));
        }
        let stretch = raw.stretch.value_at(f);
        if (stretch - 1.0).abs() > TOL {
            return Err(("stretch", why(format!("stretch is {stretch}, not 1"))));
        }
    }
    Ok(())
}
