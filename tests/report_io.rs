//! Atomic output helpers: complete files or nothing, no temporary left behind, errors naming the
//! path.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Serialize;
use slipmpc::report::io::tmp_path;
use slipmpc::report::{
    create_output_dir, write_atomic, write_bytes, write_csv, write_csv_records, write_json,
    ReportError,
};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir()
        .join("slipmpc-report-io-tests")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[derive(Serialize)]
struct Summary {
    scenario: String,
    final_error: f64,
    first_rolling_time: [Option<f64>; 2],
}

#[test]
fn json_is_written_whole_and_no_tmp_remains() {
    let d = dir("json");
    let path = d.join("summary.json");
    let s = Summary {
        scenario: "paper-point".into(),
        final_error: 0.0037,
        first_rolling_time: [Some(0.102), None],
    };
    write_json(&path, &s).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["scenario"], "paper-point");
    assert!(v["first_rolling_time"][1].is_null());
    assert!(text.ends_with('\n'));
    assert_eq!(names(&d), vec!["summary.json"]);
    assert_eq!(tmp_path(&path), d.join("summary.json.tmp"));
}

#[test]
fn serialisation_error_writes_nothing_and_keeps_the_old_file() {
    let d = dir("json-error");
    let path = d.join("summary.json");
    // Maps with non-string keys cannot be JSON.
    let mut bad: HashMap<(i32, i32), i32> = HashMap::new();
    bad.insert((1, 2), 3);
    let err = write_json(&path, &bad).unwrap_err();
    assert!(matches!(err, ReportError::Json { .. }), "{err:?}");
    assert!(err.to_string().contains("summary.json"), "{err}");
    assert!(names(&d).is_empty());

    write_json(&path, &[1, 2, 3]).unwrap();
    let before = std::fs::read(&path).unwrap();
    assert!(write_json(&path, &bad).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), before, "old file damaged");
    assert_eq!(names(&d), vec!["summary.json"]);
}

#[test]
fn a_failing_writer_leaves_no_partial_file() {
    let d = dir("partial");
    let path = d.join("trajectory.csv");
    let err = write_atomic(&path, |w| {
        w.write_all(b"t,x\n0,1\n")?;
        Err(std::io::Error::other("interrupted"))
    })
    .unwrap_err();
    assert!(matches!(err, ReportError::Io { .. }));
    assert!(err.to_string().contains("trajectory.csv"), "{err}");
    assert!(names(&d).is_empty(), "left behind: {:?}", names(&d));

    // Over an existing file: the old content survives.
    write_bytes(&path, b"old\n").unwrap();
    assert!(write_atomic(&path, |w| {
        w.write_all(b"new, but not fin")?;
        Err(std::io::Error::other("disk full"))
    })
    .is_err());
    assert_eq!(std::fs::read(&path).unwrap(), b"old\n");
    assert_eq!(names(&d), vec!["trajectory.csv"]);
}

#[test]
fn writing_into_a_missing_or_bogus_folder_names_the_path() {
    let d = dir("bogus");
    let file = d.join("plain-file");
    std::fs::write(&file, b"x").unwrap();
    let path = file.join("summary.json");
    let err = write_json(&path, &1).unwrap_err();
    assert!(err.to_string().contains("plain-file"), "{err}");
    assert_eq!(err.path(), Some(path.as_path()));
    let err = write_bytes(&d.join("missing").join("a.txt"), b"x").unwrap_err();
    assert!(err.to_string().contains("missing"), "{err}");
    assert_eq!(names(&d), vec!["plain-file"]);
}

#[cfg(unix)]
#[test]
fn read_only_folder_fails_cleanly() {
    use std::os::unix::fs::PermissionsExt;
    let d = dir("read-only");
    let ro = d.join("ro");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    // A privileged user can write anyway; then there is nothing to test.
    let probe = ro.join("probe");
    let privileged = std::fs::write(&probe, b"x").is_ok();
    let _ = std::fs::remove_file(&probe);
    if !privileged {
        let err = write_json(&ro.join("summary.json"), &1).unwrap_err();
        assert!(err.to_string().contains("summary.json"), "{err}");
        let err = create_output_dir(&ro).unwrap_err();
        assert!(matches!(err, ReportError::OutputDir { .. }));
        assert!(err.to_string().contains("ro"), "{err}");
        assert!(names(&ro).is_empty());
    }
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn output_dir_is_created_and_checked() {
    let d = dir("outdir");
    let nested = d.join("out").join("paper-point");
    create_output_dir(&nested).unwrap();
    assert!(nested.is_dir());
    assert!(names(&nested).is_empty(), "probe file left behind");
    create_output_dir(&nested).unwrap(); // exists already: fine

    let file = d.join("not-a-folder");
    std::fs::write(&file, b"x").unwrap();
    let err = create_output_dir(&file).unwrap_err();
    assert!(matches!(err, ReportError::OutputDir { .. }), "{err:?}");
    assert!(err.to_string().contains("not-a-folder"), "{err}");
    let err = create_output_dir(&file.join("below")).unwrap_err();
    assert!(err.to_string().contains("below"), "{err}");
}

#[derive(Serialize)]
struct Row {
    t: f64,
    x: f64,
    mode: &'static str,
    brake: bool,
}

#[test]
fn csv_with_header_and_rows() {
    let d = dir("csv");
    let path = d.join("events.csv");
    let rows = vec![(0.0, "start", 1u32), (0.102, "w1 rolls", 2)];
    write_csv(&path, &["t", "event", "k"], &rows).unwrap();
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        "t,event,k\n0.0,start,1\n0.102,w1 rolls,2\n"
    );
    // Vec rows and struct rows work too.
    let p2 = d.join("numbers.csv");
    write_csv(&p2, &["a", "b"], [vec![1.5, 2.0], vec![3.0, 4.0]]).unwrap();
    assert_eq!(
        std::fs::read_to_string(&p2).unwrap(),
        "a,b\n1.5,2.0\n3.0,4.0\n"
    );
    let p3 = d.join("trajectory.csv");
    let recs = [
        Row {
            t: 0.0,
            x: 0.0,
            mode: "SS",
            brake: false,
        },
        Row {
            t: 0.1,
            x: 0.01,
            mode: "RR",
            brake: true,
        },
    ];
    write_csv_records(&p3, &recs).unwrap();
    assert_eq!(
        std::fs::read_to_string(&p3).unwrap(),
        "t,x,mode,brake\n0.0,0.0,SS,false\n0.1,0.01,RR,true\n"
    );
    write_csv(
        &d.join("struct-rows.csv"),
        &["t", "x", "mode", "brake"],
        &recs,
    )
    .unwrap();
    assert_eq!(
        std::fs::read_to_string(d.join("struct-rows.csv")).unwrap(),
        "t,x,mode,brake\n0.0,0.0,SS,false\n0.1,0.01,RR,true\n"
    );
    assert!(!names(&d).iter().any(|n| n.ends_with(".tmp")));
}

#[test]
fn csv_row_of_wrong_length_is_an_error_and_writes_nothing() {
    let d = dir("csv-bad");
    let path = d.join("runs.csv");
    let rows = vec![vec![1.0, 2.0], vec![3.0]];
    let err = write_csv(&path, &["a", "b"], &rows).unwrap_err();
    assert!(matches!(err, ReportError::Csv { .. }), "{err:?}");
    assert!(err.to_string().contains("runs.csv"), "{err}");
    assert!(names(&d).is_empty());
}
