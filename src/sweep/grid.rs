//! `[grid]`: sweeps over a cartesian product of parameter values, not only random draws.
//!
//! ```toml
//! [grid]
//! mu_dynamic = [0.4, 0.5, 0.6, 0.7, 0.8]   # the plant's μ_d
//! theta = [-0.6, -0.3, 0.0, 0.3, 0.6]      # the initial heading (any state name)
//! ```
//!
//! One or two keys (the axes of the heat map), each a strictly increasing list of finite numbers.
//! A key is a state name (`x y theta vx vy omega w1 w2`: that component of the initial state),
//! `mu_dynamic` (the plant's μ_d; μ_s = μ_d + the offset as usual) or `mu_static_offset`. A key of
//! the grid may not also be drawn (`[initial]`, `[friction]`). The axes are in alphabetical order
//! of their keys; point `p` of the `G = n_1 n_2` points has indices `(p / n_2, p mod n_2)` (the
//! first axis varies slowest).
//!
//! **Runs.** `runs` defaults to `G` and must be a multiple of it: run `i` sits at grid point
//! `i mod G`, and its other parameters are drawn from `(seed, i)` as in any sweep, so `runs = r G`
//! gives every point `r` different draws of the other ranges (noise, pushes, …).
//!
//! **Outputs.** `sweep.json` gets a `grid` block (per point: runs, successes, success rate, median
//! and largest final error) and the folder a `grid.png` heat map of success rate and median final
//! error over the grid ([`crate::report::grid_plot`]).

use super::summary::quantile_sorted;
use super::RunRow;
use crate::model::{NX, STATE_NAMES};
use crate::report::{GridPlotAxis, GridPlotCell, GridPlotData};
use crate::scenario::input::invalid;
use crate::scenario::InputError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Most values along one axis.
pub const MAX_AXIS_VALUES: usize = 1000;

/// One axis of a grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridAxis {
    /// The key (`mu_dynamic`, `theta`, …).
    pub key: String,
    /// Its values, strictly increasing.
    pub values: Vec<f64>,
}

/// What a grid key sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum GridTarget {
    /// A component of the initial state.
    State(usize),
    /// The plant's `μ_d`.
    MuDynamic,
    /// `μ_s − μ_d` of the plant.
    MuStaticOffset,
}

impl GridTarget {
    fn of(key: &str) -> Option<Self> {
        match key {
            "mu_dynamic" => Some(Self::MuDynamic),
            "mu_static_offset" => Some(Self::MuStaticOffset),
            k => STATE_NAMES.iter().position(|n| *n == k).map(Self::State),
        }
    }
}

/// A validated `[grid]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The axes, in alphabetical order of their keys.
    pub axes: Vec<GridAxis>,
    targets: Vec<GridTarget>,
}

impl Grid {
    /// Validates the `[grid]` table (`None` when it is empty).
    pub(crate) fn parse(
        path: &Path,
        raw: &BTreeMap<String, Vec<f64>>,
    ) -> Result<Option<Self>, InputError> {
        if raw.is_empty() {
            return Ok(None);
        }
        if raw.len() > 2 {
            let keys: Vec<&String> = raw.keys().collect();
            return Err(invalid(
                path,
                "grid",
                keys,
                "give one or two keys (the axes of the heat map)",
            ));
        }
        let mut axes = Vec::new();
        let mut targets = Vec::new();
        for (key, values) in raw {
            let dotted = format!("grid.{key}");
            let target = GridTarget::of(key).ok_or_else(|| {
                invalid(
                    path,
                    &dotted,
                    key,
                    format!(
                        "is not a grid key (one of mu_dynamic mu_static_offset {})",
                        STATE_NAMES.join(" ")
                    ),
                )
            })?;
            let increasing = values.windows(2).all(|w| w[0] < w[1]);
            if values.is_empty()
                || values.len() > MAX_AXIS_VALUES
                || !values.iter().all(|v| v.is_finite())
                || !increasing
            {
                return Err(invalid(
                    path,
                    &dotted,
                    values,
                    format!(
                        "must be 1 … {MAX_AXIS_VALUES} finite numbers in strictly increasing order"
                    ),
                ));
            }
            let bad = match target {
                GridTarget::MuDynamic => values[0] <= 0.0,
                GridTarget::MuStaticOffset => values[0] < 0.0,
                GridTarget::State(_) => false,
            };
            if bad {
                let reason = match target {
                    GridTarget::MuDynamic => "must be positive",
                    _ => "must be ≥ 0 (μ_s ≥ μ_d)",
                };
                return Err(invalid(path, &dotted, values, reason));
            }
            axes.push(GridAxis {
                key: key.clone(),
                values: values.clone(),
            });
            targets.push(target);
        }
        Ok(Some(Self { axes, targets }))
    }

    /// Number of points `G`.
    pub fn points(&self) -> usize {
        points(&self.axes)
    }

    /// Whether the grid sets this state component.
    pub(crate) fn sets_state(&self, i: usize) -> bool {
        self.targets.contains(&GridTarget::State(i))
    }

