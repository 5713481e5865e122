//! Which triangles can block a shadow ray of a given point light.
//!
//! A shadow ray is the segment from a lit surface point to the light, minus a trim at both
//! ends (`render::offset`). A triangle T can block it only where the segment crosses T's
//! plane, so if the light is strictly on one side of that plane and every point a shadow ray
//! can end at is on the same side (or on the plane, where the trim keeps the crossing out of
//! the tested segment), T never blocks any shadow ray of that light and can be left out of
//! the tree the light's rays are traced through. In a room lit from inside this removes every
//! wall: what remains is the furniture, whose boxes most shadow rays miss at the root.
//!
//! The points a shadow ray can end at are the surface points facing the light, moved along
//! their normal (towards the light's side of their own plane) by at most the offset bound.
//! The test therefore takes every triangle S of the scene: its vertices must lie on the
//! light's side of T's plane, allowing for S's offset only where S's light-side normal points
//! away from that side. That is a pairwise test (O(n²)), run only for scenes up to
//! [`MAX_CHECKED`] triangles; larger scenes trace shadow rays through the whole tree.
//!
//! Computed in f64 from the f32 vertices, with a tolerance of 1e-12 of the scene's magnitude
//! for points that lie on the plane: a point behind T's plane by less than that could be
//! blocked by T only along a segment crossing the plane within 1e-12/|cos θ| of its end,
//! which the trim (64 f32 ULPs, ~4e-6 of the magnitude) excludes unless |cos θ| < 3e-7.
//!
//! Second, the far sides of closed convex solids (`solids`): a shadow ray that crosses a
//! triangle of a solid whose plane has the light behind it entered the solid earlier through
//! one whose plane has the light in front, so the far sides go too, when the light is outside
//! the solid by more than the trim (every one of its planes farther from the light than the
//! offset bound, so that the entering crossing lies inside the tested segment). The cubes of
//! the seed room lose about half their triangles per light.

use glam::{DVec3, Vec3};

use super::solids::ConvexSolid;

/// Largest scene whose triangles are checked (the test is pairwise).
pub const MAX_CHECKED: usize = 2048;

/// The indices of the triangles that may block a shadow ray from `light` to some surface of
/// the scene, or `None` if the scene is too large to check. `offset_bound` bounds how far a
/// shadow ray's surface end is moved off its surface (and both trims), `magnitude` the largest
/// coordinate involved (triangles, light, camera); `solids` are the scene's closed convex
/// solids (`solids::convex_solids`), found within `solid_tol` of convex.
pub fn possible_occluders(
    triangles: &[[Vec3; 3]],
    light: Vec3,
    offset_bound: f64,
    magnitude: f64,
    solids: &[ConvexSolid],
    solid_tol: f64,
) -> Option<Vec<u32>> {
    possible_occluders_in(
        triangles,
        light,
        offset_bound,
        magnitude,
        solids,
        solid_tol,
        None,
    )
}

