//! The built-in models and their registry, the adapter that runs a model file through the
//! interpreter, the simulation driver (`run`), the paper's reproduction (`paper`), parameter
//! sweeps (`sweep`), parameter fitting (`fit`), the reports (plots, tables, atomic files) and the command-line layer.
pub mod analyses;
pub mod cli;
pub mod fit;
pub mod interpreted;
pub mod paper;
pub mod registry;
pub mod report;
pub mod run;
pub mod sweep;
