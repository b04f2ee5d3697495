//! The memory budget: the most bytes the stages of growing, meshing and
//! writing a tree may hold at once, and what each stage needs per symbol,
//! node and vertex. Every stage sizes its allocations from these figures and
//! refuses, naming the budget and the figure, before it allocates anything
//! over it: on stable Rust a failed allocation aborts the process, so the
//! refusal has to come first.
//!
//! The default is [`DEFAULT_SHARE_PERCENT`] of the smaller of the machine's
//! memory (or its cgroup's `memory.max`) and what the address-space limit
//! (`RLIMIT_AS`, as `ulimit -v` sets it) leaves once the process's own
//! mappings and its threads' reservations are taken off.

use std::fmt;

/// The share of the machine's memory, or of the address space left, that the
/// default budget takes, percent.
pub const DEFAULT_SHARE_PERCENT: u64 = 75;

/// The budget when the machine's memory cannot be read (not Linux): 4 GiB.
pub const FALLBACK_BYTES: u64 = 4 << 30;

/// Address space each thread may reserve beyond the process's mappings when
/// the limit is read: glibc reserves 64 MiB per malloc arena (one per busy
/// thread at most) and each thread has a stack.
pub const ADDRESS_SPACE_PER_THREAD: u64 = 66 << 20;

/// Bytes per symbol while rewriting deterministically: the final string only
/// (every symbol's expansion is written once into it, then block-copied).
pub const DETERMINISTIC_BYTES_PER_SYMBOL: u64 = 1;

/// Bytes per symbol while rewriting stochastically: one iteration's string
/// and the next one's are held together.
pub const STOCHASTIC_BYTES_PER_SYMBOL: u64 = 2;

/// Bytes per module while rewriting a parametric (`turtle: abop`) grammar:
/// at most [`crate::lsystem::BYTES_PER_SYMBOL`] for the symbol and its
/// parameters, for one iteration's string and the next one's together.
pub const PARAMETRIC_BYTES_PER_SYMBOL: u64 = 2 * crate::lsystem::BYTES_PER_SYMBOL;

/// Bytes per skeleton node: the node itself, its colour index (ABOP
/// strings) and, at most, its share of the children lists (a list of `k`
/// children holds at most `max(32, 8 k + 16)` bytes with the allocator's
/// rounding, at most 40 bytes per node overall).
pub const SKELETON_BYTES_PER_NODE: u64 = std::mem::size_of::<crate::Node>() as u64 + 1 + 40;

/// Bytes per polygon point (`.` of an ABOP string) the turtle may hold:
/// one position, twice over for the list's growth.
pub const POLYGON_BYTES_PER_POINT: u64 = 2 * std::mem::size_of::<glam::Vec3>() as u64;

/// Bytes per node of the skeleton being simplified, beyond the skeleton
/// itself: the new skeleton (sized for every node) and the walk's stacks.
pub const SIMPLIFY_BYTES_PER_NODE: u64 = SKELETON_BYTES_PER_NODE + 32;

/// Bytes per `[` the turtle may hold open: one saved turtle state, twice
/// over for the stack's growth.
pub const TURTLE_BYTES_PER_PUSH: u64 = 2 * crate::turtle::STATE_BYTES as u64;

/// Bytes per texel of each map Sylva makes (bark colour, bark normal, leaf
/// atlas): the RGBA8 image (4), the f32 fields it is made from (at most 12)
/// and its PNG, at worst uncompressed (4), with room for the encoder's rows.
pub const TEXTURE_BYTES_PER_TEXEL: u64 = 24;

/// A memory budget in bytes, and where its figure came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget {
    bytes: u64,
    origin: Origin,
}

/// Where a [`Budget`]'s figure came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    /// Given explicitly (the `max_memory` option).
    Given,
    /// A share of the machine's memory, or of its cgroup's limit (`total` bytes).
    Memory {
        /// The memory the share was taken of.
        total: u64,
    },
    /// A share of what the address-space limit leaves.
    AddressSpace {
        /// The limit (`RLIMIT_AS`), bytes.
        limit: u64,
        /// What the process had mapped, plus its threads' reservations.
        used: u64,
    },
    /// The machine's memory could not be read: [`FALLBACK_BYTES`].
    Fallback,
}

/// What a stage would allocate, and for what.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Need {
    /// What would be held, with its counts (`the meshes: 3 M vertices x 48 bytes ...`).
    pub what: String,
    /// The bytes it would hold at once.
    pub bytes: u64,
}

