//! Reports: a folder per scenario with a readable `summary.txt`, SVG plots,
//! one `.hgrm` per histogram (HdrHistogram's percentile-distribution text, as Java's
//! `outputPercentileDistribution` writes it and the HdrHistogram plotter
//! reads it) and `summary.json`.
//!
//! `summary.json` schema (`"schema": "rtik-client-summary/2"`; version 2
//! added the verdict `inconclusive` and its `inconclusive` reasons):
//!
//! ```json
//! {
//!   "schema": "rtik-client-summary/2",
//!   "scenario": "latency",
//!   "instance": "rtik",
//!   "verdict": "pass",                 // or "fail" or "inconclusive"
//!   "reasons": ["..."],                // why it failed (empty unless "fail")
//!   "inconclusive": ["..."],           // why the machine left too little
//!                                      // to judge (a "fail" wins over it)
//!   "histograms": {
//!     "ipc_latency": {"unit": "ns", "count": 1,   // unit: "ns", or e.g.
//!                                                 // "1e-9 length units" (tracking error) "p50": 1, "p90": 1, "p99": 1,
//!                     "p999": 1, "p9999": 1, "max": 1, "mean": 1.0}
//!   },
//!   "values": { }                      // scenario-specific figures
//! }
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};

use hdrhistogram::Histogram;
use rtik_client::LimitCheck;

use crate::quantiles::Quantiles;
use crate::stall::{self, Figure, StallLog, Steal};
use serde_json::{json, Map, Value};

/// The schema name written into every `summary.json`.
pub const SCHEMA: &str = "rtik-client-summary/2";

/// A scenario's outcome.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Every check held.
    Pass,
    /// The software did something wrong (exit code 1).
    Fail,
    /// The machine stalled so much that too little undisturbed data remain
    /// to judge, and nothing failed (exit code 3).
    Inconclusive,
}

impl Verdict {
    /// The name in `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "fail",
            Verdict::Inconclusive => "inconclusive",
        }
    }

    /// The client's exit code for it.
    pub fn exit_code(self) -> u8 {
        match self {
            Verdict::Pass => 0,
            Verdict::Fail => 1,
            Verdict::Inconclusive => 3,
        }
    }

    /// The worse of two: fail over inconclusive over pass.
    pub fn and(self, other: Verdict) -> Verdict {
        use Verdict::*;
        match (self, other) {
            (Fail, _) | (_, Fail) => Fail,
            (Inconclusive, _) | (_, Inconclusive) => Inconclusive,
            _ => Pass,
        }
    }
}

/// The percentile distribution in HdrHistogram's standard text format, values
/// divided by `scale` (1000.0: ns recorded, us written), 5 ticks per half
/// distance.
pub fn hgrm(h: &Histogram<u64>, scale: f64) -> String {
    let mut s = format!(
        "{:>12} {:>14} {:>10} {:>14}\n\n",
        "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
    );
    let mut total = 0u64;
    if !h.is_empty() {
        for v in h.iter_quantiles(5) {
            total += v.count_since_last_iteration();
            let q = v.quantile_iterated_to();
            let value = v.value_iterated_to() as f64 / scale;
            if q < 1.0 {
                s.push_str(&format!(
                    "{:12.3} {:2.12} {:10} {:14.2}\n",
                    value,
                    q,
                    total,
                    1.0 / (1.0 - q)
                ));
            } else {
                s.push_str(&format!("{:12.3} {:2.12} {:10}\n", value, q, total));
            }
        }
    }
    let sub_buckets = (2.0 * 10f64.powi(h.sigfig() as i32)).log2().ceil().exp2() as u64;
    s.push_str(&format!(
        "#[Mean    = {:12.3}, StdDeviation   = {:12.3}]\n",
        if h.is_empty() { 0.0 } else { h.mean() / scale },
        if h.is_empty() { 0.0 } else { h.stdev() / scale }
    ));
    s.push_str(&format!(
        "#[Max     = {:12.3}, Total count    = {:12}]\n",
        h.max() as f64 / scale,
        h.len()
    ));
    s.push_str(&format!(
        "#[Buckets = {:12}, SubBuckets     = {:12}]\n",
        h.buckets(),
        sub_buckets
    ));
    s
}

