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
