//! The vtex contract, shared by the daemon (`vtexd`) and the client library.
//!
//! - [`pb`]: the gRPC messages and the `TextureService` client and server,
//!   generated from `vtex.proto` at build time by a pure-Rust compiler.
//! - [`tiling`]: the tile/level addressing both sides must agree on, as pure
//!   functions over numbers.
//! - [`colour`]: the tiles' colour encoding (sRGB) and its linear values.
#![forbid(unsafe_code)]

pub mod colour;
pub mod tiling;

/// Generated from `proto/vtex.proto` (package `vtex.v1`).
#[allow(missing_debug_implementations, clippy::all)]
pub mod pb {
    tonic::include_proto!("vtex.v1");
}

impl From<tiling::WrapMode> for pb::Wrap {
    fn from(mode: tiling::WrapMode) -> Self {
        match mode {
            tiling::WrapMode::Periodic => pb::Wrap::Periodic,
            tiling::WrapMode::Clamp => pb::Wrap::Clamp,
            tiling::WrapMode::Black => pb::Wrap::Black,
        }
    }
}

impl pb::Wrap {
    /// The wrap mode, or `None` for `WRAP_UNSPECIFIED`.
    pub fn mode(self) -> Option<tiling::WrapMode> {
        match self {
            pb::Wrap::Unspecified => None,
            pb::Wrap::Periodic => Some(tiling::WrapMode::Periodic),
            pb::Wrap::Clamp => Some(tiling::WrapMode::Clamp),
            pb::Wrap::Black => Some(tiling::WrapMode::Black),
        }
    }
}

impl From<tiling::TileKey> for pb::TileKey {
    fn from(key: tiling::TileKey) -> Self {
        pb::TileKey {
            texture_id: key.texture,
            level: key.level,
            x: key.x,
            y: key.y,
        }
    }
}

impl From<pb::TileKey> for tiling::TileKey {
    fn from(key: pb::TileKey) -> Self {
        tiling::TileKey {
            texture: key.texture_id,
            level: key.level,
            x: key.x,
            y: key.y,
        }
    }
}

impl pb::TextureInfo {
    /// The addressing of this texture, or why the daemon's description is unusable.
    pub fn layout(&self) -> Result<tiling::Layout, tiling::LayoutError> {
        let wrap = |w: i32| {
            pb::Wrap::try_from(w)
                .ok()
                .and_then(pb::Wrap::mode)
                .ok_or(tiling::LayoutError::Wrap(w))
        };
        tiling::Layout::new(
            self.width,
            self.height,
            self.tile_size,
            self.gutter,
            self.max_level,
            [wrap(self.wrap_u)?, wrap(self.wrap_v)?],
        )
    }
}
