//! scratch
use slipmpc::ocp::{OcpConfig, SmoothTranscription, Transcription};
use slipmpc::solver::{Continuation, ContinuationSettings, Nlp, PenaltyHessian, Silent};

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn scratch() {
    let cfg = OcpConfig {
        intervals: 12,
        ..OcpConfig::default()
    };
    let s = ContinuationSettings::default();
    let solve = |t: &mut SmoothTranscription, c: &mut Continuation| {
        let x0 = t.zero_guess();
        let r = c.solve(t, &x0, &s, &mut Silent).unwrap();
        let x = c.x().to_vec();
        (t.objective(&x), r.iterations, bits(&x))
    };
    let mut t = SmoothTranscription::new(cfg).unwrap();
    let mut c = Continuation::new(&mut t, PenaltyHessian::Exact).unwrap();
    let a = solve(&mut t, &mut c);
    let b = solve(&mut t, &mut c);
    let mut c2 = Continuation::new(&mut t, PenaltyHessian::Exact).unwrap();
    let d = solve(&mut t, &mut c2);
    let mut t3 = SmoothTranscription::new(cfg).unwrap();
    let e = solve(&mut t3, &mut c);
    println!(
        "a {} {}  b {} {}  fresh-cont {} {}  fresh-tr {} {}",
        a.0, a.1, b.0, b.1, d.0, d.1, e.0, e.1
    );
    println!(
        "a==b {} a==d {} a==e {}",
        a.2 == b.2,
        a.2 == d.2,
        a.2 == e.2
    );
}

#[test]
fn scratch_robots() {
    use slipmpc::mpc::Planner;
    use slipmpc::scenario::{settings, Scenario};
    for f in [
        "turtlebot3-burger",
        "turtlebot3-waffle",
        "pioneer-3dx",
        "husky",
        "jackal",
        "kobuki",
    ] {
        let sc = Scenario::load(format!("scenarios/robots/{f}.toml")).unwrap();
        let cfg = settings::ocp_config(&sc);
        let ps = settings::planner_settings(&sc);
        let mut p = Planner::new(cfg, &ps).unwrap();
        let a = p.solve_cold(&ps, &mut Silent).unwrap();
        let b = p.solve_cold(&ps, &mut Silent).unwrap();
        let mut p2 = Planner::new(cfg, &ps).unwrap();
        let c = p2.solve_cold(&ps, &mut Silent).unwrap();
        println!(
            "{f}: a {} {} {:?} b {} {} c {} {}  a==b {} a==c {}",
            a.objective,
            a.result.iterations,
            a.status(),
            b.objective,
            b.result.iterations,
            c.objective,
            c.result.iterations,
            bits(&a.x) == bits(&b.x),
            bits(&a.x) == bits(&c.x)
        );
    }
}

#[test]
fn scratch_zoo() {
    use slipmpc::jobs::zoo::{cases, load_robots};
    use slipmpc::mpc::Planner;
    let robots = load_robots(std::path::Path::new("scenarios/robots")).unwrap();
    let all = cases(&robots);
    let mut diffs = 0;
    for case in &all {
        let s = &case.scenario;
        let cfg = slipmpc::jobs::ocp_config(s);
        let ps = slipmpc::jobs::planner_settings(s);
        let mut p = Planner::new(cfg, &ps).unwrap();
        let a = p.solve_cold(&ps, &mut Silent).unwrap();
        let b = p.solve_cold(&ps, &mut Silent).unwrap();
        let mut norescue = ps.clone();
        norescue.rescue.clear();
        let c = p.solve_cold(&norescue, &mut Silent).unwrap();
        let mut p2 = Planner::new(cfg, &ps).unwrap();
        let d = p2.solve_cold(&norescue, &mut Silent).unwrap();
        let same = bits(&a.x) == bits(&b.x) && bits(&c.x) == bits(&d.x);
        if !same {
            diffs += 1;
        }
        println!(
            "{}: a {} {} {:?} b {} {} | c {} {:?} d {} {:?} same {}",
            case.name(),
            a.objective,
            a.result.iterations,
            a.status(),
            b.objective,
            b.result.iterations,
            c.objective,
            c.status(),
            d.objective,
            d.status(),
            same
        );
    }
    println!("diffs {diffs} of {}", all.len());
}