/// The summary figures of a histogram, ns, as `summary.json` carries them.
/// A [`LimitCheck`]'s counts as the summary's `limit_checks` object.
pub fn limit_checks(c: &LimitCheck) -> Value {
    json!({
        "commands": c.commands, "position": c.position, "velocity": c.velocity,
        "acceleration": c.acceleration, "jerk": c.jerk,
        "acceleration_and_jerk_checked": c.limits().jerk_limited,
    })
}

pub fn histogram_json(h: &Histogram<u64>) -> Value {
    let q = |x: f64| {
        if h.is_empty() {
            0
        } else {
            h.value_at_quantile(x)
        }
    };
    json!({
        "unit": "ns",
        "count": h.len(),
        "p50": q(0.5),
        "p90": q(0.9),
        "p99": q(0.99),
        "p999": q(0.999),
        "p9999": q(0.9999),
        "max": h.max(),
        "mean": if h.is_empty() { 0.0 } else { h.mean() },
    })
}

/// An HdrHistogram interval log (`.hlog`, format 1.3) with V2 + DEFLATE
/// encoded histograms, readable by HdrHistogram's own tools.
pub struct Hlog {
    file: std::io::BufWriter<std::fs::File>,
    serializer: hdrhistogram::serialization::V2DeflateSerializer,
}

impl Hlog {
    pub fn create(path: &Path, comment: &str) -> std::io::Result<Hlog> {
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d)?;
        }
        let mut file = std::io::BufWriter::new(std::fs::File::create(path)?);
        let mut serializer = hdrhistogram::serialization::V2DeflateSerializer::new();
        let now = std::time::SystemTime::now();
        hdrhistogram::serialization::interval_log::IntervalLogWriterBuilder::new()
            .add_comment(comment)
            .with_start_time(now)
            .with_base_time(now)
            .begin_log_with(&mut file, &mut serializer)
            .map_err(|e| std::io::Error::other(format!("{e:?}")))?;
        writeln!(
            file,
            "\"StartTimestamp\",\"Interval_Length\",\"Interval_Max\",\"Interval_Compressed_Histogram\""
        )?;
        Ok(Hlog { file, serializer })
    }

    /// Appends one interval: `start` since the log's base time.
    pub fn write(
        &mut self,
        h: &Histogram<u64>,
        start: std::time::Duration,
        length: std::time::Duration,
    ) -> std::io::Result<()> {
        let mut w = hdrhistogram::serialization::interval_log::IntervalLogWriterBuilder::new()
            .begin_log_with(&mut self.file, &mut self.serializer)
            .map_err(|e| std::io::Error::other(format!("{e:?}")))?;
        w.write_histogram(h, start, length, None)
            .map_err(|e| std::io::Error::other(format!("{e:?}")))?;
        self.file.flush()
    }
}

/// A scenario's report being assembled.
pub struct Report {
    pub dir: PathBuf,
    pub scenario: String,
    pub instance: String,
    histograms: Vec<(String, Histogram<u64>, &'static str)>,
    values: Map<String, Value>,
    reasons: Vec<String>,
    inconclusive: Vec<String>,
    text: String,
    svgs: Vec<(String, String)>,
}

impl Report {
    /// Writes a [`LimitCheck`] in: a line of the counts, the values
    /// `limit_violations` and `limit_checks`; a violation fails the verdict.
    pub fn limits(&mut self, c: &LimitCheck) {
        self.line(format!(
            "  {} commands checked: {} outside the position limits, {} above the velocity limits, {} above the acceleration limits, {} above the jerk limits{}",
            c.commands, c.position, c.velocity, c.acceleration, c.jerk,
            if c.limits().jerk_limited { "" } else { " (the controller limits velocity only: acceleration and jerk not checked)" }
        ));
        let violations = c.violations();
        if violations > 0 {
            self.fail(format!(
                "{violations} command(s) beyond the announced joint limits"
            ));
        }
        self.value("limit_violations", json!(violations));
        self.value("limit_checks", limit_checks(c));
    }

