//! The scene, and only what it calls for: a unit sphere (the earth), a camera
//! on a track from the whole earth down to a few km over the Isle of Wight,
//! the equirectangular mapping of the world map onto the sphere, and Lambert
//! shading. Pure functions over numbers.

use crate::ISLE_OF_WIGHT;

pub type V3 = [f64; 3];

/// The earth's radius: the sphere's unit.
pub const EARTH_RADIUS_KM: f64 = 6371.0;
/// Altitude of the first frame: the whole earth in view.
pub const START_ALTITUDE_KM: f64 = 3.0 * EARTH_RADIUS_KM;
/// Altitude of the last frame: a few km over the island, which a tilted
/// camera sees with the Solent and the mainland coast beyond.
pub const END_ALTITUDE_KM: f64 = 12.0;
/// Vertical field of view.
pub const FIELD_OF_VIEW_DEGREES: f64 = 40.0;
/// How far the camera leans from straight down at the end of the track (it
/// looks north over the island towards the mainland).
pub const END_TILT_DEGREES: f64 = 50.0;

pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub fn normalize(a: V3) -> V3 {
    scale(a, 1.0 / dot(a, a).sqrt())
}

/// The point of the sphere at a longitude and latitude (degrees); z is north,
/// longitude 0 along x.
pub fn on_sphere(lon: f64, lat: f64) -> V3 {
    let (lon, lat) = (lon.to_radians(), lat.to_radians());
    [lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()]
}

/// Texture coordinates of a point of the sphere (or any non-zero vector,
/// taken as a direction): u = (lon + 180°) / 360°, v = (90° − lat) / 180°,
/// as the map is drawn. Finite everywhere, poles included (u = 0.5 there).
pub fn uv_of(p: V3) -> [f64; 2] {
    let lon = p[1].atan2(p[0]);
    let lat = p[2].atan2(p[0].hypot(p[1]));
    [
        lon / std::f64::consts::TAU + 0.5,
        0.5 - lat / std::f64::consts::PI,
    ]
}

/// `u` moved by whole turns to within half a turn of `centre`: a quad
/// crossing the antimeridian stays one small quad (the periodic wrap of the
/// texture does the rest) and none spans more than one turn.
pub fn unwrap_u(u: f64, centre: f64) -> f64 {
    u + (centre - u).round()
}

/// A pinhole camera; pixels `(x, y)` from the top-left corner, y down.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    pub eye: V3,
    forward: V3,
    right: V3,
    up: V3,
    tan_half_fov: f64,
    pub width: u32,
    pub height: u32,
    /// Altitude over the surface, km.
    pub altitude_km: f64,
}

/// Where the sun is: above the island, a little to the south-east, so the
/// whole track is lit.
pub fn light() -> V3 {
    let (lon, lat) = ISLE_OF_WIGHT;
    normalize(on_sphere(lon + 25.0, lat - 20.0))
}

/// The camera of frame `frame` of `frames` (0 = the whole earth), over a
/// `width` × `height` screen: altitude falls exponentially along the track.
pub fn camera(frame: usize, frames: usize, width: u32, height: u32) -> Camera {
    let t = if frames > 1 {
        frame as f64 / (frames - 1) as f64
    } else {
        1.0
    };
    let altitude_km = START_ALTITUDE_KM * (END_ALTITUDE_KM / START_ALTITUDE_KM).powf(t);
    let (lon, lat) = ISLE_OF_WIGHT;
    let target = on_sphere(lon, lat);
    let north = normalize(sub([0.0, 0.0, 1.0], scale(target, target[2])));
    let tilt = (END_TILT_DEGREES * t).to_radians();
    // The camera stands south of the target, looking at it.
    let offset = add(scale(target, tilt.cos()), scale(north, -tilt.sin()));
    let eye = add(target, scale(offset, altitude_km / EARTH_RADIUS_KM));
    let forward = normalize(sub(target, eye));
    let right = normalize(cross(forward, north));
    let up = cross(right, forward);
    Camera {
        eye,
        forward,
        right,
        up,
        tan_half_fov: (FIELD_OF_VIEW_DEGREES.to_radians() / 2.0).tan(),
        width,
        height,
        altitude_km,
    }
}

/// What a ray meets: the sphere, or (missing it) the point of the limb
/// nearest to it, which keeps a grid's outer vertices finite and close.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Hit {
    Surface(V3),
    Limb(V3),
}

impl Hit {
    pub fn point(self) -> V3 {
        match self {
            Hit::Surface(p) | Hit::Limb(p) => p,
        }
    }
}

