//! The outputs of many runs for the table page: a sweep's `runs.csv` and `sweep.json`, or a
//! robot zoo's `zoo.json` (`{"rows": [flat object per run, …], …}`).
//!
//! Rows are flat objects of numbers, strings, booleans and nulls, kept in their column order. A
//! row whose `out` names (relative to the table's folder) a folder holding a run's outputs links to
//! `<out>/report.html`.

use super::input::{input_err, read_json, CsvTable};
use super::run_page::has_run_outputs;
use crate::report::ReportError;
use serde::ser::{Serialize, SerializeMap, Serializer};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Which table this is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TableKind {
    /// A sweep folder (`sweep.json`, `runs.csv`).
    Sweep,
    /// A zoo folder (`zoo.json`).
    Zoo,
}

impl TableKind {
    /// Default axes (x, y) of the page's scatter plots, used when both columns exist.
    fn scatter_defaults(self) -> &'static [[&'static str; 2]] {
        match self {
            Self::Sweep => &[
                ["mismatch", "final_error"],
                ["mu_dynamic", "solve_ms_median"],
            ],
            Self::Zoo => &[
                ["solve_ms_median", "final_error"],
                ["cold_ms", "first_roll"],
            ],
        }
    }

    /// Candidates, in order, for the boolean column that colours the points and rows.
    fn outcomes(self) -> &'static [&'static str] {
        match self {
            Self::Sweep => &["success"],
            Self::Zoo => &["success", "converged"],
        }
    }
}

/// One row as an ordered list of (column, value).
#[derive(Debug, Clone)]
pub struct Row(pub Vec<(String, Value)>);

impl Serialize for Row {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// The page's description of the table (the rows travel separately).
#[derive(Debug, Clone, serde::Serialize)]
pub struct TablePage {
    /// The page's title.
    pub title: String,
    /// Sweep or zoo.
    pub kind: TableKind,
    /// Per row, the link to its run's report (`null`: outputs not kept).
    pub links: Vec<Option<String>>,
    /// Scatter axes to show first.
    pub scatter: Vec<[String; 2]>,
    /// The boolean column colouring points and rows, when present.
    pub outcome: Option<String>,
}

/// A table's inputs as read from its folder.
pub struct TableInput {
    /// What the page shows.
    pub page: TablePage,
    /// `{"rows": [...]}` as JSON text (for the zoo: `zoo.json` as written).
    pub source_json: String,
    /// The summary as written (`sweep.json`), or `null`.
    pub summary_json: String,
    /// The folders of the rows' kept outputs, in row order (`None` where none were kept).
    pub run_dirs: Vec<Option<PathBuf>>,
}

/// A CSV field as a JSON value: empty is `null`, `true`/`false` booleans, numbers where they
/// parse exactly (non-finite as `null`), text otherwise.
fn typed(field: &str) -> Value {
    match field {
        "" => Value::Null,
        "true" => Value::Bool(true),
        "false" => Value::Bool(false),
        // Integers beyond 2^53 (noise seeds) have no exact double: kept as text.
        _ if field.parse::<u64>().is_ok_and(|n| n > 1 << 53) => Value::String(field.to_owned()),
        _ => match field.parse::<f64>() {
            Ok(x) => serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number),
            Err(_) => Value::String(field.to_owned()),
        },
    }
}

/// The columns of the rows, in the order they first appear.
fn columns_of(rows: &[Row]) -> Vec<String> {
    let mut cols: Vec<String> = Vec::new();
    for r in rows {
        for (k, _) in &r.0 {
            if !cols.contains(k) {
                cols.push(k.clone());
            }
        }
    }
    cols
}

/// The rows of a sweep's `runs.csv`.
fn sweep_rows(path: &Path) -> Result<Vec<Row>, ReportError> {
    let table = CsvTable::read(path)?;
    Ok(table
        .rows
        .iter()
        .map(|r| {
            Row(table
                .names
                .iter()
                .zip(r.iter())
                .map(|(k, v)| (k.clone(), typed(v)))
                .collect())
        })
        .collect())
}

