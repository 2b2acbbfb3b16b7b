//! rtik-lab: the `rtik-client` binary. It drives scenarios against a running
//! controller through the `rtik-client` library and writes reports people
//! can read and plot (HdrHistogram `.hgrm`, `summary.json`, SVG).
//!
//! - [`scenario`]: one module per scenario, each an `Args` (its flags) and
//!   a `run` (from a plain `Params` where another scenario runs it);
//!   [`scenario::ScenarioError`] is what stops one.
//! - [`measure`]: histograms, percentile rows, tick gaps, shared verdicts.
//! - [`stall`]: telling a stalled machine from a fault of the software.
//! - [`procfs`]: CPU steal time, resident memory, a thread's run-queue
//!   wait and state from /proc.
//! - [`starved`]: whether the machine held a process off its CPU, and
//!   whether that explains a watchdog fault.
//! - [`report`]: the report folder, `.hgrm` in HdrHistogram's text format,
//!   and `summary.json`.
//! - [`plot`]: the SVG plots.
//! - [`recording`]: MCAP recordings (`record`, `replay`).

pub mod measure;
pub mod plot;
pub mod procfs;
pub mod quantiles;
pub mod recording;
pub mod report;
pub mod scenario;
pub mod stall;
pub mod starved;
