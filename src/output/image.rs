//! Image files from rendered frames: EXR for compositing, PNG previews, a
//! contact sheet of a whole sequence, and an animated GIF.
//!
//! - EXR ([`write_exr`]): channels `R`, `G`, `B`, `A` (half float, linear,
//!   premultiplied by coverage over a transparent background: A is 0 where
//!   no surface is), `Z` (float, camera-space distance, +∞ for background) and
//!   `N.X`, `N.Y`, `N.Z` (float, world-space normal), compressed losslessly
//!   as [`ExrCompression`] says (run lengths by default); the header carries the
//!   camera as `worldToCamera` and `worldToNDC`.
//! - The background colour goes into the PNG previews and contact sheets only.
//! - PNG ([`write_png`]): 8-bit sRGB with straight alpha after a tone map
//!   that leaves values below 0.8 unchanged and rolls off highlights
//!   smoothly towards 1 ([`tone_map`]), deflated as [`PngCompression`] says.
//!
//! Every file is written completely or not at all (a temporary file beside
//! it, then renamed). Frames of a sequence are named
//! [`frame_file_name`]`("scene", 1, "exr")` = `scene.0001.exr`.

use super::OutputError;
use crate::output::atomic::{write_atomic, write_atomic_with};
use crate::output::exr_lines;
use crate::render::colormap::linear_to_srgb;
use crate::render::Image;
use image::{ImageEncoder, RgbaImage};
use std::path::{Path, PathBuf};

/// `<scene>.<frame, 4 digits>.<ext>`, frames counted from 1.
pub fn frame_file_name(scene: &str, frame: usize, ext: &str) -> String {
    format!("{scene}.{frame:04}.{ext}")
}

fn output_error(path: &Path, detail: impl std::fmt::Display) -> OutputError {
    OutputError::File {
        path: path.to_path_buf(),
        detail: detail.to_string(),
    }
}

/// How EXR files are compressed; every choice is lossless. Measured on a
/// 1280×720 frame of a 100k-triangle tube (`cargo bench --bench render`,
/// the README's benchmark table): run lengths write about three times
/// faster than deflate for 1.75× the size (a fifth of uncompressed); this
/// exr crate's PIZ is the slowest of all here.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
pub enum ExrCompression {
    /// No compression: the fastest to write, the largest.
    None,
    /// Run lengths: fast, a fifth of uncompressed on a rendered frame.
    #[default]
    Rle,
    /// Deflate per scan line.
    Zips,
    /// Deflate per 16 scan lines: the smallest, about three times slower than `Rle`.
    Zip,
    /// Wavelet + Huffman (smaller than `Rle`, the slowest to write here).
    Piz,
}

/// How PNG previews are deflated (the pixels are the same).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
pub enum PngCompression {
    /// The fastest deflate, a little larger.
    #[default]
    Fast,
    /// The encoder's balanced level.
    Balanced,
    /// The smallest files, several times slower.
    Best,
}

/// How image files are encoded, and whether an EXR is compressed on
/// threads of its own (off for the frames of a sequence, which run on
/// worker threads already).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ImageEncoding {
    pub exr: ExrCompression,
    pub png: PngCompression,
    pub exr_threads: bool,
}

/// Encode `image` as an EXR file in memory (see the module docs for
/// channels), with the default compression, on threads of its own.
///
/// # Errors
/// [`OutputError::File`] if the exr crate refuses the image (names `path`).
pub fn encode_exr(image: &Image, path: &Path) -> Result<Vec<u8>, OutputError> {
    encode_exr_with(
        image,
        path,
        &ImageEncoding {
            exr_threads: true,
            ..ImageEncoding::default()
        },
    )
}

/// Encode `image` as an EXR file in memory as `encoding` says.
///
/// # Errors
/// [`OutputError::File`] if the exr crate refuses the image (names `path`).
pub fn encode_exr_with(
    image: &Image,
    path: &Path,
    encoding: &ImageEncoding,
) -> Result<Vec<u8>, OutputError> {
    let pixels = image.width as usize * image.height as usize;
    let lengths = [
        image.rgba_clear.len(),
        image.depth.len(),
        image.normal.len(),
    ];
    if lengths.iter().any(|&n| n != pixels) {
        return Err(output_error(
            path,
            format!(
                "encoding EXR: a {}×{} image needs {pixels} samples a channel, its colour, depth and normal buffers hold {lengths:?}",
                image.width, image.height
            ),
        ));
    }
    match encoding.exr {
        ExrCompression::Rle | ExrCompression::None => encode_exr_lines(image, path, encoding),
        _ => encode_exr_by_crate(image, path, encoding),
    }
}

