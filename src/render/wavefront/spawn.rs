//! The next level's rays: [`spawn_whitted`] (mirror and glass children, for scenes that
//! sample nothing), [`spawn_sampled`] (the same with path keys, glossy and inter-reflection
//! children) and [`regroup_by_octant`] for sampled batches and large scenes' Whitted ones.

use glam::Vec3;

use super::batches::{NO_MATERIAL, RayBatch, RayInfo, Scratch, SurfaceSoa};
use super::prepare::{Prepared, ShadeMaterial, refraction_indices};
use super::sampled::pixel_key;
use crate::accel::lanes::{MAX_LANES, arr3};
use crate::accel::{LaneMask, Lanes, RaySlices};
use crate::render::RayCounts;
use crate::render::effects::{SpecularLobe, diffuse_child, glossy_direction};
use crate::render::sampling::{child_key, slot};
use crate::render::shading::{fresnel_normal_f32, mirror_normal_f32, refract_f32, refract_lanes};
use crate::scene::MaterialKind;

/// Reorders the first `len` rays of `batch` by the octant of their direction (a stable
/// counting sort through `spare`, which is swapped in; a batch already in octant order is left
/// as it is), so that a packet holds rays whose traversals agree on the order of children and
/// on which boxes they can meet. Path keys and diffuse flags are moved only where the scene
/// samples (`sampled`); elsewhere they are unused.
///
/// Each ray's destination is computed once (in `dest`), then every array is permuted on its
/// own: one pass per array over contiguous input, instead of gathering whole rays one at a
/// time (0.69 of the instructions on the 1 M case, PERF.md).
pub(super) fn regroup_by_octant(
    batch: &mut RayBatch,
    spare: &mut RayBatch,
    dest: &mut Vec<u32>,
    len: usize,
    lanes: usize,
    sampled: bool,
) {
    let [dx, dy, dz] = &batch.rays.d;
    let (dx, dy, dz) = (&dx[..len], &dy[..len], &dz[..len]);
    let octant = |((x, y), z): ((&f32, &f32), &f32)| {
        (*x < 0.0) as u32 | ((*y < 0.0) as u32) << 1 | ((*z < 0.0) as u32) << 2
    };
    dest.clear();
    dest.extend(dx.iter().zip(dy).zip(dz).map(octant));
    // Already grouped (one octant, as a planar mirror's rays of a tile mostly are, or
    // octants in ascending runs): the permutation would be the identity.
    if dest.windows(2).all(|w| w[0] <= w[1]) {
        return;
    }
    let mut start = [0u32; 8];
    for &o in dest.iter() {
        start[o as usize] += 1;
    }
    let mut sum = 0;
    for s in start.iter_mut() {
        (*s, sum) = (sum, sum + *s);
    }
    for o in dest.iter_mut() {
        let j = &mut start[*o as usize];
        (*o, *j) = (*j, *j + 1);
    }
    spare.reset(len, lanes);
    for k in 0..3 {
        permute_pair(
            dest,
            (&batch.rays.o[k], &batch.rays.d[k]),
            (&mut spare.rays.o[k], &mut spare.rays.d[k]),
        );
    }
    permute_pair(
        dest,
        (&batch.rays.t_max, &batch.info),
        (&mut spare.rays.t_max, &mut spare.info),
    );
    if sampled {
        permute_pair(
            dest,
            (&batch.keys, &batch.diffuse),
            (&mut spare.keys, &mut spare.diffuse),
        );
    }
    std::mem::swap(batch, spare);
}

/// `to[dest[i]] = from[i]` for every `i` of `dest`, a permutation of `0..dest.len()`, for two
/// arrays at once: every slot of both `to`s' first `dest.len()` is written. Both arrays are
/// cut to that length, so one destination load and one bounds check serve both stores (one
/// array at a time, each store had its own; all seven coordinates in one loop ran out of
/// registers: PERF.md, session 9).
#[inline(always)]
fn permute_pair<A: Copy, B: Copy>(dest: &[u32], from: (&[A], &[B]), to: (&mut [A], &mut [B])) {
    let n = dest.len();
    let (from_a, from_b) = (&from.0[..n], &from.1[..n]);
    let (to_a, to_b) = (&mut to.0[..n], &mut to.1[..n]);
    for ((&j, &a), &b) in dest.iter().zip(from_a).zip(from_b) {
        let j = j as usize;
        to_a[j] = a;
        to_b[j] = b;
    }
}

/// Reflected and refracted rays of the surfaces into `next` (reset for 2 rays per surface);
/// returns how many were written. For scenes that sample nothing: [`spawn_sampled`] does the
/// same and more, but its closures, which the compiler does not inline, made this pass twice
/// as slow on the seed room.
#[inline]
pub(super) fn spawn_whitted<L: Lanes>(
    prep: &Prepared,
    sf: &SurfaceSoa,
    next: &mut RayBatch,
    counts: &mut RayCounts,
) -> usize {
    match (prep.smooth, prep.textured) {
        (false, false) => spawn_whitted_flat::<L>(prep, sf, next, counts),
        (true, false) => spawn_whitted_as::<true, false>(prep, sf, next, counts),
        (false, true) => spawn_whitted_as::<false, true>(prep, sf, next, counts),
        (true, true) => spawn_whitted_as::<true, true>(prep, sf, next, counts),
    }
}

