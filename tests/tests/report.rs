//! The calibration report page (`report.html`) of the default job, run end to end on the
//! virtual cell through the plugin registry: well-formed, self-contained, and carrying the
//! same numbers as `report.json`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use robcal::job::Job;
use robcal::plugins::PluginRegistry;
use serde_json::Value;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

fn default_job() -> PathBuf {
    workspace().join("configs/jobs/irb2000-virtual.toml")
}

/// Runs `job_file` into a fresh temporary folder; returns the folder (kept for the process).
fn run(job_file: &Path) -> PathBuf {
    robcal_tests::run_into_temp(job_file)
}

/// The default job's outputs, run once for all tests of this file.
fn default_run() -> &'static Path {
    static OUT: OnceLock<PathBuf> = OnceLock::new();
    OUT.get_or_init(|| run(&default_job()))
}

/// One element of the page: name, attributes, children and text.
#[derive(Debug, Default)]
struct Element {
    name: String,
    attributes: BTreeMap<String, String>,
    children: Vec<Element>,
    text: String,
}

impl Element {
    fn descendants<'a>(&'a self, out: &mut Vec<&'a Element>) {
        for c in &self.children {
            out.push(c);
            c.descendants(out);
        }
    }

    /// Every descendant element with `class` among its classes.
    fn with_class(&self, class: &str) -> Vec<&Element> {
        let mut all = Vec::new();
        self.descendants(&mut all);
        all.into_iter()
            .filter(|e| {
                e.attributes
                    .get("class")
                    .is_some_and(|c| c.split_whitespace().any(|x| x == class))
            })
            .collect()
    }

    fn attr(&self, name: &str) -> &str {
        self.attributes
            .get(name)
            .unwrap_or_else(|| panic!("<{}> has no attribute {name}", self.name))
    }

    fn all_text(&self) -> String {
        let mut s = self.text.clone();
        for c in &self.children {
            s.push_str(&c.all_text());
        }
        s
    }
}

