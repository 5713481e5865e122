//! Part files: a part of a render as a linear float EXR that says what it is.
//!
//! The pixels are the part's tiles, packed in rows (`render::parts::pack_tiles`), RGB f32,
//! run-length compressed in 64 x 64 blocks (lossless, about as fast as uncompressed). The header carries, as text attributes named `lancer.*`, everything a
//! merge needs to check that parts belong together and to place them: the full image size,
//! the window, the tile side, the part index and count, the sample range and samples per
//! pixel, the background colour, a digest of everything that changes pixels, and the version
//! of lancer that wrote it. Writing is atomic (temporary file and rename).

use std::path::Path;

use exr::meta::attribute::{AttributeValue, Text};
use exr::prelude::{
    Encoding, Image as ExrImage, Layer, LayerAttributes, ReadChannels, ReadLayers,
    SpecificChannels, WritableImage,
};
use glam::Vec3;

use super::Image;
use crate::error::{Error, Result};

/// What a part file's header says, in plain numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct PartHeader {
    /// The full image's size.
    pub image_width: u32,
    pub image_height: u32,
    /// The window rendered, `[x, y, width, height]`: the file's pixels are its pixels.
    pub window: [u32; 4],
    /// Side of the part tiles, in pixels.
    pub tile: u32,
    pub part_index: u32,
    pub part_count: u32,
    /// Samples `samples_start..samples_end` of `spp`.
    pub samples_start: u32,
    pub samples_end: u32,
    pub spp: u32,
    /// The colour of a pixel no ray reached (what `--allow-missing` fills holes with).
    pub background: [f32; 3],
    /// Digest of the scene, settings and engine (hexadecimal).
    pub digest: String,
    /// The lancer version that wrote the part.
    pub version: String,
}

/// A part file's header and pixels.
#[derive(Clone, Debug)]
pub struct PartFile {
    pub header: PartHeader,
    pub image: Image,
}

const PREFIX: &str = "lancer.";

/// Most pixels a part file may declare: the largest window a render makes (16384², the
/// `scene::MAX_IMAGE_SIDE` limit squared; `tests/parts.rs` checks the two agree). The declared
/// size is checked before the pixels are allocated, so a hostile header cannot claim
/// gigabytes.
pub const MAX_PART_PIXELS: u64 = 16384 * 16384;

impl PartHeader {
    fn fields(&self) -> Vec<(&'static str, String)> {
        let list = |v: &[String]| v.join(",");
        vec![
            ("format", "part 1".to_string()),
            (
                "image",
                list(&[self.image_width.to_string(), self.image_height.to_string()]),
            ),
            ("window", list(&self.window.map(|v| v.to_string()))),
            ("tile", self.tile.to_string()),
            ("part", format!("{}/{}", self.part_index, self.part_count)),
            (
                "samples",
                format!("{}..{}", self.samples_start, self.samples_end),
            ),
            ("spp", self.spp.to_string()),
            // Shortest decimal that reads back to the same f32.
            (
                "background",
                list(&self.background.map(|v| format!("{v:?}"))),
            ),
            ("digest", self.digest.clone()),
            ("version", self.version.clone()),
        ]
    }

