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

/// Defines a function (`fn NAME / NAME_AVX512 / NAME_AVX2 => BODY <const generics> (args) -> R`)
/// that runs `BODY`, an `#[inline(always)]` function of the same arguments written once,
/// compiled for the widest build this CPU runs ([`Wide::here`]): two wrappers with AVX-512's and
/// AVX2's target features, into which `BODY` is inlined (so its loops run as vectors of that
/// width), and the baseline call. The attributes before `fn` (its documentation, `inline`) go
/// to `NAME`. In an `impl` block with `&self` first, the three are methods.
///
/// With `/ NAME_ANY` and a body instead of `=> BODY`, the body is written into each of the
/// three (`NAME_ANY` the baseline one): a closure in it is then one closure per build, which
/// takes that build's target features (a closure written once in `BODY` would be compiled for
/// baseline x86-64 alone, and the compiler does not always inline it into the wrappers).
macro_rules! wide_dispatch {
    (@go [$($unsafe:tt)?] $(#[$attr:meta])* $vis:vis fn $name:ident / $avx512:ident / $avx2:ident / $any:ident ($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$attr])*
        #[allow(clippy::too_many_arguments)]
        $vis $($unsafe)? fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                // SAFETY: Wide::here picks a build this CPU runs.
                #[allow(unused_unsafe)]
                match $crate::wide::Wide::here() {
                    $crate::wide::Wide::Avx512 => return unsafe { $avx512($($arg),*) },
                    $crate::wide::Wide::Avx2 => return unsafe { $avx2($($arg),*) },
                    $crate::wide::Wide::Baseline => {}
                }
            }
            $($unsafe)? { $any($($arg),*) }
        }

        #[cfg(target_arch = "x86_64")]
        #[allow(clippy::too_many_arguments)]
        #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2")]
        unsafe fn $avx512($($arg: $ty),*) $(-> $ret)? $body

        #[cfg(target_arch = "x86_64")]
        #[allow(clippy::too_many_arguments)]
        #[target_feature(enable = "avx2")]
        unsafe fn $avx2($($arg: $ty),*) $(-> $ret)? $body

        #[allow(clippy::too_many_arguments)]
        #[inline(always)]
        $($unsafe)? fn $any($($arg: $ty),*) $(-> $ret)? $body
    };
    ($(#[$attr:meta])* $vis:vis unsafe fn $($rest:tt)*) => {
        $crate::wide::wide_dispatch!(@go [unsafe] $(#[$attr])* $vis fn $($rest)*);
    };
    ($(#[$attr:meta])* $vis:vis fn $($rest:tt)*) => {
        $crate::wide::wide_dispatch!(@go [] $(#[$attr])* $vis fn $($rest)*);
    };
    (@go [$($unsafe:tt)?] $(#[$attr:meta])* $vis:vis fn $name:ident / $avx512:ident / $avx2:ident => $body:ident $(<$(const $g:ident: $gt:ty),+>)? (&self $(, $arg:ident: $ty:ty)* $(,)?) $(-> $ret:ty)?) => {
        $(#[$attr])*
        #[allow(clippy::too_many_arguments)]
        $vis $($unsafe)? fn $name $(<$(const $g: $gt),+>)? (&self $(, $arg: $ty)*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                // SAFETY: Wide::here picks a build this CPU runs.
                #[allow(unused_unsafe)]
                match $crate::wide::Wide::here() {
                    $crate::wide::Wide::Avx512 => return unsafe { self.$avx512::<$($($g),+)?>($($arg),*) },
                    $crate::wide::Wide::Avx2 => return unsafe { self.$avx2::<$($($g),+)?>($($arg),*) },
                    $crate::wide::Wide::Baseline => {}
                }
            }
            // an unsafe block only in an unsafe function: a safe one cannot call an unsafe body
            $($unsafe)? { self.$body::<$($($g),+)?>($($arg),*) }
        }

        #[cfg(target_arch = "x86_64")]
        #[allow(clippy::too_many_arguments)]
        #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2")]
        unsafe fn $avx512 $(<$(const $g: $gt),+>)? (&self $(, $arg: $ty)*) $(-> $ret)? {
            $($unsafe)? { self.$body::<$($($g),+)?>($($arg),*) }
        }

        #[cfg(target_arch = "x86_64")]
        #[allow(clippy::too_many_arguments)]
        #[target_feature(enable = "avx2")]
        unsafe fn $avx2 $(<$(const $g: $gt),+>)? (&self $(, $arg: $ty)*) $(-> $ret)? {
            $($unsafe)? { self.$body::<$($($g),+)?>($($arg),*) }
        }
    };
    (@go [$($unsafe:tt)?] $(#[$attr:meta])* $vis:vis fn $name:ident / $avx512:ident / $avx2:ident => $body:ident $(<$(const $g:ident: $gt:ty),+>)? ($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)?) => {
        $(#[$attr])*
        #[allow(clippy::too_many_arguments)]
        $vis $($unsafe)? fn $name $(<$(const $g: $gt),+>)? ($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                // SAFETY: Wide::here picks a build this CPU runs.
                #[allow(unused_unsafe)]
                match $crate::wide::Wide::here() {
                    $crate::wide::Wide::Avx512 => return unsafe { $avx512::<$($($g),+)?>($($arg),*) },
                    $crate::wide::Wide::Avx2 => return unsafe { $avx2::<$($($g),+)?>($($arg),*) },
                    $crate::wide::Wide::Baseline => {}
                }
            }
            // an unsafe block only in an unsafe function: a safe one cannot call an unsafe body
            $($unsafe)? { $body::<$($($g),+)?>($($arg),*) }
        }

        #[cfg(target_arch = "x86_64")]
        #[allow(clippy::too_many_arguments)]
        #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw,avx2")]
        unsafe fn $avx512 $(<$(const $g: $gt),+>)? ($($arg: $ty),*) $(-> $ret)? {
            $($unsafe)? { $body::<$($($g),+)?>($($arg),*) }
        }

        #[cfg(target_arch = "x86_64")]
        #[allow(clippy::too_many_arguments)]
        #[target_feature(enable = "avx2")]
        unsafe fn $avx2 $(<$(const $g: $gt),+>)? ($($arg: $ty),*) $(-> $ret)? {
            $($unsafe)? { $body::<$($($g),+)?>($($arg),*) }
        }
    };
}
pub(crate) use wide_dispatch;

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