#[test]
fn scratch_multi() {
    use slipmpc::mpc::multistart::{solve, MultiStartSettings};
    use slipmpc::mpc::PlannerSettings;
    for (name, cfg) in [
        ("task1", OcpConfig::default()),
        ("task2", OcpConfig::paper_task2()),
    ] {
        let t = std::time::Instant::now();
        let r = solve(
            cfg,
            &PlannerSettings::default(),
            &MultiStartSettings {
                starts: std::env::var("K").map(|k| k.parse().unwrap()).unwrap_or(12),
                ..Default::default()
            },
        )
        .unwrap();
        println!(
            "{name}: winner {} J {} in {:?}",
            r.candidates[r.winner].name,
            r.plan.objective,
            t.elapsed()
        );
        for c in &r.candidates {
            println!(
                "   {:12} {:?} J {:.6} def {:.1e} it {} ms {:.0}",
                c.name, c.status, c.objective, c.max_defect, c.iterations, c.ms
            );
        }
    }
}

#[test]
fn scratch_rows() {
    use slipmpc::mpc::{Planner, PlannerSettings};
    let ps = PlannerSettings::default();
    for (name, cfg) in [
        ("task1", OcpConfig::default()),
        ("task2", OcpConfig::paper_task2()),
    ] {
        let p = cfg.params;
        let l = p.half_track;
        let tau = (l / (p.mu_dynamic * p.gravity)).sqrt();
        let m = p.total_mass();
        let md = p.mass_diagonal();
        let ind: Vec<f64> = {
            let f = [
                tau / l,
                tau / l,
                tau,
                md[0] * tau * tau / (m * l),
                md[1] * tau * tau / (m * l),
                md[2] * tau * tau / (m * l * l),
                md[3] * tau * tau / (m * l * l),
                md[4] * tau * tau / (m * l * l),
            ];
            f.iter().map(|v| v * v / tau).collect()
        };
        let variants: Vec<(&str, Vec<f64>)> = vec![
            ("indep", ind.clone()),
            ("indep-noh", ind.iter().map(|v| v * tau).collect()),
            ("u0.03", vec![0.03]),
            ("u0.1", vec![0.1]),
            ("u0.3", vec![0.3]),
            ("u3", vec![3.0]),
            ("u10", vec![10.0]),
            ("kin0.1", vec![0.1, 0.1, 0.1, 1., 1., 1., 1., 1.]),
            ("vel0.1", vec![1., 1., 1., 0.1, 0.1, 0.1, 0.1, 0.1]),
        ];
        for (v, f) in variants {
            let mut pl = Planner::new(cfg, &ps).unwrap();
            let x0 = pl.transcription().zero_guess();
            let plan = pl
                .solve_scheme_from(&ps.scheme, &x0, &f, &mut Silent)
                .unwrap();
            println!(
                "{name} {v:10} {:?} J {:.6} def {:.1e} it {}",
                plan.status(),
                plan.objective,
                plan.max_defect,
                plan.result.iterations
            );
        }
    }
}

#[test]
fn scratch_schemes() {
    use slipmpc::mpc::{Planner, PlannerSettings};
    use slipmpc::solver::{ContinuationSettings, Settings};
    let ps = PlannerSettings::default();
    let base = ContinuationSettings::default();
    let mut variants: Vec<(String, ContinuationSettings)> = vec![];
    for sch in [
        vec![0.01, 0.1, 1.0, 10.0, 100.0, 1e3, 1e4],
        vec![0.1, 1.0, 10.0, 100.0, 1e3, 1e4],
        vec![10.0, 100.0, 1e3, 1e4],
        vec![100.0, 1e3, 1e4],
        vec![1.0, 100.0, 1e4],
        vec![1e4],
        vec![1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1e3, 3e3, 1e4],
    ] {
        variants.push((
            format!("sched{:?}", sch),
            ContinuationSettings {
                schedule: sch,
                ..base.clone()
            },
        ));
    }
    for wm in [1.0, 0.01, 1e-3] {
        variants.push((
            format!("warm_mu{wm}"),
            ContinuationSettings {
                warm_mu: wm,
                ..base.clone()
            },
        ));
    }
    for tol in [1.0, 1e-2, 1e-4] {
        variants.push((
            format!("ptol{tol}"),
            ContinuationSettings {
                penalty: Settings {
                    max_iterations: 200,
                    ..Settings::loose(tol)
                },
                ..base.clone()
            },
        ));
    }
    variants.push((
        "last200".into(),
        ContinuationSettings {
            last_stage_max_iterations: 200,
            ..base.clone()
        },
    ));
    variants.push((
        "gn".into(),
        ContinuationSettings {
            form: slipmpc::solver::PenaltyForm::Primal,
            hessian: slipmpc::solver::PenaltyHessian::GaussNewton,
            ..base.clone()
        },
    ));
    variants.push((
        "primal".into(),
        ContinuationSettings {
            form: slipmpc::solver::PenaltyForm::Primal,
            ..base.clone()
        },
    ));
    for (name, cfg) in [
        ("task2", OcpConfig::paper_task2()),
        ("task1", OcpConfig::default()),
    ] {
        for (v, s) in &variants {
            let mut pl = Planner::new(cfg, &ps).unwrap();
            let x0 = pl.transcription().zero_guess();
            let plan = pl.solve_scheme_from(s, &x0, &[], &mut Silent).unwrap();
            println!(
                "{name} {v:40} {:?} J {:.6} def {:.1e} it {}",
                plan.status(),
                plan.objective,
                plan.max_defect,
                plan.result.iterations
            );
        }
    }
}

