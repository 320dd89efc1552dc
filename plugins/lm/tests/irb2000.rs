//! Acceptance of `lm` with default settings, through the plugin ABI, on identifications of the
//! IRB2000 model (Table 1 of Ginani & Motta) from simulated TCP positions.

#[path = "support/irb2000.rs"]
mod irb2000;

use irb2000::{PositionFit, identifiable, model, random_delta, random_joints};
use robcal_lm::RobcalPlugin;
use robcal_sdk::testing::InProcess;
use robcal_sdk::{Solution, StopReason};

fn solve(fit: &mut PositionFit, settings: &str) -> Solution {
    let plugin = InProcess::<RobcalPlugin>::new().unwrap();
    let mut solver = plugin
        .create::<dyn robcal_sdk::Solver>("lm", settings)
        .unwrap();
    solver.solve(fit).unwrap()
}

/// All 25 error parameters minus those position data cannot separate; noise-free positions at
/// 60 random joint vectors (wrist orientations vary with them).
#[test]
fn noise_free_identification_recovers_every_identifiable_parameter() {
    let model = model();
    let joints = random_joints(model.chain(), 60, 1);
    let chain = identifiable(&model, &model.parameter_names(), &joints);
    let names: Vec<String> = chain
        .error_parameters()
        .into_iter()
        .map(|p| p.name)
        .collect();
    assert!(!names.contains(&"1.Tz".to_string()) && names.contains(&"B.Tz".to_string()));
    // Lengths within ±2 mm, angles within ±0.5° of nominal.
    let truth = random_delta(&chain, 2.0, 0.5f64.to_radians(), 2);
    let mut fit = PositionFit::simulated(&chain, &truth, joints);
    let solution = solve(&mut fit, "");
    assert!(solution.stop.is_converged(), "{:?}", solution.stop);
    let worst = solution
        .x
        .iter()
        .zip(&truth)
        .map(|(x, t)| (x - t).abs())
        .fold(0.0, f64::max);
    let held_out = PositionFit::simulated(&chain, &truth, random_joints(&chain, 200, 3));
    let error = held_out.max_position_error(&solution.x);
    eprintln!(
        "{} parameters ({} dropped), {} iterations, stop {}: largest |δ − δ_true| {worst:.2e} \
         (mm or rad), held-out position error {error:.2e} mm",
        names.len(),
        25 - names.len(),
        solution.iterations,
        solution.stop.as_str()
    );
    assert!(worst <= 1e-6, "largest parameter error {worst:e}");
    assert!(error <= 1e-6, "held-out position error {error:e} mm");
}

/// 27 poses (deg) of a 600 mm cube, orientations chosen within 30° of the tool pointing down
/// for observability, as the default job plans them.
const PLANNED_CUBE: [[f64; 6]; 27] = [
    [10.2598, 66.2851, -34.1105, 30.5173, 64.5360, -90.1821],
    [-11.7365, 70.2678, -41.5114, -5.1481, 86.1140, -70.3169],
    [0.1675, 57.8304, -40.0392, -2.3918, 101.2695, -46.6817],
    [13.8912, 53.0742, -52.2015, -26.9184, 82.5092, -36.2392],
    [15.8492, 20.1949, -3.2559, -9.4270, 46.1985, -30.5473],
    [0.7606, 24.6779, 12.0741, -19.6133, 25.7875, -51.9558],
    [-19.0715, -2.3549, 22.2070, -17.7796, 46.4598, -86.2282],
    [1.7225, -0.6843, 20.4024, -13.9157, 90.8951, -74.2879],
    [-23.6388, 10.8076, 29.8369, 32.7801, 58.0657, -97.4519],
    [-16.5871, 42.1032, 9.4384, 45.4457, 21.8358, -57.9097],
    [18.6948, 26.3495, 36.3375, 75.8130, 16.6328, -25.9440],
    [-17.0433, 21.0564, -4.2712, 25.9533, 54.3850, 47.0250],
    [-15.0957, 33.7601, -1.4610, -1.8400, 81.0835, 74.8182],
    [0.0675, 24.5645, -8.9931, -0.7612, 102.8003, 63.1189],
    [19.1106, 4.3789, 15.3923, 12.5097, 95.7326, 30.6723],
    [23.7651, 11.1330, 29.5573, -33.3421, 60.4807, -4.1014],
    [17.2584, 29.0188, 5.8142, -34.7892, 44.3120, 38.5512],
    [-19.1436, 26.1076, 36.8427, -88.0729, 12.1648, 69.4643],
    [-2.7104, 25.5949, 37.1216, -142.7106, -38.6403, 59.9500],
    [0.8893, 59.4270, -21.6248, -25.5084, 30.3028, 96.7970],
    [10.1203, 55.0919, -35.3434, 31.8305, 69.2861, 88.6629],
    [-10.9407, 60.5613, -44.7461, -16.9176, 97.6968, 53.5741],
    [-13.8857, 54.3798, -54.4356, 26.6036, 87.7293, 17.0510],
    [-1.9159, 50.1703, -47.3887, 27.9236, 88.1681, -53.8084],
    [-2.7977, 4.4295, 37.0322, 37.8127, 39.5619, 55.8790],
    [0.2054, 43.6266, 6.2700, -182.6250, -59.4323, 246.5604],
    [15.2742, 47.0779, 0.5780, 179.7672, -68.8809, -230.0207],
];

