//! Splitting a large scene for its shadow rays: the few large triangles (a room's walls and
//! furniture) apart from the many small ones (a scanned or tessellated mesh standing in it).
//!
//! The occluder analysis (`occluders`) is pairwise in the triangles, so scenes of more than
//! [`occluders::MAX_CHECKED`](super::occluders::MAX_CHECKED) triangles skip it, and their
//! shadow rays used to test the walls, floor and far sides of the furniture that the seed
//! room's leave out (on the room with a 2 400-triangle sphere that doubled the shadow
//! traversal's instructions, PERF.md). When the small triangles all lie in a box well inside
//! the scene, the large ones get the analysis on their own, with the small ones stood for by
//! their box, and the scene's tree is built as a tree over the large ones with the small
//! ones' tree grafted into it (`Accel::build_split`), so a light's shadow rays go through its
//! occluders among the large triangles, then through the small ones' subtree.
//!
//! Data enters as the scene's triangle list; a [`ShadowSplit`] leaves: the large triangles'
//! indices and the small ones' bounding box.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::occluders::MAX_CHECKED;

/// A triangle is large when its box's diagonal is at least this fraction of the scene's.
pub const LARGE_FRACTION: f32 = 1.0 / 64.0;

/// The scene is split only when the small triangles' box holds at most this fraction of the
/// scene box's volume: otherwise the small ones' tree would hang near the root and overlap the
/// large ones' everywhere, and every nearest hit would pay for both.
pub const REST_VOLUME_FRACTION: f64 = 1.0 / 8.0;

/// The large triangles of a scene and the box of the rest.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowSplit {
    /// Indices of the large triangles, ascending (at least one, at most `MAX_CHECKED`).
    pub large: Vec<u32>,
    /// Box of every vertex of the other triangles (at least one).
    pub rest_box: [DVec3; 2],
}

fn diagonal_squared(t: &[Vec3; 3]) -> f32 {
    (t[0].max(t[1]).max(t[2]) - t[0].min(t[1]).min(t[2])).length_squared()
}

fn volume(lo: DVec3, hi: DVec3) -> f64 {
    (hi - lo).max(DVec3::ZERO).element_product()
}

/// The split of `triangles` (finite coordinates), or `None` when the scene is small enough for
/// the whole analysis, has no large or no small triangles, more than `MAX_CHECKED` large
/// ones, or small ones spread through the scene, or some triangle fails `usable`. Two
/// parallel passes: the scene's box (and `usable`), then the large triangles and the small
/// ones' box.
pub fn shadow_split(
    triangles: &[[Vec3; 3]],
    usable: impl Fn(&[Vec3; 3]) -> bool + Sync,
) -> Option<ShadowSplit> {
    if triangles.len() <= MAX_CHECKED {
        return None;
    }
    let (lo, hi, all_usable) = triangles
        .par_iter()
        .map(|t| {
            (
                t[0].min(t[1]).min(t[2]),
                t[0].max(t[1]).max(t[2]),
                usable(t),
            )
        })
        .reduce(
            || (Vec3::INFINITY, Vec3::NEG_INFINITY, true),
            |a, b| (a.0.min(b.0), a.1.max(b.1), a.2 && b.2),
        );
    if !all_usable {
        return None;
    }
    let limit = ((hi - lo).length() * LARGE_FRACTION).powi(2);
    let empty = || (Vec::new(), Vec3::INFINITY, Vec3::NEG_INFINITY);
    // Folded in index order and reduced left to right, so `large` comes out ascending.
    let (large, rlo, rhi) = triangles
        .par_iter()
        .enumerate()
        .fold(empty, |(mut large, rlo, rhi), (i, t)| {
            if diagonal_squared(t) >= limit {
                large.push(i as u32);
                (large, rlo, rhi)
            } else {
                (
                    large,
                    rlo.min(t[0].min(t[1]).min(t[2])),
                    rhi.max(t[0].max(t[1]).max(t[2])),
                )
            }
        })
        .reduce(empty, |(mut a, alo, ahi), (b, blo, bhi)| {
            a.extend(b);
            (a, alo.min(blo), ahi.max(bhi))
        });
    if large.is_empty() || large.len() > MAX_CHECKED || large.len() == triangles.len() {
        return None;
    }
    let rest_box = [rlo.as_dvec3(), rhi.as_dvec3()];
    let scene = volume(lo.as_dvec3(), hi.as_dvec3());
    (volume(rest_box[0], rest_box[1]) <= REST_VOLUME_FRACTION * scene)
        .then_some(ShadowSplit { large, rest_box })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 m box room of 12 triangles and `n` small triangles in a 1 m cube at its centre
    /// (or spread through the room).
    fn room_and_grains(n: usize, spread: f32) -> Vec<[Vec3; 3]> {
        let v = |x, y, z| Vec3::new(x, y, z);
        let mut t = Vec::new();
        for axis in 0..3 {
            for side in [-5.0f32, 5.0] {
                let p = |a: f32, b: f32| {
                    let mut c = [0.0; 3];
                    c[axis] = side;
                    c[(axis + 1) % 3] = a;
                    c[(axis + 2) % 3] = b;
                    Vec3::from(c)
                };
                t.push([p(-5., -5.), p(5., -5.), p(5., 5.)]);
                t.push([p(-5., -5.), p(5., 5.), p(-5., 5.)]);
            }
        }
        for i in 0..n {
            let f = i as f32 / n as f32 - 0.5;
            let c = v(f, (f * 7.0).sin() * 0.5, (f * 13.0).cos() * 0.5) * spread;
            t.push([c, c + v(0.01, 0., 0.), c + v(0., 0.01, 0.)]);
        }
        t
    }

    #[test]
    fn a_room_around_a_small_mesh_splits_into_its_walls_and_the_rest() {
        let t = room_and_grains(3000, 1.0);
        let split = shadow_split(&t, |_| true).expect("split");
        assert_eq!(split.large, (0..12).collect::<Vec<u32>>());
        let [lo, hi] = split.rest_box;
        assert!(lo.cmpge(DVec3::splat(-0.51)).all() && hi.cmple(DVec3::splat(0.52)).all());
    }

    #[test]
    fn no_split_for_small_scenes_spread_meshes_or_uniform_ones() {
        // Small enough for the whole analysis.
        assert_eq!(shadow_split(&room_and_grains(100, 1.0), |_| true), None);
        // The small triangles fill the room: their box is most of it.
        assert_eq!(shadow_split(&room_and_grains(3000, 9.0), |_| true), None);
        // A triangle the caller cannot use.
        let t = room_and_grains(3000, 1.0);
        assert_eq!(shadow_split(&t, |t| t[0].x != 5.0), None);
        // No large triangles at all.
        let grains: Vec<_> = room_and_grains(3000, 1.0).split_off(12);
        assert_eq!(shadow_split(&grains, |_| true), None);
    }
}
