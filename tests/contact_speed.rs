//! Timing of one `add_contributions` for a lip-sized problem: about 2000 slave nodes resting on
//! a 4000-triangle moving master. Run: `cargo test --release --test contact_speed -- --ignored
//! --nocapture`.

mod contact_common;

use contact_common::{DenseSink, plane_grid};
use lipjaw::contact::{ContactParams, NodeToSurfaceContact};
use lipjaw::fem::{ForceContributor, GradientSink};
use lipjaw::{Mat3, Vec3};
use std::time::Instant;

const MM: f64 = 1e-3;

/// Counts heap allocations, to check the step path does not allocate.
struct CountingAlloc;
static ALLOCATIONS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
unsafe impl std::alloc::GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
}
#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

/// Counts and sums what it receives, like an engine's value refill would touch it.
struct CountingSink {
    gradients: usize,
    blocks: usize,
    checksum: f64,
}
impl GradientSink for CountingSink {
    fn add_gradient(&mut self, _node: usize, g: Vec3) {
        self.gradients += 1;
        self.checksum += g.z;
    }
    fn add_hessian(&mut self, _i: usize, _j: usize, h: &Mat3) {
        self.blocks += 1;
        self.checksum += h[(2, 2)];
    }
}

#[test]
#[ignore = "timing; run in release"]
fn add_contributions_time_for_2000_slaves_on_4000_triangles() {
    let _ = DenseSink::new(0);
    // Master: 45×45 quads of 1 mm (4050 triangles), gently curved.
    let mut x = Vec::new();
    let master = plane_grid(&mut x, Vec3::zeros(), 45, 1.0 * MM, true);
    for p in x.iter_mut() {
        p.z = 0.02 * ((p.x / MM) * 0.3).sin() * MM;
    }
    let n_master = x.len();
    // Slaves: 45×45 = 2025 nodes over it, alternately just penetrating and just separated.
    let mut slaves = Vec::new();
    for j in 0..45 {
        for i in 0..45 {
            let (px, py) = ((i as f64 + 0.37) * MM, (j as f64 + 0.61) * MM);
            let z = 0.02 * ((px / MM) * 0.3).sin() * MM
                + if (i + j) % 2 == 0 { -0.01 } else { 0.05 } * MM;
            slaves.push(x.len());
            x.push(Vec3::new(px, py, z));
        }
    }
    let areas = vec![1.0 * MM * MM; slaves.len()];
    let rest = x.clone();
    let t0 = Instant::now();
    let mut c = NodeToSurfaceContact::new(
        "speed",
        slaves,
        &areas,
        &master,
        &rest,
        ContactParams::default(),
    )
    .unwrap();
    let build = t0.elapsed();
    let mut pairs = Vec::new();
    c.coupling_pairs(&mut pairs);
    let reps = 50;
    let before = ALLOCATIONS.load(std::sync::atomic::Ordering::Relaxed);
    let mut sink = CountingSink {
        gradients: 0,
        blocks: 0,
        checksum: 0.0,
    };
    let t = Instant::now();
    for r in 0..reps {
        // Move the master a little each call so every call pays a refit.
        let dz = 1e-7;
        for p in x.iter_mut().take(n_master) {
            p.z += if r % 2 == 0 { dz } else { -dz };
        }
        c.add_contributions(&x, &mut sink);
    }
    let per_call = t.elapsed().as_secs_f64() / reps as f64;
    let allocations = ALLOCATIONS.load(std::sync::atomic::Ordering::Relaxed) - before;
    println!("heap allocations in {reps} add_contributions with refit: {allocations}");
    assert_eq!(allocations, 0);
    // The same without master motion (fixed teeth): no refit.
    let t = Instant::now();
    for _ in 0..reps {
        c.add_contributions(&x, &mut sink);
    }
    let per_call_fixed = t.elapsed().as_secs_f64() / reps as f64;
    println!("fixed master: {:.2} ms/call", per_call_fixed * 1e3);
    let s = *c.stats();
    println!(
        "build {:.1} ms; add_contributions {:.2} ms/call ({} slaves, {} triangles, {} active, {} refits); {} declared pairs; checksum {:.3e}",
        build.as_secs_f64() * 1e3,
        per_call * 1e3,
        2025,
        master.triangles().len(),
        s.active,
        s.tree_refits,
        pairs.len(),
        sink.checksum
    );
    assert!(s.active > 900);
    assert_eq!(s.tree_builds, 1);
    assert_eq!(s.tree_refits, reps as u64);
}
