//! Shading a level in bulk: [`gather_surfaces`] turns hits into surface records (scalar
//! gather of triangle and material, a packet's rows at once where it hit one material,
//! geometry in SIMD) and adds the background, constant, emitted and ambient terms;
//! [`light_surfaces`] builds one shadow batch per point light, traces it from the light and
//! adds the Phong terms of the unblocked surfaces.

use glam::Vec3;

use super::batches::{NO_MATERIAL, Scratch, SurfaceInfo, SurfaceSoa};
use super::prepare::Prepared;
use super::sampled::EMITTER_HIT;
use crate::accel::lanes::{MAX_LANES, answer_bits, arr3};
use crate::accel::{LaneMask, Lanes, NO_HIT, TriangleSoa};
use crate::render::offset::offset_distance_lanes;
use crate::render::path;
use crate::scene::MaterialKind;
use crate::scene::texture::TextureMap;

/// Adds the background, constant colours and ambient terms of the current batch's rays, and
/// fills `sc.surfaces` (one per ray), `L` rays at a time: a scalar gather of each lane's
/// triangle and material, then the geometry in SIMD.
#[inline]
pub(super) fn gather_surfaces<L: Lanes>(prep: &Prepared, sc: &mut Scratch, level: u32) {
    match (prep.smooth, prep.textured) {
        (false, false) => gather_surfaces_as::<L, false, false>(prep, sc, level),
        (true, false) => gather_surfaces_as::<L, true, false>(prep, sc, level),
        (false, true) => gather_surfaces_as::<L, false, true>(prep, sc, level),
        (true, true) => gather_surfaces_as::<L, true, true>(prep, sc, level),
    }
}

/// Rows of the per-lane triangle attributes `gather_surfaces` collects (`SMOOTH` or
/// `TEXTURED` scenes): the triangle (v0, e1, e2), its corner normals, a flag for normals, a
/// flag for colour textures, its corners' (u, v).
const ATTR_V0: usize = 0;
const ATTR_NORMALS: usize = 9;
const ATTR_HAS_NORMALS: usize = 18;
const ATTR_TEXTURED: usize = 19;
const ATTR_UV: usize = 20;
const ATTR_ROWS: usize = 26;

