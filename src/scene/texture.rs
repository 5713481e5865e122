//! Texture maps: images decoded once per file (PNG, JPEG), shared by every material that
//! names them, and looked up with repeat wrapping and bilinear filtering.
//!
//! Data enters through [`TextureCache::load`] (an MTL statement's file, relative to the MTL)
//! and leaves as [`Texture::sample`] (f64, the reference) and [`Texture::sample_f32`] (the
//! packet engine): the same formula in each engine's precision. Texels are kept as 8-bit RGBA
//! (4 bytes each); colour channels are decoded from sRGB to linear by a table at lookup, alpha
//! is linear, and the four texels are blended in linear space.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::LazyLock;

/// Largest texture side accepted (a larger image is refused with a warning, not decoded).
pub const MAX_TEXTURE_SIDE: u32 = 16384;

/// An 8-bit RGBA image.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    texels: Vec<[u8; 4]>,
}

/// A material's use of a texture: which one, and the MTL `-s` scale and `-o` offset of its
/// coordinates (u' = u·scale + offset, before wrapping).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureMap {
    pub texture: u32,
    pub scale: [f32; 2],
    pub offset: [f32; 2],
}

impl TextureMap {
    /// The texture coordinates this map looks up at (u, v).
    pub fn at(&self, u: f64, v: f64) -> (f64, f64) {
        (
            u * self.scale[0] as f64 + self.offset[0] as f64,
            v * self.scale[1] as f64 + self.offset[1] as f64,
        )
    }

    /// [`TextureMap::at`] in f32.
    pub fn at_f32(&self, u: f32, v: f32) -> (f32, f32) {
        (
            u.mul_add(self.scale[0], self.offset[0]),
            v.mul_add(self.scale[1], self.offset[1]),
        )
    }
}

/// The textures a material can have, each optional.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MaterialMaps {
    /// `map_Kd`: multiplies Kd.
    pub kd: Option<TextureMap>,
    /// `map_Ka`: multiplies Ka (absent: `map_Kd` does, as Ka follows Kd).
    pub ka: Option<TextureMap>,
    /// `map_Ks`: multiplies Ks (the highlight and mirror reflection).
    pub ks: Option<TextureMap>,
    /// `map_d`: a cut-out; where its alpha (or, for an image without alpha, its first
    /// channel) is below 0.5 the surface is not there for any ray.
    pub d: Option<TextureMap>,
}

impl MaterialMaps {
    pub fn any(&self) -> bool {
        self.kd.is_some() || self.ka.is_some() || self.ks.is_some() || self.d.is_some()
    }
}

static SRGB_TO_LINEAR: LazyLock<[f32; 256]> = LazyLock::new(|| {
    std::array::from_fn(|i| {
        let c = i as f64 / 255.0;
        (if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }) as f32
    })
});

impl Texture {
    /// Decodes an image file (PNG or JPEG, by content); the error says why not.
    pub fn load(path: &Path) -> Result<Texture, String> {
        use image::ImageDecoder;
        // One open: the decoder reads the header, the size is checked, then it decodes.
        let decoder = image::ImageReader::open(path)
            .map_err(|e| format!("cannot open: {e}"))?
            .with_guessed_format()
            .map_err(|e| format!("cannot read: {e}"))?
            .into_decoder()
            .map_err(|e| format!("cannot decode: {e}"))?;
        let (w, h) = decoder.dimensions();
        if w == 0 || h == 0 || w > MAX_TEXTURE_SIDE || h > MAX_TEXTURE_SIDE {
            return Err(format!(
                "{w}x{h} is not a texture lancer reads (each side 1 to {MAX_TEXTURE_SIDE})"
            ));
        }
        let image = image::DynamicImage::from_decoder(decoder)
            .map_err(|e| format!("cannot decode: {e}"))?;
        // Images without alpha: the cut-out reads the first channel (a grey mask).
        let has_alpha = image.color().has_alpha();
        let rgba = image.into_rgba8();
        let texels = rgba
            .pixels()
            .map(|p| {
                let mut t = p.0;
                if !has_alpha {
                    t[3] = t[0];
                }
                t
            })
            .collect();
        Ok(Texture {
            path: path.to_path_buf(),
            width: w,
            height: h,
            texels,
        })
    }

    /// A texture from texels in rows from the top (for tests and programs).
    pub fn from_texels(width: u32, height: u32, texels: Vec<[u8; 4]>) -> Texture {
        assert_eq!(texels.len(), (width * height) as usize);
        Texture {
            path: PathBuf::new(),
            width,
            height,
            texels,
        }
    }

    /// The 8-bit RGBA texels, rows from the top.
    pub fn texels(&self) -> &[[u8; 4]] {
        &self.texels
    }

    pub fn bytes(&self) -> usize {
        self.texels.len() * 4
    }