/// Whether a child of weight `w` is worth tracing: it can add something, and at least the
/// cut-off (`PacketOptions::min_weight`).
#[inline(always)]
fn worth_a_ray(w: Vec3, min_weight: f32) -> bool {
    w.max_element() > 0.0 && w.max_element() >= min_weight
}

/// Where a Whitted spawn writes the next level's rays, one after another from the batch's
/// start, and which weights are worth a ray (`PacketOptions::min_weight`).
struct WhittedChildren<'a> {
    rays: RaySlices<'a>,
    info: &'a mut [RayInfo],
    len: usize,
    /// How many of the children are reflected and refracted rays, added to the level's
    /// counts once at the end ([`WhittedChildren::finish`]): an increment through
    /// `&mut RayCounts` was a store per child, kept in memory for the panic paths.
    reflection: u64,
    refraction: u64,
    min_weight: f32,
}

impl<'a> WhittedChildren<'a> {
    #[inline(always)]
    fn new(prep: &Prepared, next: &'a mut RayBatch) -> Self {
        // Every array cut to one length: a push then makes one bounds check, not eight.
        let rays = next.rays.slices();
        let room = rays.room().min(next.info.len());
        WhittedChildren {
            rays: rays.cut(room),
            info: &mut next.info[..room],
            len: 0,
            reflection: 0,
            refraction: 0,
            min_weight: prep.options.min_weight,
        }
    }

    /// Adds the children's counts to `counts`; returns how many children were written.
    #[inline(always)]
    fn finish(self, counts: &mut RayCounts) -> usize {
        counts.reflection += self.reflection;
        counts.refraction += self.refraction;
        self.len
    }

    #[inline(always)]
    fn keeps(&self, w: Vec3) -> bool {
        worth_a_ray(w, self.min_weight)
    }

    #[inline(always)]
    fn push(&mut self, o: Vec3, d: Vec3, pixel: u32, weight: Vec3) {
        self.rays.set(self.len, o, d, f32::INFINITY);
        self.info[self.len] = RayInfo { pixel, weight };
        self.len += 1;
    }

    #[inline(always)]
    fn push_reflection(&mut self, o: Vec3, d: Vec3, pixel: u32, weight: Vec3) {
        self.push(o, d, pixel, weight);
        self.reflection += 1;
    }

    /// A whole packet's reflections, lane `i` the `i`-th child: directions and origins from
    /// rows 0-2 and 3-5 of `out` (as `spawn_whitted_flat` fills them), `info` per lane. The
    /// caller checks that there is room for `L::N` children.
    #[inline(always)]
    fn push_reflection_packet<L: Lanes>(&mut self, out: &[[f32; MAX_LANES]; 9], info: &[RayInfo]) {
        let at = self.len;
        for a in 0..3 {
            L::load(&out[a]).store(&mut self.rays.d[a][at..]);
            L::load(&out[3 + a]).store(&mut self.rays.o[a][at..]);
        }
        L::splat(f32::INFINITY).store(&mut self.rays.t_max[at..]);
        self.info[at..at + L::N].copy_from_slice(&info[..L::N]);
        self.len += L::N;
        self.reflection += L::N as u64;
    }

    #[inline(always)]
    fn push_refraction(&mut self, o: Vec3, d: Vec3, pixel: u32, weight: Vec3) {
        self.push(o, d, pixel, weight);
        self.refraction += 1;
    }
}

