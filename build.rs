//! Compiles the drone API (proto/) into tonic server and client code, with a descriptor set
//! for server reflection.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR")?);
    tonic_prost_build::configure()
        .file_descriptor_set_path(out.join("groundstation_descriptor.bin"))
        .compile_protos(&["proto/groundstation/v1/ingest.proto"], &["proto"])?;
    println!("cargo:rerun-if-changed=proto");
    // sqlx::migrate! embeds migrations/: a new migration file must rebuild the crate.
    println!("cargo:rerun-if-changed=migrations");
    Ok(())
}
