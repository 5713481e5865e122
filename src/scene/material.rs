//! Materials: the Wavefront MTL parameters lancer reads, and how each `illum` value shades.
//!
//! Data enters from MTL files (via `scene::obj`) and from `[material.NAME]` tables of the scene
//! file (via `scene::file`); both end as a [`Material`] whose [`MaterialKind`] the renderers
//! switch on. The `illum` mapping (documented in README.md, "Materials"):
//!
//! | illum | kind | shading |
//! | --- | --- | --- |
//! | 0 | `Constant` | Kd, no lighting, no ambient |
//! | 1 | `Diffuse` | Ka·ambient + Kd·I·max(0, N·L) |
//! | 2 | `Phong` | diffuse + Ks·I·max(0, R·V)^Ns |
//! | 3, 8 | `Mirror` | Phong + Ks·trace(reflected) |
//! | 5 | `FresnelMirror` | Phong + F(Ni)·trace(reflected): dielectric Fresnel, no transmission |
//! | 4, 6, 7, 9 | `Glass` | Phong + F·trace(reflected) + (1−F)·Tf·trace(refracted) |
//! | 10 | `Phong` | shadow-matte is not supported; shaded as illum 2 |
//!
//! Physical mode gives each kind one BSDF instead ([`Material::lit_highlight`],
//! [`Material::physical_kd`], [`Material::energy_conserving`]; the table in README.md,
//! "Physical mode").

use glam::Vec3;

/// How a material shades; chosen once from `illum` so the renderers never re-read it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MaterialKind {
    Constant,
    Diffuse,
    Phong,
    Mirror,
    FresnelMirror,
    Glass,
}

impl MaterialKind {
    /// The kind for an MTL `illum` value, or `None` for a value outside 0..=10.
    pub fn from_illum(illum: u8) -> Option<Self> {
        Some(match illum {
            0 => MaterialKind::Constant,
            1 => MaterialKind::Diffuse,
            2 | 10 => MaterialKind::Phong,
            3 | 8 => MaterialKind::Mirror,
            5 => MaterialKind::FresnelMirror,
            4 | 6 | 7 | 9 => MaterialKind::Glass,
            _ => return None,
        })
    }

    /// Whether the material has a diffuse part (lit by lights, ambient, inter-reflection).
    pub fn is_diffuse(self) -> bool {
        self != MaterialKind::Constant
    }

    /// Whether a hit on this material adds a Phong highlight.
    pub fn has_highlight(self) -> bool {
        !matches!(self, MaterialKind::Constant | MaterialKind::Diffuse)
    }

    /// Whether a hit on this material spawns a reflected ray.
    pub fn reflects(self) -> bool {
        matches!(
            self,
            MaterialKind::Mirror | MaterialKind::FresnelMirror | MaterialKind::Glass
        )
    }

    /// Whether a hit on this material spawns a refracted ray.
    pub fn refracts(self) -> bool {
        self == MaterialKind::Glass
    }
}

/// The largest Phong exponent lancer uses: larger values (and the exponent of a roughness too
/// small to represent) are clamped to this, where every lobe is already a mirror to f32.
pub const MAX_NS: f32 = 1e30;

/// One material, with the MTL names of its parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// Ambient reflectance: the ambient term is `ka * ambient`.
    pub ka: Vec3,
    pub kd: Vec3,
    pub ks: Vec3,
    /// Phong exponent.
    pub ns: f32,
    /// Index of refraction (glass and Fresnel mirrors).
    pub ni: f32,
    /// Transmission filter of glass.
    pub tf: Vec3,
    pub kind: MaterialKind,
    /// Reflected rays are sampled from the Phong lobe of exponent `ns` around the mirror
    /// direction (`glossy_samples` of them, up to level `glossy_depth`) instead of one mirror
    /// ray. Scene file `glossy = true` or `roughness = r` (which also sets Ns = 2/r² − 2);
    /// MTL extension lines `glossy 1` and `roughness r`.
    pub glossy: bool,
    /// Emitted radiance (MTL `Ke`): added to every ray that sees the surface, except the rays
    /// of diffuse inter-reflection, whose light is gathered by sampling the lights instead.
    pub ke: Vec3,
    /// Texture maps (MTL `map_Kd`, `map_Ka`, `map_Ks`, `map_d`), indices into
    /// `Scene::textures`.
    pub maps: super::texture::MaterialMaps,
}

impl Material {
    /// Whether point and area lights add this material's Phong lobe at a hit. Whitted mode:
    /// every kind with a highlight. Physical mode: only Phong (illum 2, 10), whose lobe is its
    /// one specular part; mirrors, Fresnel mirrors and glass reflect through their rays alone
    /// (the mirror *is* their specular lobe; a glossy one is sampled by its glossy rays), so
    /// the lights' highlight would count the same reflection twice.
    pub fn lit_highlight(&self, physical: bool) -> bool {
        if physical {
            self.kind == MaterialKind::Phong
        } else {
            self.kind.has_highlight()
        }
    }

    /// The diffuse reflectance of the Kd/π lobe in physical mode, before the Fresnel mirror's
    /// (1 − F) share: Kd, except for glass, which only reflects and transmits.
    pub fn physical_kd(&self) -> Vec3 {
        if self.kind == MaterialKind::Glass {
            Vec3::ZERO
        } else {
            self.kd
        }
    }

    /// In physical mode, this material with its reflectances scaled so that no BSDF reflects
    /// more than it receives, and the warning to give; `None` when it already conserves
    /// energy. Per kind: Diffuse and Fresnel mirrors need Kd ≤ 1 (largest channel), Phong and
    /// mirrors Kd + Ks ≤ 1 (both scaled by one factor, keeping their hues), glass Tf ≤ 1.
    pub fn energy_conserving(&self) -> Option<(Material, String)> {
        let mut m = self.clone();
        // What must stay at most 1, its value, and the parameters scaled by one factor.
        let (what, sum, scaled) = match self.kind {
            MaterialKind::Constant => return None,
            MaterialKind::Diffuse | MaterialKind::FresnelMirror => {
                ("Kd", self.kd.max_element(), "Kd")
            }
            MaterialKind::Phong | MaterialKind::Mirror => {
                ("Kd + Ks", (self.kd + self.ks).max_element(), "Kd and Ks")
            }
            MaterialKind::Glass => ("Tf", self.tf.max_element(), "Tf"),
        };
        if sum <= 1.0 {
            return None;
        }
        let scale = 1.0 / sum;
        match self.kind {
            MaterialKind::Glass => m.tf *= scale,
            MaterialKind::Diffuse | MaterialKind::FresnelMirror => m.kd *= scale,
            _ => {
                m.kd *= scale;
                m.ks *= scale;
            }
        }
        let message = format!(
            "material '{}': {what} reaches {sum} > 1, which would reflect more light than it \
             receives in physical mode; {scaled} scaled by {scale}",
            self.name
        );
        Some((m, message))
    }

    /// The grey, diffuse material given to faces whose material is missing.
    pub fn default_grey() -> Self {
        Material {
            name: "default".to_string(),
            ka: Vec3::splat(0.6),
            kd: Vec3::splat(0.6),
            ks: Vec3::ZERO,
            ns: 1.0,
            ni: 1.0,
            tf: Vec3::ONE,
            kind: MaterialKind::Diffuse,
            glossy: false,
            ke: Vec3::ZERO,
            maps: Default::default(),
        }
    }
}
