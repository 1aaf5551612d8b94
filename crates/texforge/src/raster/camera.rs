//! The camera: a look-at view and a perspective or orthographic projection
//! into Vulkan's clip space (depth 0 at the near plane, 1 at the far one),
//! looking down the view's -Z with +Y up, as glTF cameras do (docs/raster.md).

use glam::{DMat4, DVec3, DVec4};

use crate::error::{Error, Result};

/// How the camera projects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// A pinhole with this vertical field of view, in degrees.
    Perspective { fov_y: f64 },
    /// Parallel rays; the view is this tall in scene units.
    Orthographic { height: f64 },
}

/// Where the camera is, where it looks, and how it projects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    pub target: DVec3,
    pub up: DVec3,
    pub projection: Projection,
    pub near: f64,
    pub far: f64,
}

impl Camera {
    /// A perspective camera.
    #[must_use]
    pub fn perspective(position: DVec3, target: DVec3, fov_y: f64) -> Camera {
        Camera {
            position,
            target,
            up: DVec3::Y,
            projection: Projection::Perspective { fov_y },
            near: 0.01,
            far: 1000.0,
        }
    }

    /// Whether the camera makes a projection: finite values, near in (0, far),
    /// a direction to look in that is not along `up`, a field of view in (0, 180).
    ///
    /// # Errors
    /// `Error::Parameter` naming the field.
    pub fn check(&self) -> Result<()> {
        let finite = |v: DVec3| v.is_finite();
        if !finite(self.position) || !finite(self.target) || !finite(self.up) {
            return Err(Error::parameter("camera", "finite position, target and up", format!("{self:?}")));
        }
        let forward = self.target - self.position;
        if forward.length_squared() == 0.0
            || forward.cross(self.up).length_squared() <= 1e-24 * forward.length_squared()
        {
            return Err(Error::parameter("camera.target", "a point away from the camera, not along up", self.target));
        }
        if !(self.near > 0.0 && self.near < self.far && self.far.is_finite()) {
            return Err(Error::parameter("camera.near", format!("in (0, far = {})", self.far), self.near));
        }
        match self.projection {
            Projection::Perspective { fov_y } if !(fov_y > 0.0 && fov_y < 180.0) => {
                Err(Error::parameter("camera.fov", "in (0, 180) degrees", fov_y))
            }
            Projection::Orthographic { height } if !(height > 0.0 && height.is_finite()) => {
                Err(Error::parameter("camera.height", "a positive number", height))
            }
            _ => Ok(()),
        }
    }

    /// World to view: the camera at the origin looking down -Z, +Y up.
    #[must_use]
    pub fn view(&self) -> DMat4 {
        // (written out: the conventions are the point, and glam keeps its camera
        // matrices behind a feature)
        let f = (self.target - self.position).normalize();
        let s = f.cross(self.up).normalize();
        let u = s.cross(f);
        DMat4::from_cols(
            DVec4::new(s.x, u.x, -f.x, 0.0),
            DVec4::new(s.y, u.y, -f.y, 0.0),
            DVec4::new(s.z, u.z, -f.z, 0.0),
            DVec4::new(-s.dot(self.position), -u.dot(self.position), f.dot(self.position), 1.0),
        )
    }

    /// View to clip space for an image `aspect` = width / height wide.
    #[must_use]
    pub fn projection(&self, aspect: f64) -> DMat4 {
        let (n, f) = (self.near, self.far);
        match self.projection {
            Projection::Perspective { fov_y } => {
                // w = -z_view; z_clip = 0 at z_view = -near, = w at -far
                let t = 1.0 / (0.5 * fov_y.to_radians()).tan();
                DMat4::from_cols(
                    DVec4::new(t / aspect, 0.0, 0.0, 0.0),
                    DVec4::new(0.0, t, 0.0, 0.0),
                    DVec4::new(0.0, 0.0, f / (n - f), -1.0),
                    DVec4::new(0.0, 0.0, n * f / (n - f), 0.0),
                )
            }
            Projection::Orthographic { height } => {
                let (h, w) = (0.5 * height, 0.5 * height * aspect);
                DMat4::from_cols(
                    DVec4::new(1.0 / w, 0.0, 0.0, 0.0),
                    DVec4::new(0.0, 1.0 / h, 0.0, 0.0),
                    DVec4::new(0.0, 0.0, 1.0 / (n - f), 0.0),
                    DVec4::new(0.0, 0.0, n / (n - f), 1.0),
                )
            }
        }
    }

    /// World to clip space.
    #[must_use]
    pub fn view_projection(&self, aspect: f64) -> DMat4 {
        self.projection(aspect) * self.view()
    }

    /// The ray through screen point (x, y) of a `width x height` image (pixel
    /// centres at +0.5, row 0 at the top): origin and unit direction, in world space.
    #[must_use]
    pub fn ray(&self, (x, y): (f64, f64), (width, height): (f64, f64)) -> (DVec3, DVec3) {
        let inv = self.view_projection(width / height).inverse();
        let ndc = DVec3::new(2.0 * x / width - 1.0, 1.0 - 2.0 * y / height, 0.0);
        let at = |z: f64| {
            let p = inv * DVec4::new(ndc.x, ndc.y, z, 1.0);
            p.truncate() / p.w
        };
        let (a, b) = (at(0.0), at(1.0));
        (a, (b - a).normalize())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_refuses_cameras_that_make_no_projection() {
        let good = Camera::perspective(DVec3::new(0.0, 1.0, 3.0), DVec3::ZERO, 60.0);
        assert!(good.check().is_ok());
        let bad = [
            Camera { target: good.position, ..good },
            Camera { position: DVec3::new(0.0, 5.0, 0.0), target: DVec3::ZERO, ..good }, // along up
            Camera { near: 0.0, ..good },
            Camera { near: 2000.0, ..good },
            Camera { far: f64::INFINITY, ..good },
            Camera { projection: Projection::Perspective { fov_y: 180.0 }, ..good },
            Camera { projection: Projection::Orthographic { height: 0.0 }, ..good },
            Camera { position: DVec3::new(f64::NAN, 0.0, 0.0), ..good },
        ];
        for c in bad {
            assert!(c.check().is_err(), "{c:?}");
        }
    }

    #[test]
    fn the_projection_maps_near_to_depth_0_and_far_to_1() {
        for projection in [Projection::Perspective { fov_y: 50.0 }, Projection::Orthographic { height: 2.0 }] {
            let c = Camera { projection, near: 0.5, far: 20.0, ..Camera::perspective(DVec3::ZERO, -DVec3::Z, 50.0) };
            let vp = c.view_projection(1.5);
            let depth = |z: f64| {
                let p = vp * DVec4::new(0.0, 0.0, z, 1.0);
                p.z / p.w
            };
            assert!(depth(-0.5).abs() < 1e-12 && (depth(-20.0) - 1.0).abs() < 1e-12, "{projection:?}");
            // the ray through the centre looks at the target
            let (_, d) = c.ray((75.0, 50.0), (150.0, 100.0));
            assert!((d - -DVec3::Z).length() < 1e-12, "{d:?}");
        }
    }
}
