//! Model selection by held-out error: whole parameter sets — the registration (base and tool
//! point), the joint offsets with it, the full model, and the selection rule's own subset —
//! compared by exact k-fold cross-validation (every fold refitted from scratch, the rule's
//! subset chosen again inside each fold), over the points or over the file's sessions or
//! regions. Of the sets whose mean held-out error is within one standard error (of the mean
//! per-point difference) of the lowest, the simplest is fitted on every point — the
//! one-standard-error rule, as the selection rule leaves a parameter out.

use robcal_sdk::kinematics::ParameterRole;
use robcal_sdk::model::RobotModelFile;

use super::kfold::folds;
use super::options::{CalibrationOptions, DEFAULT_FOLDS};
use super::refit::registration_parameters;
use super::result::{
    Calibration, Candidate, CandidateComparison, DroppedParameter, ParameterResult,
};
use super::{ErrorStats, Observation, calibrate_gated, position_errors};

/// The candidate sets of `model`: name, parameters, whether the rule chooses within them.
fn candidate_sets(
    model: &RobotModelFile,
) -> anyhow::Result<Vec<(&'static str, Vec<String>, bool)>> {
    let registration = registration_parameters(model)?;
    let names = model.parameter_names();
    let roles = ParameterRole::of(model.chain());
    let mut offsets = registration.clone();
    for (n, r) in names.iter().zip(&roles) {
        if *r == ParameterRole::JointOffset && !offsets.contains(n) {
            offsets.push(n.clone());
        }
    }
    Ok(vec![
        ("registration", registration, false),
        ("joint-offsets", offsets, false),
        ("full", names.clone(), false),
        ("selected", names, true),
    ])
}

/// The test folds: one per distinct value of `groups` when it has two or more, else point i in
/// fold i mod k.
fn test_folds(n: usize, groups: Option<&[String]>, k: usize) -> (Vec<Vec<usize>>, String) {
    if let Some(g) = groups {
        let mut values: Vec<&String> = Vec::new();
        for v in g {
            if !values.contains(&v) {
                values.push(v);
            }
        }
        if values.len() >= 2 {
            let split = values
                .iter()
                .map(|v| (0..n).filter(|&i| &g[i] == *v).collect())
                .collect();
            return (split, String::new());
        }
    }
    (folds(n, k), "k-fold over points".to_string())
}