/// [`gather_surfaces`] compiled for scenes with shading normals (`SMOOTH`) or not, with colour
/// textures (`TEXTURED`) or not: scenes with neither run the code they ran before either
/// existed (measured 5 % faster on the seed room than one version testing flags).
#[inline(never)]
// The lane index addresses a dozen per-lane arrays at once; an iterator would hide that.
#[allow(clippy::needless_range_loop)]
fn gather_surfaces_as<L: Lanes, const SMOOTH: bool, const TEXTURED: bool>(
    prep: &Prepared,
    sc: &mut Scratch,
    level: u32,
) {
    let tris = &prep.accel.tris;
    let background = prep.scene.settings.background;
    let record = prep.selection.record_paths;
    let batch = &sc.current;
    let count = batch.len();
    let sf = &mut sc.surfaces;
    let accum = &mut sc.accum[..];
    let smooth = SMOOTH;
    sf.reset(count, L::N, smooth, TEXTURED);
    // Every array bound once (reached through the structs, each store made the compiler
    // reload the other arrays' pointers), the SIMD ones as blocks of one packet cut to the
    // batch's packets (one bounds check each, dropped by the loop's range: `Lanes::blocks`).
    let padded = count.next_multiple_of(L::N);
    let (out_p, out_n) = (
        blocks_each_mut::<L, _>(&mut sf.p, padded),
        blocks_each_mut::<L, _>(&mut sf.n, padded),
    );
    let out_d = blocks_each_mut::<L, _>(&mut sf.d, padded);
    // Smooth and textured scenes only: the arrays are sized for them only.
    let extra = |on: bool| if on { padded } else { 0 };
    let out_ng = blocks_each_mut::<L, _>(&mut sf.ng, extra(smooth));
    let out_shadow_p = blocks_each_mut::<L, _>(&mut sf.shadow_p, extra(smooth));
    let (corner_normals, corner_uvs) = (&prep.scene.normals[..], &prep.scene.uvs[..]);
    let mut out_tint = blocks_each_mut::<L, _>(&mut sf.tint, extra(TEXTURED));
    // Smooth and textured scenes, per lane: the `ATTR_` rows.
    let mut gs = [[0.0f32; MAX_LANES]; ATTR_ROWS];
    // Textured scenes, per lane: the Kd, Ks and Ka texels (1 where untextured), and the
    // material of the textured lanes (constant ones included, which have no surface).
    let mut gt = [[1.0f32; MAX_LANES]; 9];
    let mut lane_material = [NO_MATERIAL; MAX_LANES];
    let (out_kd, out_ks) = (
        blocks_each_mut::<L, _>(&mut sf.w_kd, padded),
        blocks_each_mut::<L, _>(&mut sf.w_ks, padded),
    );
    let (out_offset, out_ns) = (
        L::blocks_mut(&mut sf.offset[..padded]),
        L::blocks_mut(&mut sf.ns[..padded]),
    );
    // The per-ray arrays cut to the batch's length, one value: a lane's reads and writes
    // then make one bounds check between them.
    let out_info = &mut sf.info[..count];
    let out_reflecting = &mut sf.reflecting[..];
    let out_entering = &mut sf.entering[..];
    let (in_info, hit_tri) = (&batch.info[..count], &sc.hits.tri[..count]);
    let hit_t = L::blocks(&sc.hits.t[..padded]);
    let in_o = arr3(|k| L::blocks(&batch.rays.o[k][..padded]));
    let in_d = arr3(|k| L::blocks(&batch.rays.d[k][..padded]));
    // Large scenes store no normals (`TriangleSoa::normal`): per lane the triangle's edges
    // e1, e2 (zero where no surface is shaded), whose normal is computed a packet at a time.
    let edge_normals = !tris.stores_normals();
    // The per-triangle arrays cut to the triangle count (the normals to theirs, none in
    // large scenes), so a hit's lookups share their bounds checks.
    let ntri = tris.len();
    let (tri_material, tri_source) = (&tris.material[..ntri], &tris.source[..ntri]);
    let tri_geom = &tris.geom[..ntri];
    let nn = if edge_normals { 0 } else { ntri };
    let tri_normal = [
        &tris.normal[0][..nn],
        &tris.normal[1][..nn],
        &tris.normal[2][..nn],
    ];
    let path_sig = &mut sc.path[..];
    let zero = L::splat(0.0);
    // Per lane: normal (3), Kd (3), Ks highlight (3), Ns, weight (3); zero where no surface
    // is shaded. Every lane's values are written (not the rows cleared per packet: LLVM
    // merged the clears into a memset call of the 13 rows, 11 % of this pass).
    let mut g = [[0.0f32; MAX_LANES]; 13];
    let mut ge = [[0.0f32; MAX_LANES]; 6];
    for c in 0..padded / L::N {
        let start = c * L::N;
        let lanes = (count - start).min(L::N);
        if lanes < L::N {
            // The batch's last packet: no surface past its end.
            for row in g.iter_mut().chain(ge.iter_mut()) {
                row[lanes..L::N].fill(0.0);
            }
        }
        let mut reflecting = 0u32;
        if SMOOTH || TEXTURED {
            gs[ATTR_HAS_NORMALS][..L::N].fill(0.0);
            gs[ATTR_TEXTURED][..L::N].fill(0.0);
        }
        // A flat scene's packet whose rays all hit one material (not a constant colour)
        // takes its material rows at once, and its triangle's too when they all hit one (the
        // seed room's walls): the same values and the same per-pixel additions as the lane
        // loop below, which takes every other packet.
        let one = if SMOOTH || TEXTURED {
            None
        } else {
            one_material(
                prep,
                &hit_tri[start..start + lanes],
                u32::MAX >> (32 - lanes),
            )
        };
        if let Some((mi, one_triangle)) = one {
            let m = &prep.materials[mi as usize];
            let first = hit_tri[start] as usize;
            for k in 0..3 {
                g[3 + k][..lanes].fill(m.kd_light[k]);
                g[6 + k][..lanes].fill(m.ks_light[k]);
                if one_triangle && edge_normals {
                    ge[k][..lanes].fill(tri_geom[first].e1[k]);
                    ge[3 + k][..lanes].fill(tri_geom[first].e2[k]);
                } else if one_triangle {
                    g[k][..lanes].fill(tri_normal[k][first]);
                }
            }
            g[9][..lanes].fill(m.ns);
            if m.kind.reflects() {
                reflecting = u32::MAX >> (32 - lanes);
            }
            for lane in 0..lanes {
                let i = start + lane;
                let info = in_info[i];
                let (px, w) = (info.pixel as usize, info.weight);
                let t = hit_tri[i] as usize;
                if record {
                    path_sig[px] =
                        path_sig[px].wrapping_add(path::hit(level, tri_source[t] as u64));
                }
                accum[px] += w * m.at_hit;
                if !one_triangle {
                    geometry_rows((tris, edge_normals), t, lane, &mut g, &mut ge);
                }
                for k in 0..3 {
                    g[10 + k][lane] = w[k];
                }
                out_info[i] = SurfaceInfo {
                    pixel: info.pixel,
                    material: mi,
                    weight: w,
                };
            }
        }
        let per_lane = if one.is_some() { 0 } else { lanes };
        for lane in 0..per_lane {
            let i = start + lane;
            let info = in_info[i];
            let (px, w) = (info.pixel as usize, info.weight);
            let tri = hit_tri[i];
            if record {
                let id = match tri {
                    NO_HIT => path::MISS,
                    EMITTER_HIT => path::EMITTER,
                    _ => tri_source[tri as usize] as u64,
                };
                path_sig[px] = path_sig[px].wrapping_add(path::hit(level, id));
            }
            let mut material = NO_MATERIAL;
            let mut shaded = false;
            if tri == NO_HIT {
                accum[px] += w * background;
            } else if tri != EMITTER_HIT {
                let t = tri as usize;
                let m = &prep.materials[tri_material[t] as usize];
                let source = tri_source[t] as usize;
                // A textured surface's colour waits for its texels (a constant one's all of
                // it, another's ambient term).
                let textured = TEXTURED && m.colour_maps && !corner_uvs[source][0].x.is_nan();
                let normals = SMOOTH
                    && m.kind != MaterialKind::Constant
                    && !crate::scene::normals::is_flat(&corner_normals[source]);
                if textured || normals {
                    let geom = &tri_geom[t];
                    for k in 0..3 {
                        gs[ATTR_V0 + k][lane] = geom.v0[k];
                        gs[ATTR_V0 + 3 + k][lane] = geom.e1[k];
                        gs[ATTR_V0 + 6 + k][lane] = geom.e2[k];
                    }
                }
                if textured {
                    lane_material[lane] = tri_material[t];
                    for (c, uv) in corner_uvs[source].iter().enumerate() {
                        gs[ATTR_UV + 2 * c][lane] = uv.x;
                        gs[ATTR_UV + 2 * c + 1][lane] = uv.y;
                    }
                    gs[ATTR_TEXTURED][lane] = 1.0;
                }
                if normals {
                    for (c, corner) in corner_normals[source].iter().enumerate() {
                        for k in 0..3 {
                            gs[ATTR_NORMALS + 3 * c + k][lane] = corner[k];
                        }
                    }
                    gs[ATTR_HAS_NORMALS][lane] = 1.0;
                }
                if m.kind == MaterialKind::Constant {
                    if !textured {
                        accum[px] += w * m.kd;
                    }
                } else {
                    accum[px] += w * if textured { m.ke } else { m.at_hit };
                    material = tri_material[t];
                    reflecting |= (m.kind.reflects() as u32) << lane;
                    geometry_rows((tris, edge_normals), t, lane, &mut g, &mut ge);
                    for k in 0..3 {
                        g[3 + k][lane] = m.kd_light[k];
                        g[6 + k][lane] = m.ks_light[k];
                        g[10 + k][lane] = w[k];
                    }
                    g[9][lane] = m.ns;
                    shaded = true;
                }
            }
            if !shaded {
                for row in g.iter_mut() {
                    row[lane] = 0.0;
                }
                if edge_normals {
                    for row in ge.iter_mut() {
                        row[lane] = 0.0;
                    }
                }
            }
            out_info[i] = SurfaceInfo {
                pixel: info.pixel,
                material,
                weight: w,
            };
        }
        out_reflecting[c] = reflecting;
        let o = arr3(|k| L::load_block(&in_o[k][c]));
        let d = arr3(|k| L::load_block(&in_d[k][c]));
        let n = if edge_normals {
            edge_normal_lanes::<L>(&ge)
        } else {
            arr3(|k| L::load(&g[k]))
        };
        let HitLanes {
            p,
            n: nf,
            entering,
            offset,
        } = hit_lanes(o, d, L::load_block(&hit_t[c]), n);
        // Barycentrics of the hits that need them (smooth or textured triangles).
        let half = L::splat(0.5);
        let has_normals = L::load(&gs[ATTR_HAS_NORMALS]).gt(half);
        let textured = L::load(&gs[ATTR_TEXTURED]).gt(half);
        let b = if (SMOOTH && has_normals.any()) || (TEXTURED && textured.any()) {
            barycentric_lanes::<L>(&gs, o, d, has_normals | textured)
        } else {
            [zero; 3]
        };
        if TEXTURED {
            for row in gt.iter_mut() {
                row[..L::N].fill(1.0);
            }
            if textured.any() {
                texture_lanes::<L>(prep, &gs, b, textured, lanes, &lane_material, &mut gt);
                for lane in 0..lanes {
                    for k in 0..3 {
                        g[3 + k][lane] *= gt[k][lane];
                        g[6 + k][lane] *= gt[3 + k][lane];
                    }
                    if gs[ATTR_TEXTURED][lane] < 0.5 {
                        continue;
                    }
                    let info = out_info[start + lane];
                    let m = &prep.materials[lane_material[lane] as usize];
                    let texel = |r: usize| Vec3::new(gt[r][lane], gt[r + 1][lane], gt[r + 2][lane]);
                    let px = info.pixel as usize;
                    if m.kind == MaterialKind::Constant {
                        accum[px] += info.weight * m.kd * texel(0);
                    } else if !prep.occlusion {
                        accum[px] += info.weight * m.ambient * texel(6);
                    }
                }
            }
            for (row, out) in gt.iter().zip(out_tint.iter_mut()) {
                L::load(row).store_block(&mut out[c]);
            }
        }
        let ns = if smooth {
            let (ns, shadow_p) = smooth_lanes::<L>(&gs, b, p, nf);
            for k in 0..3 {
                nf[k].store_block(&mut out_ng[k][c]);
                shadow_p[k].store_block(&mut out_shadow_p[k][c]);
            }
            ns
        } else {
            nf
        };
        for k in 0..3 {
            let w = L::load(&g[10 + k]);
            p[k].store_block(&mut out_p[k][c]);
            ns[k].store_block(&mut out_n[k][c]);
            d[k].store_block(&mut out_d[k][c]);
            (w * L::load(&g[3 + k])).store_block(&mut out_kd[k][c]);
            (w * L::load(&g[6 + k])).store_block(&mut out_ks[k][c]);
        }
        offset.store_block(&mut out_offset[c]);
        L::load(&g[9]).store_block(&mut out_ns[c]);
        out_entering[c] = entering.bitmask() & (u32::MAX >> (32 - lanes));
    }
    if prep.fresnel_diffuse {
        fresnel_diffuse_shares(prep, sf, count, smooth);
    }
}

