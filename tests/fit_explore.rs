mod fit_common;
use facetfit::brdf::ModelKind;
use facetfit::fit::{Comparison, FitOptions, fit_material};
use std::sync::atomic::AtomicBool;

#[test]
#[ignore]
fn explore() {
    let p = fit_common::ct(
        ModelKind::Std,
        [0.1, 0.2, 0.05],
        [1.0, 0.8, 0.6],
        1.5,
        0.1,
        Some(3.0),
    );
    let t = std::time::Instant::now();
    let m = fit_common::synth(&p);
    eprintln!("synth {:.2}s", t.elapsed().as_secs_f64());
    for comp in [Comparison::CellCentre, Comparison::ExactPair] {
        let opts = FitOptions {
            comparison: comp,
            ..Default::default()
        };
        let t = std::time::Instant::now();
        let fits = fit_material(&m, &opts, &|_| {}, &AtomicBool::new(false)).expect("fit");
        eprintln!("{comp:?} total {:.2}s", t.elapsed().as_secs_f64());
        for f in fits {
            eprintln!(
                "{} eps {:.3e} rmse {:.3e} n {} wall {:.3} ev {} {:?} ni {} sigma {:?} gamma {:?} ks {:?} a {:?} B {:?} C {:?} w {:?}",
                f.params.model,
                f.eps,
                f.rmse,
                f.n_pairs,
                f.wall_s,
                f.evaluations,
                f.params.rho,
                f.params.ni,
                f.params.sigma,
                f.params.gamma,
                f.params.ks,
                f.params.a,
                f.params.b,
                f.params.c,
                f.warnings
            );
        }
        let truth = facetfit::fit::score::score_params(
            &m,
            &p,
            &Default::default(),
            comp,
            Default::default(),
            Default::default(),
        )
        .expect("score");
        eprintln!(
            "truth eps {:.4e} rmse {:.3e} n {}",
            truth.eps, truth.rmse, truth.n_pairs
        );
    }
}
