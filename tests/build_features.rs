//! The build must use the SIMD the machine has: `.cargo/config.toml` compiles for the host CPU,
//! and a `RUSTFLAGS` variable in the environment silently replaces that. This test fails such a
//! build on a machine with AVX2 and FMA, instead of letting it run slowly unnoticed.

#[test]
fn build_has_the_host_simd_features() {
    #[cfg(target_arch = "x86_64")]
    {
        let host = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        println!(
            "host AVX2+FMA: {host}; build features: {:?}",
            lancer::simd_features()
        );
        if host {
            assert!(
                lancer::has_tuned_simd(),
                "the host has AVX2+FMA but this build lacks them ({:?}): is RUSTFLAGS set? it replaces .cargo/config.toml",
                lancer::simd_features()
            );
        }
    }
}
