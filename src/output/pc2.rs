//! Stage 5a: PC2 point caches, the per-frame vertex cache Blender's Mesh
//! Cache modifier (and 3ds Max, Maya, Houdini) read natively.
//!
//! Takes one frame of positions (`#V`, in the mesh's vertex order) at a time
//! and gives a `.pc2` file; [`read_pc2`] reads one back for checks.
//!
//! Layout (little-endian): the 32-byte header `<12siiffi>` =
//! `b"POINTCACHE2\0"`, version 1 (i32), vertex count (i32), start frame
//! (f32), sample rate (f32: frames between samples, 1.0 = every frame),
//! sample count (i32); then for each sample, for each vertex, f32 x, y, z.
//!
//! Coordinates are written **as given**: the caller decides the axes.
//! Blender's Mesh Cache modifier, with its default axes (forward −Y, up Z),
//! reads the data as Blender's Z-up. tubemorph's glTF output is Y-up (and
//! Blender's glTF importer converts Y-up to Z-up), so to overlay a PC2 on a
//! glTF import either write [`yup_to_blender`]`(p)` = (x, −z, y) with
//! [`Pc2Writer::write_frame_mapped`], or write the Y-up data unchanged and
//! set the modifier's `forward_axis = 'POS_Z'`, `up_axis = 'NEG_Y'`.

use nalgebra::Point3;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::Path;

/// The 12-byte signature at the start of every PC2 file.
pub const MAGIC: &[u8; 12] = b"POINTCACHE2\0";
/// Header size in bytes.
pub const HEADER_LEN: usize = 32;
/// Byte offset of the sample count in the header.
const SAMPLE_COUNT_OFFSET: u64 = 28;

/// A glTF Y-up point as Blender Z-up coordinates, (x, −z, y), in f32: what
/// Blender's glTF importer does to vertices, and what the Mesh Cache
/// modifier's default axes expect.
pub fn yup_to_blender(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, -p.z as f32, p.y as f32]
}

/// Writes a PC2 file frame by frame into a temporary file beside the
/// destination; [`Pc2Writer::finish`] patches the sample count into the
/// header and renames the file into place. Dropped without `finish`, the
/// temporary file is removed and the destination is left untouched.
///
/// ```
/// use nalgebra::Point3;
/// use tubemorph::output::pc2::{read_pc2, Pc2Writer};
/// let dir = tempfile::tempdir()?;
/// let path = dir.path().join("tube.pc2");
/// let mut w = Pc2Writer::create(&path, 2, 0.0, 1.0)?;
/// w.write_frame(&[Point3::origin(), Point3::new(1.0, 2.0, 3.0)])?;
/// w.finish()?;
/// let cache = read_pc2(&path).unwrap();
/// assert_eq!(cache.frames, vec![vec![[0.0; 3], [1.0, 2.0, 3.0]]]);
/// # Ok::<(), std::io::Error>(())
/// ```
pub struct Pc2Writer {
    out: BufWriter<crate::output::atomic::TempFile>,
    vertex_count: usize,
    samples: u32,
}

