//! What the client reads from /proc about the machine and the processes it
//! runs against: a CPU's time and steal time, a process's resident memory,
//! a thread's run-queue wait, state and CPUs.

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

/// The steal time of every CPU since boot, ns, indexed by CPU number
/// (None for a number /proc/stat does not list), from one read of
/// /proc/stat.
pub fn steal_ns_per_cpu() -> Vec<Option<u64>> {
    let Ok(stat) = std::fs::read_to_string("/proc/stat") else {
        return Vec::new();
    };
    // SAFETY: sysconf has no preconditions.
    let tick_ns = 1_000_000_000 / unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as u64;
    let mut out: Vec<Option<u64>> = Vec::new();
    for line in stat.lines() {
        let mut f = line.split_whitespace();
        let Some(cpu) = f
            .next()
            .and_then(|n| n.strip_prefix("cpu"))
            .and_then(|n| n.parse::<usize>().ok())
        else {
            continue;
        };
        if let Some(steal) = f.nth(7).and_then(|x| x.parse::<u64>().ok()) {
            if out.len() <= cpu {
                out.resize(cpu + 1, None);
            }
            out[cpu] = Some(steal * tick_ns);
        }
    }
    out
}

/// A thread's time on a CPU and its time runnable but waiting on a run
/// queue since it started, ns: the first two fields of
/// `/proc/<pid>/task/<tid>/schedstat`.
pub fn schedstat(pid: u32, tid: u32) -> Option<(u64, u64)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/task/{tid}/schedstat")).ok()?;
    let mut f = text.split_whitespace().map(|x| x.parse::<u64>().ok());
    Some((f.next()??, f.next()??))
}

/// A thread's state letter (`R` running or runnable, `S` sleeping, `D`
/// uninterruptible, `T` stopped, `t` traced, `Z` zombie, ...), from
/// `/proc/<pid>/task/<tid>/stat`.
pub fn thread_state(pid: u32, tid: u32) -> Option<char> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/task/{tid}/stat")).ok()?;
    text.rsplit_once(')')?.1.trim_start().chars().next()
}

/// How often a thread has gone to sleep (`voluntary_ctxt_switches` in
/// `/proc/<pid>/task/<tid>/status`).
pub fn voluntary_switches(pid: u32, tid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/task/{tid}/status")).ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix("voluntary_ctxt_switches:"))?
        .trim()
        .parse()
        .ok()
}

/// The thread of `pid` whose name (`comm`) is `name`.
pub fn thread_named(pid: u32, name: &str) -> Option<u32> {
    std::fs::read_dir(format!("/proc/{pid}/task"))
        .ok()?
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .find(|tid| {
            std::fs::read_to_string(format!("/proc/{pid}/task/{tid}/comm"))
                .is_ok_and(|c| c.trim_end() == name)
        })
}

/// The CPUs a thread may run on (empty if it cannot be read).
pub fn affinity(tid: u32) -> Vec<usize> {
    // SAFETY: a zeroed cpu_set_t is a valid empty set; sched_getaffinity
    // writes at most its size.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(tid as i32, std::mem::size_of::<libc::cpu_set_t>(), &mut set)
            != 0
        {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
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
    fn our_own_threads_wait_state_and_cpus_are_readable() {
        let pid = std::process::id();
        // SAFETY: gettid has no preconditions.
        let me = unsafe { libc::gettid() } as u32;
        assert!(schedstat(pid, me).is_some(), "schedstat of this thread");
        assert_eq!(thread_state(pid, me), Some('R'), "reading it, it runs");
        let cpus = affinity(me);
        assert!(!cpus.is_empty());
        let steal = steal_ns_per_cpu();
        assert!(cpus
            .iter()
            .all(|&c| steal.get(c).is_some_and(Option::is_some)));
        // A thread that waits until told: asleep on the channel.
        let (tell, told) = std::sync::mpsc::channel::<()>();
        let named = std::thread::Builder::new()
            .name("rtik-probe".into())
            .spawn(move || {
                let _ = told.recv();
            })
            .unwrap();
        // It names itself as it starts, then sleeps (a hang guard, not a
        // time bound).
        let t0 = std::time::Instant::now();
        let tid = loop {
            if let Some(tid) = thread_named(pid, "rtik-probe") {
                if thread_state(pid, tid) == Some('S') {
                    break tid;
                }
            }
            assert!(t0.elapsed().as_secs() < 60, "the probe thread never slept");
            std::thread::yield_now();
        };
        assert_ne!(tid, me);
        // Switched out to sleep, its time on a CPU is counted.
        assert!(schedstat(pid, tid).is_some_and(|(run, _)| run > 0));
        drop(tell);
        named.join().unwrap();
        assert!(thread_named(pid, "rtik-none").is_none());
        assert!(schedstat(pid, u32::MAX).is_none());
    }

    #[test]
    fn our_own_rss_is_readable() {
        assert!(rss_kib(std::process::id()).is_some_and(|k| k > 0));
    }
}
