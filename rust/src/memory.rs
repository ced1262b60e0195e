//! Sizing requests before allocating: a buffer sized by the caller (a recording, a stack of
//! states, a broadcast result) is checked against the memory the process can still get — the
//! smaller of the address-space limit (RLIMIT_AS), the cgroup's memory limit and the memory the
//! system has available — and refused with an error naming the argument instead of aborting the
//! process when the allocation fails. An allocation that fails elsewhere still aborts, as in any
//! Rust program (docs/reliability.md).

use crate::error::{HarpyError, Result};

/// Bytes this process can still allocate, by the tightest of the limits that can be read here;
/// None when none can (then requests are not refused up front).
pub fn available_bytes() -> Option<u64> {
    [address_space_left(), cgroup_left(), system_available()].into_iter().flatten().min()
}

/// Requests up to this size are not checked: reading the limits takes ≈ 50 µs (three files of
/// /proc and /sys), far more than most calls, and a process that cannot get 16 MiB more is about
/// to fail at its next allocation anyway.
pub const UNCHECKED_BYTES: u128 = 16 << 20;

/// Refuses a request of `bytes` that cannot fit, naming `field` (the argument that sized it).
pub fn check(field: &str, bytes: u128) -> Result<()> {
    if bytes <= UNCHECKED_BYTES {
        return Ok(());
    }
    let Some(avail) = available_bytes() else { return Ok(()) };
    if bytes > avail as u128 {
        return Err(HarpyError::OutOfMemory { field: field.to_string(), bytes, available: avail });
    }
    Ok(())
}

/// Elements × element size, refused when it overflows or cannot fit.
pub fn check_elements(field: &str, elements: u128, element_bytes: u128) -> Result<()> {
    check(field, elements.saturating_mul(element_bytes))
}

/// An empty vector with room for `n` elements, sized by `field`: checked against the memory the
/// process can get, then reserved fallibly (an allocator that still says no is refused too).
pub fn vec_for<T>(field: &str, n: usize) -> Result<Vec<T>> {
    let bytes = (n as u128).saturating_mul(size_of::<T>() as u128);
    check(field, bytes)?;
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| HarpyError::OutOfMemory {
        field: field.to_string(),
        bytes,
        available: available_bytes().unwrap_or(0),
    })?;
    Ok(v)
}

#[cfg(target_os = "linux")]
fn read_number(path: &str) -> Option<u64> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

#[cfg(target_os = "linux")]
fn status_kb(key: &str) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    line[key.len()..].trim().trim_end_matches("kB").trim().parse::<u64>().ok().map(|kb| kb * 1024)
}

#[cfg(unix)]
fn address_space_left() -> Option<u64> {
    let mut lim = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit writes into the struct we own; RLIMIT_AS is a valid resource.
    if unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut lim) } != 0 || lim.rlim_cur == libc::RLIM_INFINITY {
        return None;
    }
    #[cfg(target_os = "linux")]
    let used = status_kb("VmSize:").unwrap_or(0);
    #[cfg(not(target_os = "linux"))]
    let used = 0;
    Some(lim.rlim_cur.saturating_sub(used))
}

#[cfg(not(unix))]
fn address_space_left() -> Option<u64> {
    None
}

/// The memory cgroup's limit less its usage (cgroup v2, then v1).
#[cfg(target_os = "linux")]
fn cgroup_left() -> Option<u64> {
    let groups = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    for line in groups.lines() {
        let mut parts = line.splitn(3, ':');
        let (_, controllers, path) = (parts.next()?, parts.next()?, parts.next()?);
        let (limit, usage) = if controllers.is_empty() {
            (format!("/sys/fs/cgroup{path}/memory.max"), format!("/sys/fs/cgroup{path}/memory.current"))
        } else if controllers.split(',').any(|c| c == "memory") {
            (
                format!("/sys/fs/cgroup/memory{path}/memory.limit_in_bytes"),
                format!("/sys/fs/cgroup/memory{path}/memory.usage_in_bytes"),
            )
        } else {
            continue;
        };
        // "max" (v2) or a huge number (v1) mean no limit.
        if let Some(l) = read_number(&limit).filter(|l| *l < (1u64 << 60)) {
            return Some(l.saturating_sub(read_number(&usage).unwrap_or(0)));
        }
    }
    None
}

#[cfg(not(target_os = "linux"))]
fn cgroup_left() -> Option<u64> {
    None
}

#[cfg(target_os = "linux")]
fn system_available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line["MemAvailable:".len()..].trim().trim_end_matches("kB").trim().parse().ok()?;
    // Swap counts too: the kernel hands it out before it refuses.
    let swap = text
        .lines()
        .find(|l| l.starts_with("SwapFree:"))
        .and_then(|l| l["SwapFree:".len()..].trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .unwrap_or(0);
    Some((kb + swap) * 1024)
}

#[cfg(not(target_os = "linux"))]
fn system_available() -> Option<u64> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_impossible_request_is_refused_and_a_small_one_is_not() {
        assert!(check("x", 1 << 20).is_ok());
        match check("x", u128::MAX) {
            Err(HarpyError::OutOfMemory { field, .. }) => assert_eq!(field, "x"),
            other => assert!(available_bytes().is_none(), "{other:?}"),
        }
    }
}
