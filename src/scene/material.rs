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
    /// MTL `d` (1 = opaque). Read and kept; only glass transmits, through `tf`.
    pub dissolve: f32,
    pub illum: u8,
    pub kind: MaterialKind,
    /// Reflected rays are sampled from the Phong lobe of exponent `ns` around the mirror
    /// direction (`glossy_samples` of them, up to level `glossy_depth`) instead of one mirror
    /// ray. Scene file `glossy = true` or `roughness = r` (which also sets Ns = 2/r² − 2);
    /// MTL extension lines `glossy 1` and `roughness r`.
    pub glossy: bool,
    /// Emitted radiance (MTL `Ke`): added to every ray that sees the surface, except the rays
    /// of diffuse inter-reflection, whose light is gathered by sampling the lights instead.
    pub ke: Vec3,
}

impl Material {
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
            dissolve: 1.0,
            illum: 1,
            kind: MaterialKind::Diffuse,
            glossy: false,
            ke: Vec3::ZERO,
        }
    }
}
