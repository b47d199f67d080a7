//! What a texture system sees of one frame: the lookups of a Reyes renderer
//! (grids of micropolygons, one batch per grid, in screen order) or of a ray
//! tracer (one lookup per pixel with ray-differential footprints, in random
//! order, one batch per bundle of rays).

use vtex_client::Quad;
use vtex_client::footprint::quad_from_derivatives;

use super::camera::{Camera, Hit, V3, dot, light, unwrap_u, uv_of};

/// Micropolygons per grid side (a grid is 16 × 16 pixels of the screen:
/// shading rate 1, diced in screen space).
pub const GRID: u32 = 16;
/// Rays per bundle of the ray-traced stream.
pub const BUNDLE: usize = 64;

/// Which renderer's lookups.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stream {
    Reyes,
    Ray,
}

impl Stream {
    pub const ALL: [Stream; 2] = [Stream::Reyes, Stream::Ray];

    pub fn name(self) -> &'static str {
        match self {
            Stream::Reyes => "reyes",
            Stream::Ray => "ray",
        }
    }

    pub fn parse(name: &str) -> Option<Stream> {
        Stream::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// One batch: the lookups of a grid or of a bundle, with the pixel each one
/// shades and its Lambert factor.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    pub quads: Vec<Quad>,
    pub pixels: Vec<u32>,
    pub lambert: Vec<f32>,
}

impl Batch {
    fn push(&mut self, quad: Quad, pixel: u32, normal: V3) {
        self.quads.push(quad);
        self.pixels.push(pixel);
        self.lambert.push(dot(normal, light()).max(0.0) as f32);
    }
}

/// A frame's batches for `stream`.
pub fn frame(stream: Stream, camera: &Camera, frame: usize) -> Vec<Batch> {
    match stream {
        Stream::Reyes => reyes(camera),
        Stream::Ray => rays(camera, frame as u64),
    }
}

/// The grids of a frame: each 16 × 16 block of pixels that sees the sphere
/// is one grid; its vertices are where the pixel corners' rays meet the
/// sphere (or its limb), and a micropolygon is shaded when its centre's ray
/// meets the sphere.
pub fn reyes(camera: &Camera) -> Vec<Batch> {
    let (w, h) = (camera.width, camera.height);
    let side = (GRID + 1) as usize;
    let mut vertices = vec![[0.0f64; 3]; side * side];
    let mut batches = Vec::new();
    for gy in (0..h).step_by(GRID as usize) {
        for gx in (0..w).step_by(GRID as usize) {
            let mut batch = Batch::default();
            for j in 0..side {
                for i in 0..side {
                    let (x, y) = ((gx as usize + i) as f64, (gy as usize + j) as f64);
                    vertices[j * side + i] = camera.hit(camera.ray(x, y)).point();
                }
            }
            for j in 0..GRID.min(h - gy) as usize {
                for i in 0..GRID.min(w - gx) as usize {
                    let (x, y) = (gx as usize + i, gy as usize + j);
                    let Hit::Surface(centre) =
                        camera.hit(camera.ray(x as f64 + 0.5, y as f64 + 0.5))
                    else {
                        continue;
                    };
                    let c = uv_of(centre);
                    let corner = |di: usize, dj: usize| {
                        let [u, v] = uv_of(vertices[(j + dj) * side + i + di]);
                        [unwrap_u(u, c[0]), v]
                    };
                    let quad = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)];
                    batch.push(quad, y as u32 * w + x as u32, centre);
                }
            }
            if !batch.quads.is_empty() {
                batches.push(batch);
            }
        }
    }
    batches
}

/// The primary rays of a frame that meet the sphere, shuffled (a ray
/// tracer's secondary rays arrive in no useful order), in bundles. Each
/// lookup's footprint comes from ray differentials, taken as central
/// differences: the rays half a pixel either side, met on the sphere (a ray
/// that misses it takes its limb point, so a grazing footprint stays on the
/// visible surface rather than running along the tangent plane).
pub fn rays(camera: &Camera, seed: u64) -> Vec<Batch> {
    let (w, h) = (camera.width, camera.height);
    let mut hits = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            if let Hit::Surface(p) = camera.hit(camera.ray(px, py)) {
                hits.push((y * w + x, px, py, p));
            }
        }
    }
    shuffle(&mut hits, seed);
    hits.chunks(BUNDLE)
        .map(|bundle| {
            let mut batch = Batch::default();
            for &(pixel, px, py, p) in bundle {
                let c = uv_of(p);
                let at = |x: f64, y: f64| {
                    let [u, v] = uv_of(camera.hit(camera.ray(x, y)).point());
                    [unwrap_u(u, c[0]), v]
                };
                let derivative = |a: [f64; 2], b: [f64; 2]| [b[0] - a[0], b[1] - a[1]];
                let dx = derivative(at(px - 0.5, py), at(px + 0.5, py));
                let dy = derivative(at(px, py - 0.5), at(px, py + 0.5));
                batch.push(quad_from_derivatives(c, dx, dy), pixel, p);
            }
            batch
        })
        .collect()
}