    /// Whether the grid sets this target.
    pub(crate) fn sets(&self, t: GridTarget) -> bool {
        self.targets.contains(&t)
    }

    /// The values of run `run`'s grid point, with what each sets.
    pub(crate) fn values_of_run(&self, run: usize) -> impl Iterator<Item = (GridTarget, f64)> + '_ {
        let idx = indices(&self.axes, run % self.points());
        self.targets
            .iter()
            .zip(&self.axes)
            .zip(idx)
            .map(|((t, a), k)| (*t, a.values[k]))
    }
}

/// Number of points of a grid with these axes.
pub fn points(axes: &[GridAxis]) -> usize {
    axes.iter().map(|a| a.values.len()).product()
}

/// The per-axis indices of point `p` (first axis slowest).
pub fn indices(axes: &[GridAxis], p: usize) -> Vec<usize> {
    let mut rest = p;
    let mut out = vec![0; axes.len()];
    for (o, a) in out.iter_mut().zip(axes).rev() {
        *o = rest % a.values.len();
        rest /= a.values.len();
    }
    out
}

/// Sets the state components of a grid point in `z` (the others are the caller's).
pub(crate) fn apply_state(z: &mut [f64; NX], values: &[(GridTarget, f64)]) {
    for &(t, v) in values {
        if let GridTarget::State(i) = t {
            z[i] = v;
        }
    }
}

/// One point of the grid in `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridCell {
    /// The point's value on each axis (in the order of the axes).
    pub values: Vec<f64>,
    /// Runs at this point.
    pub runs: usize,
    /// Runs that met the tolerance.
    pub successes: usize,
    /// `successes / runs` (`null`: no runs).
    pub success_rate: Option<f64>,
    /// Median final error of the runs that finished.
    pub final_error_median: Option<f64>,
    /// Largest final error of the runs that finished.
    pub final_error_max: Option<f64>,
}

/// The `grid` block of `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridSummary {
    /// Every point, in point order (first axis slowest).
    pub cells: Vec<GridCell>,
}

impl GridSummary {
    /// The heat map's data.
    pub fn plot_data(&self, name: &str, axes: &[GridAxis], tolerance: f64) -> GridPlotData {
        let axis = |a: &GridAxis| GridPlotAxis {
            name: a.key.clone(),
            values: a.values.clone(),
        };
        GridPlotData {
            title: name.to_owned(),
            x: axis(&axes[0]),
            y: axes.get(1).map(axis),
            cells: self
                .cells
                .iter()
                .map(|c| GridPlotCell {
                    runs: c.runs,
                    successes: c.successes,
                    median_error: c.final_error_median,
                })
                .collect(),
            tolerance,
        }
    }
}

/// Per-point accumulators (the final errors of each point are kept for its median).
#[derive(Debug, Clone)]
pub(crate) struct GridCells {
    axes: Vec<GridAxis>,
    runs: Vec<usize>,
    successes: Vec<usize>,
    errors: Vec<Vec<f64>>,
}

impl GridCells {
    pub(crate) fn new(axes: &[GridAxis]) -> Self {
        let g = points(axes);
        Self {
            axes: axes.to_vec(),
            runs: vec![0; g],
            successes: vec![0; g],
            errors: vec![Vec::new(); g],
        }
    }

    pub(crate) fn add(&mut self, r: &RunRow) {
        let p = r.index % self.runs.len();
        self.runs[p] += 1;
        self.successes[p] += usize::from(r.success);
        self.errors[p].extend(r.final_error);
    }

    pub(crate) fn summary(&self) -> GridSummary {
        let cells = (0..self.runs.len())
            .map(|p| {
                let mut e = self.errors[p].clone();
                e.sort_by(f64::total_cmp);
                let values = indices(&self.axes, p)
                    .iter()
                    .zip(&self.axes)
                    .map(|(&k, a)| a.values[k])
                    .collect();
                GridCell {
                    values,
                    runs: self.runs[p],
                    successes: self.successes[p],
                    success_rate: (self.runs[p] > 0)
                        .then(|| self.successes[p] as f64 / self.runs[p] as f64),
                    final_error_median: quantile_sorted(&e, 0.5),
                    final_error_max: e.last().copied(),
                }
            })
            .collect();
        GridSummary { cells }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_indices_are_mixed_radix_first_axis_slowest() {
        let axes = vec![
            GridAxis {
                key: "a".into(),
                values: vec![1.0, 2.0],
            },
            GridAxis {
                key: "b".into(),
                values: vec![1.0, 2.0, 3.0],
            },
        ];
        assert_eq!(points(&axes), 6);
        let all: Vec<Vec<usize>> = (0..6).map(|p| indices(&axes, p)).collect();
        assert_eq!(
            all,
            vec![
                vec![0, 0],
                vec![0, 1],
                vec![0, 2],
                vec![1, 0],
                vec![1, 1],
                vec![1, 2]
            ]
        );
    }
}
