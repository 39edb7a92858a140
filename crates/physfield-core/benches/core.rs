//! Criterion benchmarks for the budgets of the simulation-core issue: the field kernel per
//! agent–generator pair, one physics step, one `paper` episode, batch throughput, a random
//! map against a 30 s episode, and at swarm scale (160 m, 320 agents) the split solver
//! against the direct sum.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use physfield_core::{agents::Swarm, evaluate, field, run_episode, Config, Generators, Scenario};
use std::hint::black_box;

fn kernel(c: &mut Criterion) {
    let g = Generators::layout(&Config::default());
    let mut group = c.benchmark_group("kernel");
    group.throughput(Throughput::Elements(g.len() as u64));
    group.bench_function("force_484_generators", |b| {
        b.iter(|| field::force(black_box([7.3, 11.1]), &g.xs, &g.ys, &g.weights, 1.0))
    });
    group.finish();
}

fn physics_step(c: &mut Criterion) {
    let cfg = Config::default();
    let scn = Scenario::new(cfg.clone()).unwrap();
    let starts = scn.start_positions(0, &[]).unwrap();
    let mut swarm = Swarm::new(&cfg, &starts);
    let commands = vec![[0.3, -0.2]; starts.len()];
    c.bench_function("physics_step_5_agents", |b| b.iter(|| swarm.step(black_box(&commands))));
}

fn episode(c: &mut Criterion) {
    let scn = Scenario::new(Config::default()).unwrap();
    let policy = scn.policy(&[0.3; 19]).unwrap();
    let mut group = c.benchmark_group("episode");
    group.sample_size(20);
    group.bench_function("paper_120s_policy", |b| {
        b.iter(|| run_episode(&scn, Some(&policy), black_box(1), false).unwrap())
    });
    group.bench_function("paper_120s_static", |b| {
        b.iter(|| run_episode(&scn, None, black_box(1), false).unwrap())
    });
    group.finish();
}

fn batch(c: &mut Criterion) {
    let mut cfg = Config::default();
    cfg.episode.duration = 30.0;
    let scn = Scenario::new(cfg).unwrap();
    let genomes: Vec<f64> = (0..16 * 19).map(|i| (i as f64 * 0.37).sin()).collect();
    let pols = physfield_core::policies(&scn, &genomes, 16).unwrap();
    let seeds = [1u64, 2];
    let mut group = c.benchmark_group("evaluate_32_episodes_30s");
    group.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        group.bench_with_input(BenchmarkId::new("threads", threads), &threads, |b, _| {
            b.iter(|| pool.install(|| evaluate(&scn, &pols, &seeds, None).unwrap()))
        });
    }
    group.finish();
}

/// The paper world's episodes per Rapier world: 64 × 120 s episodes on one thread, in tiles
/// of K (the curve behind the automatic tile size).
fn tiles(c: &mut Criterion) {
    let scn = Scenario::new(Config::default()).unwrap();
    let genomes: Vec<f64> = (0..64 * 19).map(|i| (i as f64 * 0.37).sin()).collect();
    let pols = physfield_core::policies(&scn, &genomes, 64).unwrap();
    let seeds = [1u64];
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut group = c.benchmark_group("evaluate_64_paper_episodes_1_thread");
    group.sample_size(10);
    group.throughput(Throughput::Elements(64));
    // 32 is the most: one collision-group bit per arena.
    for tile in [1usize, 4, 8, 16, 32] {
        group.bench_with_input(BenchmarkId::new("tile", tile), &tile, |b, &tile| {
            b.iter(|| one.install(|| evaluate(&scn, &pols, &seeds, Some(tile)).unwrap()))
        });
    }
    group.finish();
}

/// A random map (1–4 boxes and circles, 1–6 m) drawn with its reachability check, beside
/// a 30 s episode on such maps: the map's share of an episode.
fn maps(c: &mut Criterion) {
    let mut cfg = Config::default();
    cfg.area.random_obstacles = Some(Default::default());
    cfg.episode.duration = 30.0;
    let scn = Scenario::new(cfg).unwrap();
    let mut group = c.benchmark_group("maps");
    let mut seed = 0;
    group.bench_function("draw_with_flood_fill", |b| {
        b.iter(|| {
            seed += 1;
            physfield_core::drawing::draw_obstacles(&scn.config, black_box(seed)).unwrap()
        })
    });
    group.sample_size(20);
    group.bench_function("episode_30s_static_field", |b| {
        b.iter(|| run_episode(&scn, None, black_box(1), false).unwrap())
    });
    group.finish();
}

/// 160 m × 160 m with 320 agents, as `swarm-30s`: one field update plus one force at
/// every agent (`field_force`), and a whole 30 s episode, split against direct.
fn swarm(c: &mut Criterion) {
    use physfield_core::config::{FieldSolver, PolicyInput::*};
    let mut cfg = Config::default();
    (cfg.area.width, cfg.area.height, cfg.agents.count) = (160.0, 160.0, 320);
    cfg.policy.inputs =
        vec![Covered, TimeSinceVisit, NearestDistance, UncoveredNearby, PreviousWeight];
    cfg.policy.neighbourhood = 3.0;
    cfg.episode.duration = 30.0;
    let direct = Scenario::new(cfg.clone()).unwrap();
    cfg.field.solver = FieldSolver::Split;
    let split = Scenario::new(cfg).unwrap();
    let agents: Vec<[f64; 2]> =
        (0..320).map(|i| [(i as f64 * 7.31) % 160.0, (i as f64 * 3.17) % 160.0]).collect();
    let weights: Vec<f64> =
        (0..split.interior_generators()).map(|i| ((i * 7919) % 201) as f64 - 100.0).collect();
    let genome: Vec<f64> = (0..22).map(|i| ((i * 37) % 11) as f64 / 5.0 - 1.0).collect();
    let mut group = c.benchmark_group("swarm_160m_320_agents");
    group.sample_size(10);
    for (name, scn) in [("split", &split), ("direct", &direct)] {
        group.bench_function(format!("field_force_{name}"), |b| {
            b.iter(|| scn.field_force(black_box(&agents), &weights).unwrap())
        });
    }
    for (name, scn) in [("split", &split), ("direct", &direct)] {
        let policy = scn.policy(&genome).unwrap();
        group.bench_function(format!("episode_30s_{name}"), |b| {
            b.iter(|| run_episode(scn, Some(&policy), black_box(1), false).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, kernel, physics_step, episode, batch, tiles, maps, swarm);
criterion_main!(benches);
