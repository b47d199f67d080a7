//! The vtex client: the library a renderer's shader plug-in loads (C ABI in
//! `include/vtex.h`, Rust API here). Per shading grid it binds a texture, then
//! looks up a batch of quads: footprint → level → tile keys → in-process cache
//! (L1) → one `GetTiles` request for the misses → filtering in-process.
//!
//! - [`footprint`]: quad → axes → level and probe count (pure math).
//! - [`filter`]: point, bilinear, trilinear, box, gaussian and reference over
//!   any [`TileSource`]; [`colour`]: sRGB decoding, filtering in linear light.
//! - [`source`], [`pyramid`]: which tile a texel rectangle is read from.
//! - [`bitmap`]: the bitmap baseline, a mip-mapped bitmap cut into tiles.
//! - [`cache`]: the L1, shared by threads, bounded in bytes.
//! - [`batch`]: one grid's lookups with at most one request; `wide`: its
//!   side-by-side loops compiled again for AVX2, chosen at run time.
//! - [`client`]: the connection (own runtime, deadlines, fork detection).
//! - [`error`]: typed errors and their C status codes.
//! - `ffi`: the C ABI, the only unsafe code.
#![deny(unsafe_code)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod batch;
pub mod bitmap;
pub mod cache;
pub mod client;
pub mod error;
#[allow(unsafe_code)]
mod ffi;
pub mod filter;
pub mod footprint;
pub mod pyramid;
pub mod source;
mod wide;

pub use client::{Client, ClientStats, Options, Texture};
pub use colour::Output;
pub use error::{Error, Status};
pub use filter::{Filter, Settings};
pub use footprint::{Footprint, Quad};
pub use source::TileSource;
pub use vtex_proto::{colour, tiling};
