//! The daemon's counters, read by the `Stats` call.

use std::sync::atomic::{AtomicU64, Ordering};

use vtex_proto::pb::StatsReply;

/// A monotonic (or, for gauges, up-and-down) counter.
#[derive(Debug, Default)]
pub struct Counter(AtomicU64);

impl Counter {
    pub fn add(&self, n: u64) {
        self.0.fetch_add(n, Ordering::Relaxed);
    }
    pub fn inc(&self) {
        self.add(1);
    }
    pub fn dec(&self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
    pub fn get(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// Every counter the daemon keeps; the cache's resident size is read from the
/// cache itself.
#[derive(Debug, Default)]
pub struct Stats {
    pub open_calls: Counter,
    pub get_tiles_calls: Counter,
    pub tiles_requested: Counter,
    pub tiles_sent: Counter,
    pub tiles_rasterised: Counter,
    pub cache_hits: Counter,
    pub cache_misses: Counter,
    pub coalesced_waits: Counter,
    pub evictions: Counter,
    pub raster_errors: Counter,
    pub in_flight: Counter,
    pub raster_micros: Counter,
    pub fallback_draws: Counter,
    pub tiles_prefetched: Counter,
}

impl Stats {
    /// The counters as the wire reports them; the caller fills in the gauges
    /// it owns (resident tiles and bytes, budget, textures).
    pub fn reply(&self) -> StatsReply {
        StatsReply {
            open_calls: self.open_calls.get(),
            get_tiles_calls: self.get_tiles_calls.get(),
            tiles_requested: self.tiles_requested.get(),
            tiles_sent: self.tiles_sent.get(),
            tiles_rasterised: self.tiles_rasterised.get(),
            cache_hits: self.cache_hits.get(),
            cache_misses: self.cache_misses.get(),
            coalesced_waits: self.coalesced_waits.get(),
            evictions: self.evictions.get(),
            raster_errors: self.raster_errors.get(),
            in_flight: self.in_flight.get(),
            raster_micros: self.raster_micros.get(),
            fallback_draws: self.fallback_draws.get(),
            tiles_prefetched: self.tiles_prefetched.get(),
            ..StatsReply::default()
        }
    }
}
