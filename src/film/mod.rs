//! Film: the linear RGB pixels a renderer writes, their sRGB encoding, and image files.
//!
//! Renderers fill an [`Image`] of linear `f32` colours, or, asked for a PNG's bytes only,
//! their 8-bit sRGB encoding ([`encode_srgb8_into`], tile row by tile row, without the float
//! film: [`write_image_encoded`]). [`write_image`] picks the format from the
//! extension (`.png`: clamped to [0, 1], sRGB, 8 bits; `.exr`: linear float), writes a
//! temporary file beside the target and renames it, so a failed run never leaves half an image.

use std::fs::File;
use std::io::BufWriter;

use image::ImageEncoder;
use std::path::{Path, PathBuf};

use glam::Vec3;

pub mod cleanup;
pub mod compare;
pub mod part;
pub mod srgb_table;

use crate::error::{Error, Result};

/// A linear RGB image, row-major from the top-left pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
}

impl Image {
    /// A black image. Its pixels are allocated zeroed rather than filled: the system's zero
    /// pages are then first written (faulted in) by the threads that render them, not all by
    /// this one before they start (14 MB at 1080², PERF.md).
    pub fn new(width: u32, height: u32) -> Self {
        Image {
            width,
            height,
            pixels: bytemuck::allocation::zeroed_vec(width as usize * height as usize),
        }
    }

    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// The 8-bit sRGB encoding of every pixel, RGB interleaved (by table, exactly
    /// [`encode_srgb8`]: `srgb_table`; rows in parallel).
    pub fn to_srgb8(&self) -> Vec<u8> {
        use rayon::prelude::*;
        let mut out = vec![0u8; self.pixels.len() * 3];
        out.par_chunks_mut(3 * 4096)
            .zip(self.pixels.par_chunks(4096))
            .for_each(|(o, px)| encode_srgb8_into(px, o));
        out
    }
}

/// The 8-bit sRGB encoding of `pixels` into `out` (3 bytes a pixel, RGB), as
/// [`Image::to_srgb8`] gives it.
pub fn encode_srgb8_into(pixels: &[Vec3], out: &mut [u8]) {
    srgb_table::encode_srgb8_pixels(pixels, out);
}

/// Linear value to 8-bit sRGB: clamp to [0, 1] (NaN becomes 0), the sRGB transfer curve,
/// round to nearest.
pub fn encode_srgb8(linear: f32) -> u8 {
    let c = if linear > 0.0 { linear.min(1.0) } else { 0.0 };
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5).floor().clamp(0.0, 255.0) as u8
}

/// 8-bit sRGB back to linear.
pub fn decode_srgb8(v: u8) -> f32 {
    let s = v as f32 / 255.0;
    if s <= 0.040_45 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// Output formats, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    Png,
    Exr,
}

/// The format for `path`, or an error naming the extension; also checks that the file can be
/// written (its directory exists and takes a new file; it is not a directory), so a render is
/// not wasted on an output that cannot be written.
pub fn check_output_path(path: &Path) -> Result<OutputFormat> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let format = match ext.as_deref() {
        Some("png") => OutputFormat::Png,
        Some("exr") => OutputFormat::Exr,
        other => {
            return Err(Error::output(
                path,
                format!(
                    "unknown output extension {}: use .png (8-bit sRGB) or .exr (linear float)",
                    other.map_or("(none)".to_string(), |e| format!(".{e}"))
                ),
            ));
        }
    };
    check_writable(path)?;
    Ok(format)
}

/// Whether `path` can be replaced by a new file: not a directory, in a directory that exists
/// and takes a new file (probed by creating and removing the temporary file).
pub fn check_writable(path: &Path) -> Result<()> {
    let target = write_target(path);
    if target.is_dir() {
        return Err(Error::output(path, "is a directory"));
    }
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(Error::output(
            path,
            format!("output directory {} does not exist", dir.display()),
        ));
    }
    let probe = temporary_path(&target);
    let _registered = cleanup::register(&probe);
    match File::create_new(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(Error::output(
            path,
            format!("cannot write in {}: {e}", dir.display()),
        )),
    }
}

/// The file a write to `path` replaces: the target of a symbolic link (followed to the end),
/// else `path` itself. Writing through a link keeps the link, as editors do.
fn write_target(path: &Path) -> PathBuf {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::read_link(&p) {
            Ok(next) => {
                p = match p.parent() {
                    Some(dir) if next.is_relative() => dir.join(next),
                    _ => next,
                }
            }
            Err(_) => break,
        }
    }
    p
}

