//! The depth-first order of the packet engine (`TraceOrder::DepthFirst`), for flat Whitted
//! scenes: a tile's camera packets one at a time, each traced to its nearest hits, shaded in
//! registers (its shadow packets traced as each light is shaded), and then its reflection and
//! refraction packets, recursively. A child packet is its parent's packet with the lanes that
//! keep a child, not compacted (the Embree peer's packet tracer works this way), unless at
//! most a quarter of its lanes are live: then its rays go to the tile's level-order batches,
//! traced once the tile's camera packets are done (`defer`, `drain_deferred`). Since a
//! child's lanes are its camera packet's, a pixel's sums stay in lanes (registers, then one
//! array per camera packet) until its tree is done, and a packet whose rays all hit one
//! material takes its rows at once (one triangle: that triangle's too), its children theirs.
//! Against the level-by-level wavefronts (PERF.md, session 20): the seed room 0.60, at 540²
//! and depth 25, 40 and 64 0.63, 0.70 and 1.00, the 1 M case 0.83.
//!
//! Every lane goes through the same operations as in the wavefront passes (the helpers
//! `hit_lanes`, `light_lanes`, `mirror_rows` are theirs, and `child_lanes` is unit-tested
//! against their `fresnel_lanes` and `whitted_children`), and the same rays are traced. What
//! differs is the order of the sums into a pixel whose ray tree branches (glass): the
//! reference's recursion order here, level order there, so such pixels can differ in their
//! last bits. A packet holding other rays than its compacted counterpart can also resolve an
//! exact tie between two triangles otherwise.
//!
//! Data enters as the prepared scene and a tile; it leaves as the tile's accumulators, ray
//! counts and path signatures in the thread's `Scratch`.

use glam::Vec3;

use super::CameraBlocks;
use super::batches::{RayInfo, Scratch};
use super::begin_tile;
use super::prepare::Prepared;
use super::shade::{
    HitLanes, LaneSurface, LightConsts, edge_normal_lanes, geometry_rows, hit_lanes, light_lanes,
    one_material,
};
use super::spawn::{child_lanes, mirror_rows};
use crate::accel::lanes::{MAX_LANES, arr3};
use crate::accel::packet::{ARRAY_STACK_DEPTH, ArrayStack, Packet, closest_packet};
use crate::accel::{LaneMask, Lanes, NO_HIT};
use crate::render::path;
use crate::scene::MaterialKind;

/// Whether the depth-first order serves `prep`: point lights, no shading normals, colour
/// textures, sampled effects, cut-outs or area lights, and a tree (a flat scene's sweep and
/// trees deeper than the fixed stack stay with the wavefronts).
pub(super) fn serves(prep: &Prepared) -> bool {
    !prep.smooth
        && !prep.textured
        && !prep.sampled
        && !prep.occlusion
        && !prep.fresnel_diffuse
        && prep.scene.area_lights.is_empty()
        && prep.accel.cutouts.is_none()
        && !prep.accel.nodes.is_empty()
        && prep.accel.depth <= ARRAY_STACK_DEPTH
}

/// One packet's rays: the lanes of `live` are rays, of weight `w` (rows by colour channel);
/// the other lanes hold finite values that nothing adds up (a child's weights are computed
/// for every lane, then masked). Their pixels are the camera packet's, lane for lane, for
/// the whole tree.
struct Rays<L: Lanes> {
    o: [L; 3],
    d: [L; 3],
    w: [[f32; MAX_LANES]; 3],
    live: u32,
}

impl<L: Lanes> Rays<L> {
    fn none() -> Self {
        let zero = L::splat(0.0);
        Rays {
            o: [zero; 3],
            d: [zero; 3],
            w: [[0.0; MAX_LANES]; 3],
            live: 0,
        }
    }

    fn weight(&self, lane: usize) -> Vec3 {
        Vec3::new(self.w[0][lane], self.w[1][lane], self.w[2][lane])
    }

    fn set_weight(&mut self, lane: usize, w: Vec3) {
        for k in 0..3 {
            self.w[k][lane] = w[k];
        }
    }
}

