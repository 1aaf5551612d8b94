//! The CPU-extension choice, after fast_image_resize: detected once (here,
//! the only detection site), carried in the options that reach a kernel
//! ([`MipOptions::cpu`](crate::mip::MipOptions), [`NormalParams::cpu`](crate::normal::NormalParams)),
//! and the only way to an extension's kernels. Every extension's kernels give
//! the same bits as the portable ones (the same IEEE operations in the same
//! order, no fused multiply-add), so the choice changes speed, never output.

use std::sync::LazyLock;

/// Which CPU extension the kernels may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CpuExtensions {
    /// Portable code only (what the compiler's baseline target allows).
    None,
    /// x86-64 AVX2 kernels (never supported on other architectures).
    Avx2,
}

/// Whether this CPU has AVX2, asked once.
static AVX2: LazyLock<bool> = LazyLock::new(|| {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
});

impl CpuExtensions {
    /// Every extension, portable first (tests and benches iterate it).
    pub const ALL: [CpuExtensions; 2] = [CpuExtensions::None, CpuExtensions::Avx2];

    /// Whether this CPU can run the extension's kernels.
    #[must_use]
    pub fn is_supported(self) -> bool {
        match self {
            CpuExtensions::None => true,
            CpuExtensions::Avx2 => *AVX2,
        }
    }

    /// The best extension this CPU supports (the default of every option that carries one).
    #[must_use]
    pub fn detect() -> Self {
        if CpuExtensions::Avx2.is_supported() { CpuExtensions::Avx2 } else { CpuExtensions::None }
    }

    /// The extensions this CPU supports, portable first.
    #[must_use]
    pub fn supported() -> Vec<Self> {
        Self::ALL.into_iter().filter(|e| e.is_supported()).collect()
    }

    /// Lower-case name, as benches and skip lines print it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            CpuExtensions::None => "portable",
            CpuExtensions::Avx2 => "avx2",
        }
    }

    /// True when AVX2 kernels may run: chosen and supported (so an unsupported
    /// choice falls back to portable code instead of faulting).
    #[inline]
    pub(crate) fn avx2(self) -> bool {
        self == CpuExtensions::Avx2 && self.is_supported()
    }
}

impl Default for CpuExtensions {
    fn default() -> Self {
        Self::detect()
    }
}

/// The one test style for kernels: `$body` runs once per extension other
/// than the portable one, with `$cpu` bound to it, and compares that
/// extension's kernel with the portable kernel. Extensions the CPU lacks
/// print a skip line, so a run on such a CPU says what it did not check.
#[cfg(test)]
macro_rules! against_portable {
    ($(#[$meta:meta])* fn $name:ident(|$cpu:ident| $body:block)) => {
        $(#[$meta])*
        #[test]
        fn $name() {
            for $cpu in $crate::simd::CpuExtensions::ALL {
                if $cpu == $crate::simd::CpuExtensions::None {
                    continue;
                }
                if !$cpu.is_supported() {
                    eprintln!("{}: {} skipped (this CPU lacks it)", stringify!($name), $cpu.name());
                    continue;
                }
                $body
            }
        }
    };
}
#[cfg(test)]
pub(crate) use against_portable;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detected_extension_is_supported_and_portable_always_is() {
        assert!(CpuExtensions::default().is_supported());
        assert!(CpuExtensions::None.is_supported());
        assert_eq!(CpuExtensions::supported()[0], CpuExtensions::None);
        assert!(!CpuExtensions::None.avx2());
        assert_eq!(CpuExtensions::Avx2.avx2(), CpuExtensions::Avx2.is_supported());
    }
}
