//! Settings parsing: defaults, the λ interval, unknown keys and wrong types.

use robcal_lm::{DampingLaw, LevenbergMarquardt, LmSettings, Scaling};

fn error(text: &str) -> String {
    LevenbergMarquardt::from_settings(text)
        .unwrap_err()
        .to_string()
}

#[test]
fn empty_text_gives_the_scaled_defaults() {
    let lm = LevenbergMarquardt::from_settings("").unwrap();
    assert_eq!(*lm.settings(), LmSettings::default());
    assert_eq!(lm.settings().mu0, 0.001);
    assert_eq!(lm.settings().scaling, Scaling::More);
    assert_eq!(lm.settings().damping, DampingLaw::TrustRegion);
    assert_eq!(lm.settings().radius_factor, 100.0);
}

#[test]
fn the_papers_law_is_a_setting() {
    let lm =
        LevenbergMarquardt::from_settings("scaling = \"identity\"\ndamping = \"eq6\"").unwrap();
    assert_eq!(lm.settings().scaling, Scaling::Identity);
    assert_eq!(lm.settings().damping, DampingLaw::Eq6);
    let msg = error("damping = \"paper\"");
    assert!(msg.contains("damping") && msg.contains("eq6"), "{msg}");
}

#[test]
fn every_key_is_read() {
    let lm = LevenbergMarquardt::from_settings(
        "lambda = 3.5\nmu0 = 0.01\nscaling = \"marquardt\"\nmax_iterations = 7\n\
         cost_tolerance = 1e-5\nstep_tolerance = 1e-6\ngradient_tolerance = 1e-7",
    )
    .unwrap();
    let s = lm.settings();
    assert_eq!(
        (s.lambda, s.mu0, s.scaling, s.max_iterations),
        (3.5, 0.01, Scaling::Marquardt, 7)
    );
    assert_eq!(
        (s.cost_tolerance, s.step_tolerance, s.gradient_tolerance),
        (1e-5, 1e-6, 1e-7)
    );
}

#[test]
fn lambda_outside_the_open_interval_is_rejected_by_name() {
    for bad in ["2.5", "10.0", "1.0", "20.0", "nan"] {
        let msg = error(&format!("lambda = {bad}"));
        assert!(
            msg.contains("`lambda`") && msg.contains("(2.5, 10)"),
            "{bad}: {msg}"
        );
    }
}

#[test]
fn unknown_keys_and_wrong_types_are_named() {
    let msg = error("lamda = 5.0");
    assert!(msg.contains("lamda") && msg.contains("solver lm"), "{msg}");
    let msg = error("lambda = 5.0\nmax_iterations = \"many\"");
    assert!(
        msg.contains("max_iterations") && msg.contains("line 2"),
        "{msg}"
    );
    let msg = error("scaling = \"diagonal\"");
    assert!(
        msg.contains("scaling") && msg.contains("marquardt"),
        "{msg}"
    );
    for bad in ["-1.0", "0.0", "1e-21", "1e13"] {
        let msg = error(&format!("mu0 = {bad}"));
        assert!(msg.contains("`mu0`") && msg.contains("1e-20"), "{msg}");
    }
    let msg = error("step_tolerance = -1e-3");
    assert!(msg.contains("`step_tolerance`"), "{msg}");
    let msg = error("max_iterations = 0");
    assert!(msg.contains("`max_iterations`"), "{msg}");
    assert!(error("lambda = ").contains("line 1"));
}