/// Decodes the five XML entities and numeric references; anything else is an error.
fn decode(text: &str, at: usize) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        let end = rest[i..]
            .find(';')
            .ok_or_else(|| format!("unterminated entity near byte {at}"))?;
        let entity = &rest[i + 1..i + end];
        let c = match entity {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            e if e.starts_with("#x") => u32::from_str_radix(&e[2..], 16)
                .ok()
                .and_then(char::from_u32)
                .ok_or_else(|| format!("bad reference &{e}; near byte {at}"))?,
            e if e.starts_with('#') => e[1..]
                .parse::<u32>()
                .ok()
                .and_then(char::from_u32)
                .ok_or_else(|| format!("bad reference &{e}; near byte {at}"))?,
            e => return Err(format!("entity &{e}; is not XML near byte {at}")),
        };
        out.push(c);
        rest = &rest[i + end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// Parses the page as XML-compatible HTML5: every element closed in order, attributes quoted,
/// only XML entities. Returns the root `<html>` element.
fn parse(page: &str) -> Result<Element, String> {
    let mut stack: Vec<Element> = vec![Element::default()];
    let mut pos = 0;
    while pos < page.len() {
        let Some(lt) = page[pos..].find('<').map(|i| pos + i) else {
            let text = decode(&page[pos..], pos)?;
            stack.last_mut().unwrap().text.push_str(&text);
            break;
        };
        let text = decode(&page[pos..lt], pos)?;
        stack.last_mut().unwrap().text.push_str(&text);
        if page[lt..].starts_with("<!--") {
            let end = page[lt..].find("-->").ok_or("unterminated comment")?;
            pos = lt + end + 3;
            continue;
        }
        if page[lt..].starts_with("<!DOCTYPE") {
            let end = page[lt..].find('>').ok_or("unterminated doctype")?;
            pos = lt + end + 1;
            continue;
        }
        let gt = page[lt..]
            .find('>')
            .map(|i| lt + i)
            .ok_or_else(|| format!("unterminated tag at byte {lt}"))?;
        let inner = &page[lt + 1..gt];
        if inner.contains('<') {
            return Err(format!("'<' inside a tag at byte {lt}"));
        }
        pos = gt + 1;
        if let Some(name) = inner.strip_prefix('/') {
            let open = stack.pop().ok_or("close without open")?;
            if open.name != name.trim() {
                return Err(format!(
                    "</{}> at byte {lt} closes <{}>",
                    name.trim(),
                    open.name
                ));
            }
            stack
                .last_mut()
                .ok_or_else(|| format!("</{name}> closes the document"))?
                .children
                .push(open);
            continue;
        }
        let self_closing = inner.ends_with('/');
        let inner = inner.trim_end_matches('/');
        let name_end = inner
            .find(|c: char| c.is_whitespace())
            .unwrap_or(inner.len());
        let mut element = Element {
            name: inner[..name_end].to_string(),
            ..Element::default()
        };
        if element.name.is_empty() || !element.name.chars().all(|c| c.is_ascii_alphanumeric()) {
            return Err(format!("bad element name {:?} at byte {lt}", element.name));
        }
        // Attributes: name="value" pairs, double-quoted, no duplicates.
        let mut rest = inner[name_end..].trim_start();
        while !rest.is_empty() {
            let eq = rest.find('=').ok_or_else(|| {
                format!("attribute without value in <{}> at byte {lt}", element.name)
            })?;
            let key = rest[..eq].trim().to_string();
            let after = &rest[eq + 1..];
            if !after.starts_with('"') {
                return Err(format!("unquoted attribute {key} at byte {lt}"));
            }
            let close = after[1..]
                .find('"')
                .ok_or_else(|| format!("unterminated attribute {key} at byte {lt}"))?;
            let value = decode(&after[1..1 + close], lt)?;
            if element.attributes.insert(key.clone(), value).is_some() {
                return Err(format!("duplicate attribute {key} at byte {lt}"));
            }
            rest = after[close + 2..].trim_start();
        }
        if self_closing {
            stack.last_mut().unwrap().children.push(element);
        } else if element.name == "style" {
            // Raw text: must hold no markup characters that an XML parser would read.
            let end = page[pos..].find("</style>").ok_or("unterminated <style>")?;
            let css = &page[pos..pos + end];
            if css.contains('<') || css.contains('&') {
                return Err("<style> holds '<' or '&'".into());
            }
            element.text = css.to_string();
            pos += end + "</style>".len();
            stack.last_mut().unwrap().children.push(element);
        } else {
            stack.push(element);
        }
    }
    if stack.len() != 1 {
        return Err(format!(
            "unclosed elements: {:?}",
            stack.iter().skip(1).map(|e| &e.name).collect::<Vec<_>>()
        ));
    }
    let mut document = stack.pop().unwrap();
    if !document.text.trim().is_empty() {
        return Err("text outside the root element".into());
    }
    if document.children.len() != 1 || document.children[0].name != "html" {
        return Err("the document must have one <html> root".into());
    }
    Ok(document.children.remove(0))
}

/// Fails on anything that would make a browser fetch from elsewhere.
fn assert_self_contained(page: &str) {
    let lower = page.to_ascii_lowercase();
    for bad in [
        "src=\"http:",
        "src=\"https:",
        "href=\"http:",
        "href=\"https:",
        "src=\"//",
        "href=\"//",
        "<script",
        "<link",
        "@import",
        "url(http",
        "url(//",
    ] {
        assert!(!lower.contains(bad), "the page references {bad}…");
    }
    let root = parse(page).expect("well-formed");
    let mut all = Vec::new();
    root.descendants(&mut all);
    for e in all {
        for (k, v) in &e.attributes {
            if k == "src" || k == "href" || k.ends_with(":href") {
                assert!(
                    v.starts_with('#'),
                    "<{}> {k}=\"{v}\" points outside the page",
                    e.name
                );
            }
        }
    }
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn checker_rejects_broken_markup() {
    assert!(parse("<html><body><p>x</body></html>").is_err());
    assert!(parse("<html><p class=x>y</p></html>").is_err());
    assert!(parse("<html>&nbsp;</html>").is_err());
    assert!(parse("<html><p>a</p></html><p></p>").is_err());
    assert!(parse("<!DOCTYPE html>\n<html><br/><p a=\"&lt;\">&#160;</p></html>\n").is_ok());
}

#[test]
fn run_writes_a_well_formed_page_next_to_the_json() {
    let out = default_run();
    let page = read(&out.join("report.html"));
    let root = parse(&page).unwrap_or_else(|e| panic!("report.html is not well-formed: {e}"));
    assert_eq!(root.attr("lang"), "en");
    // The sections the page has.
    for id in [
        "job",
        "regions",
        "held-out",
        "plan",
        "distribution",
        "vectors",
        "validation",
        "parameters",
    ] {
        assert!(
            page.contains(&format!("<section id=\"{id}\">")),
            "no section {id}"
        );
    }
    assert!(page.contains("<meta charset=\"utf-8\"/>"));
}

#[test]
fn page_has_no_external_references() {
    assert_self_contained(&read(&default_run().join("report.html")));
}

#[test]
fn bar_groups_carry_the_json_numbers() {
    let out = default_run();
    let json: Value = serde_json::from_str(&read(&out.join("report.json"))).unwrap();
    let root = parse(&read(&out.join("report.html"))).unwrap();
    let regions = json["regions"].as_array().unwrap();
    let section = root
        .with_class("chart")
        .into_iter()
        .next()
        .expect("a chart");
    let groups = section.with_class("bar-group");
    assert_eq!(groups.len(), regions.len(), "one bar group per region");
    for (g, r) in groups.iter().zip(regions) {
        assert_eq!(g.attr("data-group"), r["name"].as_str().unwrap());
        let bars = g.with_class("bar");
        assert_eq!(bars.len(), 2, "before and after bars");
        for (bar, key) in bars.iter().zip(["before", "after"]) {
            let num = |a: &str| bar.attr(a).parse::<f64>().unwrap();
            assert_eq!(num("data-mean"), r[key]["mean"].as_f64().unwrap());
            assert_eq!(num("data-std-dev"), r[key]["std_dev"].as_f64().unwrap());
            assert_eq!(
                bar.attr("data-n").parse::<u64>().unwrap(),
                r[key]["n"].as_u64().unwrap()
            );
        }
    }
    // The Eq. 8 table beside the chart shows the same Ē ± σ, rounded to µm.
    for r in regions {
        let name = r["name"].as_str().unwrap();
        let mut all = Vec::new();
        root.descendants(&mut all);
        let row = all
            .into_iter()
            .find(|e| {
                e.name == "tr" && e.attributes.get("data-region").map(String::as_str) == Some(name)
            })
            .unwrap_or_else(|| panic!("no table row for {name}"));
        let text = row.all_text();
        for key in ["before", "after"] {
            let mean = format!(
                "{:.3} ± {:.3} mm",
                r[key]["mean"].as_f64().unwrap(),
                r[key]["std_dev"].as_f64().unwrap()
            );
            assert!(text.contains(&mean), "row {name} lacks {mean}: {text}");
        }
    }
}

#[test]
fn json_carries_per_point_errors_consistent_with_eq8() {
    let json: Value = serde_json::from_str(&read(&default_run().join("report.json"))).unwrap();
    for r in json["regions"].as_array().unwrap() {
        let n = r["evaluation_points"].as_u64().unwrap() as usize;
        let points = r["points"].as_array().unwrap();
        assert_eq!(points.len(), n);
        for key in ["before", "after"] {
            let errors: Vec<f64> = r[format!("{key}_errors_mm")]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert_eq!(errors.len(), n);
            let mean = errors.iter().sum::<f64>() / n as f64;
            let expected = r[key]["mean"].as_f64().unwrap();
            assert!((mean - expected).abs() <= 1e-12 * expected.max(1.0));
            // Each magnitude is the norm of that point's error vector.
            for (e, p) in errors.iter().zip(points) {
                let v: Vec<f64> = p[format!("{key}_mm")]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                assert!((norm - e).abs() < 1e-9, "{norm} vs {e}");
            }
        }
        // Calibration helps on held-out points: the vectors are not a copy of each other.
        assert!(r["after"]["mean"].as_f64().unwrap() < r["before"]["mean"].as_f64().unwrap());
    }
}

#[test]
fn names_from_user_files_are_escaped() {
    let hostile = r#"<img src="https://example.invalid/x.png"/> & 'quoted'"#;
    let text = read(&default_job()).replace(
        "name = \"IRB2000 on the virtual cell (Ginani & Motta, Figs. 8-10)\"",
        &format!("name = {}", toml_string(hostile)),
    );
    assert!(text.contains("example.invalid"), "job name replaced");
    let dir = tempfile::tempdir().unwrap();
    let job_file = dir.path().join("hostile.toml");
    std::fs::write(&job_file, text).unwrap();
    let out = run(&job_file);
    let page = read(&out.join("report.html"));
    assert!(!page.contains("<img"), "a name was written as markup");
    assert_self_contained(&page);
    let root = parse(&page).unwrap();
    let title = root.children[0]
        .children
        .iter()
        .find(|e| e.name == "title")
        .expect("<title>");
    assert!(
        title.text.contains(hostile),
        "title reads back as the name: {}",
        title.text
    );
}

/// `s` as a TOML basic string.
fn toml_string(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

#[test]
fn identify_and_evaluate_write_pages() {
    let out = default_run();
    let registry = PluginRegistry::discover(&[]).unwrap();
    let robot = workspace().join("configs/robots/irb2000.toml");
    let dir = tempfile::tempdir().unwrap();
    let identify_html = dir.path().join("identify.html");
    let args = robcal::cmd::identify::IdentifyArgs {
        robot: robot.clone(),
        data: out.join("measurements.csv"),
        solver: "lm".into(),
        solver_settings: String::new(),
        output: None,
        report: None,
        refit: None,
        orientation_weight: 500.0,
        strict: false,
        html: Some(identify_html.clone()),
        accept_unconverged: false,
        registration_only: false,
        measurement_sigma: None,
        orientation_sigma: None,
        loss: "huber".into(),
        huber_k: robcal::identification::options::DEFAULT_HUBER_K,
        outlier_threshold: robcal::identification::options::DEFAULT_OUTLIER_THRESHOLD,
        min_singular_ratio: robcal::identification::options::DEFAULT_MIN_SINGULAR_RATIO,
        max_prior_ratio: robcal::identification::options::DEFAULT_MAX_PRIOR_RATIO,
        select: "rule".into(),
        folds: robcal::identification::options::DEFAULT_FOLDS,
        prior_mm: robcal::identification::options::DEFAULT_ASSUMED_MM,
        prior_deg: robcal::identification::options::DEFAULT_ASSUMED_DEG,
        payload_kg: None,
        payload_com: None,
        compliance: Vec::new(),
        compliance_prior: None,
        gate_folds: robcal::identification::gate::DEFAULT_FOLDS,
    };
    robcal::cmd::identify::run(&args, &registry).expect("identify runs");
    let page = read(&identify_html);
    assert_self_contained(&page);
    let root = parse(&page).unwrap();
    // One bar group per region of the measurement file (the job's five).
    assert_eq!(root.with_class("bar-group").len(), 5);
    assert!(page.contains(&robcal::report::sha256_hex(
        &std::fs::read(out.join("measurements.csv")).unwrap()
    )));
    assert!(page.contains("<section id=\"parameters\">"));

    let evaluate_html = dir.path().join("evaluate.html");
    let args = robcal::cmd::evaluate::EvaluateArgs {
        robot: out.join("calibrated.toml"),
        data: out.join("held-out.csv"),
        json: false,
        html: Some(evaluate_html.clone()),
        strict: false,
    };
    robcal::cmd::evaluate::run(&args).expect("evaluate runs");
    let page = read(&evaluate_html);
    assert_self_contained(&page);
    let root = parse(&page).unwrap();
    // "all" plus the five regions.
    assert_eq!(root.with_class("bar-group").len(), 6);
    assert!(page.contains(&robcal::report::sha256_hex(
        &std::fs::read(out.join("held-out.csv")).unwrap()
    )));
}

/// The default job's plan, made again in this process from the job file and the robot model.
fn default_plan() -> (Job, robcal::plan::Plan) {
    let job = Job::read(&default_job()).unwrap();
    let registry = PluginRegistry::discover(&[]).unwrap();
    let model = robcal::pipeline::load_model(&job, &registry).unwrap();
    let plan = robcal::plan::make_plan(&job, &model).unwrap();
    (job, plan)
}

/// The numbers of a `data-*` attribute, written separated by spaces.
fn numbers<T: std::str::FromStr>(e: &Element, name: &str) -> Vec<T> {
    e.attr(name)
        .split(' ')
        .map(|x| {
            x.parse()
                .unwrap_or_else(|_| panic!("{name}: {x:?} is no number"))
        })
        .collect()
}

/// Three numbers written as `"x y z"` in a `data-*` attribute.
fn triple(e: &Element, name: &str) -> [f64; 3] {
    numbers(e, name).try_into().expect("three numbers")
}

/// Every element named `name` below `e`.
fn named<'a>(e: &'a Element, name: &str) -> Vec<&'a Element> {
    let mut all = Vec::new();
    e.descendants(&mut all);
    all.into_iter().filter(|c| c.name == name).collect()
}

fn px(e: &Element, name: &str) -> f64 {
    e.attr(name).parse().unwrap()
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= tol)
}