/// The material every ray of `live` hit (`ids`: each lane's triangle, leaf order; at most
/// 32 lanes), and whether they all hit one triangle; `None` if some ray hit nothing, an
/// emitter, a constant colour or another material. The gather and the depth-first hit rows
/// both ask it.
#[inline(always)]
pub(super) fn one_material(prep: &Prepared, ids: &[u32], live: u32) -> Option<(u32, bool)> {
    if live == 0 {
        return None;
    }
    let tris = &prep.accel.tris;
    let first = ids[live.trailing_zeros() as usize];
    // NO_HIT and EMITTER_HIT, the two largest ids, are no triangle.
    if first >= EMITTER_HIT {
        return None;
    }
    let mi = tris.material[first as usize];
    if prep.materials[mi as usize].kind == MaterialKind::Constant {
        return None;
    }
    // The lanes on the first one's triangle, without a branch per lane; only the others'
    // materials are read.
    let mut same = 0u32;
    for (lane, &t) in ids.iter().enumerate() {
        same |= ((t == first) as u32) << lane;
    }
    let mut b = live & !same;
    let one_triangle = b == 0;
    while b != 0 {
        let t = ids[b.trailing_zeros() as usize];
        b &= b - 1;
        if t >= EMITTER_HIT || tris.material[t as usize] != mi {
            return None;
        }
    }
    Some((mi, one_triangle))
}