/// Writes a file atomically: `write` fills a temporary file beside the target, which is then
/// renamed over it. The target is the end of a symbolic link `path` may be (the link stays);
/// an existing target's permissions are kept. A failure removes the temporary file and is
/// reported against `path`. (A rename gives the file a new inode, so other hard links to the
/// old file keep the old content.)
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let target = write_target(path);
    let tmp = temporary_path(&target);
    let _guard = crate::film::cleanup::register(&tmp);
    let result = write(&tmp).and_then(|()| {
        crate::film::cleanup::test_hold();
        if let Ok(meta) = std::fs::metadata(&target) {
            std::fs::set_permissions(&tmp, meta.permissions())
                .map_err(|e| Error::output(path, format!("cannot keep its permissions: {e}")))?;
        }
        std::fs::rename(&tmp, &target)
            .map_err(|e| Error::output(path, format!("cannot rename the temporary file: {e}")))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `image` to `path` (format by extension) atomically ([`write_atomically`]).
pub fn write_image(image: &Image, path: &Path) -> Result<()> {
    write_image_encoded(image, None, path)
}

/// [`write_image`] of a render's output ([`crate::render::RenderOutput`]): a PNG takes its
/// 8-bit sRGB bytes (`srgb8`, 3 a pixel) when it has them, and then `image` may have no
/// pixels; other formats need the pixels.
pub fn write_image_encoded(image: &Image, srgb8: Option<&[u8]>, path: &Path) -> Result<()> {
    let format = check_output_path(path)?;
    let pixels = image.width as usize * image.height as usize;
    let srgb8 = srgb8.filter(|b| b.len() == 3 * pixels);
    let usable = match format {
        OutputFormat::Png => srgb8.is_some() || image.pixels.len() == pixels,
        OutputFormat::Exr => image.pixels.len() == pixels,
    };
    if !usable {
        return Err(Error::output(
            path,
            "the render kept no pixels for this format (an sRGB-only render writes PNG)",
        ));
    }
    write_atomically(path, |tmp| write_format(image, srgb8, tmp, path, format))
}

fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

fn write_format(
    image: &Image,
    srgb8: Option<&[u8]>,
    tmp: &Path,
    path: &Path,
    format: OutputFormat,
) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| Error::output(path, format!("cannot write: {e}"));
    let file = File::create(tmp).map_err(|e| err(&e))?;
    let mut out = BufWriter::new(file);
    match format {
        OutputFormat::Png => {
            let bytes = match srgb8 {
                Some(b) => std::borrow::Cow::Borrowed(b),
                None => std::borrow::Cow::Owned(image.to_srgb8()),
            };
            use image::codecs::png::{CompressionType, FilterType};
            // Paeth on every row, not the adaptive choice among all five filters per row: at
            // 1080², the seed room's PNG is written in 4.6 ms instead of 5.5 (0.3 % smaller),
            // the Cornell box's and the 1 M case's 0.3-0.4 ms faster (within 0.4 % in size), a
            // textured room's 0.6 ms faster and 3 % larger (PERF.md, session 18).
            image::codecs::png::PngEncoder::new_with_quality(
                &mut out,
                CompressionType::Fast,
                FilterType::Paeth,
            )
            .write_image(
                &bytes,
                image.width,
                image.height,
                image::ExtendedColorType::Rgb8,
            )
            .map_err(|e| err(&e))?;
        }
        OutputFormat::Exr => {
            // The encoder reads the film's own bytes: no copy of a float image that may be
            // gigabytes (16384² is 3.2 GB).
            let bytes: &[u8] = bytemuck::cast_slice(&image.pixels);
            image::codecs::openexr::OpenExrEncoder::new(&mut out)
                .write_image(
                    bytes,
                    image.width,
                    image.height,
                    image::ExtendedColorType::Rgb32F,
                )
                // The image crate files the exr crate's write errors (a full disk among them)
                // under "decoding": keep only the cause.
                .map_err(|e| err(&e.to_string().replace("Format error decoding OpenExr: ", "")))?;
        }
    }
    out.into_inner()
        .map_err(|e| err(&e))?
        .sync_all()
        .map_err(|e| err(&e))
}

/// Reads a PNG (decoded from sRGB) or EXR (linear) into a linear image.
pub fn read_image(path: &Path) -> Result<Image> {
    let img = image::open(path)
        .map_err(|e| Error::input(path, None, format!("cannot read image: {e}")))?;
    let is_exr = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    let pixels = if is_exr {
        img.to_rgb32f().pixels().map(|p| Vec3::from(p.0)).collect()
    } else {
        img.to_rgb8()
            .pixels()
            .map(|p| Vec3::from(p.0.map(decode_srgb8)))
            .collect()
    };
    Ok(Image {
        width: img.width(),
        height: img.height(),
        pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips_every_level() {
        for v in 0..=255u8 {
            assert_eq!(encode_srgb8(decode_srgb8(v)), v);
        }
        assert_eq!(encode_srgb8(f32::NAN), 0);
        assert_eq!(encode_srgb8(2.0), 255);
        assert_eq!(encode_srgb8(-1.0), 0);
        // 18 % grey is sRGB 0.4614 (117.65 of 255); the linear toe: 0.001 * 12.92 * 255 = 3.29.
        assert_eq!(encode_srgb8(0.18), 118);
        assert_eq!(encode_srgb8(0.001), 3);
    }
}
