//! Reading and writing files: Ouster sensor metadata, pcap/pcapng
//! recordings of UDP packets, and PLY meshes.

pub mod export;
pub mod las;
pub mod metadata;
pub mod pcap;
pub mod ply;