/// Renders the `tw` x `th` tile at (`x0`, `y0`) into `sc.accum`, depth first.
pub(super) fn render_tile<L: Lanes>(prep: &Prepared, sc: &mut Scratch, tile: (u32, u32, u32, u32)) {
    let (_, _, tw, th) = tile;
    begin_tile(sc, tile);
    let camera = CameraBlocks::new::<L>(prep);
    let (bw, bh) = camera.size;
    let eye = arr3(|a| L::splat(camera.eye[a]));
    let max_level = if prep.secondary {
        prep.scene.settings.max_depth
    } else {
        0
    };
    let mut stack = ArrayStack::new();
    let physical = prep.scene.settings.physical;
    let lights: Vec<_> = (prep.scene.lights.iter())
        .map(|light| LightConsts::<L>::new(light, physical))
        .collect();
    for sample in prep.selection.samples.start..prep.selection.samples.end {
        for by in (0..th).step_by(bh as usize) {
            for bx in (0..tw).step_by(bw as usize) {
                let mut info = [RayInfo::default(); MAX_LANES];
                let (d, c) = camera.block::<L>(tile, (bx, by), sample, &mut info);
                let mut rays = Rays {
                    o: eye,
                    d,
                    w: [[0.0; MAX_LANES]; 3],
                    live: u32::MAX >> (32 - c),
                };
                let mut pixel = [0u32; MAX_LANES];
                for (lane, i) in info[..c].iter().enumerate() {
                    pixel[lane] = i.pixel;
                    rays.set_weight(lane, i.weight);
                }
                sc.rays.primary += c as u64;
                let tree = Tree {
                    prep,
                    pixel: &pixel,
                    max_level,
                    lights: &lights,
                };
                let mut acc = [[0.0f32; MAX_LANES]; 3];
                // Path signatures as a constant: the plain render pays nothing for them
                // (measured: 5 % with a run-time flag).
                if prep.selection.record_paths {
                    trace_tree::<L, true>(&tree, sc, &mut stack, &rays, &mut acc, 0);
                } else {
                    trace_tree::<L, false>(&tree, sc, &mut stack, &rays, &mut acc, 0);
                }
                for (lane, &px) in pixel[..c].iter().enumerate() {
                    sc.accum[px as usize] += Vec3::new(acc[0][lane], acc[1][lane], acc[2][lane]);
                }
            }
        }
    }
    drain_deferred::<L>(prep, sc, max_level);
    sc.background += sc.any_hit.iter().filter(|h| !**h).count() as u64;
}

/// Child packets with at most a quarter of their lanes live are not traced depth first: their
/// rays are handed to the tile's level-order batches (`defer`), which compact them. Deep
/// glass trees branch into many such packets, each of which would cost a whole packet's work
/// here: the seed room at depth 64 took 6.2x level order's time without this, 1.03x with it
/// (PERF.md; 2 and 4 of 32 lanes measured slower there, and every share cost the seed room's
/// depth 15 about the same 3-5 %).
const SPARSE_SHARE: u32 = 4;

/// Hands lane `lane` of a child packet of recursion `level` (origin and direction rows `o`,
/// `d`) to level order: appended to `sc.pending[level]`.
fn defer(
    sc: &mut Scratch,
    level: usize,
    (o, d): (&[[f32; MAX_LANES]], &[[f32; MAX_LANES]]),
    lane: usize,
    info: RayInfo,
) {
    while sc.pending.len() <= level {
        sc.pending.push(Default::default());
        sc.done.push(0);
    }
    if sc.deferred.len() < sc.pending.len() {
        sc.deferred.resize(sc.pending.len(), 0);
    }
    let n = sc.deferred[level];
    let batch = &mut sc.pending[level];
    if batch.info.len() <= n || batch.rays.slices().room() <= n {
        // Grows the arrays, keeping what they hold (`reset` only resizes them).
        batch.reset(2 * n + 256, MAX_LANES);
    }
    let at = |r: &[[f32; MAX_LANES]]| Vec3::new(r[0][lane], r[1][lane], r[2][lane]);
    batch.rays.slices().set(n, at(o), at(d), f32::INFINITY);
    batch.info[n] = info;
    sc.deferred[level] = n + 1;
}

