//! The pinhole camera: eye, look-at, up and vertical field of view, and the primary ray through a
//! point of the film. Both engines ask it for directions, so they see the same rays.

use glam::DVec3;

/// A pinhole camera. Build it with [`Camera::new`], which checks the frame is well defined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: DVec3,
    pub look_at: DVec3,
    pub up: DVec3,
    /// Vertical field of view in degrees.
    pub vfov: f64,
    // Orthonormal frame: `right`, `true_up`, `forward` (unit), and the half extent of the film
    // plane at distance 1 vertically.
    right: DVec3,
    true_up: DVec3,
    forward: DVec3,
    tan_half: f64,
}

impl Camera {
    /// A camera, or an error (the `camera` setting) saying why the frame is degenerate.
    pub fn new(eye: DVec3, look_at: DVec3, up: DVec3, vfov: f64) -> crate::Result<Self> {
        Self::checked(eye, look_at, up, vfov).map_err(|m| crate::Error::setting("camera", m))
    }

    fn checked(eye: DVec3, look_at: DVec3, up: DVec3, vfov: f64) -> Result<Self, String> {
        if !(eye.is_finite() && look_at.is_finite() && up.is_finite() && vfov.is_finite()) {
            return Err("camera values must be finite".into());
        }
        if !(vfov > 0.0 && vfov < 180.0) {
            return Err(format!("vfov must be in (0, 180) degrees, got {vfov}"));
        }
        let forward = look_at - eye;
        if forward.length() == 0.0 {
            return Err("eye and look_at are the same point".into());
        }
        let forward = forward.normalize();
        if up.length() == 0.0 || !up.length().is_normal() {
            return Err(format!(
                "up {up} is zero (or too small to have a direction in floating point): give a vector such as [0, 1, 0]"
            ));
        }
        let right = forward.cross(up);
        if right.length() <= 1e-12 * up.length() {
            return Err(format!(
                "up {up} is parallel to the view direction (from eye to look_at): give an up vector across it"
            ));
        }
        let right = right.normalize();
        let true_up = right.cross(forward);
        Ok(Camera {
            eye,
            look_at,
            up,
            vfov,
            right,
            true_up,
            forward,
            tan_half: (vfov.to_radians() * 0.5).tan(),
        })
    }

    /// Unit direction of the ray through film point (`fx`, `fy`), in pixels from the top-left
    /// corner: the centre of pixel (x, y) is (x + 0.5, y + 0.5).
    pub fn direction(&self, fx: f64, fy: f64, width: u32, height: u32) -> DVec3 {
        let aspect = width as f64 / height as f64;
        let sx = (2.0 * fx / width as f64 - 1.0) * self.tan_half * aspect;
        let sy = (1.0 - 2.0 * fy / height as f64) * self.tan_half;
        (self.forward + self.right * sx + self.true_up * sy).normalize()
    }

    /// The camera frame: (right, up, forward), unit and orthogonal.
    pub fn frame(&self) -> (DVec3, DVec3, DVec3) {
        (self.right, self.true_up, self.forward)
    }

    /// tan(vfov / 2).
    pub fn tan_half_fov(&self) -> f64 {
        self.tan_half
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_pixel_looks_at_target() {
        let c = Camera::new(
            DVec3::new(0.0, 1.0, 5.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::Y,
            60.0,
        )
        .unwrap();
        let d = c.direction(50.0, 50.0, 100, 100);
        assert!((d - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
        // Top edge of the film is vfov/2 above the axis.
        let top = c.direction(50.0, 0.0, 100, 100);
        assert!((top.y.atan2(-top.z).to_degrees() - 30.0).abs() < 1e-9);
        // Right of the image is +x for a camera looking down -z with +y up.
        assert!(c.direction(100.0, 50.0, 100, 100).x > 0.0);
    }

    #[test]
    fn degenerate_frames_are_rejected() {
        assert!(Camera::new(DVec3::ZERO, DVec3::ZERO, DVec3::Y, 60.0).is_err());
        assert!(Camera::new(DVec3::ZERO, DVec3::Y, DVec3::Y, 60.0).is_err());
        assert!(Camera::new(DVec3::ZERO, DVec3::Z, DVec3::Y, 180.0).is_err());
    }
}
