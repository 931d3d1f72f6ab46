//! Reading and writing files: Ouster sensor metadata, pcap/pcapng
//! recordings of UDP packets, PLY meshes and the rig calibration file.

pub mod export;
pub mod las;
pub mod metadata;
pub mod pcap;
pub mod ply;
pub mod rigfile;