    pub fn new(dir: &Path, scenario: &str, instance: &str) -> Report {
        Report {
            dir: dir.to_path_buf(),
            scenario: scenario.to_string(),
            instance: instance.to_string(),
            histograms: Vec::new(),
            values: Map::new(),
            reasons: Vec::new(),
            inconclusive: Vec::new(),
            text: String::new(),
            svgs: Vec::new(),
        }
    }

    /// An SVG plot written as `<name>.svg`.
    pub fn svg(&mut self, name: &str, svg: String) {
        self.svgs.push((name.to_string(), svg));
    }

    pub fn histogram_ref(&self, name: &str) -> Option<&Histogram<u64>> {
        self.histograms
            .iter()
            .find(|(n, _, _)| n == name)
            .map(|(_, h, _)| h)
    }

    /// A latency histogram in ns (its `.hgrm` is in us).
    pub fn histogram(&mut self, name: &str, h: Histogram<u64>) {
        self.histograms.push((name.to_string(), h, "ns"));
    }

    /// A latency histogram in ns with its percentile plot, both `<name>`;
    /// `label` names its curve.
    pub fn histogram_plotted(&mut self, name: &str, title: &str, label: &str, h: Histogram<u64>) {
        self.svg(name, crate::plot::percentile_plot(title, &[(label, &h)]));
        self.histogram(name, h);
    }

    /// A histogram of another quantity; `unit` names what one count of the
    /// recorded value is (the `.hgrm` divides by 1000, like ns -> us).
    pub fn histogram_in(&mut self, name: &str, h: Histogram<u64>, unit: &'static str) {
        self.histograms.push((name.to_string(), h, unit));
    }

    pub fn value(&mut self, key: &str, v: Value) {
        self.values.insert(key.to_string(), v);
    }

    /// A value set with [`Report::value`].
    pub fn value_of(&self, key: &str) -> Option<&Value> {
        self.values.get(key)
    }

    /// A failed check: the verdict becomes `fail`.
    pub fn fail(&mut self, reason: impl Into<String>) {
        self.reasons.push(reason.into());
    }

    /// A check the machine left too little data for: the verdict becomes
    /// `inconclusive` unless something failed.
    pub fn inconclusive(&mut self, reason: impl Into<String>) {
        self.inconclusive.push(reason.into());
    }

    /// Applies a stall-attributed [`Judgement`](stall::Judgement) of
    /// the figure `what`.
    pub fn judge(&mut self, what: &str, j: stall::Judgement) {
        match j {
            stall::Judgement::Pass => {}
            stall::Judgement::Fail(why) => self.fail(format!("{what}: {why}")),
            stall::Judgement::Inconclusive(why) => self.inconclusive(format!("{what}: {why}")),
        }
    }

    /// Writes the run's stalls and steal into a report (once per report).
    pub fn machine(&mut self, log: &StallLog, steal: &Steal) {
        self.line(format!(
            "  machine: {} stall(s), the longest {:.1} ms; {}; {}",
            log.stalls().len(),
            log.longest_ns() as f64 * 1e-6,
            steal.describe(),
            stall::CatchUp::default().describe()
        ));
        self.value("stalls", serde_json::json!(log.stalls().len()));
        self.value(
            "longest_stall_ms",
            serde_json::json!(log.longest_ns() as f64 * 1e-6),
        );
    }

    /// Writes a stall-attributed figure into a report, over all samples and
    /// over the undisturbed ones; then judges it against `bound` (if any).
    pub fn figure(&mut self, name: &str, unit: &str, f: &Figure, bound: Option<(f64, usize)>) {
        let s = |x: &Quantiles| {
            format!(
                "p50 {:.4}  p99 {:.4}  max {:.4} {unit}",
                x.p50, x.p99, x.max
            )
        };
        self.line(format!("  {name}, all {} samples: {}", f.all.n, s(&f.all)));
        self.line(format!(
            "  {name}, the {} undisturbed by a stall: {}",
            f.undisturbed.n,
            s(&f.undisturbed)
        ));
        let key = name.replace(' ', "_");
        let js =
            |x: &Quantiles| serde_json::json!({"n": x.n, "p50": x.p50, "p99": x.p99, "max": x.max});
        self.value(
            &key,
            serde_json::json!({"all": js(&f.all), "undisturbed": js(&f.undisturbed), "unit": unit}),
        );
        if let Some((bound, min_samples)) = bound {
            self.judge(name, stall::judge(f, bound, min_samples));
        }
    }

