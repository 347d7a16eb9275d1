//! The scan lines of a run-length (`Rle`) or uncompressed EXR, built and
//! compressed here rather than through the exr crate's generic sample
//! path: the same file, byte for byte (the tests compare the two), in a
//! fraction of the time. Each line is laid out straight from the frame's
//! buffers, and OpenEXR's run lengths are found eight bytes at a time;
//! the exr crate still writes the header, the offset table and the chunks.
//!
//! OpenEXR's RLE of one block (one scan line): the line's bytes split into
//! the even-indexed ones, then the odd-indexed ones; every byte after the
//! first replaced by its difference from the one before, plus 128; then
//! runs of 3 to 128 equal bytes stored as (length − 1, byte) and the bytes
//! between them as (−count, bytes…), at most 127 at a time. A block whose
//! compressed bytes are not shorter than its raw ones is stored raw.

use crate::render::Image;
use exr::meta::attribute::{ChannelDescription, SampleType};
use half::{f16, slice::HalfFloatSliceExt};

/// Channel samples of one scan line, in the file's order.
enum Channel {
    /// One component of the clear-background colour, stored as half.
    Colour(usize),
    /// Camera distance, float.
    Depth,
    /// One component of the normal, float.
    Normal(usize),
}

/// What each of the header's channels (sorted by name, as the file stores
/// them) holds, or `None` if a name or sample type is not one this module
/// writes.
fn channels(list: &[ChannelDescription]) -> Option<Vec<Channel>> {
    list.iter()
        .map(|c| {
            let channel = match c.name.to_string().as_str() {
                "R" => Channel::Colour(0),
                "G" => Channel::Colour(1),
                "B" => Channel::Colour(2),
                "A" => Channel::Colour(3),
                "Z" => Channel::Depth,
                "N.X" => Channel::Normal(0),
                "N.Y" => Channel::Normal(1),
                "N.Z" => Channel::Normal(2),
                _ => return None,
            };
            let wanted = match channel {
                Channel::Colour(_) => SampleType::F16,
                _ => SampleType::F32,
            };
            (c.sample_type == wanted && c.sampling == exr::math::Vec2(1, 1)).then_some(channel)
        })
        .collect()
}

/// Buffers kept across the lines of a file.
#[derive(Default)]
struct LineScratch {
    floats: Vec<f32>,
    halves: Vec<f16>,
    separated: Vec<u8>,
    predicted: Vec<u8>,
}

/// Where a scan line's samples go, channel by channel.
trait LineSink {
    /// A half channel's samples.
    fn halves(&mut self, samples: &[f16]);
    /// A float channel's samples.
    fn floats(&mut self, samples: impl Iterator<Item = f32>);
}

/// Hand `sink` each channel's samples over scan line `y` of `image`, in
/// the file's channel order. Halves are converted a row at a time, which
/// uses the CPU's vector conversion (the same values as one at a time).
fn line_samples(
    image: &Image,
    channels: &[Channel],
    y: usize,
    scratch: &mut LineScratch,
    sink: &mut impl LineSink,
) {
    let w = image.width as usize;
    let row = y * w..(y + 1) * w;
    for channel in channels {
        match *channel {
            Channel::Colour(k) => {
                scratch.floats.clear();
                scratch
                    .floats
                    .extend(image.rgba_clear[row.clone()].iter().map(|p| p[k]));
                scratch.halves.clear();
                scratch.halves.resize(w, f16::ZERO);
                scratch.halves.convert_from_f32_slice(&scratch.floats);
                sink.halves(&scratch.halves);
            }
            Channel::Depth => sink.floats(image.depth[row.clone()].iter().copied()),
            Channel::Normal(k) => sink.floats(image.normal[row.clone()].iter().map(|n| n[k])),
        }
    }
}

/// Bytes per pixel of a line with these channels.
fn pixel_bytes(channels: &[Channel]) -> usize {
    channels
        .iter()
        .map(|c| match c {
            Channel::Colour(_) => 2,
            _ => 4,
        })
        .sum()
}

/// A raw line: each channel's `width` samples in turn, little-endian.
struct RawLine<'a> {
    out: &'a mut [u8],
    at: usize,
}

impl LineSink for RawLine<'_> {
    fn halves(&mut self, samples: &[f16]) {
        let out = &mut self.out[self.at..self.at + 2 * samples.len()];
        for (o, h) in out.chunks_exact_mut(2).zip(samples) {
            o.copy_from_slice(&h.to_le_bytes());
        }
        self.at += 2 * samples.len();
    }

    fn floats(&mut self, samples: impl Iterator<Item = f32>) {
        for (o, x) in self.out[self.at..].chunks_exact_mut(4).zip(samples) {
            o.copy_from_slice(&x.to_le_bytes());
            self.at += 4;
        }
    }
}

/// A raw line split as the RLE splits it: the bytes at its even offsets
/// in `evens`, those at odd offsets in `odds` (each half its length).
struct SplitLine<'a> {
    evens: &'a mut [u8],
    odds: &'a mut [u8],
    at: usize,
}

