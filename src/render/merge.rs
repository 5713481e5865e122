//! Joining parts ([`super::parts`]) into the image one render would have made.
//!
//! [`part_header`] says what a part is (with [`digest`], a hash of everything that changes
//! pixels); [`merge`] checks that the parts belong to one render and cover it, and places
//! their pixels. A pixel rendered by one part with all its samples is copied as it is, so a
//! merge of such parts is bit-identical to the single render. Parts of sample ranges are
//! averaged with weights by sample count, in f64 (README, "Rendering on a cluster", states
//! the bound).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::parts::{
    PART_TILE, Part, PixelSet, SampleRange, pack_tiles, packed_origin, packed_size, part_of_tiles,
    tile_count,
};
use super::sampling::mix;
use super::{Engine, RenderOptions};
use crate::error::{Error, Result};
use crate::film::Image;
use crate::film::part::{PartFile, PartHeader};
use crate::scene::{Crop, MAX_IMAGE_SIDE, MAX_SPP, Scene};

/// A 64-bit hash of a stream of words, in chunks hashed in parallel and joined in order.
fn hash_words(words: &[u32], seed: u64) -> u64 {
    let chunk_hashes: Vec<u64> = words
        .par_chunks(1 << 16)
        .map(|chunk| {
            let mut h = seed;
            for &w in chunk {
                h = mix(h ^ w as u64);
            }
            h
        })
        .collect();
    chunk_hashes
        .into_iter()
        .fold(mix(seed ^ words.len() as u64), |h, c| mix(h ^ c))
}

/// A digest of everything that changes `scene`'s pixels under `engine`: the triangles,
/// materials and their textures, normals, texture coordinates, lights, camera and settings,
/// the engine and its options (except the tile size, which changes no pixel) and lancer's
/// version. Two renders with the same digest make the same image; the paths the scene was
/// loaded from do not count (nodes may mount the files elsewhere). 128 bits, hexadecimal.
pub fn digest(scene: &Scene, engine: &Engine) -> String {
    let engine_text = match engine {
        Engine::Packet(options) => format!(
            "packet {:?}",
            super::wavefront::PacketOptions {
                tile: None,
                ..*options
            }
        ),
        Engine::Reference => "reference".to_string(),
    };
    let description = format!(
        "lancer {} | {engine_text} | {:?} | {:?} | {:?} | {:?} | {:?}",
        env!("CARGO_PKG_VERSION"),
        scene.settings,
        scene.camera,
        scene.lights,
        scene.area_lights,
        scene.materials,
    );
    let text: Vec<u32> = description.bytes().map(u32::from).collect();
    let floats = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<u32>>();
    let triangles: &[f32] = bytemuck::cast_slice(&scene.triangles);
    let normals: &[f32] = bytemuck::cast_slice(&scene.normals);
    let uvs: &[f32] = bytemuck::cast_slice(&scene.uvs);
    let mut parts = vec![
        text,
        floats(triangles),
        scene.triangle_material.clone(),
        floats(normals),
        floats(uvs),
    ];
    for t in &scene.textures {
        let mut words = vec![t.width, t.height];
        words.extend(t.texels().iter().map(|p| u32::from_le_bytes(*p)));
        parts.push(words);
    }
    let [a, b] = [0x5eed_0001u64, 0x5eed_0002].map(|seed| {
        parts
            .iter()
            .fold(seed, |h, words| mix(h ^ hash_words(words, seed)))
    });
    format!("{a:016x}{b:016x}")
}

/// The header of the part `options` asks for (`0/1` and all samples when it asks for none).
pub fn part_header(scene: &Scene, engine: &Engine, options: &RenderOptions) -> PartHeader {
    let s = &scene.settings;
    let w = s.window();
    let part = options.part.unwrap_or(Part { index: 0, count: 1 });
    let samples = options.samples.unwrap_or(SampleRange {
        start: 0,
        end: s.spp,
    });
    PartHeader {
        image_width: s.width,
        image_height: s.height,
        window: [w.x, w.y, w.width, w.height],
        tile: PART_TILE,
        part_index: part.index,
        part_count: part.count,
        samples_start: samples.start,
        samples_end: samples.end,
        spp: s.spp,
        background: s.background.to_array(),
        digest: digest(scene, engine),
        version: env!("CARGO_PKG_VERSION").to_string(),
    }
}

