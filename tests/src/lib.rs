//! Shared helpers of the end-to-end tests: a daemon in-process on port 0, and
//! image comparison that writes a diff picture when it fails.
#![forbid(unsafe_code)]

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use tokio::sync::oneshot;
use vtex_proto::pb::texture_service_client::TextureServiceClient;

/// The bundled textures of this checkout.
pub fn textures_dir() -> PathBuf {
    PathBuf::from(vtexd::config::BUNDLED_TEXTURES)
}

/// Where tests write pictures for people to look at (`target/test-output`).
pub fn output_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/test-output");
    std::fs::create_dir_all(&dir).expect("create target/test-output");
    dir
}

/// A daemon running on a task of the caller's runtime, listening on
/// 127.0.0.1 on a free port. Dropping it shuts the daemon down.
#[derive(Debug)]
pub struct Daemon {
    addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    task: Option<tokio::task::JoinHandle<Result<(), vtexd::ServerError>>>,
}

impl Daemon {
    pub async fn start(config: vtexd::Config) -> Daemon {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
            .await
            .expect("bind port 0");
        let addr = listener.local_addr().expect("local address");
        let (stop, stopped) = oneshot::channel::<()>();
        let task = tokio::spawn(vtexd::run(listener, config, async move {
            let _ = stopped.await;
        }));
        Daemon {
            addr,
            stop: Some(stop),
            task: Some(task),
        }
    }

    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    pub fn endpoint(&self) -> String {
        format!("http://{}", self.addr)
    }

    pub async fn client(&self) -> TextureServiceClient<tonic::transport::Channel> {
        TextureServiceClient::connect(self.endpoint())
            .await
            .expect("connect to the test daemon")
            .max_decoding_message_size(64 << 20)
    }

    /// Stops the daemon and returns how `run` ended.
    pub async fn stop(mut self) -> Result<(), vtexd::ServerError> {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        self.task
            .take()
            .expect("running")
            .await
            .expect("daemon task")
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
    }
}

/// Largest per-channel difference between two RGBA8 images of one size, and
/// the number of bytes that differ at all. Writes `name-diff.png` (differences
/// amplified ×32) into the output folder when any byte differs.
pub fn compare_rgba(name: &str, width: u32, height: u32, got: &[u8], want: &[u8]) -> (u8, usize) {
    assert_eq!(got.len(), want.len(), "{name}: images differ in size");
    assert_eq!(
        got.len(),
        width as usize * height as usize * 4,
        "{name}: buffer size"
    );
    let mut max = 0u8;
    let mut differing = 0usize;
    let mut diff = vec![0u8; got.len()];
    for (i, (a, b)) in got.iter().zip(want).enumerate() {
        let d = a.abs_diff(*b);
        if d > 0 {
            differing += 1;
            max = max.max(d);
        }
        diff[i] = if i % 4 == 3 {
            255
        } else {
            d.saturating_mul(32)
        };
    }
    if differing > 0 {
        write_png(
            &output_dir().join(format!("{name}-diff.png")),
            width,
            height,
            &diff,
        );
    }
    (max, differing)
}

/// Writes premultiplied RGBA8 as a PNG.
pub fn write_png(path: &Path, width: u32, height: u32, rgba: &[u8]) {
    let size = tiny_skia::IntSize::from_wh(width, height).expect("image size");
    let pixmap = tiny_skia::Pixmap::from_vec(rgba.to_vec(), size).expect("pixmap");
    pixmap.save_png(path).expect("write png");
}

/// How an image compares with a reference, outside and on anti-aliased edges.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Golden {
    /// Largest per-channel difference away from anti-aliased edges: where
    /// both images vary by at most [`SMOOTH`] per channel over the 3×3
    /// neighbourhood (so smooth gradients count, edges of either do not).
    pub max_flat: u8,
    /// Largest per-channel difference anywhere.
    pub max_any: u8,
    /// Pixels compared away from edges.
    pub flat_pixels: usize,
    /// Pixels on edges whose difference exceeds the flat tolerance.
    pub edge_pixels_over: usize,
    pub pixels: usize,
}

/// Largest per-channel range over a 3×3 neighbourhood that is not an edge.
pub const SMOOTH: u8 = 2;

/// Whether an image varies by at most [`SMOOTH`] per channel around a pixel.
fn smooth(img: &[u8], w: usize, h: usize, x: usize, y: usize) -> bool {
    (0..4).all(|c| {
        let (mut lo, mut hi) = (255u8, 0u8);
        for j in y.saturating_sub(1)..(y + 2).min(h) {
            for i in x.saturating_sub(1)..(x + 2).min(w) {
                let v = img[(j * w + i) * 4 + c];
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        hi - lo <= SMOOTH
    })
}

/// Compares RGBA8 images; when the flat tolerance is exceeded, writes
/// `name-got.png`, `name-want.png` and `name-diff.png` (×16) to the output folder.
pub fn golden(
    name: &str,
    width: u32,
    height: u32,
    got: &[u8],
    want: &[u8],
    flat_tolerance: u8,
) -> Golden {
    assert_eq!(got.len(), want.len(), "{name}: images differ in size");
    let (w, h) = (width as usize, height as usize);
    let px = |img: &[u8], x: usize, y: usize| -> [u8; 4] {
        let p = &img[(y * w + x) * 4..];
        [p[0], p[1], p[2], p[3]]
    };
    let mut report = Golden {
        pixels: w * h,
        ..Golden::default()
    };
    let mut diff = vec![0u8; got.len()];
    for y in 0..h {
        for x in 0..w {
            let (g, r) = (px(got, x, y), px(want, x, y));
            let d = g
                .iter()
                .zip(&r)
                .map(|(a, b)| a.abs_diff(*b))
                .fold(0, u8::max);
            report.max_any = report.max_any.max(d);
            let flat = smooth(want, w, h, x, y) && smooth(got, w, h, x, y);
            if flat {
                report.flat_pixels += 1;
                report.max_flat = report.max_flat.max(d);
            } else if d > flat_tolerance {
                report.edge_pixels_over += 1;
            }
            for c in 0..3 {
                diff[(y * w + x) * 4 + c] = d.saturating_mul(16);
            }
            diff[(y * w + x) * 4 + 3] = 255;
        }
    }
    if report.max_flat > flat_tolerance {
        let out = output_dir();
        write_png(&out.join(format!("{name}-got.png")), width, height, got);
        write_png(&out.join(format!("{name}-want.png")), width, height, want);
        write_png(&out.join(format!("{name}-diff.png")), width, height, &diff);
    }
    report
}
