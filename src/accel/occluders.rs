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

use glam::{DVec3, Vec3};

/// Largest scene whose triangles are checked (the test is pairwise).
pub const MAX_CHECKED: usize = 2048;

/// The indices of the triangles that may block a shadow ray from `light` to some surface of
/// the scene, or `None` if the scene is too large to check. `offset_bound` bounds how far a
/// shadow ray's surface end is moved off its surface, `magnitude` the largest coordinate
/// involved (triangles, light, camera).
pub fn possible_occluders(
    triangles: &[[Vec3; 3]],
    light: Vec3,
    offset_bound: f64,
    magnitude: f64,
) -> Option<Vec<u32>> {
    if triangles.len() > MAX_CHECKED {
        return None;
    }
    let tol = 1e-12 * magnitude.max(f64::MIN_POSITIVE);
    let light = light.as_dvec3();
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
        })
    };
    Some(
        planes
            .iter()
            .enumerate()
            .filter(|(_, p)| blocks(p))
            .map(|(i, _)| i as u32)
            .collect(),
    )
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
        let kept = possible_occluders(&tris, Vec3::new(0.3, 3.0, 0.2), 1e-5, 4.0).unwrap();
        // The 8 wall triangles go; the block's top and side stay (they shadow the floor).
        assert_eq!(kept, vec![8, 9, 10, 11]);
    }

    #[test]
    fn a_light_outside_keeps_the_wall_between() {
        let tris = room_with_block();
        // Beyond the x = 2 wall: that wall (triangles 6, 7) now has the room behind it.
        let kept = possible_occluders(&tris, Vec3::new(3.0, 2.0, 0.0), 1e-5, 4.0).unwrap();
        assert!(kept.contains(&6) && kept.contains(&7), "{kept:?}");
        assert!(!kept.contains(&4) && !kept.contains(&0), "{kept:?}");
    }

    #[test]
    fn a_light_in_a_plane_keeps_that_plane() {
        let tris = room_with_block();
        // On the block's top plane y = 1: the top cannot be decided, so it stays.
        let kept = possible_occluders(&tris, Vec3::new(1.0, 1.0, 1.0), 1e-5, 4.0).unwrap();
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
        let kept = possible_occluders(&tris, light, 1e-5, 5.0).unwrap();
        assert!(kept.contains(&0) && kept.contains(&1), "{kept:?}");
        // With no offset at all the floor could go.
        let kept = possible_occluders(&tris, light, 0.0, 5.0).unwrap();
        assert!(!kept.contains(&0), "{kept:?}");
    }

    #[test]
    fn large_scenes_are_not_checked() {
        let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let tris = vec![tri; MAX_CHECKED + 1];
        assert!(possible_occluders(&tris, Vec3::Z, 1e-5, 1.0).is_none());
    }
}
