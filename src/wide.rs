//! The vector width of the force loops' wide builds. The library is built for baseline x86-64,
//! so a loop that no kernel dispatches explicitly runs as SSE2 code. The lane walks, the trust
//! checks of a block, the block features and forces, the envelope test, the normalisation and
//! the implicit step are therefore compiled three times (AVX-512, AVX2, baseline), and
//! [`Wide::here`] picks one at run time.
//!
//! The values do not depend on which one runs. Rust reorders no floating-point sum and fuses no
//! multiply-add on its own, and IEEE sums, products, quotients and square roots are the same at
//! every vector width. The tests run every build ([`Wide::cap`]) and compare them bit for bit.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Mutex, MutexGuard};

/// A build of the wide loops, narrowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Wide {
    /// Baseline x86-64 (SSE2), or any other architecture.
    Baseline = 0,
    /// AVX2.
    Avx2 = 1,
    /// AVX-512 F, VL, DQ and BW.
    Avx512 = 2,
}

/// The widest build [`Wide::here`] may pick (tests lower it).
static CAP: AtomicU8 = AtomicU8::new(Wide::Avx512 as u8);

/// [`Wide::detect`] once found ([`UNKNOWN`] before).
static DETECTED: AtomicU8 = AtomicU8::new(UNKNOWN);
const UNKNOWN: u8 = u8::MAX;

/// Held while a cap other than the default is set, so that tests which set caps do not mix
/// theirs.
static CAPPING: Mutex<()> = Mutex::new(());

impl Wide {
    /// The widest build this CPU runs, at most the cap.
    #[inline]
    pub fn here() -> Wide {
        let mut cpu = DETECTED.load(Ordering::Relaxed);
        if cpu == UNKNOWN {
            cpu = Wide::detect() as u8;
            DETECTED.store(cpu, Ordering::Relaxed);
        }
        Wide::of(cpu.min(CAP.load(Ordering::Relaxed)))
    }

    /// The widest build this CPU runs.
    #[inline]
    pub fn detect() -> Wide {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx512f") && has!("avx512vl") && has!("avx512dq") && has!("avx512bw") {
                return Wide::Avx512;
            }
            if has!("avx2") {
                return Wide::Avx2;
            }
        }
        Wide::Baseline
    }

    fn of(v: u8) -> Wide {
        match v {
            0 => Wide::Baseline,
            1 => Wide::Avx2,
            _ => Wide::Avx512,
        }
    }

    /// Caps the build [`Wide::here`] picks, on every thread, until the returned guard is
    /// dropped (for tests, which run every build; the values are the same in each). Waits for
    /// any other cap to be dropped first.
    pub fn cap(w: Wide) -> WideCap {
        let lock = CAPPING.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        CAP.store(w as u8, Ordering::Relaxed);
        WideCap { _lock: lock }
    }

    /// Every build, widest first.
    pub const ALL: [Wide; 3] = [Wide::Avx512, Wide::Avx2, Wide::Baseline];
}

/// Puts the default cap back when dropped (see [`Wide::cap`]).
#[must_use]
pub struct WideCap {
    _lock: MutexGuard<'static, ()>,
}

impl Drop for WideCap {
    fn drop(&mut self) {
        CAP.store(Wide::Avx512 as u8, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cap lowers the build picked, never above what the CPU runs, and its guard puts the
    /// default back.
    #[test]
    fn a_cap_lowers_the_build_until_dropped() {
        let cpu = Wide::detect();
        for w in Wide::ALL {
            let cap = Wide::cap(w);
            assert_eq!(Wide::here(), w.min(cpu));
            drop(cap);
            assert_eq!(Wide::here(), cpu);
        }
    }
}