/// A stage's need over the budget: nothing was allocated for it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{} would need {}, over the memory budget of {budget}", need.what, Bytes(need.bytes))]
pub struct OverBudget {
    /// What was refused.
    pub need: Need,
    /// The budget in force.
    pub budget: Budget,
}

impl Budget {
    /// A budget of `bytes`, given explicitly.
    pub fn new(bytes: u64) -> Budget {
        Budget {
            bytes,
            origin: Origin::Given,
        }
    }

    /// `max_memory` when given, else the machine's default ([`Budget::of_machine`]).
    pub fn resolve(max_memory: Option<u64>) -> Budget {
        max_memory.map_or_else(Budget::of_machine, Budget::new)
    }

    /// The default budget: [`DEFAULT_SHARE_PERCENT`] of the machine's memory
    /// or of the address space the limit leaves, whichever is less.
    pub fn of_machine() -> Budget {
        let share = |b: u64| b / 100 * DEFAULT_SHARE_PERCENT;
        let memory = machine::memory().map(|total| Budget {
            bytes: share(total),
            origin: Origin::Memory { total },
        });
        let space = machine::address_space().map(|(limit, used)| Budget {
            bytes: share(limit.saturating_sub(used)),
            origin: Origin::AddressSpace { limit, used },
        });
        match (memory, space) {
            (Some(m), Some(s)) => {
                if s.bytes < m.bytes {
                    s
                } else {
                    m
                }
            }
            (Some(b), None) | (None, Some(b)) => b,
            (None, None) => Budget {
                bytes: FALLBACK_BYTES,
                origin: Origin::Fallback,
            },
        }
    }

    /// The budget, bytes.
    pub fn bytes(self) -> u64 {
        self.bytes
    }

    /// Where the figure came from.
    pub fn origin(self) -> Origin {
        self.origin
    }

    /// `Ok` when `need` fits, else the refusal naming both figures.
    pub fn check(self, need: Need) -> Result<(), OverBudget> {
        if need.bytes <= self.bytes {
            Ok(())
        } else {
            Err(OverBudget { need, budget: self })
        }
    }
}

impl fmt::Display for Budget {
    /// `5.49 GiB (75 % of what the address-space limit of 7.63 GiB leaves)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", Bytes(self.bytes))?;
        match self.origin {
            Origin::Given => write!(f, " (max_memory)"),
            Origin::Memory { total } => write!(
                f,
                " ({DEFAULT_SHARE_PERCENT} % of the machine's {}; raise it with max_memory)",
                Bytes(total)
            ),
            Origin::AddressSpace { limit, used } => write!(
                f,
                " ({DEFAULT_SHARE_PERCENT} % of what the address-space limit (ulimit -v) of {} leaves after {} in use; raise it with max_memory)",
                Bytes(limit),
                Bytes(used)
            ),
            Origin::Fallback => write!(f, " (the default where the machine's memory is unknown; set it with max_memory)"),
        }
    }
}

/// A byte count shown in binary units (`512 B`, `3.25 MiB`, `5.49 GiB`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bytes(pub u64);

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const UNITS: [&str; 5] = ["KiB", "MiB", "GiB", "TiB", "PiB"];
        let b = self.0;
        if b < 1024 {
            return write!(f, "{b} B");
        }
        let mut v = b as f64 / 1024.0;
        let mut unit = 0;
        while v >= 1024.0 && unit + 1 < UNITS.len() {
            v /= 1024.0;
            unit += 1;
        }
        write!(f, "{v:.2} {}", UNITS[unit])
    }
}

/// A count in millions when large (`79.7 M`), else as it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Count(pub u64);

impl fmt::Display for Count {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0 >= 1_000_000 {
            write!(f, "{:.1} M", self.0 as f64 / 1e6)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// Parses a size: bytes, or a number with a binary suffix `K`, `M`, `G`,
/// `T` (also `KiB`..., `KB`..., any case), such as `8G` or `1.5GiB`.
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, suffix) = t.split_at(split);
    let shift = match suffix.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kb" | "kib" => 10,
        "m" | "mb" | "mib" => 20,
        "g" | "gb" | "gib" => 30,
        "t" | "tb" | "tib" => 40,
        _ => {
            return Err(format!(
                "`{s}`: unknown unit (a number of bytes, or with K, M, G or T)"
            ))
        }
    };
    let value: f64 = number
        .parse()
        .map_err(|_| format!("`{s}`: not a size (a number of bytes, or with K, M, G or T)"))?;
    let bytes = value * (1u64 << shift) as f64;
    if !(bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("`{s}`: must be at least 1 byte and below 16 EiB"));
    }
    Ok(bytes as u64)
}