/// The exr crate's compression of `compression`.
fn exr_compression(compression: ExrCompression) -> exr::prelude::Compression {
    use exr::prelude::Compression;
    match compression {
        ExrCompression::None => Compression::Uncompressed,
        ExrCompression::Rle => Compression::RLE,
        ExrCompression::Zips => Compression::ZIP1,
        ExrCompression::Zip => Compression::ZIP16,
        ExrCompression::Piz => Compression::PIZ,
    }
}

/// The EXR image of `image` for the exr crate, its channels filled by
/// `samples` (given the channel's index in the module docs' list).
fn exr_image(
    image: &Image,
    compression: ExrCompression,
    samples: impl Fn(usize) -> exr::prelude::FlatSamples,
) -> exr::prelude::Image<exr::prelude::Layer<exr::prelude::AnyChannels<exr::prelude::FlatSamples>>>
{
    use exr::prelude::*;
    let size = (image.width as usize, image.height as usize);
    let names = ["R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z"];
    let channels = names
        .iter()
        .enumerate()
        .map(|(k, name)| AnyChannel::new(*name, samples(k)))
        .collect();
    let attributes = LayerAttributes {
        software_name: Some(Text::from("tubemorph")),
        world_to_camera: Some(
            image
                .world_to_camera
                .concat()
                .try_into()
                .unwrap_or_default(),
        ),
        world_to_normalized_device: Some(
            image.world_to_ndc.concat().try_into().unwrap_or_default(),
        ),
        ..LayerAttributes::default()
    };
    let blocks = Encoding {
        compression: exr_compression(compression),
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let layer = Layer::new(size, attributes, blocks, AnyChannels::sort(channels));
    exr::image::Image::from_layer(layer)
}

/// [`encode_exr_with`] through the exr crate's own sample path (every
/// compression).
fn encode_exr_by_crate(
    image: &Image,
    path: &Path,
    encoding: &ImageEncoding,
) -> Result<Vec<u8>, OutputError> {
    use exr::prelude::*;
    let samples = |k: usize| -> FlatSamples {
        match k {
            0..=3 => FlatSamples::F16(
                image
                    .rgba_clear
                    .iter()
                    .map(|p| f16::from_f32(p[k]))
                    .collect(),
            ),
            4 => FlatSamples::F32(image.depth.clone()),
            _ => FlatSamples::F32(image.normal.iter().map(|n| n[k - 5]).collect()),
        }
    };
    let exr = exr_image(image, encoding.exr, samples);
    // Room for the uncompressed pixels (8 channels: 4 half, 4 float) and
    // the header, so the buffer is not copied as it grows.
    let pixels = image.width as usize * image.height as usize;
    let mut bytes = std::io::Cursor::new(Vec::with_capacity(24 * pixels + (1 << 16)));
    let written = if encoding.exr_threads {
        exr.write().to_buffered(&mut bytes)
    } else {
        exr.write().non_parallel().to_buffered(&mut bytes)
    };
    written.map_err(|e| output_error(path, format!("encoding EXR: {e}")))?;
    Ok(bytes.into_inner())
}

/// [`encode_exr_with`] for run lengths or no compression: the exr crate's
/// header and chunk writer, the scan lines from [`exr_lines`] (the same
/// bytes as [`encode_exr_by_crate`], tested).
fn encode_exr_lines(
    image: &Image,
    path: &Path,
    encoding: &ImageEncoding,
) -> Result<Vec<u8>, OutputError> {
    use exr::block::chunk::{Chunk, CompressedBlock, CompressedScanLineBlock};
    use exr::block::writer::ChunksWriter;
    use exr::prelude::*;
    let fail = |e: exr::error::Error| output_error(path, format!("encoding EXR: {e}"));
    // Only the channels' names and sample types go into the header.
    let empty = |k: usize| match k {
        0..=3 => FlatSamples::F16(Vec::new()),
        _ => FlatSamples::F32(Vec::new()),
    };
    let headers = exr_image(image, encoding.exr, empty)
        .write()
        .infer_meta_data();
    let rle = encoding.exr == ExrCompression::Rle;
    let Some(lines) =
        exr_lines::stored_lines(image, &headers[0].channels.list, rle, encoding.exr_threads)
    else {
        return encode_exr_by_crate(image, path, encoding);
    };
    let total: usize = lines.iter().map(Vec::len).sum();
    let mut bytes = std::io::Cursor::new(Vec::with_capacity(total + 16 * lines.len() + (1 << 16)));
    exr::block::write(&mut bytes, headers, true, |_, writer| {
        for (y, line) in lines.into_iter().enumerate() {
            let chunk = Chunk {
                layer_index: 0,
                compressed_block: CompressedBlock::ScanLine(CompressedScanLineBlock {
                    y_coordinate: y as i32,
                    compressed_pixels_le: line,
                }),
            };
            writer.write_chunk(y, chunk)?;
        }
        Ok(())
    })
    .map_err(fail)?;
    Ok(bytes.into_inner())
}

/// Write `image` to `path` as EXR.
///
/// # Errors
/// [`OutputError::File`] naming `path` on any encoding or I/O failure.
pub fn write_exr(path: &Path, image: &Image) -> Result<(), OutputError> {
    let bytes = encode_exr(image, path)?;
    write_atomic(path, &bytes).map_err(|e| output_error(path, e))
}

/// Write `image` to `path` as EXR, encoded as `encoding` says.
///
/// # Errors
/// [`OutputError::File`] naming `path` on any encoding or I/O failure.
pub fn write_exr_with(
    path: &Path,
    image: &Image,
    encoding: &ImageEncoding,
) -> Result<(), OutputError> {
    let bytes = encode_exr_with(image, path, encoding)?;
    write_atomic(path, &bytes).map_err(|e| output_error(path, e))
}

/// Write frame `frame` (1-based) of `scene` into `dir` as
/// `<scene>.<frame:04>.exr` and its preview `<scene>.<frame:04>.png`;
/// returns both paths (EXR first).
///
/// # Errors
/// [`OutputError::File`] naming the file that could not be written.
pub fn write_frame_files(
    dir: &Path,
    scene: &str,
    frame: usize,
    image: &Image,
) -> Result<(PathBuf, PathBuf), OutputError> {
    let exr = dir.join(frame_file_name(scene, frame, "exr"));
    let png = dir.join(frame_file_name(scene, frame, "png"));
    write_exr(&exr, image)?;
    write_png(&png, image)?;
    Ok((exr, png))
}

/// The highlight roll-off used for previews: identity below the knee 0.8,
/// then `k + (1 − k)(1 − e^{−(x − k)/(1 − k)})`, continuous in value and
/// slope, approaching 1.
pub fn tone_map(x: f32) -> f32 {
    const K: f32 = 0.8;
    if x.is_nan() || x <= 0.0 {
        0.0
    } else if x <= K {
        x
    } else {
        K + (1.0 - K) * (1.0 - (-(x - K) / (1.0 - K)).exp())
    }
}

/// A straight linear value's 8-bit preview code: tone-mapped, sRGB-encoded,
/// rounded — `(srgb(tone_map(x)) · 255 + 0.5)` clamped to 0..=255.
pub fn preview_code(x: f32) -> u8 {
    (linear_to_srgb(tone_map(x)) * 255.0 + 0.5).clamp(0.0, 255.0) as u8
}

/// For each code `n` in 1..=255 the smallest non-negative `f32` whose
/// [`preview_code`] is at least `n` (found by bisection over the floats'
/// bit patterns, which order non-negative floats). The code is
/// non-decreasing in its argument (checked over every float in [0, 2] once,
/// and in the tests around every threshold), so a value's code is the
/// number of thresholds at or below it: a table walk instead of a power
/// and an exponential per channel.
fn preview_thresholds() -> &'static [f32; 255] {
    static TABLE: std::sync::OnceLock<[f32; 255]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [0.0f32; 255];
        for (k, slot) in t.iter_mut().enumerate() {
            let n = k as u8 + 1;
            // preview_code(0) = 0 < n ≤ 255 = preview_code(2).
            let (mut lo, mut hi) = (0u32, 2.0f32.to_bits());
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if preview_code(f32::from_bits(mid)) >= n {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            *slot = f32::from_bits(hi);
        }
        t
    })
}