/// Lane `lane`'s geometry rows for triangle `t` (leaf order): with `edge_normals` (a large
/// scene, which stores no normals) its edges into `ge`, else its stored normal into the first
/// three rows of `g`.
#[inline(always)]
pub(super) fn geometry_rows(
    (tris, edge_normals): (&TriangleSoa, bool),
    t: usize,
    lane: usize,
    g: &mut [[f32; MAX_LANES]],
    ge: &mut [[f32; MAX_LANES]; 6],
) {
    if edge_normals {
        let geom = &tris.geom[t];
        for k in 0..3 {
            ge[k][lane] = geom.e1[k];
            ge[3 + k][lane] = geom.e2[k];
        }
    } else {
        for (row, normal) in g.iter_mut().zip(&tris.normal) {
            row[lane] = normal[t];
        }
    }
}

/// Per lane, `TriangleSoa::normal` of a large scene's triangle from its edges (rows e1 x, y,
/// z, e2 x, y, z): glam's `e1.cross(e2).normalize_or_zero()` by the same operations in the
/// same order (products and sums, no fused multiply-add), so every lane's bits are the
/// scalar ones; zero edges (lanes without a surface) give a zero normal, as there.
#[inline(always)]
pub(super) fn edge_normal_lanes<L: Lanes>(ge: &[[f32; MAX_LANES]; 6]) -> [L; 3] {
    let a = arr3(|k| L::load(&ge[k]));
    let b = arr3(|k| L::load(&ge[3 + k]));
    let c = [
        a[1] * b[2] - b[1] * a[2],
        a[2] * b[0] - b[2] * a[0],
        a[0] * b[1] - b[0] * a[1],
    ];
    let length = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let rcp = L::splat(1.0) / length;
    let usable = rcp.lt(L::splat(f32::INFINITY)) & rcp.gt(L::splat(0.0));
    arr3(|k| usable.select(c[k] * rcp, L::splat(0.0)))
}

/// Physical mode: the diffuse weight of each surface whose material loses to its Fresnel
/// reflection the share the specular layer takes (`ShadeMaterial::diffuse_share`).
fn fresnel_diffuse_shares(prep: &Prepared, sf: &mut SurfaceSoa, count: usize, smooth: bool) {
    for i in 0..count {
        let info = sf.info[i];
        if info.material == NO_MATERIAL {
            continue;
        }
        let m = &prep.materials[info.material as usize];
        if m.fresnel_diffuse {
            let at = |a: &[Vec<f32>; 3]| Vec3::new(a[0][i], a[1][i], a[2][i]);
            let ng = if smooth { at(&sf.ng) } else { at(&sf.n) };
            let keep = m.diffuse_share(at(&sf.d), at(&sf.n), ng, sf.entering(i));
            for k in 0..3 {
                sf.w_kd[k][i] *= keep;
            }
        }
    }
}

/// The barycentric coordinates (weights of v0, v1, v2) of the lanes' hits on their triangles
/// (`gs` rows `ATTR_V0..`), recomputed from the rays `o`, `d` by Möller–Trumbore; zero in
/// lanes outside `mask`.
#[inline(always)]
fn barycentric_lanes<L: Lanes>(
    gs: &[[f32; MAX_LANES]; ATTR_ROWS],
    o: [L; 3],
    d: [L; 3],
    mask: L::Mask,
) -> [L; 3] {
    let row = |r: usize| arr3(|k| L::load(&gs[r + k]));
    let (v0, e1, e2) = (row(ATTR_V0), row(ATTR_V0 + 3), row(ATTR_V0 + 6));
    let s = arr3(|k| o[k] - v0[k]);
    let pvec = cross(d, e2);
    let det = dot(e1, pvec);
    let one = L::splat(1.0);
    let inv = mask.select(one / det, L::splat(0.0));
    let u = dot(s, pvec) * inv;
    let q = cross(s, e1);
    let v = dot(d, q) * inv;
    [mask.select(one - u - v, L::splat(0.0)), u, v]
}

#[inline(always)]
fn dot<L: Lanes>(a: [L; 3], b: [L; 3]) -> L {
    a[0].mul_add(b[0], a[1].mul_add(b[1], a[2] * b[2]))
}

#[inline(always)]
fn cross<L: Lanes>(a: [L; 3], b: [L; 3]) -> [L; 3] {
    [
        a[1].mul_sub(b[2], a[2] * b[1]),
        a[2].mul_sub(b[0], a[0] * b[2]),
        a[0].mul_sub(b[1], a[1] * b[0]),
    ]
}

