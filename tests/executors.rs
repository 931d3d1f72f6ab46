//! One test body for every executor this build has (the CPU reference;
//! with the `cuda` feature, CUDA in device and in mapped memory): a
//! [`Mesher`] made once meshes frame after frame — a sphere, a gallery, a
//! frame of random ranges, a frame of the wrong length (a typed error),
//! then the sphere again — each exactly as a fresh CPU run of that frame
//! does, with no statistics computed.

use oramg::pipeline::{run_frame, Backend, Engine, Mesher, PipelineError};
use oramg_cpu_ref::OwnedPlan;

/// The executors of this build.
fn engines() -> Vec<Engine> {
    let mut engines = vec![Engine::from(Backend::Cpu)];
    if cfg!(feature = "cuda") {
        for gpu_memory in [oramg_cuda::GpuMemory::Device, oramg_cuda::GpuMemory::Mapped] {
            engines.push(Engine {
                backend: Backend::Cuda,
                gpu_memory,
            });
        }
    }
    engines
}

#[test]
fn one_mesher_meshes_frame_after_frame_as_fresh_cpu_runs_do() {
    let mut rig = oramg_core::rig::Rig::thesis(16, 512, 3, 33.537).unwrap();
    rig.min_range_mm = 300;
    let rig = rig.validate().unwrap();
    let points = (rig.beams() * rig.columns() * rig.donuts()) as usize;
    let mut sphere = vec![0u32; points];
    oramg_core::sphere::synthetic_sphere_ranges(&rig, 5000.0, &mut sphere).unwrap();
    let gallery =
        oramg::sim::gallery::scan(&rig, &oramg::sim::gallery::GalleryConfig::default()).ranges;
    // Ranges from 0 (missing) to beyond the window, from a fixed LCG.
    let mut x = 12345u64;
    let random: Vec<u32> = (0..points)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 33) % 40_000) as u32
        })
        .collect();
    for engine in engines() {
        let mut mesher = Mesher::new(OwnedPlan::build(&rig).unwrap(), engine).unwrap();
        let backend = mesher.backend();
        assert_eq!(
            backend,
            if engine.backend == Backend::Cpu {
                "cpu"
            } else {
                "cuda"
            }
        );
        for (name, frame) in [
            ("sphere", &sphere),
            ("gallery", &gallery),
            ("random", &random),
        ] {
            let fresh = run_frame(OwnedPlan::build(&rig).unwrap(), frame, Backend::Cpu).unwrap();
            let f = mesher.mesh(frame).unwrap();
            let what = format!("{engine:?} {name}");
            assert!(!f.triangles.is_empty(), "{what}");
            assert_eq!(f.counts, fresh.counts, "{what}");
            assert!(f.vertices == fresh.executor.vertices(), "{what}");
            assert!(f.triangles == fresh.executor.triangles_out(), "{what}");
            assert!(
                f.vertex_of_point == fresh.executor.vertex_of_point(),
                "{what}"
            );
        }
        let short = mesher.mesh(&sphere[1..]).unwrap_err();
        assert!(
            matches!(short, PipelineError::Execute(_) | PipelineError::Backend(_)),
            "{engine:?}: {short:?}"
        );
        assert!(short.to_string().contains(&format!("{points}")), "{short}");
        // The executor is whole after the refusal.
        let again = mesher.mesh(&sphere).unwrap();
        let fresh = run_frame(OwnedPlan::build(&rig).unwrap(), &sphere, Backend::Cpu).unwrap();
        assert!(
            again.triangles == fresh.executor.triangles_out(),
            "{engine:?}"
        );
    }
}