/// Traces the rays [`defer`] handed to level order, level by level from the deepest.
fn drain_deferred<L: Lanes>(prep: &Prepared, sc: &mut Scratch, max_level: u32) {
    let Some(deepest) = sc.deferred.iter().rposition(|&n| n > 0) else {
        return;
    };
    for level in 0..sc.pending.len() {
        let n = sc.deferred.get(level).copied().unwrap_or(0);
        sc.pending[level].finish(n, L::N);
        sc.done[level] = 0;
    }
    sc.deferred.fill(0);
    super::run_levels::<L>(prep, sc, max_level, deepest);
}

/// What a camera packet's whole tree shares: the scene, its lanes' pixels, the depth.
struct Tree<'a, 'p, L: Lanes> {
    prep: &'a Prepared<'p>,
    pixel: &'a [u32; MAX_LANES],
    max_level: u32,
    /// The point lights in lanes, made once per tile.
    lights: &'a [LightConsts<L>],
}

/// What a packet's hits give its shading, lane by lane, as the gather pass makes them.
struct HitRows {
    /// Normal (stored normals) 0-2, Kd 3-5, Ks 6-8, Ns 9; zero where nothing is shaded.
    g: [[f32; MAX_LANES]; 10],
    /// A large scene's edges e1 (0-2) and e2 (3-5), whose cross product is the normal.
    ge: [[f32; MAX_LANES]; 6],
    /// What each lane's hit adds at once, times its weight (the background, a constant
    /// colour, or the surface's own term `at_hit`); zero where no ray.
    emit: [[f32; MAX_LANES]; 3],
    /// The shaded lanes' materials.
    material: [u32; MAX_LANES],
    /// Lanes on a mirror or glass.
    reflecting: u32,
    /// The material every lane hit, if they all hit one (not a constant colour).
    one: Option<u32>,
}

/// [`HitRows`] of the lanes of `live`, whose nearest triangles are `ids` (leaf order) and
/// pixels `pixel`, at recursion `level`; the tile's path signatures (`RECORD`) and level-0
/// hit flags are updated on the way.
#[inline(always)]
fn hit_rows<L: Lanes, const RECORD: bool>(
    prep: &Prepared,
    ids: &[u32; MAX_LANES],
    live: u32,
    pixel: &[u32; MAX_LANES],
    level: u32,
    (path_sig, any_hit): (&mut [u64], &mut [bool]),
) -> HitRows {
    let tris = &prep.accel.tris;
    let record = RECORD;
    let background = prep.scene.settings.background;
    let edge_normals = !tris.stores_normals();
    let mut g = [[0.0f32; MAX_LANES]; 10];
    let mut ge = [[0.0f32; MAX_LANES]; 6];
    let mut material = [0u32; MAX_LANES];
    let mut emit = [[0.0f32; MAX_LANES]; 3];
    let mut reflecting = 0u32;
    let live_lanes = L::from_bitmask(live);
    // A packet whose rays all hit one material (not a constant colour) takes its rows for
    // every lane at once, and if they all hit one triangle (most of the seed room's packets:
    // its walls are a few large triangles), that triangle's too.
    let first = ids[live.trailing_zeros() as usize];
    let one_hit = one_material(prep, &ids[..L::N], live);
    let one = one_hit.map(|(mi, _)| mi);
    // Otherwise each lane on its own (the loop after this).
    let mut b = if one.is_some() { 0 } else { live };
    if let Some((mi, one_triangle)) = one_hit {
        let m = &prep.materials[mi as usize];
        let zero = L::splat(0.0);
        let fill =
            |row: &mut [f32; MAX_LANES], x: f32| live_lanes.select(L::splat(x), zero).store(row);
        for k in 0..3 {
            fill(&mut emit[k], m.at_hit[k]);
            fill(&mut g[3 + k], m.kd_light[k]);
            fill(&mut g[6 + k], m.ks_light[k]);
            if one_triangle && edge_normals {
                fill(&mut ge[k], tris.geom[first as usize].e1[k]);
                fill(&mut ge[3 + k], tris.geom[first as usize].e2[k]);
            } else if one_triangle {
                fill(&mut g[k], tris.normal[k][first as usize]);
            }
        }
        fill(&mut g[9], m.ns);
        material = [mi; MAX_LANES];
        if m.kind.reflects() {
            reflecting = live;
        }
        let mut b = if record || level == 0 || !one_triangle {
            live
        } else {
            0
        };
        while b != 0 {
            let lane = b.trailing_zeros() as usize;
            b &= b - 1;
            let (px, t) = (pixel[lane] as usize, ids[lane] as usize);
            if !one_triangle {
                geometry_rows((tris, edge_normals), t, lane, &mut g, &mut ge);
            }
            if record {
                path_sig[px] = path_sig[px].wrapping_add(path::hit(level, tris.source[t] as u64));
            }
            if level == 0 {
                any_hit[px] = true;
            }
        }
    }
    let mut set_emit = |lane: usize, e: Vec3| {
        for k in 0..3 {
            emit[k][lane] = e[k];
        }
    };
    while b != 0 {
        let lane = b.trailing_zeros() as usize;
        b &= b - 1;
        let px = pixel[lane] as usize;
        let tri = ids[lane];
        if record {
            let id = if tri == NO_HIT {
                path::MISS
            } else {
                tris.source[tri as usize] as u64
            };
            path_sig[px] = path_sig[px].wrapping_add(path::hit(level, id));
        }
        if level == 0 {
            any_hit[px] |= tri != NO_HIT;
        }
        if tri == NO_HIT {
            set_emit(lane, background);
            continue;
        }
        let t = tri as usize;
        let m = &prep.materials[tris.material[t] as usize];
        if m.kind == MaterialKind::Constant {
            set_emit(lane, m.kd);
            continue;
        }
        set_emit(lane, m.at_hit);
        material[lane] = tris.material[t];
        reflecting |= (m.kind.reflects() as u32) << lane;
        geometry_rows((tris, edge_normals), t, lane, &mut g, &mut ge);
        for k in 0..3 {
            g[3 + k][lane] = m.kd_light[k];
            g[6 + k][lane] = m.ks_light[k];
        }
        g[9][lane] = m.ns;
    }
    HitRows {
        g,
        ge,
        emit,
        material,
        reflecting,
        one,
    }
}