/// [`spawn_whitted`] for scenes with neither shading normals nor colour textures (the seed
/// room, most large meshes): only the packets' reflecting lanes are visited (the bits gather
/// left in `sf.reflecting`, so walls and floors cost nothing here), and the mirror directions
/// and both offset origins are computed a packet at a time in SIMD, by the same operations in
/// the same order as [`spawn_whitted_as`] (products and sums, no fused multiply-add: the same
/// bits), and so are the Fresnel events of glass and Fresnel mirrors (`refract_lanes`);
/// children come out in the same order as there.
#[inline(never)]
fn spawn_whitted_flat<L: Lanes>(
    prep: &Prepared,
    sf: &SurfaceSoa,
    next: &mut RayBatch,
    counts: &mut RayCounts,
) -> usize {
    let mut children = WhittedChildren::new(prep, next);
    let packets = sf.len().div_ceil(L::N);
    let padded = packets * L::N;
    let (sp, sn, sd) = (
        arr3(|a| L::blocks(&sf.p[a][..padded])),
        arr3(|a| L::blocks(&sf.n[a][..padded])),
        arr3(|a| L::blocks(&sf.d[a][..padded])),
    );
    let s_offset = L::blocks(&sf.offset[..padded]);
    let (s_info, reflecting, materials) = (
        &sf.info[..padded],
        &sf.reflecting[..packets],
        &prep.materials[..],
    );
    // Per lane of the packet: mirror direction, origin in front of the surface, behind it.
    let mut out = [[0.0f32; MAX_LANES]; 9];
    // Per lane of the packet: a Fresnel event's indices n1, n2; its reflectance and refracted
    // direction.
    let mut ior = [[1.0f32; MAX_LANES]; 2];
    let mut split = [[0.0f32; MAX_LANES]; 4];
    let mut packet_info = [RayInfo::default(); MAX_LANES];
    for c in 0..packets {
        let mut bits = reflecting[c];
        if bits == 0 {
            continue;
        }
        let (p, n, d) = (
            arr3(|a| L::load_block(&sp[a][c])),
            arr3(|a| L::load_block(&sn[a][c])),
            arr3(|a| L::load_block(&sd[a][c])),
        );
        mirror_rows(p, n, d, L::load_block(&s_offset[c]), &mut out);
        let material = |lane: usize| &materials[s_info[c * L::N + lane].material as usize];
        let entering = |lane: usize| sf.entering_lane(c, lane);
        let (fresnel, refracted) =
            fresnel_lanes(d, n, bits, material, entering, &mut ior, &mut split);
        // A packet of mirror lanes only, every child kept (most packets on the seed room's
        // two mirrors): its children written a packet at a time, in the lane order the loop
        // below would write them.
        if fresnel == 0
            && bits == u32::MAX >> (32 - L::N)
            && children.len + L::N <= children.info.len()
        {
            let mut kept = true;
            for (lane, child) in packet_info[..L::N].iter_mut().enumerate() {
                let si = &s_info[c * L::N + lane];
                let cw = si.weight * materials[si.material as usize].ks;
                kept &= children.keeps(cw);
                *child = RayInfo {
                    pixel: si.pixel,
                    weight: cw,
                };
            }
            if kept {
                children.push_reflection_packet::<L>(&out, &packet_info);
                continue;
            }
        }
        let at = |row: usize, lane: usize| {
            Vec3::new(out[row][lane], out[row + 1][lane], out[row + 2][lane])
        };
        while bits != 0 {
            let lane = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let si = &s_info[c * L::N + lane];
            let transmits = refracted >> lane & 1 != 0;
            let (reflected, transmitted) = whitted_children(
                material(lane),
                si.weight,
                split[0][lane],
                transmits,
                children.min_weight,
            );
            if let Some(rw) = reflected {
                children.push_reflection(at(3, lane), at(0, lane), si.pixel, rw);
            }
            if let Some(tw) = transmitted {
                let t = Vec3::new(split[1][lane], split[2][lane], split[3][lane]);
                children.push_refraction(at(6, lane), t, si.pixel, tw);
            }
        }
    }
    children.finish(counts)
}

/// Rows 0-2 of `out`: the mirror directions `d − n (2 d·n)`; rows 3-5 and 6-7: the origins
/// `p ± n off` in front of the surface and behind it; as glam evaluates them on `Vec3`
/// (products and sums, no fused multiply-add), so each lane has `spawn_whitted_as`'s bits.
#[inline(always)]
pub(super) fn mirror_rows<L: Lanes>(
    p: [L; 3],
    n: [L; 3],
    d: [L; 3],
    off: L,
    out: &mut [[f32; MAX_LANES]; 9],
) {
    let two_dn = L::splat(2.0) * (d[0] * n[0] + d[1] * n[1] + d[2] * n[2]);
    for a in 0..3 {
        (d[a] - n[a] * two_dn).store(&mut out[a]);
        let along = n[a] * off;
        (p[a] + along).store(&mut out[3 + a]);
        (p[a] - along).store(&mut out[6 + a]);
    }
}

/// The Fresnel lanes among `bits` (Fresnel mirrors, glass; `material` and `entering` per
/// lane): their indices into `ior`, then reflectance (row 0 of `split`) and refracted
/// direction (rows 1-3) a packet at a time (`refract_lanes`: refract_f32's bits). Returns
/// the Fresnel lanes and those that refract.
#[inline(always)]
fn fresnel_lanes<'m, L: Lanes>(
    d: [L; 3],
    n: [L; 3],
    bits: u32,
    material: impl Fn(usize) -> &'m ShadeMaterial,
    entering: impl Fn(usize) -> bool,
    ior: &mut [[f32; MAX_LANES]; 2],
    split: &mut [[f32; MAX_LANES]; 4],
) -> (u32, u32) {
    let mut fresnel = 0u32;
    let mut b = bits;
    while b != 0 {
        let lane = b.trailing_zeros() as usize;
        b &= b - 1;
        let m = material(lane);
        if matches!(m.kind, MaterialKind::FresnelMirror | MaterialKind::Glass) {
            let (n1, n2) = refraction_indices(entering(lane), m.ni);
            (ior[0][lane], ior[1][lane]) = (n1, n2);
            fresnel |= 1 << lane;
        }
    }
    let mut refracted = 0;
    if fresnel != 0 {
        let (f, r, t) = refract_lanes(d, n, L::load(&ior[0]), L::load(&ior[1]));
        f.store(&mut split[0]);
        for a in 0..3 {
            t[a].store(&mut split[1 + a]);
        }
        refracted = r.bitmask();
    }
    (fresnel, refracted)
}

/// A packet's Whitted children: the weights of its reflected and refracted rays (rows by
/// colour channel) and the lanes where each is worth a ray.
pub(super) struct ChildLanes<L: Lanes> {
    pub(super) reflected_w: [L; 3],
    pub(super) refracted_w: [L; 3],
    pub(super) reflected: u32,
    pub(super) refracted: u32,
}