impl Pc2Writer {
    /// Start a cache of `vertex_count` vertices at `path`, whose first sample
    /// is frame `start_frame`, one sample every `sample_rate` frames
    /// (Blender's defaults: 0.0 and 1.0).
    ///
    /// # Errors
    /// The I/O error, or `InvalidInput` if `vertex_count` exceeds `i32::MAX`.
    pub fn create(
        path: &Path,
        vertex_count: usize,
        start_frame: f32,
        sample_rate: f32,
    ) -> std::io::Result<Self> {
        let count = i32::try_from(vertex_count).map_err(|_| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("{vertex_count} vertices do not fit a PC2 header"),
            )
        })?;
        let tmp = crate::output::atomic::TempFile::beside(path)?;
        let mut out = BufWriter::with_capacity(1 << 20, tmp);
        out.write_all(MAGIC)?;
        out.write_all(&1i32.to_le_bytes())?;
        out.write_all(&count.to_le_bytes())?;
        out.write_all(&start_frame.to_le_bytes())?;
        out.write_all(&sample_rate.to_le_bytes())?;
        out.write_all(&0i32.to_le_bytes())?;
        Ok(Pc2Writer {
            out,
            vertex_count,
            samples: 0,
        })
    }

    /// Append one sample: `positions` (`#V`) written as f32, as given.
    ///
    /// # Errors
    /// The I/O error.
    ///
    /// # Panics
    /// If `positions.len()` differs from the vertex count given to
    /// [`Pc2Writer::create`] (a caller bug).
    #[track_caller]
    pub fn write_frame(&mut self, positions: &[Point3<f64>]) -> std::io::Result<()> {
        self.write_frame_mapped(positions, |p| [p.x as f32, p.y as f32, p.z as f32])
    }

    /// Append one sample, each position mapped to the written f32 triple by
    /// `map` (e.g. [`yup_to_blender`]).
    ///
    /// # Errors
    /// The I/O error.
    ///
    /// # Panics
    /// If `positions.len()` differs from the vertex count (a caller bug).
    #[track_caller]
    pub fn write_frame_mapped(
        &mut self,
        positions: &[Point3<f64>],
        map: impl Fn(&Point3<f64>) -> [f32; 3],
    ) -> std::io::Result<()> {
        assert_eq!(
            positions.len(),
            self.vertex_count,
            "PC2 frame has {} positions, the cache {}",
            positions.len(),
            self.vertex_count
        );
        if self.samples == i32::MAX as u32 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "a PC2 file holds at most i32::MAX samples",
            ));
        }
        for p in positions {
            for c in map(p) {
                self.out.write_all(&c.to_le_bytes())?;
            }
        }
        self.samples += 1;
        Ok(())
    }

    /// Number of samples written so far.
    pub fn sample_count(&self) -> usize {
        self.samples as usize
    }

    /// Patch the sample count into the header, flush, and rename the file
    /// into place.
    ///
    /// # Errors
    /// The I/O error.
    pub fn finish(self) -> std::io::Result<()> {
        let mut tmp = self.out.into_inner().map_err(|e| e.into_error())?;
        tmp.seek(SeekFrom::Start(SAMPLE_COUNT_OFFSET))?;
        tmp.write_all(&(self.samples as i32).to_le_bytes())?;
        tmp.flush()?;
        tmp.persist()
    }
}

/// A PC2 file's contents.
#[derive(Clone, Debug, PartialEq)]
pub struct Pc2 {
    /// Vertices per sample.
    pub vertex_count: usize,
    /// Frame of the first sample.
    pub start_frame: f32,
    /// Frames between samples.
    pub sample_rate: f32,
    /// One entry per sample, each `vertex_count` f32 triples.
    pub frames: Vec<Vec<[f32; 3]>>,
}

/// What is wrong with the bytes of a PC2 file: its header, or a sample
/// asked for. Each carries the counts it is about.
#[derive(Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Pc2Error {
    #[error("{bytes} bytes is too short for a PC2 header ({HEADER_LEN})")]
    TooShort { bytes: u64 },
    #[error("not a PC2 file (missing POINTCACHE2 signature)")]
    Signature,
    #[error("PC2 version {version}, expected 1")]
    Version { version: i32 },
    #[error("negative count in header (vertices {vertices}, samples {samples})")]
    NegativeCount { vertices: i32, samples: i32 },
    /// The file's length is not the header's samples × vertices.
    #[error(
        "{bytes} bytes, but the header promises {samples} samples of {vertices} vertices ({expected} bytes)"
    )]
    Length {
        bytes: u64,
        samples: usize,
        vertices: usize,
        expected: u128,
    },
    #[error("{samples} samples, more than the limit of {limit} frames", limit = crate::limits::MAX_FRAMES)]
    TooManySamples { samples: usize },
    #[error("{vertices} vertices per sample, more than the limit of {limit}", limit = crate::limits::MAX_VERTICES)]
    TooManyVertices { vertices: usize },
    /// [`Pc2Reader::frame`] past the last sample.
    #[error("no sample {sample} (the file has {samples})")]
    NoSample { sample: usize, samples: usize },
    #[error("not enough memory for a sample of {bytes} bytes")]
    OutOfMemory { bytes: usize },
}

/// A PC2 file that cannot be read: the sandbox's refusal or I/O error,
/// or what is wrong with its bytes, naming the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Pc2ReadError {
    /// Not opened or read: outside the sandbox, not a regular file, too
    /// large, or the operating system's error.
    #[error(transparent)]
    Open(#[from] crate::sandbox::ReadError),
    /// Opened, then a read failed.
    #[error("{}: {error}", path.display())]
    Io {
        path: std::path::PathBuf,
        error: std::io::Error,
    },
    /// Read, and not a PC2 file tubemorph takes.
    #[error("{}: {error}", path.display())]
    Invalid {
        path: std::path::PathBuf,
        error: Pc2Error,
    },
}

