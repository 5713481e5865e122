//! Parts of a render: which pixels (tiles) and which samples one run renders, so that a render
//! can be split over machines and joined again (`film::part` writes and reads the part files,
//! `render::merge` joins them).
//!
//! The window (the crop, or the whole image) is cut into [`PART_TILE`]-pixel tiles, numbered
//! in rows from the top left. Part `index` of `count` holds the tiles a fixed shuffle deals to
//! it: tile `k` goes to part `rank(k) % count`, where `rank` orders the tiles by a hash of
//! their number. So every part holds tiles from all over the image (costly glass and cheap
//! walls alike) and the parts differ by at most one tile. A sample range renders only samples
//! `start..end` of each pixel's `spp` (the sample index keys the random numbers, so these are
//! the very samples of the full render), averaged over its own count.

use super::sampling::mix;
use crate::error::{Error, Result};
use crate::scene::Crop;

/// Side of a part's tiles, in pixels (the packet engine's default tile).
pub const PART_TILE: u32 = 16;

/// Part `index` (0-based) of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Part {
    pub index: u32,
    pub count: u32,
}

/// Samples `start..end` of every pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SampleRange {
    pub start: u32,
    pub end: u32,
}

impl SampleRange {
    pub fn len(&self) -> u32 {
        self.end - self.start
    }

    pub fn is_empty(&self) -> bool {
        self.end <= self.start
    }
}

/// The tiles of a window one part renders.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PixelSet {
    window: Crop,
    /// Tiles per row and rows of tiles.
    columns: u32,
    rows: u32,
    /// Per tile (row-major), whether this part renders it.
    in_part: Vec<bool>,
}

/// How many [`PART_TILE`] tiles cover `window`.
pub fn tile_count(window: Crop) -> u64 {
    window.width.div_ceil(PART_TILE) as u64 * window.height.div_ceil(PART_TILE) as u64
}

/// For each of `tiles` tiles, the part of `count` it belongs to (the shuffle of the module's
/// documentation).
pub fn part_of_tiles(tiles: u32, count: u32) -> Vec<u32> {
    let mut order: Vec<u32> = (0..tiles).collect();
    order.sort_by_key(|&k| (mix(k as u64), k));
    let mut part = vec![0; tiles as usize];
    for (rank, &k) in order.iter().enumerate() {
        part[k as usize] = rank as u32 % count.max(1);
    }
    part
}

impl PixelSet {
    /// The tiles of `part` in `window`; an error ([`Error::Setting`], key `part`) when the
    /// part does not exist or there are more parts than tiles.
    pub fn of_part(window: Crop, part: Part) -> Result<Self> {
        let tiles = tile_count(window);
        if part.count == 0 || part.index >= part.count {
            return Err(Error::setting(
                "part",
                format!(
                    "part {}/{} does not exist: parts are 0 to count - 1",
                    part.index, part.count
                ),
            ));
        }
        if part.count as u64 > tiles {
            return Err(Error::setting(
                "part",
                format!(
                    "{} parts but the {}x{} window has only {tiles} tiles of {PART_TILE} pixels",
                    part.count, window.width, window.height
                ),
            ));
        }
        let owner = part_of_tiles(tiles as u32, part.count);
        Ok(PixelSet {
            window,
            columns: window.width.div_ceil(PART_TILE),
            rows: window.height.div_ceil(PART_TILE),
            in_part: owner.into_iter().map(|p| p == part.index).collect(),
        })
    }

    /// Whether the tile in column `tx`, row `ty` of the window's tiles is in the set.
    fn contains_tile(&self, tx: u32, ty: u32) -> bool {
        tx < self.columns && ty < self.rows && self.in_part[(ty * self.columns + tx) as usize]
    }

    /// Whether image pixel (`x`, `y`) (in the full image's coordinates) is in the set.
    pub fn contains(&self, x: u32, y: u32) -> bool {
        let w = self.window;
        (w.x..w.x + w.width).contains(&x)
            && (w.y..w.y + w.height).contains(&y)
            && self.contains_tile((x - w.x) / PART_TILE, (y - w.y) / PART_TILE)
    }

    /// The set's tiles (their numbers, row-major over the window), in increasing order.
    pub fn tile_numbers(&self) -> Vec<u32> {
        (0..self.in_part.len() as u32)
            .filter(|&k| self.in_part[k as usize])
            .collect()
    }
}

