//! The NLP solver.
pub mod problem;
pub use problem::Nlp;