    fn parse(path: &Path, get: impl Fn(&str) -> Option<String>) -> Result<Self> {
        let field = |key: &str| {
            get(key).ok_or_else(|| {
                Error::input(
                    path,
                    Some(format!("header {PREFIX}{key}")),
                    "missing: not a lancer part file",
                )
            })
        };
        let bad = |key: &str, value: &str| {
            Error::input(
                path,
                Some(format!("header {PREFIX}{key}")),
                format!("cannot read `{value}`"),
            )
        };
        // `n` values of type T, split at `sep`.
        fn values<T: std::str::FromStr>(value: &str, sep: &str, n: usize) -> Option<Vec<T>> {
            let v: Vec<T> = value
                .split(sep)
                .map(|p| p.trim().parse().ok())
                .collect::<Option<_>>()?;
            (v.len() == n).then_some(v)
        }
        let numbers = |key: &str, sep: &str, n: usize| -> Result<Vec<u32>> {
            let value = field(key)?;
            values(&value, sep, n).ok_or_else(|| bad(key, &value))
        };
        let format = field("format")?;
        if format != "part 1" {
            return Err(bad("format", &format));
        }
        let image = numbers("image", ",", 2)?;
        let window = numbers("window", ",", 4)?;
        let part = numbers("part", "/", 2)?;
        let samples = numbers("samples", "..", 2)?;
        let background_text = field("background")?;
        let background: Vec<f32> =
            values(&background_text, ",", 3).ok_or_else(|| bad("background", &background_text))?;
        Ok(PartHeader {
            image_width: image[0],
            image_height: image[1],
            window: [window[0], window[1], window[2], window[3]],
            tile: numbers("tile", ",", 1)?[0],
            part_index: part[0],
            part_count: part[1],
            samples_start: samples[0],
            samples_end: samples[1],
            spp: numbers("spp", ",", 1)?[0],
            background: [background[0], background[1], background[2]],
            digest: field("digest")?,
            version: field("version")?,
        })
    }
}

/// Writes `image` (the part's packed tiles) with `header` to `path` (an `.exr`), atomically.
pub fn write_part(image: &Image, header: &PartHeader, path: &Path) -> Result<()> {
    if super::check_output_path(path)? != super::OutputFormat::Exr {
        return Err(Error::output(
            path,
            "a part is written as .exr (linear float, with its header)",
        ));
    }
    let width = image.width as usize;
    let pixels = |p: exr::math::Vec2<usize>| {
        let c = image.pixels[p.y() * width + p.x()];
        (c.x, c.y, c.z)
    };
    // Attributes of the (only) layer: the exr crate reads unknown attributes back there.
    let mut attributes = LayerAttributes::default();
    for (key, value) in header.fields() {
        attributes.other.insert(
            Text::from(format!("{PREFIX}{key}").as_str()),
            AttributeValue::Text(Text::from(value.as_str())),
        );
    }
    let layer = Layer::new(
        (width, image.height as usize),
        attributes,
        Encoding::FAST_LOSSLESS,
        SpecificChannels::rgb(pixels),
    );
    let exr = ExrImage::from_layer(layer);
    super::write_atomically(path, |tmp| {
        exr.write()
            .to_file(tmp)
            .map_err(|e| Error::output(path, format!("cannot write: {e}")))
    })
}

/// Reads a part file; an error names the file and, for a bad header, the attribute.
pub fn read_part(path: &Path) -> Result<PartFile> {
    let cannot =
        |e: exr::error::Error| Error::input(path, None, format!("cannot read the part: {e}"));
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(cannot)?;
    for h in &meta.headers {
        let (w, h) = (h.layer_size.width() as u64, h.layer_size.height() as u64);
        if w * h > MAX_PART_PIXELS {
            return Err(Error::input(
                path,
                None,
                format!("declares {w}x{h} pixels, more than any part holds ({MAX_PART_PIXELS})"),
            ));
        }
    }
    let exr = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |size, _| Image::new(size.width() as u32, size.height() as u32),
            |image: &mut Image, p, (r, g, b): (f32, f32, f32)| {
                let w = image.width as usize;
                image.pixels[p.y() * w + p.x()] = Vec3::new(r, g, b);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(cannot)?;
    let get = |key: &str| match exr
        .layer_data
        .attributes
        .other
        .get(&Text::from(format!("{PREFIX}{key}").as_str()))
    {
        Some(AttributeValue::Text(t)) => Some(t.to_string()),
        _ => None,
    };
    let header = PartHeader::parse(path, get)?;
    let image = exr.layer_data.channel_data.pixels;
    let tile = header.tile.max(1);
    if image.width % tile != 0 || image.height % tile != 0 {
        return Err(Error::input(
            path,
            None,
            format!(
                "the pixels are {}x{}, not tiles of {} pixels",
                image.width, image.height, header.tile
            ),
        ));
    }
    Ok(PartFile { header, image })
}
