//! The globe experiment: a camera track from the whole earth down to a few
//! km over the Isle of Wight, textured with the vector world map through
//! vtex and with bitmaps of it through the same filter code, as the
//! paper sketch did with PRMan (`cargo run --release -p vtex-benches --bin globe`).
//!
//! - [`camera`]: the sphere, the track, the map's mapping, Lambert's light.
//! - [`stream`]: what a texture system sees of a frame: Reyes grids, or
//!   ray-traced bundles with ray-differential footprints.
//! - [`replay`]: a stream through a texture system, texture calls timed.
//! - [`picture`]: frames, the side-by-side and the contact sheet.
//! - [`process`]: the daemon as a child process or on a thread; peak memory.
//! - [`report`]: the markdown report.

pub mod camera;
pub mod picture;
pub mod process;
pub mod replay;
pub mod report;
pub mod stream;

use serde::{Deserialize, Serialize};

/// What one replay process measured of one stream.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RunResult {
    /// `vtex`, `private` (a daemon in the replaying process) or `bitmap WxH`.
    pub method: String,
    /// Under which conditions (`cold daemon`, `warm daemon`, ...).
    pub condition: String,
    pub stream: String,
    pub frames: usize,
    pub lookups: u64,
    pub batches: u64,
    /// Inside the texture calls.
    pub texture_seconds: f64,
    pub per_frame_seconds: Vec<f64>,
    /// Making the stream (the scene's work, not the texture system's).
    pub stream_seconds: f64,
    pub l1_hits: u64,
    pub l1_misses: u64,
    pub get_tiles_calls: u64,
    pub tiles_fetched: u64,
    /// Tile texels received from the daemon (the payload of the messages).
    pub wire_bytes: u64,
    /// As the daemon counted during this replay.
    pub tiles_rasterised: u64,
    /// Of those, rasterised ahead of any request (a prefetching daemon).
    pub tiles_prefetched: u64,
    pub daemon_hits: u64,
    pub daemon_misses: u64,
    pub daemon_raster_seconds: f64,
    /// Peak resident memory of the replaying process.
    pub peak_rss_bytes: u64,
    /// The bitmap's pyramid: time to build it and its texels.
    pub build_seconds: f64,
    pub pyramid_bytes: u64,
}

impl RunResult {
    pub fn ns_per_lookup(&self) -> f64 {
        self.texture_seconds * 1e9 / self.lookups.max(1) as f64
    }

    pub fn l1_hit_rate(&self) -> f64 {
        self.l1_hits as f64 / (self.l1_hits + self.l1_misses).max(1) as f64
    }

    pub fn daemon_hit_rate(&self) -> f64 {
        self.daemon_hits as f64 / (self.daemon_hits + self.daemon_misses).max(1) as f64
    }
}