/// The code at the start of each bucket of 2¹⁶ consecutive floats in [0, 2)
/// (bucket `b` starts at the float with bits `b << 16`); a bucket holds
/// at most a few thresholds, so a value's code is its bucket's plus a short scan.
fn preview_buckets() -> &'static [u8] {
    static BUCKETS: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BUCKETS.get_or_init(|| {
        (0..=(2.0f32.to_bits() >> 16))
            .map(|b| preview_code(f32::from_bits(b << 16)))
            .collect()
    })
}

/// [`preview_code`] by [`preview_thresholds`] and [`preview_buckets`]
/// (NaN and values ≤ 0 give 0, values ≥ 2 give 255, as computed).
fn preview_code_fast(table: &[f32; 255], buckets: &[u8], x: f32) -> u8 {
    if x.is_nan() || x <= 0.0 {
        return 0;
    }
    if x >= 2.0 {
        return 255;
    }
    let mut code = buckets[(x.to_bits() >> 16) as usize];
    while code < 255 && table[code as usize] <= x {
        code += 1;
    }
    code
}

/// The preview of `image`: tone-mapped, sRGB-encoded, straight alpha, 8 bits.
pub fn to_rgba8(image: &Image) -> RgbaImage {
    use rayon::prelude::*;
    let (table, buckets) = (preview_thresholds(), preview_buckets());
    let code = |p: &[f32; 4]| -> [u8; 4] {
        let a = p[3].clamp(0.0, 1.0);
        let q = |v: f32| -> u8 {
            let straight = if a > 0.0 { v / a } else { 0.0 };
            preview_code_fast(table, buckets, straight)
        };
        [q(p[0]), q(p[1]), q(p[2]), (a * 255.0 + 0.5) as u8]
    };
    let mut out = RgbaImage::new(image.width, image.height);
    let w = image.width.max(1) as usize;
    // A row at a time, and a pixel equal (bit for bit) to the one before
    // it — the background, most of a frame — takes that one's code.
    out.par_chunks_mut(4 * w)
        .zip(image.rgba.par_chunks(w))
        .for_each(|(dst, row)| {
            let mut last: Option<([u32; 4], [u8; 4])> = None;
            for (d, p) in dst.chunks_exact_mut(4).zip(row) {
                let bits = p.map(f32::to_bits);
                let c = match last {
                    Some((b, c)) if b == bits => c,
                    _ => {
                        let c = code(p);
                        last = Some((bits, c));
                        c
                    }
                };
                d.copy_from_slice(&c);
            }
        });
    out
}