/// Every point of the plan (calibration, each held-out set, validation) is in both views of its
/// region, at its position, with its orientation; each calibration point's tool axis is drawn
/// along the projection of that orientation's tool axis.
#[test]
fn plan_view_shows_every_planned_point_with_its_orientation() {
    use robcal::plan::HeldOutSet;
    use robcal::role::Role;
    let (job, plan) = default_plan();
    let root = parse(&read(&default_run().join("report.html"))).unwrap();
    let regions = root.with_class("plan-region");
    assert_eq!(regions.len(), job.volumes.len(), "one plan view per region");
    let mut calibration_points = 0;
    for (volume, region) in job.volumes.iter().zip(&regions) {
        assert_eq!(region.attr("data-region"), volume.name);
        let views = region.with_class("plan-view");
        assert_eq!(views.len(), 2, "{}: a top and a side view", volume.name);
        let planned: Vec<_> = plan
            .points
            .iter()
            .filter(|p| p.region == volume.name)
            .collect();
        let validation: Vec<_> = plan
            .validation
            .iter()
            .filter(|v| v.region == volume.name)
            .flat_map(|v| &v.targets)
            .collect();
        assert!(planned.iter().any(|p| p.role == Role::Calibration));
        for view in views {
            let axes: Vec<usize> = numbers(view, "data-axes");
            let k = px(view, "data-px-per-mm");
            let origin: Vec<f64> = numbers(view, "data-origin-px");
            let tool_px = px(view, "data-tool-px");
            let markers = view.with_class("plan-point");
            assert_eq!(
                markers.len(),
                planned.len() + validation.len(),
                "{} {}: every planned point once",
                volume.name,
                view.attr("data-view")
            );
            for p in &planned {
                let m = markers
                    .iter()
                    .find(|m| m.attributes.get("data-index") == Some(&p.index.to_string()))
                    .unwrap_or_else(|| panic!("{}: point {} not drawn", volume.name, p.index));
                let position: [f64; 3] = p.target.translation.vector.into();
                let orientation =
                    robcal_sdk::kinematics::fixed_xyz_from_rotation(&p.target.rotation)
                        .map(f64::to_degrees);
                let axis: [f64; 3] = (p.target.rotation * plan.tool_axis.into_inner()).into();
                assert!(close(triple(m, "data-position"), position, 1e-9));
                assert!(close(triple(m, "data-orientation"), orientation, 1e-9));
                assert!(close(triple(m, "data-tool-axis"), axis, 1e-12));
                let (role, set) = (m.attr("data-role"), m.attributes.get("data-set"));
                match p.role {
                    Role::Calibration => {
                        assert_eq!(role, "calibration");
                        assert_eq!(set, None);
                        calibration_points += 1;
                        // The dot at the TCP, where the view's scale puts it.
                        let dot = &named(m, "circle")[0];
                        let (cx, cy) = (
                            origin[0] + position[axes[0]] * k,
                            origin[1] - position[axes[1]] * k,
                        );
                        assert!(
                            (px(dot, "cx") - cx).abs() <= 0.06,
                            "{} vs {cx}",
                            dot.attr("cx")
                        );
                        assert!(
                            (px(dot, "cy") - cy).abs() <= 0.06,
                            "{} vs {cy}",
                            dot.attr("cy")
                        );
                        // The tool: from the TCP towards the flange, the projected axis.
                        let line = &named(m, "line")[0];
                        let dx = px(line, "x2") - px(line, "x1");
                        let dy = px(line, "y2") - px(line, "y1");
                        assert!((dx + axis[axes[0]] * tool_px).abs() <= 0.11, "dx {dx}");
                        assert!((dy - axis[axes[1]] * tool_px).abs() <= 0.11, "dy {dy}");
                    }
                    _ => {
                        assert_eq!(role, "held-out");
                        let expected = match p.held_out.unwrap() {
                            HeldOutSet::Nominal => "at_orientation",
                            HeldOutSet::Spread => "across_orientations",
                            HeldOutSet::Outside => "outside",
                        };
                        assert_eq!(set.map(String::as_str), Some(expected));
                    }
                }
            }
            let drawn: Vec<&&Element> = markers
                .iter()
                .filter(|m| m.attr("data-role") == "validation")
                .collect();
            assert_eq!(drawn.len(), validation.len());
            for (m, t) in drawn.iter().zip(&validation) {
                assert!(close(
                    triple(m, "data-position"),
                    t.translation.vector.into(),
                    1e-9
                ));
            }
        }
    }
    // Each calibration point was found in both views.
    let planned = plan.points.iter().filter(|p| p.role == Role::Calibration);
    assert_eq!(calibration_points, 2 * planned.count());
}