    /// A line of the readable summary (also printed).
    pub fn line(&mut self, l: impl AsRef<str>) {
        println!("{}", l.as_ref());
        self.text.push_str(l.as_ref());
        self.text.push('\n');
    }

    /// Writes the folder, says where, prints `summary.json` too if asked;
    /// returns the verdict.
    pub fn finish(&mut self, print_json: bool) -> std::io::Result<Verdict> {
        let dir = self.write()?;
        println!("report: {}", dir.display());
        if print_json {
            println!(
                "{}",
                serde_json::to_string_pretty(&self.summary_json()).unwrap_or_default()
            );
        }
        Ok(self.verdict())
    }

    /// Fail if any check failed, else inconclusive if any could not be
    /// judged, else pass.
    pub fn verdict(&self) -> Verdict {
        if !self.reasons.is_empty() {
            Verdict::Fail
        } else if !self.inconclusive.is_empty() {
            Verdict::Inconclusive
        } else {
            Verdict::Pass
        }
    }

    /// Why the verdict is not pass (the failures, else what could not be
    /// judged), in one line; empty on pass.
    pub fn why(&self) -> String {
        match self.verdict() {
            Verdict::Pass => String::new(),
            Verdict::Fail => self.reasons.join("; "),
            Verdict::Inconclusive => self.inconclusive.join("; "),
        }
    }

    /// Whether the verdict is pass.
    pub fn passed(&self) -> bool {
        self.verdict() == Verdict::Pass
    }

    pub fn summary_json(&self) -> Value {
        let hist: Map<String, Value> = self
            .histograms
            .iter()
            .map(|(n, h, unit)| {
                let mut v = histogram_json(h);
                v["unit"] = json!(unit);
                (n.clone(), v)
            })
            .collect();
        json!({
            "schema": SCHEMA,
            "scenario": self.scenario,
            "instance": self.instance,
            "verdict": self.verdict().name(),
            "reasons": self.reasons,
            "inconclusive": self.inconclusive,
            "histograms": hist,
            "values": self.values,
        })
    }