/// Writes the part `header` describes of a render's window-sized `image` to `path`: its tiles
/// packed ([`pack_tiles`]), with the header, atomically.
pub fn write_part(image: &Image, header: &PartHeader, path: &Path) -> Result<()> {
    let [x, y, width, height] = header.window;
    let window = Crop {
        x,
        y,
        width,
        height,
    };
    let set = PixelSet::of_part(
        window,
        Part {
            index: header.part_index,
            count: header.part_count,
        },
    )?;
    let packed = pack_tiles(image, window, &set.tile_numbers());
    crate::film::part::write_part(&packed, header, path)
}

/// What [`merge`] made.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The window's image.
    pub image: Image,
    /// The parts that were missing ("part 3/8, samples 0..16"), when allowed.
    pub missing: Vec<String>,
    /// Pixels filled with the background because no part held them.
    pub filled_pixels: u64,
}

/// Joins `parts` (read from their paths). The parts must have one digest, image size,
/// window, tile, part count, sample count and background; their sample ranges must not
/// overlap and must together be `0..spp`; no (part, samples) pair may come twice. Unless
/// `allow_missing`, every part of every range must be there; with it, a pixel is the
/// weighted mean of the ranges present and the background where none is, and the result
/// says what was missing.
pub fn merge(parts: &[(PathBuf, PartFile)], allow_missing: bool) -> Result<Merged> {
    let Some((first_path, first)) = parts.first() else {
        return Err(Error::Parts("no part files given".to_string()));
    };
    let h0 = &first.header;
    for (path, p) in &parts[1..] {
        let h = &p.header;
        let differs = |what: &str| {
            Error::input(
                path,
                Some(format!("header lancer.{what}")),
                format!(
                    "differs from {}: the parts are not of one render",
                    first_path.display()
                ),
            )
        };
        if h.digest != h0.digest {
            return Err(Error::input(
                path,
                Some("header lancer.digest".into()),
                format!(
                    "differs from {}'s: another scene, other settings, other engine options \
                     (the packet width among them) or another lancer version",
                    first_path.display()
                ),
            ));
        }
        for (what, same) in [
            (
                "image",
                [h.image_width, h.image_height] == [h0.image_width, h0.image_height],
            ),
            ("window", h.window == h0.window),
            ("tile", h.tile == h0.tile),
            ("part", h.part_count == h0.part_count),
            ("spp", h.spp == h0.spp),
            ("background", h.background == h0.background),
        ] {
            if !same {
                return Err(differs(what));
            }
        }
    }
    // The first header's figures, within what a render makes, before anything is allocated
    // for them (the others must equal them).
    let [wx, wy, ww, wh] = h0.window;
    let bad = |what: &str, message: String| {
        Err(Error::input(
            first_path,
            Some(format!("header lancer.{what}")),
            message,
        ))
    };
    if h0.image_width == 0
        || h0.image_height == 0
        || h0.image_width > MAX_IMAGE_SIDE
        || h0.image_height > MAX_IMAGE_SIDE
    {
        return bad("image", format!("each side must be 1 to {MAX_IMAGE_SIDE}"));
    }
    if ww == 0
        || wh == 0
        || wx as u64 + ww as u64 > h0.image_width as u64
        || wy as u64 + wh as u64 > h0.image_height as u64
    {
        return bad("window", "must be non-empty and inside the image".into());
    }
    if h0.spp == 0 || h0.spp > MAX_SPP {
        return bad("spp", format!("must be 1 to {MAX_SPP}"));
    }
    if h0.tile != PART_TILE {
        return Err(Error::input(
            first_path,
            Some("header lancer.tile".into()),
            format!(
                "tiles of {} pixels: this lancer merges tiles of {PART_TILE}",
                h0.tile
            ),
        ));
    }
    let window = Crop {
        x: h0.window[0],
        y: h0.window[1],
        width: h0.window[2],
        height: h0.window[3],
    };
    let count = h0.part_count;
    let tiles = tile_count(window);
    if count == 0 || count as u64 > tiles {
        return Err(Error::input(
            first_path,
            Some("header lancer.part".into()),
            format!("{count} parts of a window of {tiles} tiles"),
        ));
    }
    // Each (samples, part) once.
    let mut by_key: BTreeMap<(SampleRange, u32), (&Path, &PartFile)> = BTreeMap::new();
    for (path, p) in parts {
        let h = &p.header;
        let range = SampleRange {
            start: h.samples_start,
            end: h.samples_end,
        };
        if range.is_empty() || range.end > h.spp || h.part_index >= count {
            return Err(Error::input(
                path,
                Some("header lancer.part".into()),
                format!(
                    "part {}/{count}, samples {}..{} of {}: not a part of this render",
                    h.part_index, range.start, range.end, h.spp
                ),
            ));
        }
        if let Some((other, _)) = by_key.insert((range, h.part_index), (path, p)) {
            return Err(Error::input(
                path,
                None,
                format!(
                    "duplicate: {} is part {}/{count}, samples {}..{} too",
                    other.display(),
                    h.part_index,
                    range.start,
                    range.end
                ),
            ));
        }
    }
    // The ranges: disjoint, and covering 0..spp unless holes are allowed.
    let ranges: Vec<SampleRange> = {
        let mut r: Vec<SampleRange> = by_key.keys().map(|k| k.0).collect();
        r.dedup();
        r
    };
    let mut end = 0;
    for r in &ranges {
        if r.start < end {
            return Err(Error::Parts(format!(
                "sample ranges overlap at {}..{}",
                r.start, r.end
            )));
        }
        if r.start > end && !allow_missing {
            return Err(Error::Parts(format!(
                "samples {end}..{} are in no part",
                r.start
            )));
        }
        end = r.end;
    }
    if end < h0.spp && !allow_missing {
        return Err(Error::Parts(format!(
            "samples {end}..{} are in no part",
            h0.spp
        )));
    }
    let mut missing = Vec::new();
    for r in &ranges {
        for index in 0..count {
            if !by_key.contains_key(&(*r, index)) {
                missing.push(format!(
                    "part {index}/{count}, samples {}..{}",
                    r.start, r.end
                ));
            }
        }
    }
    if !missing.is_empty() && !allow_missing {
        let shown = missing
            .iter()
            .take(8)
            .cloned()
            .collect::<Vec<_>>()
            .join("; ");
        let more = missing.len().saturating_sub(8);
        return Err(Error::Parts(format!(
            "{} part(s) missing: {shown}{}",
            missing.len(),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        )));
    }

    // Each tile's place in its part's file: parts hold their tiles in increasing order.
    let owner = part_of_tiles(tiles as u32, count);
    let mut per_part = vec![0u32; count as usize];
    let slot: Vec<u32> = owner
        .iter()
        .map(|&p| {
            per_part[p as usize] += 1;
            per_part[p as usize] - 1
        })
        .collect();
    for (path, p) in by_key.values() {
        let tiles_of_part = per_part[p.header.part_index as usize];
        let (w, h) = packed_size(tiles_of_part);
        if (p.image.width, p.image.height) != (w, h) {
            return Err(Error::input(
                path,
                None,
                format!(
                    "{}x{} pixels, but part {}/{count} is {tiles_of_part} tiles packed in {w}x{h}",
                    p.image.width, p.image.height, p.header.part_index
                ),
            ));
        }
    }

    // Place the pixels, tile by tile.
    let columns = window.width.div_ceil(PART_TILE);
    let background = Vec3::from(h0.background);
    let mut image = Image::new(window.width, window.height);
    let mut filled_pixels = 0;
    for (k, &index) in owner.iter().enumerate() {
        let (tx, ty) = (k as u32 % columns, k as u32 / columns);
        let present: Vec<(u32, &PartFile)> = ranges
            .iter()
            .filter_map(|r| by_key.get(&(*r, index)).map(|(_, p)| (r.len(), *p)))
            .collect();
        let samples: u32 = present.iter().map(|(n, _)| n).sum();
        let (x0, y0) = (tx * PART_TILE, ty * PART_TILE);
        // Where the tile sits in its part's files (all of one part are packed alike).
        let (px, py) = packed_origin(slot[k]);
        let packed_width = present.first().map_or(0, |(_, p)| p.image.width);
        for y in y0..(y0 + PART_TILE).min(window.height) {
            for x in x0..(x0 + PART_TILE).min(window.width) {
                let i = (y * window.width + x) as usize;
                let packed = ((py + y - y0) * packed_width + px + x - x0) as usize;
                image.pixels[i] = if present.is_empty() {
                    filled_pixels += 1;
                    background
                } else {
                    // One range of all the samples: weight exactly 1, the pixel as rendered.
                    let sum = present.iter().fold(DVec3::ZERO, |acc, (n, p)| {
                        acc + p.image.pixels[packed].as_dvec3() * (*n as f64 / samples as f64)
                    });
                    sum.as_vec3()
                };
            }
        }
    }
    Ok(Merged {
        image,
        missing,
        filled_pixels,
    })
}