/// [`possible_occluders`] of part of a scene: with `rest_box`, `triangles` are part of a
/// scene (`split`) whose other triangles lie in that box. Those are not candidates (the
/// caller traces them all), and as surfaces shadow rays end at they count through the box's
/// corners, with the whole offset bound as margin (any normal): a linear function over the
/// box is least at a corner, so a plane with every corner on the light's side by more than
/// the offset bound has every such end there too.
pub fn possible_occluders_in(
    triangles: &[[Vec3; 3]],
    light: Vec3,
    offset_bound: f64,
    magnitude: f64,
    solids: &[ConvexSolid],
    solid_tol: f64,
    rest_box: Option<[DVec3; 2]>,
) -> Option<Vec<u32>> {
    if triangles.len() > MAX_CHECKED {
        return None;
    }
    let tol = 1e-12 * magnitude.max(f64::MIN_POSITIVE);
    let light = light.as_dvec3();
    let far_side = far_sides(
        triangles.len(),
        light,
        solids,
        offset_bound + solid_tol + tol,
    );
    // Per triangle: first vertex, unit normal oriented towards the light (zero when the light
    // lies in the plane or the triangle has no area), all three vertices.
    let planes: Vec<(DVec3, DVec3, [DVec3; 3])> = triangles
        .iter()
        .map(|t| {
            let v = t.map(|p| p.as_dvec3());
            let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero();
            let side = n.dot(light - v[0]);
            let n_light = if side > tol {
                n
            } else if side < -tol {
                -n
            } else {
                DVec3::ZERO
            };
            (v[0], n_light, v)
        })
        .collect();
    let corners: Vec<DVec3> = rest_box
        .map(|[lo, hi]| {
            (0..8)
                .map(|k| {
                    let pick = |bit: usize, l: f64, h: f64| if k >> bit & 1 == 0 { l } else { h };
                    DVec3::new(
                        pick(0, lo.x, hi.x),
                        pick(1, lo.y, hi.y),
                        pick(2, lo.z, hi.z),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let blocks = |&(a, n_t, _): &(DVec3, DVec3, [DVec3; 3])| {
        if n_t == DVec3::ZERO {
            return true; // light in the plane, or no area: keep it (conservative)
        }
        planes.iter().any(|(_, n_s, vs)| {
            // How far S's shadow ends can move towards T's far side: S's own light-side
            // normal, or either normal when the light is in S's plane.
            let towards_back = if *n_s == DVec3::ZERO {
                1.0
            } else {
                (-n_s.dot(n_t)).max(0.0)
            };
            let margin = offset_bound * towards_back;
            vs.iter().any(|v| n_t.dot(*v - a) - margin < -tol)
        }) || corners
            .iter()
            .any(|c| n_t.dot(*c - a) - offset_bound < -tol)
    };
    Some(
        planes
            .iter()
            .enumerate()
            .filter(|&(i, p)| !far_side[i] && blocks(p))
            .map(|(i, _)| i as u32)
            .collect(),
    )
}

/// Per triangle: whether it is on the far side of a solid that `light` is outside of by more
/// than `margin` from every one of the solid's planes (the light behind its plane).
fn far_sides(n: usize, light: DVec3, solids: &[ConvexSolid], margin: f64) -> Vec<bool> {
    let mut far = vec![false; n];
    for solid in solids {
        let clear = solid.distances(light).all(|d| d.abs() > margin);
        let outside = solid.distances(light).any(|d| d > 0.0);
        if !(clear && outside) {
            continue;
        }
        for (&i, d) in solid.triangles.iter().zip(solid.distances(light)) {
            far[i as usize] = d < 0.0;
        }
    }
    far
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(a: Vec3, b: Vec3, c: Vec3, d: Vec3) -> [[Vec3; 3]; 2] {
        [[a, b, c], [a, c, d]]
    }

    /// A closed box room with a small block standing on its floor.
    fn room_with_block() -> Vec<[Vec3; 3]> {
        let v = |x, y, z| Vec3::new(x, y, z);
        let mut t = Vec::new();
        // floor y = 0, ceiling y = 4, walls x = ±2, z = ±2
        t.extend(quad(
            v(-2., 0., -2.),
            v(2., 0., -2.),
            v(2., 0., 2.),
            v(-2., 0., 2.),
        ));
        t.extend(quad(
            v(-2., 4., -2.),
            v(-2., 4., 2.),
            v(2., 4., 2.),
            v(2., 4., -2.),
        ));
        t.extend(quad(
            v(-2., 0., -2.),
            v(-2., 0., 2.),
            v(-2., 4., 2.),
            v(-2., 4., -2.),
        ));
        t.extend(quad(
            v(2., 0., -2.),
            v(2., 4., -2.),
            v(2., 4., 2.),
            v(2., 0., 2.),
        ));
        // block: top at y = 1 and one side at x = 0.5 (the rest do not matter here)
        t.extend(quad(
            v(0., 1., 0.),
            v(0.5, 1., 0.),
            v(0.5, 1., 0.5),
            v(0., 1., 0.5),
        ));
        t.extend(quad(
            v(0.5, 0., 0.),
            v(0.5, 1., 0.),
            v(0.5, 1., 0.5),
            v(0.5, 0., 0.5),
        ));
        t
    }

    #[test]
    fn walls_of_a_room_lit_from_inside_never_block() {
        let tris = room_with_block();
        let kept =
            possible_occluders(&tris, Vec3::new(0.3, 3.0, 0.2), 1e-5, 4.0, &[], 0.0).unwrap();
        // The 8 wall triangles go; the block's top and side stay (they shadow the floor).
        assert_eq!(kept, vec![8, 9, 10, 11]);
    }

    #[test]
    fn a_light_outside_keeps_the_wall_between() {
        let tris = room_with_block();
        // Beyond the x = 2 wall: that wall (triangles 6, 7) now has the room behind it.
        let kept =
            possible_occluders(&tris, Vec3::new(3.0, 2.0, 0.0), 1e-5, 4.0, &[], 0.0).unwrap();
        assert!(kept.contains(&6) && kept.contains(&7), "{kept:?}");
        assert!(!kept.contains(&4) && !kept.contains(&0), "{kept:?}");
    }

    #[test]
    fn a_light_in_a_plane_keeps_that_plane() {
        let tris = room_with_block();
        // On the block's top plane y = 1: the top cannot be decided, so it stays.
        let kept =
            possible_occluders(&tris, Vec3::new(1.0, 1.0, 1.0), 1e-5, 4.0, &[], 0.0).unwrap();
        assert!(kept.contains(&8) && kept.contains(&9), "{kept:?}");
    }

    #[test]
    fn offsets_towards_a_plane_keep_it() {
        // A floor and a triangle leaning over it whose lit side faces down towards the floor,
        // touching the floor plane along an edge: its shadow ends are moved below y = 0, so
        // the floor may block them and must stay.
        let v = |x, y, z| Vec3::new(x, y, z);
        let floor = quad(
            v(-5., 0., -5.),
            v(5., 0., -5.),
            v(5., 0., 5.),
            v(-5., 0., 5.),
        );
        // The plane x + y = 0, through the z axis.
        let lean = [v(0., 0., -1.), v(0., 0., 1.), v(-1., 1., 0.)];
        let mut tris = floor.to_vec();
        tris.push(lean);
        // Light above the floor, on the x + y < 0 side of the leaning triangle's plane.
        let light = Vec3::new(-3.0, 1.0, 0.0);
        let kept = possible_occluders(&tris, light, 1e-5, 5.0, &[], 0.0).unwrap();
        assert!(kept.contains(&0) && kept.contains(&1), "{kept:?}");
        // With no offset at all the floor could go.
        let kept = possible_occluders(&tris, light, 0.0, 5.0, &[], 0.0).unwrap();
        assert!(!kept.contains(&0), "{kept:?}");
    }

    #[test]
    fn far_sides_of_a_solid_go_when_the_light_is_clear_of_it() {
        use crate::accel::solids::{convex_solids, tests::cuboid};
        let mut tris = cuboid(Vec3::new(-0.5, 0.0, -0.5), Vec3::new(0.5, 1.0, 0.5));
        // A floor under the box, so that there is something for it to shadow.
        tris.extend(quad(
            Vec3::new(-5., 0., -5.),
            Vec3::new(-5., 0., 5.),
            Vec3::new(5., 0., 5.),
            Vec3::new(5., 0., -5.),
        ));
        let solids = convex_solids(&tris, |_| true, 1e-9);
        assert_eq!(solids.len(), 1);
        let kept = |light: Vec3, bound: f64| {
            possible_occluders(&tris, light, bound, 5.0, &solids, 1e-9).unwrap()
        };
        // Above and to the side of the box: its top and the x = 0.5 side face the light
        // (triangles 6, 7 and 2, 3); the floor cannot block a light above it.
        assert_eq!(kept(Vec3::new(3.0, 4.0, 0.0), 1e-5), vec![2, 3, 6, 7]);
        // Without the solid every face of the box stays but the bottom (4, 5: in the floor's
        // plane, with the light above it).
        let all = possible_occluders(&tris, Vec3::new(3.0, 4.0, 0.0), 1e-5, 5.0, &[], 0.0);
        let sides_and_top = [0, 1, 2, 3, 6, 7, 8, 9, 10, 11];
        assert_eq!(all.unwrap(), sides_and_top);
        // A light within the offset bound of the top's plane, or inside the box: the solid
        // takes nothing away (an entering crossing could fall in the trimmed end of a ray).
        for light in [Vec3::new(3.0, 1.0 + 1e-6, 0.0), Vec3::new(0.1, 0.5, 0.1)] {
            let without = possible_occluders(&tris, light, 1e-5, 5.0, &[], 0.0);
            assert_eq!(kept(light, 1e-5), without.unwrap(), "{light}");
        }
        assert_eq!(kept(Vec3::new(3.0, 1.0 + 1e-6, 0.0), 1e-5), sides_and_top);
    }

    #[test]
    fn large_scenes_are_not_checked() {
        let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let tris = vec![tri; MAX_CHECKED + 1];
        assert!(possible_occluders(&tris, Vec3::Z, 1e-5, 1.0, &[], 0.0).is_none());
    }
}