impl LineSink for SplitLine<'_> {
    fn halves(&mut self, samples: &[f16]) {
        let range = self.at..self.at + samples.len();
        let (e, o) = (&mut self.evens[range.clone()], &mut self.odds[range]);
        for ((e, o), h) in e.iter_mut().zip(o.iter_mut()).zip(samples) {
            [*e, *o] = h.to_le_bytes();
        }
        self.at += samples.len();
    }

    fn floats(&mut self, samples: impl Iterator<Item = f32>) {
        let (e, o) = (&mut self.evens[self.at..], &mut self.odds[self.at..]);
        for ((e, o), x) in e
            .chunks_exact_mut(2)
            .zip(o.chunks_exact_mut(2))
            .zip(samples)
        {
            let [b0, b1, b2, b3] = x.to_le_bytes();
            (e[0], e[1], o[0], o[1]) = (b0, b2, b1, b3);
            self.at += 2;
        }
    }
}

/// The RLE of a block already split into its even- and odd-offset bytes
/// (`separated`), appended to `out`: true if it is shorter than the block,
/// else false (and `out` holds a partial result to discard).
fn rle_separated(separated: &[u8], predicted: &mut Vec<u8>, out: &mut Vec<u8>) -> bool {
    predicted.clear();
    predicted.resize(separated.len(), 0);
    if let (Some(p), Some(&first)) = (predicted.first_mut(), separated.first()) {
        *p = first;
    }
    let pairs = separated.iter().zip(&separated[1.min(separated.len())..]);
    for (p, (before, here)) in predicted.iter_mut().skip(1).zip(pairs) {
        *p = here.wrapping_sub(*before).wrapping_add(128);
    }
    let start = out.len();
    pack_runs(predicted, out);
    out.len() - start < separated.len()
}

/// The raw block whose halves are `separated` (the inverse of the split).
fn interleave(separated: &[u8], out: &mut Vec<u8>) {
    let (evens, odds) = separated.split_at(separated.len().div_ceil(2));
    for (e, o) in evens.iter().zip(odds) {
        out.extend_from_slice(&[*e, *o]);
    }
    if separated.len() % 2 == 1 {
        out.push(evens[evens.len() - 1]);
    }
}

const MIN_RUN: usize = 3;
const MAX_RUN: usize = 127;

/// OpenEXR's run-length tokens of `data`, appended to `out` (the exr
/// crate's `pack_rle_tokens`, token for token).
fn pack_runs(data: &[u8], out: &mut Vec<u8>) {
    let n = data.len();
    let mut start = 0;
    while start < n {
        let run = run_length(data, start, (n - start).min(MAX_RUN + 1));
        if run >= MIN_RUN {
            out.push((run - 1) as u8);
            out.push(data[start]);
            start += run;
        } else {
            let end = literal_end(data, start + run, (start + MAX_RUN).min(n));
            out.push((end - start).wrapping_neg() as u8);
            out.extend_from_slice(&data[start..end]);
            start = end;
        }
    }
}

/// How many bytes from `start` equal `data[start]`, counting at most `max`
/// (≥ 1, and `start + max ≤ data.len()`).
fn run_length(data: &[u8], start: usize, max: usize) -> usize {
    let value = data[start];
    let splat = u64::from_ne_bytes([value; 8]);
    let mut k = 1;
    while k + 8 <= max {
        let differ = word(data, start + k) ^ splat;
        if differ != 0 {
            return k + (differ.trailing_zeros() / 8) as usize;
        }
        k += 8;
    }
    while k < max && data[start + k] == value {
        k += 1;
    }
    k
}

/// The first index in `from..limit` where three equal bytes begin (all
/// three inside `data`), or `limit` if there is none: where the bytes
/// stored as they are, from a literal's start, end.
fn literal_end(data: &[u8], from: usize, limit: usize) -> usize {
    const ONES: u64 = u64::from_le_bytes([1; 8]);
    const HIGHS: u64 = u64::from_le_bytes([0x80; 8]);
    let n = data.len();
    let mut j = from;
    // Byte k of `same` is zero where data[j + k] = data[j + k + 1] = data[j + k + 2];
    // the lowest byte the zero-byte test flags is the first such k (flags
    // above a zero byte can be wrong, flags below it cannot).
    while j < limit && j + 10 <= n {
        let (a, b, c) = (word(data, j), word(data, j + 1), word(data, j + 2));
        let same = (a ^ b) | (b ^ c);
        let zero = same.wrapping_sub(ONES) & !same & HIGHS;
        if zero != 0 {
            return (j + (zero.trailing_zeros() / 8) as usize).min(limit);
        }
        j += 8;
    }
    while j < limit {
        if j + 2 < n && data[j] == data[j + 1] && data[j + 1] == data[j + 2] {
            return j;
        }
        j += 1;
    }
    limit
}

/// Eight bytes from `at`, lowest address in the lowest byte.
fn word(data: &[u8], at: usize) -> u64 {
    let bytes: [u8; 8] = data[at..at + 8].try_into().unwrap_or([0; 8]);
    u64::from_le_bytes(bytes)
}