    /// The four texels around (x0, y0) (their row-major indices: (x0, y0), (x0 + 1, y0),
    /// (x0, y0 + 1), (x0 + 1, y0 + 1)), each coordinate wrapped once.
    #[inline(always)]
    fn square(&self, x0: f64, y0: f64) -> [usize; 4] {
        let (w, h) = (self.width as i64, self.height as i64);
        let x = (x0 as i64).rem_euclid(w);
        let y = (y0 as i64).rem_euclid(h);
        let x1 = if x + 1 == w { 0 } else { x + 1 };
        let y1 = if y + 1 == h { 0 } else { y + 1 };
        let (x, x1, y, y1) = (x as usize, x1 as usize, y as usize, y1 as usize);
        let w = w as usize;
        [y * w + x, y * w + x1, y1 * w + x, y1 * w + x1]
    }

    /// Texel `i` in linear RGBA.
    #[inline(always)]
    fn texel(&self, i: usize) -> [f32; 4] {
        let t = self.texels[i];
        let lut = &*SRGB_TO_LINEAR;
        [
            lut[t[0] as usize],
            lut[t[1] as usize],
            lut[t[2] as usize],
            t[3] as f32 / 255.0,
        ]
    }

    /// Linear RGBA at texture coordinates (u, v) (v up, as OBJ's `vt`: row 0 of the image is
    /// v = 1), repeated outside [0, 1), bilinear between the four nearest texel centres.
    pub fn sample(&self, u: f64, v: f64) -> [f64; 4] {
        let x = (u - u.floor()) * self.width as f64 - 0.5;
        let y = (1.0 - (v - v.floor())) * self.height as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let [a, b, c, d] = self.square(x0, y0).map(|i| self.texel(i));
        std::array::from_fn(|k| {
            let top = a[k] as f64 * (1.0 - fx) + b[k] as f64 * fx;
            let bottom = c[k] as f64 * (1.0 - fx) + d[k] as f64 * fx;
            top * (1.0 - fy) + bottom * fy
        })
    }

    /// [`Texture::sample`] in f32.
    #[inline]
    pub fn sample_f32(&self, u: f32, v: f32) -> [f32; 4] {
        let x = (u - u.floor()) * self.width as f32 - 0.5;
        let y = (1.0 - (v - v.floor())) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let [i, j, k, l] = self.square(x0 as f64, y0 as f64);
        let (a, b, c, d) = (self.texel(i), self.texel(j), self.texel(k), self.texel(l));
        let mut out = [0.0f32; 4];
        for (ch, o) in out.iter_mut().enumerate() {
            let top = (b[ch] - a[ch]).mul_add(fx, a[ch]);
            let bottom = (d[ch] - c[ch]).mul_add(fx, c[ch]);
            *o = (bottom - top).mul_add(fy, top);
        }
        out
    }
}

/// Every texture of a scene, each file decoded once.
#[derive(Clone, Debug, Default)]
pub struct TextureCache {
    pub list: Vec<Texture>,
    by_path: HashMap<PathBuf, Result<u32, String>>,
}

impl TextureCache {
    /// The index of the texture at `path`, decoding it on first use; the error (kept, so a
    /// file named twice is read once) says why it cannot be used.
    pub fn load(&mut self, path: &Path) -> Result<u32, String> {
        if let Some(r) = self.by_path.get(path) {
            return r.clone();
        }
        let r = Texture::load(path).map(|t| {
            self.list.push(t);
            (self.list.len() - 1) as u32
        });
        self.by_path.insert(path.to_path_buf(), r.clone());
        r
    }

    /// Decodes the files of `paths` not decoded yet, in parallel, and keeps them (or why they
    /// cannot be used) in the order given: [`TextureCache::load`] then finds them, and a scene
    /// whose materials name them in that order gets the indices a one-by-one load would give.
    pub fn preload(&mut self, paths: &[PathBuf]) {
        use rayon::prelude::*;
        let mut fresh: Vec<&PathBuf> = Vec::new();
        for p in paths {
            if !self.by_path.contains_key(p) && !fresh.contains(&p) {
                fresh.push(p);
            }
        }
        let decoded: Vec<Result<Texture, String>> =
            fresh.par_iter().map(|p| Texture::load(p)).collect();
        for (path, r) in fresh.into_iter().zip(decoded) {
            let r = r.map(|t| {
                self.list.push(t);
                (self.list.len() - 1) as u32
            });
            self.by_path.insert(path.clone(), r);
        }
    }
}

