//! rtik-client: drives scenarios against a running controller over iceoryx2
//! and writes latency reports (HdrHistogram `.hgrm`, `summary.json`).
//!
//! - [`connection`]: open the instance's services, notice a missing or
//!   vanished controller (heartbeat timeout) and say so.
//! - [`report`]: the report folder, `.hgrm` percentile distributions in
//!   HdrHistogram's standard text format, and `summary.json`.
//! - [`scenario`]: `table1`, `latency`, `demo`.

pub mod connection;
pub mod plot;
pub mod report;
pub mod scenario;
