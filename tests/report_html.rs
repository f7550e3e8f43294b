//! `slipmpc report`'s inputs: what reaches the page, and bad input as clear errors naming the file,
//! never a panic and never a `report.html` left behind. (The page's behaviour is tested in a real
//! browser: `tests/browser/test_report.py`.)

use slipmpc::report::html::{run_report_html, write_report, Written};
use slipmpc::report::ReportError;
use slipmpc::scenario::Scenario;
use std::fs;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("slipmpc-report-html-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

/// The page's data document (the text of `<script id="data">`).
fn page_data(html: &str) -> serde_json::Value {
    let start = html.find("id=\"data\">").unwrap() + "id=\"data\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

const SUMMARY: &str =
    r#"{"scenario": "hand-made", "plant": {"half_track": 0.5, "wheel_radius": 0.1}}"#;
const HEADER: &str = "t,x,y,theta,vx,vy,omega,w1,w2,mode1,mode2,u1,u2,alpha,brake\n";

/// A run folder with a three-sample trajectory.
fn hand_made(name: &str) -> PathBuf {
    let d = tmp(name);
    fs::write(d.join("summary.json"), SUMMARY).unwrap();
    fs::write(
        d.join("trajectory.csv"),
        format!(
            "{HEADER}0,0,0,0,1,0,0,-10,-10,rolling,rolling,1,1,1,0\n\
             0.5,0.5,0,0,1,0,0,-10,-10,rolling,sliding,1,1,1,1\n\
             1,1,0.1,0.2,1,0,0,-10,-10,sliding,rolling,1,1,NaN,0\n"
        ),
    )
    .unwrap();
    d
}

fn input_reason(e: &ReportError) -> (&Path, &str) {
    match e {
        ReportError::Input { path, reason } => (path, reason),
        other => panic!("expected an input error, got {other}"),
    }
}

/// Fails to report `dir`; checks the error names `file` and says `says`, and no page is left.
fn assert_fails(dir: &Path, file: &str, says: &str) {
    let e = write_report(dir, None).unwrap_err();
    let (path, reason) = input_reason(&e);
    assert!(
        path.ends_with(file),
        "error names {} not {file}: {e}",
        path.display()
    );
    assert!(e.to_string().contains(file), "{e}");
    assert!(reason.contains(says), "`{reason}` does not say `{says}`");
    assert!(
        !dir.join("report.html.tmp").exists(),
        "temporary page left behind"
    );
    let page = fs::read_to_string(dir.join("report.html"));
    assert!(
        page.is_err() || page.unwrap() == "old",
        "a page was written"
    );
}

#[test]
fn the_page_carries_the_trajectory_geometry_and_modes_as_read() {
    let d = hand_made("ok");
    let data = page_data(&run_report_html(&d).unwrap());
    let p = &data["page"];
    assert_eq!(p["title"], "hand-made");
    assert_eq!(p["geometry"]["half_track"], 0.5);
    assert_eq!(p["geometry"]["wheel_radius"], 0.1);
    assert_eq!(p["trajectory"]["x"], serde_json::json!([0.0, 0.5, 1.0]));
    assert_eq!(p["trajectory"]["mode2"], serde_json::json!([1, 0, 1]));
    assert_eq!(p["trajectory"]["brake"], serde_json::json!([0, 1, 0]));
    // NaN travels as null (JSON has no NaN).
    assert_eq!(
        p["trajectory"]["alpha"],
        serde_json::json!([1.0, 1.0, null])
    );
    assert!(p["plans"].is_null() && p["reference"].is_null());
    assert_eq!(p["events"], serde_json::json!([]));
    // The summary is inlined as written.
    assert_eq!(data["summary"]["plant"]["half_track"], 0.5);
}

#[test]
fn plans_are_grouped_by_step_in_time_and_node_order() {
    let d = hand_made("plans");
    fs::write(
        d.join("plans.csv"),
        "k,t,j,x,y,theta\n1,0.5,1,11,0,0\n0,0,1,1,0,0\n1,0.5,0,10,0,0\n0,0,0,0,0,0\n0,0,2,2,0,0\n",
    )
    .unwrap();
    let data = page_data(&run_report_html(&d).unwrap());
    let plans = &data["page"]["plans"];
    assert_eq!(plans.as_array().unwrap().len(), 2);
    assert_eq!(plans[0]["t"], 0.0);
    assert_eq!(plans[0]["x"], serde_json::json!([0.0, 1.0, 2.0]));
    assert_eq!(plans[1]["k"], 1);
    assert_eq!(plans[1]["x"], serde_json::json!([10.0, 11.0]));
    // Two steps starting at the same time cannot both be in force.
    fs::write(
        d.join("plans.csv"),
        "k,t,j,x,y,theta\n0,0,0,0,0,0\n1,0,0,1,0,0\n",
    )
    .unwrap();
    assert_fails(&d, "plans.csv", "starts at the time of another step");
}

#[test]
fn a_real_run_reports_its_plant_and_a_hostile_name_cannot_close_the_script() {
    let scenario = Scenario::load(Path::new("scenarios/paper-line.toml")).unwrap();
    let d = tmp("real");
    let options = slipmpc::jobs::run::RunOptions { plots: false };
    let s = slipmpc::jobs::run::run(&scenario, &d, options, &mut slipmpc::solver::Silent).unwrap();
    let summary = fs::read_to_string(d.join("summary.json")).unwrap();
    fs::write(
        d.join("summary.json"),
        summary.replacen("\"paper-line\"", "\"</script><b>x</b>\"", 1),
    )
    .unwrap();
    let html = run_report_html(&d).unwrap();
    assert_eq!(
        html.matches("</script>").count(),
        2,
        "only the page's own two scripts close"
    );
    assert!(html.contains("<title>&lt;/script&gt;&lt;b&gt;x&lt;/b&gt; · slipmpc</title>"));
    let data = page_data(&html);
    assert_eq!(data["page"]["title"], "</script><b>x</b>");
    assert_eq!(
        data["page"]["geometry"]["half_track"],
        scenario.plant.half_track
    );
    let events = data["page"]["events"].as_array().unwrap();
    assert_eq!(events.len(), s.events.len());
    // Every sample of the trajectory is on the page.
    let rows = fs::read_to_string(d.join("trajectory.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(
        data["page"]["trajectory"]["t"].as_array().unwrap().len(),
        rows
    );
    // Schema 2: the summary's layout draws the paper's wheels at (0, ∓L) with radius r, and its
    // `files` holds trajectory.csv's header.
    let (l, r) = (scenario.plant.half_track, scenario.plant.wheel_radius);
    let g = &data["page"]["geometry"]["contacts"];
    assert_eq!(g.as_array().unwrap().len(), 2);
    for (k, b) in [-l, l].into_iter().enumerate() {
        assert_eq!(g[k]["position"], serde_json::json!([0.0, b]));
        assert_eq!(g[k]["radius"], serde_json::json!(r));
        assert_eq!(g[k]["dof"], serde_json::json!(k));
        assert_eq!(g[k]["caster"], serde_json::json!(false));
    }
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["schema"], slipmpc::report::schema::SCHEMA);
    let header = fs::read_to_string(d.join("trajectory.csv")).unwrap();
    let header: Vec<&str> = header.lines().next().unwrap().split(',').collect();
    assert_eq!(
        summary["files"]["trajectory.csv"]["columns"],
        serde_json::json!(header)
    );
}

/// A wheel set's layout in `summary.json` (a Burger: two wheels and a ball caster) reaches the
/// page's geometry contact by contact; a malformed contact is an error naming the key.
#[test]
fn the_layout_draws_every_wheel_and_caster() {
    let burger = slipmpc::scenario::layout::load(Path::new(
        "scenarios/robots/wheelset/turtlebot3-burger.toml",
    ))
    .unwrap();
    let layout = slipmpc::jobs::robot::describe(&burger);
    let d = hand_made("layout");
    let mut summary: serde_json::Value = serde_json::from_str(SUMMARY).unwrap();
    summary["layout"] = serde_json::to_value(&layout).unwrap();
    fs::write(d.join("summary.json"), summary.to_string()).unwrap();
    let data = page_data(&run_report_html(&d).unwrap());
    let g = data["page"]["geometry"]["contacts"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(g.len(), layout.contacts.len());
    assert!(
        g.iter().any(|c| c["caster"] == true),
        "the Burger has a caster"
    );
    for (c, want) in g.iter().zip(&layout.contacts) {
        assert_eq!(c["name"], serde_json::json!(want.name));
        assert_eq!(c["position"], serde_json::json!(want.position));
        assert_eq!(c["caster"], serde_json::json!(want.kind == "caster"));
        if let Some(r) = want.radius {
            assert_eq!(c["radius"], serde_json::json!(r));
            let dof = layout
                .dofs
                .iter()
                .position(|x| Some(&x.name) == want.dof.as_ref());
            assert_eq!(c["dof"], serde_json::json!(dof.unwrap()));
        }
    }
    summary["layout"]["contacts"][0]["position"] = serde_json::json!([0.1]);
    fs::write(d.join("summary.json"), summary.to_string()).unwrap();
    assert_fails(&d, "summary.json", "`layout.contacts[0].position` = [0.1]");
}

#[test]
fn bad_run_folders_are_errors_naming_the_file() {
    let missing = std::env::temp_dir().join("slipmpc-report-html-no-such-folder");
    let e = write_report(&missing, None).unwrap_err();
    assert!(e.to_string().contains("no such folder"), "{e}");

    let d = hand_made("no-traj");
    fs::remove_file(d.join("trajectory.csv")).unwrap();
    assert_fails(&d, "trajectory.csv", "No such file");

    let d = hand_made("bad-number");
    fs::write(d.join("trajectory.csv"), format!("{HEADER}0,0,0,0,1,0,0,0,0,rolling,rolling,1,1,1,0\n0.1,abc,0,0,1,0,0,0,0,rolling,rolling,1,1,1,0\n")).unwrap();
    assert_fails(
        &d,
        "trajectory.csv",
        "line 3, column `x`: `abc` is not a number",
    );

    let d = hand_made("ragged");
    fs::write(d.join("trajectory.csv"), format!("{HEADER}0,0,0\n")).unwrap();
    assert_fails(&d, "trajectory.csv", "malformed CSV");

    let d = hand_made("mode");
    fs::write(
        d.join("trajectory.csv"),
        format!("{HEADER}0,0,0,0,1,0,0,0,0,flying,rolling,1,1,1,0\n"),
    )
    .unwrap();
    assert_fails(
        &d,
        "trajectory.csv",
        "column `mode1`: `flying` is not `rolling` or `sliding`",
    );

    let d = hand_made("backwards");
    fs::write(d.join("trajectory.csv"), format!("{HEADER}1,0,0,0,1,0,0,0,0,rolling,rolling,1,1,1,0\n0.5,0,0,0,1,0,0,0,0,rolling,rolling,1,1,1,0\n")).unwrap();
    assert_fails(&d, "trajectory.csv", "earlier than the line before");

    let d = hand_made("nan-pose");
    fs::write(
        d.join("trajectory.csv"),
        format!("{HEADER}0,0,NaN,0,1,0,0,0,0,rolling,rolling,1,1,1,0\n"),
    )
    .unwrap();
    assert_fails(
        &d,
        "trajectory.csv",
        "line 2, column `y`: `NaN` is not finite",
    );

    let d = hand_made("no-column");
    fs::write(d.join("trajectory.csv"), "t,x\n0,0\n").unwrap();
    assert_fails(&d, "trajectory.csv", "no column `y`");

    let d = hand_made("empty");
    fs::write(d.join("trajectory.csv"), HEADER).unwrap();
    assert_fails(&d, "trajectory.csv", "no samples");

    let d = hand_made("old-summary");
    fs::write(d.join("summary.json"), r#"{"scenario": "old"}"#).unwrap();
    assert_fails(&d, "summary.json", "no number `plant.half_track`");

    let d = hand_made("bad-json");
    fs::write(d.join("summary.json"), "{").unwrap();
    assert_fails(&d, "summary.json", "not valid JSON");

    let d = hand_made("bad-reference");
    fs::write(d.join("reference.csv"), "t,x,y\n0,0,0\n").unwrap();
    assert_fails(&d, "reference.csv", "no column `theta`");
}

#[test]
fn a_failed_report_keeps_the_previous_page() {
    let d = hand_made("keep");
    fs::write(d.join("report.html"), "old").unwrap();
    fs::write(
        d.join("events.csv"),
        "t,wheel,from,to\nsoon,1,sliding,rolling\n",
    )
    .unwrap();
    assert_fails(&d, "events.csv", "`soon` is not a number");
    assert_eq!(fs::read_to_string(d.join("report.html")).unwrap(), "old");
    fs::remove_file(d.join("events.csv")).unwrap();
    assert!(matches!(write_report(&d, None).unwrap(), Written::Run(_)));
    assert!(fs::read_to_string(d.join("report.html"))
        .unwrap()
        .starts_with("<!DOCTYPE html>"));
}

#[test]
fn sweep_rows_are_typed_and_kept_runs_are_linked() {
    let d = tmp("sweep");
    fs::write(
        d.join("sweep.json"),
        r#"{"sweep": {"name": "s"}, "runs_done": 2}"#,
    )
    .unwrap();
    fs::write(
        d.join("runs.csv"),
        "index,success,final_error,error,out\n0,true,0.01,,kept\n1,false,,plant failed,gone\n",
    )
    .unwrap();
    let kept = hand_made("sweep-kept-src");
    fs::rename(&kept, d.join("kept")).unwrap();
    let Written::Table {
        page,
        run_reports,
        skipped,
    } = write_report(&d, None).unwrap()
    else {
        panic!("a sweep folder gives a table page");
    };
    assert!(skipped.is_empty());
    assert_eq!(run_reports, vec![d.join("kept").join("report.html")]);
    assert!(d.join("kept").join("report.html").is_file());
    let data = page_data(&fs::read_to_string(page).unwrap());
    let rows = &data["source"]["rows"];
    assert_eq!(rows[0]["success"], true);
    assert_eq!(rows[0]["final_error"], 0.01);
    assert!(rows[1]["final_error"].is_null());
    assert_eq!(rows[1]["error"], "plant failed");
    assert_eq!(
        data["page"]["links"],
        serde_json::json!(["kept/report.html", null])
    );
    assert_eq!(data["page"]["kind"], "sweep");
    assert_eq!(data["summary"]["runs_done"], 2);
}

#[test]
fn zoo_rows_must_be_flat_and_outside_links_are_refused() {
    let d = tmp("zoo");
    fs::write(
        d.join("zoo.json"),
        r#"{"rows": [{"robot": "a"}, {"robot": "b", "x": [1]}]}"#,
    )
    .unwrap();
    assert_fails(
        &d,
        "zoo.json",
        "rows[1].x is not a number, string, boolean or null",
    );
    fs::write(d.join("zoo.json"), r#"{"rows": 3}"#).unwrap();
    assert_fails(&d, "zoo.json", "no array `rows`");
    let outside = hand_made("zoo-outside");
    let rel = format!("../{}", outside.file_name().unwrap().to_string_lossy());
    fs::write(
        d.join("zoo.json"),
        format!(r#"{{"rows": [{{"zeta": 1, "robot": "a", "out": "{rel}"}}, {{"robot": "b", "out": null}}]}}"#),
    )
    .unwrap();
    let Written::Table {
        page, run_reports, ..
    } = write_report(&d, None).unwrap()
    else {
        panic!("a zoo folder gives a table page");
    };
    assert!(
        run_reports.is_empty(),
        "a run outside the zoo's folder is not reported"
    );
    let html = fs::read_to_string(page).unwrap();
    // The zoo document is inlined as written, so the page keeps its column order.
    assert!(html.contains(r#"{"zeta": 1, "robot": "a""#));
    assert_eq!(
        page_data(&html)["page"]["links"],
        serde_json::json!([null, null])
    );
}