/// [`whitted_children`] for the lanes of `bits` (reflecting materials, `material` per lane,
/// `one` where every lane of `bits` has that material; the lanes of `entering` meet the side
/// their geometric normal points to; ray weights `w`) a packet at a time, with the same
/// products and tests, so each lane's weights and decisions are that function's
/// (unit-tested). The Fresnel lanes' refracted directions are left in rows 1-3 of `split`
/// ([`fresnel_lanes`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn child_lanes<'m, L: Lanes>(
    (d, n): ([L; 3], [L; 3]),
    bits: u32,
    material: impl Fn(usize) -> &'m ShadeMaterial,
    one: Option<&'m ShadeMaterial>,
    entering: u32,
    w: [L; 3],
    min_weight: f32,
    split: &mut [[f32; MAX_LANES]; 4],
) -> ChildLanes<L> {
    // Per lane: a mirror's Ks (its reflection's factor), a glass's transmission filter, the
    // indices of refraction (Ks and Tf zero, the indices one, on lanes without them).
    let (zero, unit) = (L::splat(0.0), L::splat(1.0));
    let (ks, tf, n1, n2, mirror, fresnel, glass);
    if let Some(m) = one {
        // The rows the loop below would make, at once.
        let on = L::from_bitmask(bits);
        let row = |v: Vec3| arr3(|k| on.select(L::splat(v[k]), zero));
        let kind = |kinds: &[MaterialKind]| if kinds.contains(&m.kind) { bits } else { 0 };
        (mirror, glass) = (kind(&[MaterialKind::Mirror]), kind(&[MaterialKind::Glass]));
        fresnel = kind(&[MaterialKind::FresnelMirror, MaterialKind::Glass]);
        (ks, tf) = (
            if mirror != 0 { row(m.ks) } else { [zero; 3] },
            if glass != 0 { row(m.tf) } else { [zero; 3] },
        );
        let (fresnel_lanes, enters) = (L::from_bitmask(fresnel), L::from_bitmask(entering));
        let ni = L::splat(m.ni);
        n1 = fresnel_lanes.select(enters.select(unit, ni), unit);
        n2 = fresnel_lanes.select(enters.select(ni, unit), unit);
    } else {
        let mut ks_rows = [[0.0f32; MAX_LANES]; 3];
        let mut tf_rows = [[0.0f32; MAX_LANES]; 3];
        let mut ior = [[1.0f32; MAX_LANES]; 2];
        let (mut mirror_bits, mut fresnel_bits, mut glass_bits) = (0u32, 0u32, 0u32);
        let mut b = bits;
        while b != 0 {
            let lane = b.trailing_zeros() as usize;
            b &= b - 1;
            let m = material(lane);
            match m.kind {
                MaterialKind::Mirror => {
                    mirror_bits |= 1 << lane;
                    for (row, v) in ks_rows.iter_mut().zip(m.ks.to_array()) {
                        row[lane] = v;
                    }
                }
                MaterialKind::FresnelMirror | MaterialKind::Glass => {
                    fresnel_bits |= 1 << lane;
                    let enters = entering >> lane & 1 != 0;
                    (ior[0][lane], ior[1][lane]) = refraction_indices(enters, m.ni);
                    if m.kind == MaterialKind::Glass {
                        glass_bits |= 1 << lane;
                        for (row, v) in tf_rows.iter_mut().zip(m.tf.to_array()) {
                            row[lane] = v;
                        }
                    }
                }
                _ => {}
            }
        }
        (mirror, fresnel, glass) = (mirror_bits, fresnel_bits, glass_bits);
        ks = arr3(|k| L::load(&ks_rows[k]));
        tf = arr3(|k| L::load(&tf_rows[k]));
        (n1, n2) = (L::load(&ior[0]), L::load(&ior[1]));
    }
    let worth = |c: [L; 3]| {
        let max = c[0].max(c[1]).max(c[2]);
        (max.gt(zero) & max.ge(L::splat(min_weight))).bitmask()
    };
    let mirror_lanes = L::from_bitmask(mirror);
    let (mut reflectance, mut transmits) = (zero, 0u32);
    if fresnel != 0 {
        let (f, r, t) = refract_lanes(d, n, n1, n2);
        for a in 0..3 {
            t[a].store(&mut split[1 + a]);
        }
        (reflectance, transmits) = (f, r.bitmask());
    }
    let reflected_w = arr3(|k| w[k] * mirror_lanes.select(ks[k], reflectance));
    let refracted_w = arr3(|k| w[k] * tf[k] * (unit - reflectance));
    ChildLanes {
        reflected_w,
        refracted_w,
        reflected: worth(reflected_w) & (mirror | fresnel & reflectance.gt(zero).bitmask()),
        refracted: worth(refracted_w) & glass & transmits,
    }
}

