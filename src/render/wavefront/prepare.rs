//! A scene prepared once for the packet engine: per-material shading constants, the BVH,
//! each point light's occluder tree, and what the scene does not need (secondary levels, path
//! keys, occlusion rays).

use glam::Vec3;

use super::PacketOptions;
use super::shadows::{ShadowAccel, shadow_accels, shadow_split_of};
use crate::accel::Accel;
use crate::accel::cutout::Cutouts;
use crate::render::Selection;
use crate::render::effects::lobe_norm;
use crate::render::shading::fresnel_normal_f32;
use crate::scene::texture::MaterialMaps;
use crate::scene::{MaterialKind, Scene};

/// Per-material constants in the form the shading loops read.
#[derive(Clone, Copy, Debug)]
pub(super) struct ShadeMaterial {
    pub(super) kind: MaterialKind,
    pub(super) kd: Vec3,
    pub(super) ks: Vec3,
    pub(super) ns: f32,
    pub(super) ni: f32,
    pub(super) tf: Vec3,
    /// Ka × ambient.
    pub(super) ambient: Vec3,
    /// Kd and the highlight's Ks as the light pass multiplies them: as given (Whitted), or
    /// Kd/π and Ks·(Ns + 1)/(2π) (physical mode, `effects::phong_term`); Ks zero where the
    /// lights add no highlight (`Material::lit_highlight`). `kd` is the physical diffuse
    /// reflectance in physical mode (`Material::physical_kd`).
    pub(super) kd_light: Vec3,
    pub(super) ks_light: Vec3,
    pub(super) ke: Vec3,
    /// Physical mode, Phong kind: inter-reflection samples the lobe with the diffuse part.
    pub(super) lobe: bool,
    /// Physical mode, Fresnel mirror: the diffuse part is what the reflection leaves.
    pub(super) fresnel_diffuse: bool,
    /// What every hit adds at once: emission, and the ambient term unless occlusion rays
    /// decide it.
    pub(super) at_hit: Vec3,
    pub(super) glossy: bool,
    /// Texture maps, and whether any of them colours the surface (Kd, Ka or Ks).
    pub(super) maps: MaterialMaps,
    pub(super) colour_maps: bool,
}

impl ShadeMaterial {
    /// The share of the diffuse part a hit keeps: 1, or for a physical Fresnel mirror what
    /// its reflection leaves, 1 − F, met along `d` with shading normal `n` and geometric
    /// normal `ng` facing the ray (`shading::fresnel_normal`).
    pub(super) fn diffuse_share(&self, d: Vec3, n: Vec3, ng: Vec3, entering: bool) -> f32 {
        if !self.fresnel_diffuse {
            return 1.0;
        }
        let (n1, n2) = refraction_indices(entering, self.ni);
        1.0 - fresnel_normal_f32(d, n, ng, n1, n2).1
    }
}

/// The indices of refraction (from, to) at a surface of index `ni`.
pub(super) fn refraction_indices(entering: bool, ni: f32) -> (f32, f32) {
    if entering { (1.0, ni) } else { (ni, 1.0) }
}

/// A scene prepared once for the packet engine: what it contains decides what is skipped.
pub struct Prepared<'s> {
    pub scene: &'s Scene,
    pub accel: Accel,
    pub(super) materials: Vec<ShadeMaterial>,
    /// Some material reflects or refracts: levels above 0 can exist.
    pub(super) secondary: bool,
    /// Per light, what its shadow rays are traced through.
    pub(super) shadow_accel: Vec<ShadowAccel>,
    /// Some ray needs random numbers (glossy, inter-reflection, occlusion, area lights): rays
    /// carry path keys.
    pub(super) sampled: bool,
    /// Ambient occlusion rays are cast (and the ambient term waits for them).
    pub(super) occlusion: bool,
    /// Some reflecting material is glossy.
    pub(super) glossy: bool,
    /// Whitted batches are regrouped by direction octant before tracing (large scenes).
    pub(super) regroup_whitted: bool,
    /// Some triangle has shading normals: surfaces carry a geometric normal and a shadow
    /// point apart from the shading normal and the hit point.
    pub(super) smooth: bool,
    /// Some material has colour textures and some triangle texture coordinates: surfaces
    /// carry the texels that multiply their material's colours.
    pub(super) textured: bool,
    /// Physical mode with a Fresnel mirror of some diffuse colour: its diffuse part is scaled
    /// per hit by what the reflection leaves, 1 − F.
    pub(super) fresnel_diffuse: bool,
    pub(super) options: PacketOptions,
    /// The pixels and samples to render, and whether path signatures are recorded.
    pub(super) selection: Selection,
}

impl<'s> Prepared<'s> {
    pub fn new(scene: &'s Scene, options: PacketOptions) -> Self {
        let (tris, mats) = (&scene.triangles, &scene.triangle_material);
        let split = shadow_split_of(tris, options);
        let shadow_accel = shadow_accels(scene, tris, mats, options, split.as_ref());
        let accel = match &split {
            Some(split) => Accel::build_split(tris, mats, options.accel, &split.large),
            None => Accel::build(tris, mats, options.accel),
        };
        Self::with_accel(scene, accel, shadow_accel, options)
    }

