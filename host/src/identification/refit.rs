//! Refitting part of a calibrated model: the base after the robot was moved, the tool after a
//! tool change (the paper's last section).

use robcal_sdk::model::RobotModelFile;

/// The parameters a refit names: `base` = every step of the first link, `tool` = the
/// identified steps of the last link, otherwise a comma-separated list.
pub fn refit_parameters(model: &RobotModelFile, what: &str) -> anyhow::Result<Vec<String>> {
    let chain = model.chain();
    let names: Vec<String> = match what {
        "base" => chain
            .links
            .first()
            .map(|l| l.steps.iter().map(|s| s.name.clone()).collect())
            .unwrap_or_default(),
        "tool" => chain
            .links
            .last()
            .map(|l| {
                l.steps
                    .iter()
                    .filter(|s| s.identify)
                    .map(|s| s.name.clone())
                    .collect()
            })
            .unwrap_or_default(),
        list => list
            .split(',')
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect(),
    };
    if names.is_empty() {
        anyhow::bail!("--refit {what}: no parameters to refit");
    }
    Ok(names)
}

/// The parameters of a registration: every step of the base link and the tool point (the last
/// link's translation steps), identified in `model` or not.
pub fn registration_parameters(model: &RobotModelFile) -> anyhow::Result<Vec<String>> {
    let mut names = refit_parameters(model, "base")?;
    let every_step: Vec<String> = model
        .links()
        .iter()
        .flat_map(|l| {
            l.steps
                .iter()
                .map(move |s| format!("{}.{}", l.name, s.name))
        })
        .collect();
    let all = model.with_identified(&every_step)?;
    let all_names = all.parameter_names();
    for i in super::tool_point_parameters(all.chain()) {
        names.push(all_names[i].clone());
    }
    Ok(names)
}
