//! What each point light's shadow rays are traced through, decided once per scene: the
//! scene's tree, a tree of the light's possible occluders alone (`accel::occluders`), or
//! nothing; for a large scene split into its few large triangles and the many small ones
//! (`accel::split`), the light's occluders among the large ones and then the small ones'
//! subtree of the scene's tree.
//!
//! Data enters as the scene's triangle list (before the scene's tree is built, which may
//! consume it); a [`ShadowAccel`] per light leaves, and [`ShadowAccel::trace`] answers a
//! shadow batch through it.

use glam::{DVec3, Vec3};

use super::PacketOptions;
use super::prepare::cutouts_of;
use crate::accel::from_point::{PointTables, trace_occluded_from, trace_occluded_from_in};
use crate::accel::occluders::{MAX_CHECKED, possible_occluders_in};
use crate::accel::solids::{ConvexSolid, convex_solids};
use crate::accel::split::{ShadowSplit, shadow_split};
use crate::accel::{Accel, AccelOptions, BuildQuality, Lanes, RaySoa};
use crate::render::offset::offset_distance;
use crate::scene::Scene;

/// Point lights that get a tree of their own possible occluders (the first ones of a scene).
pub const MAX_OCCLUDER_LIGHTS: usize = 64;

/// What one light's shadow rays are traced through: the scene's tree, a tree of only the
/// triangles that can block that light ([`possible_occluders_in`]), nothing at all, or (a
/// split scene) the light's occluders among the large triangles, if any, then the small
/// triangles' subtree of the scene's tree (`Accel::rest_root`).
pub(super) enum ShadowAccel {
    Scene,
    Occluders(Box<Accel>),
    Unblockable,
    Split(Option<Box<Accel>>),
}

/// The split the scene's tree and shadow trees are built for, if any: only our builder makes
/// split trees, and only scenes within the coordinate limit are split (others drop triangles
/// from the tree, `Accel::build`).
pub(super) fn shadow_split_of(
    triangles: &[[Vec3; 3]],
    options: PacketOptions,
) -> Option<ShadowSplit> {
    if options.accel.quality != BuildQuality::Sah || triangles.len() <= options.accel.flat_max {
        return None;
    }
    shadow_split(triangles, crate::scene::in_range)
}

impl ShadowAccel {
    /// Leaves out the triangles that cannot block `light`'s shadow rays, when the scene (or
    /// the part `triangles` stands for, the rest lying in `rest_box`) is small enough to
    /// check and that leaves out any. `scene_index` maps an index into `triangles` to the
    /// scene's.
    #[allow(clippy::too_many_arguments)]
    fn new(
        scene: &Scene,
        triangles: &[[Vec3; 3]],
        triangle_material: &[u32],
        light: Vec3,
        solids: &Solids,
        options: AccelOptions,
        rest_box: Option<[DVec3; 2]>,
        scene_index: &dyn Fn(usize) -> usize,
    ) -> Self {
        // Every coordinate a hit point or ray origin is computed from: the offset rule's
        // magnitude is at most this, and the offset at most twice its offset (slack).
        let magnitude = (solids.magnitude as f32).max(light.abs().max_element()) as f64;
        let offset_bound = 2.0 * offset_distance(magnitude);
        let Some(kept) = possible_occluders_in(
            triangles,
            light,
            offset_bound,
            magnitude,
            &solids.solids,
            solids.tol,
            rest_box,
        ) else {
            return ShadowAccel::Scene;
        };
        let split = rest_box.is_some();
        if kept.is_empty() {
            if split {
                ShadowAccel::Split(None)
            } else {
                ShadowAccel::Unblockable
            }
        } else if kept.len() == triangles.len() {
            ShadowAccel::Scene
        } else {
            let tris: Vec<_> = kept.iter().map(|&i| triangles[i as usize]).collect();
            let materials: Vec<_> = kept
                .iter()
                .map(|&i| triangle_material[i as usize])
                .collect();
            let mut accel = Accel::build(&tris, &materials, options);
            // Its triangles' sources index `kept`.
            accel.cutouts = cutouts_of(scene, &accel, |j| scene_index(kept[j] as usize));
            // Traced from the light only: what its traversals compute from the light, once.
            accel.from_point = Some(Box::new(PointTables::new(&accel, light)));
            let accel = Box::new(accel);
            if split {
                ShadowAccel::Split(Some(accel))
            } else {
                ShadowAccel::Occluders(accel)
            }
        }
    }

    pub(super) fn bytes(&self) -> usize {
        match self {
            ShadowAccel::Occluders(a) | ShadowAccel::Split(Some(a)) => a.bytes(),
            _ => 0,
        }
    }