impl Camera {
    /// The unit direction through screen position `(x, y)` in pixels.
    pub fn ray(&self, x: f64, y: f64) -> V3 {
        let (w, h) = (self.width as f64, self.height as f64);
        let sx = (2.0 * x / w - 1.0) * self.tan_half_fov * (w / h);
        let sy = (1.0 - 2.0 * y / h) * self.tan_half_fov;
        normalize(add(
            self.forward,
            add(scale(self.right, sx), scale(self.up, sy)),
        ))
    }

    /// The first intersection of the ray with the unit sphere.
    pub fn hit(&self, direction: V3) -> Hit {
        let b = dot(self.eye, direction);
        let c = dot(self.eye, self.eye) - 1.0;
        let disc = b * b - c;
        if disc >= 0.0 && -b > 0.0 {
            // The nearer root, in the form that does not cancel when the
            // eye is close to the surface.
            let t = c / (-b + disc.sqrt());
            Hit::Surface(add(self.eye, scale(direction, t)))
        } else {
            Hit::Limb(normalize(add(self.eye, scale(direction, -b))))
        }
    }

    /// Where the ray through `(x, y)` meets the plane tangent to the sphere at
    /// `p` (a ray differential's footprint); a ray that does not reach it
    /// (grazing) takes its limb point instead.
    pub fn on_tangent_plane(&self, p: V3, x: f64, y: f64) -> V3 {
        let d = self.ray(x, y);
        let facing = -dot(p, d);
        if facing > 1e-12 {
            let t = dot(p, sub(p, self.eye)) / dot(p, d);
            if t.is_finite() && t > 0.0 {
                return add(self.eye, scale(d, t));
            }
        }
        self.hit(d).point()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_map_is_laid_on_the_sphere_as_drawn() {
        let near =
            |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12;
        assert!(near(uv_of(on_sphere(0.0, 0.0)), [0.5, 0.5]));
        assert!(near(uv_of(on_sphere(90.0, 45.0)), [0.75, 0.25]));
        assert!(near(uv_of(on_sphere(-90.0, -45.0)), [0.25, 0.75]));
        assert!(near(uv_of([0.0, 0.0, 1.0]), [0.5, 0.0]));
        assert!(near(uv_of([0.0, 0.0, -1.0]), [0.5, 1.0]));
        assert!((unwrap_u(0.999, 0.001) - -0.001).abs() < 1e-12);
        assert!((unwrap_u(0.001, 0.999) - 1.001).abs() < 1e-12);
        assert_eq!(unwrap_u(0.3, 0.4), 0.3);
    }

    #[test]
    fn the_track_starts_on_the_whole_earth_and_ends_over_the_island() {
        let frames = 30;
        let first = camera(0, frames, 64, 36);
        // Every screen corner misses: the whole disc is in view.
        for (x, y) in [(0.0, 0.0), (64.0, 0.0), (0.0, 36.0), (64.0, 36.0)] {
            assert!(matches!(first.hit(first.ray(x, y)), Hit::Limb(_)));
        }
        let last = camera(frames - 1, frames, 64, 36);
        assert!((last.altitude_km - END_ALTITUDE_KM).abs() < 1e-9);
        let Hit::Surface(p) = last.hit(last.ray(32.0, 18.0)) else {
            panic!("the screen centre sees the ground");
        };
        let [u, v] = uv_of(p);
        let (lon, lat) = ((u - 0.5) * 360.0, (0.5 - v) * 180.0);
        assert!((lon - ISLE_OF_WIGHT.0).abs() < 1e-6 && (lat - ISLE_OF_WIGHT.1).abs() < 1e-6);
        // Every corner sees the ground, within a few km of the island.
        for (x, y) in [(0.0, 0.0), (64.0, 0.0), (0.0, 36.0), (64.0, 36.0)] {
            let Hit::Surface(q) = last.hit(last.ray(x, y)) else {
                panic!("corner ({x}, {y}) misses");
            };
            let km = (dot(sub(q, p), sub(q, p))).sqrt() * EARTH_RADIUS_KM;
            assert!(km < 40.0, "{km} km");
        }
        // Altitude falls at a constant rate.
        let ratio = |f: usize| {
            camera(f + 1, frames, 64, 36).altitude_km / camera(f, frames, 64, 36).altitude_km
        };
        assert!((ratio(0) - ratio(20)).abs() < 1e-9 && ratio(0) < 1.0);
    }

    #[test]
    fn grazing_rays_stay_finite() {
        let c = camera(0, 10, 64, 36);
        for i in 0..=640 {
            let x = i as f64 / 10.0;
            let p = c.hit(c.ray(x, 18.0)).point();
            assert!((dot(p, p) - 1.0).abs() < 1e-9);
            let q = c.on_tangent_plane(p, x + 0.5, 18.0);
            assert!(q.iter().all(|v| v.is_finite()));
        }
    }
}
