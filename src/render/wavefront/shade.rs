//! Shading a level in bulk: [`gather_surfaces`] turns hits into surface records (scalar
//! gather of triangle and material, geometry in SIMD) and adds the background, constant,
//! emitted and ambient terms; [`light_surfaces`] builds one shadow batch per point light,
//! traces it from the light and adds the Phong terms of the unblocked surfaces.

use super::*;

/// Adds the background, constant colours and ambient terms of the current batch's rays, and
/// fills `sc.surfaces` (one per ray), `L` rays at a time: a scalar gather of each lane's
/// triangle and material, then the geometry in SIMD.
#[inline]
pub(super) fn gather_surfaces<L: Lanes>(prep: &Prepared, sc: &mut Scratch, level: u32) {
    if prep.smooth {
        gather_surfaces_as::<L, true>(prep, sc, level)
    } else {
        gather_surfaces_as::<L, false>(prep, sc, level)
    }
}

/// [`gather_surfaces`] compiled for scenes with shading normals (`SMOOTH`) or without (whose
/// code is then what it was before shading normals existed: measured 5 % faster on the seed
/// room than one version testing a flag).
#[inline(never)]
// The lane index addresses a dozen per-lane arrays at once; an iterator would hide that.
#[allow(clippy::needless_range_loop)]
fn gather_surfaces_as<L: Lanes, const SMOOTH: bool>(prep: &Prepared, sc: &mut Scratch, level: u32) {
    let tris = &prep.accel.tris;
    let background = prep.scene.settings.background;
    let record = prep.options.record_paths;
    let batch = &sc.current;
    let count = batch.len();
    let sf = &mut sc.surfaces;
    let accum = &mut sc.accum[..];
    let smooth = SMOOTH;
    sf.reset(count, L::N, smooth);
    // Every array as a slice bound once: reached through the structs, each store made the
    // compiler reload the other arrays' pointers.
    let (out_p, out_n, out_d) = (slices(&mut sf.p), slices(&mut sf.n), slices(&mut sf.d));
    let (out_ng, out_shadow_p) = (slices(&mut sf.ng), slices(&mut sf.shadow_p));
    let corner_normals = &prep.scene.normals[..];
    // Smooth scenes, per lane: the triangle (v0, e1, e2) and its corner normals (9 + 9), and
    // whether it has normals of its own.
    let mut gs = [[0.0f32; 16]; 19];
    let (out_kd, out_ks) = (slices(&mut sf.w_kd), slices(&mut sf.w_ks));
    let (out_offset, out_ns, out_info) = (&mut sf.offset[..], &mut sf.ns[..], &mut sf.info[..]);
    let (in_info, hit_tri, hit_t) = (&batch.info[..], &sc.hits.tri[..], &sc.hits.t[..]);
    let (tri_material, tri_source) = (&tris.material[..], &tris.source[..]);
    let path_sig = &mut sc.path[..];
    let zero = L::splat(0.0);
    // Per lane: normal (3), Kd (3), Ks highlight (3), Ns, weight (3).
    let mut g = [[0.0f32; 16]; 13];
    for start in (0..count).step_by(L::N) {
        let lanes = (count - start).min(L::N);
        for row in g.iter_mut() {
            row[..L::N].fill(0.0);
        }
        if smooth {
            gs[18][..L::N].fill(0.0);
        }
        for lane in 0..lanes {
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
            if tri == NO_HIT {
                accum[px] += w * background;
            } else if tri != EMITTER_HIT {
                let t = tri as usize;
                let m = &prep.materials[tri_material[t] as usize];
                if m.kind == MaterialKind::Constant {
                    accum[px] += w * m.kd;
                } else {
                    accum[px] += w * m.at_hit;
                    material = tri_material[t];
                    let normal = tris.normal(t);
                    for k in 0..3 {
                        g[k][lane] = normal[k];
                        g[3 + k][lane] = m.kd_light[k];
                        g[6 + k][lane] = m.ks_light[k];
                        g[10 + k][lane] = w[k];
                    }
                    g[9][lane] = m.ns;
                    if smooth {
                        let corners = &corner_normals[tri_source[t] as usize];
                        if !crate::scene::normals::is_flat(corners) {
                            for k in 0..3 {
                                gs[k][lane] = tris.v0[k][t];
                                gs[3 + k][lane] = tris.e1[k][t];
                                gs[6 + k][lane] = tris.e2[k][t];
                                for (c, corner) in corners.iter().enumerate() {
                                    gs[9 + 3 * c + k][lane] = corner[k];
                                }
                            }
                            gs[18][lane] = 1.0;
                        }
                    }
                }
            }
            out_info[i] = SurfaceInfo {
                pixel: info.pixel,
                material,
                entering: false,
                weight: w,
            };
        }
        let o = arr3(|k| L::load(&batch.rays.o[k][start..]));
        let d = arr3(|k| L::load(&batch.rays.d[k][start..]));
        let t = L::load(&hit_t[start..]);
        // Misses have t = ∞: keep their point finite (their normal is zero, so it is unused).
        let t = t.lt(L::splat(f32::INFINITY)).select(t, zero);
        let p = arr3(|k| d[k].mul_add(t, o[k]));
        let n = arr3(|k| L::load(&g[k]));
        let n_dot_d = n[0].mul_add(d[0], n[1].mul_add(d[1], n[2] * d[2]));
        let entering = n_dot_d.lt(zero);
        let nf = arr3(|k| entering.select(n[k], -n[k]));
        let magnitude = p[0]
            .abs()
            .max(p[1].abs())
            .max(p[2].abs())
            .max(o[0].abs().max(o[1].abs()).max(o[2].abs()));
        let offset = offset_distance_lanes(magnitude);
        let ns = if smooth {
            let (ns, shadow_p) = smooth_lanes::<L>(&gs, o, d, p, nf);
            for k in 0..3 {
                nf[k].store(&mut out_ng[k][start..]);
                shadow_p[k].store(&mut out_shadow_p[k][start..]);
            }
            ns
        } else {
            nf
        };
        for k in 0..3 {
            let w = L::load(&g[10 + k]);
            p[k].store(&mut out_p[k][start..]);
            ns[k].store(&mut out_n[k][start..]);
            d[k].store(&mut out_d[k][start..]);
            (w * L::load(&g[3 + k])).store(&mut out_kd[k][start..]);
            (w * L::load(&g[6 + k])).store(&mut out_ks[k][start..]);
        }
        offset.store(&mut out_offset[start..]);
        L::load(&g[9]).store(&mut out_ns[start..]);
        let mut bits = entering.bitmask();
        while bits != 0 {
            let lane = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if lane < lanes {
                out_info[start + lane].entering = true;
            }
        }
        if prep.fresnel_diffuse {
            for i in start..start + lanes {
                let info = out_info[i];
                if info.material == NO_MATERIAL {
                    continue;
                }
                let m = &prep.materials[info.material as usize];
                if m.fresnel_diffuse {
                    let at = |a: &[&mut [f32]; 3]| Vec3::new(a[0][i], a[1][i], a[2][i]);
                    let ng = if smooth { at(&out_ng) } else { at(&out_n) };
                    let keep = m.diffuse_share(at(&out_d), at(&out_n), ng, info.entering);
                    for k in 0..3 {
                        out_kd[k][i] *= keep;
                    }
                }
            }
        }
    }
}

