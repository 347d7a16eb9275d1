//! Built-in procedural tubes as a scene names them, so that a scene needs
//! no mesh file. The generators and their parameters are
//! [`crate::mesh::builtin`]'s (re-exported here); the scene reads the
//! parameters with `raw`'s checks and defaults, limits their size
//! ([`Builtin::check_size`]) and describes them in reports.
//!
//! In a scene: `mesh: Snake()`, `mesh: Colon(seed: 3, haustra: 30)`,
//! `mesh: Cuboid(length: 12.0)`, `mesh: Hose(ribs: 50)`. Lengths are in
//! scene units; the tubes lie along +x (the snake and hose in the xz
//! plane, the colon's flexures in the xy plane), y up.
//!
//! ```
//! use tubemorph::scene::builtin::{Builtin, Cuboid};
//! let bar = Builtin::Cuboid(Cuboid { rings: 40, ..Cuboid::default() }).mesh();
//! assert_eq!(bar.positions().len(), 40 * 64 + 2);
//! ```

use super::raw::{ColonDef, CuboidDef, HoseDef, SnakeDef};
use crate::mesh::TriMesh;

pub use crate::mesh::builtin::{Colon, Cuboid, Hose, Snake};

/// A built-in tube and its parameters.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub enum Builtin {
    Snake(#[serde(with = "SnakeDef")] Snake),
    Colon(#[serde(with = "ColonDef")] Colon),
    Cuboid(#[serde(with = "CuboidDef")] Cuboid),
    Hose(#[serde(with = "HoseDef")] Hose),
}

impl Builtin {
    /// Generate the mesh.
    pub fn mesh(&self) -> TriMesh {
        match self {
            Builtin::Snake(p) => p.mesh(),
            Builtin::Colon(p) => p.mesh(),
            Builtin::Cuboid(p) => p.mesh(),
            Builtin::Hose(p) => p.mesh(),
        }
    }

    /// `(around, rings)` of the swept tube.
    fn resolution(&self) -> (usize, usize) {
        match self {
            Builtin::Snake(p) => (p.around, p.rings),
            Builtin::Colon(p) => (p.around, p.rings),
            Builtin::Cuboid(p) => (p.around, p.rings),
            Builtin::Hose(p) => (p.around, p.rings),
        }
    }

    /// Check the size against [`crate::limits`]: at most
    /// [`MAX_VERTICES`](crate::limits::MAX_VERTICES) vertices (about
    /// `around × rings`), and at most
    /// [`MAX_BUILTIN_FEATURES`](crate::limits::MAX_BUILTIN_FEATURES)
    /// haustral folds or hose ribs. [`Builtin::mesh`] does not check.
    ///
    /// # Errors
    /// A message naming the parameters and the limit.
    pub fn check_size(&self) -> Result<(), String> {
        use crate::limits::{human_bytes, MAX_BUILTIN_FEATURES, MAX_VERTICES};
        let (around, rings) = self.resolution();
        let vertices = (around as u128) * (rings as u128) + 2;
        if vertices > MAX_VERTICES as u128 {
            return Err(format!(
                "around: {around} × rings: {rings} is {vertices} vertices, more than the limit \
                 of {MAX_VERTICES} (it would take about {} for the mesh and its rig)",
                human_bytes(vertices * 1200)
            ));
        }
        let features = match self {
            Builtin::Colon(p) => Some(("haustra", p.haustra)),
            Builtin::Hose(p) => Some(("ribs", p.ribs)),
            _ => None,
        };
        if let Some((name, n)) = features {
            if n > MAX_BUILTIN_FEATURES {
                return Err(format!(
                    "{name}: {n} is more than the limit of {MAX_BUILTIN_FEATURES}"
                ));
            }
        }
        Ok(())
    }

    /// A short description for reports, e.g. `Snake(length: 30, …)` as RON.
    pub fn describe(&self) -> String {
        ron::to_string(self).unwrap_or_else(|_| format!("{self:?}"))
    }
}