/// A Fisher–Yates shuffle with a xorshift generator: the same order for the
/// same seed in every process.
fn shuffle<T>(items: &mut [T], seed: u64) {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    for k in (1..items.len()).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        items.swap(k, (state % (k as u64 + 1)) as usize);
    }
}

#[cfg(test)]
mod tests {
    use super::super::camera::camera;
    use super::*;

    /// Quads of every frame of a short track, both streams.
    fn all_quads(frames: usize, w: u32, h: u32) -> Vec<(Stream, usize, Batch)> {
        let mut out = Vec::new();
        for f in 0..frames {
            let c = camera(f, frames, w, h);
            for s in Stream::ALL {
                for b in frame(s, &c, f) {
                    out.push((s, f, b));
                }
            }
        }
        out
    }

    #[test]
    fn every_quad_is_finite_and_bounded_at_the_seam_and_the_poles() {
        let (mut seam, mut pole) = (0, 0);
        for (stream, f, batch) in all_quads(12, 160, 90) {
            assert!(batch.quads.len() <= (GRID * GRID) as usize);
            for q in &batch.quads {
                let us = q.iter().map(|c| c[0]);
                let (lo, hi) = us.fold((f64::MAX, f64::MIN), |(a, b), u| (a.min(u), b.max(u)));
                for c in q {
                    assert!(
                        c[0].is_finite() && c[1].is_finite(),
                        "{stream:?} frame {f}: {q:?}"
                    );
                    assert!(
                        (-0.5..=1.5).contains(&c[0]) && (-0.5..=1.5).contains(&c[1]),
                        "{q:?}"
                    );
                }
                // No quad spans more than a turn, and off the poles none is
                // more than a small part of the map (a pixel of a
                // 160-pixel-wide whole earth, at the limb, spans a few %).
                assert!(hi - lo <= 1.0, "{q:?}");
                let v = q[0][1];
                if (0.1..0.9).contains(&v) {
                    assert!(hi - lo < 0.1, "{stream:?} frame {f}: {q:?}");
                } else {
                    pole += 1;
                }
                if lo < 0.0 || hi > 1.0 {
                    seam += 1;
                }
            }
        }
        // The first frames see the north pole and, beyond it, the antimeridian.
        assert!(seam > 0 && pole > 0, "seam {seam}, pole {pole}");
    }

    #[test]
    fn a_reyes_frame_is_its_grids_in_screen_order_and_a_ray_frame_every_hit_once() {
        let c = camera(3, 12, 160, 90);
        let grids = reyes(&c);
        let rays = rays(&c, 3);
        let mut reyes_pixels: Vec<u32> = grids.iter().flat_map(|b| b.pixels.clone()).collect();
        let mut ray_pixels: Vec<u32> = rays.iter().flat_map(|b| b.pixels.clone()).collect();
        // Screen order: grid by grid; the ray stream is not in that order.
        assert!(reyes_pixels.windows(2).filter(|p| p[1] < p[0]).count() < grids.len() * 16);
        assert!(ray_pixels.windows(2).filter(|p| p[1] < p[0]).count() > ray_pixels.len() / 3);
        reyes_pixels.sort_unstable();
        ray_pixels.sort_unstable();
        assert_eq!(reyes_pixels, ray_pixels, "the same pixels see the sphere");
        assert!(rays.iter().all(|b| b.quads.len() <= BUNDLE));
        // The same seed gives the same order (every process replays the same stream).
        assert_eq!(super::rays(&c, 3)[0].pixels, rays[0].pixels);
    }

    #[test]
    fn the_two_streams_see_the_same_footprints() {
        // A ray's derivative parallelogram and the micropolygon of the same
        // pixel cover about the same texture area.
        let c = camera(8, 12, 160, 90);
        let area = |q: &Quad| {
            let mut s = 0.0;
            for k in 0..4 {
                let (a, b) = (q[k], q[(k + 1) % 4]);
                s += a[0] * b[1] - b[0] * a[1];
            }
            (s / 2.0).abs()
        };
        let mut by_pixel = std::collections::HashMap::new();
        for b in reyes(&c) {
            for (q, p) in b.quads.iter().zip(&b.pixels) {
                by_pixel.insert(*p, area(q));
            }
        }
        let mut checked = 0;
        for b in rays(&c, 1) {
            for (q, p) in b.quads.iter().zip(&b.pixels) {
                let r = area(q) / by_pixel[p];
                assert!((0.8..1.25).contains(&r), "pixel {p}: ratio {r}");
                checked += 1;
            }
        }
        assert!(checked > 1000);
    }
}