    /// Writes the folder: `summary.txt`, `summary.json`, one `<name>.hgrm`
    /// (microseconds) per histogram.
    pub fn write(&mut self) -> std::io::Result<PathBuf> {
        std::fs::create_dir_all(&self.dir)?;
        let verdict = match self.verdict() {
            Verdict::Pass => "verdict: PASS".to_string(),
            Verdict::Fail => format!("verdict: FAIL ({})", self.reasons.join("; ")),
            Verdict::Inconclusive => format!(
                "verdict: INCONCLUSIVE, the machine stalled too much to judge ({})",
                self.inconclusive.join("; ")
            ),
        };
        self.line(&verdict);
        for (name, h, _) in &self.histograms {
            std::fs::write(self.dir.join(format!("{name}.hgrm")), hgrm(h, 1000.0))?;
        }
        for (name, svg) in &self.svgs {
            std::fs::write(self.dir.join(format!("{name}.svg")), svg)?;
        }
        std::fs::write(self.dir.join("summary.txt"), &self.text)?;
        let mut f = std::fs::File::create(self.dir.join("summary.json"))?;
        writeln!(f, "{}", serde_json::to_string_pretty(&self.summary_json())?)?;
        Ok(self.dir.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::{latency_histogram, record};

    /// Parses an `.hgrm` back: (value, percentile, total count) rows and the
    /// footer's max and total count.
    fn parse(text: &str) -> (Vec<(f64, f64, u64)>, f64, u64) {
        let mut rows = Vec::new();
        let (mut max, mut count) = (0.0, 0);
        for line in text.lines() {
            if let Some(rest) = line.strip_prefix("#[Max     =") {
                let (m, c) = rest.split_once(", Total count    =").unwrap();
                max = m.trim().parse().unwrap();
                count = c.trim_end_matches(']').trim().parse().unwrap();
                continue;
            }
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() >= 3 {
                if let (Ok(v), Ok(p), Ok(n)) = (f[0].parse(), f[1].parse(), f[2].parse()) {
                    rows.push((v, p, n));
                }
            }
        }
        (rows, max, count)
    }

    #[test]
    fn hgrm_parses_back_to_the_recorded_distribution() {
        let mut h = latency_histogram();
        for v in 1..=10_000u64 {
            record(&mut h, v * 1000); // 1 us .. 10 ms
        }
        let text = hgrm(&h, 1000.0);
        assert!(text.starts_with("       Value     Percentile TotalCount 1/(1-Percentile)\n\n"));
        let (rows, max, count) = parse(&text);
        assert_eq!(count, 10_000);
        assert!((max - 10_000.0).abs() < 10.0, "{max}");
        let last = rows.last().unwrap();
        assert_eq!(last.1, 1.0);
        assert_eq!(last.2, 10_000);
        // monotone and the median where it should be
        assert!(rows
            .windows(2)
            .all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1 && w[0].2 <= w[1].2));
        let median = rows.iter().find(|r| r.1 >= 0.5).unwrap();
        assert!((median.0 - 5000.0).abs() < 10.0, "{median:?}");
        assert!(text.contains("#[Buckets ="));
        assert!(text.contains("SubBuckets     =         2048]"));
    }

    #[test]
    fn hlog_intervals_decode_back() {
        use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
        let path = std::env::temp_dir().join(format!("rtik-hlog-{}.hlog", std::process::id()));
        let mut log = Hlog::create(&path, "test").unwrap();
        for k in 1..=2u64 {
            let mut h = latency_histogram();
            for v in 0..100 * k {
                record(&mut h, 1000 + v);
            }
            log.write(
                &h,
                std::time::Duration::from_secs(k),
                std::time::Duration::from_secs(1),
            )
            .unwrap();
        }
        drop(log);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("#[StartTime:") && text.contains("\"StartTimestamp\""));
        let mut counts = Vec::new();
        for entry in IntervalLogIterator::new(text.as_bytes()) {
            if let Ok(LogEntry::Interval(i)) = entry {
                let bytes = base64_decode(i.encoded_histogram());
                let h: Histogram<u64> = hdrhistogram::serialization::Deserializer::new()
                    .deserialize(&mut bytes.as_slice())
                    .unwrap();
                counts.push(h.len());
            }
        }
        assert_eq!(counts, vec![100, 200]);
    }

    fn base64_decode(s: &str) -> Vec<u8> {
        const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = Vec::new();
        let (mut buf, mut bits) = (0u32, 0);
        for c in s.bytes().filter(|&c| c != b'=') {
            let v = T.iter().position(|&t| t == c).unwrap() as u32;
            buf = (buf << 6) | v;
            bits += 6;
            if bits >= 8 {
                bits -= 8;
                out.push((buf >> bits) as u8);
                buf &= (1 << bits) - 1;
            }
        }
        out
    }

    #[test]
    fn summary_json_follows_the_schema() {
        let dir = std::env::temp_dir().join(format!("rtik-report-{}", std::process::id()));
        let mut r = Report::new(&dir, "latency", "rtik");
        let mut h = latency_histogram();
        record(&mut h, 1500);
        r.histogram("ipc_latency", h);
        r.value("ratio", json!(1.2));
        r.write().unwrap();
        let v: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(v["schema"], SCHEMA);
        assert_eq!(v["scenario"], "latency");
        assert_eq!(v["verdict"], "pass");
        assert!(v["reasons"].as_array().unwrap().is_empty());
        let ipc = &v["histograms"]["ipc_latency"];
        for k in [
            "unit", "count", "p50", "p90", "p99", "p999", "p9999", "max", "mean",
        ] {
            assert!(!ipc[k].is_null(), "{k}");
        }
        assert_eq!(ipc["count"], 1);
        assert!(dir.join("ipc_latency.hgrm").exists() && dir.join("summary.txt").exists());
        r.fail("something");
        assert_eq!(r.summary_json()["verdict"], "fail");
    }
}