/// The texels of the `textured` lanes' colour maps into `gt` (rows: Kd, Ks, Ka texels, each
/// RGB; Ka's from `map_Ka`, else `map_Kd`): the texture coordinates interpolated at the
/// barycentrics `b` in SIMD, then each lane's maps looked up (`Texture::sample_f32`, bilinear,
/// four texel fetches a map: gathers from memory, one lane at a time).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn texture_lanes<L: Lanes>(
    prep: &Prepared,
    gs: &[[f32; MAX_LANES]; ATTR_ROWS],
    b: [L; 3],
    textured: L::Mask,
    lanes: usize,
    lane_material: &[u32; MAX_LANES],
    gt: &mut [[f32; MAX_LANES]; 9],
) {
    let row = |r: usize| L::load(&gs[r]);
    let u = b[0].mul_add(
        row(ATTR_UV),
        b[1].mul_add(row(ATTR_UV + 2), b[2] * row(ATTR_UV + 4)),
    );
    let v = b[0].mul_add(
        row(ATTR_UV + 1),
        b[1].mul_add(row(ATTR_UV + 3), b[2] * row(ATTR_UV + 5)),
    );
    let (mut us, mut vs) = ([0.0f32; MAX_LANES], [0.0f32; MAX_LANES]);
    u.store(&mut us);
    v.store(&mut vs);
    let textures = &prep.scene.textures;
    let mut bits = textured.bitmask();
    while bits != 0 {
        let lane = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        if lane >= lanes {
            break;
        }
        let maps = prep.materials[lane_material[lane] as usize].maps;
        let mut texel = |map: Option<TextureMap>, row: usize| {
            if let Some(map) = map {
                let (u, v) = map.at_f32(us[lane], vs[lane]);
                let c = textures[map.texture as usize].sample_f32(u, v);
                for k in 0..3 {
                    gt[row + k][lane] = c[k];
                }
            }
        };
        texel(maps.kd, 0);
        texel(maps.ks, 3);
        let ka = maps.ka.or(maps.kd);
        if ka.is_some() && ka == maps.kd {
            // Ka's map is Kd's (absent, or the same file and options, as in most MTLs).
            for k in 0..3 {
                gt[6 + k][lane] = gt[k][lane];
            }
        } else {
            texel(ka, 6);
        }
    }
}

/// Smooth shading of `L` hits at once (the packet form of the reference's
/// `Triangle::shading_at`): from the lanes' corner normals in `gs` (lane flag
/// `ATTR_HAS_NORMALS`), the hits' barycentrics `b`, points `p` and geometric normals `ng`
/// facing the rays, the shading normal (the corner normals interpolated, normalised and
/// turned to `ng`'s side) and the shadow rays' start (`p` moved out of the facet, Hanika's
/// terminator fix). Lanes without normals keep `ng` and `p`.
#[inline(always)]
fn smooth_lanes<L: Lanes>(
    gs: &[[f32; MAX_LANES]; ATTR_ROWS],
    b: [L; 3],
    p: [L; 3],
    ng: [L; 3],
) -> ([L; 3], [L; 3]) {
    let has = L::load(&gs[ATTR_HAS_NORMALS]).gt(L::splat(0.5));
    if !has.any() {
        return (ng, p);
    }
    let row = |r: usize| arr3(|k| L::load(&gs[r + k]));
    let (v0, e1, e2) = (row(ATTR_V0), row(ATTR_V0 + 3), row(ATTR_V0 + 6));
    let corner = [
        row(ATTR_NORMALS),
        row(ATTR_NORMALS + 3),
        row(ATTR_NORMALS + 6),
    ];
    let one = L::splat(1.0);
    let sum = arr3(|k| {
        b[0].mul_add(
            corner[0][k],
            b[1].mul_add(corner[1][k], b[2] * corner[2][k]),
        )
    });
    let side = dot(sum, ng).lt(L::splat(0.0)).select(-one, one);
    let len = dot(sum, sum).sqrt();
    let ok = has & len.gt(L::splat(0.0));
    let scale = side / len;
    let ns = arr3(|k| ok.select(sum[k] * scale, ng[k]));
    let mut shifted = p;
    for (c, nc) in corner.iter().enumerate() {
        let vertex = match c {
            0 => v0,
            1 => arr3(|k| v0[k] + e1[k]),
            _ => arr3(|k| v0[k] + e2[k]),
        };
        let nk = arr3(|k| nc[k] * side);
        let below = dot(arr3(|k| p[k] - vertex[k]), nk).min(L::splat(0.0)) * b[c];
        for k in 0..3 {
            shifted[k] = nk[k].mul_add(-below, shifted[k]);
        }
    }
    let shifted = arr3(|k| ok.select(shifted[k], p[k]));
    (ns, shifted)
}

/// The first `len` values of `v` as packet blocks.
#[inline(always)]
fn blocks_of<L: Lanes>(v: &[f32], len: usize) -> &[L::Block] {
    L::blocks(&v[..len])
}

/// The first `len` values of each of `K` arrays as packet blocks, to write.
#[inline(always)]
fn blocks_each_mut<L: Lanes, const K: usize>(
    a: &mut [Vec<f32>; K],
    len: usize,
) -> [&mut [L::Block]; K] {
    a.each_mut().map(|v| L::blocks_mut(&mut v[..len]))
}

/// The first `len` values of each of three arrays as packet blocks.
#[inline(always)]
fn blocks3_of<L: Lanes>(a: &[Vec<f32>; 3], len: usize) -> [&[L::Block]; 3] {
    arr3(|k| L::blocks(&a[k][..len]))
}

