//! Reports from plain records: atomic JSON/CSV writers and the figures.
//!
//! This module knows nothing about the simulator, the optimiser or the MPC loop: its inputs are plain
//! structs of `Vec<f64>`/`Vec<bool>` that those modules fill in.
//!
//! * [`io`]: atomic output helpers (write to `name.tmp`, then rename), JSON and CSV writers and the
//!   creation of output folders.
//! * [`figure`]: the closed-loop figure (`figure.png`, `figure.svg`) in the layout of the paper's
//!   Fig. 2 and Fig. 3: path, velocities, modes and brake, torques, and optionally the friction
//!   estimate.
//! * [`sweep_plot`]: `sweep.png`, final error against friction mismatch for a Monte Carlo sweep.
//! * [`zoo_plot`]: `zoo.png`, solve times over the robot zoo.
//! * [`grid_plot`]: `grid.png`, heat maps of success rate and median final error over a grid sweep.
//! * [`compare_plot`]: `compare.png`, wall time and objective gap against the number of intervals
//!   for the embedded and combinatorial methods.
//! * [`html`]: `report.html`, one self-contained interactive page of a run (animated top view,
//!   plots, summary) or of a sweep or zoo (sortable table, scatter plots, links to the runs).
//! * [`schema`]: the output files' version [`schema::SCHEMA`] and the names of their per-contact
//!   columns.
//! * [`error`]: [`ReportError`], every failure naming the file or folder involved.

pub mod compare_plot;
pub mod error;
pub mod figure;
pub mod grid_plot;
pub mod html;
pub mod io;
pub mod schema;
mod style;
pub mod sweep_plot;
pub mod zoo_plot;

pub use compare_plot::{write_compare_plot, CompareData, MethodSeries};
pub use error::ReportError;
pub use figure::{
    write_figure, write_figure_png, write_figure_svg, FigureData, FrictionSeries, LineTarget,
    TrackingSeries,
};
pub use grid_plot::{write_grid_plot, GridPlotAxis, GridPlotCell, GridPlotData};
pub use io::{
    create_output_dir, write_atomic, write_bytes, write_csv, write_csv_records, write_json,
};
pub use sweep_plot::{write_sweep_plot, SweepPlotData, SweepPoint};
pub use zoo_plot::{write_zoo_plot, ZooPlotData, ZooPoint};