#[test]
fn scratch_guesses() {
    use slipmpc::mpc::{Planner, PlannerSettings};
    let ps = PlannerSettings::default();
    for (name, cfg) in [
        ("task2", OcpConfig::paper_task2()),
        ("task1", OcpConfig::default()),
    ] {
        let n = cfg.intervals;
        let p = cfg.params;
        let z0 = cfg.initial_state;
        let mut results = vec![];
        for d in [-4.0, -2.0, 0.0, 2.0, 4.0, 6.0, 8.0] {
            for alpha in [1.0, 0.5] {
                let mut pl = Planner::new(cfg, &ps).unwrap();
                let lay = *pl.transcription().layout();
                let mut x = pl.transcription().zero_guess();
                let xf = if cfg.free[0] {
                    z0[0] + d
                } else {
                    cfg.target[0] + d
                };
                let zf = [xf, cfg.target[1], cfg.target[2]];
                for j in 0..n {
                    x[lay.control(j)] = alpha;
                    let s = (j + 1) as f64 / n as f64;
                    let o = lay.node(j + 1).unwrap();
                    let pos = [
                        z0[0] + s * (zf[0] - z0[0]),
                        z0[1] + s * (zf[1] - z0[1]),
                        z0[2] + s * (zf[2] - z0[2]),
                    ];
                    let (sn, c) = pos[2].sin_cos();
                    let vx = (c * (zf[0] - z0[0]) + sn * (zf[1] - z0[1])) / cfg.horizon;
                    let om = (zf[2] - z0[2]) / cfg.horizon;
                    let z = [
                        pos[0],
                        pos[1],
                        pos[2],
                        vx,
                        0.0,
                        om,
                        -(vx + om * p.half_track) / p.wheel_radius,
                        -(vx - om * p.half_track) / p.wheel_radius,
                    ];
                    for i in 0..8 {
                        x[o + i] = z[i];
                    }
                }
                let plan = pl
                    .solve_scheme_from(&ps.scheme, &x, &[], &mut Silent)
                    .unwrap();
                results.push(format!(
                    "{name} d {d} a {alpha}: {:?} J {:.6} def {:.1e} it {}",
                    plan.status(),
                    plan.objective,
                    plan.max_defect,
                    plan.result.iterations
                ));
            }
        }
        // random controls, zero nodes
        let mut s: u64 = 12345;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for k in 0..12 {
            let mut pl = Planner::new(cfg, &ps).unwrap();
            let lay = *pl.transcription().layout();
            let mut x = pl.transcription().zero_guess();
            let amp = [0.1, 0.3, 1.0][k % 3] * 30.0;
            for j in 0..n {
                let c = lay.control(j);
                x[c] = rnd();
                x[c + 1] = amp * (2.0 * rnd() - 1.0);
                x[c + 2] = amp * (2.0 * rnd() - 1.0);
            }
            let plan = pl
                .solve_scheme_from(&ps.scheme, &x, &[], &mut Silent)
                .unwrap();
            results.push(format!(
                "{name} rnd{k} amp {amp}: {:?} J {:.6} def {:.1e} it {}",
                plan.status(),
                plan.objective,
                plan.max_defect,
                plan.result.iterations
            ));
        }
        for r in results {
            println!("{r}");
        }
    }
}
