//! Reading and writing files: Ouster sensor metadata, pcap/pcapng
//! recordings of UDP packets, PLY meshes, the mesh formats read back
//! ([`import`]) and the rig calibration file.

pub mod export;
pub mod import;
pub mod las;
pub mod metadata;
pub mod pcap;
pub mod ply;
pub mod rigfile;

/// The most a text input (metadata JSON, a rig file, a centreline CSV)
/// may hold: far above any real one (a 128-beam metadata file is about
/// 100 kB), so that a wrong path (`/dev/zero`, a recording) fails at once
/// instead of filling memory.
pub const MAX_TEXT_FILE_BYTES: u64 = 64 << 20;

/// Reads `path` as UTF-8 text of at most [`MAX_TEXT_FILE_BYTES`]; a longer
/// input is an `InvalidData` error naming the limit, after reading one
/// byte past it.
pub fn read_text(path: impl AsRef<std::path::Path>) -> std::io::Result<String> {
    use std::io::Read as _;
    let file = std::fs::File::open(path)?;
    let mut text = String::new();
    file.take(MAX_TEXT_FILE_BYTES + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > MAX_TEXT_FILE_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "more than {} MiB: not a text file of this kind (the limit is MAX_TEXT_FILE_BYTES)",
                MAX_TEXT_FILE_BYTES >> 20
            ),
        ));
    }
    Ok(text)
}

/// The most a mesh file read whole (STL, OBJ, DXF, GLB) may hold: 2 GiB,
/// some 40 million triangles of binary STL, 30 times the largest scan's
/// mesh; a longer input (a link to `/dev/zero`) is refused, not read until
/// memory runs out.
pub const MAX_MESH_FILE_BYTES: u64 = 2 << 30;

/// Reads `path` whole, at most `limit` bytes; a longer input is an
/// `InvalidData` error naming the limit.
pub fn read_bounded(path: impl AsRef<std::path::Path>, limit: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read as _;
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "more than {} MiB: past the limit for this kind of file",
                limit >> 20
            ),
        ));
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    #[test]
    fn text_inputs_are_bounded() {
        let dir = std::env::temp_dir().join(format!("oramg-read-text-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let small = dir.join("small.json");
        std::fs::write(&small, "{}").unwrap();
        assert_eq!(super::read_text(&small).unwrap(), "{}");
        if std::path::Path::new("/dev/zero").exists() {
            // An endless input fails after the limit, not after memory.
            let e = super::read_text("/dev/zero").unwrap_err();
            assert!(e.to_string().contains("more than 64 MiB"), "{e}");
        }
        assert!(super::read_text(dir.join("missing.json")).is_err());
        assert_eq!(super::read_bounded(&small, 2).unwrap(), b"{}");
        let e = super::read_bounded(&small, 1).unwrap_err();
        assert!(e.to_string().contains("past the limit"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