/// An exact fit started where the residuals are already at their rounding floor (a second
/// solve from the first one's answer, as a reweighting round does) is a minimum, not a stall:
/// every trust-region step is rejected by rounding, the radius collapses, and that ends on the
/// step size.
#[test]
fn an_exact_fit_restarted_at_its_answer_converges() {
    let model = model();
    let joints: Vec<Vec<f64>> = PLANNED_CUBE
        .iter()
        .map(|q| q.iter().map(|v| v.to_radians()).collect())
        .collect();
    let chain = identifiable(&model, &model.parameter_names(), &joints);
    let plugin = InProcess::<RobcalPlugin>::new().unwrap();
    for seed in 1..=12 {
        let mut truth = random_delta(&chain, 1.0, 0.3f64.to_radians(), seed);
        // The robot 2 m away and turned, as in a cell: the residuals of positions far from the
        // origin carry the rounding of their size.
        truth[..6].copy_from_slice(&[2000.0, 0.0, -600.0, 0.0035, -0.0017, 2.356]);
        let mut fit = PositionFit::simulated(&chain, &truth, joints.clone());
        fit.x0[..6].copy_from_slice(&[1999.0, 0.5, -600.5, 0.0, 0.0, 2.35]);
        let first = solve(&mut fit, "");
        assert!(first.stop.is_converged(), "seed {seed}: {:?}", first.stop);
        fit.x0 = first.x.clone();
        let mut solver = plugin.create::<dyn robcal_sdk::Solver>("lm", "").unwrap();
        let again = solver
            .solve(&mut fit)
            .unwrap_or_else(|e| panic!("seed {seed}: restarted at the exact answer: {e}"));
        assert!(again.stop.is_converged(), "seed {seed}: {:?}", again.stop);
        assert!(fit.max_position_error(&again.x) <= 1e-6, "seed {seed}");
    }
}

/// Joint offsets and the tool offset, the tool 200 mm off its nominal value: the start is far
/// from the answer, and the default settings still converge to it. The flange's offset `6.theta`
/// is left out: it only turns the tool offset about the flange axis, which the tool's own Tx and
/// Ty already express (the same TCP positions for a one-parameter family of values).
#[test]
fn joint_offset_model_converges_from_a_tool_200_mm_off() {
    let model = model();
    let mut candidates: Vec<String> = model
        .chain()
        .links
        .iter()
        .filter_map(|l| l.joint.as_ref().map(|j| l.steps[j.step].name.clone()))
        .filter(|name| name != "6.theta")
        .collect();
    candidates.extend(["6.Tx", "6.Ty", "6.Tz"].map(String::from));
    let joints = random_joints(model.chain(), 30, 4);
    let chain = identifiable(&model, &candidates, &joints);
    let names: Vec<String> = chain
        .error_parameters()
        .into_iter()
        .map(|p| p.name)
        .collect();
    let mut truth = random_delta(&chain, 0.0, 0.5f64.to_radians(), 5);
    let tool: Vec<usize> = ["6.Tx", "6.Ty", "6.Tz"]
        .iter()
        .filter_map(|t| names.iter().position(|n| n == t))
        .collect();
    assert_eq!(tool.len(), 3, "{names:?}");
    assert_eq!(names.len(), 8, "five joint offsets and the tool: {names:?}");
    // 200 mm in all: (120, −160, 0) mm.
    truth[tool[0]] = 120.0;
    truth[tool[1]] = -160.0;
    let mut fit = PositionFit::simulated(&chain, &truth, joints);
    let start_error = fit.max_position_error(&fit.x0.clone());
    let solution = solve(&mut fit, "");
    let error = fit.max_position_error(&solution.x);
    eprintln!(
        "{names:?}: start error {start_error:.1} mm, {} iterations, stop {}, final {error:.2e} mm",
        solution.iterations,
        solution.stop.as_str()
    );
    assert!(solution.stop.is_converged(), "{:?}", solution.stop);
    assert!(start_error > 150.0, "{start_error}");
    assert!(error <= 1e-6, "final position error {error:e} mm");
    for (i, (x, t)) in solution.x.iter().zip(&truth).enumerate() {
        assert!((x - t).abs() <= 1e-6, "{}: {x} vs {t}", names[i]);
    }
}

