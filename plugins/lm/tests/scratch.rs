#[path = "support/mgh.rs"]
mod mgh;
use robcal_lm::LevenbergMarquardt;
use robcal_sdk::Solver;
#[test]
fn scratch() {
    for name in ["Osborne 1", "Meyer", "Brown-Dennis"] {
        let mut p = mgh::by_name(name);
        let mut s = LevenbergMarquardt::from_settings(&std::env::var("LMSET").unwrap_or_default()).unwrap()
            .with_observer(|it| eprintln!("{} {:.12e} mu {:.3e} {}", it.index, 2.0*it.cost, it.damping, it.accepted));
        eprintln!("== {name}");
        let r = s.solve(&mut p);
        eprintln!("{:?}", r.map(|s| (s.stop, s.cost)));
    }
}
