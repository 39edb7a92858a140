//! 64 `paper` episodes on one thread, median of 5, at the automatic tile size and at 1:
//! the 64-episode throughput figure (docs/performance.md); run it against an older build's
//! same example to compare the two.
use physfield_core::{evaluate, policies, Config, Scenario};
fn main() {
    let scn = Scenario::new(Config::default()).unwrap();
    let genomes: Vec<f64> = (0..64 * 19).map(|i| (i as f64 * 0.37).sin()).collect();
    let pols = policies(&scn, &genomes, 64).unwrap();
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    for tile in [None, Some(1)] {
        let mut ts = vec![];
        for _ in 0..5 {
            let t = std::time::Instant::now();
            let r = one.install(|| evaluate(&scn, &pols, &[1], tile)).unwrap();
            ts.push(t.elapsed().as_secs_f64());
            std::hint::black_box(r);
        }
        ts.sort_by(|a, b| a.total_cmp(b));
        println!("tile {tile:?}: {:.2} ms/episode (median of 5)", ts[2] / 64.0 * 1e3);
    }
}
