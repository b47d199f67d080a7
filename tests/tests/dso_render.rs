//! The shadeop stub and the Reyes-style grid driver (C, on the public header
//! only) render the world map; the pictures go to target/test-output.
#![allow(clippy::unwrap_used)]

mod dso_support;

use dso_support::{ThreadDaemon, WORLD, client, compile_c, repo_root};
use vtex_client::{Filter, Quad};

struct Image {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Image {
    fn read_ppm(path: &std::path::Path) -> Image {
        let data = std::fs::read(path).expect("read PPM");
        // "P6\n<w> <h>\n255\n" then the pixels.
        let mut fields = Vec::new();
        let mut at = 0;
        while fields.len() < 4 {
            while data[at].is_ascii_whitespace() {
                at += 1;
            }
            let start = at;
            while !data[at].is_ascii_whitespace() {
                at += 1;
            }
            fields.push(String::from_utf8_lossy(&data[start..at]).into_owned());
        }
        assert_eq!((fields[0].as_str(), fields[3].as_str()), ("P6", "255"));
        let (width, height) = (fields[1].parse().unwrap(), fields[2].parse().unwrap());
        let rgb = data[at + 1..].to_vec();
        assert_eq!(rgb.len(), width * height * 3);
        Image { width, height, rgb }
    }

    fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        let at = (y * self.width + x) * 3;
        [self.rgb[at], self.rgb[at + 1], self.rgb[at + 2]]
    }

    fn save_png(&self, path: &std::path::Path) {
        let mut pixmap = tiny_skia::Pixmap::new(self.width as u32, self.height as u32).unwrap();
        for (dst, src) in pixmap
            .data_mut()
            .chunks_exact_mut(4)
            .zip(self.rgb.chunks_exact(3))
        {
            dst.copy_from_slice(&[src[0], src[1], src[2], 255]);
        }
        pixmap.save_png(path).expect("write PNG");
    }
}

/// Runs the driver; returns the image and its counters line.
fn render(
    daemon: &ThreadDaemon,
    mode: &str,
    w: usize,
    h: usize,
    filter: &str,
) -> (Image, Vec<u64>) {
    let shadeop = repo_root().join("client-dso/shadeop");
    let exe = compile_c(
        "grid_driver",
        &[shadeop.join("vtexture.c"), shadeop.join("grid_driver.c")],
    );
    let ppm =
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{mode}-{filter}.ppm"));
    let output = std::process::Command::new(&exe)
        .args([mode, &w.to_string(), &h.to_string(), WORLD, filter])
        .arg(&ppm)
        .env("VTEX_SERVER", daemon.endpoint())
        .output()
        .expect("run the grid driver");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "grid driver failed:\n{}\n{stdout}",
        String::from_utf8_lossy(&output.stderr)
    );
    let counters = stdout
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    let image = Image::read_ppm(&ppm);
    image.save_png(&vtex_tests::output_dir().join(format!("dso-{mode}-{filter}.png")));
    (image, counters)
}

/// A linear value as the driver writes it: sRGB-encoded, 8 bits.
fn quantise(c: f32) -> u8 {
    (vtex_client::colour::linear_to_srgb(c as f64) * 255.0 + 0.5).clamp(0.0, 255.0) as u8
}

#[test]
fn flat_map_from_the_shadeop_equals_the_rust_api_and_costs_a_round_trip_per_grid_at_most() {
    let daemon = ThreadDaemon::start();
    let (w, h) = (512, 256);
    let (image, counters) = render(&daemon, "flat", w, h, "box");
    // grids, failed, get_tiles_calls, tiles_fetched, lookups
    let grids = (w / 16 * h / 16) as u64;
    assert_eq!(counters[0], grids);
    assert_eq!(counters[1], 0);
    assert!(counters[2] >= 1 && counters[2] <= grids, "{counters:?}");
    assert_eq!(counters[4], (w * h) as u64);

    // The same grids through the Rust API give the same pixels.
    let c = client(&daemon.endpoint());
    let texture = c.bind(WORLD, None, None).unwrap();
    let mut colours = std::collections::HashSet::new();
    for by in (0..h).step_by(16) {
        for bx in (0..w).step_by(16) {
            let mut quads: Vec<Quad> = Vec::new();
            for y in by..by + 16 {
                for x in bx..bx + 16 {
                    let corner =
                        |dx: f64, dy: f64| [(x as f64 + dx) / w as f64, (y as f64 + dy) / h as f64];
                    quads.push([
                        corner(0.0, 0.0),
                        corner(1.0, 0.0),
                        corner(1.0, 1.0),
                        corner(0.0, 1.0),
                    ]);
                }
            }
            let values = c.lookup(&texture, Filter::Box, &quads).unwrap();
            for (k, v) in values.iter().enumerate() {
                let (x, y) = (bx + k % 16, by + k / 16);
                let want = [quantise(v[0]), quantise(v[1]), quantise(v[2])];
                assert_eq!(image.pixel(x, y), want, "pixel {x},{y}");
                colours.insert(want);
            }
        }
    }
    // A map, not a flat colour: sea, land, borders and their blends.
    assert!(colours.len() > 100, "{} colours", colours.len());
}

#[test]
fn globe_renders_with_the_texture_inside_the_disc_only() {
    let daemon = ThreadDaemon::start();
    let size = 384;
    let (image, counters) = render(&daemon, "globe", size, size, "box");
    assert_eq!(counters[1], 0, "no grid failed");
    assert!(
        counters[2] <= counters[0],
        "at most one GetTiles per grid: {counters:?}"
    );
    let r = 0.47 * size as f64;
    let mut inside = std::collections::HashSet::new();
    for y in 0..size {
        for x in 0..size {
            let (dx, dy) = (
                x as f64 + 0.5 - size as f64 / 2.0,
                y as f64 + 0.5 - size as f64 / 2.0,
            );
            let d = (dx * dx + dy * dy).sqrt();
            if d > r + 1.0 {
                assert_eq!(image.pixel(x, y), [0, 0, 0], "background at {x},{y}");
            } else if d < r - 1.0 {
                assert_ne!(
                    image.pixel(x, y),
                    [0, 0, 0],
                    "the globe is opaque at {x},{y}"
                );
                inside.insert(image.pixel(x, y));
            }
        }
    }
    assert!(inside.len() > 100, "{} colours on the globe", inside.len());
}