/// `report.json`'s plan holds the planner's own orientation design (the values it computed,
/// read back from a plan made in this process), and the page shows the same numbers.
#[test]
fn plan_design_in_the_json_and_the_page_is_the_planners() {
    let (job, plan) = default_plan();
    let out = default_run();
    let json: Value = serde_json::from_str(&read(&out.join("report.json"))).unwrap();
    let p = &json["plan"];
    assert_eq!(p["cone_deg"].as_f64().unwrap(), job.plan.cone);
    assert_eq!(p["turn_deg"].as_f64().unwrap(), job.plan.turn);
    assert_eq!(p["pool"].as_u64().unwrap() as usize, job.plan.pool);
    assert_eq!(p["criterion"], "D");
    let axis: [f64; 3] = plan.tool_axis.into_inner().into();
    assert_eq!(p["tool_axis"], serde_json::json!(axis));
    let root = parse(&read(&out.join("report.html"))).unwrap();
    let table = &root.with_class("design")[0];
    let regions = p["regions"].as_array().unwrap();
    assert_eq!(regions.len(), plan.designs.len(), "every volume has a cone");
    for (r, d) in regions.iter().zip(&plan.designs) {
        assert_eq!(r["name"].as_str().unwrap(), d.region);
        let design = &r["design"];
        assert_eq!(
            design["candidates"].as_u64().unwrap() as usize,
            d.candidates
        );
        assert_eq!(design["dimension"].as_u64().unwrap() as usize, d.dimension);
        assert_eq!(design["chosen"].as_f64().unwrap(), d.chosen);
        assert_eq!(design["random"].as_f64().unwrap(), d.random);
        assert_eq!(design["nominal_feasible"], d.nominal.is_some());
        // With the tool at the nominal orientation everywhere the pool's directions are
        // not all seen: the criterion is singular, written as null.
        if let Some(n) = d.nominal {
            assert_eq!(design["nominal"].as_f64(), n.is_finite().then_some(n));
        }
        assert!(d.chosen > d.random, "{}: the design beats random", d.region);
        // The page's row carries the same numbers and prints them to three decimals.
        let row = named(table, "tr")
            .into_iter()
            .find(|e| e.attributes.get("data-region").map(String::as_str) == Some(&d.region))
            .unwrap_or_else(|| panic!("no design row for {}", d.region));
        assert_eq!(px(row, "data-chosen"), d.chosen);
        assert_eq!(px(row, "data-random"), d.random);
        assert_eq!(
            row.attr("data-candidates").parse::<usize>().unwrap(),
            d.candidates
        );
        assert!(row.all_text().contains(&format!("{:.3}", d.chosen)));
        // Every point of the JSON is drawn in the page with the JSON's exact numbers.
        let view = root
            .with_class("plan-region")
            .into_iter()
            .find(|e| e.attr("data-region") == d.region)
            .unwrap();
        let markers = view.with_class("plan-view")[0].with_class("plan-point");
        for point in r["points"].as_array().unwrap() {
            let numbers = |key: &str| -> [f64; 3] {
                let v: Vec<f64> = point[key]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                v.try_into().unwrap()
            };
            let m = markers
                .iter()
                .find(|m| {
                    m.attr("data-role") == point["role"].as_str().unwrap()
                        && triple(m, "data-position") == numbers("position_mm")
                })
                .unwrap_or_else(|| panic!("{}: {point} not in the page", d.region));
            assert_eq!(triple(m, "data-orientation"), numbers("orientation_deg"));
            assert_eq!(triple(m, "data-tool-axis"), numbers("tool_axis"));
        }
    }
}

