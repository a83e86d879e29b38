//! What the benchmark binaries share.

/// Peak resident memory of this process so far (MiB), from /proc.
pub fn peak_rss_mib() -> f64 {
    proc_status_mib("self", "VmHWM:")
}

/// A memory figure (`VmRSS:`, `VmHWM:`...) of process `pid` ("self" for this
/// one), in MiB, from /proc; NaN where there is no /proc.
pub fn proc_status_mib(pid: &str, field: &str) -> f64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(field))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

/// Run one row of a table in a fresh process (`EXE --case CASE`), so each
/// row's peak memory is its own; print its output, or a row saying it crashed.
#[allow(dead_code)] // the networks bench runs its rows in-process
pub fn run_case(case: &str) {
    let exe = std::env::current_exe().unwrap();
    let out = std::process::Command::new(&exe)
        .args(["--case", case])
        .output()
        .unwrap();
    print!("{}", String::from_utf8_lossy(&out.stdout));
    if !out.status.success() {
        println!(
            "| {case} | crashed: {} |",
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("")
        );
    }
}