/// One light, in bulk: for `L` surfaces at a time, the direction to the light, N·L, the
/// shadow ray and the Phong term (`I × (w·Kd·N·L + w·Ks·max(0, R·V)^Ns)`); the shadow rays of
/// the lanes facing the light are traced for occlusion, and unblocked ones add their term.
#[inline]
pub(super) fn light_surfaces<L: Lanes>(prep: &Prepared, sc: &mut Scratch, level: u32, li: usize) {
    if prep.smooth {
        light_surfaces_as::<L, true>(prep, sc, level, li)
    } else {
        light_surfaces_as::<L, false>(prep, sc, level, li)
    }
}

/// [`light_surfaces`] for scenes with shading normals (`SMOOTH`) or without.
#[inline(never)]
fn light_surfaces_as<L: Lanes, const SMOOTH: bool>(
    prep: &Prepared,
    sc: &mut Scratch,
    level: u32,
    li: usize,
) {
    let light = prep.scene.lights[li];
    let sf = &sc.surfaces;
    let sh = &mut sc.shadow;
    let count = sf.len();
    let padded = count.next_multiple_of(L::N);
    sh.rays.reset(count, L::N);
    for c in sh.contribution.iter_mut().chain([&mut sh.t_min]) {
        if c.len() < padded {
            c.resize(padded, 0.0);
        }
    }
    sh.facing.clear();
    sh.facing.resize(padded / L::N, 0);
    // Every array as blocks of one packet, each cut to the batch's packets: one bounds check
    // per access, which the loop's range lets the compiler drop (see `Lanes::blocks`).
    let packets = padded / L::N;
    let blocks = |v| blocks_of::<L>(v, padded);
    let blocks3 = |a| blocks3_of::<L>(a, padded);
    let (sp, sn, sd) = (blocks3(&sf.p), blocks3(&sf.n), blocks3(&sf.d));
    let (s_kd, s_ks) = (blocks3(&sf.w_kd), blocks3(&sf.w_ks));
    let (s_offset, s_ns) = (blocks(&sf.offset), blocks(&sf.ns));
    let smooth = SMOOTH;
    let (s_ng, s_shadow_p) = sf.geometric(smooth);
    let (s_ng, s_shadow_p) = (arr3(|k| blocks(s_ng[k])), arr3(|k| blocks(s_shadow_p[k])));
    let facing_out = &mut sh.facing[..packets];
    let t_min_out = L::blocks_mut(&mut sh.t_min[..padded]);
    let [c0, c1, c2] = &mut sh.contribution;
    let contribution_out = [c0, c1, c2].map(|c| L::blocks_mut(&mut c[..padded]));
    let consts = LightConsts::new(&light, prep.scene.settings.physical);
    let zero = L::splat(0.0);
    let mut cast = 0;
    {
        let rays = sh.rays.slices();
        let [dx, dy, dz] = rays.d;
        let ray_d = [dx, dy, dz].map(|d| L::blocks_mut(&mut d[..padded]));
        let ray_t_max = L::blocks_mut(&mut rays.t_max[..padded]);
        for c in 0..packets {
            let p = arr3(|k| L::load_block(&sp[k][c]));
            let n = arr3(|k| L::load_block(&sn[k][c]));
            let w_ks = arr3(|k| L::load_block(&s_ks[k][c]));
            let off = || L::load_block(&s_offset[c]);
            // Smooth: from the terminator-corrected point, off the geometric surface.
            let so = || {
                let off = off();
                if smooth {
                    arr3(|k| {
                        L::load_block(&s_ng[k][c]).mul_add(off, L::load_block(&s_shadow_p[k][c]))
                    })
                } else {
                    arr3(|k| n[k].mul_add(off, p[k]))
                }
            };
            let lit = light_lanes(
                &consts,
                LaneSurface {
                    p,
                    n,
                    w_ks,
                    w_kd: || arr3(|k| L::load_block(&s_kd[k][c])),
                    d: || arr3(|k| L::load_block(&sd[k][c])),
                    ns: || L::load_block(&s_ns[c]),
                },
                so,
            );
            let Some(lit) = lit else {
                facing_out[c] = 0;
                zero.store_block(&mut ray_t_max[c]);
                continue;
            };
            let bits = lit.facing.bitmask();
            facing_out[c] = bits;
            cast += bits.count_ones();
            lit.t_min.store_block(&mut t_min_out[c]);
            for k in 0..3 {
                lit.term[k].store_block(&mut contribution_out[k][c]);
                lit.dir[k].store_block(&mut ray_d[k][c]);
            }
            lit.t_max.store_block(&mut ray_t_max[c]);
        }
    }
    sh.rays.finish(count, L::N);
    if cast == 0 {
        return;
    }
    sc.rays.shadow += cast as u64;
    prep.shadow_accel[li].trace::<L>(
        &prep.accel,
        light.position,
        &sh.rays,
        &sh.t_min,
        &mut sc.blocked,
    );
    let record = prep.selection.record_paths;
    // Slices bound once: through the structs, every store into `accum` made the compiler
    // reload the other arrays' pointers.
    // The per-surface arrays cut to the packets' length, one value: a lane's four reads then
    // make one bounds check.
    let n = sh.facing.len() * L::N;
    let (info, blocked, accum) = (&sf.info[..n], &sc.blocked[..], &mut sc.accum[..]);
    let [c0, c1, c2] = &sh.contribution;
    let (c0, c1, c2) = (&c0[..n], &c1[..n], &c2[..n]);
    // A packet's answers as bits first: the loop then visits only the lanes that add a term,
    // with no branch on each lane's answer (half of them go each way near a shadow's edge).
    // (Sliced to the packets: a short answer array fails here, not by skipping lanes.)
    let answers = blocked[..sh.facing.len() * L::N].chunks_exact(L::N);
    for (packet, (&facing, answers)) in sh.facing.iter().zip(answers).enumerate() {
        if facing == 0 {
            continue;
        }
        let blocked_bits = answer_bits(answers);
        if record {
            let mut b = facing;
            while b != 0 {
                let lane = b.trailing_zeros();
                b &= b - 1;
                let px = info[packet * L::N + lane as usize].pixel as usize;
                let is_blocked = blocked_bits >> lane & 1 != 0;
                sc.path[px] = sc.path[px].wrapping_add(path::shadow(level, li, is_blocked));
            }
        }
        // Terms added in lane order, as before: the sums are the same to the bit.
        let mut b = facing & !blocked_bits;
        while b != 0 {
            let e = packet * L::N + b.trailing_zeros() as usize;
            b &= b - 1;
            accum[info[e].pixel as usize] += Vec3::new(c0[e], c1[e], c2[e]);
        }
    }
}

