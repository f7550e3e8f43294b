//! Criterion benchmarks of the solver's building blocks on the paper's tasks (release build).
//!
//! * `derivatives/N=80`: objective, gradient, constraints, Jacobian and Lagrangian Hessian of the whole
//!   task-1 NLP at its solution (one interior-point iteration's evaluations);
//! * `kkt/N=80`: one block-tridiagonal KKT factorisation plus one solve;
//! * `cold/task1`, `cold/task2`: the paper's full scheme (five penalty stages and the hard stage);
//!   `cold/husky-point`, `cold/burger-point`: the same on wheel sets (a four-wheel skid-steer, a
//!   caster robot; `scenarios/*-point.toml` with their planner settings);
//! * `kkt_scaling/N`: one KKT factorisation plus solve at N = 20, 40, 80, 160, 320, 640 with h = 0.1,
//!   at the fixed point of [`slipmpc::bench::KktFixture`] (zero guess, λ = 0.1, Σ = 1e-2); the cost
//!   per iteration should grow linearly in N (`slipmpc bench` prints t(640)/t(80)).

use criterion::{criterion_group, criterion_main, Criterion};
use slipmpc::mpc::{Planner, PlannerSettings};
use slipmpc::ocp::{OcpConfig, SmoothTranscription};
use slipmpc::solver::kkt::{KktDiagonal, StageKkt};
use slipmpc::solver::{Nlp, Silent};
use std::hint::black_box;

fn task2() -> OcpConfig {
    OcpConfig::paper_task2()
}

fn solution(cfg: OcpConfig) -> (SmoothTranscription, Vec<f64>, Vec<f64>) {
    let settings = PlannerSettings::default();
    let mut planner = Planner::new(cfg, &settings).expect("valid problem");
    let plan = planner.solve_cold(&settings, &mut Silent).expect("solve");
    let t = SmoothTranscription::new(cfg).expect("valid problem");
    let m = t.num_constraints();
    (t, plan.x, vec![0.1; m])
}

fn derivatives(c: &mut Criterion) {
    let (mut t, x, lambda) = solution(OcpConfig::default());
    let (n, m) = (t.num_variables(), t.num_constraints());
    let (mut g, mut cv) = (vec![0.0; n], vec![0.0; m]);
    let mut jv = vec![0.0; t.jacobian_pattern().len()];
    let mut hv = vec![0.0; t.hessian_pattern().len()];
    c.bench_function("derivatives/N=80", |b| {
        b.iter(|| {
            let f = t.objective(black_box(&x));
            t.gradient(&x, &mut g);
            t.constraints(&x, &mut cv);
            t.jacobian_values(&x, &mut jv);
            t.hessian_values(&x, 1.0, &lambda, &mut hv);
            black_box((f, &g, &cv, &jv, &hv));
        })
    });
}

fn kkt(c: &mut Criterion) {
    let (mut t, x, lambda) = solution(OcpConfig::default());
    let (n, m) = (t.num_variables(), t.num_constraints());
    let (hp, jp) = (t.hessian_pattern(), t.jacobian_pattern());
    let mut jv = vec![0.0; jp.len()];
    let mut hv = vec![0.0; hp.len()];
    t.jacobian_values(&x, &mut jv);
    t.hessian_values(&x, 1.0, &lambda, &mut hv);
    let mut kkt = StageKkt::new(&t.stage_layout(), n, m, &hp, &jp).expect("structure");
    let sigma = vec![1e-2; n];
    let (mut rx, mut ry) = (vec![1.0; n], vec![1.0; m]);
    c.bench_function("kkt/N=80", |b| {
        b.iter(|| {
            kkt.factorize(
                &hv,
                &jv,
                KktDiagonal {
                    sigma: &sigma,
                    delta_w: 1e-4,
                    delta_c: 0.0,
                    dual: &[],
                },
            );
            rx.fill(1.0);
            ry.fill(1.0);
            kkt.solve(&mut rx, &mut ry);
            black_box((&rx, &ry));
        })
    });
}

fn cold(c: &mut Criterion) {
    let mut group = c.benchmark_group("cold");
    group.sample_size(10);
    let mut cases = vec![
        (
            "task1".to_owned(),
            OcpConfig::default(),
            PlannerSettings::default(),
        ),
        ("task2".to_owned(), task2(), PlannerSettings::default()),
    ];
    // Wheel sets beside the paper's: a four-wheel skid-steer and a caster robot.
    for name in slipmpc::bench::WHEEL_SET_CASES {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(format!("{name}.toml"));
        let s = slipmpc::scenario::Scenario::load(&path).expect("scenario");
        let (cfg, settings) = (
            slipmpc::jobs::ocp_config(&s),
            slipmpc::jobs::planner_settings(&s),
        );
        cases.push((name.to_owned(), cfg, settings));
    }
    for (name, cfg, settings) in cases {
        let mut planner = Planner::new(cfg, &settings).expect("valid problem");
        group.bench_function(name, |b| {
            b.iter(|| {
                black_box(
                    planner
                        .solve_cold(&settings, &mut Silent)
                        .expect("solve")
                        .objective,
                )
            })
        });
    }
    group.finish();
}

fn kkt_scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("kkt_scaling");
    for n in slipmpc::bench::SCALING_INTERVALS {
        let mut fixture = slipmpc::bench::KktFixture::new(n).expect("fixture");
        group.throughput(criterion::Throughput::Elements(n as u64));
        group.bench_function(format!("N={n}"), |b| {
            b.iter(|| black_box(fixture.factor_solve()))
        });
    }
    group.finish();
}

criterion_group!(benches, derivatives, kkt, cold, kkt_scaling);
criterion_main!(benches);
