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

pub use replay::Counters;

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
    /// Peak resident memory of the replaying process.
    pub peak_rss_bytes: u64,
    /// What the texture system and its daemon counted during the replay.
    #[serde(flatten)]
    pub counters: Counters,
}

impl RunResult {
    /// The method, and the condition when there is one: `vtex (warm daemon)`.
    pub fn label(&self) -> String {
        if self.condition.is_empty() {
            self.method.clone()
        } else {
            format!("{} ({})", self.method, self.condition)
        }
    }

    pub fn ns_per_lookup(&self) -> f64 {
        self.texture_seconds * 1e9 / self.lookups.max(1) as f64
    }

    pub fn l1_hit_rate(&self) -> f64 {
        let c = &self.counters;
        c.l1_hits as f64 / (c.l1_hits + c.l1_misses).max(1) as f64
    }

    pub fn daemon_hit_rate(&self) -> f64 {
        let c = &self.counters;
        c.daemon_hits as f64 / (c.daemon_hits + c.daemon_misses).max(1) as f64
    }
}
