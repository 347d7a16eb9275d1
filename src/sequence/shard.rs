//! Render-farm shards: which frames shard K of N renders, where it leaves
//! what `merge` needs, and the scheduler's environment form.
//!
//! Shard K (from 1) of N renders the K-th of N contiguous blocks of the
//! scene's frames; the blocks differ in length by at most one, the longer
//! ones first (10 frames in 3 shards: 1–4, 5–7, 8–10). Each shard writes
//! its per-frame files exactly as a full render would, and under
//! `shards/`: its record `shard-KKKK-of-NNNN.json` (see
//! [`crate::sequence::merge`]), the contact-sheet thumbnails of its frames
//! and, when the scene writes no frame meshes but needs positions for the
//! morph GLB, PC2 or USD stage, its frames' positions.

use std::ops::RangeInclusive;

/// The folder, inside the render folder, of the shards' records.
pub const SHARD_DIR: &str = "shards";

/// The version of the shard record's layout.
pub const RECORD_FORMAT: u64 = 1;

/// Shard `index` (1-based) of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// A `--shard` that cannot be used.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    #[error("'{0}' is not a shard K/N (K from 1 to N), e.g. 2/8")]
    Syntax(String),
    #[error("{index}/{count}: K must be from 1 to N")]
    OutOfRange { index: usize, count: usize },
    #[error("{count} shards for {frames} frames: use at most {frames} shards")]
    TooMany { count: usize, frames: usize },
    #[error("{0}")]
    Environment(String),
}

impl Shard {
    /// Shard `index` of `count`.
    ///
    /// # Errors
    /// [`ShardError::OutOfRange`] unless `1 ≤ index ≤ count`.
    pub fn new(index: usize, count: usize) -> Result<Shard, ShardError> {
        if index == 0 || index > count {
            return Err(ShardError::OutOfRange { index, count });
        }
        Ok(Shard { index, count })
    }

    /// `K/N`.
    ///
    /// # Errors
    /// [`ShardError::Syntax`] or [`ShardError::OutOfRange`].
    pub fn parse(s: &str) -> Result<Shard, ShardError> {
        let bad = || ShardError::Syntax(s.to_owned());
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k: usize = k.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        Shard::new(k, n)
    }

