//! Criterion benchmarks of the MR8 responses of a 256x128 image (the bottom half of a 256x256
//! Navcam frame): one image on one thread (latency), and a batch of 64 images through
//! `responses_batch` on rayon pools of 1 and 2 threads (throughput). Images are seeded uniform
//! noise built outside the timed loop (the cost does not depend on the content); the FFT plans
//! are built before timing. Run: `cargo bench -p downlink-texture --bench mr8`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use downlink_texture::texture::{GreyImage, Mr8};
use rand::{Rng, SeedableRng};
use std::hint::black_box;

const W: usize = 256;
const H: usize = 128;
const BATCH: usize = 64;

fn image(seed: u64) -> GreyImage {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    GreyImage::new(W, H, (0..W * H).map(|_| rng.gen::<f64>()).collect()).unwrap()
}

fn bench_single(c: &mut Criterion) {
    let mut g = c.benchmark_group("mr8_256x128");
    g.sample_size(10);
    let mr8 = Mr8::rfs();
    let img = image(1);
    mr8.responses(&img).unwrap(); // build the plan outside the timing
    g.throughput(Throughput::Elements(1));
    g.bench_function("single_image_1_thread", |b| {
        b.iter(|| black_box(mr8.responses(black_box(&img)).unwrap().data[0]))
    });
    g.bench_function("plan_and_filter_spectra", |b| {
        b.iter(|| {
            // A fresh Mr8 builds the plans and the 38 filter spectra on first use.
            let fresh = Mr8::rfs();
            black_box(fresh.responses(&img).unwrap().data[0])
        })
    });
    g.finish();
}

fn bench_batch(c: &mut Criterion) {
    let mut g = c.benchmark_group("mr8_256x128_batch64");
    g.sample_size(10);
    g.throughput(Throughput::Elements(BATCH as u64));
    let mr8 = Mr8::rfs();
    let imgs: Vec<GreyImage> = (0..BATCH as u64).map(image).collect();
    mr8.responses(&imgs[0]).unwrap();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        g.bench_with_input(BenchmarkId::new("threads", threads), &threads, |b, _| {
            b.iter(|| pool.install(|| black_box(mr8.responses_batch(&imgs).unwrap().len())))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_single, bench_batch);
criterion_main!(benches);