/// Calibrates `model` on `observations` with the candidate set of lowest held-out error, in
/// `gate_folds` folds (those of the compliance gate, which each candidate's fit also runs).
/// `groups` (one label per point: a session or region column, and what it is) makes the folds
/// leave one group out instead. Returns the calibration in the layout of the model
/// identifying the returned parameters (the model's own and the registration's), the
/// comparison in [`Calibration::candidates`].
pub fn calibrate_by_held_out(
    model: &RobotModelFile,
    observations: &[Observation],
    groups: Option<(&[String], &str)>,
    solver: &mut dyn robcal_sdk::Solver,
    options: &CalibrationOptions,
    gate_folds: usize,
) -> anyhow::Result<(Calibration, Vec<String>)> {
    let sets = candidate_sets(model)?;
    let k = gate_folds.max(2);
    let (split, mut method) = test_folds(observations.len(), groups.map(|g| g.0), k);
    if method.is_empty() {
        method = format!("leave one {} out", groups.map_or("group", |g| g.1));
    }
    let mut candidates = Vec::new();
    let mut per_point: Vec<Vec<f64>> = Vec::new();
    for (name, parameters, rule) in &sets {
        let m = model.with_identified(parameters)?;
        let opts = candidate_options(options, *rule);
        let mut errors = vec![0.0; observations.len()];
        let mut failure = None;
        for test in &split {
            let train: Vec<Observation> = (0..observations.len())
                .filter(|i| !test.contains(i))
                .map(|i| observations[i].clone())
                .collect();
            let probe: Vec<Observation> = test.iter().map(|&i| observations[i].clone()).collect();
            match calibrate_gated(&m, &train, solver, &opts, gate_folds) {
                Ok(fit) => {
                    for (&i, e) in test
                        .iter()
                        .zip(position_errors(m.chain(), &fit.delta, &probe))
                    {
                        errors[i] = e;
                    }
                }
                Err(e) => {
                    failure = Some(format!("{e:#}"));
                    break;
                }
            }
        }
        candidates.push(Candidate {
            name: name.to_string(),
            parameters: parameters.clone(),
            held_out: failure.is_none().then(|| ErrorStats::of(&errors)),
            failure,
            chosen: false,
        });
        per_point.push(errors);
    }
    let lowest = candidates
        .iter()
        .enumerate()
        .filter_map(|(i, c)| c.held_out.map(|h| (i, h.mean)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
        .ok_or_else(|| {
            anyhow::anyhow!(
                "--select cv: no candidate set could be fitted on every fold ({})",
                candidates
                    .iter()
                    .filter_map(|c| c.failure.as_deref().map(|f| format!("{}: {f}", c.name)))
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        })?;
    // Simplest first: registration, joint offsets, the rule's subset, full.
    let simplest_first = [0, 1, 3, 2];
    let best = simplest_first
        .into_iter()
        .find(|&i| {
            candidates[i].held_out.is_some() && within_one_error(&per_point[i], &per_point[lowest])
        })
        .unwrap_or(lowest);
    candidates[best].chosen = true;
    let chosen = &candidates[best];
    let mean = |i: usize| candidates[i].held_out.map_or(f64::NAN, |h| h.mean);
    let decision = if best == lowest {
        format!(
            "kept `{}`: held-out Ē {:.4} mm, the lowest of the {} candidates, and no simpler one within one standard error of it",
            chosen.name,
            mean(best),
            candidates.len()
        )
    } else {
        format!(
            "kept `{}`: held-out Ē {:.4} mm, within one standard error of the lowest (`{}`, {:.4} mm) and simpler",
            chosen.name,
            mean(best),
            candidates[lowest].name,
            mean(lowest)
        )
    };
    let (_, parameters, rule) = &sets[best];
    let m = model.with_identified(parameters)?;
    let fit = calibrate_gated(
        &m,
        observations,
        solver,
        &candidate_options(options, *rule),
        gate_folds,
    )?;
    // The layout the result is written in: the model's own parameters and the registration's.
    let mut layout = model.parameter_names();
    for n in &sets[0].1 {
        if !layout.contains(n) {
            layout.push(n.clone());
        }
    }
    let layout_model = model.with_identified(&layout)?;
    let mut result = widen(fit, &m, &layout_model, &chosen.name);
    result.candidates = Some(CandidateComparison {
        method,
        folds: split.len(),
        points: observations.len(),
        candidates,
        decision,
    });
    Ok((result, layout_model.parameter_names()))
}

/// Whether the mean of `errors` exceeds that of `lowest` by at most one standard error of the
/// mean per-point difference.
fn within_one_error(errors: &[f64], lowest: &[f64]) -> bool {
    let d: Vec<f64> = errors.iter().zip(lowest).map(|(a, b)| a - b).collect();
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    mean <= (var / n).sqrt()
}

/// The options a candidate is fitted with: the rule's cross-validation only for `selected`.
fn candidate_options(options: &CalibrationOptions, rule: bool) -> CalibrationOptions {
    let mut o = *options;
    if !rule {
        o.selection.folds = 0;
    } else if o.selection.folds < 2 {
        o.selection.folds = DEFAULT_FOLDS;
    }
    o
}

/// A calibration of `fitted` (a model identifying a subset of `layout`'s parameters) in the
/// layout of `layout`: the others not fitted, at nominal, dropped as not in the set `set`.
fn widen(
    fit: Calibration,
    fitted: &RobotModelFile,
    layout: &RobotModelFile,
    set: &str,
) -> Calibration {
    let names = fitted.parameter_names();
    let priors = layout.prior_sigmas();
    let roles = ParameterRole::of(layout.chain());
    let mut out = fit.clone();
    out.delta.clear();
    out.reference_delta.clear();
    out.parameters.clear();
    for (i, p) in layout.chain().error_parameters().iter().enumerate() {
        match names.iter().position(|n| *n == p.name) {
            Some(k) => {
                out.delta.push(fit.delta[k]);
                out.reference_delta.push(fit.reference_delta[k]);
                out.parameters.push(fit.parameters[k].clone());
            }
            None => {
                let deg = p.kind.is_rotation()
                    && p.class == robcal_sdk::kinematics::ParameterClass::Geometric;
                let unit = match (p.class, deg) {
                    (robcal_sdk::kinematics::ParameterClass::Compliance, _) => {
                        super::result::COMPLIANCE_UNIT
                    }
                    (_, true) => "deg",
                    _ => "mm",
                };
                out.delta.push(0.0);
                out.reference_delta.push(0.0);
                out.parameters.push(ParameterResult {
                    name: p.name.clone(),
                    role: roles[i],
                    unit: unit.into(),
                    nominal: if deg {
                        p.nominal.to_degrees()
                    } else {
                        p.nominal
                    },
                    delta: 0.0,
                    std_error: None,
                    identifiable: false,
                    at_bound: false,
                    prior: priors[i].map(|s| if deg { s.to_degrees() } else { s }),
                    data_informed: None,
                    weak: false,
                });
                out.dropped.push(DroppedParameter {
                    name: p.name.clone(),
                    reason: format!("not in the set `{set}` that --select cv kept"),
                });
            }
        }
    }
    out
}