/// Write an 8-bit sRGB RGBA image as PNG, atomically.
///
/// # Errors
/// [`OutputError::File`] naming the file.
pub fn write_rgba8_png(path: &Path, img: &RgbaImage) -> Result<(), OutputError> {
    write_rgba8_png_with(path, img, PngCompression::Fast)
}

/// Write an 8-bit sRGB RGBA image as PNG deflated as `compression` says, atomically.
///
/// # Errors
/// [`OutputError::File`] naming the file.
pub fn write_rgba8_png_with(
    path: &Path,
    img: &RgbaImage,
    compression: PngCompression,
) -> Result<(), OutputError> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let level = match compression {
        PngCompression::Fast => CompressionType::Fast,
        PngCompression::Balanced => CompressionType::Default,
        PngCompression::Best => CompressionType::Best,
    };
    write_atomic_with(path, |w| {
        PngEncoder::new_with_quality(w, level, FilterType::Adaptive)
            .write_image(
                img.as_raw(),
                img.width(),
                img.height(),
                image::ExtendedColorType::Rgba8,
            )
            .map_err(std::io::Error::other)
    })
    .map_err(|e| output_error(path, e))
}

/// Write the preview of `image` to `path` as PNG.
///
/// # Errors
/// [`OutputError::File`] naming `path`.
pub fn write_png(path: &Path, image: &Image) -> Result<(), OutputError> {
    write_rgba8_png(path, &to_rgba8(image))
}

/// Write the preview of `image` as PNG or EXR, chosen by the extension of
/// `path` (`.png` or `.exr`, any case).
///
/// # Errors
/// [`OutputError::File`] for another extension or a failed write.
pub fn write_image(path: &Path, image: &Image) -> Result<(), OutputError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") => write_png(path, image),
        Some("exr") => write_exr(path, image),
        _ => Err(output_error(
            path,
            "unsupported image format (expected .png or .exr)",
        )),
    }
}