/// A reflecting surface's Whitted children of ray weight `w`: the reflection's weight, and
/// the refraction's where the material is glass and the ray `transmits`, each only if it is
/// worth a ray; `reflectance` is the Fresnel term (unused for a mirror).
#[inline(always)]
fn whitted_children(
    m: &ShadeMaterial,
    w: Vec3,
    reflectance: f32,
    transmits: bool,
    min_weight: f32,
) -> (Option<Vec3>, Option<Vec3>) {
    match m.kind {
        MaterialKind::Mirror => {
            let cw = w * m.ks;
            (worth_a_ray(cw, min_weight).then_some(cw), None)
        }
        MaterialKind::FresnelMirror | MaterialKind::Glass => {
            let rw = w * reflectance;
            let reflected = (reflectance > 0.0 && worth_a_ray(rw, min_weight)).then_some(rw);
            let transmitted = if m.kind == MaterialKind::Glass && transmits {
                let tw = w * m.tf * (1.0 - reflectance);
                worth_a_ray(tw, min_weight).then_some(tw)
            } else {
                None
            };
            (reflected, transmitted)
        }
        _ => (None, None),
    }
}

/// [`spawn_whitted`] for scenes with shading normals (`SMOOTH`) or without, with colour
/// textures (`TEXTURED`: a mirror's Ks is textured) or without.
#[inline(never)]
fn spawn_whitted_as<const SMOOTH: bool, const TEXTURED: bool>(
    prep: &Prepared,
    sf: &SurfaceSoa,
    next: &mut RayBatch,
    counts: &mut RayCounts,
) -> usize {
    let mut children = WhittedChildren::new(prep, next);
    // Slices bound once (see `gather_surfaces`).
    let (sp, sn, sd) = (
        sf.p.each_ref().map(|v| &v[..]),
        sf.n.each_ref().map(|v| &v[..]),
        sf.d.each_ref().map(|v| &v[..]),
    );
    let (s_offset, materials) = (&sf.offset[..], &prep.materials[..]);
    let smooth = SMOOTH;
    let (s_ng, _) = sf.geometric(smooth);
    let at = |a: &[&[f32]; 3], j: usize| Vec3::new(a[0][j], a[1][j], a[2][j]);
    for (j, si) in sf.info[..sf.len()].iter().enumerate() {
        if si.material == NO_MATERIAL {
            continue;
        }
        let m = &materials[si.material as usize];
        if !m.kind.reflects() {
            continue;
        }
        let (p, n, d, off) = (at(&sp, j), at(&sn, j), at(&sd, j), s_offset[j]);
        // Directions about the shading normal `n` (or the geometric `ng` where about `n` they
        // would cross the surface the wrong way: `shading::mirror_normal`), origins off the
        // geometric surface.
        let ng = if smooth { at(&s_ng, j) } else { n };
        match m.kind {
            MaterialKind::Mirror => {
                let cw = si.weight * m.ks * sf.tints(j, TEXTURED).1;
                if children.keeps(cw) {
                    let mn = if smooth {
                        mirror_normal_f32(d, n, ng)
                    } else {
                        n
                    };
                    let r = d - mn * (2.0 * d.dot(mn));
                    children.push_reflection(p + ng * off, r, si.pixel, cw);
                }
            }
            MaterialKind::FresnelMirror | MaterialKind::Glass => {
                let (n1, n2) = refraction_indices(sf.entering(j), m.ni);
                let (mn, reflectance, transmitted) = if smooth {
                    fresnel_normal_f32(d, n, ng, n1, n2)
                } else {
                    let (f, t) = refract_f32(d, n, n1, n2);
                    (n, f, t)
                };
                let (rw, tw) = whitted_children(
                    m,
                    si.weight,
                    reflectance,
                    transmitted.is_some(),
                    children.min_weight,
                );
                if let Some(rw) = rw {
                    let r = d - mn * (2.0 * d.dot(mn));
                    children.push_reflection(p + ng * off, r, si.pixel, rw);
                }
                if let (Some(tw), Some(t)) = (tw, transmitted) {
                    children.push_refraction(p - ng * off, t, si.pixel, tw);
                }
            }
            _ => {}
        }
    }
    children.finish(counts)
}

/// Reflected, refracted, glossy and inter-reflection rays of the current level's surfaces into
/// `sc.next` (reset for enough rays), with their path keys; returns how many were written.
#[inline]
pub(super) fn spawn_sampled(prep: &Prepared, sc: &mut Scratch, level: u32) -> usize {
    match (prep.smooth, prep.textured) {
        (false, false) => spawn_sampled_as::<false, false>(prep, sc, level),
        (true, false) => spawn_sampled_as::<true, false>(prep, sc, level),
        (false, true) => spawn_sampled_as::<false, true>(prep, sc, level),
        (true, true) => spawn_sampled_as::<true, true>(prep, sc, level),
    }
}

