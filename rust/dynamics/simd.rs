//! Which build of the hot loops runs: the widest the processor has (AVX-512F, AVX2 or the portable one),
//! chosen once per process, capped by the environment variable `HOPRS_SIMD` (`avx512`, `avx2` or
//! `portable`).
//!
//! Every build does the same operations in the same order (no fused multiply-adds), so a cap changes no bit
//! of any result, only its speed: it lets a benchmark measure on one machine the path a processor without
//! AVX-512 runs, and a user whose processor slows its clock under AVX-512 keep to AVX2.

use std::sync::OnceLock;

use crate::error::{HoprsError, Result};

/// The environment variable that caps the build.
pub const VARIABLE: &str = "HOPRS_SIMD";

/// A build of the hot loops, narrowest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Simd {
    /// The portable build (SSE2 on x86_64), which every processor runs.
    Portable,
    /// Four lanes of `f64` in one register.
    Avx2,
    /// Eight lanes of `f64` in one register.
    Avx512,
}

impl Simd {
    /// The build's name, as `HOPRS_SIMD` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Portable => "portable",
            Self::Avx2 => "avx2",
            Self::Avx512 => "avx512",
        }
    }

    /// The cap a value of `HOPRS_SIMD` asks for: none where it is unset or empty; a value that names no
    /// build is refused, naming the variable and the builds.
    pub fn cap(value: Option<&str>) -> Result<Self> {
        match value.map(str::trim) {
            None | Some("") => Ok(Self::Avx512),
            Some(name) => [Self::Portable, Self::Avx2, Self::Avx512]
                .into_iter()
                .find(|build| build.name().eq_ignore_ascii_case(name))
                .ok_or_else(|| {
                    HoprsError::invalid(
                        VARIABLE,
                        "\"avx512\", \"avx2\", \"portable\" or unset",
                        format!("{name:?}"),
                    )
                }),
        }
    }

    /// The widest build the processor runs.
    pub fn processor() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Self::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Self::Avx2;
            }
        }
        Self::Portable
    }
}

/// `HOPRS_SIMD`'s cap as this process was started with it.
pub fn requested() -> Result<Simd> {
    Simd::cap(std::env::var(VARIABLE).ok().as_deref())
}

/// The build the hot loops run, chosen at the first call of the process: the processor's widest within
/// `HOPRS_SIMD`'s cap (a value that names no build caps nothing here; the Python module refuses it at import).
pub fn chosen() -> Simd {
    static CHOSEN: OnceLock<Simd> = OnceLock::new();
    *CHOSEN.get_or_init(|| Simd::processor().min(requested().unwrap_or(Simd::Avx512)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cap_is_read_by_name_and_a_bad_one_is_refused_naming_the_variable() {
        assert_eq!(Simd::cap(None), Ok(Simd::Avx512));
        assert_eq!(Simd::cap(Some(" ")), Ok(Simd::Avx512));
        assert_eq!(Simd::cap(Some("AVX2")), Ok(Simd::Avx2));
        assert_eq!(Simd::cap(Some("portable")), Ok(Simd::Portable));
        let refused = Simd::cap(Some("sse")).unwrap_err().to_string();
        assert_eq!(
            refused,
            "HOPRS_SIMD must be \"avx512\", \"avx2\", \"portable\" or unset, got \"sse\""
        );
    }

    #[test]
    fn the_chosen_build_is_within_the_processor_and_the_cap() {
        assert!(chosen() <= Simd::processor());
        assert!(chosen() <= requested().unwrap_or(Simd::Avx512));
    }
}