/// Smooth shading of `L` hits at once (the packet form of the reference's
/// `Triangle::shading_at`): from the lanes' triangles and corner normals in `gs` (see
/// `gather_surfaces`; lane flag `gs[18]` = 1 where the triangle has normals), rays `o`, `d`,
/// hit points `p` and geometric normals `ng` facing the rays, the shading normal (the corner
/// normals interpolated at the hit's barycentrics, recomputed here by Möller–Trumbore,
/// normalised and turned to `ng`'s side) and the shadow rays' start (`p` moved out of the
/// facet, Hanika's terminator fix). Lanes without normals keep `ng` and `p`.
#[inline(always)]
fn smooth_lanes<L: Lanes>(
    gs: &[[f32; 16]; 19],
    o: [L; 3],
    d: [L; 3],
    p: [L; 3],
    ng: [L; 3],
) -> ([L; 3], [L; 3]) {
    let has = L::load(&gs[18]).gt(L::splat(0.5));
    if !has.any() {
        return (ng, p);
    }
    let row = |r: usize| arr3(|k| L::load(&gs[r + k]));
    let (v0, e1, e2) = (row(0), row(3), row(6));
    let corner = [row(9), row(12), row(15)];
    let dot = |a: [L; 3], b: [L; 3]| a[0].mul_add(b[0], a[1].mul_add(b[1], a[2] * b[2]));
    let cross = |a: [L; 3], b: [L; 3]| {
        [
            a[1].mul_sub(b[2], a[2] * b[1]),
            a[2].mul_sub(b[0], a[0] * b[2]),
            a[0].mul_sub(b[1], a[1] * b[0]),
        ]
    };
    let s = arr3(|k| o[k] - v0[k]);
    let pvec = cross(d, e2);
    let det = dot(e1, pvec);
    let one = L::splat(1.0);
    let inv = has.select(one / det, L::splat(0.0));
    let u = dot(s, pvec) * inv;
    let q = cross(s, e1);
    let v = dot(d, q) * inv;
    let b = [one - u - v, u, v];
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

/// The three coordinate arrays as slices.
pub(super) fn slices(a: &mut [Vec<f32>; 3]) -> [&mut [f32]; 3] {
    a.each_mut().map(|v| &mut v[..])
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
    // Slices bound once (see `gather_surfaces`).
    let (sp, sn, sd) = (
        sf.p.each_ref().map(|v| &v[..]),
        sf.n.each_ref().map(|v| &v[..]),
        sf.d.each_ref().map(|v| &v[..]),
    );
    let (s_kd, s_ks) = (
        sf.w_kd.each_ref().map(|v| &v[..]),
        sf.w_ks.each_ref().map(|v| &v[..]),
    );
    let (s_offset, s_ns) = (&sf.offset[..], &sf.ns[..]);
    let smooth = SMOOTH;
    let (s_ng, s_shadow_p) = sf.geometric(smooth);
    let (facing_out, t_min_out) = (&mut sh.facing[..], &mut sh.t_min[..]);
    let contribution_out = slices(&mut sh.contribution);
    let lp = arr3(|k| L::splat(light.position[k]));
    let intensity = arr3(|k| L::splat(light.color[k]));
    let lp_magnitude = L::splat(light.position.abs().max_element());
    let physical = prep.scene.settings.physical;
    let zero = L::splat(0.0);
    let mut cast = 0;
    {
        let rays = sh.rays.slices();
        for start in (0..count).step_by(L::N) {
            let p = arr3(|k| L::load(&sp[k][start..]));
            let n = arr3(|k| L::load(&sn[k][start..]));
            let to_l = [lp[0] - p[0], lp[1] - p[1], lp[2] - p[2]];
            let len2 = to_l[0].mul_add(to_l[0], to_l[1].mul_add(to_l[1], to_l[2] * to_l[2]));
            let inv_len = L::splat(1.0) / len2.sqrt();
            // Physical mode: point lights fall off with the square of the distance.
            let falloff = if physical {
                L::splat(1.0) / len2
            } else {
                L::splat(1.0)
            };
            let l = arr3(|k| to_l[k] * inv_len);
            let n_dot_l = n[0].mul_add(l[0], n[1].mul_add(l[1], n[2] * l[2]));
            let facing = n_dot_l.gt(zero);
            let bits = facing.bitmask();
            facing_out[start / L::N] = bits;
            if bits == 0 {
                rays.t_max[start..start + L::N].fill(0.0);
                continue;
            }
            cast += bits.count_ones();
            // Shadow segment: from the light to the offset origin, trimmed at both ends by the
            // offset rule (`offset::shadow_segment`, as the reference's, reversed).
            let off = L::load(&s_offset[start..]);
            // Smooth: from the terminator-corrected point, off the geometric surface.
            let so = if smooth {
                arr3(|k| L::load(&s_ng[k][start..]).mul_add(off, L::load(&s_shadow_p[k][start..])))
            } else {
                arr3(|k| n[k].mul_add(off, p[k]))
            };
            let t = [lp[0] - so[0], lp[1] - so[1], lp[2] - so[2]];
            let dist = t[0].mul_add(t[0], t[1].mul_add(t[1], t[2] * t[2])).sqrt();
            let inv_dist = L::splat(1.0) / dist;
            let magnitude = so[0]
                .abs()
                .max(so[1].abs())
                .max(so[2].abs())
                .max(lp_magnitude);
            let trim = offset_distance_lanes(magnitude);
            trim.store(&mut t_min_out[start..]);
            // Phong: R = 2 (N·L) N − L; V = −D, so R·V = −(R·D). The highlight (and its
            // costly power) only where some lane has one: walls of Ks = 0 skip it.
            let w_ks = arr3(|k| L::load(&s_ks[k][start..]));
            let has_highlight = (w_ks[0].gt(zero) | w_ks[1].gt(zero) | w_ks[2].gt(zero)) & facing;
            let spec = if has_highlight.any() {
                let d = arr3(|k| L::load(&sd[k][start..]));
                let two_ndl = n_dot_l + n_dot_l;
                let r = arr3(|k| two_ndl.mul_sub(n[k], l[k]));
                let r_dot_v = -(r[0].mul_add(d[0], r[1].mul_add(d[1], r[2] * d[2])));
                let positive = r_dot_v.gt(zero);
                // R·V can round above 1, and (1 + ε)^Ns is infinite for a large Ns.
                let base = positive.select(r_dot_v.min(L::splat(1.0)), L::splat(0.5));
                // wide's power is wrong for huge exponents (0.3^1e20 = ∞); past 1e9 every
                // base below 1 gives 0 to f32 (the largest, 1 − 2⁻²⁴, gives e⁻⁶⁰) and 1 gives
                // 1, so the clamp changes nothing else.
                let ns = L::load(&s_ns[start..]).min(L::splat(1e9));
                positive.select(base.powf(ns), zero)
            } else {
                zero
            };
            // Neither mode weighs the highlight by N·L: Whitted's has no cosine, and physical
            // mode's lobe is a density of directions (`effects::phong_term`).
            for k in 0..3 {
                let w_kd = L::load(&s_kd[k][start..]);
                let term = intensity[k] * falloff * w_kd.mul_add(n_dot_l, w_ks[k] * spec);
                term.store(&mut contribution_out[k][start..]);
                (-(t[k] * inv_dist)).store(&mut rays.d[k][start..]);
            }
            facing
                .select(dist - trim, zero)
                .store(&mut rays.t_max[start..]);
        }
    }
    sh.rays.finish(count, L::N);
    if cast == 0 {
        return;
    }
    sc.rays.shadow += cast as u64;
    let accel = match &prep.shadow_accel[li] {
        ShadowAccel::Scene => Some(&prep.accel),
        ShadowAccel::Occluders(a) => Some(&**a),
        ShadowAccel::Unblockable => None,
    };
    if let Some(accel) = accel {
        trace_occluded_from::<L>(accel, light.position, &sh.rays, &sh.t_min, &mut sc.blocked);
    } else {
        sc.blocked.clear();
        sc.blocked.resize(padded, 0);
    }
    let record = prep.options.record_paths;
    // Slices bound once: through the structs, every store into `accum` made the compiler
    // reload the other arrays' pointers.
    let (info, blocked, accum) = (&sf.info[..], &sc.blocked[..], &mut sc.accum[..]);
    let [c0, c1, c2] = &sh.contribution;
    let (c0, c1, c2) = (&c0[..], &c1[..], &c2[..]);
    for (packet, &bits) in sh.facing.iter().enumerate() {
        let mut b = bits;
        while b != 0 {
            let e = packet * L::N + b.trailing_zeros() as usize;
            b &= b - 1;
            let px = info[e].pixel as usize;
            let is_blocked = blocked[e] != 0;
            if record {
                sc.path[px] = sc.path[px].wrapping_add(path::shadow(level, li, is_blocked));
            }
            if !is_blocked {
                accum[px] += Vec3::new(c0[e], c1[e], c2[e]);
            }
        }
    }
}