/// The three held-out blocks of every region are in the page with the JSON's numbers.
#[test]
fn held_out_blocks_carry_the_json_numbers() {
    let out = default_run();
    let json: Value = serde_json::from_str(&read(&out.join("report.json"))).unwrap();
    let root = parse(&read(&out.join("report.html"))).unwrap();
    let table = &root.with_class("held-out")[0];
    let rows: Vec<&Element> = named(table, "tr")
        .into_iter()
        .filter(|r| r.attributes.contains_key("data-set"))
        .collect();
    let regions = json["regions"].as_array().unwrap();
    assert_eq!(rows.len(), 3 * regions.len(), "three blocks per region");
    for r in regions {
        let name = r["name"].as_str().unwrap();
        for set in ["at_orientation", "across_orientations", "outside"] {
            let block = &r[set];
            let row = rows
                .iter()
                .find(|e| e.attr("data-region") == name && e.attr("data-set") == set)
                .unwrap_or_else(|| panic!("{name}: no {set} row"));
            assert_eq!(
                row.attr("data-points").parse::<u64>().unwrap(),
                block["points"].as_u64().unwrap()
            );
            let text = row.all_text();
            for key in ["before", "after"] {
                let mean = block[key]["mean"].as_f64().unwrap();
                let sd = block[key]["std_dev"].as_f64().unwrap();
                assert_eq!(px(row, &format!("data-{key}-mean")), mean);
                assert_eq!(px(row, &format!("data-{key}-std-dev")), sd);
                let shown = format!("{mean:.3} ± {sd:.3} mm");
                assert!(text.contains(&shown), "{name} {set} lacks {shown}: {text}");
            }
        }
    }
    // The chart beside the table: one group per region, the calibrated model per set.
    let chart = root.with_class("chart").into_iter().find(|c| {
        named(c, "title")
            .first()
            .is_some_and(|t| t.text.contains("per held-out set"))
    });
    let groups = chart.expect("the held-out chart").with_class("bar-group");
    assert_eq!(groups.len(), regions.len());
    for (g, r) in groups.iter().zip(regions) {
        let bars = g.with_class("bar");
        for (bar, set) in bars
            .iter()
            .zip(["at_orientation", "across_orientations", "outside"])
        {
            assert_eq!(
                px(bar, "data-mean"),
                r[set]["after"]["mean"].as_f64().unwrap()
            );
        }
    }
}