/// A 3 × 5 pixel font for frame numbers on contact sheets.
const DIGITS: [[u8; 5]; 10] = [
    [0b111, 0b101, 0b101, 0b101, 0b111],
    [0b010, 0b110, 0b010, 0b010, 0b111],
    [0b111, 0b001, 0b111, 0b100, 0b111],
    [0b111, 0b001, 0b111, 0b001, 0b111],
    [0b101, 0b101, 0b111, 0b001, 0b001],
    [0b111, 0b100, 0b111, 0b001, 0b111],
    [0b111, 0b100, 0b111, 0b101, 0b111],
    [0b111, 0b001, 0b010, 0b010, 0b010],
    [0b111, 0b101, 0b111, 0b101, 0b111],
    [0b111, 0b101, 0b111, 0b001, 0b111],
];

/// Draw `number` at `(x, y)` in white on a dark box, `scale` pixels per font pixel.
fn draw_number(img: &mut RgbaImage, number: usize, x: u32, y: u32, scale: u32) {
    let text = number.to_string();
    let (cw, ch) = (4 * scale, 5 * scale);
    let box_w = cw * text.len() as u32 + scale;
    let box_h = ch + 2 * scale;
    for yy in y..(y + box_h).min(img.height()) {
        for xx in x..(x + box_w).min(img.width()) {
            img.put_pixel(xx, yy, image::Rgba([0, 0, 0, 200]));
        }
    }
    for (k, c) in text.bytes().enumerate() {
        let glyph = DIGITS[(c - b'0') as usize];
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..3u32 {
                if bits & (0b100 >> col) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let px = x + scale + k as u32 * cw + col * scale + dx;
                        let py = y + scale + row as u32 * scale + dy;
                        if px < img.width() && py < img.height() {
                            img.put_pixel(px, py, image::Rgba([255, 255, 255, 255]));
                        }
                    }
                }
            }
        }
    }
}

/// Lay `frames` out in a grid of `columns`, each scaled to `thumb_width`
/// pixels wide (aspect kept; all frames take the first frame's cell size),
/// with 4 pixels between cells and the 1-based frame number in the corner.
pub fn contact_sheet(frames: &[RgbaImage], columns: u32, thumb_width: u32) -> RgbaImage {
    let Some(first) = frames.first() else {
        return RgbaImage::new(1, 1);
    };
    let columns = columns.clamp(1, frames.len() as u32);
    let rows = (frames.len() as u32).div_ceil(columns);
    let tw = thumb_width.clamp(8, first.width().max(8));
    let th = ((u64::from(first.height()) * u64::from(tw)) / u64::from(first.width().max(1))).max(1)
        as u32;
    let gap = 4;
    let mut sheet = RgbaImage::from_pixel(
        columns * (tw + gap) + gap,
        rows * (th + gap) + gap,
        image::Rgba([24, 24, 26, 255]),
    );
    let scale = (tw / 100).max(1);
    for (i, frame) in frames.iter().enumerate() {
        let thumb = image::imageops::resize(frame, tw, th, image::imageops::FilterType::Triangle);
        let x = gap + (i as u32 % columns) * (tw + gap);
        let y = gap + (i as u32 / columns) * (th + gap);
        image::imageops::overlay(&mut sheet, &thumb, i64::from(x), i64::from(y));
        draw_number(&mut sheet, i + 1, x + 2, y + 2, scale);
    }
    sheet
}

fn read_png(path: &Path) -> Result<RgbaImage, OutputError> {
    let bytes = crate::sandbox::Sandbox::new()
        .read(path, crate::limits::MAX_IMAGE_FILE_BYTES)
        .map_err(|e| output_error(path, format!("reading frame: {e}")))?;
    let (w, h, px) = decode_rgba8(path, &bytes, false)
        .map_err(|e| output_error(path, format!("reading frame: {e}")))?;
    RgbaImage::from_raw(w, h, px).ok_or_else(|| output_error(path, "reading frame: bad size"))
}

/// Write a contact sheet of the PNG files `frames` (in order) with `columns`
/// columns and 320-pixel thumbnails.
///
/// # Errors
/// [`OutputError::File`] naming the frame that cannot be read or the sheet
/// that cannot be written; also for an empty list.
pub fn write_contact_sheet(
    path: &Path,
    frames: &[PathBuf],
    columns: u32,
) -> Result<(), OutputError> {
    if frames.is_empty() {
        return Err(output_error(path, "contact sheet of no frames"));
    }
    let imgs = frames
        .iter()
        .map(|p| read_png(p))
        .collect::<Result<Vec<_>, _>>()?;
    write_rgba8_png(path, &contact_sheet(&imgs, columns, 320))
}

