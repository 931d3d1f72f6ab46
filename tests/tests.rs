//! The integration tests of the `oramg` package, in one test binary (one
//! link of the library and its dependencies instead of one per file). Each
//! module is a topic; `cargo test --test tests MODULE::` runs one.

mod common;

mod captures;
mod cli;
mod demo;
mod executors;
mod exports;
mod field;
mod fine_mesh;
mod gpu;
mod hostile;
mod lever_arm;
mod live;
mod no_alloc;
mod ouster_data;
mod points;
mod profiles;
mod readme;
mod recordings;
mod render;
mod repository;
mod rig_file;
mod soak;
mod streams;
mod survey;
mod thesis_tables;
mod traverse;
mod traverse_family;