/// The machine's figures, where the system tells them.
mod machine {
    /// Physical memory, or the process's cgroup limit when that is lower.
    pub(super) fn memory() -> Option<u64> {
        let total = physical()?;
        Some(cgroup_limit().map_or(total, |c| c.min(total)))
    }

    #[cfg(target_os = "linux")]
    fn physical() -> Option<u64> {
        let text = std::fs::read_to_string("/proc/meminfo").ok()?;
        let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
        let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kib * 1024)
    }

    #[cfg(not(target_os = "linux"))]
    fn physical() -> Option<u64> {
        None
    }

    /// The lowest `memory.max` (cgroup v2) on the way from the process's
    /// cgroup to the root.
    fn cgroup_limit() -> Option<u64> {
        let text = std::fs::read_to_string("/proc/self/cgroup").ok()?;
        let path = text.lines().find_map(|l| l.strip_prefix("0::"))?;
        let mut dir = std::path::PathBuf::from("/sys/fs/cgroup");
        dir.push(path.trim_start_matches('/'));
        let mut lowest: Option<u64> = None;
        for d in dir.ancestors() {
            if !d.starts_with("/sys/fs/cgroup") {
                break;
            }
            if let Ok(v) = std::fs::read_to_string(d.join("memory.max")) {
                if let Ok(b) = v.trim().parse::<u64>() {
                    lowest = Some(lowest.map_or(b, |l| l.min(b)));
                }
            }
        }
        lowest
    }

    /// The address-space limit and what is in use against it (the process's
    /// mappings and a reservation per thread the pool may start), when a limit is set.
    #[cfg(unix)]
    pub(super) fn address_space() -> Option<(u64, u64)> {
        let mut r = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit writes into the struct it is given.
        if unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut r) } != 0
            || r.rlim_cur == libc::RLIM_INFINITY
        {
            return None;
        }
        // rlim_t is u64 on Linux, not on every Unix.
        #[allow(clippy::unnecessary_cast)]
        let limit = r.rlim_cur as u64;
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64 + 1;
        Some((
            limit,
            mapped().saturating_add(threads * super::ADDRESS_SPACE_PER_THREAD),
        ))
    }

    #[cfg(not(unix))]
    pub(super) fn address_space() -> Option<(u64, u64)> {
        None
    }

    /// The process's virtual size (first field of `/proc/self/statm`, pages).
    #[cfg(unix)]
    fn mapped() -> u64 {
        // SAFETY: sysconf has no preconditions.
        let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) }.max(4096) as u64;
        std::fs::read_to_string("/proc/self/statm")
            .ok()
            .and_then(|t| t.split_whitespace().next()?.parse::<u64>().ok())
            .map_or(0, |pages| pages * page)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_units() {
        assert_eq!(parse_size("4096"), Ok(4096));
        assert_eq!(parse_size("8G"), Ok(8 << 30));
        assert_eq!(parse_size("1.5GiB"), Ok(3 << 29));
        assert_eq!(parse_size("512 mb"), Ok(512 << 20));
        assert_eq!(parse_size("2k"), Ok(2048));
        for bad in ["", "G", "-1G", "1X", "0", "1e400", "nan"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn refusals_name_the_figure_and_the_budget() {
        let b = Budget::new(1 << 20);
        assert!(b
            .check(Need {
                what: "x".into(),
                bytes: 1 << 20
            })
            .is_ok());
        let e = b
            .check(Need {
                what: "the meshes".into(),
                bytes: 3 << 20,
            })
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "the meshes would need 3.00 MiB, over the memory budget of 1.00 MiB (max_memory)"
        );
        assert_eq!(Bytes(100).to_string(), "100 B");
        assert_eq!(Bytes(5_900_000_000).to_string(), "5.49 GiB");
        assert_eq!(Count(79_700_000).to_string(), "79.7 M");
    }

    #[test]
    fn the_default_is_a_share_of_what_the_machine_has() {
        let b = Budget::of_machine();
        assert!(b.bytes() > 0);
        match b.origin() {
            Origin::Memory { total } => assert_eq!(b.bytes(), total / 100 * DEFAULT_SHARE_PERCENT),
            Origin::AddressSpace { limit, used } => {
                assert_eq!(
                    b.bytes(),
                    limit.saturating_sub(used) / 100 * DEFAULT_SHARE_PERCENT
                )
            }
            Origin::Fallback => assert_eq!(b.bytes(), FALLBACK_BYTES),
            Origin::Given => panic!("not given"),
        }
        assert_eq!(Budget::resolve(Some(5)).bytes(), 5);
    }
}
