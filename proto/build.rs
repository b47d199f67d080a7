//! Compiles `vtex.proto` with protox (pure Rust), so no machine needs `protoc`.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=vtex.proto");
    let descriptors = protox::compile(["vtex.proto"], ["."])?;
    tonic_prost_build::configure()
        // Tile payloads are `Bytes`, so the server sends a cached tile without copying it.
        .bytes(".vtex.v1.Tile.rgba")
        .compile_fds(descriptors)?;
    Ok(())
}
