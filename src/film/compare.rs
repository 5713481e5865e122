//! Error between two images of the same size: the figures `lancer compare` prints and the
//! accuracy tables of PERF.md use.
//!
//! Linear-light figures (RMSE, PSNR with peak 1, max and mean absolute error) are taken over
//! every channel of every pixel; 8-bit figures count pixels whose largest channel difference
//! after sRGB encoding exceeds 0, 1 and 2 levels. PNG inputs are decoded from sRGB, so two PNGs
//! that differ by one level differ by about 1/255 of the local sRGB slope in linear terms.

use serde::Serialize;

use super::{Image, encode_srgb8};
use crate::error::{Error, Result};

/// What [`compare`] measures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    pub width: u32,
    pub height: u32,
    pub rmse: f64,
    /// 20 log10(1 / RMSE); infinite for identical images.
    pub psnr_db: f64,
    pub max_abs: f64,
    pub mean_abs: f64,
    /// Pixels whose largest 8-bit channel difference exceeds 0, 1 and 2 levels.
    pub pixels_over_0: u64,
    pub pixels_over_1: u64,
    pub pixels_over_2: u64,
    pub percent_over_0: f64,
    pub percent_over_1: f64,
    pub percent_over_2: f64,
    /// The largest 8-bit channel difference of any pixel.
    pub max_levels: u8,
}

/// Two image files read and compared ([`compare_files`]).
pub struct FileComparison {
    pub a: Image,
    pub b: Image,
    pub figures: Comparison,
}

/// Reads the images at `a` and `b` (PNG decoded from sRGB, or EXR) and compares them; images of
/// different sizes are an input error naming `b`.
pub fn compare_files(a: &std::path::Path, b: &std::path::Path) -> Result<FileComparison> {
    let (image_a, image_b) = (super::read_image(a)?, super::read_image(b)?);
    let figures = compare(&image_a, &image_b).map_err(|e| match e {
        Error::Setting { message, .. } => Error::input(
            b,
            None,
            format!("cannot compare with {}: {message}", a.display()),
        ),
        other => other,
    })?;
    Ok(FileComparison {
        a: image_a,
        b: image_b,
        figures,
    })
}

/// Compares `a` and `b`; they must have the same size.
pub fn compare(a: &Image, b: &Image) -> Result<Comparison> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::setting(
            "images",
            format!(
                "sizes differ: {}x{} and {}x{}",
                a.width, a.height, b.width, b.height
            ),
        ));
    }
    let (mut sq, mut abs, mut max_abs) = (0.0f64, 0.0f64, 0.0f64);
    let mut over = [0u64; 3];
    let mut max_levels = 0u8;
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        let mut levels = 0u8;
        for k in 0..3 {
            let e = (pa[k] as f64 - pb[k] as f64).abs();
            let e = if e.is_finite() { e } else { f64::INFINITY };
            sq += e * e;
            abs += e;
            max_abs = max_abs.max(e);
            levels = levels.max(encode_srgb8(pa[k]).abs_diff(encode_srgb8(pb[k])));
        }
        for (i, o) in over.iter_mut().enumerate() {
            *o += (levels as usize > i) as u64;
        }
        max_levels = max_levels.max(levels);
    }
    let n = a.pixels.len().max(1) as f64;
    let rmse = (sq / (3.0 * n)).sqrt();
    let pct = |c: u64| 100.0 * c as f64 / n;
    Ok(Comparison {
        width: a.width,
        height: a.height,
        rmse,
        psnr_db: if rmse == 0.0 {
            f64::INFINITY
        } else {
            20.0 * (1.0 / rmse).log10()
        },
        max_abs,
        mean_abs: abs / (3.0 * n),
        pixels_over_0: over[0],
        pixels_over_1: over[1],
        pixels_over_2: over[2],
        percent_over_0: pct(over[0]),
        percent_over_1: pct(over[1]),
        percent_over_2: pct(over[2]),
        max_levels,
    })
}

/// A false-colour picture of the 8-bit difference: black where equal, dark blue for 1 level,
/// cyan for 2, yellow for 3 to 15, red for 16 or more. Colours are linear (written as sRGB).
pub fn difference_image(a: &Image, b: &Image) -> Result<Image> {
    compare(a, b)?;
    let mut out = Image::new(a.width, a.height);
    for ((pa, pb), o) in a.pixels.iter().zip(&b.pixels).zip(&mut out.pixels) {
        let levels = (0..3)
            .map(|k| encode_srgb8(pa[k]).abs_diff(encode_srgb8(pb[k])))
            .max()
            .unwrap_or(0);
        *o = match levels {
            0 => glam::Vec3::ZERO,
            1 => glam::Vec3::new(0.0, 0.0, 0.35),
            2 => glam::Vec3::new(0.0, 0.8, 0.8),
            3..=15 => glam::Vec3::new(1.0, 1.0, 0.0),
            _ => glam::Vec3::new(1.0, 0.0, 0.0),
        };
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn figures_of_a_known_difference() {
        let mut a = Image::new(2, 2);
        a.pixels.fill(Vec3::splat(0.5));
        let mut b = a.clone();
        b.pixels[0] = Vec3::new(0.5, 0.5, 0.6);
        let c = compare(&a, &b).unwrap();
        // One channel of twelve differs by 0.1: RMSE = sqrt(0.01 / 12).
        assert!(
            (c.rmse - (0.01f64 / 12.0).sqrt()).abs() < 1e-7,
            "{}",
            c.rmse
        );
        assert!((c.max_abs - 0.1).abs() < 1e-6);
        assert_eq!((c.pixels_over_0, c.pixels_over_2), (1, 1));
        assert_eq!(c.percent_over_0, 25.0);
        assert!(c.max_levels > 2);
        let same = compare(&a, &a).unwrap();
        assert_eq!(
            (same.rmse, same.psnr_db, same.max_levels),
            (0.0, f64::INFINITY, 0)
        );
        assert!(compare(&a, &Image::new(3, 2)).is_err());
        let d = difference_image(&a, &b).unwrap();
        assert_eq!(d.pixels[0], Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(d.pixels[1], Vec3::ZERO);
    }
}
