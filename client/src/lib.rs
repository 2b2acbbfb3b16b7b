//! rtik-client: drives scenarios against a running controller over iceoryx2
//! and writes latency reports (HdrHistogram `.hgrm`, `summary.json`).
//!
//! - [`connection`]: open the instance's services, notice a missing or
//!   vanished controller (heartbeat timeout) and say so.
//! - [`scenario`]: one module per scenario, each an `Args` and a `run`.
//! - [`measure`]: histograms, percentile rows, tick gaps, shared verdicts.
//! - [`procfs`]: CPU steal time and resident memory from /proc.
//! - [`report`]: the report folder, `.hgrm` percentile distributions in
//!   HdrHistogram's standard text format, and `summary.json`.
//! - [`plot`]: the SVG plots.

pub mod connection;
pub mod limits;
pub mod measure;
pub mod plot;
pub mod procfs;
pub mod recording;
pub mod report;
pub mod scenario;
pub mod stall;
