//! What the client reads from /proc about the machine and the controller:
//! a CPU's time and steal time, a process's resident memory.

/// (all time, steal time) of one CPU since boot, in clock ticks, from
/// /proc/stat (user nice system idle iowait irq softirq steal).
pub fn cpu_times(cpu: usize) -> Option<(u64, u64)> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let name = format!("cpu{cpu}");
    let line = stat
        .lines()
        .find(|l| l.split_whitespace().next() == Some(name.as_str()))?;
    let v: Vec<u64> = line
        .split_whitespace()
        .skip(1)
        .take(8)
        .filter_map(|x| x.parse().ok())
        .collect();
    (v.len() == 8).then(|| (v.iter().sum(), v[7]))
}

/// The share of a CPU's time the hypervisor took between two
/// [`cpu_times`] samples.
pub fn steal_fraction(a: Option<(u64, u64)>, b: Option<(u64, u64)>) -> Option<f64> {
    let ((t0, s0), (t1, s1)) = (a?, b?);
    (t1 > t0).then(|| (s1 - s0) as f64 / (t1 - t0) as f64)
}

/// A process's resident set size (KiB) from /proc.
pub fn rss_kib(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    text.lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_times_read_proc_stat() {
        let (total, steal) = cpu_times(0).expect("cpu0 in /proc/stat");
        assert!(total > 0 && steal <= total);
        assert!(cpu_times(100_000).is_none());
    }

    #[test]
    fn steal_is_a_share_of_the_interval() {
        assert_eq!(steal_fraction(Some((100, 10)), Some((300, 60))), Some(0.25));
        assert_eq!(steal_fraction(Some((100, 10)), Some((100, 10))), None);
        assert_eq!(steal_fraction(None, Some((300, 60))), None);
    }

    #[test]
    fn our_own_rss_is_readable() {
        assert!(rss_kib(std::process::id()).is_some_and(|k| k > 0));
    }
}