/// Read a whole PC2 file (at most [`crate::limits::MAX_CHECK_FILE_BYTES`]).
///
/// # Errors
/// [`Pc2ReadError`], naming `path`: I/O failure, wrong signature or
/// version, negative counts, or a length that does not match the header.
pub fn read_pc2(path: &Path) -> Result<Pc2, Pc2ReadError> {
    let bytes = crate::sandbox::Sandbox::new().read(path, crate::limits::MAX_CHECK_FILE_BYTES)?;
    parse_pc2(&bytes).map_err(|error| Pc2ReadError::Invalid {
        path: path.to_path_buf(),
        error,
    })
}

/// A PC2 file opened for reading one sample at a time: the header is
/// checked against the file's size when it is opened, and each
/// [`Pc2Reader::frame`] reads exactly one sample, so memory does not depend
/// on what the header claims.
#[derive(Debug)]
pub struct Pc2Reader {
    file: std::fs::File,
    path: std::path::PathBuf,
    /// Vertices per sample.
    pub vertex_count: usize,
    /// Number of samples.
    pub samples: usize,
    pub start_frame: f32,
    pub sample_rate: f32,
}

impl Pc2Reader {
    /// Open `path` through `sandbox` (a regular file) and check its header.
    ///
    /// # Errors
    /// [`Pc2ReadError`], naming `path`.
    pub fn open(path: &Path, sandbox: &crate::sandbox::Sandbox) -> Result<Pc2Reader, Pc2ReadError> {
        use std::io::Read;
        let invalid = |error| Pc2ReadError::Invalid {
            path: path.to_path_buf(),
            error,
        };
        let (mut file, len) = sandbox.open(path)?;
        let mut header = [0u8; HEADER_LEN];
        if len < HEADER_LEN as u64 {
            return Err(invalid(Pc2Error::TooShort { bytes: len }));
        }
        file.read_exact(&mut header)
            .map_err(|error| Pc2ReadError::Io {
                path: path.to_path_buf(),
                error,
            })?;
        let (vertex_count, samples, start_frame, sample_rate) =
            parse_header(&header, len).map_err(invalid)?;
        Ok(Pc2Reader {
            file,
            path: path.to_path_buf(),
            vertex_count,
            samples,
            start_frame,
            sample_rate,
        })
    }

    /// Sample `k` (from 0): `vertex_count` f32 triples.
    ///
    /// # Errors
    /// [`Pc2ReadError`] naming the file, for `k` out of range
    /// ([`Pc2Error::NoSample`]) or a failed read.
    pub fn frame(&self, k: usize) -> Result<Vec<[f32; 3]>, Pc2ReadError> {
        let invalid = |error| Pc2ReadError::Invalid {
            path: self.path.clone(),
            error,
        };
        if k >= self.samples {
            return Err(invalid(Pc2Error::NoSample {
                sample: k,
                samples: self.samples,
            }));
        }
        let size = self.vertex_count * 12;
        let mut bytes = Vec::new();
        bytes
            .try_reserve_exact(size)
            .map_err(|_| invalid(Pc2Error::OutOfMemory { bytes: size }))?;
        bytes.resize(size, 0);
        let offset = HEADER_LEN as u64 + k as u64 * size as u64;
        read_at(&self.file, &mut bytes, offset).map_err(|error| Pc2ReadError::Io {
            path: self.path.clone(),
            error,
        })?;
        Ok(bytes
            .chunks_exact(12)
            .map(|v| {
                let f = |i: usize| f32::from_le_bytes([v[i], v[i + 1], v[i + 2], v[i + 3]]);
                [f(0), f(4), f(8)]
            })
            .collect())
    }
}

#[cfg(unix)]
fn read_at(file: &std::fs::File, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
    use std::os::unix::fs::FileExt;
    file.read_exact_at(buf, offset)
}

#[cfg(not(unix))]
fn read_at(file: &std::fs::File, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
    use std::io::{Read, Seek};
    let mut f = file.try_clone()?;
    f.seek(SeekFrom::Start(offset))?;
    f.read_exact(buf)
}