    /// [`Prepared::new`] for a scene whose triangle list (and materials) were taken out of
    /// it: the list is consumed by the build ([`Accel::build_owned`]).
    pub fn from_owned(
        scene: &'s Scene,
        triangles: Vec<[Vec3; 3]>,
        materials: Vec<u32>,
        options: PacketOptions,
    ) -> Self {
        let split = shadow_split_of(&triangles, options);
        let shadow_accel = shadow_accels(scene, &triangles, &materials, options, split.as_ref());
        let accel = match &split {
            Some(split) => {
                Accel::build_owned_split(triangles, materials, options.accel, &split.large)
            }
            None => Accel::build_owned(triangles, materials, options.accel),
        };
        Self::with_accel(scene, accel, shadow_accel, options)
    }

    fn with_accel(
        scene: &'s Scene,
        mut accel: Accel,
        shadow_accel: Vec<ShadowAccel>,
        options: PacketOptions,
    ) -> Self {
        accel.cutouts = cutouts_of(scene, &accel, |j| j);
        let s = &scene.settings;
        let ambient = if s.physical { Vec3::ZERO } else { s.ambient };
        let pi = std::f32::consts::PI;
        let mut materials: Vec<ShadeMaterial> = scene
            .materials
            .iter()
            .map(|m| {
                let ks_highlight = if m.lit_highlight(s.physical) {
                    m.ks
                } else {
                    Vec3::ZERO
                };
                let kd = if s.physical { m.physical_kd() } else { m.kd };
                let (kd_light, ks_light) = if s.physical {
                    (kd / pi, ks_highlight * lobe_norm(m.ns as f64) as f32)
                } else {
                    (kd, ks_highlight)
                };
                ShadeMaterial {
                    kind: m.kind,
                    kd,
                    ks: m.ks,
                    ns: m.ns,
                    ni: m.ni,
                    tf: m.tf,
                    ambient: m.ka * ambient,
                    kd_light,
                    ks_light,
                    ke: m.ke,
                    at_hit: m.ke + m.ka * ambient,
                    glossy: m.glossy,
                    lobe: s.physical && m.kind == MaterialKind::Phong,
                    fresnel_diffuse: s.physical && m.kind == MaterialKind::FresnelMirror,
                    maps: m.maps,
                    colour_maps: m.maps.kd.is_some() || m.maps.ka.is_some() || m.maps.ks.is_some(),
                }
            })
            .collect();
        let occlusion = s.ao_samples > 0 && materials.iter().any(|m| m.ambient != Vec3::ZERO);
        if occlusion {
            for m in &mut materials {
                m.at_hit = m.ke;
            }
        }
        let sampled = occlusion
            || s.gi_samples > 0
            || !scene.area_lights.is_empty()
            || materials.iter().any(|m| m.glossy && m.kind.reflects());
        let glossy = materials.iter().any(|m| m.glossy && m.kind.reflects());
        let regroup_whitted = options.regroup && accel.tris.len() > crate::accel::LARGE_SCENE;
        let textured = !scene.uvs.is_empty() && materials.iter().any(|m| m.colour_maps);
        let fresnel_diffuse = materials
            .iter()
            .any(|m| m.fresnel_diffuse && m.kd != Vec3::ZERO);
        Prepared {
            scene,
            accel,
            materials,
            secondary: scene.has_secondary_rays(),
            shadow_accel,
            sampled,
            occlusion,
            glossy,
            fresnel_diffuse,
            regroup_whitted,
            smooth: scene
                .normals
                .iter()
                .any(|n| !crate::scene::normals::is_flat(n)),
            textured,
            options,
            selection: Selection::all(scene),
        }
    }

    /// This preparation rendering `selection`'s pixels and samples, recording path signatures
    /// or not. A part's tiles are rendered as the engine's tiles (the image does not depend
    /// on the tile size).
    pub fn with_selection(mut self, selection: Selection) -> Self {
        if selection.pixels.is_some() {
            self.options.tile = Some(crate::render::parts::PART_TILE);
        }
        Prepared { selection, ..self }
    }
}

impl crate::render::Built for Prepared<'_> {
    /// The trees and SoA triangles, the shadow trees, and the shading data the engine reads
    /// per hit (normals, texture coordinates, textures).
    fn accel_bytes(&self) -> usize {
        self.accel.bytes()
            + std::mem::size_of_val(&self.scene.normals[..])
            + std::mem::size_of_val(&self.scene.uvs[..])
            + self.scene.textures.iter().map(|t| t.bytes()).sum::<usize>()
            + self
                .shadow_accel
                .iter()
                .map(ShadowAccel::bytes)
                .sum::<usize>()
    }
}

/// The cut-out triangles of `accel` (`map_d` materials, with texture coordinates), its
/// triangles' `source` indices mapped to the scene's by `scene_index`.
pub(super) fn cutouts_of(
    scene: &Scene,
    accel: &Accel,
    scene_index: impl Fn(usize) -> usize,
) -> Option<Box<Cutouts>> {
    if scene.uvs.is_empty() || !scene.materials.iter().any(|m| m.maps.d.is_some()) {
        return None;
    }
    let tris = &accel.tris;
    Cutouts::for_accel(
        accel,
        |i| {
            let map = scene.materials[tris.material[i] as usize].maps.d;
            let uv = scene.uvs[scene_index(tris.source[i] as usize)];
            (map.and(Some(uv)).filter(|uv| !uv[0].x.is_nan()), map)
        },
        &scene.textures,
    )
}