/// An iteration budget too small for the problem ends with a failed stop, never a converged
/// one: the host turns it into a failure.
#[test]
fn an_impossible_budget_is_a_failed_stop() {
    let model = model();
    let joints = random_joints(model.chain(), 60, 1);
    let chain = identifiable(&model, &model.parameter_names(), &joints);
    let mut truth = random_delta(&chain, 2.0, 0.5f64.to_radians(), 2);
    let names: Vec<String> = chain
        .error_parameters()
        .into_iter()
        .map(|p| p.name)
        .collect();
    let tx = names.iter().position(|n| n == "6.Tx").expect("6.Tx");
    truth[tx] = 200.0;
    let mut fit = PositionFit::simulated(&chain, &truth, joints);
    let solution = solve(&mut fit, "max_iterations = 3");
    assert_eq!(solution.stop, StopReason::IterationLimit);
    assert!(!solution.stop.is_converged());
    assert_eq!(solution.iterations, 3);
    // It really is not done: the fit is still off.
    assert!(fit.max_position_error(&solution.x) > 1e-3);
}

/// The normal equations accumulated over blocks of poses in parallel chunks are the dense
/// Jacobian's, and `lm` ends at the same point on both.
#[test]
fn accumulated_normal_equations_match_the_dense_jacobian() {
    use irb2000::Dense;
    use robcal_sdk::Problem;
    let model = model();
    let chain = model.chain();
    let truth = random_delta(chain, 2.0, 0.5f64.to_radians(), 2);
    // Enough poses for several blocks of rows and two chunks.
    let mut fit =
        PositionFit::simulated(chain, &truth, random_joints(chain, 1500, 6)).with_noise(0.01, 7);
    let x = vec![0.1; truth.len()];
    let blocked = fit.normal_equations(&x).unwrap();
    let dense = Dense(&mut fit).normal_equations(&x).unwrap();
    assert_eq!(blocked.residuals, dense.residuals);
    let gap = (&blocked.normal - &dense.normal).amax();
    assert!(gap <= 1e-12 * dense.normal.amax(), "JᵀJ differs by {gap:e}");
    let gap = (&blocked.gradient - &dense.gradient).amax();
    assert!(
        gap <= 1e-12 * dense.gradient.amax(),
        "Jᵀr differs by {gap:e}"
    );

    let ours = solve(&mut fit, "");
    let dense = solve_dense(&mut fit);
    assert!(ours.stop.is_converged() && dense.stop.is_converged());
    assert!((ours.cost - dense.cost).abs() <= 1e-10 * dense.cost);
    let position_gap = fit
        .joints
        .iter()
        .map(|q| (fit.chain.position(q, &ours.x) - fit.chain.position(q, &dense.x)).norm())
        .fold(0.0, f64::max);
    // Both stop within the solver's tolerances of the same minimum; the sums' order differs.
    assert!(position_gap <= 1e-7, "{position_gap:e} mm");
}

fn solve_dense(fit: &mut PositionFit) -> Solution {
    let plugin = InProcess::<RobcalPlugin>::new().unwrap();
    let mut solver = plugin.create::<dyn robcal_sdk::Solver>("lm", "").unwrap();
    solver.solve(&mut irb2000::Dense(fit)).unwrap()
}