/// Check a PC2 header against the file length `len`: `(vertices, samples,
/// start frame, sample rate)`.
fn parse_header(bytes: &[u8], len: u64) -> Result<(usize, usize, f32, f32), Pc2Error> {
    if bytes.len() < HEADER_LEN {
        return Err(Pc2Error::TooShort {
            bytes: bytes.len() as u64,
        });
    }
    if &bytes[..12] != MAGIC {
        return Err(Pc2Error::Signature);
    }
    let word = |i: usize| -> [u8; 4] { [bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]] };
    let version = i32::from_le_bytes(word(12));
    if version != 1 {
        return Err(Pc2Error::Version { version });
    }
    let vertex_count = i32::from_le_bytes(word(16));
    let start_frame = f32::from_le_bytes(word(20));
    let sample_rate = f32::from_le_bytes(word(24));
    let samples = i32::from_le_bytes(word(28));
    let (Ok(vertex_count), Ok(samples)) = (usize::try_from(vertex_count), usize::try_from(samples))
    else {
        return Err(Pc2Error::NegativeCount {
            vertices: vertex_count,
            samples,
        });
    };
    let expected = (vertex_count as u128) * (samples as u128) * 12 + HEADER_LEN as u128;
    if u128::from(len) != expected {
        return Err(Pc2Error::Length {
            bytes: len,
            samples,
            vertices: vertex_count,
            expected,
        });
    }
    if samples > crate::limits::MAX_FRAMES {
        return Err(Pc2Error::TooManySamples { samples });
    }
    if vertex_count > crate::limits::MAX_VERTICES {
        return Err(Pc2Error::TooManyVertices {
            vertices: vertex_count,
        });
    }
    Ok((vertex_count, samples, start_frame, sample_rate))
}

/// Parse the bytes of a whole PC2 file (header checked against their length).
///
/// # Errors
/// [`Pc2Error`]: what is wrong with the header.
pub fn parse_pc2(bytes: &[u8]) -> Result<Pc2, Pc2Error> {
    let (vertex_count, samples, start_frame, sample_rate) =
        parse_header(bytes, bytes.len() as u64)?;
    let frames = if vertex_count == 0 {
        vec![Vec::new(); samples]
    } else {
        bytes[HEADER_LEN..]
            .chunks_exact(vertex_count * 12)
            .map(|frame| {
                frame
                    .chunks_exact(12)
                    .map(|v| {
                        let f = |i: usize| f32::from_le_bytes(v[i..i + 4].try_into().expect("4"));
                        [f(0), f(4), f(8)]
                    })
                    .collect()
            })
            .collect()
    };
    Ok(Pc2 {
        vertex_count,
        start_frame,
        sample_rate,
        frames,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_layout_matches_struct_12siiffi() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.pc2");
        let mut w = Pc2Writer::create(&path, 3, 1.0, 0.5).unwrap();
        let p = [
            Point3::new(0.1, 0.2, 0.3),
            Point3::new(1.0, 2.0, 3.0),
            Point3::origin(),
        ];
        w.write_frame(&p).unwrap();
        w.write_frame_mapped(&p, yup_to_blender).unwrap();
        assert_eq!(w.sample_count(), 2);
        assert!(!path.exists(), "nothing at the destination before finish");
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes.len(), 32 + 2 * 3 * 12);
        assert_eq!(&bytes[..12], b"POINTCACHE2\0");
        assert_eq!(bytes[12..16], 1i32.to_le_bytes());
        assert_eq!(bytes[16..20], 3i32.to_le_bytes());
        assert_eq!(bytes[20..24], 1.0f32.to_le_bytes());
        assert_eq!(bytes[24..28], 0.5f32.to_le_bytes());
        assert_eq!(bytes[28..32], 2i32.to_le_bytes());
        let c = read_pc2(&path).unwrap();
        assert_eq!(c.frames[0][0], [0.1f32, 0.2, 0.3]);
        assert_eq!(c.frames[1][1], [1.0, -3.0, 2.0]);
    }

    #[test]
    fn dropped_writer_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("b.pc2");
        let mut w = Pc2Writer::create(&path, 1, 0.0, 1.0).unwrap();
        w.write_frame(&[Point3::origin()]).unwrap();
        drop(w);
        assert!(!path.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn truncated_and_foreign_files_are_refused() {
        assert_eq!(
            parse_pc2(b"short").unwrap_err(),
            Pc2Error::TooShort { bytes: 5 }
        );
        assert!(parse_pc2(b"short")
            .unwrap_err()
            .to_string()
            .contains("too short"));
        let mut b = Vec::from(&MAGIC[..]);
        b.extend(1i32.to_le_bytes());
        b.extend(2i32.to_le_bytes());
        b.extend(0f32.to_le_bytes());
        b.extend(1f32.to_le_bytes());
        b.extend(1i32.to_le_bytes());
        let err = parse_pc2(&b).unwrap_err();
        assert_eq!(
            err,
            Pc2Error::Length {
                bytes: 32,
                samples: 1,
                vertices: 2,
                expected: 56
            }
        );
        assert_eq!(
            err.to_string(),
            "32 bytes, but the header promises 1 samples of 2 vertices (56 bytes)"
        );
        b[0] = b'X';
        assert_eq!(parse_pc2(&b).unwrap_err(), Pc2Error::Signature);
        assert!(parse_pc2(&b).unwrap_err().to_string().contains("signature"));
    }
}
