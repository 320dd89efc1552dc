//! The held-out gate: an error-parameter class beyond the geometric one (joint compliance) is
//! kept only when it lowers the error on points the fit did not see by more than the noise of
//! that comparison.
//!
//! Both models — geometric only, and geometric with compliance — are fitted k times, each time
//! without one fold of the calibration points ([`super::kfold`]), and predict the left-out
//! fold. Every point thus gets one held-out error per model, e_geo,i and e_comp,i (mm). With
//! d_i = e_geo,i − e_comp,i, the class is kept when the mean d̄ exceeds twice its standard error
//! s_d/√n: an improvement the scatter of the points cannot explain. The final model is then
//! fitted on every point with the classes kept.

use robcal_sdk::kinematics::ParameterClass;
use robcal_sdk::model::RobotModelFile;

use super::kfold::folds;
use super::options::CalibrationOptions;
use super::result::{
    COMPLIANCE_UNIT, Calibration, ClassTrial, DroppedParameter, Gate, NOISE_FACTOR, ParameterResult,
};
use super::{ErrorStats, Observation, calibrate, position_errors};

/// Default number of folds.
pub const DEFAULT_FOLDS: usize = 10;

/// Calibrates `model` on `observations`; when the model identifies compliances, the held-out
/// gate first decides whether they are kept ([`Calibration::gate`]). A dropped class stays at
/// its nominal value, reported as not fitted with the gate's figures.
pub fn calibrate_gated(
    model: &RobotModelFile,
    observations: &[Observation],
    solver: &mut dyn robcal_sdk::Solver,
    options: &CalibrationOptions,
    k: usize,
) -> anyhow::Result<Calibration> {
    let parameters = model.chain().error_parameters();
    let compliance: Vec<String> = parameters
        .iter()
        .filter(|p| p.class == ParameterClass::Compliance)
        .map(|p| p.name.clone())
        .collect();
    if compliance.is_empty() {
        return calibrate(model, observations, solver, options);
    }
    let geometric = model.without_compliance_identified();
    let split = folds(observations.len(), k);
    let held_out = |m: &RobotModelFile, solver: &mut dyn robcal_sdk::Solver| {
        let mut errors = vec![0.0; observations.len()];
        for test in &split {
            let train: Vec<Observation> = (0..observations.len())
                .filter(|i| !test.contains(i))
                .map(|i| observations[i].clone())
                .collect();
            let fit = calibrate(m, &train, solver, options)?;
            let probe: Vec<Observation> = test.iter().map(|&i| observations[i].clone()).collect();
            for (&i, e) in test
                .iter()
                .zip(position_errors(m.chain(), &fit.delta, &probe))
            {
                errors[i] = e;
            }
        }
        anyhow::Ok(errors)
    };
    let geo = held_out(&geometric, solver);
    let comp = held_out(model, solver);
    let stats = |r: &anyhow::Result<Vec<f64>>| r.as_ref().ok().map(|e| ErrorStats::of(e));
    let (improvement, noise, keep, decision) = match (&geo, &comp) {
        (Ok(g), Ok(c)) => {
            let d: Vec<f64> = g.iter().zip(c).map(|(a, b)| a - b).collect();
            let n = d.len() as f64;
            let mean = d.iter().sum::<f64>() / n;
            let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
            let noise = NOISE_FACTOR * (var / n).sqrt();
            let keep = d.len() >= 2 && mean > noise;
            let decision = format!(
                "compliance {}: held-out error {} by {:.4} mm on average, {} the noise {noise:.4} mm ({NOISE_FACTOR} × standard error of the mean per-point difference)",
                if keep { "kept" } else { "dropped" },
                if mean >= 0.0 { "lowered" } else { "raised" },
                mean.abs(),
                if keep { "above" } else { "not above" },
            );
            (mean, noise, keep, decision)
        }
        (Err(e), _) | (_, Err(e)) => (
            f64::NAN,
            f64::NAN,
            false,
            format!("compliance dropped: a held-out fit failed ({e:#})"),
        ),
    };
    let gate = Gate {
        method: "k-fold".into(),
        folds: split.len(),
        points: observations.len(),
        classes: vec![
            ClassTrial {
                class: "geometric".into(),
                parameters: geometric.parameter_names(),
                kept: true,
                held_out: stats(&geo),
            },
            ClassTrial {
                class: "compliance".into(),
                parameters: compliance.clone(),
                kept: keep,
                held_out: stats(&comp),
            },
        ],
        improvement_mm: improvement,
        noise_mm: noise,
        decision,
    };
    let mut result = if keep {
        calibrate(model, observations, solver, options)?
    } else {
        let mut r = calibrate(&geometric, observations, solver, options)?;
        widen(&mut r, model, &gate);
        r
    };
    result.gate = Some(gate);
    Ok(result)
}

/// A geometric-only calibration in the layout of `model`, whose compliances come last: their δ
/// stay 0 (the nominal value), not fitted, dropped by the gate.
fn widen(result: &mut Calibration, model: &RobotModelFile, gate: &Gate) {
    let priors = model.prior_sigmas();
    for (i, p) in model.chain().error_parameters().iter().enumerate() {
        if p.class != ParameterClass::Compliance {
            continue;
        }
        result.delta.push(0.0);
        result.reference_delta.push(0.0);
        result.parameters.push(ParameterResult {
            name: p.name.clone(),
            role: robcal_sdk::kinematics::ParameterRole::Compliance,
            unit: COMPLIANCE_UNIT.into(),
            nominal: p.nominal,
            delta: 0.0,
            std_error: None,
            identifiable: false,
            at_bound: false,
            prior: priors[i],
            data_informed: None,
            weak: false,
        });
        result.dropped.push(DroppedParameter {
            name: p.name.clone(),
            reason: format!("held-out gate: {}", gate.decision),
        });
    }
}
