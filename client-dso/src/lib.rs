//! The vtex client library (C ABI). Filled in by the client issue; for now it
//! only re-exports the shared contract so the workspace layout is in place.
#![forbid(unsafe_code)]

pub use vtex_proto::tiling;