/// [`spawn_sampled`] for scenes with shading normals (`SMOOTH`) or without, with colour
/// textures (`TEXTURED`) or without.
#[inline(never)]
fn spawn_sampled_as<const SMOOTH: bool, const TEXTURED: bool>(
    prep: &Prepared,
    sc: &mut Scratch,
    level: u32,
) -> usize {
    let s = &prep.scene.settings;
    let min_weight = prep.options.min_weight;
    let keep = |w: Vec3| worth_a_ray(w, min_weight);
    let sampled = prep.sampled;
    let glossy_level = level < s.glossy_depth;
    let gi = s.gi_samples > 0 && level < s.gi_depth;
    let (sf, current, next, counts, tile) = (
        &sc.surfaces,
        &sc.current,
        &mut sc.next,
        &mut sc.rays,
        sc.tile,
    );
    let mut rays = next.rays.slices();
    let (info, keys, diffuse) = (
        &mut next.info[..],
        &mut next.keys[..],
        &mut next.diffuse[..],
    );
    let mut k = 0;
    let mut emit = |o: Vec3, d: Vec3, pixel: u32, weight: Vec3, key: u64, from_diffuse: bool| {
        rays.set(k, o, d, f32::INFINITY);
        info[k] = RayInfo { pixel, weight };
        if sampled {
            keys[k] = key;
            diffuse[k] = from_diffuse;
        }
        k += 1;
    };
    for (j, si) in sf.info[..sf.len()].iter().enumerate() {
        if si.material == NO_MATERIAL {
            continue;
        }
        let m = &prep.materials[si.material as usize];
        let gi_here = gi && (m.kd != Vec3::ZERO || (m.lobe && m.ks != Vec3::ZERO));
        if !m.kind.reflects() && !gi_here {
            continue;
        }
        let (p, n, d, off) = (sf.p(j), sf.n(j), sf.d(j), sf.offset[j]);
        // As in `spawn_whitted`: directions about the shading normal, origins off the
        // geometric surface.
        let ng = if SMOOTH { sf.ng(j, true) } else { n };
        let (n1, n2) = refraction_indices(sf.entering(j), m.ni);
        let (mn, reflectance, transmitted) = match m.kind {
            MaterialKind::FresnelMirror | MaterialKind::Glass if SMOOTH => {
                fresnel_normal_f32(d, n, ng, n1, n2)
            }
            MaterialKind::FresnelMirror | MaterialKind::Glass => {
                let (f, t) = refract_f32(d, n, n1, n2);
                (n, f, t)
            }
            _ if SMOOTH => (mirror_normal_f32(d, n, ng), 0.0, None),
            _ => (n, 0.0, None),
        };
        let key = if sampled { current.keys[j] } else { 0 };
        let pk = pixel_key(prep, tile, si.pixel);
        let (kd_texel, ks_texel, _) = sf.tints(j, TEXTURED);
        // A reflection of weight `w`: one mirror ray, or glossy samples from the Ns lobe.
        let mut reflect = |w: Vec3, counts: &mut RayCounts| {
            if m.glossy && glossy_level {
                let share = w / s.glossy_samples as f32;
                if !keep(share) {
                    return;
                }
                let r = (d - mn * (2.0 * d.dot(mn))).as_dvec3();
                for i in 0..s.glossy_samples {
                    let (child, dir) = glossy_direction(&pk, key, i, r, ng.as_dvec3(), m.ns as f64);
                    if let Some(dir) = dir {
                        emit(p + ng * off, dir.as_vec3(), si.pixel, share, child, false);
                        counts.glossy += 1;
                    }
                }
            } else if keep(w) {
                let r = d - mn * (2.0 * d.dot(mn));
                let child = if sampled {
                    child_key(key, slot::REFLECT)
                } else {
                    0
                };
                emit(p + ng * off, r, si.pixel, w, child, false);
                counts.reflection += 1;
            }
        };
        match m.kind {
            MaterialKind::Mirror => reflect(si.weight * m.ks * ks_texel, counts),
            MaterialKind::FresnelMirror | MaterialKind::Glass => {
                if reflectance > 0.0 {
                    reflect(si.weight * reflectance, counts);
                }
                if let (MaterialKind::Glass, Some(t)) = (m.kind, transmitted) {
                    let tw = si.weight * m.tf * (1.0 - reflectance);
                    if keep(tw) {
                        let child = if sampled {
                            child_key(key, slot::REFRACT)
                        } else {
                            0
                        };
                        emit(p - ng * off, t, si.pixel, tw, child, false);
                        counts.refraction += 1;
                    }
                }
            }
            _ => {}
        }
        if gi_here {
            let kd = m.kd * kd_texel * m.diffuse_share(d, n, ng, sf.entering(j));
            let lobe = m.lobe.then(|| SpecularLobe {
                r: (d - mn * (2.0 * d.dot(mn))).as_dvec3(),
                ks: (m.ks * ks_texel).as_dvec3(),
                ns: m.ns as f64,
            });
            let normals = (n.as_dvec3(), ng.as_dvec3());
            for i in 0..s.gi_samples {
                if let Some((child, dir, w)) = diffuse_child(
                    &pk,
                    key,
                    i,
                    s.gi_samples,
                    level,
                    normals,
                    kd.as_dvec3(),
                    lobe,
                ) {
                    let cw = si.weight * w.as_vec3();
                    if keep(cw) {
                        emit(p + ng * off, dir.as_vec3(), si.pixel, cw, child, true);
                        counts.diffuse += 1;
                    }
                }
            }
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A batch of rays with directions `dirs` (sign patterns), each ray's pixel its index.
    fn batch_of(dirs: &[[f32; 3]]) -> RayBatch {
        let mut b = RayBatch::default();
        b.reset(dirs.len(), 4);
        {
            let mut s = b.rays.slices();
            for (i, d) in dirs.iter().enumerate() {
                s.set(i, Vec3::splat(i as f32), Vec3::from(*d), 1.0 + i as f32);
            }
        }
        for (i, info) in b.info.iter_mut().enumerate().take(dirs.len()) {
            info.pixel = i as u32;
        }
        b
    }

    /// The pixels (source indices) of the first `n` rays, checking that each ray's origin and
    /// range moved with it.
    fn order(b: &RayBatch, n: usize) -> Vec<u32> {
        (0..n)
            .map(|i| {
                let p = b.info[i].pixel;
                assert_eq!(b.rays.o[1][i], p as f32);
                assert_eq!(b.rays.t_max[i], 1.0 + p as f32);
                p
            })
            .collect()
    }

    /// Rays are grouped by octant in ascending octant order, stable within an octant, whether
    /// the batch needs moving or is already grouped (which the pass leaves as it is).
    #[test]
    fn regrouping_is_a_stable_sort_by_octant() {
        let (pos, neg_x, neg_z) = ([1.0, 1.0, 1.0], [-1.0, 1.0, 1.0], [1.0, 1.0, -1.0]);
        let mixed = [neg_z, pos, neg_x, pos, neg_z, neg_x, pos];
        let mut b = batch_of(&mixed);
        let (mut spare, mut dest) = (RayBatch::default(), Vec::new());
        regroup_by_octant(&mut b, &mut spare, &mut dest, mixed.len(), 4, false);
        // Octants: pos 0, neg_x 1, neg_z 4.
        assert_eq!(order(&b, mixed.len()), vec![1, 3, 6, 2, 5, 0, 4]);
        let grouped = [pos, pos, neg_x, neg_z, neg_z];
        let mut b = batch_of(&grouped);
        regroup_by_octant(&mut b, &mut spare, &mut dest, grouped.len(), 4, false);
        assert_eq!(order(&b, grouped.len()), vec![0, 1, 2, 3, 4]);
        // Only the first `len` rays count: a later ray out of order does not move them.
        let mut b = batch_of(&[pos, neg_x, pos]);
        regroup_by_octant(&mut b, &mut spare, &mut dest, 2, 4, false);
        assert_eq!(order(&b, 2), vec![0, 1]);
    }

    /// A material of `kind` for the children's tests (only kind, Ks, Ni and Tf matter).
    fn material_of_kind(kind: MaterialKind, ks: Vec3, ni: f32, tf: Vec3) -> ShadeMaterial {
        ShadeMaterial {
            kind,
            kd: Vec3::splat(0.5),
            ks,
            ns: 10.0,
            ni,
            tf,
            ambient: Vec3::ZERO,
            kd_light: Vec3::splat(0.5),
            ks_light: ks,
            ke: Vec3::ZERO,
            at_hit: Vec3::ZERO,
            glossy: false,
            lobe: false,
            fresnel_diffuse: false,
            maps: Default::default(),
            colour_maps: false,
        }
    }

    /// `child_lanes` gives every lane what `fresnel_lanes` and `whitted_children` give it,
    /// weights to the bit and the same decisions: mirrors (one whose Ks is below the cut-off),
    /// Fresnel mirrors, glass (and glass that filters all light out), a diffuse surface,
    /// rays entering and leaving, total internal reflection, weights around the cut-off.
    #[test]
    fn child_lanes_are_whitted_children_lane_by_lane() {
        fn check<L: Lanes>() {
            let materials = [
                material_of_kind(
                    MaterialKind::Mirror,
                    Vec3::new(0.9, 0.8, 0.7),
                    1.0,
                    Vec3::ONE,
                ),
                material_of_kind(MaterialKind::Mirror, Vec3::splat(1e-4), 1.0, Vec3::ONE),
                material_of_kind(MaterialKind::FresnelMirror, Vec3::ONE, 1.8, Vec3::ONE),
                material_of_kind(
                    MaterialKind::Glass,
                    Vec3::ONE,
                    1.5,
                    Vec3::new(0.9, 1.0, 0.8),
                ),
                material_of_kind(MaterialKind::Glass, Vec3::ONE, 2.4, Vec3::ZERO),
                material_of_kind(MaterialKind::Phong, Vec3::splat(0.3), 1.0, Vec3::ONE),
            ];
            let mut x = 0x2545_f491_4f6c_dd1du64;
            let mut next = || {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 40) as f32 / (1u64 << 24) as f32
            };
            let min_weight = 1e-3;
            // How often each child was kept and dropped: every case must occur.
            let mut seen = [0u32; 4];
            // Lanes kept by the one-material rows: reflections, refractions.
            let mut seen_at_once = [0u32; 2];
            for round in 0..300 {
                let mut rows = [[0.0f32; MAX_LANES]; 9];
                let (mut mat, mut bits, mut entering) = ([0usize; MAX_LANES], 0u32, 0u32);
                for lane in 0..L::N {
                    let unit = |v: Vec3, or: Vec3| v.normalize_or(or);
                    let n = unit(Vec3::new(next(), next(), next()) * 2.0 - 1.0, Vec3::Z);
                    let mut d = unit(Vec3::new(next(), next(), next()) * 2.0 - 1.0, -Vec3::Z);
                    if d.dot(n) > 0.0 {
                        d = -d;
                    }
                    // Weights from well above the cut-off to well below it.
                    let w = Vec3::new(next(), next(), next()) * 10f32.powf(-4.0 * next());
                    for (row, v) in rows
                        .iter_mut()
                        .zip([d, n, w].map(|v| v.to_array()).concat())
                    {
                        row[lane] = v;
                    }
                    mat[lane] = (round * 7 + lane * 3) % materials.len();
                    bits |= (materials[mat[lane]].kind.reflects() as u32) << lane;
                    entering |= ((next() < 0.5) as u32) << lane;
                }
                let row = |r: usize| L::load(&rows[r]);
                let (d, n, w) = (arr3(row), arr3(|k| row(3 + k)), arr3(|k| row(6 + k)));
                let material = |lane: usize| &materials[mat[lane]];
                let enters = |lane: usize| entering >> lane & 1 != 0;
                let mut split = [[0.0f32; MAX_LANES]; 4];
                let kids = child_lanes(
                    (d, n),
                    bits,
                    material,
                    None,
                    entering,
                    w,
                    min_weight,
                    &mut split,
                );
                // Every lane of one material: the rows made at once are the loop's.
                let only = &materials[round % materials.len()];
                let all = if only.kind.reflects() {
                    u32::MAX >> (32 - L::N)
                } else {
                    0
                };
                let mut by_lane = [[[0.0f32; MAX_LANES]; 4]; 2];
                let [lane_split, one_split] = &mut by_lane;
                let looped = child_lanes(
                    (d, n),
                    all,
                    |_| only,
                    None,
                    entering,
                    w,
                    min_weight,
                    lane_split,
                );
                let at_once = child_lanes(
                    (d, n),
                    all,
                    |_| only,
                    Some(only),
                    entering,
                    w,
                    min_weight,
                    one_split,
                );
                assert_eq!(looped.reflected, at_once.reflected);
                seen_at_once[0] += at_once.reflected.count_ones();
                seen_at_once[1] += at_once.refracted.count_ones();
                assert_eq!(looped.refracted, at_once.refracted);
                let bits_of = |rows: [L; 3]| {
                    rows.map(|r| {
                        let mut a = [0.0f32; MAX_LANES];
                        r.store(&mut a);
                        a.map(f32::to_bits)
                    })
                };
                let kept = |m: u32, a: [[u32; MAX_LANES]; 3]| {
                    a.map(|r| {
                        (0..L::N)
                            .map(|l| if m >> l & 1 != 0 { r[l] } else { 0 })
                            .collect::<Vec<_>>()
                    })
                };
                assert_eq!(
                    kept(looped.reflected, bits_of(looped.reflected_w)),
                    kept(at_once.reflected, bits_of(at_once.reflected_w))
                );
                assert_eq!(
                    kept(looped.refracted, bits_of(looped.refracted_w)),
                    kept(at_once.refracted, bits_of(at_once.refracted_w))
                );
                for lane in 0..L::N {
                    if looped.refracted >> lane & 1 != 0 {
                        for k in 1..4 {
                            assert_eq!(lane_split[k][lane].to_bits(), one_split[k][lane].to_bits());
                        }
                    }
                }
                let (mut want_split, mut ior) = ([[0.0f32; MAX_LANES]; 4], [[1.0; MAX_LANES]; 2]);
                let (_, transmits) =
                    fresnel_lanes(d, n, bits, material, enters, &mut ior, &mut want_split);
                let mut got = [[0.0f32; MAX_LANES]; 6];
                for k in 0..3 {
                    kids.reflected_w[k].store(&mut got[k]);
                    kids.refracted_w[k].store(&mut got[3 + k]);
                }
                for lane in 0..L::N {
                    let w = Vec3::new(rows[6][lane], rows[7][lane], rows[8][lane]);
                    let (rw, tw) = whitted_children(
                        material(lane),
                        w,
                        want_split[0][lane],
                        transmits >> lane & 1 != 0,
                        min_weight,
                    );
                    let lane_bit = |m: u32| m >> lane & 1 != 0;
                    seen[rw.is_some() as usize] += 1;
                    seen[2 + tw.is_some() as usize] += 1;
                    assert_eq!(
                        lane_bit(kids.reflected),
                        rw.is_some(),
                        "round {round} lane {lane}"
                    );
                    assert_eq!(
                        lane_bit(kids.refracted),
                        tw.is_some(),
                        "round {round} lane {lane}"
                    );
                    for (want, at) in [(rw, 0), (tw, 3)] {
                        if let Some(want) = want {
                            for k in 0..3 {
                                assert_eq!(got[at + k][lane].to_bits(), want[k].to_bits());
                            }
                        }
                    }
                    if tw.is_some() {
                        for k in 1..4 {
                            assert_eq!(split[k][lane].to_bits(), want_split[k][lane].to_bits());
                        }
                    }
                }
            }
            assert!(seen.iter().all(|&n| n > 100), "{seen:?}");
            assert!(seen_at_once.iter().all(|&n| n > 100), "{seen_at_once:?}");
        }
        check::<wide::f32x8>();
        check::<wide::f32x16>();
        check::<crate::accel::lanes::F32x32>();
    }
}