/// A packet's hits as the shading passes use them: point, normal facing the ray, whether the
/// ray meets the side the geometric normal points to, and the offset for rays leaving it.
pub(super) struct HitLanes<L: Lanes> {
    pub(super) p: [L; 3],
    pub(super) n: [L; 3],
    pub(super) entering: L::Mask,
    pub(super) offset: L,
}

/// [`HitLanes`] of rays `o` + t `d` hitting at `t` where the surface normal is `n` (zero where
/// nothing is shaded).
#[inline(always)]
pub(super) fn hit_lanes<L: Lanes>(o: [L; 3], d: [L; 3], t: L, n: [L; 3]) -> HitLanes<L> {
    let zero = L::splat(0.0);
    // Misses have t = ∞: keep their point finite (their normal is zero, so it is unused).
    let t = t.lt(L::splat(f32::INFINITY)).select(t, zero);
    let p = arr3(|k| d[k].mul_add(t, o[k]));
    let n_dot_d = n[0].mul_add(d[0], n[1].mul_add(d[1], n[2] * d[2]));
    let entering = n_dot_d.lt(zero);
    let magnitude = p[0]
        .abs()
        .max(p[1].abs())
        .max(p[2].abs())
        .max(o[0].abs().max(o[1].abs()).max(o[2].abs()));
    HitLanes {
        p,
        n: arr3(|k| entering.select(n[k], -n[k])),
        entering,
        offset: offset_distance_lanes(magnitude),
    }
}

/// A point light as the light pass's lanes use it.
pub(super) struct LightConsts<L: Lanes> {
    lp: [L; 3],
    intensity: [L; 3],
    lp_magnitude: L,
    physical: bool,
}

impl<L: Lanes> LightConsts<L> {
    pub(super) fn new(light: &crate::scene::PointLight, physical: bool) -> Self {
        LightConsts {
            lp: arr3(|k| L::splat(light.position[k])),
            intensity: arr3(|k| L::splat(light.color[k])),
            lp_magnitude: L::splat(light.position.abs().max_element()),
            physical,
        }
    }
}

/// A packet of surfaces as the light pass reads them: point, shading normal and weight × Ks
/// at once; weight × Kd, ray direction and Ns only when some lane needs them.
pub(super) struct LaneSurface<L: Lanes, Kd, D, Ns> {
    pub(super) p: [L; 3],
    pub(super) n: [L; 3],
    pub(super) w_ks: [L; 3],
    pub(super) w_kd: Kd,
    pub(super) d: D,
    pub(super) ns: Ns,
}

/// One light's shadow rays and terms for a packet of surfaces ([`light_lanes`]): the lanes
/// facing the light, their terms should the light reach them, and their shadow segments
/// traced from the light (direction, `t_min`, `t_max`; `t_max` 0 where not facing).
pub(super) struct LitLanes<L: Lanes> {
    pub(super) facing: L::Mask,
    pub(super) term: [L; 3],
    pub(super) dir: [L; 3],
    pub(super) t_min: L,
    pub(super) t_max: L,
}

