//! Which instructions the running CPU offers, decided once per process.
//!
//! A generic x86-64 build has no POPCNT, and popcounts are the whole cost of every
//! distance, so the hot loops are compiled twice and chosen here at run time.
//! `HCT_FORCE_SCALAR=1` in the environment forces the generic path (for testing the
//! fallback on a machine that has AVX2).

use std::sync::OnceLock;

pub fn has_avx2() -> bool {
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| {
        if std::env::var_os("HCT_FORCE_SCALAR").is_some_and(|v| !v.is_empty() && v != "0") {
            return false;
        }
        #[cfg(target_arch = "x86_64")]
        {
            is_x86_feature_detected!("avx2") && is_x86_feature_detected!("popcnt")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}
