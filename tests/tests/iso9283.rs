//! ISO 9283 pose accuracy and repeatability on the virtual cell, end to end: the default job's
//! `[iso9283]` stage run by the real binary, its AP and RP recomputed here from the attained
//! positions in the journal, and bad sections refused.

use std::collections::BTreeMap;

use robcal_tests::run_job as run;
use serde_json::Value;

fn default_job() -> std::path::PathBuf {
    robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual.toml")
}

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().expect("an [x, y, z] array");
    [0, 1, 2].map(|i| a[i].as_f64().expect("a number"))
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number `{key}` in {v}"))
}

/// AP_P, RP_l, l̄ and S_l of attained positions, written out from ISO 9283's definitions
/// independently of the host's code.
fn iso_position(command: [f64; 3], attained: &[[f64; 3]]) -> (f64, f64, f64, f64) {
    let n = attained.len() as f64;
    let bar: Vec<f64> = (0..3)
        .map(|k| attained.iter().map(|p| p[k]).sum::<f64>() / n)
        .collect();
    let ap = ((bar[0] - command[0]).powi(2)
        + (bar[1] - command[1]).powi(2)
        + (bar[2] - command[2]).powi(2))
    .sqrt();
    let l: Vec<f64> = attained
        .iter()
        .map(|p| {
            ((p[0] - bar[0]).powi(2) + (p[1] - bar[1]).powi(2) + (p[2] - bar[2]).powi(2)).sqrt()
        })
        .collect();
    let l_mean = l.iter().sum::<f64>() / n;
    let s_l = (l.iter().map(|x| (x - l_mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (ap, l_mean + 3.0 * s_l, l_mean, s_l)
}

/// The virtual cell: sent as they are, the poses miss by ≥ 1 mm (AP_P); compensated, by ≤ 0.3
/// mm; repeatability is the robot's and the device's, which calibration cannot change, so RP_l
/// agrees within noise. The report's AP and RP equal those recomputed from the journal.
///
/// The noise bound: RP_l = l̄ + 3·S_l from n = 30 cycles has a standard error of about
/// √(S_l²/n + 9·S_l²/(2(n − 1))) (that of the mean plus three times that of a standard
/// deviation, normal approximation); the two series are independent draws (the cell's noise is
/// a fresh draw at every visit), so their difference has σ_Δ = √(σ_u² + σ_c²), and each pose's
/// |RP_l,u − RP_l,c| must stay within 4 σ_Δ (about 0.1 mm here).
#[test]
fn iso9283_on_the_virtual_cell() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(&default_job(), dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("ISO 9283") && stdout.contains("RP_l comp."),
        "no ISO 9283 table:\n{stdout}"
    );
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    let iso = &report["iso9283"];
    let cycles = iso["cycles"].as_u64().unwrap() as usize;
    assert_eq!(cycles, 30);
    assert_eq!(iso["plane"], "C1-C2-C7-C8");
    assert_eq!(iso["volume"], "internal-600");
    let poses = iso["poses"].as_array().unwrap();
    assert_eq!(poses.len(), 5);

    // The attained positions, from the journal (role, index = cycle·5 + pose), in line order.
    let journal = std::fs::read_to_string(dir.path().join("journal.jsonl")).unwrap();
    let mut attained: BTreeMap<(String, usize), Vec<[f64; 3]>> = BTreeMap::new();
    let mut order = Vec::new();
    for line in journal.lines().skip(1) {
        let e: Value = serde_json::from_str(line).unwrap();
        let role = e["role"].as_str().unwrap();
        if !role.starts_with("iso9283-") {
            continue;
        }
        let index = e["index"].as_u64().unwrap() as usize;
        assert_eq!(e["region"], format!("iso9283-P{}", index % 5 + 1));
        order.push((role.to_string(), index));
        attained
            .entry((role.to_string(), index % 5))
            .or_default()
            .push(vec3(&e["measured"]));
    }
    // Every cycle visits P1 → P5, the uncompensated series first, each point once.
    let expected: Vec<(String, usize)> = ["iso9283-nominal", "iso9283-compensated"]
        .iter()
        .flat_map(|r| (0..5 * cycles).map(|i| (r.to_string(), i)))
        .collect();
    assert_eq!(order, expected);

    let mut checked = 0;
    for (k, pose) in poses.iter().enumerate() {
        let command = vec3(&pose["command_mm"]);
        let mut rp = Vec::new();
        for (series, role) in [
            ("uncompensated", "iso9283-nominal"),
            ("compensated", "iso9283-compensated"),
        ] {
            let reported = &iso[series]["poses"][k];
            let points = &attained[&(role.to_string(), k)];
            assert_eq!(points.len(), cycles);
            let (ap, rp_l, l_mean, s_l) = iso_position(command, points);
            for (key, ours) in [
                ("ap_p_mm", ap),
                ("rp_l_mm", rp_l),
                ("l_mean_mm", l_mean),
                ("s_l_mm", s_l),
            ] {
                let theirs = num(reported, key);
                assert!(
                    (theirs - ours).abs() < 1e-9,
                    "P{} {series} {key}: report {theirs}, recomputed {ours}",
                    k + 1
                );
                checked += 1;
            }
            // The device measures no orientation: no orientation parts.
            assert!(reported["ap_abc_deg"].is_null() && reported["rp_abc_deg"].is_null());
            rp.push((rp_l, s_l));
            if series == "uncompensated" {
                assert!(
                    ap >= 1.0,
                    "P{}: uncompensated AP_P {ap:.3} mm < 1 mm",
                    k + 1
                );
            } else {
                assert!(
                    ap <= 0.3,
                    "P{}: compensated AP_P {ap:.3} mm > 0.3 mm",
                    k + 1
                );
            }
        }
        let n = cycles as f64;
        let sigma = |s_l: f64| (s_l * s_l / n + 9.0 * s_l * s_l / (2.0 * (n - 1.0))).sqrt();
        let bound = 4.0 * (sigma(rp[0].1).powi(2) + sigma(rp[1].1).powi(2)).sqrt();
        let (u, c) = (rp[0].0, rp[1].0);
        assert!(
            (u - c).abs() <= bound,
            "P{}: RP_l {u:.4} uncompensated vs {c:.4} compensated, beyond 4σ = {bound:.4} mm",
            k + 1
        );
        // The cell does repeat imperfectly (encoder-to-arm play and the arm's noise).
        assert!(u > 0.05 && c > 0.05, "P{}: RP_l {u} / {c} mm", k + 1);
    }
    assert_eq!(checked, 5 * 2 * 4);

    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert!(
        html.contains("<section id=\"iso9283\">"),
        "no ISO 9283 section"
    );
    for p in 1..=5 {
        assert!(
            html.contains(&format!("data-pose=\"P{p}\"")),
            "no row for P{p}"
        );
    }
    // Per pose: about the command, and about the barycentre.
    assert_eq!(html.matches("class=\"chart iso9283\"").count(), 10);
}

/// A bad `[iso9283]` section stops the run before anything moves, naming the field and what
/// it expected; an unreachable pose names the pose.
#[test]
fn bad_iso9283_sections_are_refused() {
    let text = std::fs::read_to_string(default_job()).unwrap();
    let section = "[iso9283]\nvolume = \"internal-600\"\nplane = \"C1-C2-C7-C8\"\ncycles = 30\n";
    assert!(
        text.contains(section),
        "the default job's [iso9283] changed"
    );
    let dir = tempfile::tempdir().unwrap();
    for (replacement, expect) in [
        ("[iso9283]\nvolume = \"nowhere\"\n", "volume = \"nowhere\""),
        ("[iso9283]\ncycles = 1\n", "[iso9283] cycles = 1"),
        ("[iso9283]\nplane = \"C1-C3\"\n", "C1-C2-C7-C8"),
        (
            "[iso9283]\ncenter = [1100.0, 0.0, 900.0]\n",
            "[iso9283] center without side",
        ),
        (
            "[iso9283]\ncenter = [4000.0, 0.0, 900.0]\nside = 600.0\n",
            "[iso9283] pose P1",
        ),
    ] {
        let job = dir.path().join("job.toml");
        std::fs::write(
            &job,
            text.replace(section, replacement)
                .replace("out/irb2000-virtual", "out/never"),
        )
        .unwrap();
        let out = dir.path().join("out");
        let o = run(&job, &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{replacement}: accepted");
        assert!(
            err.contains("job.toml") && err.contains(expect),
            "{replacement}: {err}"
        );
        assert!(
            !out.join("journal.jsonl").exists()
                || std::fs::read_to_string(out.join("journal.jsonl"))
                    .unwrap()
                    .lines()
                    .count()
                    <= 1,
            "{replacement}: the robot moved"
        );
    }
}

/// A correction beyond the compensator's limit stops the compensated series before it moves,
/// naming the pose; the uncompensated series is on disk.
#[test]
fn a_correction_beyond_the_limit_stops_the_compensated_series() {
    let text = std::fs::read_to_string(default_job()).unwrap();
    let validation = text.find("[validation]").unwrap();
    let end = validation + text[validation..].find("\n\n").unwrap();
    let text = format!("{}{}", &text[..validation], &text[end..])
        .replace("max_correction_mm = 10.0", "max_correction_mm = 0.5");
    assert!(!text.contains("[validation]") && text.contains("max_correction_mm = 0.5"));
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("job.toml");
    std::fs::write(&job, text).unwrap();
    let out = dir.path().join("out");
    let o = run(&job, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("[iso9283] pose") && err.contains("exceeds max_correction_mm = 0.5"),
        "{err}"
    );
    let journal = std::fs::read_to_string(out.join("journal.jsonl")).unwrap();
    assert_eq!(journal.matches("\"role\":\"iso9283-nominal\"").count(), 150);
    assert!(!journal.contains("iso9283-compensated"));
}

/// The same test over the serial links (ARAP controller, ROMER stream, against simulators of
/// the same cell): 300 journaled measurements, AP ≥ 1 mm uncompensated and ≤ 0.3 mm compensated.
#[test]
fn iso9283_over_the_serial_links() {
    let serial = robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual-serial.toml");
    let text = std::fs::read_to_string(serial).unwrap();
    assert!(!text.contains("[iso9283]"));
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("serial.toml");
    std::fs::write(
        &job,
        format!("{text}\n[iso9283]\nvolume = \"internal-600\"\ncycles = 30\n"),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = run(&job, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let journal = std::fs::read_to_string(out.join("journal.jsonl")).unwrap();
    assert_eq!(journal.matches("\"role\":\"iso9283-").count(), 300);
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for k in 0..5 {
        let u = num(&report["iso9283"]["uncompensated"]["poses"][k], "ap_p_mm");
        let c = num(&report["iso9283"]["compensated"]["poses"][k], "ap_p_mm");
        assert!(u >= 1.0 && c <= 0.3, "P{}: AP_P {u:.3} → {c:.3} mm", k + 1);
    }
}