    /// The shard a scheduler's task is: `SLURM_ARRAY_TASK_ID` with
    /// `SLURM_ARRAY_TASK_COUNT` (an array `--array=1-N`, or any range of
    /// step 1: the task's place in it counts from `SLURM_ARRAY_TASK_MIN`),
    /// or `JOB_COMPLETION_INDEX` (a Kubernetes Indexed Job, from 0) with
    /// `shards`. `var` reads the environment.
    ///
    /// # Errors
    /// [`ShardError::Environment`] naming what is missing or inconsistent.
    pub fn from_env(
        var: &dyn Fn(&str) -> Option<String>,
        shards: Option<usize>,
    ) -> Result<Shard, ShardError> {
        let env = ShardError::Environment;
        let number = |name: &str| -> Result<Option<usize>, ShardError> {
            match var(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| env(format!("{name}={v:?} is not a whole number"))),
            }
        };
        if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
            let count = number("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
                env("SLURM_ARRAY_TASK_ID is set but not SLURM_ARRAY_TASK_COUNT (submit an array job, sbatch --array=1-N)".into())
            })?;
            if number("SLURM_ARRAY_TASK_STEP")?.is_some_and(|s| s != 1) {
                return Err(env(
                    "the Slurm array's step is not 1 (submit it with sbatch --array=1-N)".into(),
                ));
            }
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(1);
            let index = (id + 1).checked_sub(min).ok_or_else(|| {
                env(format!(
                    "SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"
                ))
            })?;
            if let Some(n) = shards.filter(|&n| n != count) {
                return Err(env(format!(
                    "{n} shards were asked for, but the Slurm array has {count} tasks"
                )));
            }
            return Shard::new(index, count);
        }
        if let Some(i) = number("JOB_COMPLETION_INDEX")? {
            let count = shards.ok_or_else(|| {
                env("JOB_COMPLETION_INDEX is set, but not the shard count (the Indexed Job's completions)".into())
            })?;
            return Shard::new(i + 1, count);
        }
        Err(env(
            "neither SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT (a Slurm array job) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set".into(),
        ))
    }

    /// The frames of this shard in a scene of `frames` frames (1-based, inclusive).
    ///
    /// # Errors
    /// [`ShardError::TooMany`] when there are more shards than frames.
    pub fn frames(&self, frames: usize) -> Result<RangeInclusive<usize>, ShardError> {
        if self.count > frames {
            return Err(ShardError::TooMany {
                count: self.count,
                frames,
            });
        }
        let (base, extra) = (frames / self.count, frames % self.count);
        let k = self.index - 1;
        let start = k * base + k.min(extra) + 1;
        let len = base + usize::from(k < extra);
        Ok(start..=start + len - 1)
    }

    /// The record's file name, `shard-KKKK-of-NNNN.json`.
    pub fn record_name(&self) -> String {
        format!("shard-{:04}-of-{:04}.json", self.index, self.count)
    }

    /// The positions file's name (scenes without frame meshes), `shard-KKKK-of-NNNN.positions`.
    pub fn positions_name(&self) -> String {
        format!("shard-{:04}-of-{:04}.positions", self.index, self.count)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The contact-sheet thumbnail of `frame` a shard leaves for `merge`,
/// relative to the render folder: `shards/<scene>.NNNN.thumb.png`.
pub fn thumbnail_name(scene: &str, frame: usize) -> String {
    format!(
        "{SHARD_DIR}/{}",
        crate::output::image::frame_file_name(scene, frame, "thumb.png")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_the_frames_once_in_order_and_differ_by_at_most_one() {
        for frames in 1..40 {
            for count in 1..=frames.min(12) {
                let blocks: Vec<_> = (1..=count)
                    .map(|k| Shard::new(k, count).unwrap().frames(frames).unwrap())
                    .collect();
                let mut next = 1;
                for b in &blocks {
                    assert_eq!(*b.start(), next);
                    next = b.end() + 1;
                }
                assert_eq!(next, frames + 1);
                let lens: Vec<usize> = blocks.iter().map(|b| b.clone().count()).collect();
                assert!(lens.iter().max().unwrap() - lens.iter().min().unwrap() <= 1);
            }
        }
        let s = |k| Shard::new(k, 3).unwrap().frames(10).unwrap();
        assert_eq!((s(1), s(2), s(3)), (1..=4, 5..=7, 8..=10));
        assert_eq!(
            Shard::new(1, 4).unwrap().frames(3),
            Err(ShardError::TooMany {
                count: 4,
                frames: 3
            })
        );
    }

    #[test]
    fn parse_and_environment() {
        assert_eq!(Shard::parse("2/8"), Ok(Shard { index: 2, count: 8 }));
        for bad in ["0/3", "4/3", "2", "a/b", "-1/3", "2/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]);
        assert_eq!(
            Shard::from_env(&slurm, None),
            Ok(Shard { index: 2, count: 3 })
        );
        assert!(Shard::from_env(&slurm, Some(4)).is_err());
        let zero_based = env(&[
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
        ]);
        assert_eq!(
            Shard::from_env(&zero_based, None),
            Ok(Shard { index: 1, count: 3 })
        );
        let k8s = env(&[("JOB_COMPLETION_INDEX", "2")]);
        assert_eq!(
            Shard::from_env(&k8s, Some(3)),
            Ok(Shard { index: 3, count: 3 })
        );
        assert!(Shard::from_env(&k8s, None).is_err());
        assert!(Shard::from_env(&env(&[("JOB_COMPLETION_INDEX", "3")]), Some(3)).is_err());
        assert!(Shard::from_env(&env(&[]), Some(3)).is_err());
    }
}