/// An MTL map statement's value split into its options and file name: `-s u [v [w]]` and
/// `-o u [v [w]]` are read (scale and offset; missing values are 1 and 0, as the MTL
/// specification says; w is unused), every other option is skipped with its arguments and
/// named in the returned list, so the caller can warn. The file name is the rest (it may hold
/// spaces).
pub fn parse_map_statement(value: &str) -> MapStatement {
    let words: Vec<&str> = value.split_whitespace().collect();
    let (mut scale, mut offset) = ([1.0f32, 1.0], [0.0f32, 0.0]);
    let mut ignored = Vec::new();
    let mut i = 0;
    let number = |w: &str| w.parse::<f32>().ok().filter(|x| x.is_finite());
    while i < words.len() && words[i].starts_with('-') && words[i].len() > 1 {
        let option = words[i];
        i += 1;
        // How many arguments the option takes at most, and whether they are numbers.
        let (most, numeric) = match option {
            "-s" | "-o" | "-t" => (3, true),
            "-mm" => (2, true),
            "-bm" | "-boost" | "-texres" => (1, true),
            _ => (1, false), // -blendu on, -clamp on, -imfchan r, -type sphere, -cc on
        };
        let mut args = Vec::new();
        while args.len() < most && i < words.len() {
            let w = words[i];
            let take = if numeric { number(w).is_some() } else { true };
            // A non-numeric option's argument is one word; never the last word (the file).
            if !take || (!numeric && i + 1 >= words.len()) {
                break;
            }
            args.push(w);
            i += 1;
        }
        match option {
            "-s" | "-o" => {
                let target = if option == "-s" {
                    &mut scale
                } else {
                    &mut offset
                };
                for (k, a) in args.iter().take(2).enumerate() {
                    target[k] = number(a).unwrap_or(target[k]);
                }
            }
            _ => ignored.push(option.to_string()),
        }
    }
    MapStatement {
        file: words[i.min(words.len())..].join(" "),
        scale,
        offset,
        ignored,
    }
}

/// What [`parse_map_statement`] reads from an MTL map statement.
#[derive(Clone, Debug, PartialEq)]
pub struct MapStatement {
    /// The file name (may be empty, may hold spaces).
    pub file: String,
    /// `-s u v` and `-o u v` (1 and 0 where missing).
    pub scale: [f32; 2],
    pub offset: [f32; 2],
    /// The options given that are not applied, for the caller's warning.
    pub ignored: Vec<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2 x 2: white, black / red, transparent blue (rows from the top).
    fn checker() -> Texture {
        Texture::from_texels(
            2,
            2,
            vec![
                [255, 255, 255, 255],
                [0, 0, 0, 255],
                [255, 0, 0, 255],
                [0, 0, 255, 0],
            ],
        )
    }

    #[test]
    fn texel_centres_give_their_texels_and_coordinates_repeat() {
        let t = checker();
        // Texel (0, 0), the top left, is at u = 0.25, v = 0.75.
        assert_eq!(t.sample(0.25, 0.75), [1.0, 1.0, 1.0, 1.0]);
        assert_eq!(t.sample(0.75, 0.75), [0.0, 0.0, 0.0, 1.0]);
        assert_eq!(t.sample(0.25, 0.25), [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(t.sample(0.75, 0.25), [0.0, 0.0, 1.0, 0.0]);
        assert_eq!(t.sample(2.25, -0.25), t.sample(0.25, 0.75));
        // Halfway between white and black: the mean of the linear values.
        let mid = t.sample(0.5, 0.75);
        assert!((mid[0] - 0.5).abs() < 1e-12, "{mid:?}");
        // Across the wrap: u = 0 is halfway between the last column and the first.
        let wrap = t.sample(0.0, 0.75);
        assert!((wrap[0] - 0.5).abs() < 1e-12, "{wrap:?}");
        // sRGB 128 decodes to 0.2158.
        let grey = Texture::from_texels(1, 1, vec![[128, 128, 128, 128]]);
        let g = grey.sample(0.3, 0.3);
        assert!((g[0] - 0.21586).abs() < 1e-4 && (g[3] - 128.0 / 255.0).abs() < 1e-6);
    }

    #[test]
    fn f32_lookups_follow_f64_ones() {
        let t = checker();
        let mut worst = 0.0f64;
        for i in 0..1000 {
            let (u, v) = (i as f64 * 0.0137 - 3.0, i as f64 * 0.0071 + 0.3);
            let a = t.sample(u, v);
            let b = t.sample_f32(u as f32, v as f32);
            for k in 0..4 {
                worst = worst.max((a[k] - b[k] as f64).abs());
            }
        }
        // f32 coordinates near 3 are off by 2.4e-7; times the side (2) and the largest
        // texel difference (1), plus the f32 blend's own rounding.
        assert!(worst < 2e-6, "{worst}");
    }

    #[test]
    fn map_options_are_read_or_named() {
        assert_eq!(
            parse_map_statement("-s 2 3 1 -o 0.5 -bm 0.3 -clamp on my tex.png"),
            MapStatement {
                file: "my tex.png".into(),
                scale: [2.0, 3.0],
                offset: [0.5, 0.0],
                ignored: vec!["-bm".into(), "-clamp".into()],
            }
        );
        assert_eq!(
            parse_map_statement("kamen.png"),
            MapStatement {
                file: "kamen.png".into(),
                scale: [1.0, 1.0],
                offset: [0.0, 0.0],
                ignored: vec![],
            }
        );
    }
}
