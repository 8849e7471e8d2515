//! Steady-state timing of one MR8 call (development aid): `cargo run --release -p downlink-texture
//! --example mr8_time [runs] [pool|thread] [width] [height]`; prints min, p25 and median over
//! `runs` calls (1,000 by default) on a `width x height` image (256 x 128 by default), on the
//! calling thread or (`pool`) inside a 1-thread rayon pool as the benchmark harness (`crates/downlink/examples/bench.rs`).
use downlink_texture::texture::{GreyImage, Mr8};
use rand::{Rng, SeedableRng};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1000);
    let in_pool = args.get(2).is_some_and(|a| a == "pool");
    let dim = |i: usize, d: usize| args.get(i).and_then(|a| a.parse().ok()).unwrap_or(d);
    let (w, h) = (dim(3, 256), dim(4, 128));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let img = GreyImage::new(w, h, (0..w * h).map(|_| rng.gen::<f64>()).collect()).unwrap();
    let mr8 = Mr8::rfs();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let call = || if in_pool { pool.install(|| mr8.responses(&img)) } else { mr8.responses(&img) };
    let first = call().unwrap();
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            let r = call().unwrap();
            assert_eq!(r.data.len(), first.data.len());
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    let q = |p: usize| t[(runs - 1) * p / 100];
    // FNV-1a over the bits of every value: equal digests mean bit-identical responses.
    let digest = first
        .data
        .iter()
        .fold(0xcbf29ce484222325u64, |h, v| (h ^ v.to_bits()).wrapping_mul(0x100000001b3));
    println!("min {:.2} ms  p25 {:.2}  median {:.2} ms  digest {digest:016x}", t[0], q(25), q(50));
}