    /// [`ShadowAccel::trace`] of one packet of rays from `from` (directions `d`, ranges
    /// `t_min`..`t_max`): the lanes of `live` blocked.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn trace_packet<L: Lanes>(
        &self,
        scene: &Accel,
        from: Vec3,
        d: [L; 3],
        t_min: L,
        t_max: L,
        live: u32,
        stack: &mut crate::accel::packet::ArrayStack,
    ) -> u32 {
        use crate::accel::from_point::occluded_from_packet;
        match self {
            ShadowAccel::Scene => {
                occluded_from_packet(scene, 0, from, d, t_min, t_max, live, stack)
            }
            ShadowAccel::Occluders(a) => {
                occluded_from_packet(a, 0, from, d, t_min, t_max, live, stack)
            }
            ShadowAccel::Unblockable => 0,
            ShadowAccel::Split(large) => {
                let rest = scene
                    .rest_root
                    .expect("a split shadow accel needs a split tree");
                let first = large.as_ref().map_or(0, |a| {
                    occluded_from_packet(a, 0, from, d, t_min, t_max, live, stack)
                });
                first
                    | occluded_from_packet(scene, rest, from, d, t_min, t_max, live & !first, stack)
            }
        }
    }

    /// Whether each ray of `rays` (from `from`, ranges `t_min`..`t_max`) is blocked, into
    /// `blocked` (0 or 1), `scene` being the scene's tree.
    pub(super) fn trace<L: Lanes>(
        &self,
        scene: &Accel,
        from: Vec3,
        rays: &RaySoa,
        t_min: &[f32],
        blocked: &mut Vec<u8>,
    ) {
        match self {
            ShadowAccel::Scene => trace_occluded_from::<L>(scene, from, rays, t_min, blocked),
            ShadowAccel::Occluders(a) => trace_occluded_from::<L>(a, from, rays, t_min, blocked),
            ShadowAccel::Unblockable => {
                blocked.clear();
                blocked.resize(rays.padded_len(), 0);
            }
            ShadowAccel::Split(large) => {
                let rest = scene
                    .rest_root
                    .expect("a split shadow accel needs a split tree");
                if let Some(a) = large {
                    trace_occluded_from::<L>(a, from, rays, t_min, blocked);
                }
                let more = large.is_some();
                trace_occluded_from_in::<L>(scene, rest, from, rays, t_min, blocked, more);
            }
        }
    }
}

/// Each point light's [`ShadowAccel`]. The occluder analysis is pairwise in the triangles and
/// its trees cost memory per light: scenes of many lights trace the rest through the scene's
/// tree. With `split`, the analysis runs on the large triangles, the rest standing in its box.
pub(super) fn shadow_accels(
    scene: &Scene,
    triangles: &[[Vec3; 3]],
    materials: &[u32],
    options: PacketOptions,
    split: Option<&ShadowSplit>,
) -> Vec<ShadowAccel> {
    let all_scene = || scene.lights.iter().map(|_| ShadowAccel::Scene).collect();
    if scene.lights.is_empty() {
        return all_scene();
    }
    let (part, part_materials, rest_box);
    let (triangles, materials, scene_index): (_, _, &dyn Fn(usize) -> usize) = match split {
        Some(split) => {
            part = split
                .large
                .iter()
                .map(|&i| triangles[i as usize])
                .collect::<Vec<_>>();
            part_materials = split
                .large
                .iter()
                .map(|&i| materials[i as usize])
                .collect::<Vec<_>>();
            rest_box = Some(split.rest_box);
            (&part[..], &part_materials[..], &|j| split.large[j] as usize)
        }
        None if triangles.len() > MAX_CHECKED => return all_scene(),
        None => {
            rest_box = None;
            (triangles, materials, &|j| j)
        }
    };
    let solids = Solids::new(scene, triangles, materials, rest_box);
    scene
        .lights
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if i < MAX_OCCLUDER_LIGHTS {
                ShadowAccel::new(
                    scene,
                    triangles,
                    materials,
                    l.position,
                    &solids,
                    options.accel,
                    rest_box,
                    scene_index,
                )
            } else {
                ShadowAccel::Scene
            }
        })
        .collect()
}

/// What the occluder analysis of every light shares: the scene's largest coordinate (the
/// triangles', the rest's box and the camera's) and its closed convex solids.
struct Solids {
    magnitude: f64,
    solids: Vec<ConvexSolid>,
    /// How far from convex a solid may be: 16 f32 ULPs of the magnitude, well above the
    /// rounding that puts the fourth corner of a rotated cube's face off its partner's plane
    /// (measured below 1e-7 of the magnitude on the seed room's cubes).
    tol: f64,
}

impl Solids {
    fn new(
        scene: &Scene,
        triangles: &[[Vec3; 3]],
        materials: &[u32],
        rest_box: Option<[DVec3; 2]>,
    ) -> Self {
        let rest = rest_box.map_or(0.0, |[lo, hi]| lo.abs().max(hi.abs()).max_element());
        let magnitude = (triangles
            .iter()
            .flatten()
            .fold(0.0f32, |m, v| m.max(v.abs().max_element()))
            .max(scene.camera.eye.abs().max_element() as f32) as f64)
            .max(rest);
        let tol = 16.0 * f32::EPSILON as f64 * magnitude.max(f64::MIN_POSITIVE);
        // A cut-out triangle lets rays through its holes: not part of any solid.
        let opaque = |i: usize| scene.materials[materials[i] as usize].maps.d.is_none();
        let solids = convex_solids(triangles, opaque, tol);
        Solids {
            magnitude,
            solids,
            tol,
        }
    }
}