/// Tiles per row of a packed part ([`pack_tiles`]).
pub const PACK_COLUMNS: u32 = 64;

/// Where tile `j` (0-based, in increasing tile number) of a part sits in its packed image:
/// rows of [`PACK_COLUMNS`] tiles.
pub fn packed_origin(j: u32) -> (u32, u32) {
    (
        (j % PACK_COLUMNS) * PART_TILE,
        (j / PACK_COLUMNS) * PART_TILE,
    )
}

/// The size of a part of `tiles` tiles, packed.
pub fn packed_size(tiles: u32) -> (u32, u32) {
    (
        PART_TILE * tiles.clamp(1, PACK_COLUMNS),
        PART_TILE * tiles.div_ceil(PACK_COLUMNS).max(1),
    )
}

/// The pixels of `tiles` (tile numbers of `window`) of the window-sized `image`, packed in
/// rows of [`PACK_COLUMNS`] tiles ([`packed_origin`]), an edge tile's missing pixels and the
/// last row's missing tiles zero. A part file holds this, so its size is its part's, not the
/// window's.
pub fn pack_tiles(image: &crate::film::Image, window: Crop, tiles: &[u32]) -> crate::film::Image {
    let columns = window.width.div_ceil(PART_TILE);
    let (pw, ph) = packed_size(tiles.len() as u32);
    let mut packed = crate::film::Image::new(pw, ph);
    for (j, &k) in tiles.iter().enumerate() {
        let (x0, y0) = ((k % columns) * PART_TILE, (k / columns) * PART_TILE);
        let (px, py) = packed_origin(j as u32);
        let w = PART_TILE.min(window.width - x0) as usize;
        for r in 0..PART_TILE.min(window.height - y0) {
            let src = ((y0 + r) * window.width + x0) as usize;
            let dst = ((py + r) * pw + px) as usize;
            packed.pixels[dst..dst + w].copy_from_slice(&image.pixels[src..src + w]);
        }
    }
    packed
}

#[cfg(test)]
mod tests {
    use super::*;

    /// How many pixels `set` holds.
    fn pixel_count(set: &PixelSet) -> u64 {
        let mut n = 0;
        for ty in 0..set.rows {
            for tx in 0..set.columns {
                if set.contains_tile(tx, ty) {
                    let w = PART_TILE.min(set.window.width - tx * PART_TILE);
                    let h = PART_TILE.min(set.window.height - ty * PART_TILE);
                    n += w as u64 * h as u64;
                }
            }
        }
        n
    }

    #[test]
    fn parts_cover_every_tile_once_and_differ_by_at_most_one_tile() {
        let window = Crop {
            x: 3,
            y: 5,
            width: 1080,
            height: 700,
        };
        let tiles = tile_count(window) as u32;
        for count in [1, 2, 3, 7, 64, tiles] {
            let sets: Vec<PixelSet> = (0..count)
                .map(|index| PixelSet::of_part(window, Part { index, count }).unwrap())
                .collect();
            let sizes: Vec<usize> = sets
                .iter()
                .map(|s| s.in_part.iter().filter(|&&b| b).count())
                .collect();
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(hi - lo <= 1, "{count} parts: {lo}..{hi}");
            for k in 0..tiles as usize {
                assert_eq!(sets.iter().filter(|s| s.in_part[k]).count(), 1);
            }
            let pixels: u64 = sets.iter().map(pixel_count).sum();
            assert_eq!(pixels, 1080 * 700);
        }
        assert!(PixelSet::of_part(window, Part { index: 2, count: 2 }).is_err());
        assert!(
            PixelSet::of_part(
                window,
                Part {
                    index: 0,
                    count: tiles + 1
                }
            )
            .is_err()
        );
    }

    #[test]
    fn pixels_map_to_their_tiles() {
        let window = Crop {
            x: 10,
            y: 20,
            width: 40,
            height: 17,
        };
        let set = PixelSet::of_part(window, Part { index: 1, count: 3 }).unwrap();
        for y in 20..37 {
            for x in 10..50 {
                let tile = ((y - 20) / 16) * 3 + (x - 10) / 16;
                assert_eq!(set.contains(x, y), set.in_part[tile as usize]);
            }
        }
        assert!(!set.contains(9, 20) && !set.contains(50, 20));
    }
}