/// Write a contact sheet of rendered `frames` with `columns` columns and
/// 320-pixel thumbnails.
///
/// # Errors
/// [`OutputError::File`] naming `path`; also for an empty list.
pub fn write_contact_sheet_images(
    path: &Path,
    frames: &[Image],
    columns: u32,
) -> Result<(), OutputError> {
    if frames.is_empty() {
        return Err(output_error(path, "contact sheet of no frames"));
    }
    let imgs: Vec<RgbaImage> = frames.iter().map(to_rgba8).collect();
    write_rgba8_png(path, &contact_sheet(&imgs, columns, 320))
}

/// Write an animated, looping GIF of `frames` (PNG files, in order) at `fps`
/// frames per second, scaled to at most `max_width` pixels wide. Colours are
/// quantized per frame (NeuQuant), alpha is flattened onto the frame's own
/// background.
///
/// # Errors
/// [`OutputError::File`] naming the unreadable frame or `path`.
pub fn write_gif(
    path: &Path,
    frames: &[PathBuf],
    fps: f64,
    max_width: u32,
) -> Result<(), OutputError> {
    let imgs = frames
        .iter()
        .map(|p| read_png(p))
        .collect::<Result<Vec<_>, _>>()?;
    write_gif_rgba8(path, &imgs, fps, max_width)
}

/// [`write_gif`] for frames already in memory (preview pixels, see [`to_rgba8`]).
///
/// # Errors
/// [`OutputError::File`] naming `path`.
pub fn write_gif_rgba8(
    path: &Path,
    frames: &[RgbaImage],
    fps: f64,
    max_width: u32,
) -> Result<(), OutputError> {
    if frames.is_empty() {
        return Err(output_error(path, "animation of no frames"));
    }
    let fps = if fps.is_finite() && fps > 0.0 {
        fps
    } else {
        24.0
    };
    let delay_ms = (1000.0 / fps).round().max(10.0) as u32;
    let first = &frames[0];
    let w = first.width().min(max_width.max(16));
    let h = ((u64::from(first.height()) * u64::from(w)) / u64::from(first.width().max(1))).max(1)
        as u32;
    let gif_frames: Vec<image::Frame> = frames
        .iter()
        .map(|f| {
            let mut small = if f.width() == w && f.height() == h {
                f.clone()
            } else {
                image::imageops::resize(f, w, h, image::imageops::FilterType::Triangle)
            };
            for p in small.pixels_mut() {
                p.0[3] = 255;
            }
            image::Frame::from_parts(small, 0, 0, image::Delay::from_numer_denom_ms(delay_ms, 1))
        })
        .collect();
    write_atomic_with(path, |w| {
        let mut enc = image::codecs::gif::GifEncoder::new_with_speed(w, 10);
        enc.set_repeat(image::codecs::gif::Repeat::Infinite)
            .map_err(std::io::Error::other)?;
        enc.encode_frames(gif_frames).map_err(std::io::Error::other)
    })
    .map_err(|e| output_error(path, e))
}