/// Traces one packet (of recursion `level`) to its nearest hits and shades them into its
/// camera packet's lane sums `acc`, then its reflected and refracted packets, recursively
/// (each built on this call's stack: passing them back measured slower, the copies showing in
/// the profile).
#[inline(never)]
fn trace_tree<L: Lanes, const RECORD: bool>(
    tree: &Tree<L>,
    sc: &mut Scratch,
    stack: &mut ArrayStack,
    rays: &Rays<L>,
    acc: &mut [[f32; MAX_LANES]; 3],
    level: u32,
) {
    let spawn = level < tree.max_level;
    // Held at once: this packet and its parents' two children each, at most.
    sc.peak_held = sc.peak_held.max((2 * level as usize + 1) * L::N);
    let (prep, pixel) = (tree.prep, tree.pixel);
    let live = rays.live;
    // Lanes that are no ray are traced with a negative range: they enter no box.
    let t_max = L::from_bitmask(live).select(L::splat(f32::INFINITY), L::splat(-1.0));
    let packet = Packet::from_lanes(rays.o, rays.d, t_max, L::N);
    let (t_hit, id) = closest_packet(&prep.accel, &packet, t_max, stack);
    let mut ids = [NO_HIT; MAX_LANES];
    id.store_bits(&mut ids[..L::N]);
    // Per lane, as the gather pass.
    let HitRows {
        g,
        ge,
        emit,
        material,
        reflecting,
        one,
    } = hit_rows::<L, RECORD>(
        prep,
        &ids,
        live,
        pixel,
        level,
        (&mut sc.path, &mut sc.any_hit),
    );
    let tris = &prep.accel.tris;
    let edge_normals = !tris.stores_normals();
    let live_lanes = L::from_bitmask(live);
    let mut shadow_rays = 0u64;
    // The tile's arrays bound once: through `sc`, every store made the compiler reload them.
    let path_sig = &mut sc.path[..];
    let record = RECORD;
    let n = if edge_normals {
        edge_normal_lanes::<L>(&ge)
    } else {
        arr3(|k| L::load(&g[k]))
    };
    let d = rays.d;
    let HitLanes {
        p,
        n,
        entering,
        offset,
    } = hit_lanes(rays.o, d, t_hit, n);
    // The lanes' sums in registers until the children are traced: the same additions in
    // the same order as into the tile's accumulators, without a store per lane and term.
    let mut sum = arr3(|k| {
        let a = L::load(&acc[k]);
        live_lanes.select(a + L::load(&rays.w[k]) * L::load(&emit[k]), a)
    });
    // The ray weights of every lane: Kd and Ks are zero where nothing is shaded.
    let w = arr3(|k| L::load(&rays.w[k]));
    let w_kd = arr3(|k| w[k] * L::load(&g[3 + k]));
    let w_ks = arr3(|k| w[k] * L::load(&g[6 + k]));
    for (li, light) in prep.scene.lights.iter().enumerate() {
        let surface = LaneSurface {
            p,
            n,
            w_ks,
            w_kd: || w_kd,
            d: || d,
            ns: || L::load(&g[9]),
        };
        let so = || arr3(|k| n[k].mul_add(offset, p[k]));
        let Some(lit) = light_lanes(&tree.lights[li], surface, so) else {
            continue;
        };
        let facing = lit.facing.bitmask();
        shadow_rays += facing.count_ones() as u64;
        let blocked = prep.shadow_accel[li].trace_packet::<L>(
            &prep.accel,
            light.position,
            lit.dir,
            lit.t_min,
            lit.t_max,
            facing,
            stack,
        );
        if record {
            let mut b = facing;
            while b != 0 {
                let lane = b.trailing_zeros() as usize;
                b &= b - 1;
                let px = pixel[lane] as usize;
                let is_blocked = blocked >> lane & 1 != 0;
                path_sig[px] = path_sig[px].wrapping_add(path::shadow(level, li, is_blocked));
            }
        }
        let lit_lanes = L::from_bitmask(facing & !blocked);
        for (s, term) in sum.iter_mut().zip(lit.term) {
            *s = lit_lanes.select(*s + term, *s);
        }
    }
    for (row, s) in acc.iter_mut().zip(sum) {
        s.store(row);
    }
    sc.rays.shadow += shadow_rays;
    if !spawn || reflecting == 0 {
        return;
    }
    // Children, as the flat spawn pass.
    let mut rows = [[0.0; MAX_LANES]; 9];
    let mut split = [[0.0; MAX_LANES]; 4];
    mirror_rows(p, n, d, offset, &mut rows);
    let entering = entering.bitmask();
    let materials = &prep.materials[..];
    let material_of = |lane: usize| &materials[material[lane] as usize];
    let kids = child_lanes(
        (d, n),
        reflecting,
        material_of,
        one.map(|mi| &materials[mi as usize]),
        entering,
        w,
        prep.options.min_weight,
        &mut split,
    );
    let (mut reflected, mut refracted) = (Rays::<L>::none(), Rays::<L>::none());
    (reflected.live, refracted.live) = (kids.reflected, kids.refracted);
    for k in 0..3 {
        kids.reflected_w[k].store(&mut reflected.w[k]);
        kids.refracted_w[k].store(&mut refracted.w[k]);
    }
    let row = |r: &[[f32; MAX_LANES]]| arr3(|a| L::load(&r[a]));
    let children = [
        (&mut reflected, (&rows[3..6], &rows[0..3])),
        (&mut refracted, (&rows[6..9], &split[1..4])),
    ];
    for (i, (child, (o, d))) in children.into_iter().enumerate() {
        let count = child.live.count_ones();
        if count == 0 {
            continue;
        }
        if i == 0 {
            sc.rays.reflection += count as u64;
        } else {
            sc.rays.refraction += count as u64;
        }
        if count <= L::N as u32 / SPARSE_SHARE {
            let mut b = child.live;
            while b != 0 {
                let lane = b.trailing_zeros() as usize;
                b &= b - 1;
                let info = RayInfo {
                    pixel: pixel[lane],
                    weight: child.weight(lane),
                };
                defer(sc, level as usize + 1, (o, d), lane, info);
            }
            // At most a level's chunk held, as level order holds (`LEVEL_RAYS`): past it the
            // deferred rays are traced now (nothing of the recursion lives in those batches).
            if sc.deferred[level as usize + 1] >= super::LEVEL_RAYS {
                drain_deferred::<L>(prep, sc, tree.max_level);
            }
            continue;
        }
        (child.o, child.d) = (row(o), row(d));
        trace_tree::<L, RECORD>(tree, sc, stack, child, acc, level + 1);
    }
}