/// The direction to the light, N·L, the shadow segment from the light to the offset origin
/// `so` (trimmed at both ends by the offset rule: `offset::shadow_segment`, as the
/// reference's, reversed) and the Phong term `I × (w·Kd·N·L + w·Ks·max(0, R·V)^Ns)`, for a
/// packet of surfaces; `None` when no lane faces the light. The light pass and the
/// depth-first renderer both shade through it.
#[inline(always)]
pub(super) fn light_lanes<L: Lanes, Kd, D, Ns>(
    light: &LightConsts<L>,
    s: LaneSurface<L, Kd, D, Ns>,
    so: impl FnOnce() -> [L; 3],
) -> Option<LitLanes<L>>
where
    Kd: FnOnce() -> [L; 3],
    D: FnOnce() -> [L; 3],
    Ns: FnOnce() -> L,
{
    let (lp, zero) = (light.lp, L::splat(0.0));
    let (p, n, w_ks) = (s.p, s.n, s.w_ks);
    let to_l = [lp[0] - p[0], lp[1] - p[1], lp[2] - p[2]];
    let len2 = to_l[0].mul_add(to_l[0], to_l[1].mul_add(to_l[1], to_l[2] * to_l[2]));
    let inv_len = L::splat(1.0) / len2.sqrt();
    // Physical mode: point lights fall off with the square of the distance.
    let falloff = if light.physical {
        L::splat(1.0) / len2
    } else {
        L::splat(1.0)
    };
    let l = arr3(|k| to_l[k] * inv_len);
    let n_dot_l = n[0].mul_add(l[0], n[1].mul_add(l[1], n[2] * l[2]));
    let facing = n_dot_l.gt(zero);
    if facing.none() {
        return None;
    }
    let so = so();
    let t = [lp[0] - so[0], lp[1] - so[1], lp[2] - so[2]];
    let dist = t[0].mul_add(t[0], t[1].mul_add(t[1], t[2] * t[2])).sqrt();
    let inv_dist = L::splat(1.0) / dist;
    let magnitude = so[0]
        .abs()
        .max(so[1].abs())
        .max(so[2].abs())
        .max(light.lp_magnitude);
    let trim = offset_distance_lanes(magnitude);
    // Phong: R = 2 (N·L) N − L; V = −D, so R·V = −(R·D). The highlight (and its costly
    // power) only where some lane has one: walls of Ks = 0 skip it.
    let has_highlight = (w_ks[0].gt(zero) | w_ks[1].gt(zero) | w_ks[2].gt(zero)) & facing;
    let spec = if has_highlight.any() {
        let d = (s.d)();
        let two_ndl = n_dot_l + n_dot_l;
        let r = arr3(|k| two_ndl.mul_sub(n[k], l[k]));
        let r_dot_v = -(r[0].mul_add(d[0], r[1].mul_add(d[1], r[2] * d[2])));
        let positive = r_dot_v.gt(zero);
        // R·V can round above 1, and (1 + ε)^Ns is infinite for a large Ns.
        let base = positive.select(r_dot_v.min(L::splat(1.0)), L::splat(0.5));
        // wide's power is wrong for huge exponents (0.3^1e20 = ∞); past 1e9 every base below
        // 1 gives 0 to f32 (the largest, 1 − 2⁻²⁴, gives e⁻⁶⁰) and 1 gives 1, so the clamp
        // changes nothing else.
        let ns = (s.ns)().min(L::splat(1e9));
        // The power only where some lane's can show: x^n <= e^(-n (1 - x)) (ln x <= x - 1),
        // so past n (1 - x) > 104 it is below the least f32 (2^-149 = e^-103.3) and the power
        // gives exactly 0 anyway. Mirrors (Ns = 500) away from a light's reflection skip it;
        // the image is bit-identical.
        let shows = positive & has_highlight & (ns * (L::splat(1.0) - base)).le(L::splat(104.0));
        if shows.any() {
            positive.select(base.powf(ns), zero)
        } else {
            zero
        }
    } else {
        zero
    };
    // Neither mode weighs the highlight by N·L: Whitted's has no cosine, and physical mode's
    // lobe is a density of directions (`effects::phong_term`).
    let w_kd = (s.w_kd)();
    Some(LitLanes {
        facing,
        term: arr3(|k| light.intensity[k] * falloff * w_kd[k].mul_add(n_dot_l, w_ks[k] * spec)),
        dir: arr3(|k| -(t[k] * inv_dist)),
        t_min: trim,
        t_max: facing.select(dist - trim, zero),
    })
}

#[cfg(test)]
mod tests {
    use super::edge_normal_lanes;
    use crate::accel::Lanes;
    use crate::accel::lanes::MAX_LANES;
    use glam::Vec3;

    /// The packet's normals are glam's scalar ones to the bit, at every width: ordinary,
    /// long, tiny and degenerate edges (zero, parallel, squares that overflow or underflow).
    #[test]
    fn edge_normals_are_the_scalar_ones() {
        fn check<L: Lanes>(edges: &[(Vec3, Vec3)]) {
            for chunk in edges.chunks(L::N) {
                let mut ge = [[0.0f32; MAX_LANES]; 6];
                for (lane, (a, b)) in chunk.iter().enumerate() {
                    for k in 0..3 {
                        (ge[k][lane], ge[3 + k][lane]) = (a[k], b[k]);
                    }
                }
                let n = edge_normal_lanes::<L>(&ge);
                let mut rows = [[0.0f32; MAX_LANES]; 3];
                for k in 0..3 {
                    n[k].store(&mut rows[k]);
                }
                for (lane, (a, b)) in chunk.iter().enumerate() {
                    let want = a.cross(*b).normalize_or_zero();
                    for k in 0..3 {
                        assert_eq!(rows[k][lane].to_bits(), want[k].to_bits(), "{a} x {b}");
                    }
                }
            }
        }
        let mut edges = vec![
            (Vec3::X, Vec3::Y),
            (Vec3::ZERO, Vec3::Y),
            (Vec3::new(1.0, 2.0, 3.0), Vec3::new(2.0, 4.0, 6.0)),
            (Vec3::splat(1e30), Vec3::new(-1e30, 1e30, 2e30)),
            (Vec3::splat(1e-30), Vec3::new(-1e-30, 1e-30, 2e-30)),
            (Vec3::new(1e-20, 0.0, 0.0), Vec3::new(0.0, 1e-20, 0.0)),
        ];
        // A fixed pseudo-random spread of ordinary edges (xorshift).
        let mut x = 0x9e37_79b9u32;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x as f32 / u32::MAX as f32 * 4.0 - 2.0
        };
        for _ in 0..200 {
            let a = Vec3::new(next(), next(), next());
            let b = Vec3::new(next(), next(), next());
            edges.push((a, b * 1e-3));
            edges.push((a, b));
        }
        check::<wide::f32x4>(&edges);
        check::<wide::f32x8>(&edges);
        check::<wide::f32x16>(&edges);
        check::<crate::accel::lanes::F32x32>(&edges);
    }
}