/// The rows of `zoo.json`, checked to be flat objects (keys in file order, read from the text).
fn zoo_rows(path: &Path, text: &str, value: &Value) -> Result<Vec<Row>, ReportError> {
    let rows = value["rows"]
        .as_array()
        .ok_or_else(|| input_err(path, "no array `rows`"))?;
    // serde_json's maps are sorted; the column order is read back from the text with an
    // order-keeping visitor.
    let ordered: OrderedRows =
        serde_json::from_str(text).map_err(|e| input_err(path, e.to_string()))?;
    for (i, row) in rows.iter().enumerate() {
        let obj = row
            .as_object()
            .ok_or_else(|| input_err(path, format!("rows[{i}] is not an object")))?;
        if let Some((k, _)) = obj.iter().find(|(_, v)| v.is_array() || v.is_object()) {
            return Err(input_err(
                path,
                format!("rows[{i}].{k} is not a number, string, boolean or null"),
            ));
        }
    }
    Ok(ordered.rows.into_iter().map(Row::from).collect())
}

/// `{"rows": [...]}` read keeping each row's key order.
#[derive(serde::Deserialize)]
struct OrderedRows {
    rows: Vec<OrderedRow>,
}

struct OrderedRow(Row);

impl<'de> serde::Deserialize<'de> for OrderedRow {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = OrderedRow;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut m: A,
            ) -> Result<OrderedRow, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = m.next_entry::<String, Value>()? {
                    out.push((k, v));
                }
                Ok(OrderedRow(Row(out)))
            }
        }
        d.deserialize_map(V)
    }
}

impl From<OrderedRow> for Row {
    fn from(r: OrderedRow) -> Self {
        r.0
    }
}

/// The folder of a row's kept outputs: its `out`, relative to `dir`, if it holds a run's outputs.
fn run_dir(dir: &Path, row: &Row) -> Option<PathBuf> {
    let out = row.0.iter().find(|(k, _)| k == "out")?.1.as_str()?;
    let rel = Path::new(out);
    if rel.is_absolute()
        || rel
            .components()
            .any(|c| c == std::path::Component::ParentDir)
    {
        return None;
    }
    let d = dir.join(rel);
    has_run_outputs(&d).then_some(d)
}

/// Reads the table in `dir`: `zoo.json` if present, else `sweep.json` and `runs.csv`.
pub fn read_table(dir: &Path, kind: TableKind) -> Result<TableInput, ReportError> {
    let (rows, source_json, summary_json, title) = match kind {
        TableKind::Zoo => {
            let path = dir.join("zoo.json");
            let (text, value) = read_json(&path)?;
            let rows = zoo_rows(&path, &text, &value)?;
            let title = value["name"].as_str().unwrap_or("robot zoo").to_owned();
            // The `[mpc]` variant of the run (`zoo --set`), when the file names one.
            let title = match value["variant"].as_str() {
                Some(v) => format!("{title} ({v})"),
                None => title,
            };
            (rows, text, "null".to_owned(), title)
        }
        TableKind::Sweep => {
            let (summary, value) = read_json(&dir.join("sweep.json"))?;
            let rows = sweep_rows(&dir.join("runs.csv"))?;
            let rows_text = serde_json::to_string(&rows)
                .map_err(|e| input_err(&dir.join("runs.csv"), e.to_string()))?;
            let text = format!("{{\"rows\":{rows_text}}}");
            let title = value["sweep"]["name"]
                .as_str()
                .unwrap_or("sweep")
                .to_owned();
            (rows, text, summary, title)
        }
    };
    let run_dirs: Vec<Option<PathBuf>> = rows.iter().map(|r| run_dir(dir, r)).collect();
    let columns = columns_of(&rows);
    let scatter = kind
        .scatter_defaults()
        .iter()
        .filter(|p| p.iter().all(|c| columns.iter().any(|k| k == c)))
        .map(|p| [p[0].to_owned(), p[1].to_owned()])
        .collect();
    let outcome = kind
        .outcomes()
        .iter()
        .find(|c| columns.iter().any(|k| k == *c))
        .map(|c| (*c).to_owned());
    Ok(TableInput {
        page: TablePage {
            title,
            kind,
            links: vec![None; rows.len()],
            scatter,
            outcome,
        },
        source_json,
        summary_json,
        run_dirs,
    })
}