/// The stored bytes of every scan line of `image` for a file whose channels
/// are `list` and whose compression is run lengths (`rle`) or none, in
/// order of increasing y; `None` if the channels are not this module's
/// (the caller then goes through the exr crate). The image's buffers are
/// `width × height` long (checked by the caller). On rayon's threads when
/// `threads`.
pub fn stored_lines(
    image: &Image,
    list: &[ChannelDescription],
    rle: bool,
    threads: bool,
) -> Option<Vec<Vec<u8>>> {
    use rayon::prelude::*;
    let channels = channels(list)?;
    let line_bytes = pixel_bytes(&channels) * image.width as usize;
    let line = |y: usize, scratch: &mut LineScratch| -> Vec<u8> {
        if !rle {
            let mut out = vec![0; line_bytes];
            line_samples(
                image,
                &channels,
                y,
                scratch,
                &mut RawLine {
                    out: &mut out,
                    at: 0,
                },
            );
            return out;
        }
        let mut separated = std::mem::take(&mut scratch.separated);
        separated.resize(line_bytes, 0);
        let (evens, odds) = separated.split_at_mut(line_bytes / 2);
        line_samples(
            image,
            &channels,
            y,
            scratch,
            &mut SplitLine { evens, odds, at: 0 },
        );
        let mut out = Vec::with_capacity(line_bytes);
        if !rle_separated(&separated, &mut scratch.predicted, &mut out) {
            out.clear();
            interleave(&separated, &mut out);
        }
        scratch.separated = separated;
        out
    };
    let h = image.height as usize;
    Some(if threads {
        (0..h)
            .into_par_iter()
            .map_init(LineScratch::default, |scratch, y| line(y, scratch))
            .collect()
    } else {
        let mut scratch = LineScratch::default();
        (0..h).map(|y| line(y, &mut scratch)).collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exr crate's token loop, as it is written there (its limits spelled out).
    fn reference_tokens(data: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        let (mut run_start, mut run_end) = (0usize, 1usize);
        while run_start < data.len() {
            while run_end < data.len()
                && data[run_start] == data[run_end]
                && (run_end - run_start) as i32 - 1 < 127
            {
                run_end += 1;
            }
            if run_end - run_start >= 3 {
                out.push(((run_end - run_start) as i32 - 1) as u8);
                out.push(data[run_start]);
                run_start = run_end;
            } else {
                while run_end < data.len()
                    && (run_end + 1 >= data.len()
                        || data[run_end] != data[run_end + 1]
                        || run_end + 2 >= data.len()
                        || data[run_end + 1] != data[run_end + 2])
                    && run_end - run_start < 127
                {
                    run_end += 1;
                }
                out.push((run_start as i32 - run_end as i32) as u8);
                out.extend_from_slice(&data[run_start..run_end]);
                run_start = run_end;
                run_end += 1;
            }
        }
        out
    }

    /// Bytes from a small generator: noise with runs of every length
    /// around the token limits, pairs and triples.
    fn bytes(seed: u64, n: usize, alphabet: u8) -> Vec<u8> {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let r = next();
            let value = (r % u64::from(alphabet)) as u8;
            let len = match (r >> 8) % 8 {
                0 => 1 + ((r >> 16) % 300) as usize,
                1 => [126, 127, 128, 129, 130, 255, 256, 257][((r >> 16) % 8) as usize],
                2 => 2,
                3 => 3,
                _ => 1,
            };
            out.extend(std::iter::repeat_n(value, len));
        }
        out.truncate(n);
        out
    }

    #[test]
    fn run_tokens_are_the_exr_crates() {
        for seed in 0..400u64 {
            let n =
                [0, 1, 2, 3, 7, 8, 9, 10, 11, 17, 127, 128, 129, 1000, 5000][seed as usize % 15];
            for alphabet in [1, 2, 3, 255] {
                let data = bytes(seed, n, alphabet);
                let mut ours = Vec::new();
                pack_runs(&data, &mut ours);
                assert_eq!(
                    ours,
                    reference_tokens(&data),
                    "seed {seed}, n {n}, alphabet {alphabet}"
                );
            }
        }
    }

    /// The even-offset bytes, then the odd-offset ones.
    fn split(raw: &[u8]) -> Vec<u8> {
        raw.iter()
            .step_by(2)
            .chain(raw.iter().skip(1).step_by(2))
            .copied()
            .collect()
    }

    #[test]
    fn blocks_that_do_not_shrink_are_stored_raw() {
        // Noise has no runs, before or after the prediction: its tokens
        // are longer than its bytes.
        let mut s = 0x2545_F491u32;
        let noise: Vec<u8> = (0..301)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                (s >> 24) as u8
            })
            .collect();
        let (mut predicted, mut out) = (Vec::new(), Vec::new());
        assert!(!rle_separated(&split(&noise), &mut predicted, &mut out));
        for raw in [&noise[..], &noise[..300], &noise[..1], &[]] {
            let mut back = Vec::new();
            interleave(&split(raw), &mut back);
            assert_eq!(back, raw);
        }
        // A constant line shrinks to a few tokens.
        out.clear();
        assert!(rle_separated(&split(&[0u8; 300]), &mut predicted, &mut out));
        assert!(out.len() < 16, "{} bytes", out.len());
    }
}