/// Decode a PNG (or any format `image` reads) or, with `exr`, an EXR's
/// first RGBA layer into 8-bit RGBA (EXR values clamped to [0, 1]), for
/// comparisons. `path` is for messages. The header is checked before any
/// pixel is decoded: at most [`MAX_IMAGE_PIXELS`](crate::limits::MAX_IMAGE_PIXELS)
/// pixels, and for EXR no more chunks than the bytes can hold.
///
/// # Errors
/// A one-line message naming `path`.
pub fn decode_rgba8(path: &Path, bytes: &[u8], exr: bool) -> Result<(u32, u32, Vec<u8>), String> {
    use crate::limits::{MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};
    let too_big = |w: u64, h: u64| {
        format!(
            "{}: image {w}×{h} is more than the limit of {MAX_IMAGE_PIXELS} pixels",
            path.display()
        )
    };
    if exr {
        use exr::prelude::*;
        let bad = |e: exr::error::Error| {
            format!(
                "{}: {}",
                path.display(),
                crate::util::text::excerpt(&e.to_string(), 160)
            )
        };
        let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
            .map_err(bad)?;
        let mut chunks = 0u64;
        for h in &meta.headers {
            let (w, hh) = (h.layer_size.0 as u64, h.layer_size.1 as u64);
            if w > u64::from(MAX_IMAGE_SIDE)
                || hh > u64::from(MAX_IMAGE_SIDE)
                || w.saturating_mul(hh) > MAX_IMAGE_PIXELS
            {
                return Err(too_big(w, hh));
            }
            chunks = chunks.saturating_add(h.chunk_count as u64);
        }
        if chunks.saturating_mul(8) > bytes.len() as u64 {
            return Err(format!(
                "{}: the header promises {chunks} chunks, more than its {} bytes can hold",
                path.display(),
                bytes.len()
            ));
        }
        let img = read()
            .no_deep_data()
            .largest_resolution_level()
            .rgba_channels(
                |res, _| {
                    (
                        res.width() as u32,
                        res.height() as u32,
                        vec![0u8; res.width() * res.height() * 4],
                    )
                },
                |(w, _, px): &mut (u32, u32, Vec<u8>), pos, (r, g, b, a): (f32, f32, f32, f32)| {
                    let i = (pos.y() * *w as usize + pos.x()) * 4;
                    for (k, v) in [r, g, b, a].into_iter().enumerate() {
                        if let Some(p) = px.get_mut(i + k) {
                            *p = (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
                        }
                    }
                },
            )
            .first_valid_layer()
            .all_attributes()
            .from_buffered(std::io::Cursor::new(bytes))
            .map_err(bad)?;
        return Ok(img.layer_data.channel_data.pixels);
    }
    let bad = |e: image::ImageError| {
        format!(
            "{}: {}",
            path.display(),
            crate::util::text::excerpt(&e.to_string(), 160)
        )
    };
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(MAX_IMAGE_PIXELS * 8);
    let reader = |limits: image::Limits| -> Result<image::ImageReader<_>, String> {
        let mut r = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format!("{}: {e}", path.display()))?;
        r.limits(limits);
        Ok(r)
    };
    let (w, h) = reader(limits.clone())?.into_dimensions().map_err(bad)?;
    if u64::from(w) * u64::from(h) > MAX_IMAGE_PIXELS {
        return Err(too_big(w.into(), h.into()));
    }
    let img = reader(limits)?.decode().map_err(bad)?.to_rgba8();
    Ok((img.width(), img.height(), img.into_raw()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    /// A frame-like image: a shaded disc (smooth colour, depth and normals)
    /// on a transparent background, a band of noise, and NaN, infinite and
    /// subnormal samples.
    fn synthetic_image(width: u32, height: u32, seed: u32) -> Image {
        let n = (width * height) as usize;
        let mut image = Image {
            width,
            height,
            rgba: vec![[0.0; 4]; n],
            rgba_clear: vec![[0.0; 4]; n],
            depth: vec![f32::INFINITY; n],
            normal: vec![[0.0; 3]; n],
            world_to_camera: [[0.5; 4]; 4],
            world_to_ndc: [[0.25; 4]; 4],
        };
        let mut s = seed.wrapping_mul(2_654_435_761) | 1;
        let mut noise = move || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32
        };
        let (cx, cy, r) = (
            width as f32 * 0.45,
            height as f32 * 0.5,
            height.min(width) as f32 * 0.4,
        );
        for y in 0..height {
            for x in 0..width {
                let i = (y * width + x) as usize;
                let (dx, dy) = ((x as f32 - cx) / r, (y as f32 - cy) / r);
                let q = dx * dx + dy * dy;
                if q < 1.0 {
                    let nz = (1.0 - q).sqrt();
                    image.rgba_clear[i] = [0.8 * nz, 0.6 * nz, 0.5 * nz + 0.1 * dx, 1.0];
                    image.depth[i] = 10.0 - nz;
                    image.normal[i] = [dx, dy, nz];
                }
                if y == height / 3 {
                    image.rgba_clear[i] = [noise(), noise() * 4.0, -noise(), noise()];
                    image.depth[i] = noise() * 100.0;
                    image.normal[i] = [noise(), -noise(), noise()];
                }
            }
        }
        if n > 3 {
            image.rgba_clear[1] = [f32::NAN, f32::INFINITY, 1e-40, 65504.0 * 2.0];
            image.depth[2] = f32::NAN;
            image.normal[3] = [1e-42, f32::NEG_INFINITY, -0.0];
        }
        image
    }

    #[test]
    fn previews_are_each_pixels_code() {
        // Runs of equal pixels (the background), edges, noise and NaN.
        let mut image = synthetic_image(97, 31, 7);
        let bg = [0.2, 0.3, 0.4, 1.0];
        image.rgba = image
            .rgba_clear
            .iter()
            .map(|p| [0, 1, 2, 3].map(|k| p[k] + bg[k] * (1.0 - p[3].clamp(0.0, 1.0))))
            .collect();
        image.rgba[5] = [f32::NAN, 0.5, 0.5, 0.5];
        image.rgba[6] = [0.5, 0.5, 0.5, 0.0];
        let preview = to_rgba8(&image);
        for (p, q) in image.rgba.iter().zip(preview.pixels()) {
            let a = p[3].clamp(0.0, 1.0);
            let code = |v: f32| preview_code(if a > 0.0 { v / a } else { 0.0 });
            let want = [code(p[0]), code(p[1]), code(p[2]), (a * 255.0 + 0.5) as u8];
            assert_eq!(q.0, want, "{p:?}");
        }
    }

    #[test]
    fn an_image_whose_buffers_are_short_is_an_error_not_a_panic() {
        let mut image = synthetic_image(8, 4, 1);
        image.depth.truncate(5);
        for exr in [
            ExrCompression::Rle,
            ExrCompression::None,
            ExrCompression::Zip,
        ] {
            let encoding = ImageEncoding {
                exr,
                ..ImageEncoding::default()
            };
            let error = encode_exr_with(&image, Path::new("x.exr"), &encoding).unwrap_err();
            assert!(error.to_string().contains("x.exr"), "{error}");
        }
    }

    #[test]
    fn run_length_and_raw_exrs_are_the_exr_crates_bytes() {
        let path = Path::new("x.exr");
        for (k, (w, h)) in [
            (1, 1),
            (2, 3),
            (5, 4),
            (64, 40),
            (127, 9),
            (200, 120),
            (1280, 16),
        ]
        .into_iter()
        .enumerate()
        {
            let image = synthetic_image(w, h, k as u32 + 1);
            for exr in [ExrCompression::Rle, ExrCompression::None] {
                for exr_threads in [false, true] {
                    let encoding = ImageEncoding {
                        exr,
                        exr_threads,
                        ..ImageEncoding::default()
                    };
                    let ours = encode_exr_lines(&image, path, &encoding).unwrap();
                    let crates = encode_exr_by_crate(&image, path, &encoding).unwrap();
                    assert!(ours == crates, "{w}×{h} {exr:?} threads {exr_threads}");
                }
            }
        }
    }

    #[test]
    fn tone_map_is_continuous_and_bounded() {
        assert_eq!(tone_map(0.5), 0.5);
        assert!((tone_map(0.8 + 1e-4) - (0.8 + 1e-4)).abs() < 1e-6);
        assert!(tone_map(100.0) <= 1.0);
        assert!(tone_map(2.0) > tone_map(1.5));
    }

    #[test]
    fn preview_codes_by_table_are_the_computed_codes() {
        let (table, buckets) = (preview_thresholds(), preview_buckets());
        assert!(table.windows(2).all(|w| w[0] < w[1]));
        let check = |x: f32| {
            assert_eq!(
                preview_code_fast(table, buckets, x),
                preview_code(x),
                "{x:e}"
            )
        };
        // Around every threshold, 64 floats each side.
        for &t in table.iter() {
            let b = t.to_bits();
            for k in b.saturating_sub(64)..=b + 64 {
                check(f32::from_bits(k));
            }
        }
        // A dense sweep, beyond the knee and the saturation, and the odd values.
        for k in 0..=400_000 {
            check(k as f32 * 1e-5);
        }
        for x in [
            -1.0,
            -0.0,
            0.0,
            1e-30,
            3.0,
            1e9,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ] {
            check(x);
        }
    }

    /// Every float in [0, 2] (about 10⁹; run once, `--ignored`, ~1 min).
    #[test]
    #[ignore]
    fn preview_codes_by_table_exhaustively() {
        let (table, buckets) = (preview_thresholds(), preview_buckets());
        let top = 2.0f32.to_bits();
        let bad = (0..=top)
            .into_par_iter()
            .filter(|&b| {
                let x = f32::from_bits(b);
                preview_code_fast(table, buckets, x) != preview_code(x)
            })
            .count();
        assert_eq!(bad, 0);
    }

    #[test]
    fn frame_names() {
        assert_eq!(frame_file_name("bend", 1, "exr"), "bend.0001.exr");
        assert_eq!(frame_file_name("bend", 12345, "png"), "bend.12345.png");
    }
}
